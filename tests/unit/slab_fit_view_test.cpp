// SPDX-License-Identifier: MIT
// fit_view_slab (param/slab_fit.hpp): the (s,t) plane of eye points through the eye centre, the
// (u,v) plane at the stated height; every ray from a random eye of the square region through a
// random point of the bounding sphere encodes `ok` inside [0, 1]^4 (random spheres, distances,
// region sizes and plane heights); the (u,v) size is tight (the tangents from the region's edges
// reach its border); bad input throws lightslab::Error.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <glm/geometric.hpp>

#include <lightslab/core/error.hpp>
#include <lightslab/core/mesh.hpp>
#include <lightslab/param/slab_fit.hpp>

#include "support/random.hpp"

namespace ls = lightslab;
using ls::QueryStatus;
using lightslab::test::Rng;

namespace {

struct Case {
  ls::Sphere bound;
  glm::vec3 eye_center;
  float half;
  float uv_height;
};

glm::dvec3 random_unit(Rng& rng) {
  for (;;) {
    const glm::dvec3 v{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
    const double l2 = glm::dot(v, v);
    if (l2 > 0.01 && l2 <= 1.0) return v / std::sqrt(l2);
  }
}

Case random_case(Rng& rng) {
  Case c;
  c.bound.center = glm::vec3(rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-5, 5));
  c.bound.radius = rng.uniformf(0.1f, 5.0f);
  const double D = c.bound.radius * rng.uniform(1.05, 20.0);
  c.eye_center = glm::vec3(glm::dvec3(c.bound.center) + D * random_unit(rng));
  c.half = c.bound.radius * static_cast<float>(std::exp(rng.uniform(std::log(0.005), std::log(2.0))));
  c.uv_height = rng.coin(0.2) ? 0.0f : rng.uniformf(-1.0f, 1.0f);
  return c;
}

std::string describe(const Case& c) {
  return "sphere (" + std::to_string(c.bound.center.x) + ", " + std::to_string(c.bound.center.y) + ", " +
         std::to_string(c.bound.center.z) + ") r " + std::to_string(c.bound.radius) + ", eye centre (" +
         std::to_string(c.eye_center.x) + ", " + std::to_string(c.eye_center.y) + ", " +
         std::to_string(c.eye_center.z) + "), half-size " + std::to_string(c.half) + ", uv_height " +
         std::to_string(c.uv_height);
}

bool in_unit_cube(const glm::vec4& c) {
  for (int k = 0; k < 4; ++k)
    if (!(c[k] >= 0.0f && c[k] <= 1.0f)) return false;
  return true;
}

}  // namespace

TEST(FitViewSlab, PlanesSitWhereDocumented) {
  const ls::Sphere bound{{1, -2, 0.5f}, 2.0f};
  const glm::vec3 eye{3, 4, 8};
  for (const float h : {-1.0f, 0.0f, 0.5f, 1.0f}) {
    const ls::TwoPlane slab = ls::fit_view_slab(bound, eye, 0.3f, {32, 32}, {256, 128}, h);
    const glm::vec3 z = glm::normalize(eye - bound.center);
    EXPECT_NEAR(glm::length(slab.frame().z - z), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::length(slab.frame().origin - bound.center), 0.0f, 1e-6f);
    // The eye centre is the middle of the (s,t) rectangle; the (u,v) rectangle's middle is at height h r.
    EXPECT_NEAR(glm::length(slab.st_point({0.5f, 0.5f, 0.5f, 0.5f}) - eye), 0.0f, 1e-5f);
    EXPECT_NEAR(glm::length(slab.uv_point({0.5f, 0.5f, 0.5f, 0.5f}) - (bound.center + h * bound.radius * z)), 0.0f,
                1e-5f);
    const ls::PlaneRect& st = slab.st_plane();
    EXPECT_GE(st.max.x, 0.3f);
    EXPECT_LE(st.max.x, 0.3f * 1.0011f);
    EXPECT_EQ(st.resolution, glm::uvec2(32, 32));
    EXPECT_EQ(slab.uv_plane().resolution, glm::uvec2(256, 128));
    EXPECT_GT(st.z, slab.uv_plane().z);  // rays travel from the eyes to the object
  }
  // Defaults: 32 x 32 (s,t), 256 x 256 (u,v), (u,v) through the centre.
  const ls::TwoPlane d = ls::fit_view_slab(bound, eye, 0.3f);
  EXPECT_EQ(d.extents(), (ls::Extents<4>{256, 256, 32, 32}));
  EXPECT_EQ(d.uv_plane().z, 0.0f);
}

