// SPDX-License-Identifier: MIT
// The tracer against closed forms: the sphere's refraction, IOR 1, a parallel-faced slab, total
// internal reflection in a cube, mirrors, far-from-origin scenes, edges and vertices.
#include <gtest/gtest.h>

#include <bit>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <atomic>
#include <string>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include <lightslab/bake/tracer.hpp>
#include <lightslab/core/mesh.hpp>

#include "support/measure.hpp"

namespace ls = lightslab;

namespace {

/// Closed form for a ray along -z at impact parameter b (in +x) through a glass sphere of radius R
/// at the origin: exit point and direction after two refractions (no internal reflection).
struct SphereClosedForm {
  glm::vec3 exit_point;
  glm::vec3 exit_dir;
  float theta_i, theta_t;
};

SphereClosedForm sphere_closed_form(double b, double R, double n) {
  const double ti = std::asin(b / R);
  const double tt = std::asin(std::sin(ti) / n);
  const double phi2 = ti + std::numbers::pi - 2.0 * tt;  // polar angle from +z towards +x
  const double delta = 2.0 * (ti - tt);
  return {glm::vec3(R * std::sin(phi2), 0.0, R * std::cos(phi2)), glm::vec3(-std::sin(delta), 0.0, -std::cos(delta)),
          static_cast<float>(ti), static_cast<float>(tt)};
}

double angle_between(const glm::vec3& a, const glm::vec3& b) {
  const glm::dvec3 x = glm::normalize(glm::dvec3(a)), y = glm::normalize(glm::dvec3(b));
  return std::atan2(glm::length(glm::cross(x, y)), glm::dot(x, y));
}

}  // namespace

TEST(Tracer, AnalyticSphereMatchesClosedForm) {
  for (double n : {1.1, 1.5, 2.4}) {
    ls::Scene scene;
    scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(static_cast<float>(n)));
    ls::Tracer tracer(scene);
    double worst = 0.0, worst_point = 0.0;
    for (int k = 0; k <= 99; ++k) {
      const double b = 0.99 * k / 99.0;
      const auto cf = sphere_closed_form(b, 1.0, n);
      const auto r = tracer.trace(ls::Ray{{static_cast<float>(b), 0.0f, 10.0f}, {0, 0, -1}});
      ASSERT_EQ(r.end, ls::PathEnd::exit) << "b " << b;
      ASSERT_EQ(r.interactions, 2);
      worst = std::max(worst, angle_between(r.out.direction, cf.exit_dir));
      worst_point = std::max(worst_point, double(glm::length(r.out.origin - cf.exit_point)));
      const float F = ls::fresnel_dielectric(std::cos(cf.theta_i), 1.0f, static_cast<float>(n));
      EXPECT_NEAR(r.fresnel, F, 1e-5);
      EXPECT_NEAR(r.transmittance, (1.0f - F) * (1.0f - F), 2e-5);
    }
    EXPECT_LT(worst, 1e-5) << "ior " << n;
    EXPECT_LT(worst_point, 1e-5) << "ior " << n;
  }
}

TEST(Tracer, PacketsAgreeWithSingleRays) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  std::vector<ls::Ray> rays;
  for (int i = 0; i < 37; ++i) rays.push_back({{-1.2f + 0.065f * i, 0.3f, 5.0f}, glm::normalize(glm::vec3(0.01f * i, 0, -1))});
  std::vector<ls::TraceResult> out(rays.size());
  tracer.trace(rays, out);
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const auto one = tracer.trace(rays[i]);
    EXPECT_EQ(one.end, out[i].end);
    EXPECT_LT(angle_between(one.out.direction, out[i].out.direction), 1e-6);
  }
}

