// SPDX-License-Identifier: MIT
// `lightslab render --backend gl`: the GL renderer, in its own translation unit (compiled only
// where lightslab::gl exists, and in parallel with the rest of the tool). lightslab.cpp loads
// the fields and the environment as for the CPU and calls render_gl with them.
#pragma once

#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <lightslab/core/camera.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/field/illumination.hpp>
#include <lightslab/sample/surface.hpp>
#include <lightslab/field/slab_set.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/parabolic.hpp>
#include <lightslab/param/sphere_map.hpp>
#include <lightslab/render/relight.hpp>
#include <lightslab/render/shading.hpp>
#include <lightslab/backend/vq.hpp>
#include <lightslab/render/two_pass.hpp>

namespace lightslab_tool {

namespace ls = lightslab;

/// Whether this build of the tool has the GL backend.
bool have_gl();
/// @throws lightslab::Error, saying what to install, when it has not.
void require_gl();

struct GlResult {
  ls::RenderedFrame frame;
  double frame_ms = 0.0;  ///< median wall time of a frame, read back included
  std::string renderer;   ///< GL_RENDERER
};

using GlReflSet = ls::SlabSet<ls::Covered<ls::Reflection<ls::Half>>>;
/// render --illumination: Ray4 codes (GlRay4Set) in a captured illumination light field.
using GlIllum = ls::Illumination<ls::Rgb<ls::Half>, ls::EnvironmentMap<ls::LatLong>>;
using GlRay4Set = ls::SlabSet<ls::Covered<ls::Ray4<ls::Half>>>;
using GlVqReflSet = ls::SlabSet<ls::Covered<ls::Reflection<ls::Half>>, ls::PaperVq>;
/// render --illumination --material mirror|fresnel: the reflection from a surface field.
using GlSurfaceReflection = ls::SurfaceReflection<ls::SlabSet<ls::Covered<ls::Surface<ls::Half>>>>;

/// render --surface: the loaded surface field (f16 or f32, one of the two set), the lights and the
/// lobe (GGX alpha, or Phong exponent where phong), and the IOR of Schlick's F0.
struct Highlights {
  std::optional<ls::SlabSet<ls::Covered<ls::Surface<ls::Half>>>> half;
  std::optional<ls::SlabSet<ls::Covered<ls::Surface<float>>>> full;
  std::vector<ls::LocalLight> lights;
  std::variant<ls::lobe::Ggx, ls::lobe::Phong> lobe{ls::lobe::Ggx{0.1f}};
  float ior = 1.5f;
  /// fn(surface field, lobe): the set field and the lobe (lobe::Ggx or lobe::Phong).
  template <class Fn>
  void visit(Fn&& fn) const {
    auto with_lobe = [&](const auto& field) { std::visit([&](auto l) { fn(field, l); }, lobe); };
    if (half) with_lobe(*half);
    else if (full) with_lobe(*full);
  }
};

/// Renders with gl::TwoPassRenderer on a headless context. Refr is a SlabSet of
/// Covered<Direction3<Half>> (Env: lat-long) or Covered<TexCoord2<Half>> (Env: any map), dense
/// (Refl: GlReflSet) or VQ (PaperVq, Refl: GlVqReflSet; rendered from the compressed form), or
/// a dense PerChannel of them (dispersion; Refl: GlReflSet); or GlRay4Set in a GlIllum (no glossy
/// map; Refl: GlSurfaceReflection for mirror and fresnel). With highlights, the frames are relit in the shaders (set_highlights).
/// @throws lightslab::gl::ContextError (no context), lightslab::Error (a field does not fit)
template <class Refr, class Refl, class Env, class Model>
GlResult render_gl(const Refr& refr, const Refl* refl, const Env& env, const Env* glossy,
                   const ls::PinholeCamera& camera, Model model, unsigned repeat, const Highlights* highlights);

}  // namespace lightslab_tool
