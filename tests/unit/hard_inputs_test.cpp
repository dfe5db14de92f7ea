// SPDX-License-Identifier: MIT
// The hard-case suite's bad inputs, core only (issue 8, item 3: "denormal and huge coordinates;
// NaN and infinity in every input"). Every public entry point of the core that takes floats is fed
// NaN of both signs, +-infinity, denormals (denorm_min, 1e-40), the smallest normal, huge values
// (1e30, 1e38, FLT_MAX) and mixtures of them; each case group prints what it measured and asserts
// a bound: round trips within k float epsilons at any scale, exact flags (ok, outside, parallel,
// backward, invalid), outputs that are finite (or exactly the documented zero), Error at the
// boundaries, and batch paths bit-identical to the per-query ones.
// (Held elsewhere, not repeated: single NaN/infinity rays and constructor errors of TwoPlane
// (two_plane_test), NaN/infinite directions of the environment maps (env_param_test), NaN in
// batch lookups (batch_test), the camera's NaN arguments (camera_test), fit_view_slab's NaN
// arguments (slab_fit_view_test). This suite adds the scales, denormals, signed NaN, mixtures and
// the entry points those leave out.)
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

#include <glm/geometric.hpp>

#include <lightslab/backend/vq.hpp>
#include <lightslab/core/camera.hpp>
#include <lightslab/core/error.hpp>
#include <lightslab/core/texture.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/field/illumination.hpp>
#include <lightslab/field/light_field.hpp>
#include <lightslab/field/taps.hpp>
#include <lightslab/param/env_params.hpp>
#include <lightslab/param/slab_atlas.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/param/two_plane.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/relight.hpp>
#include <lightslab/sample/covered.hpp>
#include <lightslab/sample/direction3.hpp>
#include <lightslab/sample/ray4.hpp>
#include <lightslab/sample/reflection.hpp>
#include <lightslab/sample/rgb.hpp>
#include <lightslab/sample/surface.hpp>
#include <lightslab/sample/texcoord2.hpp>

#include "support/measure.hpp"
#include "support/hard_inputs.hpp"
#include "support/random.hpp"

namespace ls = lightslab;
using ls::QueryStatus;
using ls::Ray;
using namespace lightslab::test;  // tests/support: the shared hard inputs, within_bound, Rng

namespace {

/// What every float input is fed: NaN of both signs, the infinities, denormals, the smallest
/// normal, huge finite values, signed zeros and one ordinary value.
const std::array<float, 17> hard = {nan_, -nan_, inf, -inf, den, -den, 1e-40f, -1e-40f, FLT_MIN,
                                    1e30f, -1e30f, 1e38f, big, -big, 0.0f, -0.0f, 0.5f};

bool no_nan(const glm::vec3& v) { return !std::isnan(v.x) && !std::isnan(v.y) && !std::isnan(v.z); }

/// The unit vector along v, in double.
glm::dvec3 unit_d(const glm::vec3& v) {
  const glm::dvec3 d(v);
  return d / glm::length(d);
}

/// The slab of the round trips at scale s: a rotated frame whose origin lies 6.2 s from the world
/// origin, an (s,t) square of side 2 s at height s and a (u,v) square of side 4 s at height -s / 2.
ls::TwoPlane slab_at(float s) {
  ls::Frame f = ls::frame_for_axis(glm::normalize(glm::vec3(1.0f, 2.0f, 3.0f)));
  f.origin = s * glm::vec3(3.0f, -2.0f, 5.0f);
  return ls::TwoPlane(f, ls::PlaneRect{s, glm::vec2(-s), glm::vec2(s), {4, 4}},
                      ls::PlaneRect{-0.5f * s, glm::vec2(-2.0f * s), glm::vec2(2.0f * s), {8, 8}});
}

/// The axis-aligned unit slab: (s,t) square [-1, 1]^2 at z = 1 (4 x 4), (u,v) square [-1, 1]^2 at
/// z = 0 (8 x 8); its rays travel towards -z.
ls::TwoPlane unit_slab() {
  return ls::TwoPlane(ls::PlaneRect{1.0f, glm::vec2(-1.0f), glm::vec2(1.0f), {4, 4}},
                      ls::PlaneRect{0.0f, glm::vec2(-1.0f), glm::vec2(1.0f), {8, 8}});
}

/// The etendue density of TwoPlane::jacobian, in double.
double jacobian_ref(const ls::TwoPlane& p, const glm::vec4& c) {
  const ls::PlaneRect &st = p.st_plane(), &uv = p.uv_plane();
  const glm::dvec2 ss = glm::dvec2(st.max) - glm::dvec2(st.min), us = glm::dvec2(uv.max) - glm::dvec2(uv.min);
  const double dz = double(uv.z) - double(st.z);
  const glm::dvec2 lat =
      glm::dvec2(st.min) + glm::dvec2(c.z, c.w) * ss - (glm::dvec2(uv.min) + glm::dvec2(c.x, c.y) * us);
  const double r2 = dz * dz + glm::dot(lat, lat);
  return ss.x * ss.y * us.x * us.y * dz * dz / (r2 * r2);
}

/// A ray of the unit slab through random interior points of both squares, starting at z = 2.
Ray ok_ray(Rng& rng) {
  const glm::vec3 a(rng.uniformf(-0.9f, 0.9f), rng.uniformf(-0.9f, 0.9f), 1.0f);
  const glm::vec3 b(rng.uniformf(-0.9f, 0.9f), rng.uniformf(-0.9f, 0.9f), 0.0f);
  const glm::vec3 d = glm::normalize(b - a);
  return {a - d * (1.0f / -d.z), d};
}

/// One row of the exact-flag table of the unit slab: a ray, the status encode must give and,
/// where it has one, an ordinary ray on the same line whose coordinates it must match (within tol).
struct FlagCase {
  const char* what;
  Ray ray;
  QueryStatus want;
  bool has_twin = false;
  Ray twin{};
  double tol = 0.0;
};

std::vector<FlagCase> flag_cases() {
  const glm::vec3 o{0.2f, -0.3f, 2.0f};
  const glm::vec3 diag{-0.25f, 0.25f, -1.0f};  // crosses both squares from o
  return {
      {"denormal direction along -z", {o, {0.0f, 0.0f, -den}}, QueryStatus::ok, true, {o, {0.0f, 0.0f, -1.0f}}},
      {"denormal direction at 45 degrees", {{-0.6f, -0.3f, 1.2f}, {den, 0.0f, -den}}, QueryStatus::ok, true,
       {{-0.6f, -0.3f, 1.2f}, {1.0f, 0.0f, -1.0f}}},
      {"denormal diagonal direction", {o, diag * 0x1p-140f}, QueryStatus::ok, true, {o, diag}},
      {"huge direction along -z", {o, {0.0f, 0.0f, -big}}, QueryStatus::ok, true, {o, {0.0f, 0.0f, -1.0f}}},
      {"FLT_MAX-scaled diagonal direction", {o, diag * big * 0.25f}, QueryStatus::ok, true, {o, diag}, 16 * eps},
      {"direction with a denormal z", {o, {0.3f, 0.1f, -den}}, QueryStatus::parallel},
      {"direction parallel to the planes", {o, {1.0f, 0.0f, 0.0f}}, QueryStatus::parallel},
      {"denormal direction along +z", {o, {0.0f, 0.0f, den}}, QueryStatus::backward},
      {"all-denormal direction (+z)", {o, {den, den, den}}, QueryStatus::backward},
      {"origin at z = 1e30", {{0.25f, -0.5f, 1e30f}, {0.0f, 0.0f, -1.0f}}, QueryStatus::ok, true,
       {{0.25f, -0.5f, 2.0f}, {0.0f, 0.0f, -1.0f}}},
      {"origin at z = FLT_MAX", {{0.25f, -0.5f, big}, {0.0f, 0.0f, -1.0f}}, QueryStatus::ok, true,
       {{0.25f, -0.5f, 2.0f}, {0.0f, 0.0f, -1.0f}}},
      {"origin at z = -1e30 going up", {{0.25f, -0.5f, -1e30f}, {0.0f, 0.0f, 1.0f}}, QueryStatus::backward},
      {"denormal origin", {{den, -den, 2.0f}, {0.0f, 0.0f, -1.0f}}, QueryStatus::ok, true,
       {{0.0f, 0.0f, 2.0f}, {0.0f, 0.0f, -1.0f}}},
      {"origin at x = 1e30", {{1e30f, 0.0f, 2.0f}, {0.0f, 0.0f, -1.0f}}, QueryStatus::outside},
      {"origin at x = -FLT_MAX", {{-big, 0.0f, 2.0f}, glm::normalize(glm::vec3(1.0f, 0.0f, -1.0f))},
       QueryStatus::outside},
  };
}

/// Every hard ray of the unit slab: the flag table, NaN and infinities in each component of the
/// origin and direction, zero directions, ordinary rays with directions scaled from 2^-140 to
/// FLT_MAX, huge origins, and ordinary rays.
std::vector<Ray> extreme_rays(Rng& rng) {
  std::vector<Ray> rays;
  for (const FlagCase& f : flag_cases()) rays.push_back(f.ray);
  const Ray good{{0.2f, -0.3f, 2.0f}, glm::normalize(glm::vec3(-0.25f, 0.25f, -1.0f))};
  for (const Ray& r : non_finite_variants(good)) rays.push_back(r);
  rays.push_back({good.origin, glm::vec3(0.0f)});
  rays.push_back({good.origin, glm::vec3(-0.0f)});
  rays.push_back({{big, big, big}, -glm::normalize(glm::vec3(1.0f))});
  rays.push_back({{-big, big, -big}, glm::normalize(glm::vec3(1.0f, -1.0f, 1.0f))});
  for (int i = 0; i < 40; ++i) {
    const Ray r = ok_ray(rng);
    rays.push_back(r);
    for (const float k : {0x1p-140f, 1e-30f, 1e30f, big})
      if (r.direction * k != glm::vec3(0.0f)) rays.push_back({r.origin, r.direction * k});
    rays.push_back({r.origin * 1e30f, r.direction});
  }
  return rays;
}

/// Hard 4D coordinates: all components one hard value, each component of an ordinary point
/// replaced by each hard value, and random mixtures.
std::vector<glm::vec4> hard_coords(Rng& rng) {
  std::vector<glm::vec4> c;
  for (const float v : hard) c.push_back(glm::vec4(v));
  for (int k = 0; k < 4; ++k)
    for (const float v : hard) {
      glm::vec4 p(0.3f, 0.6f, 0.2f, 0.8f);
      p[k] = v;
      c.push_back(p);
    }
  for (int i = 0; i < 300; ++i) {
    glm::vec4 p;
    for (int k = 0; k < 4; ++k) p[k] = hard[rng.integer<std::size_t>(0, hard.size() - 1)];
    c.push_back(p);
  }
  return c;
}

/// Runs fn, expecting a lightslab::Error whose message holds `word`; prints it, or, given a log,
/// adds it there (for a summary line of many refusals).
template <class Fn>
void expect_refusal(const std::string& what, const char* word, Fn&& fn, std::vector<std::string>* log = nullptr) {
  try {
    fn();
    ADD_FAILURE() << what << ": accepted, expected a lightslab::Error naming '" << word << "'";
  } catch (const ls::Error& e) {
    if (log)
      log->push_back(e.what());
    else
      std::printf("[ measure  ] %s: refused: %s\n", what.c_str(), e.what());
    EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << what << ": " << e.what();
  }
}

/// "[ measure  ] what: N refused, e.g. 'first' ... 'last'".
void print_refusals(const std::string& what, const std::vector<std::string>& log) {
  std::printf("[ measure  ] %s: all %zu refused with an Error, e.g. '%s' ... '%s'\n", what.c_str(), log.size(),
              log.empty() ? "" : log.front().c_str(), log.empty() ? "" : log.back().c_str());
}

}  // namespace

