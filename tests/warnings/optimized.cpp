// SPDX-License-Identifier: MIT
// Compiled, never run (tests/CMakeLists.txt: test warnings.optimized_<isa>): the CPU library's
// hot paths instantiated as a user's optimized build instantiates them, at -O2 with
// -Wall -Wextra -Wpedantic -Wshadow -Werror and the instruction set of the test's name
// (x86-64-v3: AVX2, FMA, F16C; x86-64-v4: AVX-512 too). Warnings that only inlining shows (GCC
// 12's -Wmaybe-uninitialized of an intrinsic's undefined source, say) fail it. Core headers
// only: no Embree, OpenImageIO or GL.
#include <cstdint>
#include <span>
#include <vector>

#include <lightslab/backend/vq.hpp>
#include <lightslab/core/camera.hpp>
#include <lightslab/core/parallel.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/field/light_field.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/parabolic.hpp>
#include <lightslab/param/sphere_map.hpp>
#include <lightslab/param/two_plane.hpp>
#include <lightslab/render/seam_mask.hpp>
#include <lightslab/render/shading.hpp>
#include <lightslab/render/two_pass.hpp>

namespace ls = lightslab;

namespace warnings_check {

template <class B>
using Refr = ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane, B>;
template <class B>
using Refl = ls::LightField<ls::Covered<ls::Reflection<ls::Half>>, ls::TwoPlane, B>;
template <class T, class B = ls::Cpu<>>
using Coords = ls::LightField<ls::Covered<ls::TexCoord2<T>>, ls::TwoPlane, B>;
using VqB = ls::Vq<std::uint16_t, ls::CubicBlock<2>>;

/// Every shading model, serial and parallel.
template <class Renderer>
float frames(Renderer& r, const ls::PinholeCamera& camera) {
  float s = r.render(camera, ls::shading::Refract{}).pixels[0].x;
  s += r.render(camera, ls::shading::Mirror{}, ls::Serial{}).pixels[0].x;
  s += r.render(camera, ls::shading::Fresnel{}, ls::Parallel{}).pixels[0].x;
  return s;
}

/// Direction codes (plain and VQ fields) in the map P, coordinate codes (float and half, each
/// blend policy) in it.
template <class P>
float renders(const Refr<ls::Cpu<>>& refr, const Refl<ls::Cpu<>>& refl, const Refr<VqB>& vrefr,
              const Refl<VqB>& vrefl, const Coords<float>& cf, const Coords<ls::Half>& ch,
              const Coords<ls::Half, VqB>& cv, const ls::EnvironmentMap<P>& env, const ls::PinholeCamera& camera) {
  ls::TwoPassRenderer<Refr<ls::Cpu<>>, Refl<ls::Cpu<>>, ls::EnvironmentMap<P>> plain(refr, &refl, env);
  ls::TwoPassRenderer<Refr<VqB>, Refl<VqB>, ls::EnvironmentMap<P>> vq(vrefr, &vrefl, env);
  ls::TwoPassRenderer<Coords<float>, Refl<ls::Cpu<>>, ls::EnvironmentMap<P>, ls::blend::Detect> detect_f(cf, &refl, env);
  ls::TwoPassRenderer<Coords<ls::Half>, Refl<ls::Cpu<>>, ls::EnvironmentMap<P>, ls::blend::Detect> detect_h(ch, &refl, env);
  ls::TwoPassRenderer<Coords<ls::Half>, Refl<ls::Cpu<>>, ls::EnvironmentMap<P>, ls::blend::Directions> dirs(ch, &refl, env);
  ls::TwoPassRenderer<Coords<ls::Half, VqB>, Refl<VqB>, ls::EnvironmentMap<P>, ls::blend::Codes> codes(cv, &vrefl, env);
  return frames(plain, camera) + frames(vq, camera) + frames(detect_f, camera) + frames(detect_h, camera) +
         frames(dirs, camera) + frames(codes, camera);
}

/// Batch lookups of radiance fields, plain and VQ, and of every map.
template <class F>
float lookups(const F& field, std::span<const typename F::query_type> q) {
  std::vector<typename F::value_type> out(q.size());
  std::vector<ls::QueryStatus> st(q.size());
  field.lookup(q, std::span(out), std::span(st), ls::Linear{}, ls::Parallel{});
  field.lookup(q, std::span(out), std::span(st), ls::Nearest{}, ls::Serial{});
  return out.empty() ? 0.0f : out[0].x;
}

/// A VQ field of 16 codewords.
template <class F>
F vq_field(const ls::TwoPlane& slab) {
  return F(slab, typename F::storage_type(slab.extents(), 16));
}

}  // namespace warnings_check

float lightslab_warnings_check(const ls::PinholeCamera& camera, std::span<const ls::Ray> rays,
                               std::span<const glm::vec3> dirs) {
  using namespace warnings_check;
  const ls::TwoPlane slab(ls::PlaneRect{.z = 1.0f}, ls::PlaneRect{.z = -1.0f});
  const Refr<ls::Cpu<>> refr(slab);
  const Refl<ls::Cpu<>> refl(slab);
  const auto vrefr = vq_field<Refr<VqB>>(slab);
  const auto vrefl = vq_field<Refl<VqB>>(slab);
  const Coords<float> cf(slab);
  const Coords<ls::Half> ch(slab);
  const auto cv = vq_field<Coords<ls::Half, VqB>>(slab);
  float s = 0.0f;
  s += renders(refr, refl, vrefr, vrefl, cf, ch, cv, ls::EnvironmentMap<ls::LatLong>(ls::LatLong(64, 32)), camera);
  s += renders(refr, refl, vrefr, vrefl, cf, ch, cv, ls::EnvironmentMap<ls::CubeMap>(ls::CubeMap(96, 16)), camera);
  s += renders(refr, refl, vrefr, vrefl, cf, ch, cv, ls::EnvironmentMap<ls::Octahedral>(ls::Octahedral(32, 32)), camera);
  s += renders(refr, refl, vrefr, vrefl, cf, ch, cv, ls::EnvironmentMap<ls::DualParaboloid>(ls::DualParaboloid(64, 32)), camera);
  s += renders(refr, refl, vrefr, vrefl, cf, ch, cv, ls::EnvironmentMap<ls::Parabolic>(ls::Parabolic(32, 32)), camera);
  s += renders(refr, refl, vrefr, vrefl, cf, ch, cv, ls::EnvironmentMap<ls::SphereMap>(ls::SphereMap(32, 32)), camera);
  s += lookups(ls::LightField<ls::Rgb<ls::Half>, ls::TwoPlane>(slab), rays);
  s += lookups(ls::LightField<ls::Rgb<float>, ls::TwoPlane>(slab), rays);
  s += lookups(vq_field<ls::LightField<ls::Rgb<ls::Half>, ls::TwoPlane, VqB>>(slab), rays);
  s += lookups(ls::EnvironmentMap<ls::LatLong>(ls::LatLong(64, 32)), dirs);
  s += lookups(ls::EnvironmentMap<ls::CubeMap>(ls::CubeMap(96, 16)), dirs);
  return s;
}