namespace {
// Every ray of `rays` traced in packets (whole paths, and first segments then ray by ray) against
// one at a time, bit for bit; returns the number of hits and of paths with more than two
// interactions.
std::pair<int, int> expect_packets_are_single_rays(const ls::Tracer& tracer, const std::vector<ls::Ray>& rays) {
  auto bits = [](float x) { return std::bit_cast<std::uint32_t>(x); };
  int hits = 0, long_paths = 0;
  for (const ls::Packets mode : {ls::Packets::whole_paths, ls::Packets::first_segment}) {
    std::vector<ls::TraceResult> out(rays.size());
    tracer.trace(rays, out, mode);
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const auto one = tracer.trace(rays[i]);
      const ls::TraceResult& p = out[i];
      EXPECT_EQ(one.end, p.end) << i;
      EXPECT_EQ(one.interactions, p.interactions) << i;
      EXPECT_EQ(one.segments, p.segments) << i;
      for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(bits(one.out.origin[c]), bits(p.out.origin[c])) << i;
        EXPECT_EQ(bits(one.out.direction[c]), bits(p.out.direction[c])) << i;
        EXPECT_EQ(bits(one.reflected[c]), bits(p.reflected[c])) << i;
        EXPECT_EQ(bits(one.first_point[c]), bits(p.first_point[c])) << i;
        EXPECT_EQ(bits(one.first_normal[c]), bits(p.first_normal[c])) << i;
      }
      EXPECT_EQ(bits(one.fresnel), bits(p.fresnel)) << i;
      EXPECT_EQ(bits(one.transmittance), bits(p.transmittance)) << i;
      if (mode == ls::Packets::whole_paths) {
        hits += one.hit();
        long_paths += one.interactions > 2 && one.end == ls::PathEnd::exit;
      }
    }
  }
  return {hits, long_paths};
}
}  // namespace

TEST(Tracer, PacketsOfAnalyticScenesAreSingleRaysBitForBit) {
  // Whole paths in packets (the lanes' bookkeeping and the sphere's roots several at a time)
  // against one ray at a time, bit for bit: glass and mirror spheres, hits, misses, grazing lines
  // and total internal reflection, in packets that are full and not.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  scene.add(ls::Sphere{{2.5f, 0.2f, -0.5f}, 0.6f}, ls::Material::mirror());
  ls::Tracer tracer(scene);
  std::vector<ls::Ray> rays;
  for (int i = 0; i < 203; ++i) {
    const float x = -1.3f + 4.6f * static_cast<float>(i % 29) / 28.0f, y = -1.1f + 2.2f * static_cast<float>(i / 29) / 6.0f;
    rays.push_back({{x, y, 6.0f}, glm::normalize(glm::vec3(0.02f * static_cast<float>(i % 7) - 0.06f, 0.01f, -1.0f))});
  }
  rays.push_back({{1.0f, 0.0f, 6.0f}, {0, 0, -1}});  // grazing the glass sphere
  rays.push_back({{0.0f, 0.0f, 6.0f}, {0, 0, -1}});  // through its centre
  const auto [hits, tir] = expect_packets_are_single_rays(tracer, rays);
  EXPECT_GT(hits, 60);
  EXPECT_GT(tir, 0) << "some paths reflect inside the glass or off the mirror";
}

TEST(Tracer, PacketsOfMeshAndMixedScenesAreSingleRaysBitForBit) {
  // The same for triangles (smooth shading normals, a mirror box) and for a scene of both kinds,
  // where a packet's lanes hit different objects. (Not lines exactly through edges or vertices:
  // there Embree's packet and single-ray traversals may break the tie differently, and both
  // answers are right; RaysThroughEdgesAndVerticesNeitherLeakNorDoubleHit tests them.)
  for (const bool mixed : {false, true}) {
    ls::Scene scene;
    scene.add(ls::make_icosphere(ls::Sphere{{0, 0, 0}, 1.0f}, 2, true), ls::Material::glass(1.7f));
    scene.add(ls::make_box({1.5f, -0.5f, -0.5f}, {2.5f, 0.5f, 0.5f}), ls::Material::mirror());
    if (mixed) scene.add(ls::Sphere{{-2.2f, 0.3f, 0.0f}, 0.8f}, ls::Material::glass(1.33f));
    ls::Tracer tracer(scene);
    std::vector<ls::Ray> rays;
    for (int i = 0; i < 29 * 29; ++i) {
      const float x = -3.2f + 6.0f * static_cast<float>(i % 29) / 28.0f, y = -1.1f + 2.2f * static_cast<float>(i / 29) / 28.0f;
      rays.push_back({{x, y, 6.0f}, glm::normalize(glm::vec3(0.015f * static_cast<float>(i % 5) - 0.03f, 0.01f, -1.0f))});
    }
    const auto [hits, long_paths] = expect_packets_are_single_rays(tracer, rays);
    EXPECT_GT(hits, 200) << mixed;
    EXPECT_GT(long_paths, 0) << mixed;
  }
}

