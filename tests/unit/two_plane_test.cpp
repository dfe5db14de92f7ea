// SPDX-License-Identifier: MIT
// TwoPlane (param/two_plane.hpp) against a double-precision model of the slab (support/slab.hpp):
// ray -> (u, v, s, t) -> ray round trips for typical, grazing, corner and far-frame rays; every
// status (ok, outside, parallel, backward, invalid) with the coordinates it promises; constructor
// validation; grid mapping; and the Jacobian integrated over the coordinate cube against the
// closed-form etendue of two coaxial rectangles and an independent quadrature of cos cos / r^2.
#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cstdint>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <lightslab/core/error.hpp>
#include <lightslab/param/two_plane.hpp>

#include "support/measure.hpp"

#include "support/random.hpp"
#include "support/slab.hpp"

namespace ls = lightslab;
using ls::PlaneRect;
using ls::QueryStatus;
using ls::Ray;
using ls::TwoPlane;
using lightslab::test::Rng;

namespace {

std::string str(const glm::dvec4& c) {
  return "(" + std::to_string(c.x) + ", " + std::to_string(c.y) + ", " + std::to_string(c.z) + ", " +
         std::to_string(c.w) + ")";
}

/// A float ray along the line through the (s,t) point of coordinates (cs, ct) and the (u,v) point
/// of (cu, cv), travelling from (s,t) to (u,v), its origin moved back by `back` along the ray.
Ray ray_through(const TwoPlane& p, const glm::dvec4& c, double back = 0.0) {
  const ls::Frame& f = p.frame();
  const glm::dvec3 a = lightslab::test::world_point(f, lightslab::test::plane_point(p.st_plane(), c.z, c.w));
  const glm::dvec3 b = lightslab::test::world_point(f, lightslab::test::plane_point(p.uv_plane(), c.x, c.y));
  const glm::dvec3 d = glm::normalize(b - a);
  return {glm::vec3(a - back * d), glm::vec3(d)};
}

glm::dvec4 random_coord(Rng& rng, double lo, double hi) {
  return {rng.uniform(lo, hi), rng.uniform(lo, hi), rng.uniform(lo, hi), rng.uniform(lo, hi)};
}

/// Checks encode and decode of a ray whose line meets both rectangles inside: coordinates as the
/// model says, and the decoded ray starting at the model's (s,t) hit along the ray's direction.
/// With `typical` (a slab near the world origin, a ray not grazing), also the absolute bound "a few
/// 1e-6" on the decoded direction and origin; measured errors there are about 3e-7.
void expect_round_trip(const TwoPlane& p, const Ray& r, bool typical = false, double K = 16.0) {
  const lightslab::test::Hit h = lightslab::test::reference_hit(p, r);
  const lightslab::test::Tolerance tol = lightslab::test::tolerance(p, r, h, K);
  const ls::Encoded<4> e = p.encode(r);
  ASSERT_EQ(e.status, QueryStatus::ok) << "model coordinates " << str(h.coord);
  for (int k = 0; k < 4; ++k) {
    ASSERT_NEAR(e.coord[k], std::clamp(h.coord[k], 0.0, 1.0), tol.coord) << "coordinate " << k;
  }
  const Ray back = p.decode(e.coord);
  const glm::dvec3 dir = glm::normalize(glm::dvec3(r.direction));
  for (int k = 0; k < 3; ++k) {
    ASSERT_NEAR(back.origin[k], h.st_world[k], tol.point) << "origin component " << k;
    ASSERT_NEAR(back.direction[k], dir[k], tol.direction) << "direction component " << k;
  }
  if (typical) {
    ASSERT_LT(glm::length(glm::dvec3(back.direction) - dir), 2e-6) << "direction";
    ASSERT_LT(glm::length(glm::dvec3(back.origin) - h.st_world), 2e-6) << "origin";
  }
  // the decoded origin lies on the (s,t) plane
  const glm::dvec3 local = lightslab::test::local_point(p.frame(), glm::dvec3(back.origin));
  ASSERT_NEAR(local.z, p.st_plane().z, tol.point);
  ASSERT_NEAR(glm::length(glm::dvec3(back.direction)), 1.0, 4e-7);
}

}  // namespace

// ============================================================================= round trips

TEST(TwoPlane, RandomRaysRoundTrip) {
  Rng rng("TwoPlane.RandomRaysRoundTrip");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (const auto& slab : lightslab::test::test_slabs(rng)) {
    SCOPED_TRACE(slab.name);
    for (int i = 0; i < 2000; ++i) {
      const Ray r = ray_through(slab.param, random_coord(rng, 0.01, 0.99), rng.uniform(0.0, 3.0));
      const bool typical = slab.name != "rotated_far";  // there, world positions ~1e3 cost ~1e-4
      ASSERT_NO_FATAL_FAILURE(expect_round_trip(slab.param, r, typical)) << "ray " << i;
    }
  }
}