// =============================================================================================
// TwoPlane (param/two_plane.hpp): coordinates are scale-free, so a slab from 1e-37 to 1e37 wide,
// 3 to 5 of its sizes away from the origin, round-trips decode -> encode within k epsilon; the
// jacobian is the nearest float to the true density (overflowing to infinity or underflowing to
// zero only where the true value is outside float's range), never NaN; rectangles too small or
// too large for float are refused; directions of any finite non-zero length encode as the line
// they stand for, and the flags are exact; decode is finite for any coordinates.
TEST(HardInputs, TwoPlaneAtEveryScaleAndWithExtremeRays) {
  Rng rng("HardInputs.TwoPlaneAtEveryScaleAndWithExtremeRays");
  SCOPED_TRACE(lightslab::test::seed_trace());

  for (const float s : {1e-37f, 1e-30f, 1e-18f, 1.0f, 1e18f, 1e30f, 1e37f}) {
    const ls::TwoPlane p = slab_at(s);
    double worst = 0.0, worst_unit = 0.0, worst_jac = 0.0;
    int beyond = 0;
    for (int i = 0; i < 200; ++i) {
      const glm::vec4 c(rng.uniformf(0.02f, 0.98f), rng.uniformf(0.02f, 0.98f), rng.uniformf(0.02f, 0.98f),
                        rng.uniformf(0.02f, 0.98f));
      const Ray r = p.decode(c);
      ASSERT_TRUE(finite(r.origin) && finite(r.direction)) << "scale " << s << " " << str(c) << ": " << str(r);
      worst_unit = std::max(worst_unit, unit_error(r.direction));
      const ls::Encoded<4> e = p.encode(r);
      ASSERT_EQ(e.status, QueryStatus::ok) << "scale " << s << " " << str(c) << ": " << str(r);
      for (int k = 0; k < 4; ++k) worst = std::max(worst, std::abs(double(e.coord[k]) - double(c[k])));
      const double want = jacobian_ref(p, c);
      const float j = p.jacobian(c);
      ASSERT_FALSE(std::isnan(j)) << "scale " << s << " " << str(c);
      if (want > double(big)) {
        EXPECT_EQ(j, inf) << "scale " << s;
        ++beyond;
      } else if (want < double(FLT_MIN)) {
        EXPECT_TRUE(j >= 0.0f && j <= FLT_MIN) << "scale " << s << ": " << j << " for " << want;
        ++beyond;
      } else {
        worst_jac = std::max(worst_jac, std::abs(double(j) / want - 1.0));
      }
    }
    std::printf("[ measure  ] TwoPlane decode/encode/jacobian: slab of side %g, %g from the origin, 200 points: "
                "worst coordinate error %.3g (bound %.3g), worst ||direction| - 1| %.3g (bound %.3g), jacobian "
                "relative error %.3g (bound %.3g; %d outside float's range, inf or below FLT_MIN as asserted)\n",
                2.0 * s, 6.2 * s, worst, 32 * eps, worst_unit, 4 * eps, worst_jac, 8 * eps, beyond);
    EXPECT_LE(worst, 32 * eps) << "scale " << s;
    EXPECT_LE(worst_unit, 4 * eps) << "scale " << s;
    EXPECT_LE(worst_jac, 8 * eps) << "scale " << s;
  }

  // Rectangles whose size or inverse size is not a finite float have no coordinates: refused;
  // so is a frame beyond float.
  for (const float s : {1e-40f, den, 2e38f, big})
    expect_refusal("TwoPlane constructor: (s,t) square [-" + str(s) + ", " + str(s) + "]^2", "TwoPlane", [&] {
      (void)ls::TwoPlane(ls::PlaneRect{1.0f, glm::vec2(-s), glm::vec2(s), {4, 4}},
                         ls::PlaneRect{0.0f, glm::vec2(-1.0f), glm::vec2(1.0f), {4, 4}});
    });
  expect_refusal("TwoPlane constructor: slab_at(FLT_MAX), frame origin beyond float", "TwoPlane", [&] { (void)slab_at(big); });

  // Directions scaled by 2^-140 (denormal) to FLT_MAX encode as the line they stand for: the
  // same coordinates as the exactly rescaled direction (a power of two away).
  {
    const ls::TwoPlane p = slab_at(1.0f);
    double worst = 0.0;
    int n = 0;
    for (int i = 0; i < 100; ++i) {
      const glm::vec4 c(rng.uniformf(0.1f, 0.9f), rng.uniformf(0.1f, 0.9f), rng.uniformf(0.1f, 0.9f),
                        rng.uniformf(0.1f, 0.9f));
      const Ray r = p.decode(c);
      for (const float k : {0x1p-140f, 0x1p-127f, 1e-30f, 1e30f, 1e38f, big}) {
        const Ray q{r.origin, r.direction * k};
        if (q.direction == glm::vec3(0.0f)) continue;
        const ls::Encoded<4> got = p.encode(q), want = p.encode(Ray{q.origin, rescaled(q.direction)});
        ASSERT_EQ(want.status, QueryStatus::ok) << str(q);
        ASSERT_EQ(got.status, want.status) << str(q) << ": " << ls::to_string(got.status);
        for (int d = 0; d < 4; ++d) worst = std::max(worst, std::abs(double(got.coord[d]) - double(want.coord[d])));
        ++n;
      }
    }
    char what[256];
    std::snprintf(what, sizeof what, "TwoPlane::encode: %d directions scaled by 2^-140 .. FLT_MAX: coordinates against the rescaled direction", n);
    EXPECT_TRUE(within_bound(what, worst, 16 * eps));
  }

  // Exact flags of the unit slab.
  const ls::TwoPlane p0 = unit_slab();
  int flagged = 0;
  for (const FlagCase& f : flag_cases()) {
    const ls::Encoded<4> e = p0.encode(f.ray);
    EXPECT_EQ(e.status, f.want) << f.what << ": " << str(f.ray) << " gave " << ls::to_string(e.status);
    ASSERT_TRUE(finite(e.coord)) << f.what;
    if (!ls::has_coordinates(e.status) && e.status != QueryStatus::backward) {
      EXPECT_EQ(e.coord, glm::vec4(0.0f)) << f.what;
    }
    if (f.has_twin) {
      const ls::Encoded<4> t = p0.encode(f.twin);
      ASSERT_EQ(t.status, QueryStatus::ok) << f.what;
      for (int d = 0; d < 4; ++d) EXPECT_LE(std::abs(double(e.coord[d]) - double(t.coord[d])), f.tol) << f.what << " coordinate " << d;
    }
    ++flagged;
  }
  // NaN and infinity anywhere: invalid, coordinates 0. Rays from FLT_MAX away whose intersections
  // overflow or lose every digit to rounding: any flag but invalid, finite coordinates.
  int invalid = 0;
  const Ray good{{0.2f, -0.3f, 2.0f}, glm::normalize(glm::vec3(-0.25f, 0.25f, -1.0f))};
  for (const Ray& r : non_finite_variants(good)) {
    const ls::Encoded<4> e = p0.encode(r);
    EXPECT_EQ(e.status, QueryStatus::invalid) << str(r);
    EXPECT_EQ(e.coord, glm::vec4(0.0f)) << str(r);
    ++invalid;
  }
  for (const Ray& r : {Ray{{big, big, big}, -glm::normalize(glm::vec3(1.0f))},
                       Ray{{-big, big, -big}, glm::normalize(glm::vec3(1.0f, -1.0f, 1.0f))}}) {
    const ls::Encoded<4> e = p0.encode(r);
    EXPECT_NE(e.status, QueryStatus::invalid) << str(r);
    EXPECT_TRUE(finite(e.coord)) << str(r);
  }
  std::printf("[ measure  ] TwoPlane::encode: %d denormal, huge and degenerate rays of the unit slab: every status as "
              "tabled, coordinates finite; %d rays with NaN or infinity in a component: invalid, coordinates 0\n",
              flagged, invalid);

  // The batch lookup (encode_grid_block + classify) equals the per-ray lookup bit for bit on all
  // of them, serial and parallel.
  {
    ls::LightField<ls::Rgb<float>, ls::TwoPlane> field(p0);
    field.fill_index([&](const auto&) { return ls::Rgb<float>{rng.uniformf(), rng.uniformf(), rng.uniformf()}; },
                     ls::Serial{});
    const std::vector<Ray> rays = extreme_rays(rng);
    std::vector<glm::vec3> single(rays.size()), serial(rays.size()), par(rays.size());
    std::vector<QueryStatus> st1(rays.size()), st2(rays.size()), st3(rays.size());
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const auto l = field.lookup(rays[i]);
      single[i] = l.value;
      st1[i] = l.status;
      ASSERT_EQ(l.status, p0.encode(rays[i]).status) << str(rays[i]);
      ASSERT_TRUE(finite(l.value)) << str(rays[i]);
    }
    field.lookup(std::span<const Ray>(rays), std::span(serial), std::span(st2), ls::Linear{}, ls::Serial{});
    field.lookup(std::span<const Ray>(rays), std::span(par), std::span(st3), ls::Linear{}, ls::Parallel{.threads = 2, .grain = 7});
    EXPECT_EQ(std::memcmp(single.data(), serial.data(), single.size() * sizeof(glm::vec3)), 0);
    EXPECT_EQ(std::memcmp(single.data(), par.data(), single.size() * sizeof(glm::vec3)), 0);
    EXPECT_EQ(st1, st2);
    EXPECT_EQ(st1, st3);
    std::printf("[ measure  ] LightField<Rgb<float>, TwoPlane>::lookup batch (serial, parallel): %zu extreme rays: "
                "values and statuses bit-identical to the per-ray lookup, all values finite\n",
                rays.size());
  }

  // decode and jacobian of any coordinates: NaN reads as 0, +-infinity as the edges 1 and 0
  // (as the samplers clamp), finite coordinates extrapolate; the direction is always a unit
  // vector, the origin never NaN (infinite only where the extrapolated point is beyond float).
  {
    const std::vector<glm::vec4> coords = hard_coords(rng);
    double worst = 0.0;
    int n = 0;
    auto clean = [](glm::vec4 c) {
      for (int k = 0; k < 4; ++k) c[k] = std::isnan(c[k]) ? 0.0f : (c[k] == inf ? 1.0f : (c[k] == -inf ? 0.0f : c[k]));
      return c;
    };
    const ls::TwoPlane slabs[] = {p0, slab_at(1e30f), slab_at(1e-30f)};
    for (const ls::TwoPlane& p : slabs) {
      for (const glm::vec4& c : coords) {
        const Ray r = p.decode(c);
        ASSERT_TRUE(finite(r.direction)) << str(c) << ": " << str(r);
        worst = std::max(worst, unit_error(r.direction));
        ASSERT_TRUE(no_nan(r.origin)) << str(c) << ": " << str(r);
        const Ray twin = p.decode(clean(c));
        EXPECT_TRUE(same_bits(r, twin)) << str(c) << ": " << str(r) << " against " << str(twin);
        // finite on the unit slab; on the 1e30 slab the density (about 1e60) overflows to inf
        const float j = p.jacobian(c);
        EXPECT_TRUE(j >= 0.0f && (std::isfinite(j) || &p != &slabs[0])) << str(c) << ": " << j;
        ++n;
      }
    }
    char what[256];
    std::snprintf(what, sizeof what, "TwoPlane::decode/jacobian: %d hard coordinates on slabs of side 2, 2e30, 2e-30: ||direction| - 1| (origins never NaN, jacobian never NaN, finite on the unit slab)", n);
    EXPECT_TRUE(within_bound(what, worst, 4 * eps));
  }
}

