// SPDX-License-Identifier: MIT
// The two-pass renderer against the direct reference: a baked glass sphere rendered through a
// lat-long environment converges to the direct trace as the field's resolution grows; the
// environment is exchanged without re-baking; the Fresnel model is F * reflection + (1 - F) *
// refraction per pixel; rays that miss see the environment itself.
#include <gtest/gtest.h>

#include <cmath>

#include <glm/geometric.hpp>

#include <cstring>
#include <type_traits>

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/env_params.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/parabolic.hpp>
#include <lightslab/param/sphere_map.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/surface_reflection.hpp>
#include <lightslab/render/two_pass.hpp>
#include <lightslab/vq/train.hpp>

#include "support/measure.hpp"

#include "ray4_scene.hpp"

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

namespace {

template <class P>
using CoordField = ls::LightField<ls::Covered<ls::TexCoord2<float>>, ls::TwoPlane, ls::Cpu<>>;

double covered_rmse(const ls::RenderedFrame& a, const ls::RenderedFrame& b) {
  return rmse(a.pixels, b.pixels, &a.coverage);
}

}  // namespace

TEST(TwoPass, CoordinateCodesInEveryMapMatchDirectionCodes) {
  // A field of environment-map coordinates (EnvCoordCode) read by a plain texture lookup in pass 2
  // gives the image of the direction-coded field: where the taps are continuous the two differ by
  // the map's own bilinear interpolation, and at seams the Detect policy blends directions.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {8, 8}, {32, 32});
  const auto dirs = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab).slabs[0]);
  const ls::PinholeCamera cam({0.05f, 0.12f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 48, 48);
  auto check = [&]<class P>(const P& param, double bound) {
    ls::EnvironmentMap<P> env(param);
    env.fill([](const glm::vec3& d) { return glm::max(glm::vec3(0.6f + 0.4f * d.x, 0.5f + 0.5f * d.y, 0.7f - 0.3f * d.z), glm::vec3(0.0f)); });
    const auto coords = std::move(ls::bake(tracer, slab, {}, ls::EnvCoordCode<float, P>{param}).slabs[0]);
    ls::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<P>> by_dir(dirs, nullptr, env);
    ls::TwoPassRenderer<CoordField<P>, Refl, ls::EnvironmentMap<P>> detect(coords, nullptr, env);
    ls::TwoPassRenderer<CoordField<P>, Refl, ls::EnvironmentMap<P>, ls::blend::Directions> directions(coords, nullptr, env);
    const ls::RenderedFrame a = by_dir.render(cam);
    const ls::RenderedFrame b = detect.render(cam);
    const ls::RenderedFrame c = directions.render(cam);
    ASSERT_EQ(a.coverage.size(), b.coverage.size());
    for (std::size_t i = 0; i < a.coverage.size(); ++i) ASSERT_NEAR(a.coverage[i], b.coverage[i], 1e-5f) << i;
    EXPECT_TRUE(lightslab::test::within_bound("coordinate codes across the seams of " + std::string(ls::env_param_name<P>) +
                                                  ": Detect against direction codes (RMSE)",
                                              covered_rmse(a, b), bound));
    // Blending decoded directions is the direction code's own interpolation (measured: < 4e-7).
    EXPECT_LT(covered_rmse(a, c), 2e-6) << typeid(P).name();
    EXPECT_EQ(a.direction_blended, 0u);
    std::size_t covered = 0;
    for (float v : c.coverage) covered += v > 0.0f;
    EXPECT_EQ(c.direction_blended, covered);  // Directions blends every covered pixel so
  };
  // Blending coordinates differs from blending directions by the map's curvature (measured RMSE:
  // lat-long 0.0032, cube 7e-8 (faces are planar), octahedral 0.0035, dual paraboloid 0.0017,
  // sphere map 0.0125, the most distorted).
  check(ls::LatLong(128, 64), 0.005);
  check(ls::CubeMap(6 * 32, 32), 1e-5);
  check(ls::Octahedral(64, 64), 0.005);
  check(ls::DualParaboloid(128, 64), 0.003);
  check(ls::SphereMap(64, 64), 0.016);
}