TEST(Tracer, IorOneIsTheIdentity) {
  ls::Scene scene;
  scene.add(ls::make_icosphere({{0.1f, -0.2f, 0.0f}, 1.0f}, 3, true), ls::Material::glass(1.0f));
  scene.add(ls::Sphere{{3.0f, 0.0f, 0.0f}, 0.7f}, ls::Material::glass(1.0f));
  ls::Tracer tracer(scene);
  int hits = 0;
  double direction = 0.0, off_line = 0.0;
  for (int i = 0; i < 400; ++i) {
    const float x = -1.2f + 5.0f * (i % 20) / 19.0f, y = -1.2f + 2.4f * (i / 20) / 19.0f;
    const ls::Ray in{{x, y, 4.0f}, glm::normalize(glm::vec3(0.05f, -0.03f, -1.0f))};
    const auto r = tracer.trace(in);
    ASSERT_TRUE(r.valid());
    hits += r.hit();
    direction = std::max(direction, angle_between(r.out.direction, in.direction));
    // The exit point lies on the incoming line.
    const glm::vec3 rel = r.out.origin - in.origin;
    off_line = std::max(off_line, double(glm::length(rel - glm::dot(rel, in.direction) * in.direction)));
    if (r.hit()) {
      EXPECT_LT(r.fresnel, 1e-12f);
    }
  }
  EXPECT_GT(hits, 100);
  EXPECT_TRUE(lightslab::test::within_bound("IOR 1 (icosphere and sphere): exit direction against the incoming (rad)", direction, 2e-6));
  EXPECT_TRUE(lightslab::test::within_bound("IOR 1: exit point off the incoming line", off_line, 2e-5));
}

TEST(Tracer, ParallelFacedSlabShiftsWithoutTurning) {
  ls::Scene scene;
  const float n = 1.5f, thick = 0.5f;
  scene.add(ls::make_box({-10, -10, -thick}, {10, 10, 0}), ls::Material::glass(n));
  ls::Tracer tracer(scene);
  for (float deg : {0.0f, 10.0f, 30.0f, 60.0f, 85.0f}) {
    const float a = glm::radians(deg);
    const glm::vec3 d{std::sin(a), 0.0f, -std::cos(a)};
    const auto r = tracer.trace({-d / std::abs(d.z), d});  // enters at the origin
    ASSERT_EQ(r.end, ls::PathEnd::exit) << deg;
    EXPECT_EQ(r.interactions, 2);
    EXPECT_LT(angle_between(r.out.direction, d), 2e-6) << deg;
    // Lateral position of the exit point: thick * tan(theta_t).
    const float tt = std::asin(std::sin(a) / n);
    EXPECT_NEAR(r.out.origin.x, thick * std::tan(tt), 2e-6f) << deg;
    EXPECT_NEAR(r.out.origin.z, -thick, 2e-6f);
  }
}