TEST(FitViewSlab, EveryRayFromTheRegionThroughTheSphereIsInside) {
  SCOPED_TRACE(lightslab::test::seed_trace());
  Rng rng("FitViewSlab.EveryRayFromTheRegionThroughTheSphereIsInside");
  for (int k = 0; k < 300; ++k) {
    const Case c = random_case(rng);
    const ls::TwoPlane slab = ls::fit_view_slab(c.bound, c.eye_center, c.half, {8, 8}, {16, 16}, c.uv_height);
    const ls::Frame& f = slab.frame();
    int failures = 0;
    for (int i = 0; i < 400 && failures < 3; ++i) {
      // An eye in the square: inside, or on an edge or a corner.
      double sx = rng.uniform(-1, 1), sy = rng.uniform(-1, 1);
      if (rng.coin(0.3)) sx = rng.coin() ? 1.0 : -1.0;
      if (rng.coin(0.3)) sy = rng.coin() ? 1.0 : -1.0;
      const glm::dvec3 eye = glm::dvec3(c.eye_center) + double(c.half) * (sx * glm::dvec3(f.x) + sy * glm::dvec3(f.y));
      // A point of the ball: inside it, or on its surface (rays that graze it).
      const double rho = rng.coin(0.4) ? 1.0 : std::cbrt(rng.uniform());
      const glm::dvec3 q = glm::dvec3(c.bound.center) + rho * double(c.bound.radius) * random_unit(rng);
      const ls::Ray ray{glm::vec3(eye), glm::vec3(glm::normalize(q - eye))};
      const ls::Encoded<4> e = slab.encode(ray);
      if (e.status != QueryStatus::ok || !in_unit_cube(e.coord)) {
        ++failures;
        ADD_FAILURE() << describe(c) << ": eye offset (" << sx << ", " << sy << "), point at " << rho
                      << " r: status " << static_cast<int>(e.status) << ", coordinates (" << e.coord.x << ", "
                      << e.coord.y << ", " << e.coord.z << ", " << e.coord.w << ")";
      }
    }
    if (failures) return;
  }
}

TEST(FitViewSlab, ATinyRegionFarFromTheOriginHoldsItsEyes) {
  // Eyes 1e-3 apart 1000 units from the origin: float rounding of the eye positions is larger than
  // a relative margin of the region; the absolute part of the margin keeps them inside.
  SCOPED_TRACE(lightslab::test::seed_trace());
  Rng rng("FitViewSlab.ATinyRegionFarFromTheOriginHoldsItsEyes");
  const ls::Sphere bound{{1000, -700, 300}, 1.0f};
  const glm::vec3 eye_center = bound.center + glm::vec3(0.5f, 1.0f, 3.0f);
  const ls::TwoPlane slab = ls::fit_view_slab(bound, eye_center, 1e-3f, {32, 32}, {256, 256});
  const ls::Frame& f = slab.frame();
  for (int i = 0; i < 2000; ++i) {
    const double sx = rng.coin() ? rng.uniform(-1, 1) : (rng.coin() ? 1.0 : -1.0), sy = rng.uniform(-1, 1);
    const glm::dvec3 eye = glm::dvec3(eye_center) + 1e-3 * (sx * glm::dvec3(f.x) + sy * glm::dvec3(f.y));
    const glm::dvec3 q = glm::dvec3(bound.center) + double(bound.radius) * random_unit(rng);
    const ls::Encoded<4> e = slab.encode({glm::vec3(eye), glm::vec3(glm::normalize(q - eye))});
    ASSERT_EQ(e.status, QueryStatus::ok) << "eye offset (" << sx << ", " << sy << ")";
    ASSERT_TRUE(in_unit_cube(e.coord));
  }
}

