// SPDX-License-Identifier: MIT
// The two-pass renderer against the direct reference: a baked glass sphere rendered through a
// lat-long environment converges to the direct trace as the field's resolution grows; the
// environment is exchanged without re-baking; the Fresnel model is F * reflection + (1 - F) *
// refraction per pixel; rays that miss see the environment itself.
#include <gtest/gtest.h>

#include <cmath>

#include <glm/geometric.hpp>

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/sphere_map.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/two_pass.hpp>

namespace ls = lightslab;

namespace {

using Env = ls::EnvironmentMap<ls::LatLong>;

/// A smooth analytic environment sampled into a lat-long map.
Env make_env(int variant, std::uint32_t w = 256) {
  Env env(ls::LatLong(w, w / 2));
  env.fill([variant](const glm::vec3& d) {
    const glm::vec3 a = variant == 0 ? glm::vec3(0.6f + 0.4f * d.x, 0.5f + 0.5f * d.y, 0.7f - 0.3f * d.z)
                                     : glm::vec3(0.5f + 0.5f * d.z, 0.4f + 0.3f * d.x * d.y, 0.5f - 0.5f * d.y);
    return glm::max(a, glm::vec3(0.0f));
  });
  return env;
}

double rmse(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b, const std::vector<float>* mask = nullptr) {
  double s = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (mask && (*mask)[i] < 1.0f) continue;
    const glm::vec3 d = a[i] - b[i];
    s += glm::dot(d, d) / 3.0;
    ++n;
  }
  return std::sqrt(s / static_cast<double>(std::max<std::size_t>(n, 1)));
}

using Refr = ls::LightField<ls::Covered<ls::Direction3<float>>, ls::TwoPlane, ls::Cpu<>>;
using Refl = ls::LightField<ls::Covered<ls::Reflection<float>>, ls::TwoPlane, ls::Cpu<>>;

}  // namespace

TEST(TwoPass, ConvergesToTheDirectReferenceAndMissesSeeTheEnvironment) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const Env env = make_env(0);
  auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
  const ls::PinholeCamera cam({0.11f, 0.07f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 96, 96);
  const auto ref = ls::render_reference(scene, cam, env_fn);
  double previous = 1e9;
  for (unsigned k : {0u, 1u, 2u}) {
    const unsigned st = 4u << k, uv = 16u << k;  // up to 16x16 x 64x64: cheap enough under the sanitizers
    const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {st, st}, {uv, uv});
    const auto refr = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab).slabs[0]);
    ls::TwoPassRenderer<Refr, Refl, Env> r(refr, nullptr, env);
    const auto& frame = r.render(cam);
    // Interior pixels (the whole footprint hit, in the field and in the reference).
    std::vector<float> inside(frame.coverage.size());
    for (std::size_t i = 0; i < inside.size(); ++i) inside[i] = frame.coverage[i] >= 1.0f && ref.coverage[i] >= 1.0f;
    const double e = rmse(frame.pixels, ref.pixels, &inside);
    std::printf("two-pass vs reference, st %u uv %u: interior RMSE %.5f\n", st, uv, e);
    EXPECT_LT(e, 0.7 * previous) << k;
    previous = e;
    // Pixels whose ray misses the object see the environment along the ray, exactly.
    for (std::uint32_t i = 0; i < cam.pixel_count(); ++i)
      if (frame.coverage[i] == 0.0f && ref.coverage[i] == 0.0f) {
        ASSERT_EQ(frame.pixels[i], env.lookup(cam.ray(i % 96, i / 96).direction).value) << i;
      }
  }
  EXPECT_LT(previous, 0.01);
}

TEST(TwoPass, TheEnvironmentIsExchangedWithoutRebaking) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {8, 8}, {32, 32});
  const auto refr = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab).slabs[0]);
  const Env a = make_env(0), b = make_env(1);
  const ls::PinholeCamera cam({0.0f, 0.1f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 48, 48);
  ls::TwoPassRenderer<Refr, Refl, Env> r(refr, nullptr, a);
  const auto fa = r.render(cam).pixels;
  r.set_environment(b);
  const auto fb = r.render(cam).pixels;
  ls::TwoPassRenderer<Refr, Refl, Env> rb(refr, nullptr, b);
  EXPECT_EQ(fb, rb.render(cam).pixels);  // identical to a renderer built with b
  EXPECT_NE(fa, fb);
}

TEST(TwoPass, FresnelIsTheWeightedSumOfReflectionAndRefraction) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene), first(scene, {.max_interactions = 1});
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {8, 8}, {32, 32});
  const auto refr = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab).slabs[0]);
  const auto refl = std::move(ls::bake<ls::Covered<ls::Reflection<float>>>(first, slab).slabs[0]);
  const Env env = make_env(0);
  const ls::PinholeCamera cam({0.0f, 0.1f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 40, 40);
  ls::TwoPassRenderer<Refr, Refl, Env> r(refr, &refl, env);
  const auto refract = r.render(cam, ls::shading::Refract{}).pixels;
  const auto mirror = r.render(cam, ls::shading::Mirror{}).pixels;
  const auto fresnel = r.render(cam, ls::shading::Fresnel{});
  int covered = 0;
  for (std::uint32_t i = 0; i < cam.pixel_count(); ++i) {
    const ls::Ray ray = cam.ray(i % 40, i / 40);
    const auto l = refl.lookup(ray);
    if (fresnel.coverage[i] < 1.0f || l.value.coverage < 1.0f) continue;
    ++covered;
    const float F = l.value.value.fresnel;
    EXPECT_GT(F, 0.03f);
    const glm::vec3 want = F * mirror[i] + (1.0f - F) * refract[i];
    EXPECT_LT(glm::length(fresnel.pixels[i] - want), 1e-5f) << i;
  }
  EXPECT_GT(covered, 300);
  ls::TwoPassRenderer<Refr, Refl, Env> no_reflection(refr, nullptr, env);
  EXPECT_THROW(no_reflection.render(cam, ls::shading::Fresnel{}), ls::Error);
}

TEST(TwoPass, AConstantEnvironmentGivesAConstantImage) {
  // Every map: with the same radiance from every direction, refraction, reflection and Fresnel
  // (weights summing to 1) all give that radiance, at silhouettes and seams included.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene), first(scene, {.max_interactions = 1});
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {6, 6}, {24, 24});
  const auto refr = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab).slabs[0]);
  const auto refl = std::move(ls::bake<ls::Covered<ls::Reflection<float>>>(first, slab).slabs[0]);
  const ls::PinholeCamera cam({0.0f, 0.1f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 32, 32);
  const glm::vec3 c(0.25f, 0.5f, 2.0f);
  auto check = [&]<class P>(const P& param) {
    ls::EnvironmentMap<P> env(param);
    env.fill([&](const glm::vec3&) { return c; });
    ls::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<P>> r(refr, &refl, env);
    for (const auto& px : r.render(cam, ls::shading::Fresnel{}).pixels) ASSERT_LT(glm::length(px - c), 2e-3f);
    for (const auto& px : r.render(cam, ls::shading::Refract{}).pixels) ASSERT_LT(glm::length(px - c), 2e-3f);
  };
  check(ls::LatLong(64, 32));
  check(ls::CubeMap(6 * 16, 16));
  check(ls::Octahedral(32, 32));
  check(ls::DualParaboloid(64, 32));
  check(ls::SphereMap(32, 32));
}