TEST(Tracer, CubeTotalInternalReflectionWhereTheCriticalAngleSaysSo) {
  // A ray entering the top face at incidence a refracts to t; it meets a side face at 90 - t,
  // which reflects totally iff 90 - t exceeds the critical angle asin(1/n).
  for (float n : {1.2f, 1.5f}) {
    ls::Scene scene;
    scene.add(ls::make_box({-1, -1, -1}, {1, 1, 1}), ls::Material::glass(n));
    ls::Tracer tracer(scene);
    int tir = 0, refracted = 0;
    for (float deg = 20.0f; deg <= 88.0f; deg += 4.0f) {
      const float a = glm::radians(deg);
      const glm::vec3 d{std::sin(a), 0.0f, -std::cos(a)};
      const glm::vec3 entry{0.95f, 0.0f, 1.0f};
      const auto r = tracer.trace({entry - 2.0f * d, d});
      ASSERT_EQ(r.end, ls::PathEnd::exit);
      const float tt = std::asin(std::sin(a) / n);
      const bool must_tir = glm::half_pi<float>() - tt > std::asin(1.0f / n);
      if (must_tir) {
        ++tir;
        // Reflected at x = 1, leaves through the bottom with the x component mirrored.
        EXPECT_EQ(r.interactions, 3) << deg;
        EXPECT_LT(angle_between(r.out.direction, {-d.x, 0.0f, d.z}), 5e-6) << deg;
        EXPECT_NEAR(r.out.origin.z, -1.0f, 1e-5f);
      } else {
        ++refracted;
        EXPECT_EQ(r.interactions, 2) << deg;
        EXPECT_NEAR(r.out.origin.x, 1.0f, 1e-5f) << deg;  // out through the side face
      }
    }
    if (n == 1.5f) {
      EXPECT_GT(tir, 0);
      EXPECT_EQ(refracted, 0);
    } else {
      EXPECT_GT(tir, 0);
      EXPECT_GT(refracted, 0);
    }
  }
}

TEST(Tracer, MirrorSphereReflectsAboutTheNormal) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 2.0f}, ls::Material::mirror());
  ls::Tracer tracer(scene);
  for (int k = 0; k < 50; ++k) {
    const double b = 1.98 * k / 49.0;
    const auto r = tracer.trace({{static_cast<float>(b), 0.0f, 10.0f}, {0, 0, -1}});
    ASSERT_EQ(r.end, ls::PathEnd::exit);
    EXPECT_EQ(r.interactions, 1);
    EXPECT_FLOAT_EQ(r.fresnel, 1.0f);
    const double ti = std::asin(b / 2.0);
    // Deviated by pi - 2 theta_i, towards +x.
    const glm::vec3 want(std::sin(2 * ti), 0.0, std::cos(2 * ti));
    EXPECT_LT(angle_between(r.out.direction, want), 2e-6) << b;
    EXPECT_LT(angle_between(r.reflected, want), 2e-6) << b;
  }
}

TEST(Tracer, FarFromTheOriginGivesTheSameDirections) {
  const glm::vec3 shift{1e4f, -1e4f, 1e4f};
  auto build = [&](ls::Scene& s, bool far) {
    const glm::mat4 m = glm::translate(glm::mat4(1.0f), far ? shift : glm::vec3(0.0f));
    s.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f), m);
    s.add(ls::make_icosphere({{2.5f, 0.0f, 0.0f}, 1.0f}, 2, false), ls::Material::glass(1.5f), m);
  };
  ls::Scene near_scene, far_scene;
  build(near_scene, false);
  build(far_scene, true);
  ls::Tracer near_tracer(near_scene), far_tracer(far_scene);
  double worst = 0.0;
  int hits = 0;
  for (int i = 0; i < 64; ++i)
    for (int j = 0; j < 16; ++j) {
      // Origins on a 1/64 grid: exactly representable both near and 1e4 away.
      const glm::vec3 o{-1.0f + i / 16.0f, -0.5f + j / 16.0f, 5.0f};
      const glm::vec3 d = glm::normalize(glm::vec3(0.125f, 0.0625f, -1.0f));
      const auto a = near_tracer.trace({o, d});
      const auto b = far_tracer.trace({o + shift, d});
      ASSERT_EQ(a.end, b.end);
      hits += a.hit();
      worst = std::max(worst, angle_between(a.out.direction, b.out.direction));
    }
  EXPECT_GT(hits, 300);
  EXPECT_TRUE(lightslab::test::within_bound("scene 1e4 from the origin: exit directions against the centred scene (rad)", worst, 1e-6));
}