// =============================================================================================
// The six environment-map parameterizations (param/*.hpp) and their lookups (backend/seam.hpp):
// encode is exactly scale-invariant from 2^-149 to FLT_MAX (the direction's bits decide, not its
// length), mixtures of denormal and huge components encode finite coordinates of the right
// direction, NaN and infinity give invalid with coordinates 0, decode and jacobian are finite for
// any coordinates, and filtered lookups at any coordinates stay inside the map's values.
namespace {

template <class P>
void check_env(const P& p, const std::vector<glm::vec3>& dirs, Rng& rng) {
  const std::string name(ls::env_param_name<P>);
  SCOPED_TRACE(name);
  // scale invariance, bit for bit
  int scaled = 0;
  for (const glm::vec3& d : dirs)
    for (const float k : {0x1p-149f, 0x1p-140f, 1e-30f, 1e30f, 1e38f, big}) {
      const glm::vec3 q = d * k;
      if (q == glm::vec3(0.0f)) continue;
      const ls::Encoded<2> got = p.encode(q), want = p.encode(rescaled(q));
      ASSERT_NE(want.status, QueryStatus::invalid) << str(q);
      ASSERT_EQ(got.status, want.status) << str(q);
      ASSERT_TRUE(same_bits(got.coord, want.coord)) << str(q) << ": " << str(got.coord) << " against " << str(want.coord);
      ++scaled;
    }
  // mixtures of huge, denormal and ordinary components
  double worst_angle = 0.0;
  const std::vector<glm::vec3> mixed = {{big, den, 1.0f},         {-den, -big, 1e-40f},  {1e-40f, -1e-40f, -1e38f},
                                        {big, big, big},          {-den, den, -den},     {1e30f, -big, 1e-40f},
                                        {FLT_MIN, -1e-40f, 3e-39f}, {0.0f, -0.0f, -den}, {-big, 0.0f, big}};
  for (const glm::vec3& q : mixed) {
    const ls::Encoded<2> e = p.encode(q);
    ASSERT_NE(e.status, QueryStatus::invalid) << str(q);
    ASSERT_TRUE(finite(e.coord) && e.coord.x >= 0.0f && e.coord.x <= 1.0f && e.coord.y >= 0.0f && e.coord.y <= 1.0f)
        << str(q) << ": " << str(e.coord);
    if (e.status == QueryStatus::ok) {
      const glm::dvec3 back(p.decode(e.coord));
      worst_angle = std::max(worst_angle, std::acos(std::clamp(glm::dot(back, unit_d(q)), -1.0, 1.0)));
    }
  }
  // NaN and infinity in each component, zero vectors: invalid, coordinates 0
  int invalid = 0;
  for (int k = 0; k < 3; ++k)
    for (const float v : {nan_, -nan_, inf, -inf}) {
      glm::vec3 q(0.3f, -0.5f, 0.8f);
      q[k] = v;
      const ls::Encoded<2> e = p.encode(q);
      EXPECT_EQ(e.status, QueryStatus::invalid) << str(q);
      EXPECT_EQ(e.coord, glm::vec2(0.0f)) << str(q);
      ++invalid;
    }
  // decode and jacobian of any coordinates
  double worst_unit = 0.0;
  std::vector<glm::vec2> coords;
  for (const float x : hard)
    for (const float y : hard) coords.push_back({x, y});
  for (const glm::vec2& c : coords) {
    const glm::vec3 d = p.decode(c);
    ASSERT_TRUE(finite(d)) << str(c);
    worst_unit = std::max(worst_unit, unit_error(d));
    const float j = p.jacobian(c);
    ASSERT_TRUE(std::isfinite(j) && j >= 0.0f) << str(c) << ": " << j;
  }
  // lookups: a map of values in [0, 1]; bad directions look up nothing, scaled ones the same as
  // unit ones, any coordinates stay inside [0, 1] (linear and nearest, batch == single)
  ls::EnvironmentMap<P> env(p);
  env.fill([](const glm::vec3& d) { return 0.5f + 0.5f * d; }, ls::Serial{});
  for (int k = 0; k < 3; ++k)
    for (const float v : {nan_, inf}) {
      glm::vec3 q(0.3f, -0.5f, 0.8f);
      q[k] = v;
      const auto l = env.lookup(q);
      EXPECT_EQ(l.status, QueryStatus::invalid);
      EXPECT_EQ(l.value, glm::vec3(0.0f));
      EXPECT_EQ(env.nearest_sample(q).status, QueryStatus::invalid);
    }
  for (const glm::vec3& d : dirs)
    for (const float k : {0x1p-140f, big}) {
      const glm::vec3 q = d * k;
      if (q == glm::vec3(0.0f)) continue;
      const auto a = env.lookup(q), b = env.lookup(rescaled(q));
      ASSERT_EQ(a.status, b.status);
      ASSERT_TRUE(same_bits(a.value, b.value)) << str(q);
    }
  std::vector<glm::vec3> lin(coords.size()), near(coords.size());
  env.lookup_coords(std::span<const glm::vec2>(coords), std::span(lin), ls::Linear{}, ls::Serial{});
  env.lookup_coords(std::span<const glm::vec2>(coords), std::span(near), ls::Nearest{}, ls::Parallel{.threads = 2, .grain = 5});
  float lo = 1.0f, hi = 0.0f;
  for (std::size_t i = 0; i < coords.size(); ++i) {
    ASSERT_TRUE(same_bits(lin[i], env.at_coord(coords[i]))) << str(coords[i]);
    ASSERT_TRUE(same_bits(near[i], env.at_coord(coords[i], ls::Nearest{}))) << str(coords[i]);
    for (const glm::vec3& v : {lin[i], near[i]})
      for (int c = 0; c < 3; ++c) {
        ASSERT_TRUE(v[c] >= -1e-6f && v[c] <= 1.0f + 1e-6f) << str(coords[i]) << ": " << str(v);
        lo = std::min(lo, v[c]);
        hi = std::max(hi, v[c]);
      }
  }
  (void)rng;
  std::printf("[ measure  ] %s encode/decode/jacobian/lookup: %d directions scaled by 2^-149 .. FLT_MAX: coordinates "
              "bit-identical to the rescaled direction's; %zu mixtures of huge and denormal components: finite, round "
              "trip within %.3g rad (bound 2e-3); %d with NaN or infinity: invalid, coordinates 0; %zu hard coordinates: "
              "decode ||d| - 1| %.3g (bound 1e-6), jacobian finite, lookups in [%g, %g] (bound [0, 1])\n",
              name.c_str(), scaled, mixed.size(), worst_angle, invalid, coords.size(), worst_unit, lo, hi);
  EXPECT_LE(worst_angle, 2e-3);
  EXPECT_LE(worst_unit, 1e-6);
}

}  // namespace

TEST(HardInputs, EnvironmentMapsAtTinyHugeAndNonFiniteInput) {
  Rng rng("HardInputs.EnvironmentMapsAtTinyHugeAndNonFiniteInput");
  SCOPED_TRACE(lightslab::test::seed_trace());
  std::vector<glm::vec3> dirs;
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      for (int z = -1; z <= 1; ++z)
        if (x || y || z) dirs.push_back(glm::normalize(glm::vec3(float(x), float(y), float(z))));
  for (int i = 0; i < 40; ++i) {
    const glm::vec3 v(rng.uniformf(-1, 1), rng.uniformf(-1, 1), rng.uniformf(-1, 1));
    if (glm::length(v) > 0.1f) dirs.push_back(glm::normalize(v));
  }
  check_env(ls::LatLong(16, 8), dirs, rng);
  check_env(ls::SphereMap(8, 8), dirs, rng);
  check_env(ls::Parabolic(8, 8), dirs, rng);
  check_env(ls::DualParaboloid(16, 8), dirs, rng);
  check_env(ls::CubeMap(48, 8), dirs, rng);
  check_env(ls::Octahedral(8, 8), dirs, rng);
}