TEST(TwoPlane, DecodeThenEncodeIsTheIdentity) {
  Rng rng("TwoPlane.DecodeThenEncodeIsTheIdentity");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (const auto& slab : lightslab::test::test_slabs(rng)) {
    SCOPED_TRACE(slab.name);
    for (int i = 0; i < 2000; ++i) {
      const glm::vec4 c(random_coord(rng, 0.0, 1.0));
      const Ray r = slab.param.decode(c);
      const auto h = lightslab::test::reference_hit(slab.param, r);
      const auto tol = lightslab::test::tolerance(slab.param, r, h);
      const ls::Encoded<4> e = slab.param.encode(r);
      // c is in [0, 1]^4: the status is ok, unless encode's error (tol.coord, ~1e-4 for the far
      // frame) exceeds the edge tolerance and c is that close to an edge
      bool near_edge = false;
      for (int k = 0; k < 4; ++k) near_edge |= std::min(c[k], 1.0f - c[k]) < tol.coord;
      if (near_edge) ASSERT_TRUE(e.status == QueryStatus::ok || e.status == QueryStatus::outside);
      else ASSERT_EQ(e.status, QueryStatus::ok);
      for (int k = 0; k < 4; ++k) ASSERT_NEAR(e.coord[k], c[k], tol.coord + 1e-7) << "coordinate " << k;
    }
  }
}

TEST(TwoPlane, EncodeIgnoresDirectionLength) {
  Rng rng("TwoPlane.EncodeIgnoresDirectionLength");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (const auto& slab : lightslab::test::test_slabs(rng)) {
    SCOPED_TRACE(slab.name);
    for (int i = 0; i < 200; ++i) {
      Ray r = ray_through(slab.param, random_coord(rng, 0.05, 0.95), rng.uniform(0.0, 2.0));
      const auto h = lightslab::test::reference_hit(slab.param, r);
      const auto tol = lightslab::test::tolerance(slab.param, r, h);
      r.direction *= static_cast<float>(rng.uniform(1e-3, 1e3));
      const ls::Encoded<4> e = slab.param.encode(r);
      ASSERT_EQ(e.status, QueryStatus::ok);
      for (int k = 0; k < 4; ++k) ASSERT_NEAR(e.coord[k], h.coord[k], tol.coord) << "coordinate " << k;
    }
  }
}

// Nearly parallel to the planes: (s,t) at z = 0 and (u,v) at z = 0.001 * size, rays from a point of
// one rectangle to a point of the other at least 1.2 * size away sideways, i.e. at least
// atan(1200) = 89.95 degrees from the normal. The tolerance is the same model as above: it grows
// with t = (distance along the ray), which for these rays is ~ h / cos(theta) (see slab.hpp), and
// with the origin moved back along the ray the coordinates' error grows accordingly.
TEST(TwoPlane, GrazingRaysRoundTrip) {
  Rng rng("TwoPlane.GrazingRaysRoundTrip");
  SCOPED_TRACE(lightslab::test::seed_trace());
  const float size = 2.0f;
  const TwoPlane p(PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {8, 8}},
                   PlaneRect{0.001f * size, {-1.0f, -1.0f}, {1.0f, 1.0f}, {8, 8}});
  int made = 0;
  double worst_ratio = 0.0, worst_direction = 0.0;
  while (made < 2000) {
    const glm::dvec4 c = random_coord(rng, 0.0, 1.0);
    const double lateral = std::hypot((c.x - c.z) * size, (c.y - c.w) * size);
    if (lateral < 1.2 * size) continue;
    if (c.x < 0.001 || c.x > 0.999 || c.y < 0.001 || c.y > 0.999) continue;  // stay off the edges
    if (c.z < 0.001 || c.z > 0.999 || c.w < 0.001 || c.w > 0.999) continue;
    ++made;
    const Ray r = ray_through(p, c, rng.coin() ? 0.0 : rng.uniform(0.0, 3.0));
    const auto h = lightslab::test::reference_hit(p, r);
    ASSERT_LT(h.cos_theta, std::cos(89.9 * std::numbers::pi / 180.0)) << "not grazing";
    ASSERT_NO_FATAL_FAILURE(expect_round_trip(p, r)) << "ray " << made << " cos(theta) = " << h.cos_theta;
    const auto tol = lightslab::test::tolerance(p, r, h);
    const ls::Encoded<4> e = p.encode(r);
    for (int k = 0; k < 4; ++k) worst_ratio = std::max(worst_ratio, std::abs(e.coord[k] - h.coord[k]) / tol.coord);
    worst_direction = std::max(worst_direction, glm::length(glm::dvec3(p.decode(e.coord).direction) -
                                                            glm::normalize(glm::dvec3(r.direction))));
  }
  EXPECT_TRUE(lightslab::test::within_bound(
      "two-plane rays at 89.9+ degrees to the planes: coordinate error over its float tolerance", worst_ratio, 1.0));
  EXPECT_TRUE(lightslab::test::within_bound("two-plane rays at 89.9+ degrees to the planes: decoded direction error",
                                            worst_direction, 1e-6));
}

