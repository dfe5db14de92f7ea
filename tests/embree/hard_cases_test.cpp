// SPDX-License-Identifier: MIT
// The hard-case suite (issue 8, item 3), the cases other suites do not already hold, each with
// its error printed and bounded: indices of refraction 1.0001 and 4.0 against the sphere's closed
// form, chains of total internal reflection in a Porro prism and a cube against their closed
// forms, and the paper's 8-bit direction codes against half and float.
// (Held elsewhere: grazing rays at 89.9 degrees (tracer_test, two_plane_test), rays through edges
// and vertices (tracer_test), IOR 1 (tracer_test), map singularities, poles, equators and seams
// (env_param_test, env_resample_test), silhouettes (two_pass_test), far-from-origin fields and
// scenes (two_plane_test, tracer_test), NaN, infinity and huge inputs (two_plane_test,
// env_param_test, light_field_test, the fuzzers).)
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/tracer.hpp>
#include <lightslab/core/mesh.hpp>
#include <lightslab/param/slab_fit.hpp>

namespace ls = lightslab;

namespace {

double angle_between(const glm::vec3& a, const glm::vec3& b) {
  const glm::dvec3 x = glm::normalize(glm::dvec3(a)), y = glm::normalize(glm::dvec3(b));
  return std::atan2(glm::length(glm::cross(x, y)), glm::dot(x, y));
}

/// The sphere's exit direction for a ray along -z at impact parameter b in +x (radius 1).
glm::dvec3 sphere_exit(double b, double n) {
  const double ti = std::asin(b), tt = std::asin(b / n), delta = 2.0 * (ti - tt);
  return {-std::sin(delta), 0.0, -std::cos(delta)};
}

}  // namespace

TEST(HardCases, IndicesOfRefractionNearOneAndFour) {
  for (const double n : {1.0001, 4.0}) {
    ls::Scene scene;
    scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(static_cast<float>(n)));
    const ls::Tracer tracer(scene);
    double worst = 0.0, worst_deviation = 0.0;
    for (int k = 0; k <= 200; ++k) {
      const double b = 0.995 * k / 200.0;
      const auto r = tracer.trace(ls::Ray{{static_cast<float>(b), 0.0f, 10.0f}, {0, 0, -1}});
      ASSERT_EQ(r.end, ls::PathEnd::exit) << "n " << n << " b " << b;
      ASSERT_EQ(r.interactions, 2);
      const glm::dvec3 want = sphere_exit(b, n);
      worst = std::max(worst, angle_between(r.out.direction, glm::vec3(want)));
      worst_deviation = std::max(worst_deviation, std::acos(std::min(1.0, -want.z)));
    }
    std::printf("[ measure  ] IOR %g: worst exit direction error %.3g rad (largest deviation %.3g rad)\n", n, worst,
                worst_deviation);
    // Float rays: 4.6e-7 rad measured at IOR 1.0001, 1.5e-5 at IOR 4 (its steepest inner paths
    // at b near 0.995, where the exit direction is most sensitive to the entry point).
    EXPECT_LT(worst, n < 2.0 ? 2e-6 : 3e-5);
    // IOR 1.0001 bends by at most a few hundredths of a degree: the error stays far below that.
    if (n < 1.01) EXPECT_LT(worst, 0.01 * worst_deviation);
  }
}

TEST(HardCases, PorroPrismRetroReflectsByTwoTotalInternalReflections) {
  // A right-angle prism (legs at 45 degrees to the hypotenuse face y = 0): a ray entering the
  // hypotenuse near normal incidence meets each leg at about 45 degrees, beyond the critical
  // angle of glass (41.8 degrees), and leaves through the hypotenuse again: the two reflections
  // flip x and y, the entry and exit refractions undo each other, so out = (-dx, -dy, dz).
  ls::Scene scene;
  scene.add(ls::make_prism({-1.0f, 0.0f}, {1.0f, 0.0f}, {0.0f, 1.0f}, -2.0f, 2.0f), ls::Material::glass(1.5f));
  const ls::Tracer tracer(scene);
  std::mt19937 g(21);
  std::uniform_real_distribution<float> x0(0.05f, 0.8f), sgn(-1.0f, 1.0f), tilt(-0.06f, 0.06f);
  double worst = 0.0, worst_point = 0.0;
  for (int k = 0; k < 400; ++k) {
    const float x = (sgn(g) < 0.0f ? -1.0f : 1.0f) * x0(g);
    const glm::vec3 d = glm::normalize(glm::vec3(tilt(g), 1.0f, tilt(g)));
    const glm::vec3 at(x, 0.0f, 0.3f * sgn(g));
    const auto r = tracer.trace(ls::Ray{at - 3.0f * d, d});
    ASSERT_EQ(r.end, ls::PathEnd::exit) << k;
    ASSERT_EQ(r.interactions, 4) << "entry, two total internal reflections, exit";
    worst = std::max(worst, angle_between(r.out.direction, {-d.x, -d.y, d.z}));
    worst_point = std::max(worst_point, double(std::abs(r.out.origin.y)));
  }
  std::printf("[ measure  ] Porro prism: worst exit direction error %.3g rad, exit point off the face %.3g\n", worst,
              worst_point);
  EXPECT_LT(worst, 2e-6);
  EXPECT_LT(worst_point, 1e-5);
}

