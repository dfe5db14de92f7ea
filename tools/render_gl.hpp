// SPDX-License-Identifier: MIT
// `lightslab render --backend gl`: the GL renderer, in its own translation unit (compiled only
// where lightslab::gl exists, and in parallel with the rest of the tool). lightslab.cpp loads
// the fields and the environment as for the CPU and calls render_gl with them.
#pragma once

#include <string>

#include <lightslab/core/camera.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/field/illumination.hpp>
#include <lightslab/field/slab_set.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/parabolic.hpp>
#include <lightslab/param/sphere_map.hpp>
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

/// Renders with gl::TwoPassRenderer on a headless context. Refr is a SlabSet of
/// Covered<Direction3<Half>> (Env: lat-long) or Covered<TexCoord2<Half>> (Env: any map), dense
/// (Refl: GlReflSet) or VQ (PaperVq, Refl: GlVqReflSet; rendered from the compressed form), or
/// a dense PerChannel of them (dispersion; Refl: GlReflSet); or GlRay4Set in a GlIllum (refract
/// only, no glossy map).
/// @throws lightslab::gl::ContextError (no context), lightslab::Error (a field does not fit)
template <class Refr, class Refl, class Env, class Model>
GlResult render_gl(const Refr& refr, const Refl* refl, const Env& env, const Env* glossy,
                   const ls::PinholeCamera& camera, Model model, unsigned repeat);

}  // namespace lightslab_tool