TEST(TwoPass, DirectionBlendingInLanesIsThePerPixelBlendBitForBit) {
  // blend::Detect blends the pixels its mask flags a block of lanes at a time, from the grid
  // positions pass 1 encoded (and each map's decode_block); blend::Directions blends every covered
  // pixel one by one. Where the mask flags a pixel, the two frames agree bit for bit. A tiny
  // max_spread flags nearly every covered cell, so most of the sphere is compared.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {8, 8}, {32, 32});
  const ls::PinholeCamera cam({0.05f, 0.12f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 61, 53);  // blocks with a short tail
  const auto rays = cam.generate();
  auto check = [&]<class T, class P>(const P& param) {
    SCOPED_TRACE(std::string(ls::env_param_name<P>) + (std::is_same_v<T, ls::Half>      ? " (Half codes)"
                                                       : std::is_same_v<T, ls::Unorm8>  ? " (Unorm8 codes)"
                                                       : std::is_same_v<T, ls::Unorm16> ? " (Unorm16 codes)"
                                                                                        : " (float codes)"));
    ls::EnvironmentMap<P> env(param);
    env.fill([](const glm::vec3& d) { return glm::max(glm::vec3(0.6f + 0.4f * d.x, 0.5f + 0.5f * d.y, 0.7f - 0.3f * d.z), glm::vec3(0.0f)); });
    using F = ls::LightField<ls::Covered<ls::TexCoord2<T>>, ls::TwoPlane, ls::Cpu<>>;
    const F coords = std::move(ls::bake(tracer, slab, {}, ls::EnvCoordCode<T, P>{param}).slabs[0]);
    const ls::blend::Detect all{.max_spread = 1e-30f};
    ls::TwoPassRenderer<F, Refl, ls::EnvironmentMap<P>> lanes(coords, nullptr, env, all);
    ls::TwoPassRenderer<F, Refl, ls::EnvironmentMap<P>, ls::blend::Directions> one_by_one(coords, nullptr, env);
    const ls::RenderedFrame a = lanes.render(cam), b = one_by_one.render(cam);
    const ls::SeamMask mask(coords, all.max_spread, ls::Serial{});
    std::size_t compared = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const ls::Encoded<4> e = coords.param().encode(rays[i]);
      if (e.status != ls::QueryStatus::ok || !(a.coverage[i] > 0.0f)) continue;
      if (!mask.flagged_at(coords.param().to_grid(e.coord))) continue;
      ASSERT_TRUE(std::memcmp(&a.pixels[i], &b.pixels[i], sizeof(glm::vec3)) == 0)
          << "pixel " << i << ": lanes " << a.pixels[i].x << " " << a.pixels[i].y << " " << a.pixels[i].z << ", one by one "
          << b.pixels[i].x << " " << b.pixels[i].y << " " << b.pixels[i].z;
      ASSERT_TRUE(std::memcmp(&a.coverage[i], &b.coverage[i], sizeof(float)) == 0) << "pixel " << i;
      ++compared;
    }
    EXPECT_GT(compared, 400u);
    EXPECT_EQ(a.direction_blended, compared);
  };
  check.template operator()<float>(ls::LatLong(128, 64));
  check.template operator()<float>(ls::CubeMap(6 * 32, 32));
  check.template operator()<float>(ls::Octahedral(64, 64));
  check.template operator()<ls::Half>(ls::Octahedral(64, 64));
  check.template operator()<float>(ls::DualParaboloid(128, 64));
  check.template operator()<float>(ls::Parabolic(64, 64));
  check.template operator()<float>(ls::SphereMap(64, 64));
  // the paper's 8-bit codes and their 16-bit siblings (the gathered path reads 3- and 6-byte
  // samples)
  check.template operator()<ls::Unorm8>(ls::Parabolic(64, 64));
  check.template operator()<ls::Unorm8>(ls::LatLong(128, 64));
  check.template operator()<ls::Unorm16>(ls::Octahedral(64, 64));
  check.template operator()<ls::Unorm16>(ls::CubeMap(6 * 32, 32));
}