// =============================================================================================
// SlabAtlas (param/slab_atlas.hpp) and slab fitting (param/slab_fit.hpp).
TEST(HardInputs, SlabAtlasAndSlabFitting) {
  Rng rng("HardInputs.SlabAtlasAndSlabFitting");
  SCOPED_TRACE(lightslab::test::seed_trace());
  const auto box = ls::fit_box_slabs(ls::Sphere{{0, 0, 0}, 1.0f}, {4, 4}, {8, 8});
  const ls::SlabAtlas atlas(std::vector<ls::TwoPlane>(box.begin(), box.end()));

  // Rays of any direction length: the same band and coordinates as the rescaled direction.
  double worst = 0.0;
  int n = 0;
  for (int i = 0; i < 60; ++i) {
    glm::vec3 o;
    do o = glm::vec3(rng.uniformf(-1, 1), rng.uniformf(-1, 1), rng.uniformf(-1, 1));
    while (!(glm::length(o) > 0.2f && glm::length(o) < 1.0f));
    const glm::vec3 t(rng.uniformf(-0.5f, 0.5f), rng.uniformf(-0.5f, 0.5f), rng.uniformf(-0.5f, 0.5f));
    const glm::vec3 origin = 3.0f * glm::normalize(o);
    const glm::vec3 d = glm::normalize(t - origin);
    for (const float k : {0x1p-140f, 1e-30f, 1.0f, 1e30f, big}) {
      const Ray q{origin, d * k};
      const ls::Encoded<4> got = atlas.encode(q), want = atlas.encode(Ray{origin, rescaled(q.direction)});
      ASSERT_EQ(got.status, QueryStatus::ok) << str(q);
      ASSERT_EQ(atlas.band_of(got.coord), atlas.band_of(want.coord)) << str(q);
      for (int c = 0; c < 4; ++c) worst = std::max(worst, std::abs(double(got.coord[c]) - double(want.coord[c])));
      ++n;
    }
  }
  char what[256];
  std::snprintf(what, sizeof what, "SlabAtlas::encode: %d rays with directions scaled by 2^-140 .. FLT_MAX: coordinates against the rescaled direction", n);
  EXPECT_TRUE(within_bound(what, worst, 16 * eps));

  // NaN and infinity in a ray: invalid, coordinates 0.
  int invalid = 0;
  for (const Ray& r : non_finite_variants(Ray{{3.0f, 0.1f, 0.2f}, {-1.0f, 0.0f, 0.0f}})) {
    const ls::Encoded<4> e = atlas.encode(r);
    EXPECT_EQ(e.status, QueryStatus::invalid) << str(r);
    EXPECT_EQ(e.coord, glm::vec4(0.0f)) << str(r);
    ++invalid;
  }
  for (int k = 0; k < 3; ++k)
    for (const float v : {nan_, -nan_, inf, -inf}) {
      glm::vec3 dir(0.1f, 0.2f, 0.3f);
      dir[k] = v;
      EXPECT_EQ(atlas.encode_fallback(dir).status, QueryStatus::invalid);
    }

  // Any atlas coordinates: a valid band, slab-local s in [0, 1], a decoded ray with a unit
  // direction and no NaN, to_atlas inside [0, 1].
  const std::vector<glm::vec4> coords = hard_coords(rng);
  double worst_unit = 0.0;
  for (const glm::vec4& c : coords) {
    const std::size_t b = atlas.band_of(c);
    ASSERT_LE(b, atlas.fallback_band()) << str(c);
    if (b < atlas.slab_count()) {
      const glm::vec4 l = atlas.local(c, b);
      ASSERT_TRUE(l.z >= 0.0f && l.z <= 1.0f) << str(c) << ": local " << str(l);
    }
    const Ray r = atlas.decode(c);
    ASSERT_TRUE(finite(r.direction) && no_nan(r.origin)) << str(c) << ": " << str(r);
    worst_unit = std::max(worst_unit, unit_error(r.direction));
    const glm::vec3 f = atlas.fallback_direction(c);
    ASSERT_TRUE(finite(f)) << str(c);
    for (std::size_t k = 0; k < atlas.slab_count(); ++k) {
      const glm::vec4 a = atlas.to_atlas(k, c);
      ASSERT_TRUE(a.z >= 0.0f && a.z <= 1.0f) << str(c) << ": slab " << k << " " << str(a);
    }
  }
  std::printf("[ measure  ] SlabAtlas encode/band_of/local/decode/to_atlas: %d rays with NaN or infinity: invalid, "
              "coordinates 0; %zu hard atlas coordinates: bands in [0, %zu], local s and to_atlas s' in [0, 1], "
              "decoded ||direction| - 1| %.3g (bound %.3g), no NaN\n",
              invalid, coords.size(), atlas.fallback_band(), worst_unit, 4 * eps);
  EXPECT_LE(worst_unit, 4 * eps);

  // Slab fitting: axes of any finite non-zero length give the unit axis's frame; NaN, infinity,
  // zero and sizes beyond float are refused with the function's name.
  const ls::Sphere unit{{0, 0, 0}, 1.0f};
  double worst_axis = 0.0;
  int axes = 0;
  for (const glm::vec3& a : {glm::vec3(0, 0, 1e-40f), glm::vec3(0, 0, den), glm::vec3(0, 0, 1e30f), glm::vec3(0, 0, big),
                             glm::vec3(big, big, big), glm::vec3(den, den, den), glm::vec3(-1e-40f, 3e-39f, 1e-40f),
                             glm::vec3(-big, 1e30f, 1.0f)}) {
    const ls::Frame f = ls::frame_for_axis(a);
    const glm::dvec3 z = unit_d(rescaled(a));
    worst_axis = std::max({worst_axis, glm::length(glm::dvec3(f.z) - z), std::abs(glm::dot(glm::dvec3(f.x), glm::dvec3(f.y))),
                           unit_error(f.x), unit_error(f.y)});
    const ls::TwoPlane s = ls::fit_slab(unit, a);
    worst_axis = std::max(worst_axis, glm::length(glm::dvec3(s.frame().z) - z));
    ++axes;
  }
  std::snprintf(what, sizeof what, "frame_for_axis/fit_slab: %d axes of denormal to FLT_MAX length: frame error against the unit axis", axes);
  EXPECT_TRUE(within_bound(what, worst_axis, 4 * eps));
  std::vector<std::string> refused;
  for (const glm::vec3& a : {glm::vec3(nan_, 0, 1), glm::vec3(0, inf, 1), glm::vec3(0, 0, -inf), glm::vec3(0.0f), glm::vec3(-0.0f)})
    expect_refusal("fit_slab: axis " + str(a), "frame_for_axis", [&] { (void)ls::fit_slab(unit, a); }, &refused);
  print_refusals("fit_slab/frame_for_axis: axes with NaN or infinity, zero axes", refused);
  refused.clear();
  for (const glm::vec3& c : {glm::vec3(nan_, 0, 0), glm::vec3(0, -inf, 0), glm::vec3(0, 0, -nan_)})
    expect_refusal("fit_slab: bounding sphere centre " + str(c), "fit_slab", [&] { (void)ls::fit_slab({c, 1.0f}, {0, 0, 1}); }, &refused);
  for (const float r : {nan_, inf, -1e-40f, 1e38f, big})
    expect_refusal("fit_slab: bounding sphere radius " + str(r), "fit_slab", [&] { (void)ls::fit_slab({{0, 0, 0}, r}, {0, 0, 1}); }, &refused);
  for (const float h : {nan_, inf, -den, 0.0f})
    expect_refusal("fit_slab: half angle " + str(h), "fit_slab", [&] { (void)ls::fit_slab(unit, {0, 0, 1}, h); }, &refused);
  print_refusals("fit_slab: centres with NaN or infinity, radii NaN, inf, -1e-40, 1e38 (rectangles beyond float), FLT_MAX, half angles NaN, inf, -denorm, 0", refused);
  // Denormal sizes that still give representable rectangles are fine: a denormal half angle
  // (the cylinder of rays along the axis) and a denormal eye region of a view slab.
  {
    const ls::TwoPlane s = ls::fit_slab(unit, {0, 0, 1}, 1e-40f);
    EXPECT_EQ(s.encode(Ray{{0.1f, 0.2f, 5.0f}, {0, 0, -1}}).status, QueryStatus::ok);
    const ls::TwoPlane v = ls::fit_view_slab(unit, {0, 0, 3.6f}, 1e-40f, {4, 4}, {8, 8});
    EXPECT_EQ(v.encode(Ray{{0, 0, 3.6f}, {0, 0, -1}}).status, QueryStatus::ok);
  }
  // A view slab for eyes 1e30 or FLT_MAX away: either a slab that holds the ray from its eye
  // centre to the object's, or a refusal naming fit_view_slab; never a slab of NaN.
  for (const float far : {1e30f, 1e38f, big}) {
    try {
      const ls::TwoPlane v = ls::fit_view_slab(unit, {0, 0, far}, 0.5f, {4, 4}, {8, 8});
      const ls::Encoded<4> e = v.encode(Ray{{0, 0, far}, {0, 0, -1}});
      EXPECT_EQ(e.status, QueryStatus::ok) << far;
      std::printf("[ measure  ] fit_view_slab: eye centre %g away: a slab whose centre ray encodes %s at %s\n",
                  double(far), ls::to_string(e.status), str(e.coord).c_str());
    } catch (const ls::Error& e) {
      std::printf("[ measure  ] fit_view_slab: eye centre %g away: refused: %s\n", double(far), e.what());
      EXPECT_NE(std::string(e.what()).find("fit_view_slab"), std::string::npos) << e.what();
    }
  }
}