TEST(Tracer, RaysThroughEdgesAndVerticesNeitherLeakNorDoubleHit) {
  // A flat icosphere, IOR 1: every ray that meets it enters once and leaves once. Rays aimed at
  // every vertex and at every edge midpoint, and a dense grid.
  const auto mesh = ls::make_icosphere({{0, 0, 0}, 1.0f}, 2, false);
  ls::Scene scene;
  scene.add(mesh, ls::Material::glass(1.0f));
  ls::Tracer tracer(scene);
  std::vector<glm::vec3> targets = mesh.positions;
  for (const auto& t : mesh.triangles)
    for (int e = 0; e < 3; ++e) targets.push_back(0.5f * (mesh.positions[t[e]] + mesh.positions[t[(e + 1) % 3]]));
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 200; ++j) targets.push_back({-1.0f + i / 99.5f, -1.0f + j / 99.5f, 0.0f});
  long leaks = 0, wrong = 0, hits = 0;
  for (const auto& p : targets) {
    const glm::vec3 d = glm::normalize(glm::vec3(0.0f, 0.0f, -1.0f));
    const auto r = tracer.trace({glm::vec3(p.x, p.y, 3.0f), d});
    if (r.end == ls::PathEnd::leak) {
      ++leaks;
    }
    if (r.hit()) {
      ++hits;
      if (r.interactions != 2) ++wrong;
    }
  }
  EXPECT_TRUE(lightslab::test::within_bound("rays through icosphere vertices and edges: leaks", double(leaks), 0.0));
  EXPECT_TRUE(lightslab::test::within_bound("rays through icosphere vertices and edges: hits not entering once and leaving once",
                                            double(wrong), 0.0));
  EXPECT_GT(hits, 30000);
}

TEST(Tracer, OpenMeshesAndBounceLimitsAreFlagged) {
  auto cube = ls::make_box({-1, -1, -1}, {1, 1, 1});
  cube.triangles.erase(cube.triangles.begin() + 2, cube.triangles.begin() + 4);  // remove the -z face
  ls::Scene scene;
  scene.add(cube, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const auto r = tracer.trace({{0.2f, 0.1f, 5.0f}, {0, 0, -1}});
  EXPECT_EQ(r.end, ls::PathEnd::leak);
  EXPECT_FALSE(r.valid());

  ls::Scene closed;
  closed.add(ls::make_box({-1, -1, -1}, {1, 1, 1}), ls::Material::glass(1.5f));
  ls::Tracer limited(closed, {.max_interactions = 2});
  const glm::vec3 d = glm::normalize(glm::vec3(std::sin(1.3f), 0.0f, -std::cos(1.3f)));
  const auto b = limited.trace({glm::vec3(0.95f, 0.0f, 1.0f) - 2.0f * d, d});  // needs 3 interactions
  EXPECT_EQ(b.end, ls::PathEnd::bounce_limit);
  EXPECT_EQ(b.interactions, 2);
}

TEST(Tracer, InvalidRaysPassUnchanged) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (const ls::Ray& in : {ls::Ray{{0, 0, 5}, {0, 0, 0}}, ls::Ray{{nan, 0, 5}, {0, 0, -1}},
                            ls::Ray{{0, 0, 5}, {0, std::numeric_limits<float>::infinity(), -1}}}) {
    const auto r = tracer.trace(in);
    EXPECT_EQ(r.end, ls::PathEnd::miss);
    EXPECT_EQ(r.segments, 0);
  }
  EXPECT_THROW(ls::Material::glass(-1.0f), ls::Error);
  EXPECT_THROW(ls::Material::glass(nan), ls::Error);
  ls::Scene empty;
  EXPECT_THROW(ls::Tracer{empty}, ls::Error);
  ls::Scene s2;
  EXPECT_THROW(s2.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f), glm::scale(glm::mat4(1.0f), {1, 2, 1})),
               ls::Error);
}