TEST(TwoPass, DetectBlendsDirectionsAcrossTheLatLongSeam) {
  // Looking through the sphere at the lat-long seam (u = 0 | 1 lies towards +Z, behind the
  // camera's view of -Z... so look along +Z): refracted rays leave near +Z, on both sides of the
  // seam. Blending coordinates there reads the middle of the map (u ~ 0.5, the opposite
  // direction): a large error; Detect and Directions do not.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const ls::LatLong param(128, 64);
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, -1}, 35.0f, {8, 8}, {32, 32});
  const auto dirs = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab).slabs[0]);
  const auto coords = std::move(ls::bake(tracer, slab, {}, ls::EnvCoordCode<float, ls::LatLong>{param}).slabs[0]);
  Env env(param);
  env.fill([](const glm::vec3& d) { return glm::vec3(0.5f + 0.5f * d.z, 0.5f + 0.4f * d.x, 0.3f); });  // dark at -Z (u = 0.5)
  const ls::PinholeCamera cam({0.03f, 0.02f, -4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 48, 48);
  ls::TwoPassRenderer<Refr, Refl, Env> by_dir(dirs, nullptr, env);
  ls::TwoPassRenderer<CoordField<ls::LatLong>, Refl, Env, ls::blend::Codes> codes(coords, nullptr, env);
  ls::TwoPassRenderer<CoordField<ls::LatLong>, Refl, Env> detect(coords, nullptr, env);
  const ls::RenderedFrame a = by_dir.render(cam), b = codes.render(cam), c = detect.render(cam);
  const double e_codes = covered_rmse(a, b), e_detect = covered_rmse(a, c);
  std::printf("[ measure  ] lat-long seam through the sphere: blending codes gives RMSE %.3g (garbage along the seam)\n", e_codes);
  EXPECT_GT(e_codes, 0.05);
  EXPECT_TRUE(lightslab::test::within_bound("lat-long seam through the sphere: Detect against direction codes (RMSE)", e_detect, 0.01));
  EXPECT_GT(c.direction_blended, 0u);
  EXPECT_EQ(b.direction_blended, 0u);
}

TEST(TwoPass, ADispersiveObjectRendersEachChannelThroughItsOwnField) {
  // Three fields baked with the red, green and blue indices: each pixel channel comes from its own
  // field, so the image equals, channel by channel, three single-field renders.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::dispersive({1.45f, 1.5f, 1.6f}));
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {6, 6}, {24, 24});
  std::vector<Refr> fields;
  for (unsigned c = 0; c < 3; ++c) {
    ls::Tracer t(scene, {.channel = c});
    fields.push_back(std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(t, slab).slabs[0]));
  }
  const Env env = make_env(0, 128);
  const ls::PinholeCamera cam({0.1f, 0.05f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 40, 40);
  ls::TwoPassRenderer<ls::PerChannel<Refr>, Refl, Env> disp(ls::PerChannel<Refr>{{&fields[0], &fields[1], &fields[2]}},
                                                              nullptr, env);
  const ls::RenderedFrame d = disp.render(cam);
  double spread = 0.0;
  std::vector<ls::RenderedFrame> single;
  for (unsigned c = 0; c < 3; ++c) {
    ls::TwoPassRenderer<Refr, Refl, Env> r(fields[c], nullptr, env);
    single.push_back(r.render(cam));
  }
  for (std::size_t i = 0; i < d.pixels.size(); ++i) {
    for (int c = 0; c < 3; ++c) ASSERT_EQ(d.pixels[i][c], single[static_cast<std::size_t>(c)].pixels[i][c]) << i;
    spread = std::max<double>(spread, std::abs(single[0].pixels[i].x - single[2].pixels[i].x));
  }
  EXPECT_GT(spread, 0.01);  // the channels really differ: the object disperses
  EXPECT_THROW((ls::TwoPassRenderer<ls::PerChannel<Refr>, Refl, Env>(ls::PerChannel<Refr>{}, nullptr, env)), ls::Error);
}