TEST(TwoPlane, CornerRaysAreOkWithExactCornerCoordinates) {
  Rng rng("TwoPlane.CornerRaysAreOkWithExactCornerCoordinates");
  SCOPED_TRACE(lightslab::test::seed_trace());
  auto slabs = lightslab::test::test_slabs(rng);
  slabs.pop_back();  // far from the origin, float cannot place a corner within 1e-6
  slabs.push_back({"rotated_near", TwoPlane(lightslab::test::random_frame(rng, {0.3, -0.2, 0.5}),
                                            PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {3, 3}},
                                            PlaneRect{1.0f, {-1.5f, -0.5f}, {0.5f, 1.5f}, {3, 3}})});
  for (const auto& slab : slabs) {
    SCOPED_TRACE(slab.name);
    for (int corner = 0; corner < 16; ++corner) {
      const glm::dvec4 c{double(corner & 1), double(corner >> 1 & 1), double(corner >> 2 & 1), double(corner >> 3 & 1)};
      for (const double back : {0.0, 0.5, 2.0}) {
        const Ray r = ray_through(slab.param, c, back);
        const ls::Encoded<4> e = slab.param.encode(r);
        ASSERT_EQ(e.status, QueryStatus::ok) << "corner " << str(c) << " back " << back;
        for (int k = 0; k < 4; ++k) {
          ASSERT_GE(e.coord[k], 0.0f);
          ASSERT_LE(e.coord[k], 1.0f);
          ASSERT_NEAR(e.coord[k], c[k], 1e-6) << "corner " << str(c) << " coordinate " << k;
        }
      }
    }
  }
}

// ============================================================================= statuses

TEST(TwoPlane, EdgeToleranceClampsJustOutside) {
  const TwoPlane p(PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}},
                   PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}});
  // u just above 1 (by a quarter of the tolerance): clamped to 1, ok
  {
    const double over = 1.0 + 0.25 * TwoPlane::edge_tolerance;
    const ls::Encoded<4> e = p.encode(ray_through(p, {over, 0.5, 0.5, 0.5}));
    EXPECT_EQ(e.status, QueryStatus::ok);
    EXPECT_EQ(e.coord.x, 1.0f);
  }
  // s just below 0: clamped to 0, ok
  {
    const ls::Encoded<4> e = p.encode(ray_through(p, {0.5, 0.5, -0.25 * TwoPlane::edge_tolerance, 0.5}));
    EXPECT_EQ(e.status, QueryStatus::ok);
    EXPECT_EQ(e.coord.z, 0.0f);
  }
  // ten times the tolerance out: outside, coordinate kept
  {
    const ls::Encoded<4> e = p.encode(ray_through(p, {0.5, 1.0 + 10 * TwoPlane::edge_tolerance, 0.5, 0.5}));
    EXPECT_EQ(e.status, QueryStatus::outside);
    EXPECT_NEAR(e.coord.y, 1.0 + 10 * TwoPlane::edge_tolerance, 1e-6);
  }
}

TEST(TwoPlane, RaysMissingTheRectanglesAreOutsideWithFiniteCoordinates) {
  Rng rng("TwoPlane.RaysMissingTheRectanglesAreOutsideWithFiniteCoordinates");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (const auto& slab : lightslab::test::test_slabs(rng)) {
    SCOPED_TRACE(slab.name);
    for (int i = 0; i < 500; ++i) {
      glm::dvec4 c = random_coord(rng, 0.1, 0.9);
      const int k = rng.integer(0, 3);
      c[k] = rng.coin() ? rng.uniform(-3.0, -0.01) : rng.uniform(1.01, 4.0);  // one coordinate out
      const Ray r = ray_through(slab.param, c, rng.uniform(0.0, 1.0));
      const auto h = lightslab::test::reference_hit(slab.param, r);
      const auto tol = lightslab::test::tolerance(slab.param, r, h);
      const ls::Encoded<4> e = slab.param.encode(r);
      ASSERT_EQ(e.status, QueryStatus::outside) << str(c);
      for (int j = 0; j < 4; ++j) {
        ASSERT_TRUE(std::isfinite(e.coord[j]));
        ASSERT_NEAR(e.coord[j], h.coord[j], tol.coord) << "coordinate " << j << " of " << str(c);
      }
    }
  }
}