TEST(HardCases, TotalInternalReflectionChainsInACubeAndASquareRod) {
  // Rays entering the top of a glass block steeply bounce between the side faces (each a total
  // internal reflection at glass's index: the side incidence is beyond the critical angle) and
  // leave through the bottom: each reflection flips one component, the refractions at top and
  // bottom undo each other, so |out| = |in| component by component and out.z = in.z. A cube
  // holds chains of up to two reflections; a rod four times as tall, up to eight (a light pipe).
  for (const float h : {1.0f, 4.0f}) {
    ls::Scene scene;
    scene.add(ls::make_box({-1, -1, -h}, {1, 1, h}), ls::Material::glass(1.5f));
    const ls::Tracer tracer(scene, {.max_interactions = 32});
    std::mt19937 g(5);
    std::uniform_real_distribution<float> u(-0.9f, 0.9f), ang(0.6f, 1.4f), az(0.0f, 6.2831853f);
    double worst = 0.0;
    int chains = 0, longest = 0, bottom = 0;
    for (int k = 0; k < 600; ++k) {
      const float a = ang(g), b = az(g);
      const glm::vec3 d{std::sin(a) * std::cos(b), std::sin(a) * std::sin(b), -std::cos(a)};
      const glm::vec3 at{u(g), u(g), h};
      const auto r = tracer.trace(ls::Ray{at - 3.0f * d, d});
      ASSERT_EQ(r.end, ls::PathEnd::exit) << k;
      if (std::abs(r.out.origin.z + h) > 1e-4f * h) continue;  // not out through the bottom
      ++bottom;
      const glm::vec3 o = r.out.direction;
      worst = std::max({worst, double(std::abs(std::abs(o.x) - std::abs(d.x))),
                        double(std::abs(std::abs(o.y) - std::abs(d.y))), double(std::abs(o.z - d.z))});
      chains += r.interactions >= 4;  // entry, at least two reflections, exit
      longest = std::max<int>(longest, r.interactions - 2);
    }
    std::printf("[ measure  ] glass block 2 x 2 x %g: %d rays out through the bottom, %d after chains of 2 or more "
                "total internal reflections (longest %d); worst component error %.3g\n",
                2.0 * h, bottom, chains, longest, worst);
    EXPECT_GT(bottom, 300);
    EXPECT_GT(chains, h > 1.0f ? 200 : 50);
    EXPECT_GE(longest, h > 1.0f ? 6 : 2);
    EXPECT_LT(worst, 2e-5);
  }
}

TEST(HardCases, EightBitDirectionCodesAgainstHalfAndFloat) {
  // The paper's 8-bit coding of directions: each component as (d + 1) / 2 in 8 bits. Against the
  // float field at its own samples (the coding alone) and against the sphere's closed form
  // through interpolation (what a render sees).
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  const ls::Tracer tracer(scene);
  const ls::TwoPlane slab = ls::fit_slab(ls::Sphere{{0, 0, 0}, 1.0f}, {0, 0, 1}, 20.0f, {6, 6}, {48, 48});
  const auto f32 = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab).slabs[0]);
  const auto f16 = std::move(ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slab).slabs[0]);
  const auto u8 = std::move(ls::bake<ls::Covered<ls::Direction3<ls::Unorm8>>>(tracer, slab).slabs[0]);
  double code16 = 0.0, code8 = 0.0;
  for (std::uint32_t i = 0; i < f32.size(); ++i) {
    const ls::Extents<4> idx{i % 48, (i / 48) % 48, (i / 2304) % 6, i / 13824};
    const ls::Ray q = f32.sample_query(idx);
    const auto a = f32.nearest_sample(q);
    const auto b = f16.nearest_sample(q);
    const auto c = u8.nearest_sample(q);
    if (!(a.value.coverage > 0.0f)) continue;
    const glm::vec3 da(a.value.value.x, a.value.value.y, a.value.value.z);
    using T16 = ls::sample_traits<ls::Covered<ls::Direction3<ls::Half>>>;
    using T8 = ls::sample_traits<ls::Covered<ls::Direction3<ls::Unorm8>>>;
    code16 = std::max(code16, angle_between(da, T16::decode(T16::load(b.value)).value));
    code8 = std::max(code8, angle_between(da, T8::decode(T8::load(c.value)).value));
  }
  // Through interpolation, against the closed form, at rays along -z through the sphere.
  double lerp32 = 0.0, lerp16 = 0.0, lerp8 = 0.0;
  for (int k = 0; k <= 60; ++k) {
    const double b = 0.9 * k / 60.0;
    const ls::Ray r{{static_cast<float>(b), 0.0f, 5.0f}, {0, 0, -1}};
    const glm::vec3 want(sphere_exit(b, 1.5));
    lerp32 = std::max(lerp32, angle_between(f32.lookup(r).value.value, want));
    lerp16 = std::max(lerp16, angle_between(f16.lookup(r).value.value, want));
    lerp8 = std::max(lerp8, angle_between(u8.lookup(r).value.value, want));
  }
  std::printf("[ measure  ] direction codes at their samples: half %.3g rad, 8-bit %.3g rad from float; interpolated "
              "against the closed form: float %.3g, half %.3g, 8-bit %.3g rad\n",
              code16, code8, lerp32, lerp16, lerp8);
  EXPECT_LT(code16, 1e-3);
  EXPECT_LT(code8, 1.5 * std::sqrt(3.0) / 255.0);  // half a code step per component, at most
  EXPECT_LT(lerp16, lerp32 + 1e-3);
  EXPECT_LT(lerp8, lerp32 + 1.5 * std::sqrt(3.0) / 255.0);
}