TEST(TwoPass, ADispersiveSurfaceReflectionReflectsEachChannelWithItsOwnIndex) {
  // A dispersive sphere (IOR 1.45 / 1.5 / 1.6): three refraction fields and one SurfaceReflection
  // with the three indices. Each pixel's F, channel by channel, is recovered from the Fresnel,
  // mirror and refraction frames, F = (fresnel - refract) / (mirror - refract), and held against
  // the closed form at the sphere's exact hit (fresnel_dielectric at the analytic normal, that
  // channel's index). With one index the channels' F are equal, which the closed form says they
  // are not. And against the direct reference, which traces each channel with its own index.
  ls::Scene scene;
  const glm::vec3 ior(1.45f, 1.5f, 1.6f);
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::dispersive(ior));
  ls::Tracer first(scene, {.max_interactions = 1});
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {8, 8}, {32, 32});
  std::vector<Refr> fields;
  for (unsigned c = 0; c < 3; ++c) {
    ls::Tracer t(scene, {.channel = c});
    fields.push_back(std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(t, slab).slabs[0]));
  }
  using Surf = ls::LightField<ls::Covered<ls::Surface<float>>, ls::TwoPlane, ls::Cpu<>>;
  const Surf surf = std::move(ls::bake<ls::Covered<ls::Surface<float>>>(first, slab).slabs[0]);
  const Env env = make_env(1);
  const std::uint32_t w = 64;
  const ls::PinholeCamera cam({0.1f, 0.2f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, w, w);
  const ls::PerChannel<Refr> refr{{&fields[0], &fields[1], &fields[2]}};
  const ls::SurfaceReflection<Surf> per_channel(surf, ior), one(surf, ior.y);
  EXPECT_TRUE(per_channel.dispersive());
  using R = ls::TwoPassRenderer<ls::PerChannel<Refr>, ls::SurfaceReflection<Surf>, Env>;
  R disp(refr, &per_channel, env), single(refr, &one, env);
  const auto refract = disp.render(cam, ls::shading::Refract{}).pixels;
  const auto mirror = disp.render(cam, ls::shading::Mirror{}).pixels;
  const ls::RenderedFrame fresnel = disp.render(cam, ls::shading::Fresnel{});
  const ls::RenderedFrame fresnel_one = single.render(cam, ls::shading::Fresnel{});
  double err = 0.0, err_one = 0.0, mean = 0.0, mean_one = 0.0, spread = 0.0, spread_want = 0.0, spread_one = 0.0;
  std::size_t n = 0;
  for (std::uint32_t i = 0; i < cam.pixel_count(); ++i) {
    if (fresnel.coverage[i] < 1.0f) continue;
    const ls::Ray ray = cam.ray(i % w, i / w);
    const glm::vec3 d = glm::normalize(ray.direction);
    const float b = glm::dot(ray.origin, d), disc = b * b - (glm::dot(ray.origin, ray.origin) - 1.0f);
    ASSERT_GT(disc, 0.0f) << "a covered pixel whose ray misses the sphere: " << i;
    const glm::vec3 normal = glm::normalize(ray.origin + (-b - std::sqrt(disc)) * d);
    const float cos_i = -glm::dot(d, normal);
    if (cos_i < 0.3f) continue;  // the silhouette's interpolated normals
    const glm::vec3 delta = mirror[i] - refract[i];
    if (glm::any(glm::lessThan(glm::abs(delta), glm::vec3(0.05f)))) continue;  // F well conditioned
    glm::vec3 want, got, got_one;
    for (int c = 0; c < 3; ++c) {
      want[c] = ls::fresnel_dielectric(cos_i, 1.0f, ior[c]);
      got[c] = (fresnel.pixels[i][c] - refract[i][c]) / delta[c];
      got_one[c] = (fresnel_one.pixels[i][c] - refract[i][c]) / delta[c];
      err = std::max<double>(err, std::abs(got[c] - want[c]));
      err_one = std::max<double>(err_one, std::abs(got_one[c] - want[c]));
      mean += std::abs(got[c] - want[c]) / 3.0;
      mean_one += std::abs(got_one[c] - want[c]) / 3.0;
    }
    spread += got.b - got.r;
    spread_want += want.b - want.r;
    spread_one += got_one.b - got_one.r;
    ++n;
  }
  ASSERT_GT(n, 400u);
  mean /= static_cast<double>(n);
  mean_one /= static_cast<double>(n);
  spread /= static_cast<double>(n);
  spread_want /= static_cast<double>(n);
  spread_one /= static_cast<double>(n);
  // against the direct reference of the dispersive scene (its F per channel at the traced hit)
  const auto ref = ls::render_reference(scene, cam, [&](const glm::vec3& v) { return env.lookup(v).value; },
                                        ls::shading::Fresnel{});
  const double e = rmse(fresnel.pixels, ref.pixels, &fresnel.coverage),
               e_one = rmse(fresnel_one.pixels, ref.pixels, &fresnel.coverage);
  std::printf("[ measure  ] dispersive SurfaceReflection, %zu pixels: F per channel %.2g from the closed form on "
              "average, %.2g at most (one index: %.2g, %.2g); mean F(B) - F(R) %.4g, closed form %.4g, one index %.2g; RMSE against the reference %.4g "
              "(one index %.4g)\n",
              n, mean, err, mean_one, err_one, spread, spread_want, spread_one, e, e_one);
  // measured: 0.00082 on average, 0.0069 at most (the interpolated normal, where F moves
  // fastest); one index 0.0074 and 0.023; mean F(B) - F(R) 0.02146, the closed form's 0.0215
  // (one index: 0); RMSE against the reference 0.0033, with one index 0.0057
  EXPECT_LT(mean, 1.5e-3);
  EXPECT_LT(err, 0.012);
  EXPECT_GT(mean_one, 3.0 * mean);
  EXPECT_NEAR(spread, spread_want, 0.1 * spread_want);
  EXPECT_GT(spread_want, 0.005);
  EXPECT_LT(std::abs(spread_one), 1e-6);
  EXPECT_LT(e, e_one);
}