TEST(Tracer, TessellatedSphereApproachesTheClosedForm) {
  // Smooth-shaded icospheres: the direction error against the analytic sphere shrinks with
  // tessellation. Documented bound: below 2e-2 rad at 20480 triangles (subdivision 5), for
  // impact parameters up to 0.9 R.
  double previous = 1e9;
  for (unsigned sub : {3u, 4u, 5u}) {
    ls::Scene scene;
    scene.add(ls::make_icosphere({{0, 0, 0}, 1.0f}, sub, true), ls::Material::glass(1.5f));
    ls::Tracer tracer(scene);
    double worst = 0.0;
    for (int k = 0; k <= 60; ++k)
      for (int phi = 0; phi < 8; ++phi) {
        const double b = 0.9 * k / 60.0, ph = phi * 0.785398;
        const auto cf = sphere_closed_form(b, 1.0, 1.5);
        const auto r = tracer.trace({{static_cast<float>(b * std::cos(ph)), static_cast<float>(b * std::sin(ph)), 5.0f},
                                     {0, 0, -1}});
        ASSERT_EQ(r.end, ls::PathEnd::exit);
        const glm::vec3 want{static_cast<float>(cf.exit_dir.x * std::cos(ph)), static_cast<float>(cf.exit_dir.x * std::sin(ph)),
                             cf.exit_dir.z};
        worst = std::max(worst, angle_between(r.out.direction, want));
      }
    EXPECT_LT(worst, previous) << sub;
    previous = worst;
    if (sub == 5) {
      EXPECT_LT(worst, 2e-2);
    }
    RecordProperty("worst_rad_sub" + std::to_string(sub), std::to_string(worst));
    std::printf("icosphere subdivision %u: worst direction error %.3g rad\n", sub, worst);
  }
}

TEST(Tracer, GrazingRaysAt89Point9Degrees) {
  // A parallel-faced slab at 89.9 degrees of incidence: still no turn, and the lateral shift of
  // the closed form thick * tan(theta_t).
  ls::Scene scene;
  const float n = 1.5f, thick = 0.5f;
  scene.add(ls::make_box({-100, -100, -thick}, {100, 100, 0}), ls::Material::glass(n));
  ls::Tracer tracer(scene);
  const double a = 89.9 * std::numbers::pi / 180.0;
  const glm::vec3 d(static_cast<float>(std::sin(a)), 0.0f, static_cast<float>(-std::cos(a)));
  const auto r = tracer.trace({-d / std::abs(d.z), d});
  ASSERT_EQ(r.end, ls::PathEnd::exit);
  EXPECT_EQ(r.interactions, 2);
  EXPECT_TRUE(lightslab::test::within_bound("glass plate at 89.9 degrees incidence: exit direction against the incoming (rad)",
                                            angle_between(r.out.direction, d), 1e-4));
  const double tt = std::asin(std::sin(a) / n);
  EXPECT_TRUE(lightslab::test::within_bound("glass plate at 89.9 degrees incidence: lateral shift against thick tan(theta_t)",
                                            std::abs(r.out.origin.x - thick * std::tan(tt)), 1e-4));
  // Fresnel at grazing incidence approaches 1.
  EXPECT_GT(r.fresnel, 0.98f);

  // Rays grazing the analytic sphere: impact parameters up to 1 - 1e-6 still match the closed
  // form (the deviation then approaches 2 (90 deg - theta_c)); the error grows as the problem's
  // conditioning worsens, so the bound is looser than the 1e-5 of the bulk.
  ls::Scene sphere_scene;
  sphere_scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(n));
  ls::Tracer st(sphere_scene);
  double grazing_sphere = 0.0;
  for (double b : {0.999, 0.9999, 0.99999, 0.999999}) {
    const auto cf = sphere_closed_form(b, 1.0, n);
    const auto t = st.trace({{static_cast<float>(b), 0.0f, 10.0f}, {0, 0, -1}});
    ASSERT_EQ(t.end, ls::PathEnd::exit) << b;
    grazing_sphere = std::max(grazing_sphere, angle_between(t.out.direction, cf.exit_dir));
  }
  EXPECT_TRUE(lightslab::test::within_bound(
      "sphere at impact parameters 0.999 to 1 - 1e-6 (up to 89.9 degrees to the surface): exit direction (rad)", grazing_sphere,
      2e-3));
}