TEST(TwoPlane, BackwardRaysAreReportedWithTheLinesCoordinates) {
  Rng rng("TwoPlane.BackwardRaysAreReportedWithTheLinesCoordinates");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (const auto& slab : lightslab::test::test_slabs(rng)) {
    SCOPED_TRACE(slab.name);
    for (int i = 0; i < 500; ++i) {
      const glm::dvec4 c = random_coord(rng, 0.05, 0.95);
      Ray r = ray_through(slab.param, c, rng.uniform(-1.0, 3.0));
      r.direction = -r.direction;  // from (u,v) towards (s,t): against the slab's orientation
      const auto h = lightslab::test::reference_hit(slab.param, r);
      const auto tol = lightslab::test::tolerance(slab.param, r, h);
      const ls::Encoded<4> e = slab.param.encode(r);
      ASSERT_EQ(e.status, QueryStatus::backward);
      for (int k = 0; k < 4; ++k) {
        ASSERT_TRUE(std::isfinite(e.coord[k]));
        ASSERT_NEAR(e.coord[k], c[k], tol.coord) << "the same line as the forward ray";
      }
    }
  }
}

TEST(TwoPlane, ParallelRaysHaveZeroCoordinatesAndNoNaN) {
  const TwoPlane p(PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}},
                   PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}});
  const float tiny = std::numeric_limits<float>::denorm_min();
  const std::array<Ray, 6> rays = {
      Ray{{0.0f, 0.0f, 0.5f}, {1.0f, 0.0f, 0.0f}},
      Ray{{0.3f, -0.2f, 0.0f}, glm::normalize(glm::vec3{1.0f, 2.0f, 0.0f})},  // in the (s,t) plane itself
      Ray{{5.0f, 5.0f, -3.0f}, {0.0f, -1.0f, -0.0f}},
      Ray{{0.0f, 0.0f, 0.5f}, {1.0f, 0.0f, tiny}},  // intersections overflow float
      Ray{{0.0f, 0.0f, 0.5f}, {-1.0f, 1.0f, -1e-39f}},
      Ray{{0.0f, 0.0f, 0.0f}, {1.0f, 0.0f, 1e-40f}},
  };
  for (const Ray& r : rays) {
    const ls::Encoded<4> e = p.encode(r);
    EXPECT_EQ(e.status, QueryStatus::parallel) << "direction z " << r.direction.z;
    for (int k = 0; k < 4; ++k) EXPECT_EQ(e.coord[k], 0.0f) << "coordinate " << k;
  }
  // In a rotated frame a world direction "in the planes" is parallel only up to rounding: the
  // status may be parallel, outside or (for a tiny negative local z) backward, but the
  // coordinates are never NaN.
  Rng rng("TwoPlane.ParallelRaysHaveZeroCoordinatesAndNoNaN");
  SCOPED_TRACE(lightslab::test::seed_trace());
  const ls::Frame f = lightslab::test::random_frame(rng, {1.0, 2.0, 3.0});
  const TwoPlane q(f, PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}},
                   PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}});
  for (int i = 0; i < 100; ++i) {
    const double a = rng.uniform(0.0, 2.0 * std::numbers::pi);
    const Ray r{f.to_world_point({0.1f, 0.2f, 0.5f}), std::cos(static_cast<float>(a)) * f.x + std::sin(static_cast<float>(a)) * f.y};
    const ls::Encoded<4> e = q.encode(r);
    EXPECT_TRUE(e.status == QueryStatus::parallel || e.status == QueryStatus::outside ||
                e.status == QueryStatus::backward)
        << ls::to_string(e.status);
    for (int k = 0; k < 4; ++k) EXPECT_TRUE(std::isfinite(e.coord[k]));
  }
}