TEST(TwoPass, TheReflectionReadsItsOwnEnvironmentWhenGiven) {
  // Glossy reflection reads a prefiltered map: with a constant reflection environment the mirror
  // model gives that constant on the object and the environment itself elsewhere; the Fresnel
  // model mixes it with the refraction by F, as the reference with the same two maps does.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene), first(scene, {.max_interactions = 1});
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {8, 8}, {32, 32});
  const auto refr = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab).slabs[0]);
  const auto refl = std::move(ls::bake<ls::Covered<ls::Reflection<float>>>(first, slab).slabs[0]);
  const Env env = make_env(0, 128);
  Env flat(ls::LatLong(64, 32));
  const glm::vec3 c(0.2f, 0.9f, 0.4f);
  flat.fill([&](const glm::vec3&) { return c; });
  const ls::PinholeCamera cam({0.05f, 0.1f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 40, 40);
  ls::TwoPassRenderer<Refr, Refl, Env> r(refr, &refl, env);
  r.set_reflection_environment(&flat);
  const ls::RenderedFrame m = r.render(cam, ls::shading::Mirror{});
  const ls::RenderedFrame sharp = [&] {
    ls::TwoPassRenderer<Refr, Refl, Env> s(refr, &refl, env);
    return s.render(cam, ls::shading::Mirror{});
  }();
  std::size_t full = 0;
  for (std::size_t i = 0; i < m.pixels.size(); ++i) {
    if (m.coverage[i] >= 1.0f) {
      ASSERT_LT(glm::length(m.pixels[i] - c), 2e-3f) << i;
      ++full;
    } else if (m.coverage[i] <= 0.0f) {
      ASSERT_EQ(m.pixels[i], sharp.pixels[i]) << i;  // the background is the environment's
    }
  }
  EXPECT_GT(full, 100u);
  auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
  auto flat_fn = [&](const glm::vec3& d) { return flat.lookup(d).value; };
  const auto ref = ls::render_reference(scene, cam, env_fn, flat_fn, ls::shading::Fresnel{});
  const ls::RenderedFrame f = r.render(cam, ls::shading::Fresnel{});
  EXPECT_LT(rmse(f.pixels, ref.pixels, &f.coverage), 0.03);
}