#if defined(LIGHTSLAB_TEST_HAVE_MESH)
#include <lightslab/io/mesh.hpp>

TEST(Tracer, ShippedMeshesAreClosedAndDoNotLeak) {
  // The shipped bunny (OBJ, and the Draco-compressed GLB) traced from six sides on dense grids:
  // both meshes are closed (no boundary edge), so no path may leak. (Open meshes are tested with
  // a cube missing a face in OpenMeshesAndBounceLimitsAreFlagged.)
  for (const char* name : {"bunny.obj", "bunny.glb"}) {
    auto mesh = ls::load_mesh(std::filesystem::path(LIGHTSLAB_TEST_DATA) / name);
    mesh.compute_vertex_normals();
    const ls::Bounds3 b = mesh.bounds();
    ls::Scene scene;
    scene.add(std::move(mesh), ls::Material::glass(1.5f));
    ls::Tracer tracer(scene);
    const glm::vec3 c = b.center();
    const float r = b.radius();
    long leaks = 0, hits = 0;
    for (int axis = 0; axis < 6; ++axis) {
      glm::vec3 d(0.0f);
      d[axis / 2] = axis % 2 ? 1.0f : -1.0f;
      const glm::vec3 e1 = glm::vec3(d.y != 0 || d.z != 0 ? 1 : 0, d.x != 0 ? 1 : 0, 0);
      const glm::vec3 e2 = glm::cross(d, e1);
      for (int i = 0; i < 60; ++i)
        for (int j = 0; j < 60; ++j) {
          const glm::vec3 o = c - 2.0f * r * d + r * ((i - 29.5f) / 30.0f) * e1 + r * ((j - 29.5f) / 30.0f) * e2;
          const auto t = tracer.trace({o, d});
          hits += t.hit();
          leaks += t.end == ls::PathEnd::leak;
        }
    }
    EXPECT_GT(hits, 3500) << name;
    EXPECT_EQ(leaks, 0) << name;
  }
}
#endif

// ---- faults --------------------------------------------------------------------------------

TEST(Faults, EmbreeRunningOutOfMemoryIsAnErrorNamingTheCall) {
  // Embree's memory monitor may refuse an allocation: Embree then fails with
  // RTC_ERROR_OUT_OF_MEMORY, as on a machine without memory. Refuse everything past a budget.
  static std::atomic<long long> budget{0};
  ls::EmbreeDevice device;
  rtcSetDeviceMemoryMonitorFunction(
      device.get(),
      [](void*, ssize_t bytes, bool) -> bool { return bytes <= 0 || budget.fetch_sub(bytes) - bytes >= 0; }, nullptr);
  budget = 0;
  ls::Scene scene(device);
  scene.add(ls::make_icosphere({{0, 0, 0}, 1}, 4), ls::Material::glass(1.5f));
  std::string error;
  try {
    scene.commit();
  } catch (const ls::Error& e) {
    error = e.what();
  }
  EXPECT_NE(error.find("Embree: "), std::string::npos) << error;
  EXPECT_NE(error.find("out of memory"), std::string::npos) << error;
  // The same scene on a device with memory commits and traces.
  budget = 1LL << 40;
  ls::Scene ok(device);
  ok.add(ls::make_icosphere({{0, 0, 0}, 1}, 4), ls::Material::glass(1.5f));
  ok.commit();
  EXPECT_EQ(ls::Tracer(ok).trace({{0, 0, 3}, {0, 0, -1}}).end, ls::PathEnd::exit);
}