TEST(TwoPlane, NonFiniteOrZeroQueriesAreInvalidWithZeroCoordinates) {
  Rng rng("TwoPlane.NonFiniteOrZeroQueriesAreInvalidWithZeroCoordinates");
  SCOPED_TRACE(lightslab::test::seed_trace());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (const auto& slab : lightslab::test::test_slabs(rng)) {
    SCOPED_TRACE(slab.name);
    const Ray good = ray_through(slab.param, {0.5, 0.5, 0.5, 0.5}, 1.0);
    ASSERT_EQ(slab.param.encode(good).status, QueryStatus::ok);
    std::vector<Ray> bad;
    for (int k = 0; k < 3; ++k) {
      for (const float v : {nan, inf, -inf}) {
        Ray a = good;
        a.origin[k] = v;
        bad.push_back(a);
        Ray b = good;
        b.direction[k] = v;
        bad.push_back(b);
      }
    }
    bad.push_back(Ray{good.origin, glm::vec3(0.0f)});
    bad.push_back(Ray{good.origin, glm::vec3(-0.0f)});
    bad.push_back(Ray{glm::vec3(nan), glm::vec3(0.0f)});
    for (const Ray& r : bad) {
      const ls::Encoded<4> e = slab.param.encode(r);
      EXPECT_EQ(e.status, QueryStatus::invalid) << "origin (" << r.origin.x << ", " << r.origin.y << ", " << r.origin.z
                                                << ") direction (" << r.direction.x << ", " << r.direction.y << ", "
                                                << r.direction.z << ")";
      for (int k = 0; k < 4; ++k) EXPECT_EQ(e.coord[k], 0.0f);
    }
  }
}

TEST(TwoPlane, StatusHelpers) {
  EXPECT_TRUE(ls::has_coordinates(QueryStatus::ok));
  EXPECT_TRUE(ls::has_coordinates(QueryStatus::outside));
  EXPECT_FALSE(ls::has_coordinates(QueryStatus::parallel));
  EXPECT_FALSE(ls::has_coordinates(QueryStatus::backward));
  EXPECT_FALSE(ls::has_coordinates(QueryStatus::invalid));
  EXPECT_STREQ(ls::to_string(QueryStatus::backward), "backward");
  EXPECT_STREQ(ls::to_string(QueryStatus::invalid), "invalid");
  EXPECT_EQ(ls::Encoded<4>{}.status, QueryStatus::invalid) << "a default Encoded claims nothing";
}

// ============================================================================= construction

namespace {
/// Runs fn, expecting a lightslab::Error whose message contains every one of `words`.
template <class Fn>
void expect_error(Fn&& fn, std::initializer_list<const char*> words) {
  try {
    fn();
    ADD_FAILURE() << "no lightslab::Error thrown";
  } catch (const ls::Error& e) {
    const std::string what = e.what();
    for (const char* w : words) EXPECT_NE(what.find(w), std::string::npos) << "'" << w << "' not in: " << what;
  } catch (...) {
    ADD_FAILURE() << "threw something other than lightslab::Error";
  }
}
}  // namespace

TEST(TwoPlane, ConstructorRejectsBadInput) {
  const PlaneRect st{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}};
  const PlaneRect uv{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_NO_THROW(TwoPlane(st, uv));

  auto with = [](PlaneRect r, auto change) {
    change(r);
    return r;
  };
  // empty rectangles
  expect_error([&] { TwoPlane(with(st, [](PlaneRect& r) { r.max.x = r.min.x; }), uv); }, {"TwoPlane", "(s,t)", "empty"});
  expect_error([&] { TwoPlane(st, with(uv, [](PlaneRect& r) { r.max.y = r.min.y - 1.0f; })); }, {"(u,v)", "empty"});
  // zero resolution
  expect_error([&] { TwoPlane(with(st, [](PlaneRect& r) { r.resolution.x = 0; }), uv); }, {"(s,t)", "resolution"});
  expect_error([&] { TwoPlane(st, with(uv, [](PlaneRect& r) { r.resolution.y = 0; })); }, {"(u,v)", "resolution"});
  // both planes at one height
  expect_error([&] { TwoPlane(st, with(uv, [](PlaneRect& r) { r.z = 0.0f; })); }, {"different heights"});
  // not finite
  expect_error([&] { TwoPlane(with(st, [&](PlaneRect& r) { r.z = nan; }), uv); }, {"(s,t)", "finite"});
  expect_error([&] { TwoPlane(st, with(uv, [&](PlaneRect& r) { r.min.x = nan; })); }, {"(u,v)", "finite"});
  expect_error([&] { TwoPlane(st, with(uv, [&](PlaneRect& r) { r.max.y = inf; })); }, {"(u,v)", "finite"});
  // frames
  ls::Frame f;
  f.x = {2.0f, 0.0f, 0.0f};  // not unit
  expect_error([&] { TwoPlane(f, st, uv); }, {"orthonormal"});
  f = ls::Frame{};
  f.y = glm::normalize(glm::vec3{0.1f, 1.0f, 0.0f});  // not orthogonal to x
  expect_error([&] { TwoPlane(f, st, uv); }, {"orthonormal"});
  f = ls::Frame{};
  f.z = {0.0f, 0.0f, -1.0f};  // left-handed
  expect_error([&] { TwoPlane(f, st, uv); }, {"right-handed"});
  f = ls::Frame{};
  f.origin.y = nan;
  expect_error([&] { TwoPlane(f, st, uv); }, {"frame", "finite"});
  f = ls::Frame{};
  f.z.z = inf;
  expect_error([&] { TwoPlane(f, st, uv); }, {"frame", "finite"});
}