TEST(TwoPass, HardSilhouettesMatchTheOneRayReferenceBetter) {
  // The glass sphere on a view slab in a high-contrast environment: with silhouette::Hard every
  // pixel is all object or all background, and against the one-ray-per-pixel reference the 8-bit
  // PSNR is higher than with blended (antialiased) edges, since the sphere's error sits at its
  // silhouette.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const glm::vec3 eye(0.013f, 0.021f, 3.6f);
  const auto slab = ls::fit_view_slab({{0, 0, 0}, 1.0f}, {0, 0, 3.6f}, 0.05f, {4, 4}, {192, 192});
  const auto refr = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab).slabs[0]);
  Env env(ls::LatLong(512, 256));  // high contrast: bright sky bands over a dark ground
  env.fill([](const glm::vec3& d) {
    return d.y > 0.0f ? glm::vec3(2.0f + 2.0f * std::sin(6.0f * d.x), 1.5f, 1.0f) : glm::vec3(0.05f, 0.04f, 0.03f);
  });
  const ls::PinholeCamera cam(eye, {0, 0, 0}, {0, 1, 0}, 36.0f, 96, 96);
  auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
  const auto ref = ls::render_reference(scene, cam, env_fn);
  ls::TwoPassRenderer<Refr, Refl, Env> soft(refr, nullptr, env);
  ls::TwoPassRenderer<Refr, Refl, Env, ls::blend::Detect, ls::silhouette::Hard> hard(refr, nullptr, env);
  const ls::RenderedFrame a = soft.render(cam), b = hard.render(cam);
  for (float c : b.coverage) ASSERT_TRUE(c == 0.0f || c == 1.0f);
  std::size_t partial = 0;
  for (float c : a.coverage) partial += c > 0.0f && c < 1.0f;
  EXPECT_GT(partial, 50u);  // the soft image has a blended edge
  const double e_soft = ls::compare_images(a.pixels, ref.pixels, 96, 96).psnr_8bit,
               e_hard = ls::compare_images(b.pixels, ref.pixels, 96, 96).psnr_8bit;
  // Measured: 27.3 dB blended, 28.7 dB hard (PSNR of the 8-bit images). In a smooth, low-contrast
  // environment the edge matters less and blending can win on linear RMSE.
  std::printf("[ measure  ] silhouette of the sphere: %.2f dB blended, %.2f dB hard\n", e_soft, e_hard);
  EXPECT_TRUE(lightslab::test::within_bound(
      "silhouette of the sphere: blended edges' PSNR + 0.7 dB, at most the hard edges' PSNR (dB)", e_soft + 0.7, e_hard));
}