// =============================================================================================
// Samples over the four storage scalars (sample/*.hpp, core/half.hpp, core/unorm.hpp): each
// scalar's documented contract for every hard value; directions, normals and mirror directions
// decode to a unit vector or to zero, never NaN (huge finite components normalized, not zeroed);
// the other channels are stored as the scalar stores them (float and half keep NaN, unorm clamps
// it to 0); a coverage that is NaN, not positive or infinite decodes as no coverage, and a tiny
// coverage never turns the value into NaN or infinity.
namespace {

template <class T>
float round_trip(float x) {
  return ls::scalar_traits<T>::to_float(ls::scalar_traits<T>::from_float(x));
}

template <class T>
::testing::AssertionResult scalar_contract(float x) {
  using tr = ls::scalar_traits<T>;
  const float y = round_trip<T>(x);
  auto fail = [&] { return ::testing::AssertionFailure() << tr::name << "(" << x << ") -> " << y; };
  if constexpr (std::is_same_v<T, float>) {
    if (!same_bits(x, y)) return fail();
  } else if constexpr (std::is_same_v<T, ls::Half>) {
    const float a = std::abs(x);
    if (std::isnan(x)) {
      if (!std::isnan(y)) return fail();
    } else if (a >= 65520.0f) {
      if (!(std::isinf(y) && std::signbit(y) == std::signbit(x))) return fail();
    } else if (a <= 0x1p-25f) {
      if (!(y == 0.0f && std::signbit(y) == std::signbit(x))) return fail();
    } else if (!(std::abs(y - x) <= tr::max_error(x))) {
      return fail();
    }
  } else {
    if (!(y >= 0.0f && y <= 1.0f)) return fail();
    if (!(x > 0.0f) && y != 0.0f) return fail();
    if (x >= 1.0f && y != 1.0f) return fail();
    if (x > 0.0f && x < 1.0f && !(std::abs(y - x) <= tr::max_error(x))) return fail();
  }
  return ::testing::AssertionSuccess();
}

::testing::AssertionResult unit_or_zero(const glm::vec3& d) {
  if (d == glm::vec3(0.0f) || (finite(d) && unit_error(d) <= 4 * eps)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "decoded " << str(d) << ", neither zero nor unit";
}

/// The direction-like channels of a decoded value.
glm::vec3 direction_of(const glm::vec3& v) { return v; }
glm::vec3 direction_of(const ls::ReflectionValue& v) { return v.direction; }
glm::vec3 direction_of(const ls::SurfaceValue& v) { return v.normal; }

/// Direction-like sample S over scalar T: every triple of hard components.
template <class S, class T>
void check_direction_sample(const char* name) {
  using tr = ls::sample_traits<S>;
  int n = 0, zeros = 0, normalized = 0;
  double worst = 0.0, worst_dir = 0.0;
  for (const float x : hard)
    for (const float y : hard)
      for (const float z : hard) {
        const glm::vec3 v(x, y, z);
        typename tr::value_type in{};
        if constexpr (std::is_same_v<typename tr::value_type, glm::vec3>) in = v;
        else if constexpr (std::is_same_v<typename tr::value_type, ls::ReflectionValue>) in = {v, x};
        else in = {v, z};
        const auto out = tr::decode(tr::load(tr::encode(in)));
        const glm::vec3 d = direction_of(out);
        ASSERT_TRUE(unit_or_zero(d)) << name << " " << str(v);
        if (d == glm::vec3(0.0f)) {
          ++zeros;
        } else {
          worst = std::max(worst, unit_error(d));
        }
        // Float storage keeps every finite vector: one clearly longer than zero decodes to its
        // own direction, however huge its components.
        if constexpr (std::is_same_v<T, float>) {
          const float m = std::max({std::abs(x), std::abs(y), std::abs(z)});
          if (finite(v) && m >= 1e-14f) {
            worst_dir = std::max(worst_dir, glm::length(glm::dvec3(d) - unit_d(rescaled(v))));
            ++normalized;
          }
        }
        // The other channel: stored as the scalar stores it.
        if constexpr (std::is_same_v<typename tr::value_type, ls::ReflectionValue>) {
          if constexpr (ls::scalar_traits<T>::normalized) {
            ASSERT_TRUE(out.fresnel >= -1.0f && out.fresnel <= 1.0f) << name << " f " << x << " -> " << out.fresnel;
          } else {
            ASSERT_TRUE(same_bits(out.fresnel, round_trip<T>(x))) << name << " f " << x << " -> " << out.fresnel;
          }
        }
        if constexpr (std::is_same_v<typename tr::value_type, ls::SurfaceValue>) {
          ASSERT_TRUE(same_bits(out.distance, round_trip<T>(z))) << name << " d " << z << " -> " << out.distance;
        }
        ++n;
      }
  std::printf("[ measure  ] %s encode/decode: %d triples of hard components: every direction unit (worst ||d| - 1| "
              "%.3g, bound %.3g) or zero (%d zeros)%s\n",
              name, n, worst, 4 * eps, zeros,
              std::is_same_v<T, float> ? (", finite vectors longer than 1e-14 along themselves (worst error " +
                                          str(float(worst_dir)) + ", bound " + str(float(4 * eps)) + ", " +
                                          std::to_string(normalized) + " cases)")
                                             .c_str()
                                       : "");
  EXPECT_LE(worst_dir, 4 * eps) << name;
}

/// Channels stored as they are (Rgb, TexCoord2, Ray4): decoded == the scalar's round trip, bit for bit.
template <class S, class T>
void check_plain_sample(const char* name) {
  using tr = ls::sample_traits<S>;
  constexpr std::size_t N = tr::channels;
  int n = 0;
  for (const float x : hard)
    for (const float y : hard) {
      ls::Accum<N> a{};
      for (std::size_t c = 0; c < N; ++c) a[c] = c % 2 ? y : x;
      typename tr::value_type in{};
      for (std::size_t c = 0; c < N; ++c) in[static_cast<int>(c)] = a[c];
      const auto out = tr::decode(tr::load(tr::encode(in)));
      for (std::size_t c = 0; c < N; ++c)
        ASSERT_TRUE(same_bits(out[static_cast<int>(c)], round_trip<T>(a[c])))
            << name << " channel " << c << ": " << a[c] << " -> " << out[static_cast<int>(c)];
      ++n;
    }
  std::printf("[ measure  ] %s encode/decode: %d pairs of hard channel values: every channel stored as %s stores it, "
              "bit for bit\n",
              name, n, ls::scalar_traits<T>::name);
}

/// Covered<S>: encode clamps the coverage to [0, 1] (NaN to 0); a filtered accumulator whose
/// coverage is NaN, not positive or infinite decodes as no coverage; any coverage in (0, 1],
/// denormal ones included, gives a finite value.
template <class S>
void check_covered(const char* name, const ls::sample_value_t<S>& value) {
  using C = ls::Covered<S>;
  using tr = ls::sample_traits<C>;
  using T = typename tr::scalar_type;
  constexpr std::size_t N = ls::sample_traits<S>::channels;
  auto value_ok = [&](const ls::sample_value_t<S>& v) {
    if constexpr (requires { ls::sample_traits<S>::zero_length; })
      return bool(unit_or_zero(v));
    else
      return finite(v);
  };
  int none = 0, kept = 0, raw = 0;
  for (const float c : hard) {
    const auto out = tr::decode(tr::load(tr::encode({value, c})));
    const float stored = round_trip<T>(std::isnan(c) ? 0.0f : std::clamp(c, 0.0f, 1.0f));
    if (!(stored > 0.0f)) {
      ASSERT_EQ(out.coverage, 0.0f) << name << " coverage " << c;
      ASSERT_TRUE(out.value == ls::sample_value_t<S>{}) << name << " coverage " << c;
      ++none;
    } else {
      ASSERT_TRUE(same_bits(out.coverage, stored)) << name << " coverage " << c << " -> " << out.coverage;
      ASSERT_TRUE(value_ok(out.value)) << name << " coverage " << c << ": " << str(out.value);
      ++kept;
    }
    // the accumulator of a lookup, premultiplied, with this coverage
    if (c > 1.0f && std::isfinite(c)) continue;
    const auto a = ls::sample_traits<S>::load(ls::sample_traits<S>::encode(value));
    ls::Accum<N + 1> acc{};
    for (std::size_t i = 0; i < N; ++i) acc[i] = a[i] * c;
    acc[N] = c;
    const auto d = tr::decode(acc);
    if (!(c > 0.0f) || std::isinf(c)) {
      ASSERT_EQ(d.coverage, 0.0f) << name << " accumulated coverage " << c;
      ASSERT_TRUE(d.value == ls::sample_value_t<S>{}) << name << " accumulated coverage " << c;
    } else {
      ASSERT_TRUE(same_bits(d.coverage, c)) << name;
      ASSERT_TRUE(value_ok(d.value)) << name << " accumulated coverage " << c << ": " << str(d.value);
    }
    ++raw;
  }
  std::printf("[ measure  ] %s encode/decode: %zu hard coverages: encoded clamped to [0, 1], %d decode as no coverage, "
              "%d keep their coverage with a finite value; %d accumulators (coverage NaN, +-inf, denormal .. 1): no "
              "coverage or a finite value\n",
              name, hard.size(), none, kept, raw);
}

}  // namespace

TEST(HardInputs, SampleCodecsOverEveryScalar) {
  int values = 0;
  for (const float x : hard) {
    ASSERT_TRUE(scalar_contract<float>(x));
    ASSERT_TRUE(scalar_contract<ls::Half>(x));
    ASSERT_TRUE(scalar_contract<ls::Unorm8>(x));
    ASSERT_TRUE(scalar_contract<ls::Unorm16>(x));
    ++values;
  }
  // Half's edges: 65504 is the largest half, 65520 rounds to infinity, 2^-24 the smallest subnormal.
  for (const float x : {65504.0f, 65519.99f, 65520.0f, -65520.0f, 0x1p-24f, 0x1p-25f, 0x1.000002p-25f, -0x1p-24f}) {
    ASSERT_TRUE(scalar_contract<ls::Half>(x));
    ++values;
  }
  std::printf("[ measure  ] scalar_traits<float, half, unorm8, unorm16> round trips: %d hard values: each as documented "
              "(float exact, half NaN kept / overflow to inf / below 2^-25 to zero / else within half an ulp, unorm "
              "in [0, 1] with NaN to 0)\n",
              values);

  check_direction_sample<ls::Direction3<float>, float>("Direction3<float>");
  check_direction_sample<ls::Direction3<ls::Half>, ls::Half>("Direction3<half>");
  check_direction_sample<ls::Direction3<ls::Unorm8>, ls::Unorm8>("Direction3<unorm8>");
  check_direction_sample<ls::Direction3<ls::Unorm16>, ls::Unorm16>("Direction3<unorm16>");
  check_direction_sample<ls::Reflection<float>, float>("Reflection<float>");
  check_direction_sample<ls::Reflection<ls::Half>, ls::Half>("Reflection<half>");
  check_direction_sample<ls::Reflection<ls::Unorm8>, ls::Unorm8>("Reflection<unorm8>");
  check_direction_sample<ls::Reflection<ls::Unorm16>, ls::Unorm16>("Reflection<unorm16>");
  check_direction_sample<ls::Surface<float>, float>("Surface<float>");
  check_direction_sample<ls::Surface<ls::Half>, ls::Half>("Surface<half>");

  check_plain_sample<ls::Rgb<float>, float>("Rgb<float>");
  check_plain_sample<ls::Rgb<ls::Half>, ls::Half>("Rgb<half>");
  check_plain_sample<ls::Rgb<ls::Unorm8>, ls::Unorm8>("Rgb<unorm8>");
  check_plain_sample<ls::TexCoord2<float>, float>("TexCoord2<float>");
  check_plain_sample<ls::TexCoord2<ls::Half>, ls::Half>("TexCoord2<half>");
  check_plain_sample<ls::TexCoord2<ls::Unorm16>, ls::Unorm16>("TexCoord2<unorm16>");
  check_plain_sample<ls::Ray4<float>, float>("Ray4<float>");
  check_plain_sample<ls::Ray4<ls::Half>, ls::Half>("Ray4<half>");
  check_plain_sample<ls::Ray4<ls::Unorm8>, ls::Unorm8>("Ray4<unorm8>");

  check_covered<ls::TexCoord2<float>>("Covered<TexCoord2<float>>", glm::vec2(0.25f, 0.75f));
  check_covered<ls::Rgb<float>>("Covered<Rgb<float>>", glm::vec3(0.5f, 2.0f, 1e30f));
  check_covered<ls::Rgb<ls::Half>>("Covered<Rgb<half>>", glm::vec3(0.5f, 2.0f, 100.0f));
  check_covered<ls::Direction3<float>>("Covered<Direction3<float>>", glm::normalize(glm::vec3(1, -2, 3)));
  check_covered<ls::Direction3<ls::Unorm8>>("Covered<Direction3<unorm8>>", glm::normalize(glm::vec3(1, -2, 3)));
}

// =============================================================================================
// LightField lookups (field/light_field.hpp, backend/cpu.hpp, backend/reconstruct.hpp,
// field/taps.hpp) and Vq storage (backend/vq.hpp) with the extreme rays and coordinates: values
// stay inside the range of the stored samples (coverage in [0, 1], directions unit or zero),
// batch == single bit for bit, visit_taps' weights sum to 1, a Vq field equals its decompressed
// copy bit for bit, and a coverage interpolated down to 1e-40 still decodes its sample's value.
namespace {

template <class Field, class Bounded>
void check_field(const char* name, const Field& f, const std::vector<Ray>& rays, const std::vector<glm::vec4>& coords,
                 Bounded&& bounded) {
  SCOPED_TRACE(name);
  using V = typename Field::value_type;
  const std::size_t n = rays.size();
  std::vector<V> single(n), nearest(n), serial(n), par(n), near_batch(n);
  std::vector<QueryStatus> st(n), st_serial(n), st_par(n);
  int taps_checked = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto l = f.lookup(rays[i]);
    single[i] = l.value;
    st[i] = l.status;
    ASSERT_TRUE(bounded(l.value)) << str(rays[i]);
    nearest[i] = f.lookup(rays[i], ls::Nearest{}).value;
    ASSERT_TRUE(bounded(nearest[i])) << str(rays[i]);
    EXPECT_EQ(f.nearest_sample(rays[i]).status, l.status) << str(rays[i]);
    double wsum = 0.0;
    int taps = 0;
    const QueryStatus vs = ls::visit_taps(f, rays[i], [&](const auto&, float w) {
      EXPECT_TRUE(w >= 0.0f && w <= 1.0f) << str(rays[i]) << ": weight " << w;
      wsum += w;
      ++taps;
    });
    EXPECT_EQ(vs, l.status) << str(rays[i]);
    if (ls::has_coordinates(vs)) {
      EXPECT_EQ(taps, 16);
      EXPECT_NEAR(wsum, 1.0, 1e-5) << str(rays[i]);
      ++taps_checked;
    } else {
      EXPECT_EQ(taps, 0);
    }
  }
  f.lookup(std::span<const Ray>(rays), std::span(serial), std::span(st_serial), ls::Linear{}, ls::Serial{});
  f.lookup(std::span<const Ray>(rays), std::span(par), std::span(st_par), ls::Linear{}, ls::Parallel{.threads = 2, .grain = 5});
  f.lookup(std::span<const Ray>(rays), std::span(near_batch), {}, ls::Nearest{}, ls::Serial{});
  EXPECT_EQ(std::memcmp(single.data(), serial.data(), n * sizeof(V)), 0);
  EXPECT_EQ(std::memcmp(single.data(), par.data(), n * sizeof(V)), 0);
  EXPECT_EQ(std::memcmp(nearest.data(), near_batch.data(), n * sizeof(V)), 0);
  EXPECT_EQ(st, st_serial);
  EXPECT_EQ(st, st_par);
  std::vector<V> lin(coords.size()), near(coords.size());
  f.lookup_coords(std::span<const glm::vec4>(coords), std::span(lin), ls::Linear{}, ls::Parallel{.threads = 2, .grain = 7});
  f.lookup_coords(std::span<const glm::vec4>(coords), std::span(near), ls::Nearest{}, ls::Serial{});
  for (std::size_t i = 0; i < coords.size(); ++i) {
    ASSERT_TRUE(bounded(lin[i])) << str(coords[i]);
    ASSERT_TRUE(bounded(near[i])) << str(coords[i]);
    ASSERT_TRUE(same_bits(lin[i], f.at_coord(coords[i]))) << str(coords[i]);
    ASSERT_TRUE(same_bits(near[i], f.at_coord(coords[i], ls::Nearest{}))) << str(coords[i]);
  }
  std::printf("[ measure  ] %s lookup/nearest_sample/visit_taps/lookup_coords: %zu extreme rays (%d with coordinates, "
              "taps summing to 1 within 1e-5) and %zu hard coordinates: every value in the stored range, batch == "
              "single bit for bit\n",
              name, n, taps_checked, coords.size());
}

bool in01(float x, float tol = 1e-5f) { return x >= -tol && x <= 1.0f + tol; }

template <class S>
S random_sample(Rng& rng) {
  using tr = ls::sample_traits<S>;
  ls::Accum<tr::channels> a{};
  for (auto& x : a) x = rng.uniformf(0.0f, 1.0f);
  if constexpr (tr::has_coverage) a[tr::channels - 1] = rng.coin(0.6) ? 1.0f : 0.0f;
  return tr::store(a);
}

}  // namespace