TEST(TwoPlane, AcceptsFloatRoundedRotations) {
  Rng rng("TwoPlane.AcceptsFloatRoundedRotations");
  SCOPED_TRACE(lightslab::test::seed_trace());
  const PlaneRect st{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}};
  const PlaneRect uv{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}};
  for (int i = 0; i < 100; ++i) {
    const ls::Frame f = lightslab::test::random_frame(rng, {rng.uniform(-1e4, 1e4), 0.0, rng.uniform(-1e4, 1e4)});
    EXPECT_NO_THROW(TwoPlane(f, st, uv));
  }
}

// ============================================================================= grid mapping

TEST(TwoPlane, ExtentsAndGridMapping) {
  const TwoPlane p(PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {3, 1}},
                   PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {5, 9}});
  const ls::Extents<4> e = p.extents();
  EXPECT_EQ(e, (ls::Extents<4>{5, 9, 3, 1})) << "(u, v, s, t): u fastest";
  // sample k of n at k / (n - 1): grid position = c * (n - 1)
  const glm::vec4 g = p.to_grid({0.5f, 0.25f, 1.0f, 0.7f});
  EXPECT_FLOAT_EQ(g.x, 2.0f);
  EXPECT_FLOAT_EQ(g.y, 2.0f);
  EXPECT_FLOAT_EQ(g.z, 2.0f);
  EXPECT_EQ(g.w, 0.0f) << "a single sample is grid position 0 wherever the query is";
  const glm::vec4 c = p.from_grid({4.0f, 8.0f, 1.0f, 0.0f});
  EXPECT_FLOAT_EQ(c.x, 1.0f);
  EXPECT_FLOAT_EQ(c.y, 1.0f);
  EXPECT_FLOAT_EQ(c.z, 0.5f);
  EXPECT_EQ(c.w, 0.5f) << "a single sample sits at the rectangle's centre";
  for (std::uint32_t k = 0; k < 5; ++k) {
    const glm::vec4 gk{static_cast<float>(k), 0.0f, 0.0f, 0.0f};
    EXPECT_NEAR(p.to_grid(p.from_grid(gk)).x, static_cast<float>(k), 1e-6f);
  }
  // grid points of the corners decode to the rectangles' corners
  const Ray r = p.decode(p.from_grid({0.0f, 8.0f, 2.0f, 0.0f}));
  EXPECT_NEAR(r.origin.x, 1.0f, 1e-6f);
  EXPECT_NEAR(r.origin.y, 0.0f, 1e-6f);
  EXPECT_NEAR(r.origin.z, 0.0f, 1e-6f);
  const glm::vec3 want = glm::normalize(glm::vec3{-1.0f, 1.0f, 1.0f} - glm::vec3{1.0f, 0.0f, 0.0f});
  EXPECT_NEAR(glm::length(r.direction - want), 0.0f, 1e-6f);
}