TEST(Reference, SeveralRaysPerPixelAntialiasTheSilhouetteAndAgreeInside) {
  // spp 1 traces the pixel centre; spp 16 averages 16 points of the pixel: fractional coverage
  // along the silhouette only, the same image inside (smooth environment) and outside.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  const Env env = make_env(0, 128);
  auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
  const ls::PinholeCamera cam({0.0f, 0.1f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 48, 48);
  const auto one = ls::render_reference(scene, cam, env_fn);
  const auto many = ls::render_reference(scene, cam, env_fn, ls::shading::Refract{}, {}, {}, 16);
  std::size_t partial = 0, inside = 0;
  for (std::size_t i = 0; i < one.pixels.size(); ++i) {
    const float c = many.coverage[i];
    ASSERT_GE(c, 0.0f);
    ASSERT_LE(c, 1.0f);
    if (c > 0.0f && c < 1.0f) {
      ++partial;
    } else {
      ASSERT_EQ(c, one.coverage[i]) << i;  // whole pixels agree with their centre
      if (c == 1.0f) ++inside;
      ASSERT_LT(glm::length(many.pixels[i] - one.pixels[i]), c == 1.0f ? 0.08f : 0.02f) << i;
    }
  }
  EXPECT_GT(partial, 40u);
  EXPECT_GT(inside, 200u);
  EXPECT_EQ(many.stats.lines, 16u * one.stats.lines);
  EXPECT_THROW(ls::render_reference(scene, cam, env_fn, ls::shading::Refract{}, {}, {}, 0), ls::Error);
}

TEST(TwoPass, AVectorQuantizedFieldRendersLikeItsDecompressedCopy) {
  // A baked glass sphere's direction field (Half and float codes), compressed, rendered from the
  // indices and parity tables directly: the frame equals the frame of its decompressed copy bit
  // for bit, and a bigger codebook lands nearer the uncompressed frame.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {8, 8}, {32, 32});
  const Env env = make_env(0);
  const ls::PinholeCamera cam({0.05f, 0.1f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 48, 48);
  using H = ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane, ls::Cpu<>>;
  const H dense = std::move(ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slab).slabs[0]);
  const auto dense_frame = ls::TwoPassRenderer<H, Refl, Env>(dense, nullptr, env).render(cam).pixels;
  double previous = 1e30;
  for (std::size_t k : {16u, 256u}) {
    const auto vq = ls::compress(dense, {.codebook_size = k});
    using V = std::remove_cvref_t<decltype(vq)>;
    const auto back = ls::decompress(vq);
    const auto from_vq = ls::TwoPassRenderer<V, Refl, Env>(vq, nullptr, env).render(cam).pixels;
    const auto from_copy = ls::TwoPassRenderer<H, Refl, Env>(back, nullptr, env).render(cam).pixels;
    ASSERT_EQ(from_vq.size(), from_copy.size());
    EXPECT_EQ(std::memcmp(from_vq.data(), from_copy.data(), from_vq.size() * sizeof(glm::vec3)), 0) << "K = " << k;
    const double e = rmse(from_vq, dense_frame);
    EXPECT_LT(e, previous) << "K = " << k;
    previous = e;
  }
  EXPECT_LT(previous, 0.05);
  // float codes too
  const Refr dense_f = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab).slabs[0]);
  const auto vq_f = ls::compress(dense_f, {.codebook_size = 64});
  using VF = std::remove_cvref_t<decltype(vq_f)>;
  const auto back_f = ls::decompress(vq_f);
  const auto a = ls::TwoPassRenderer<VF, Refl, Env>(vq_f, nullptr, env).render(cam).pixels;
  const auto b = ls::TwoPassRenderer<Refr, Refl, Env>(back_f, nullptr, env).render(cam).pixels;
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(glm::vec3)), 0);
}

TEST(TwoPass, Ray4CodesAreA4DLookupInTheIlluminationLightField) {
  // Pass 2 as a 4D lookup (issue 5's pass 2, and the GL backend's reference): a pixel whose ray
  // hits the object reads the illumination light field at the (u,v,s,t) the geometry field
  // interpolates (quadrilinear, LightField::lookup_coords); a pixel that misses reads it along
  // the camera ray (LightField::lookup); silhouettes blend the two by coverage.
  const auto illum = ls::test::make_illumination();
  const auto geo = ls::test::make_ray4_geometry(illum.param());
  const ls::PinholeCamera cam({0.1f, 0.05f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 48, 48);
  ls::TwoPassRenderer<ls::test::Ray4Geometry, Refl, ls::test::Illumination> r(geo, nullptr, illum);
  const auto& f = r.render(cam);
  std::size_t hit = 0, miss = 0, edge = 0;
  for (std::uint32_t i = 0; i < cam.pixel_count(); ++i) {
    const ls::Ray ray = cam.ray(i % 48, i / 48);
    const auto code = geo.lookup(ray);
    const float c = code.status == ls::QueryStatus::ok ? code.value.coverage : 0.0f;
    const glm::vec3 bg = illum.lookup(ray).value;
    glm::vec3 want = bg;
    if (c > 0.0f) {
      const glm::vec4 q = code.value.value;
      glm::vec3 obj;
      illum.lookup_coords(std::span<const glm::vec4>(&q, 1), std::span<glm::vec3>(&obj, 1), ls::Linear{}, ls::Serial{});
      want = c < 1.0f ? c * obj + (1.0f - c) * bg : obj;
    }
    (c >= 1.0f ? hit : c > 0.0f ? edge : miss) += 1;
    ASSERT_LT(glm::length(f.pixels[i] - want), 1e-6f) << i;
    ASSERT_EQ(f.coverage[i], c) << i;
  }
  EXPECT_GT(hit, 300u);
  EXPECT_GT(miss, 300u);
  EXPECT_GT(edge, 10u);
}