TEST(HardInputs, FieldAndVqLookupsWithExtremeRaysAndCoordinates) {
  Rng rng("HardInputs.FieldAndVqLookupsWithExtremeRaysAndCoordinates");
  SCOPED_TRACE(lightslab::test::seed_trace());
  const ls::TwoPlane p0 = unit_slab();
  const std::vector<Ray> rays = extreme_rays(rng);
  const std::vector<glm::vec4> coords = hard_coords(rng);

  {
    ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane> f(p0);
    f.fill_index([&](const auto&) {
      const glm::vec3 d = glm::normalize(glm::vec3(rng.uniformf(-1, 1), rng.uniformf(-1, 1), 1.0f));
      return ls::sample_traits<ls::Covered<ls::Direction3<ls::Half>>>::encode({d, rng.coin(0.6) ? 1.0f : 0.0f});
    }, ls::Serial{});
    check_field("LightField<Covered<Direction3<half>>>", f, rays, coords, [](const ls::CoveredValue<glm::vec3>& v) {
      return in01(v.coverage, 1e-6f) && bool(unit_or_zero(v.value));
    });
  }
  {
    ls::LightField<ls::Rgb<ls::Unorm8>, ls::TwoPlane> f(p0);
    f.fill_index([&](const auto&) { return random_sample<ls::Rgb<ls::Unorm8>>(rng); }, ls::Serial{});
    check_field("LightField<Rgb<unorm8>>", f, rays, coords,
                [](const glm::vec3& v) { return in01(v.x, 1e-6f) && in01(v.y, 1e-6f) && in01(v.z, 1e-6f); });
  }
  {
    ls::LightField<ls::Covered<ls::TexCoord2<float>>, ls::TwoPlane> f(p0);
    f.fill_index([&](const auto&) { return random_sample<ls::Covered<ls::TexCoord2<float>>>(rng); }, ls::Serial{});
    check_field("LightField<Covered<TexCoord2<float>>>", f, rays, coords, [](const ls::CoveredValue<glm::vec2>& v) {
      return in01(v.coverage, 1e-6f) && in01(v.value.x) && in01(v.value.y);
    });
  }
  {
    ls::LightField<ls::Ray4<ls::Half>, ls::TwoPlane> f(p0);
    f.fill_index([&](const auto&) { return random_sample<ls::Ray4<ls::Half>>(rng); }, ls::Serial{});
    check_field("LightField<Ray4<half>>", f, rays, coords,
                [](const glm::vec4& v) { return in01(v.x, 1e-6f) && in01(v.y, 1e-6f) && in01(v.z, 1e-6f) && in01(v.w, 1e-6f); });
  }

  // Vq: the compressed field's every lookup equals its decompressed copy's, bit for bit.
  {
    using S = ls::Rgb<ls::Half>;
    using St = ls::PaperVq::storage<S, 4>;
    St st(p0.extents(), 5);
    std::vector<S> block(St::block_volume);
    for (std::size_t k = 0; k < 5; ++k) {
      for (auto& s : block) s = random_sample<S>(rng);
      st.set_codeword(k, block);
    }
    for (auto& i : st.indices()) i = static_cast<St::index_type>(rng.integer<std::size_t>(0, 4));
    const ls::LightField<S, ls::TwoPlane, ls::PaperVq> vq(p0, std::move(st));
    const ls::LightField<S, ls::TwoPlane> dense(p0, ls::decompress_storage(vq.storage()));
    check_field("LightField<Rgb<half>, TwoPlane, Vq>", vq, rays, coords,
                [](const glm::vec3& v) { return in01(v.x, 1e-6f) && in01(v.y, 1e-6f) && in01(v.z, 1e-6f); });
    int same = 0;
    for (const Ray& r : rays) {
      const auto a = vq.lookup(r), b = dense.lookup(r);
      ASSERT_TRUE(same_bits(a.value, b.value) && a.status == b.status) << str(r);
      ASSERT_TRUE(same_bits(vq.lookup(r, ls::Nearest{}).value, dense.lookup(r, ls::Nearest{}).value)) << str(r);
      ++same;
    }
    for (const glm::vec4& c : coords) {
      ASSERT_TRUE(same_bits(vq.at_coord(c), dense.at_coord(c))) << str(c);
      ASSERT_TRUE(same_bits(vq.at_coord(c, ls::Nearest{}), dense.at_coord(c, ls::Nearest{}))) << str(c);
      ++same;
    }
    std::printf("[ measure  ] Vq lookups against the decompressed Cpu copy: %d extreme rays and hard coordinates, "
                "linear and nearest: bit-identical\n",
                same);
  }

  // An Illumination (field/illumination.hpp: six box slabs and an octahedral fallback map), with
  // and without a free volume: any atlas coordinates look up finite values inside the stored
  // range (batch == single), NaN and infinite rays give invalid and zero, directions of any
  // length the values of their rescaled selves.
  {
    using Field = ls::LightField<ls::Rgb<ls::Half>, ls::TwoPlane>;
    using Map = ls::EnvironmentMap<ls::Octahedral>;
    std::vector<Field> slabs;
    for (const ls::TwoPlane& p : ls::fit_box_slabs(ls::Sphere{{0, 0, 0}, 1.0f}, {4, 4}, {4, 4})) {
      slabs.emplace_back(p);
      slabs.back().fill_index([&](const auto&) { return random_sample<ls::Rgb<ls::Half>>(rng); }, ls::Serial{});
    }
    Map map(ls::Octahedral(8, 8));
    map.fill_index([&](const auto&) { return random_sample<ls::Rgb<ls::Half>>(rng); }, ls::Serial{});
    ls::Illumination<ls::Rgb<ls::Half>, Map> illum(std::move(slabs), std::move(map));
    auto bounded = [](const glm::vec3& v) { return in01(v.x, 1e-6f) && in01(v.y, 1e-6f) && in01(v.z, 1e-6f); };
    std::vector<glm::vec3> out(coords.size());
    illum.lookup_coords(std::span<const glm::vec4>(coords), std::span(out), ls::Linear{}, ls::Parallel{.threads = 2, .grain = 9});
    for (std::size_t i = 0; i < coords.size(); ++i) {
      ASSERT_TRUE(bounded(out[i])) << str(coords[i]) << ": " << str(out[i]);
      ASSERT_TRUE(same_bits(out[i], illum.at_coord(coords[i]))) << str(coords[i]);
    }
    int bad = 0, scaled = 0;
    for (const bool volume : {false, true}) {
      illum.set_free_volume(volume ? std::optional<ls::Sphere>(ls::Sphere{{0, 0, 0}, 1.0f}) : std::nullopt);
      for (int k = 0; k < 3; ++k)
        for (const float v : {nan_, -nan_, inf, -inf}) {
          Ray a{{3.0f, 0.1f, 0.2f}, {-1.0f, 0.05f, 0.0f}}, b = a;
          a.origin[k] = v;
          b.direction[k] = v;
          for (const Ray& r : {a, b}) {
            const auto l = illum.lookup(r);
            EXPECT_EQ(l.status, QueryStatus::invalid) << str(r);
            EXPECT_EQ(l.value, glm::vec3(0.0f)) << str(r);
            ++bad;
          }
        }
      for (int i = 0; i < 40; ++i) {
        const glm::vec3 o = 3.0f * glm::normalize(glm::vec3(rng.uniformf(-1, 1), rng.uniformf(-1, 1), rng.uniformf(-1, 1)));
        const glm::vec3 d = glm::normalize(glm::vec3(rng.uniformf(-1.5f, 1.5f), rng.uniformf(-1.5f, 1.5f), rng.uniformf(-1.5f, 1.5f)) - o);
        for (const float k : {0x1p-140f, 1e-30f, 1e30f, big}) {
          const Ray q{o, d * k};
          const auto a = illum.lookup(q), b = illum.lookup(Ray{o, rescaled(q.direction)});
          ASSERT_EQ(a.status, b.status) << str(q);
          ASSERT_TRUE(same_bits(a.value, b.value) && bounded(a.value)) << str(q) << ": " << str(a.value) << " against " << str(b.value);
          ++scaled;
        }
      }
    }
    std::printf("[ measure  ] Illumination (6 box slabs + octahedral map) lookup_coords/at_coord/lookup: %zu hard atlas "
                "coordinates: values in the stored range, batch == single; %d rays with NaN or infinity (with and "
                "without a free volume): invalid, zero; %d directions scaled by 2^-140 .. FLT_MAX: bit-identical to "
                "the rescaled direction's\n",
                coords.size(), bad, scaled);
  }

  // A coverage interpolated down to denormal size (the only covered tap weighted f^4) still
  // decodes its sample's value, as precisely as the premultiplied channels' float resolution at
  // that coverage allows (their absolute rounding is a few denorm_min), or no coverage once it
  // underflows to 0: never NaN or infinity.
  {
    ls::LightField<ls::Covered<ls::TexCoord2<float>>, ls::TwoPlane> tex(p0);
    ls::LightField<ls::Covered<ls::Direction3<float>>, ls::TwoPlane> dir(p0);
    const glm::vec3 d = glm::normalize(glm::vec3(0.3f, -0.2f, -1.0f));
    tex.set({1, 1, 1, 1}, {{0.25f, 0.75f}, 1.0f});
    dir.set({1, 1, 1, 1}, {{d.x, d.y, d.z}, 1.0f});
    double worst = 0.0, worst_ratio = 0.0, at = 0.0;
    int n = 0;
    for (const float f : {1e-5f, 1e-7f, 1e-9f, 3e-10f, 1e-10f, 3e-11f, 1e-11f, 1e-12f}) {
      // grid position f in every dimension: the upper taps (index 1) weigh f each
      const glm::vec4 c(f / 7.0f, f / 7.0f, f / 3.0f, f / 3.0f);
      const auto t = tex.at_coord(c);
      const auto v = dir.at_coord(c);
      ASSERT_TRUE(finite(t.value) && std::isfinite(t.coverage)) << f << ": " << str(t.value) << " coverage " << t.coverage;
      ASSERT_TRUE(unit_or_zero(v.value)) << f;
      if (t.coverage > 0.0f) {
        ASSERT_GT(v.coverage, 0.0f);
        const double err = std::max({std::abs(double(t.value.x) - 0.25), std::abs(double(t.value.y) - 0.75),
                                     glm::length(glm::dvec3(v.value) - glm::dvec3(d))});
        const double bound = 1e-6 + 8.0 * double(den) / double(t.coverage);
        if (err / bound > worst_ratio) {
          worst_ratio = err / bound;
          worst = err;
          at = t.coverage;
        }
        ++n;
      } else {
        EXPECT_EQ(t.value, glm::vec2(0.0f));
        EXPECT_EQ(v.value, glm::vec3(0.0f));
      }
    }
    std::printf("[ measure  ] LightField<Covered<TexCoord2<float>>, Covered<Direction3<float>>>::at_coord: %d coverages "
                "interpolated down to 1e-44: every value finite, worst error %.3g at coverage %.3g, %.2f of its bound "
                "1e-6 + 8 denorm_min / coverage\n",
                n, worst, at, worst_ratio);
    EXPECT_LE(worst_ratio, 1.0);
  }
}