TEST(TwoPlane, DecodeGridFanIsDecodeOfFromGridBitForBit) {
  // The bakers' line setup: decode_grid_fan's lanes against the scalar decode(from_grid(g)), on
  // every test slab, a slab of one sample in (u,v) (coordinates 0.5), and a slab so small that
  // every lane takes decode's double-precision fallback. Fan sizes cross the lane width.
  Rng rng("TwoPlane.DecodeGridFanIsDecodeOfFromGridBitForBit");
  SCOPED_TRACE(lightslab::test::seed_trace());
  auto slabs = lightslab::test::test_slabs(rng);
  slabs.push_back({"one_uv_sample", TwoPlane(PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {3, 3}},
                                             PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {1, 1}})});
  slabs.push_back({"tiny", TwoPlane(PlaneRect{0.0f, {-1e-30f, -1e-30f}, {1e-30f, 1e-30f}, {3, 3}},
                                    PlaneRect{1e-31f, {-1e-30f, -1e-30f}, {1e-30f, 1e-30f}, {9, 9}})});
  auto bits = [](float x) { return std::bit_cast<std::uint32_t>(x); };
  for (const auto& slab : slabs) {
    SCOPED_TRACE(slab.name);
    const ls::Extents<4> e = slab.param.extents();
    for (std::size_t n : {1u, 3u, 16u, 37u, 64u}) {
      const auto s = rng.integer<std::uint32_t>(0, e[2] - 1), t = rng.integer<std::uint32_t>(0, e[3] - 1);
      std::vector<std::uint32_t> u(n), v(n);
      for (std::size_t i = 0; i < n; ++i)
        u[i] = rng.integer<std::uint32_t>(0, e[0] - 1), v[i] = rng.integer<std::uint32_t>(0, e[1] - 1);
      std::vector<Ray> fan(n);
      slab.param.decode_grid_fan(s, t, u.data(), v.data(), n, fan.data());
      for (std::size_t i = 0; i < n; ++i) {
        const Ray want = slab.param.decode(slab.param.from_grid(
            {static_cast<float>(u[i]), static_cast<float>(v[i]), static_cast<float>(s), static_cast<float>(t)}));
        for (int k = 0; k < 3; ++k) {
          ASSERT_EQ(bits(fan[i].origin[k]), bits(want.origin[k])) << "n " << n << " lane " << i << " origin " << k;
          ASSERT_EQ(bits(fan[i].direction[k]), bits(want.direction[k])) << "n " << n << " lane " << i << " direction " << k;
        }
        ASSERT_NEAR(glm::length(fan[i].direction), 1.0f, 1e-6f);
      }
    }
  }
}

TEST(TwoPlane, EqualityComparesTheDescription) {
  const PlaneRect st{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}};
  const PlaneRect uv{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}};
  PlaneRect uv2 = uv;
  uv2.resolution.x = 5;
  EXPECT_TRUE(TwoPlane(st, uv) == TwoPlane(st, uv));
  EXPECT_FALSE(TwoPlane(st, uv) == TwoPlane(st, uv2));
  EXPECT_EQ(TwoPlane(st, uv).st_plane(), st);
  EXPECT_EQ(TwoPlane(st, uv).uv_plane(), uv);
}

// ============================================================================= Jacobian

namespace {

/// sum over the midpoints of an m^4 grid of cells of jacobian(c), times the cell volume: the
/// etendue of the slab, by the midpoint rule (error O(1/m^2)).
double midpoint_etendue(const TwoPlane& p, int m) {
  double sum = 0.0;
  const double h = 1.0 / m;
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b)
      for (int c = 0; c < m; ++c)
        for (int d = 0; d < m; ++d)
          sum += p.jacobian(glm::vec4(glm::dvec4{(a + 0.5) * h, (b + 0.5) * h, (c + 0.5) * h, (d + 0.5) * h}));
  return sum * h * h * h * h;
}

/// View factor between two coaxial, parallel, equal a x b rectangles at distance c (Incropera &
/// DeWitt, Fundamentals of Heat and Mass Transfer, table 13.2, "aligned parallel rectangles").
double aligned_rectangles_view_factor(double a, double b, double c) {
  const double X = a / c, Y = b / c;
  const double X1 = std::sqrt(1 + X * X), Y1 = std::sqrt(1 + Y * Y);
  return 2.0 / (std::numbers::pi * X * Y) *
         (std::log(std::sqrt((1 + X * X) * (1 + Y * Y) / (1 + X * X + Y * Y))) + X * Y1 * std::atan(X / Y1) +
          Y * X1 * std::atan(Y / X1) - X * std::atan(X) - Y * std::atan(Y));
}