TEST(FitViewSlab, TheUvRectangleIsTight) {
  // In the frame's (x, z) plane, the tangents to the sphere from the eye points (+-e, 0, D): one
  // of them must reach the (u,v) rectangle's border (up to the 1e-3 margin), and all encode ok.
  SCOPED_TRACE(lightslab::test::seed_trace());
  Rng rng("FitViewSlab.TheUvRectangleIsTight");
  for (int k = 0; k < 200; ++k) {
    const Case c = random_case(rng);
    const ls::TwoPlane slab = ls::fit_view_slab(c.bound, c.eye_center, c.half, {4, 4}, {16, 16}, c.uv_height);
    const ls::Frame& f = slab.frame();
    const double D = glm::length(glm::dvec3(c.eye_center) - glm::dvec3(c.bound.center)), r = c.bound.radius;
    double reach = 0.0;
    for (const double a : {double(c.half), -double(c.half)}) {
      const double R = std::sqrt(a * a + D * D);
      const double to_centre = std::atan2(-D, -a), spread = std::asin(r / R);
      for (const double side : {1.0, -1.0}) {
        const double th = to_centre + side * spread;
        const glm::dvec3 origin = glm::dvec3(f.origin) + a * glm::dvec3(f.x) + D * glm::dvec3(f.z);
        const glm::dvec3 dir = std::cos(th) * glm::dvec3(f.x) + std::sin(th) * glm::dvec3(f.z);
        const ls::Encoded<4> e = slab.encode({glm::vec3(origin), glm::vec3(dir)});
        ASSERT_EQ(e.status, QueryStatus::ok) << describe(c) << ": tangent from a = " << a;
        ASSERT_TRUE(in_unit_cube(e.coord)) << describe(c);
        reach = std::max(reach, std::abs(2.0 * double(e.coord.x) - 1.0));
      }
    }
    EXPECT_GT(reach, 0.997) << describe(c) << ": the (u,v) rectangle is larger than it needs to be";
  }
}

TEST(FitViewSlab, BadInputThrows) {
  const ls::Sphere ok{{0, 0, 0}, 1.0f};
  const glm::vec3 eye{0, 0, 3.6f};
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NO_THROW(ls::fit_view_slab(ok, eye, 0.1f));
  for (const float r : {0.0f, -1.0f, nan, inf})
    EXPECT_THROW(ls::fit_view_slab({{0, 0, 0}, r}, eye, 0.1f), ls::Error) << "radius " << r;
  EXPECT_THROW(ls::fit_view_slab({{nan, 0, 0}, 1.0f}, eye, 0.1f), ls::Error);
  EXPECT_THROW(ls::fit_view_slab({{0, inf, 0}, 1.0f}, eye, 0.1f), ls::Error);
  EXPECT_THROW(ls::fit_view_slab(ok, {0, nan, 3}, 0.1f), ls::Error);
  EXPECT_THROW(ls::fit_view_slab(ok, {inf, 0, 3}, 0.1f), ls::Error);
  // The eye centre inside the sphere, on it, or at its centre.
  EXPECT_THROW(ls::fit_view_slab(ok, {0, 0, 0.5f}, 0.1f), ls::Error);
  EXPECT_THROW(ls::fit_view_slab(ok, {0, 1, 0}, 0.1f), ls::Error);
  EXPECT_THROW(ls::fit_view_slab(ok, {0, 0, 0}, 0.1f), ls::Error);
  for (const float e : {0.0f, -0.1f, nan, inf})
    EXPECT_THROW(ls::fit_view_slab(ok, eye, e), ls::Error) << "half-size " << e;
  for (const float h : {-1.01f, 1.5f, nan, inf})
    EXPECT_THROW(ls::fit_view_slab(ok, eye, 0.1f, {32, 32}, {256, 256}, h), ls::Error) << "uv_height " << h;
  EXPECT_THROW(ls::fit_view_slab(ok, eye, 0.1f, {0, 32}, {256, 256}), ls::Error);
  EXPECT_THROW(ls::fit_view_slab(ok, eye, 0.1f, {32, 32}, {256, 0}), ls::Error);
  // The error names the function.
  try {
    ls::fit_view_slab(ok, eye, -1.0f);
    FAIL();
  } catch (const ls::Error& e) {
    EXPECT_NE(std::string(e.what()).find("fit_view_slab"), std::string::npos) << e.what();
  }
}