// =============================================================================================
// Rendering inputs: metrics (render/metrics.hpp) with NaN, infinite, huge and denormal pixels;
// the camera (core/camera.hpp) at eye distances from denormal to FLT_MAX-wide and with ups of any
// length, and its rays of any image point; relighting (render/relight.hpp) with NaN normals,
// points, views and lights, and its refusals; Texture::sample (core/texture.hpp) at any uv.
TEST(HardInputs, MetricsCameraRelightAndTexture) {
  // ---- metrics
  {
    const std::uint32_t w = 8, h = 8;
    std::vector<glm::vec3> ref(w * h);
    for (std::uint32_t i = 0; i < w * h; ++i) ref[i] = glm::vec3(0.1f + 0.8f * float(i % 7) / 6.0f, 0.5f, 0.3f);
    std::vector<char> all(w * h, 1), none_of_19(w * h, 1);
    none_of_19[19] = 0;
    const double clean_masked = ls::psnr_8bit_masked(ref, ref, none_of_19);
    int n = 0;
    for (const float v : hard) {
      auto img = ref;
      img[19][1] = v;
      for (const auto& m : {ls::compare_images(img, ref, w, h), ls::compare_images(ref, img, w, h)}) {
        const std::string s = "pixel value " + str(v);
        if (std::isnan(v)) {
          EXPECT_TRUE(std::isnan(m.rmse) && std::isnan(m.psnr_linear) && std::isnan(m.psnr_8bit) &&
                      std::isnan(m.max_error) && std::isnan(m.ssim))
              << s << ": rmse " << m.rmse << " psnr " << m.psnr_linear << " psnr8 " << m.psnr_8bit << " max "
              << m.max_error << " ssim " << m.ssim;
        } else if (std::isinf(v)) {
          EXPECT_EQ(m.rmse, double(inf)) << s;
          EXPECT_EQ(m.psnr_linear, -double(inf)) << s;
          EXPECT_EQ(m.max_error, double(inf)) << s;
          EXPECT_TRUE(std::isfinite(m.psnr_8bit) && std::isfinite(m.ssim)) << s << ": " << m.psnr_8bit << " " << m.ssim;
        } else {
          EXPECT_TRUE(std::isfinite(m.rmse) && std::isfinite(m.ssim) && !std::isnan(m.psnr_linear) && !std::isnan(m.psnr_8bit)) << s;
          EXPECT_DOUBLE_EQ(m.max_error, std::abs(double(v) - 0.5)) << s;
        }
      }
      const double in_mask = ls::psnr_8bit_masked(img, ref, all), out_of_mask = ls::psnr_8bit_masked(img, ref, none_of_19);
      EXPECT_EQ(std::isnan(in_mask), std::isnan(v)) << v << ": " << in_mask;
      EXPECT_EQ(out_of_mask, clean_masked) << v;
      ++n;
    }
    // NaN at the same pixel of both images is no match either.
    auto a = ref;
    a[5].x = nan_;
    const auto both = ls::compare_images(a, a, w, h);
    EXPECT_TRUE(std::isnan(both.rmse) && std::isnan(both.psnr_linear) && std::isnan(both.max_error)) << both.rmse;
    std::printf("[ measure  ] compare_images/psnr_8bit_masked: one pixel channel set to each of %d hard values: NaN makes "
                "every metric NaN (never PSNR +inf or max error 0), +-inf gives rmse and max error inf and PSNR -inf, "
                "huge values finite metrics with max error |v - ref| exactly, pixels off the mask change nothing\n",
                n);
  }

  // ---- camera
  {
    struct CamCase {
      glm::vec3 eye, target, up, forward, true_up;
    };
    const glm::vec3 y(0, 1, 0), mz(0, 0, -1);
    const std::vector<CamCase> cases = {
        {{0, 0, 1e20f}, {0, 0, 0}, y, mz, y},
        {{0, 0, big}, {0, 0, -big}, y, mz, y},
        {{0, 0, 0}, {0, 0, -1e-40f}, y, mz, y},
        {{0, 0, den}, {0, 0, -den}, y, mz, y},
        {{1e30f, 2e30f, 3e30f}, {1e30f, 2e30f, -3e30f}, y, mz, y},
        {{3, 4, 5}, {3, 4, 4}, {0, 1e30f, 0}, mz, y},
        {{3, 4, 5}, {3, 4, 4}, {0, big, 0}, mz, y},
        {{3, 4, 5}, {3, 4, 4}, {0, 1e-40f, 0}, mz, y},
        {{3, 4, 5}, {3, 4, 4}, {0, den, 0}, mz, y},
        {{3, 4, 5}, {3, 4, 4}, {big, big, 0}, mz, glm::normalize(glm::vec3(1, 1, 0))},
    };
    double worst = 0.0, worst_ray = 0.0;
    for (const CamCase& c : cases) {
      const ls::PinholeCamera cam(c.eye, c.target, c.up, 40.0f, 4, 3);
      worst = std::max({worst, glm::length(glm::dvec3(cam.forward()) - glm::dvec3(c.forward)),
                        glm::length(glm::dvec3(cam.true_up()) - glm::dvec3(c.true_up))});
      for (const Ray& r : cam.generate()) {
        ASSERT_TRUE(finite(r.direction) && r.origin == c.eye) << str(c.eye) << ": " << str(r);
        worst_ray = std::max(worst_ray, unit_error(r.direction));
      }
    }
    std::printf("[ measure  ] PinholeCamera: %zu cameras with eye-target distances from 2e-45 to 6.8e38 and ups from "
                "1.4e-45 to FLT_MAX long: worst forward/up error %.3g (bound %.3g), ray ||d| - 1| %.3g (bound %.3g)\n",
                cases.size(), worst, 4 * eps, worst_ray, 4 * eps);
    EXPECT_LE(worst, 4 * eps);
    EXPECT_LE(worst_ray, 4 * eps);
    expect_refusal("PinholeCamera: eye = target = (1e30, 1e30, 1e30)", "coincide",
                   [] { (void)ls::PinholeCamera(glm::vec3(1e30f), glm::vec3(1e30f), {0, 1, 0}, 40.0f, 4, 3); });
    expect_refusal("PinholeCamera: up (0, 0, -1e30) along the view", "parallel",
                   [] { (void)ls::PinholeCamera({0, 0, 0}, {0, 0, -1}, {0, 0, -1e30f}, 40.0f, 4, 3); });
    expect_refusal("PinholeCamera: up (0, den, 0) with a view along y", "parallel",
                   [] { (void)ls::PinholeCamera({0, 0, 0}, {0, -1, 0}, {0, den, 0}, 40.0f, 4, 3); });

    // ray_at of any image point: finite points give unit directions (however far out), NaN and
    // infinite ones give a direction that is not finite, which encode reports invalid.
    const ls::PinholeCamera cam({0.1f, 0.2f, 3.0f}, {0, 0, 0}, {0, 1, 0}, 40.0f, 4, 3);
    const ls::TwoPlane p0 = unit_slab();
    double worst_at = 0.0;
    int finite_points = 0, bad_points = 0;
    for (const float x : hard)
      for (const float yy : hard) {
        const Ray r = cam.ray_at(x, yy);
        EXPECT_EQ(r.origin, cam.eye());
        if (std::isfinite(x) && std::isfinite(yy)) {
          ASSERT_TRUE(finite(r.direction)) << x << ", " << yy << ": " << str(r);
          worst_at = std::max(worst_at, unit_error(r.direction));
          ++finite_points;
        } else {
          EXPECT_EQ(p0.encode(r).status, QueryStatus::invalid) << x << ", " << yy << ": " << str(r);
          ++bad_points;
        }
      }
    char what[256];
    std::snprintf(what, sizeof what, "PinholeCamera::ray_at: %d finite image points up to FLT_MAX: ||d| - 1| (%d NaN or infinite points: rays encode invalid)", finite_points, bad_points);
    EXPECT_TRUE(within_bound(what, worst_at, 4 * eps));
  }

  // ---- relighting
  {
    const glm::vec3 n(0, 0, 1), v = glm::normalize(glm::vec3(0.2f, 0.1f, 1.0f));
    std::vector<ls::LocalLight> lights = {ls::LocalLight::directional({0.1f, 0.0f, 1.0f}, glm::vec3(1.0f)),
                                          ls::LocalLight::point({0.2f, 0.1f, 2.0f}, glm::vec3(2.0f)),
                                          ls::LocalLight::point({1e30f, 0, 1e30f}, glm::vec3(1e30f)),
                                          ls::LocalLight::point({big, big, big}, glm::vec3(1.0f)),
                                          ls::LocalLight::point({0, 0, 0}, glm::vec3(1.0f))};
    int n_cases = 0;
    for (const float a : hard)
      for (const float b : hard) {
        const glm::vec3 pts[] = {{a, b, 0.0f}, {0.0f, a, b}};
        const glm::vec3 normals[] = {n, {a, b, 1.0f}, glm::vec3(nan_)};
        for (const glm::vec3& p : pts)
          for (const glm::vec3& nn : normals) {
            const glm::vec3 nu = finite(nn) && nn != glm::vec3(0.0f) ? glm::vec3(unit_d(rescaled(nn))) : nn;
            const glm::vec3 views[] = {v, glm::vec3(a, 0.0f, 1.0f)};
            for (const glm::vec3& vv : views) {
              const glm::vec3 vu = finite(vv) && vv != glm::vec3(0.0f) ? glm::vec3(unit_d(rescaled(vv))) : vv;
              const glm::vec3 hp = ls::local_highlight(ls::lobe::Phong{64.0f}, p, nu, vu, lights, 1.5f);
              const glm::vec3 hg = ls::local_highlight(ls::lobe::Ggx{0.1f}, p, nu, vu, lights, 1.5f);
              ASSERT_TRUE(finite(hp) && finite(hg)) << str(p) << " " << str(nu) << " " << str(vu) << ": " << str(hp) << " " << str(hg);
              if (!finite(nu) || !finite(vu)) {
                ASSERT_TRUE(hp == glm::vec3(0.0f) && hg == glm::vec3(0.0f)) << str(nu) << " " << str(vu);
              }
              ++n_cases;
            }
          }
      }
    // Directional lights of any finite non-zero length are normalized; NaN, infinite or zero refused.
    for (const glm::vec3& t : {glm::vec3(den, 0, den), glm::vec3(1e-40f, 0, 0), glm::vec3(big, big, 0), glm::vec3(1e30f, 0, 1e30f)}) {
      const ls::LocalLight l = ls::LocalLight::directional(t, glm::vec3(1.0f));
      EXPECT_LE(glm::length(glm::dvec3(l.vector) - unit_d(rescaled(t))), 4 * eps) << str(t) << ": " << str(l.vector);
    }
    std::vector<std::string> refused;
    for (const glm::vec3& t : {glm::vec3(0.0f), glm::vec3(nan_, 0, 1), glm::vec3(0, inf, 0)})
      expect_refusal("LocalLight::directional: towards " + str(t), "LocalLight",
                     [&] { (void)ls::LocalLight::directional(t, glm::vec3(1.0f)); }, &refused);
    print_refusals("LocalLight::directional: directions zero, with NaN, with inf", refused);
    refused.clear();

    // relight over a surface field holding NaN, huge and denormal distances and NaN normals.
    const ls::TwoPlane p0 = unit_slab();
    ls::LightField<ls::Covered<ls::Surface<float>>, ls::TwoPlane> surf(p0);
    std::size_t k = 0;
    surf.fill_index([&](const auto&) {
      const float d = hard[k % hard.size()];
      const bool bad_normal = k++ % 5 == 0;
      return ls::Covered<ls::Surface<float>>{{bad_normal ? nan_ : 0.0f, 0.0f, 1.0f, d}, 1.0f};
    }, ls::Serial{});
    const ls::PinholeCamera cam({0.1f, 0.05f, 3.0f}, {0, 0, 0}, {0, 1, 0}, 30.0f, 8, 8);
    ls::RenderedFrame frame;
    frame.width = 8;
    frame.height = 8;
    frame.pixels.assign(64, glm::vec3(0.25f));
    ls::relight(frame, cam, surf, lights, ls::lobe::Phong{32.0f}, 1.5f, ls::Serial{});
    ls::relight(frame, cam, surf, lights, ls::lobe::Ggx{0.2f}, 1.5f, ls::Serial{});
    for (const glm::vec3& px : frame.pixels) ASSERT_TRUE(finite(px)) << str(px);
    // Bad light, IOR and lobe parameters are refused at the boundary.
    auto refuse = [&](const std::string& what, std::vector<ls::LocalLight> ls_, float ior, auto lobe_) {
      expect_refusal("relight: " + what, "relight", [&] { ls::relight(frame, cam, surf, ls_, lobe_, ior, ls::Serial{}); }, &refused);
    };
    using K = ls::LocalLight::Kind;
    for (const float bad : {nan_, inf, -inf}) {
      refuse("point light at " + str(bad), {{K::point, {0, bad, 1}, glm::vec3(1.0f)}}, 1.5f, ls::lobe::Phong{});
      refuse("light power " + str(bad), {{K::point, {0, 0, 1}, {1, bad, 1}}}, 1.5f, ls::lobe::Phong{});
      refuse("directional light towards " + str(bad), {{K::directional, {bad, 0, 1}, glm::vec3(1.0f)}}, 1.5f, ls::lobe::Ggx{});
      refuse("IOR " + str(bad), {}, bad, ls::lobe::Phong{});
      refuse("Phong exponent " + str(bad), {}, 1.5f, ls::lobe::Phong{bad});
      refuse("GGX alpha " + str(bad), {}, 1.5f, ls::lobe::Ggx{bad});
    }
    refuse("directional light towards (0, 0, 0)", {{K::directional, glm::vec3(0.0f), glm::vec3(1.0f)}}, 1.5f, ls::lobe::Phong{});
    refuse("IOR 0", {}, 0.0f, ls::lobe::Phong{});
    refuse("IOR -1", {}, -1.0f, ls::lobe::Phong{});
    refuse("Phong exponent -1", {}, 1.5f, ls::lobe::Phong{-1.0f});
    refuse("GGX alpha 1e-5", {}, 1.5f, ls::lobe::Ggx{1e-5f});
    refuse("GGX alpha 0", {}, 1.5f, ls::lobe::Ggx{0.0f});
    for (const glm::vec3& px : frame.pixels) ASSERT_TRUE(finite(px)) << "a refused relight changed the frame";
    print_refusals("relight: lights at or towards NaN, +-inf or zero, powers NaN or +-inf, IORs NaN, +-inf, 0, -1, Phong exponents NaN, +-inf, -1, GGX alphas NaN, +-inf, 0, 1e-5", refused);
    std::printf("[ measure  ] local_highlight/relight: %d points, normals and views of hard components against 5 "
                "lights (one at FLT_MAX, one at the point itself): every highlight finite, zero for NaN normals or "
                "views; a surface field of NaN, huge and denormal distances and NaN normals: every relit pixel finite\n",
                n_cases);
  }

  // ---- texture sampling
  {
    std::vector<glm::vec3> texels(16);
    for (std::size_t i = 0; i < texels.size(); ++i) texels[i] = glm::vec3(0.2f + 0.04f * float(i));
    const ls::Texture t(4, 4, texels);
    int n = 0;
    for (const float u : hard)
      for (const float v : hard) {
        const glm::vec3 s = t.sample({u, v});
        ASSERT_TRUE(finite(s) && s.x >= 0.2f - 1e-6f && s.x <= 0.8f + 1e-6f) << u << ", " << v << ": " << str(s);
        ++n;
      }
    // Repeating: the texel indices wrap as fmod of the whole texel position (in double, the
    // negative remainders moved up by the size), for positions of every size: whole numbers,
    // beyond int32 and beyond int64, on a texture of odd sizes. Texture::sample takes the
    // remainder in integers where it can: the same texels, the same bits.
    std::vector<glm::vec3> odd(5 * 3);
    for (std::size_t i = 0; i < odd.size(); ++i) odd[i] = glm::vec3(0.1f * float(i), 1.0f - 0.05f * float(i), float(i % 4));
    const ls::Texture t5(5, 3, odd);
    const auto by_fmod = [&](const glm::vec2& uv) {
      const float x = uv.x * 5.0f - 0.5f, y = (1.0f - uv.y) * 3.0f - 0.5f;
      const float fx = std::floor(x), fy = std::floor(y), ax = x - fx, ay = y - fy;
      const auto wrap = [](float i, std::uint32_t m) {
        const double r = std::fmod(double(i), double(m));
        return std::min(static_cast<std::uint32_t>(r < 0.0 ? r + m : r), m - 1);
      };
      const auto at = [&](std::uint32_t i, std::uint32_t j) { return odd[std::size_t{j} * 5 + i]; };
      const std::uint32_t x0 = wrap(fx, 5), x1 = wrap(fx + 1.0f, 5), y0 = wrap(fy, 3), y1 = wrap(fy + 1.0f, 3);
      return (1.0f - ay) * ((1.0f - ax) * at(x0, y0) + ax * at(x1, y0)) + ay * ((1.0f - ax) * at(x0, y1) + ax * at(x1, y1));
    };
    int wrapped = 0;
    for (const float u : {-1e30f, -3e19f, -1e12f, -5e9f, -3.7f, -1.0f, -0.31f, -0.0f, 0.0f, 0.1f, 0.5f, 0.99f, 1.0f, 2.3f,
                          17.06f, 4e8f, 5e9f, 1e12f, 3e19f, 1e30f})
      for (const float v : {-2e19f, -6e9f, -12.4f, -0.5f, 0.0f, 0.45f, 1.0f, 7.9f, 6e9f, 2e19f}) {
        const glm::vec3 a = t5.sample({u, v}), b = by_fmod({u, v});
        ASSERT_EQ(0, std::memcmp(&a, &b, sizeof a)) << u << ", " << v << ": " << str(a) << " against " << str(b);
        ++wrapped;
      }
    std::printf("[ measure  ] Texture::sample: %d hard texture coordinates: every value finite and inside the "
                "texels' range [0.2, 0.8]; %d coordinates from -1e30 to 1e30 wrap as fmod does, bit for bit\n",
                n, wrapped);
  }
}