/// Etendue between two parallel rectangles, integral of cos(th1) cos(th2) / r^2 dA1 dA2 by
/// tensor-product Gauss-Legendre quadrature (20 nodes per dimension), computed from the geometry:
/// the cosines are dot products of the unit connecting vector with the planes' normal.
double quadrature_etendue(const PlaneRect& r1, const PlaneRect& r2) {
  // 20-point Gauss-Legendre nodes and weights on [-1, 1], by Newton iteration on P_20.
  constexpr int n = 20;
  std::array<double, n> x{}, w{};
  for (int i = 0; i < n; ++i) {
    double z = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5));
    for (int it = 0; it < 100; ++it) {
      double p0 = 1.0, p1 = 0.0;
      for (int k = 1; k <= n; ++k) {
        const double p2 = p1;
        p1 = p0;
        p0 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p2) / k;
      }
      const double dp = n * (z * p0 - p1) / (z * z - 1.0);
      const double dz = p0 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) {
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
        break;
      }
    }
  }
  const glm::dvec3 normal{0.0, 0.0, 1.0};
  auto node = [&](const PlaneRect& r, int i, int j) {
    const double hx = 0.5 * (static_cast<double>(r.max.x) - r.min.x), hy = 0.5 * (static_cast<double>(r.max.y) - r.min.y);
    return glm::dvec3{r.min.x + hx * (x[i] + 1.0), r.min.y + hy * (x[j] + 1.0), r.z};
  };
  const double jac1 = 0.25 * (static_cast<double>(r1.max.x) - r1.min.x) * (static_cast<double>(r1.max.y) - r1.min.y);
  const double jac2 = 0.25 * (static_cast<double>(r2.max.x) - r2.min.x) * (static_cast<double>(r2.max.y) - r2.min.y);
  double sum = 0.0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (int l = 0; l < n; ++l) {
          const glm::dvec3 v = node(r2, k, l) - node(r1, i, j);
          const double r = glm::length(v);
          const double cos1 = std::abs(glm::dot(v / r, normal)), cos2 = cos1;
          sum += w[i] * w[j] * w[k] * w[l] * cos1 * cos2 / (r * r);
        }
  return sum * jac1 * jac2;
}

}  // namespace

TEST(TwoPlane, JacobianIntegratesToTheEtendueOfCoaxialSquares) {
  for (const double D : {0.75, 1.0, 2.0, 5.0}) {
    SCOPED_TRACE("distance " + std::to_string(D));
    const TwoPlane p(PlaneRect{0.0f, {0.0f, 0.0f}, {1.0f, 1.0f}, {2, 2}},
                     PlaneRect{static_cast<float>(D), {0.0f, 0.0f}, {1.0f, 1.0f}, {2, 2}});
    const double closed_form = std::numbers::pi * 1.0 * aligned_rectangles_view_factor(1.0, 1.0, D);
    EXPECT_NEAR(midpoint_etendue(p, 16) / closed_form, 1.0, 2e-3);
    EXPECT_NEAR(quadrature_etendue(p.st_plane(), p.uv_plane()) / closed_form, 1.0, 1e-6)
        << "the test's two references agree";
  }
  // a well-known value: unit squares one unit apart have view factor 0.1998
  EXPECT_NEAR(aligned_rectangles_view_factor(1.0, 1.0, 1.0), 0.1998, 1e-4);
}

TEST(TwoPlane, JacobianFarFieldIsAreaTimesAreaOverDistanceSquared) {
  // etendue -> A1 A2 / D^2 (1 + O((size / D)^2)) for rectangles small against their distance
  for (const double D : {50.0, 200.0}) {
    const TwoPlane p(PlaneRect{0.0f, {-1.0f, -0.5f}, {1.0f, 0.5f}, {2, 2}},
                     PlaneRect{static_cast<float>(D), {-0.5f, -1.5f}, {0.5f, 1.5f}, {2, 2}});
    const double A1 = 2.0, A2 = 3.0;
    EXPECT_NEAR(midpoint_etendue(p, 8) / (A1 * A2 / (D * D)), 1.0, 4.0 / (D * D)) << "D = " << D;
  }
}

TEST(TwoPlane, JacobianMatchesDirectQuadratureForOffsetRectangles) {
  Rng rng("TwoPlane.JacobianMatchesDirectQuadratureForOffsetRectangles");
  SCOPED_TRACE(lightslab::test::seed_trace());
  const PlaneRect st{0.0f, {-1.0f, -0.5f}, {1.0f, 0.5f}, {3, 3}};
  const PlaneRect uv{1.5f, {0.0f, 1.0f}, {3.0f, 2.0f}, {3, 3}};
  const double want = quadrature_etendue(st, uv);
  const TwoPlane p(st, uv);
  EXPECT_NEAR(midpoint_etendue(p, 16) / want, 1.0, 2e-3);
  // reversed orientation: the same measure
  const TwoPlane r(PlaneRect{1.5f, st.min, st.max, st.resolution}, PlaneRect{0.0f, uv.min, uv.max, uv.resolution});
  EXPECT_NEAR(midpoint_etendue(r, 16) / want, 1.0, 2e-3);
  // the frame moves the slab, not the measure
  const TwoPlane q(lightslab::test::random_frame(rng, {10.0, 20.0, -5.0}), st, uv);
  for (int i = 0; i < 100; ++i) {
    const glm::vec4 c(random_coord(rng, 0.0, 1.0));
    EXPECT_FLOAT_EQ(q.jacobian(c), p.jacobian(c));
    EXPECT_GT(p.jacobian(c), 0.0f);
  }
}
