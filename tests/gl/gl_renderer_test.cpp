// SPDX-License-Identifier: MIT
// The GL backend against the CPU backend, image against image: a glass sphere baked with Embree,
// rendered by gl::TwoPassRenderer and by the CPU TwoPassRenderer with the same fields, maps,
// models and policies. The CPU is the reference; the bounds below are what float arithmetic in
// a different order (and GLSL's atan/sin/cos) may differ by, with the measured values beside.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iostream>
#include <optional>
#include <string>
#include <typeinfo>
#include <utility>
#include <vector>

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/capture.hpp>
#include <lightslab/bake/surroundings.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/field/illumination.hpp>
#include <lightslab/field/slab_set.hpp>
#include <lightslab/gl/backend.hpp>
#include <lightslab/gl/present.hpp>
#include <lightslab/gl/program.hpp>
#include <lightslab/gl/state.hpp>
#include <lightslab/gl/renderer.hpp>
#include <lightslab/gl/texture.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/parabolic.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/param/sphere_map.hpp>
#include <lightslab/render/env_resample.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/prefilter.hpp>
#include <lightslab/render/prefilter_illumination.hpp>
#include <lightslab/render/relight.hpp>
#include <lightslab/render/two_pass.hpp>
#include <lightslab/vq/train.hpp>

#include "gl_support.hpp"
#include "near_field.hpp"
#include "ray4_scene.hpp"
#include "tied_taps.hpp"

namespace ls = lightslab;
using ls::test::compare_frames;

namespace {

using Refr = ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane>;
using Refl = ls::LightField<ls::Covered<ls::Reflection<ls::Half>>, ls::TwoPlane>;
using Coord = ls::LightField<ls::Covered<ls::TexCoord2<float>>, ls::TwoPlane>;

/// An environment with detail at every scale the lookups see (bands, a bright spot), so that a
/// wrong tap or seam shows.
template <class P>
ls::EnvironmentMap<P> make_env(const P& p) {
  ls::EnvironmentMap<P> env(p);
  env.fill([](const glm::vec3& d) {
    const float bands = 0.5f + 0.5f * std::sin(9.0f * d.x + 4.0f * d.y);
    const float spot = std::exp(-20.0f * glm::dot(d - glm::vec3(0.3f, 0.5f, 0.81f), d - glm::vec3(0.3f, 0.5f, 0.81f)));
    return glm::vec3(0.2f + 0.6f * bands + 2.0f * spot, 0.3f + 0.4f * std::abs(d.z), 0.8f - 0.5f * bands);
  });
  return env;
}

struct Scene {
  mutable ls::Scene scene;  // a Tracer needs it non-const
  Refr refr;
  Refl refl;
  ls::TwoPlane slab;
  static ls::TwoPlane make_slab() { return ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {8, 8}, {48, 48}); }
  Scene() : refr(make_slab()), refl(make_slab()), slab(make_slab()) {
    scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
    ls::Tracer tracer(scene), first(scene, {.max_interactions = 1});
    refr = std::move(ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slab).slabs[0]);
    refl = std::move(ls::bake<ls::Covered<ls::Reflection<ls::Half>>>(first, slab).slabs[0]);
  }
  static const Scene& get() {
    static const Scene s;
    return s;
  }
};

const ls::PinholeCamera camera({0.07f, 0.13f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 64, 64);

}  // namespace

TEST(GlContext, IsOpenGl45CoreAndNamesItsRenderer) {
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  EXPECT_GE(epoxy_gl_version(), 45);
  EXPECT_FALSE(ctx->renderer().empty());
  EXPECT_TRUE(ctx->platform() == "surfaceless" || ctx->platform() == "device") << ctx->platform();
  EXPECT_GE(ctx->limits().max_texture_size, 1024);
  EXPECT_GE(ctx->limits().max_array_texture_layers, 256);
  EXPECT_NO_THROW(ctx->check("test"));
  std::cout << "[ renderer ] " << ctx->renderer() << " | " << ctx->version() << " | " << ctx->platform()
            << (ctx->robust() ? " | robust" : "") << "\n";
}

TEST(GlRenderer, DirectionCodesMatchTheCpuInEveryEnvironmentParameterization) {
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  auto check = [&]<class P>(const P& param) {
    const auto env = make_env(param);
    ls::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<P>> cpu(s.refr, &s.refl, env);
    ls::gl::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<P>> gpu(*ctx, s.refr, &s.refl, env);
    auto run = [&]<class M>(M model) {
      const ls::RenderedFrame a = cpu.render(camera, model);
      const ls::RenderedFrame b = gpu.render(camera, model);
      const auto d = compare_frames(a, b);
      SCOPED_TRACE(std::string(typeid(P).name()) + " " + std::string(M::name));
      EXPECT_EQ(d.coverage_mismatch, 0u) << d;
      // measured on llvmpipe: mean <= 1.1e-6, max <= 1.4e-5 (lat-long: GLSL's atan), edges <= 5.6e-6
      EXPECT_LT(d.mean, 1e-5) << d;
      EXPECT_LT(d.max, 1e-3) << d;
      EXPECT_LT(d.max_silhouette, 1e-3) << d;
      EXPECT_GT(d.pixels, 1000u);
    };
    run(ls::shading::Refract{});
    run(ls::shading::Mirror{});
    run(ls::shading::Fresnel{});
  };
  check(ls::LatLong(128, 64));
  check(ls::SphereMap(64, 64));
  check(ls::Parabolic(64, 64));
  check(ls::DualParaboloid(128, 64));
  check(ls::CubeMap(6 * 32, 32));
  check(ls::Octahedral(64, 64));
}

TEST(GlRenderer, CoordinateCodesMatchTheCpuWithEveryBlendPolicy) {
  // Codes interpolate the coordinates; Directions and Detect blend decoded directions (Detect
  // where the taps' coordinates spread: SeamMask on the CPU, the same criterion per pixel in
  // the shader). The camera looks along +Z through the sphere at the lat-long seam (u = 0 | 1).
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  ls::Tracer tracer(s.scene);
  const auto back = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, -1}, 35.0f, {8, 8}, {48, 48});
  const ls::PinholeCamera seam_cam({0.03f, 0.02f, -4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 64, 64);
  auto check = [&]<class P>(const P& param, const ls::TwoPlane& slab, const ls::PinholeCamera& cam) {
    const auto env = make_env(param);
    const Coord coords = std::move(ls::bake(tracer, slab, {}, ls::EnvCoordCode<float, P>{param}).slabs[0]);
    using Env = ls::EnvironmentMap<P>;
    auto run = [&]<class B>(B) {
      ls::TwoPassRenderer<Coord, Refl, Env, B> cpu(coords, nullptr, env);
      ls::gl::TwoPassRenderer<Coord, Refl, Env, B> gpu(*ctx, coords, nullptr, env);
      const ls::RenderedFrame a = cpu.render(cam), b = gpu.render(cam);
      const auto d = compare_frames(a, b);
      SCOPED_TRACE(std::string(typeid(P).name()) + " " + std::string(B::name));
      EXPECT_EQ(d.coverage_mismatch, 0u) << d;
      EXPECT_LT(d.mean, 1e-5) << d;
      EXPECT_LT(d.max, 1e-3) << d;
      EXPECT_LT(d.max_silhouette, 1e-3) << d;
      return a.direction_blended;
    };
    run(ls::blend::Codes{});
    run(ls::blend::Directions{});
    return run(ls::blend::Detect{});
  };
  EXPECT_GT(check(ls::LatLong(128, 64), back, seam_cam), 0u);  // the seam is crossed and detected
  check(ls::LatLong(128, 64), s.slab, camera);
  check(ls::SphereMap(64, 64), s.slab, camera);
  check(ls::Parabolic(64, 64), s.slab, camera);
  check(ls::DualParaboloid(128, 64), s.slab, camera);
  check(ls::CubeMap(6 * 32, 32), s.slab, camera);
  check(ls::Octahedral(64, 64), s.slab, camera);
}

TEST(GlRenderer, HardSilhouettesGlossyReflectionAndExchangedEnvironmentsMatchTheCpu) {
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  using Env = ls::EnvironmentMap<ls::LatLong>;
  const Env env = make_env(ls::LatLong(128, 64));
  Env other(ls::LatLong(64, 32));
  other.fill([](const glm::vec3& d) { return glm::vec3(0.5f + 0.5f * d.z, 0.4f + 0.3f * d.x * d.y, 0.5f - 0.5f * d.y); });
  const ls::EnvMipChain<ls::Rgb<ls::Half>, ls::LatLong> mips(env);
  const Env glossy = ls::prefilter_ggx<ls::Rgb<ls::Half>>(mips, ls::LatLong(64, 32), 0.3f);
  using Hard = ls::silhouette::Hard;
  ls::TwoPassRenderer<Refr, Refl, Env, ls::blend::Detect, Hard> cpu(s.refr, &s.refl, env);
  ls::gl::TwoPassRenderer<Refr, Refl, Env, ls::blend::Detect, Hard> gpu(*ctx, s.refr, &s.refl, env);
  auto same = [&](const char* what) {
    const auto a = cpu.render(camera, ls::shading::Fresnel{});
    const auto b = gpu.render(camera, ls::shading::Fresnel{});
    const auto d = compare_frames(a, b);
    EXPECT_EQ(d.coverage_mismatch, 0u) << what << ": " << d;
    EXPECT_EQ(d.silhouette, 0u) << what << ": hard edges have no partial coverage";
    EXPECT_LT(d.mean, 1e-5) << what << ": " << d;
    EXPECT_LT(d.max, 1e-3) << what << ": " << d;
    return b.pixels;
  };
  const auto first = same("hard silhouette");
  cpu.set_reflection_environment(&glossy);
  gpu.set_reflection_environment(&glossy);
  const auto rough = same("glossy reflection");
  EXPECT_NE(first, rough);
  cpu.set_environment(other);
  gpu.set_environment(other);
  const auto exchanged = same("exchanged environment");
  EXPECT_NE(rough, exchanged);
}

TEST(GlRenderer, ASlabSetSelectsItsSlabPerPixelAsTheCpuDoes) {
  // Two slabs around the sphere (front and side); the camera sees the sphere obliquely, so
  // pixels select both slabs (SlabSet::select: the travel axis closest to the ray).
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  ls::Tracer tracer(s.scene);
  using Set = ls::SlabSet<ls::Covered<ls::Direction3<ls::Half>>>;
  const std::vector<ls::TwoPlane> slabs = {ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 60.0f, {8, 8}, {32, 32}),
                                           ls::fit_slab({{0, 0, 0}, 1.0f}, {1, 0, 0}, 60.0f, {6, 6}, {24, 40})};
  Set set(std::move(ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slabs).slabs));
  using Env = ls::EnvironmentMap<ls::CubeMap>;
  const Env env = make_env(ls::CubeMap(6 * 32, 32));
  const ls::PinholeCamera cam({2.6f, 0.3f, 2.6f}, {0, 0, 0}, {0, 1, 0}, 40.0f, 64, 64);
  std::size_t per_slab[2] = {0, 0};
  for (const ls::Ray& r : cam.generate()) ++per_slab[set.select(r)];
  ASSERT_GT(per_slab[0], 200u);
  ASSERT_GT(per_slab[1], 200u);
  ls::TwoPassRenderer<Set, Set, Env> cpu(set, nullptr, env);
  ls::gl::TwoPassRenderer<Set, Set, Env> gpu(*ctx, set, nullptr, env);
  const auto d = compare_frames(cpu.render(cam), gpu.render(cam));
  EXPECT_EQ(d.coverage_mismatch, 0u) << d;
  EXPECT_LT(d.mean, 1e-5) << d;
  EXPECT_LT(d.max, 1e-3) << d;
  EXPECT_LT(d.max_silhouette, 1e-3) << d;
}

TEST(GlRenderer, EightBitCodesGiveEightBitImagesWithinTwoLevelsOfTheCpu) {
  // The paper's 8-bit coding: an RGBA8 field (Unorm8 directions and coverage). Output compared
  // as 8-bit sRGB: at most 2 levels apart, silhouettes included.
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  ls::Tracer tracer(s.scene);
  using R8 = ls::LightField<ls::Covered<ls::Direction3<ls::Unorm8>>, ls::TwoPlane>;
  const R8 refr = std::move(ls::bake<ls::Covered<ls::Direction3<ls::Unorm8>>>(tracer, s.slab).slabs[0]);
  using Env = ls::EnvironmentMap<ls::Octahedral>;
  const Env env = make_env(ls::Octahedral(64, 64));
  ls::TwoPassRenderer<R8, Refl, Env> cpu(refr, nullptr, env);
  ls::gl::TwoPassRenderer<R8, Refl, Env> gpu(*ctx, refr, nullptr, env);
  const auto a = cpu.render(camera), b = gpu.render(camera);
  double worst = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, std::abs(ls::detail::to_8bit(a.pixels[i][c]) - ls::detail::to_8bit(b.pixels[i][c])));
  EXPECT_LE(worst, 2.0);
}

TEST(GlLimits, AFieldLargerThanTheContextAllowsIsRefusedWithAClearError) {
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const auto& lim = ctx->limits();
  auto message = [&](auto&& fn) {
    try {
      fn();
    } catch (const ls::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // More (s,t) samples than array layers: 2 x 2 images, so the field itself is small.
  const auto n = static_cast<std::uint32_t>(std::ceil(std::sqrt(static_cast<double>(lim.max_array_texture_layers) + 1.0)));
  const ls::TwoPlane many(ls::PlaneRect{0.0f, {-1, -1}, {1, 1}, {n, n}}, ls::PlaneRect{1.0f, {-1, -1}, {1, 1}, {2, 2}});
  const Refr f1(many);
  const std::string m1 = message([&] { (void)ls::gl::upload_field(*ctx, f1); });
  EXPECT_NE(m1.find("GL_MAX_ARRAY_TEXTURE_LAYERS"), std::string::npos) << m1;
  EXPECT_NE(m1.find(ctx->renderer()), std::string::npos) << m1;
  // Images wider than the largest texture.
  const auto w = static_cast<std::uint32_t>(lim.max_texture_size) + 1;
  const ls::TwoPlane wide(ls::PlaneRect{0.0f, {-1, -1}, {1, 1}, {1, 1}}, ls::PlaneRect{1.0f, {-1, -1}, {1, 1}, {w, 1}});
  const Refr f2(wide);
  const std::string m2 = message([&] { (void)ls::gl::upload_field(*ctx, f2); });
  EXPECT_NE(m2.find("GL_MAX_TEXTURE_SIZE"), std::string::npos) << m2;
  EXPECT_NE(m2.find(std::to_string(w)), std::string::npos) << m2;
  // The renderer refuses the same (and a frame larger than a render target can be).
  using Env = ls::EnvironmentMap<ls::LatLong>;
  const Env env = make_env(ls::LatLong(16, 8));
  const std::string m3 = message([&] { ls::gl::TwoPassRenderer<Refr, Refl, Env> r(*ctx, f2, nullptr, env); });
  EXPECT_NE(m3.find("GL_MAX_TEXTURE_SIZE"), std::string::npos) << m3;
  ls::gl::TwoPassRenderer<Refr, Refl, Env> r(*ctx, Scene::get().refr, nullptr, env);
  const auto big = static_cast<std::uint32_t>(lim.max_renderbuffer_size) + 1;
  const std::string m4 = message([&] { r.render(ls::PinholeCamera({0, 0, 4}, {0, 0, 0}, {0, 1, 0}, 35.0f, big, 4)); });
  EXPECT_NE(m4.find("GL_MAX_RENDERBUFFER_SIZE"), std::string::npos) << m4;
  EXPECT_NO_THROW(ctx->check("after the refusals"));  // nothing was left broken
}

TEST(GlFaults, AContextThatIsNotCurrentOrMissingIsAClearError) {
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  using Env = ls::EnvironmentMap<ls::LatLong>;
  const Env env = make_env(ls::LatLong(16, 8));
  ls::gl::TwoPassRenderer<Refr, Refl, Env> r(*ctx, Scene::get().refr, nullptr, env);
  const ls::PinholeCamera cam({0, 0, 4}, {0, 0, 0}, {0, 1, 0}, 35.0f, 16, 16);
  const auto before = r.render(cam).pixels;
  ctx->release_current();  // as if another library had unbound it
  try {
    r.render(cam);
    ADD_FAILURE() << "rendered without a current context";
  } catch (const ls::gl::ContextError& e) {
    EXPECT_NE(std::string(e.what()).find("not current"), std::string::npos) << e.what();
  }
  ctx->make_current();
  EXPECT_EQ(r.render(cam).pixels, before);  // nothing was lost: current again, same frame
  // A lost context (a GPU reset, injected: the driver's status is read the same way) is an error
  // at the next call, the last frame is kept, and a new context renders again.
  ls::gl::detail::injected_reset_status() = GL_GUILTY_CONTEXT_RESET;
  try {
    r.render(cam);
    ADD_FAILURE() << "rendered on a lost context";
  } catch (const ls::gl::ContextError& e) {
    EXPECT_NE(std::string(e.what()).find("was lost"), std::string::npos) << e.what();
  }
  ls::gl::detail::injected_reset_status() = GL_NO_ERROR;
  EXPECT_EQ(r.frame().pixels, before);
  {
    const ls::gl::Context fresh = ls::gl::Context::headless();
    ls::gl::TwoPassRenderer<Refr, Refl, Env> again(fresh, Scene::get().refr, nullptr, env);
    EXPECT_EQ(again.render(cam).pixels, before);
  }
  ctx->make_current();
  // A platform that is not there is refused by name, not crashed on.
  try {
    auto other = ls::gl::Context::headless({.platform = ls::gl::Platform::device});
    ctx->make_current();
    SUCCEED() << "this machine also has the device platform: " << other.renderer();
  } catch (const ls::gl::ContextError& e) {
    ctx->make_current();
    EXPECT_NE(std::string(e.what()).find("device"), std::string::npos) << e.what();
  }
}

TEST(GlBackend, AGlFieldIsTheCpuFieldWithADeviceCopyTheRendererUses) {
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  using GRefr = ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane, ls::Gl>;
  using GEnv = ls::LightField<ls::Rgb<ls::Half>, ls::LatLong, ls::Gl>;
  using Env = ls::EnvironmentMap<ls::LatLong>;
  GRefr refr(s.slab);
  refr.fill_index([&](const ls::Extents<4>& i) { return s.refr.at(i); });
  const Env cpu_env = make_env(ls::LatLong(128, 64));
  GEnv env(cpu_env.param());
  env.fill_index([&](const ls::Extents<2>& i) { return cpu_env.at(i); });
  // The same interface as Cpu: lookups on the host copy give the CPU field's values.
  for (const ls::Ray& r : camera.generate()) {
    const auto a = s.refr.lookup(r), b = refr.lookup(r);
    ASSERT_EQ(a.status, b.status);
    ASSERT_EQ(a.value, b.value);
  }
  EXPECT_FALSE(refr.storage().on_device(*ctx));
  ls::gl::TwoPassRenderer<GRefr, Refl, GEnv> gpu(*ctx, refr, nullptr, env);
  EXPECT_TRUE(refr.storage().on_device(*ctx));  // uploaded once, kept by the field
  EXPECT_TRUE(env.storage().on_device(*ctx));
  ls::TwoPassRenderer<Refr, Refl, Env> cpu(s.refr, nullptr, cpu_env);
  const auto d = compare_frames(cpu.render(camera), gpu.render(camera));
  EXPECT_EQ(d.coverage_mismatch, 0u) << d;
  EXPECT_LT(d.mean, 1e-5) << d;
  EXPECT_LT(d.max, 1e-3) << d;
  const auto first = refr.storage().texture(*ctx, refr.param());
  EXPECT_EQ(first, refr.storage().texture(*ctx, refr.param()));  // no second upload
  refr.set({0, 0, 0, 0}, refr.at({0, 0, 0, 0}));                 // a store drops the device copy
  EXPECT_FALSE(refr.storage().on_device(*ctx));
  EXPECT_NE(first, refr.storage().texture(*ctx, refr.param()));
}

TEST(GlTriangleFan, ReproducesFieldsLinearInTheStPlaneExactly) {
  // The fans' alphas are the hat functions of a triangulation of the (s,t) plane: they sum to 1
  // and reproduce any function affine in (s,t) (and bilinear in (u,v), by the bilinear texture
  // reads), so for such a field the fan method equals exact quadrilinear interpolation up to
  // rounding. The field holds unnormalized direction vectors affine in the grid coordinates.
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  using F = ls::LightField<ls::Covered<ls::Direction3<float>>, ls::TwoPlane>;
  const ls::TwoPlane slab(ls::PlaneRect{2.0f, {-1.5f, -1.5f}, {1.5f, 1.5f}, {7, 5}},
                          ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {16, 12}});
  F field(slab);
  field.fill_index([](const ls::Extents<4>& i) {
    const float u = static_cast<float>(i[0]), v = static_cast<float>(i[1]), s = static_cast<float>(i[2]),
                t = static_cast<float>(i[3]);
    ls::Covered<ls::Direction3<float>> c;
    c.value = {0.05f * u - 0.3f + 0.11f * s, 0.04f * v - 0.2f - 0.07f * t + 0.002f * u * v, -1.0f + 0.03f * s};
    c.coverage = 1.0f;
    return c;
  });
  using Env = ls::EnvironmentMap<ls::LatLong>;
  const Env env = make_env(ls::LatLong(128, 64));
  const ls::PinholeCamera cam({0.1f, 0.05f, 3.0f}, {0, 0, 0}, {0, 1, 0}, 30.0f, 64, 64);
  ls::gl::TwoPassRenderer<F, Refl, Env> exact(*ctx, field, nullptr, env);
  ls::gl::TwoPassRenderer<F, Refl, Env, ls::blend::Detect, ls::silhouette::Blend, ls::gl::pass1::TriangleFan> fan(
      *ctx, field, nullptr, env);
  const auto a = exact.render(cam), b = fan.render(cam);
  const auto d = compare_frames(a, b);
  EXPECT_EQ(d.coverage_mismatch, 0u) << d;
  EXPECT_GT(d.pixels, 2000u) << d;
  EXPECT_LT(d.max, 1e-4) << d;
}

TEST(GlTriangleFan, ApproximatesQuadrilinearInterpolationWithAMeasuredError) {
  // On the baked glass sphere (a field far from linear in (s,t)) the fan method differs from
  // exact quadrilinear interpolation, most at the silhouette, where the two interpolate coverage
  // differently. Reported and bounded, and it shrinks as the (s,t) resolution grows (measured on
  // llvmpipe, mean over fully covered pixels: 8 x 8: refract 0.0050, mirror 0.0090, fresnel
  // 0.0047; 16 x 16: 0.0006, 0.0013, 0.0005, an eighth of it).
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  Scene& s = const_cast<Scene&>(Scene::get());
  using Env = ls::EnvironmentMap<ls::LatLong>;
  const Env env = make_env(ls::LatLong(128, 64));
  using Fan = ls::gl::pass1::TriangleFan;
  ls::Tracer tracer(s.scene), first(s.scene, {.max_interactions = 1});
  const auto fine_slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {16, 16}, {48, 48});
  const Refr fine_refr = std::move(ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, fine_slab).slabs[0]);
  const Refl fine_refl = std::move(ls::bake<ls::Covered<ls::Reflection<ls::Half>>>(first, fine_slab).slabs[0]);
  auto measure = [&](const Refr& refr, const Refl& refl, auto model) {
    ls::gl::TwoPassRenderer<Refr, Refl, Env> exact(*ctx, refr, &refl, env);
    ls::gl::TwoPassRenderer<Refr, Refl, Env, ls::blend::Detect, ls::silhouette::Blend, Fan> fan(*ctx, refr, &refl, env);
    const auto d = compare_frames(exact.render(camera, model), fan.render(camera, model));
    std::cout << "[ fan vs quadrilinear ] " << refr.extents()[2] << "x" << refr.extents()[3] << " "
              << decltype(model)::name << ": " << d << "\n";
    EXPECT_GT(d.pixels, 1000u);
    return d;
  };
  auto both = [&](auto model) {
    const auto coarse = measure(s.refr, s.refl, model), fine = measure(fine_refr, fine_refl, model);
    EXPECT_GT(coarse.mean, 0.0) << "an approximation: some difference is expected";
    EXPECT_LT(coarse.mean, 0.015) << coarse;
    EXPECT_LT(coarse.max, 0.4) << coarse;
    EXPECT_LT(fine.mean, 0.4 * coarse.mean) << fine;
  };
  both(ls::shading::Refract{});
  both(ls::shading::Mirror{});
  both(ls::shading::Fresnel{});
}

TEST(GlVq, BothGpuMethodsRenderTheCompressedFieldAsItsDecompressedCopy) {
  // A VQ field (2x2x2x2 blocks, 16-bit indices) on the GPU, both ways, with no decompressed copy:
  // the single-pass shader (index -> codebook per tap, exact quadrilinear) against the CPU's VQ
  // render (itself bit-identical to the decompressed field's), and the paper's multi-pass
  // method (triangle fans, four (u,v) parity passes, bilinear weights from the replicated 2x2
  // basis texture) against the fan method on the decompressed copy.
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  using VRefr = ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane, ls::PaperVq>;
  using VRefl = ls::LightField<ls::Covered<ls::Reflection<ls::Half>>, ls::TwoPlane, ls::PaperVq>;
  const VRefr vrefr = ls::compress(s.refr, {.codebook_size = 64});
  const VRefl vrefl = ls::compress(s.refl, {.codebook_size = 64});
  const Refr drefr = ls::decompress(vrefr);
  const Refl drefl = ls::decompress(vrefl);
  using Env = ls::EnvironmentMap<ls::DualParaboloid>;
  const Env env = make_env(ls::DualParaboloid(128, 64));
  ls::TwoPassRenderer<VRefr, VRefl, Env> cpu(vrefr, &vrefl, env);
  ls::gl::TwoPassRenderer<VRefr, VRefl, Env> single(*ctx, vrefr, &vrefl, env);
  using Fan = ls::gl::pass1::TriangleFan;
  ls::gl::TwoPassRenderer<VRefr, VRefl, Env, ls::blend::Detect, ls::silhouette::Blend, Fan> multi(*ctx, vrefr, &vrefl, env);
  ls::gl::TwoPassRenderer<Refr, Refl, Env, ls::blend::Detect, ls::silhouette::Blend, Fan> dense_fan(*ctx, drefr, &drefl, env);
  const ls::gl::TwoPassRenderer<Refr, Refl, Env> dense(*ctx, drefr, &drefl, env);
  EXPECT_LT(single.gpu_bytes(), dense.gpu_bytes());  // the compressed form is what the GPU holds
  auto run = [&](auto model) {
    SCOPED_TRACE(std::string(decltype(model)::name));
    const auto a = compare_frames(cpu.render(camera, model), single.render(camera, model));
    EXPECT_EQ(a.coverage_mismatch, 0u) << a;
    EXPECT_LT(a.mean, 1e-5) << a;
    EXPECT_LT(a.max, 1e-3) << a;
    const auto b = compare_frames(dense_fan.render(camera, model), multi.render(camera, model));
    // the parity passes' bilinear weights come from the texture unit's filter: exact on llvmpipe
    // for a float texture (measured max 1.3e-6), fixed point on GPUs (8 fractional bits on
    // NVIDIA's: each weight within 1/512), which errs by that fraction of the difference between
    // neighbouring codes, then by the environment's gradient: a looser bound there
    const bool exact_weights = ctx->software();
    std::cout << "[ measured ] paper's VQ passes against the dense fans, " << decltype(model)::name << ": " << b << "\n";
    EXPECT_LT(b.mean, exact_weights ? 1e-4 : 2e-3) << b;
    EXPECT_LT(b.max, exact_weights ? 1e-2 : 5e-2) << b;
  };
  run(ls::shading::Refract{});
  run(ls::shading::Mirror{});
  run(ls::shading::Fresnel{});
}

TEST(GlRenderer, ADispersiveObjectRendersEachChannelThroughItsOwnFieldAsTheCpuDoes) {
  // PerChannel: three refraction fields baked with the red, green and blue indices; pass 1 runs
  // once per field, pass 2 takes each pixel channel from its own field's code (coverage from
  // green). Against the CPU's dispersive render, for direction codes in every model (the
  // reflection with the green pass), coordinate codes with direction blending, and the fans; and
  // channel by channel against single-field GL renders where all three fields cover the pixel.
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  // a channel of the dispersive program against the single-field one: the same bits on llvmpipe;
  // two programs (the dispersive one defines DISPERSION) may be compiled apart on a GPU (fused
  // multiply-adds where the other rounds twice), so there within a few ulps of the radiance
  const bool software = ctx->software();
  const auto same_channel = [software](float a, float b) {
    return software ? a == b : std::abs(a - b) <= 1e-5f * std::max(1.0f, std::abs(a));
  };
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::dispersive({1.45f, 1.5f, 1.6f}));
  std::vector<Refr> dirs;
  std::vector<Coord> coords;
  const ls::LatLong ll(128, 64);
  for (unsigned c = 0; c < 3; ++c) {
    const ls::Tracer t(scene, {.channel = c});
    dirs.push_back(std::move(ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(t, s.slab).slabs[0]));
    coords.push_back(std::move(ls::bake(t, s.slab, {}, ls::EnvCoordCode<float, ls::LatLong>{ll}).slabs[0]));
  }
  const auto env = make_env(ll);
  using Env = ls::EnvironmentMap<ls::LatLong>;
  using PD = ls::PerChannel<Refr>;
  using PCo = ls::PerChannel<Coord>;
  const PD pd{{&dirs[0], &dirs[1], &dirs[2]}};
  const PCo pco{{&coords[0], &coords[1], &coords[2]}};
  auto expect_close = [](const ls::RenderedFrame& a, const ls::RenderedFrame& b, const char* what) {
    const auto d = compare_frames(a, b);
    SCOPED_TRACE(what);
    EXPECT_EQ(d.coverage_mismatch, 0u) << d;
    EXPECT_GT(d.pixels, 1000u) << d;
    EXPECT_LT(d.mean, 1e-5) << d;
    EXPECT_LT(d.max, 1e-3) << d;
    EXPECT_LT(d.max_silhouette, 1e-3) << d;
    std::cout << "[ dispersion ] " << what << ": " << d << "\n";
  };
  {
    ls::TwoPassRenderer<PD, Refl, Env> cpu(pd, &s.refl, env);
    ls::gl::TwoPassRenderer<PD, Refl, Env> gpu(*ctx, pd, &s.refl, env);
    expect_close(cpu.render(camera), gpu.render(camera), "directions, refract");
    expect_close(cpu.render(camera, ls::shading::Mirror{}), gpu.render(camera, ls::shading::Mirror{}), "directions, mirror");
    const ls::RenderedFrame a = cpu.render(camera, ls::shading::Fresnel{});
    const ls::RenderedFrame g = gpu.render(camera, ls::shading::Fresnel{});
    expect_close(a, g, "directions, fresnel");
    // channel by channel the single-field renders, where every field covers the pixel
    const ls::RenderedFrame d = gpu.render(camera);
    std::vector<ls::RenderedFrame> single;
    for (std::size_t c = 0; c < 3; ++c) {
      ls::gl::TwoPassRenderer<Refr, Refl, Env> one(*ctx, dirs[c], nullptr, env);
      single.push_back(one.render(camera));
    }
    std::size_t inside = 0;
    double spread = 0.0;
    for (std::size_t i = 0; i < d.pixels.size(); ++i) {
      if (!(single[0].coverage[i] >= 1.0f && single[1].coverage[i] >= 1.0f && single[2].coverage[i] >= 1.0f)) continue;
      ++inside;
      for (int c = 0; c < 3; ++c) {
        const float want = single[static_cast<std::size_t>(c)].pixels[i][c];
        ASSERT_TRUE(same_channel(d.pixels[i][c], want)) << "pixel " << i << " channel " << c << ": " << d.pixels[i][c]
                                                        << " against " << want;
      }
      spread = std::max<double>(spread, std::abs(single[0].pixels[i].x - single[2].pixels[i].x));
    }
    EXPECT_GT(inside, 500u);
    EXPECT_GT(spread, 0.01);  // the channels really differ: the object disperses
  }
  {
    ls::TwoPassRenderer<PCo, Refl, Env, ls::blend::Directions> cpu(pco, nullptr, env);
    ls::gl::TwoPassRenderer<PCo, Refl, Env, ls::blend::Directions> gpu(*ctx, pco, nullptr, env);
    expect_close(cpu.render(camera), gpu.render(camera), "lat-long coordinates, blend::Directions");
  }
  {
    // the fans, each channel's summed in turn, against the single-field fans
    using Fan = ls::gl::pass1::TriangleFan;
    ls::gl::TwoPassRenderer<PD, Refl, Env, ls::blend::Detect, ls::silhouette::Blend, Fan> fan(*ctx, pd, nullptr, env);
    const ls::RenderedFrame f = fan.render(camera);
    for (std::size_t c = 0; c < 3; ++c) {
      ls::gl::TwoPassRenderer<Refr, Refl, Env, ls::blend::Detect, ls::silhouette::Blend, Fan> one(*ctx, dirs[c], nullptr, env);
      const ls::RenderedFrame o = one.render(camera);
      for (std::size_t i = 0; i < f.pixels.size(); ++i) {
        if (!(o.coverage[i] >= 1.0f && f.coverage[i] >= 1.0f)) continue;
        ASSERT_TRUE(same_channel(f.pixels[i][static_cast<int>(c)], o.pixels[i][static_cast<int>(c)]))
            << "channel " << c << " pixel " << i << ": " << f.pixels[i][static_cast<int>(c)] << " against "
            << o.pixels[i][static_cast<int>(c)];
      }
    }
  }
  EXPECT_THROW((ls::gl::TwoPassRenderer<PD, Refl, Env>(*ctx, PD{}, nullptr, env)), ls::Error);
}

TEST(GlRenderer, ThePolesOfALatLongMapReadWhereTheCpuReads) {
  // A background ray straight along +Y or -Y: its x and z are zero, where GLSL leaves atan(x, z)
  // undefined (a driver may return 0, pi or NaN) and the CPU's atan2 of signed zeros gives u = 0
  // or 1 (param/lat_long.hpp). The pole's texel row varies with u, so a wrong u shows.
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  const auto env = make_env(ls::LatLong(64, 32));
  ls::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<ls::LatLong>> cpu(s.refr, nullptr, env);
  ls::gl::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<ls::LatLong>> gpu(*ctx, s.refr, nullptr, env);
  for (const float y : {1.0f, -1.0f}) {
    SCOPED_TRACE(y > 0 ? "+Y" : "-Y");
    const ls::PinholeCamera cam({3.0f, 0.0f, 0.0f}, {3.0f, y, 0.0f}, {1.0f, 0.0f, 0.0f}, 30.0f, 1, 1);
    const ls::Ray r = cam.ray(0, 0);
    ASSERT_TRUE(r.direction.x == 0.0f && r.direction.z == 0.0f) << r.direction.x << " " << r.direction.z;
    const ls::RenderedFrame a = cpu.render(cam), b = gpu.render(cam);
    EXPECT_EQ(a.coverage[0], 0.0f);
    EXPECT_LT(glm::length(a.pixels[0] - b.pixels[0]), 1e-4f)
        << "CPU " << a.pixels[0].x << " " << a.pixels[0].y << " " << a.pixels[0].z << ", GL " << b.pixels[0].x << " "
        << b.pixels[0].y << " " << b.pixels[0].z;
    // and the pole row does vary with u: the texel at u = 1/4 differs from the CPU's pixel
    const glm::vec3 other = env.lookup(glm::vec3(std::sin(0.05f), y * std::cos(0.05f), 0.0f)).value;
    EXPECT_GT(glm::length(other - a.pixels[0]), 1e-3f);
  }
}

TEST(GlRenderer, CancellingDirectionsTakeTheFirstOfTheHeaviestTapsAsOnTheCpu) {
  // The CPU's tie-break (tests/unit/direction_blend_test.cpp) in the shaders: a hand-built field
  // whose tied heaviest taps point to +Z and -Z; their blend has no direction, and the pixel
  // takes the first heaviest tap, +Z. Coordinate codes (Directions and Detect) and atlas Ray4
  // codes. The test needs the rasterized pixel to meet the grid where the taps tie, as the
  // CPU's ray does; a GPU whose pass 1 rounds that position differently would break the tie
  // and fail it.
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const ls::PinholeCamera cam = ls::test::tied_camera();
  using CF = ls::test::TiedCoordField;
  using CRefl = ls::LightField<ls::Covered<ls::Reflection<float>>, ls::TwoPlane>;
  const CF coords = ls::test::tied_coordinate_field();
  const ls::EnvironmentMap<ls::Octahedral> env = ls::test::tied_environment();
  ls::TwoPassRenderer<CF, CRefl, ls::EnvironmentMap<ls::Octahedral>, ls::blend::Directions> cpu(coords, nullptr, env);
  const ls::RenderedFrame want = cpu.render(cam);
  ASSERT_GT(want.pixels[0].x, 0.9f);  // +Z's colour
  const auto run = [&](auto blend, const char* name) {
    SCOPED_TRACE(name);
    ls::gl::TwoPassRenderer<CF, CRefl, ls::EnvironmentMap<ls::Octahedral>, decltype(blend)> gpu(*ctx, coords, nullptr, env, blend);
    const ls::RenderedFrame got = gpu.render(cam);
    EXPECT_NEAR(got.coverage[0], 1.0f, 1e-6f);
    EXPECT_LT(glm::length(got.pixels[0] - want.pixels[0]), 1e-5f)
        << got.pixels[0].x << " " << got.pixels[0].y << " " << got.pixels[0].z << " (+Z: " << want.pixels[0].x << " "
        << want.pixels[0].y << " " << want.pixels[0].z << ")";
  };
  run(ls::blend::Directions{}, "coordinate codes, blend::Directions");
  run(ls::blend::Detect{.max_spread = 1e-30f}, "coordinate codes, blend::Detect");

  using RF = ls::test::TiedRayField;
  using Illum = ls::test::TiedIllumination;
  const RF rays = ls::test::tied_ray_field();
  const Illum illum = ls::test::tied_illumination();
  ls::TwoPassRenderer<RF, CRefl, Illum, ls::blend::Directions> cpu4(rays, nullptr, illum);
  ls::gl::TwoPassRenderer<RF, CRefl, Illum, ls::blend::Directions> gpu4(*ctx, rays, nullptr, illum);
  const ls::RenderedFrame w4 = cpu4.render(cam), g4 = gpu4.render(cam);
  ASSERT_GT(w4.pixels[0].x, 0.9f);
  EXPECT_LT(glm::length(g4.pixels[0] - w4.pixels[0]), 1e-5f)
      << "atlas Ray4 codes: " << g4.pixels[0].x << " " << g4.pixels[0].y << " " << g4.pixels[0].z;
}

TEST(GlRenderer, Ray4CodesLookUpAnIlluminationLightFieldAsTheCpuDoes) {
  // Pass 2 as a 4D lookup: the coded-ray image holds (u,v,s,t) in an illumination light field,
  // read with exact quadrilinear interpolation; the background is the light field along the
  // camera ray. Against the CPU renderer (tests/embree: the CPU against its own composition).
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const auto illum = ls::test::make_illumination();
  const auto geo = ls::test::make_ray4_geometry(illum.param());
  using G = ls::test::Ray4Geometry;
  using I = ls::test::Illumination;
  const ls::PinholeCamera cam({0.1f, 0.05f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, 64, 64);
  ls::TwoPassRenderer<G, Refl, I> cpu(geo, nullptr, illum);
  ls::gl::TwoPassRenderer<G, Refl, I> gpu(*ctx, geo, nullptr, illum);
  const auto a = cpu.render(cam), b = gpu.render(cam);
  const auto d = compare_frames(a, b);
  EXPECT_EQ(d.coverage_mismatch, 0u) << d;
  EXPECT_GT(d.pixels, 1000u) << d;
  EXPECT_LT(d.mean, 1e-5) << d;
  EXPECT_LT(d.max, 1e-3) << d;
  EXPECT_LT(d.max_silhouette, 1e-3) << d;
  std::size_t object = 0;
  for (float c : b.coverage) object += c > 0.0f;
  EXPECT_GT(object, 500u);  // the object covers part of the frame, the background the rest
  EXPECT_LT(object, 4000u);
  // The triangle fans give Ray4 codes too.
  using Fan = ls::gl::pass1::TriangleFan;
  ls::gl::TwoPassRenderer<G, Refl, I, ls::blend::Detect, ls::silhouette::Blend, Fan> fan(*ctx, geo, nullptr, illum);
  const auto f = compare_frames(a, fan.render(cam));
  std::cout << "[ ray4 ] quadrilinear: " << d << "\n[ ray4 ] fans: " << f << "\n";
  EXPECT_LT(f.mean, 0.05) << f;
}

namespace {
/// The glass sphere in the near-field room (scale 1): its tracer, a 64 x 64 camera, the view slab
/// (6 x 6 x 48 x 48), the room seen from the centre (the fallback map), the light field of the
/// six box slabs (8^2 x 16^2) with that map, and the sphere's Ray4 codes in their atlas.
struct NearFieldAtlas {
  using Env = ls::EnvironmentMap<ls::LatLong>;
  using Illum = ls::Illumination<ls::Rgb<ls::Half>, Env>;
  using R4 = ls::LightField<ls::Covered<ls::Ray4<ls::Half>>, ls::TwoPlane>;
  ls::Surroundings sur;
  ls::Scene scene;
  ls::PinholeCamera cam{ls::test::near_field_eye, {0, 0, 0}, {0, 1, 0}, 30.0f, 64, 64};
  ls::TwoPlane view = ls::test::near_field_view(6, 48);
  std::optional<ls::Tracer> tracer;
  std::optional<Env> fallback;
  std::optional<Illum> illum;
  R4 codes{view};
  NearFieldAtlas() {
    ls::test::add_near_field_room(sur, 1.0f);
    ls::test::add_near_field_object(scene);
    tracer.emplace(scene);
    const auto box = ls::fit_box_slabs(ls::test::near_field_volume, {8, 8}, {16, 16});
    fallback.emplace(ls::capture_environment(sur, glm::vec3(0.0f), ls::LatLong(128, 64), ls::test::Sky{}));
    illum.emplace(ls::capture<ls::Rgb<ls::Half>>(sur, std::vector<ls::TwoPlane>(box.begin(), box.end()),
                                                 ls::test::near_field_volume, ls::test::Sky{}),
                  *fallback);
    codes = std::move(ls::bake(*tracer, view, ls::BakeOptions{}, ls::AtlasRay4Code<ls::Half>{illum->atlas()}).slabs[0]);
  }
  NearFieldAtlas(const NearFieldAtlas&) = delete;  // the tracer points at the scene
  NearFieldAtlas& operator=(const NearFieldAtlas&) = delete;
};
}  // namespace

TEST(GlRenderer, AtlasRay4CodesLookUpAMultiSlabIlluminationAsTheCpuDoes) {
  // The paper's section 4.1 with several slabs: a glass sphere in a near-field room, its
  // surroundings captured over the six box slabs around it plus a fallback map, the sphere's
  // rays baked as Ray4 codes in their SlabAtlas. Pass 2 finds each code's band (a slab, or the
  // fallback map by direction); pass 1 blends the taps of pixels at the bands' seams as rays
  // (blend::Detect, Directions) or not (Codes). Against the CPU renderer, with and without a
  // free volume (background lines that miss it read the fallback map) and without a map.
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  NearFieldAtlas nf;
  using Illum = NearFieldAtlas::Illum;
  using R4 = NearFieldAtlas::R4;
  const ls::Tracer& tracer = *nf.tracer;
  const ls::PinholeCamera& cam = nf.cam;
  const ls::TwoPlane& view = nf.view;
  const NearFieldAtlas::Env& fallback = *nf.fallback;
  const Illum& illum = *nf.illum;
  R4& codes = nf.codes;
  auto run = [&]<class B>(B, const Illum& il, const char* what) {
    ls::TwoPassRenderer<R4, Refl, Illum, B> cpu(codes, nullptr, il);
    ls::gl::TwoPassRenderer<R4, Refl, Illum, B> gpu(*ctx, codes, nullptr, il);
    const ls::RenderedFrame a = cpu.render(cam), b = gpu.render(cam);
    const auto d = compare_frames(a, b);
    SCOPED_TRACE(std::string(what) + " " + std::string(B::name));
    std::cout << "[ atlas ] " << what << ", " << B::name << ": " << d << " (CPU blended " << a.direction_blended
              << " pixels as rays)\n";
    EXPECT_EQ(d.coverage_mismatch, 0u) << d;
    EXPECT_GT(d.pixels, 1000u) << d;
    // measured on llvmpipe: mean <= 4.4e-7, max <= 5.2e-5
    EXPECT_LT(d.mean, 1e-5) << d;
    EXPECT_LT(d.max, 1e-3) << d;
    return a;
  };
  const ls::RenderedFrame codes_only = run(ls::blend::Codes{}, illum, "fallback map");
  run(ls::blend::Directions{}, illum, "fallback map");
  const ls::RenderedFrame detect = run(ls::blend::Detect{}, illum, "fallback map");
  EXPECT_GT(detect.direction_blended, 20u);  // the bands' seams are crossed and detected
  double seam = 0.0;  // the blend changes the seam pixels (else the test would not see it)
  for (std::size_t i = 0; i < detect.pixels.size(); ++i)
    seam = std::max<double>(seam, glm::length(detect.pixels[i] - codes_only.pixels[i]));
  EXPECT_GT(seam, 0.05);
  Illum bounded = illum;
  bounded.set_free_volume(ls::test::near_field_volume);
  const ls::RenderedFrame b = run(ls::blend::Detect{}, bounded, "free volume");
  double background = 0.0;  // the free volume changes the background
  for (std::size_t i = 0; i < b.pixels.size(); ++i)
    if (b.coverage[i] == 0.0f) background = std::max<double>(background, glm::length(b.pixels[i] - detect.pixels[i]));
  EXPECT_GT(background, 0.01);
  Illum bare(std::vector<Illum::slab_field>(illum.slabs().begin(), illum.slabs().end()));
  bare.set_free_volume(ls::test::near_field_volume);
  run(ls::blend::Detect{}, bare, "no map");
  // The environment exchanged at run time: the renderer made for one reads the other's.
  {
    ls::gl::TwoPassRenderer<R4, Refl, Illum> gpu(*ctx, codes, nullptr, illum);
    gpu.set_environment(bounded);
    EXPECT_LT(compare_frames(b, gpu.render(cam)).mean, 1e-5);
  }
  // Three of the six slabs: the rays that leave through the others are coded in the fallback
  // band (their direction, looked up in the map), and seams run between slabs and that band.
  Illum half(std::vector<Illum::slab_field>{illum[0], illum[2], illum[4]}, fallback);
  codes = std::move(ls::bake(tracer, view, ls::BakeOptions{}, ls::AtlasRay4Code<ls::Half>{half.atlas()}).slabs[0]);
  std::size_t fell_back = 0;
  using tr = ls::sample_traits<ls::Covered<ls::Ray4<ls::Half>>>;
  for (std::uint32_t i = 0; i < codes.size(); ++i) {
    const auto v = tr::decode(tr::load(codes.storage().data()[i]));
    fell_back += v.coverage > 0.0f && half.atlas().band_of(v.value) == half.atlas().fallback_band();
  }
  EXPECT_GT(fell_back, 500u);  // measured 946
  run(ls::blend::Codes{}, half, "three slabs");
  run(ls::blend::Directions{}, half, "three slabs");
  EXPECT_GT(run(ls::blend::Detect{}, half, "three slabs").direction_blended, 20u);
}

TEST(GlRenderer, LeavesTheStateOfTheContextAsItFoundIt) {
  // A context of the user's own (a window's) keeps its framebuffer, program, vertex array,
  // viewport, blending, depth test, sRGB and pixel-store state across uploads, renders and a
  // presented frame (gl::StateGuard).
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  const auto env = make_env(ls::LatLong(64, 32));
  GLuint fbo = 0, vao = 0, tex = 0;
  glCreateFramebuffers(1, &fbo);
  glCreateTextures(GL_TEXTURE_2D, 1, &tex);
  glTextureStorage2D(tex, 1, GL_RGBA8, 8, 8);
  glNamedFramebufferTexture(fbo, GL_COLOR_ATTACHMENT0, tex, 0);
  glCreateVertexArrays(1, &vao);
  const ls::gl::Program user = ls::gl::link_program(*ctx, "user", ls::gl::fullscreen_vertex_glsl(),
                                                    "#version 450 core\nout vec4 c;\nvoid main() { c = vec4(1.0); }\n");
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glUseProgram(user.get());
  glBindVertexArray(vao);
  glViewport(1, 2, 5, 6);
  glEnable(GL_BLEND);
  glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ZERO);
  glBlendEquation(GL_MAX);
  glEnable(GL_DEPTH_TEST);
  glEnable(GL_FRAMEBUFFER_SRGB);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 2);
  glPixelStorei(GL_PACK_ALIGNMENT, 8);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 3);
  auto expect_user_state = [&](const char* after) {
    SCOPED_TRACE(after);
    GLint v = 0, vp[4] = {0, 0, 0, 0};
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &v);
    EXPECT_EQ(static_cast<GLuint>(v), fbo);
    glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &v);
    EXPECT_EQ(static_cast<GLuint>(v), fbo);
    glGetIntegerv(GL_CURRENT_PROGRAM, &v);
    EXPECT_EQ(static_cast<GLuint>(v), user.get());
    glGetIntegerv(GL_VERTEX_ARRAY_BINDING, &v);
    EXPECT_EQ(static_cast<GLuint>(v), vao);
    glGetIntegerv(GL_VIEWPORT, vp);
    EXPECT_TRUE(vp[0] == 1 && vp[1] == 2 && vp[2] == 5 && vp[3] == 6);
    EXPECT_TRUE(glIsEnabled(GL_BLEND) && glIsEnabled(GL_DEPTH_TEST) && glIsEnabled(GL_FRAMEBUFFER_SRGB));
    glGetIntegerv(GL_BLEND_SRC_RGB, &v);
    EXPECT_EQ(v, GL_SRC_ALPHA);
    glGetIntegerv(GL_BLEND_DST_RGB, &v);
    EXPECT_EQ(v, GL_ONE_MINUS_SRC_ALPHA);
    glGetIntegerv(GL_BLEND_EQUATION_RGB, &v);
    EXPECT_EQ(v, GL_MAX);
    glGetIntegerv(GL_UNPACK_ALIGNMENT, &v);
    EXPECT_EQ(v, 2);
    glGetIntegerv(GL_PACK_ALIGNMENT, &v);
    EXPECT_EQ(v, 8);
    glGetIntegerv(GL_UNPACK_ROW_LENGTH, &v);
    EXPECT_EQ(v, 3);
  };
  {
    using Fan = ls::gl::pass1::TriangleFan;
    ls::gl::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<ls::LatLong>, ls::blend::Detect, ls::silhouette::Blend, Fan>
        gpu(*ctx, s.refr, &s.refl, env);
    expect_user_state("constructing a renderer");
    gpu.set_environment(env);
    gpu.set_reflection_environment(&env);
    expect_user_state("exchanging environments");
    const ls::RenderedFrame f = gpu.render(camera, ls::shading::Fresnel{});
    expect_user_state("rendering a frame");
    gpu.draw(camera);
    expect_user_state("drawing a frame");
    ls::gl::Presenter presenter(*ctx);
    presenter.draw(gpu.image(), camera.width(), camera.height(), 0, 0, 8, 8);
    expect_user_state("presenting a frame");
    // and what the renderer drew is right despite the user's state (blending, sRGB, alignment)
    ls::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<ls::LatLong>> cpu(s.refr, &s.refl, env);
    cpu.set_reflection_environment(&env);
    const auto d = compare_frames(cpu.render(camera, ls::shading::Fresnel{}), f);
    EXPECT_GT(d.pixels, 1000u) << d;
    EXPECT_LT(d.mean, 0.05) << d;  // the fans' approximation (mean 0.0047 on this sphere, README)
  }
  ls::gl::upload_environment(*ctx, env);
  expect_user_state("uploading a map");
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glUseProgram(0);
  glBindVertexArray(0);
  glDisable(GL_BLEND);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_FRAMEBUFFER_SRGB);
  glBlendFunc(GL_ONE, GL_ZERO);
  glBlendEquation(GL_FUNC_ADD);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  glDeleteVertexArrays(1, &vao);
  glDeleteFramebuffers(1, &fbo);
  glDeleteTextures(1, &tex);
}

TEST(GlRenderer, AHostileUserStateNeitherClipsNorCorruptsWhatTheLibraryDraws) {
  // A window's context may have face culling, a scissor box, colour masks, wireframe polygons,
  // a logic op, clip distances, rasterizer discard, read clamping, odd pixel-store parameters,
  // bound pixel buffers, sampler objects and textures of its own on the units. The library's
  // entry points draw in their own baseline (gl::StateGuard): uploads, frames of both pass-1
  // methods (the fans are triangles the y-flip turns round, so culling back faces would drop
  // them all), the paper's VQ passes (whose basis texture a nearest-filtering sampler object
  // would break) and a presented image come out as in a context of default state, and the
  // user's state is as it was afterwards.
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  const auto env = make_env(ls::LatLong(64, 32));
  using Fan = ls::gl::pass1::TriangleFan;
  using Exact = ls::gl::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<ls::LatLong>>;
  using Fans = ls::gl::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<ls::LatLong>, ls::blend::Detect,
                                       ls::silhouette::Blend, Fan>;
  GLuint tex = 0, fbo = 0, buf[2] = {0, 0};
  glCreateTextures(GL_TEXTURE_2D, 1, &tex);
  glTextureStorage2D(tex, 1, GL_RGBA8, 32, 32);
  glCreateFramebuffers(1, &fbo);
  glNamedFramebufferTexture(fbo, GL_COLOR_ATTACHMENT0, tex, 0);
  glCreateBuffers(2, buf);
  glNamedBufferData(buf[0], 1 << 16, nullptr, GL_STREAM_DRAW);
  glNamedBufferData(buf[1], 1 << 16, nullptr, GL_STREAM_READ);
  // everything drawn once in default state, once in the hostile one
  using VRefr = ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane, ls::PaperVq>;
  const VRefr vrefr = ls::compress(s.refr, {.codebook_size = 64});
  using VqFans = ls::gl::TwoPassRenderer<VRefr, Refl, ls::EnvironmentMap<ls::LatLong>, ls::blend::Detect,
                                         ls::silhouette::Blend, Fan>;
  struct Drawn {
    ls::RenderedFrame exact, fans, vq;
    std::vector<std::uint8_t> presented;
  };
  auto draw_all = [&] {
    Drawn d;
    Exact exact(*ctx, s.refr, &s.refl, env);
    Fans fans(*ctx, s.refr, &s.refl, env);
    VqFans vq(*ctx, vrefr, nullptr, env);
    d.exact = exact.render(camera, ls::shading::Fresnel{});
    d.fans = fans.render(camera, ls::shading::Fresnel{});
    d.vq = vq.render(camera);
    ls::gl::Presenter presenter(*ctx);
    GLint was = 0;
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &was);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo);
    presenter.draw(exact.image(), camera.width(), camera.height(), 0, 0, 32, 32);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(was));
    return d;
  };
  auto read_presented = [&] {  // in default state
    std::vector<std::uint8_t> px(32 * 32 * 4);
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    glGetTextureImage(tex, 0, GL_RGBA, GL_UNSIGNED_BYTE, static_cast<GLsizei>(px.size()), px.data());
    return px;
  };
  Drawn clean = draw_all();
  clean.presented = read_presented();
  ASSERT_NO_THROW(ctx->check("drawing in default state"));
  const auto lit = std::count_if(clean.presented.begin(), clean.presented.end(), [](std::uint8_t b) { return b > 0; });
  ASSERT_GT(lit, 1000) << "the presented image is nearly black";
  glClearTexImage(tex, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);

  glEnable(GL_CULL_FACE);
  glCullFace(GL_FRONT_AND_BACK);  // no triangle survives
  glEnable(GL_SCISSOR_TEST);
  glScissor(0, 0, 1, 1);
  glEnable(GL_STENCIL_TEST);
  glEnable(GL_COLOR_LOGIC_OP);
  glLogicOp(GL_CLEAR);
  glEnable(GL_RASTERIZER_DISCARD);
  glEnable(GL_CLIP_DISTANCE0);
  glDisable(GL_DITHER);
  glColorMaski(0, GL_FALSE, GL_TRUE, GL_FALSE, GL_TRUE);
  glColorMaski(1, GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
  glEnablei(GL_BLEND, 1);
  glBlendFuncSeparatei(1, GL_DST_COLOR, GL_ZERO, GL_ONE, GL_ONE);
  glBlendEquationSeparatei(1, GL_MIN, GL_MAX);
  glPolygonMode(GL_FRONT_AND_BACK, GL_LINE);
  glProvokingVertex(GL_FIRST_VERTEX_CONVENTION);
  glClampColor(GL_CLAMP_READ_COLOR, GL_TRUE);
  glBindBuffer(GL_PIXEL_UNPACK_BUFFER, buf[0]);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, buf[1]);
  GLuint sampler = 0, user_array = 0;
  glCreateSamplers(1, &sampler);
  glSamplerParameteri(sampler, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glSamplerParameteri(sampler, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glSamplerParameteri(sampler, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glSamplerParameteri(sampler, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &user_array);
  glTextureStorage3D(user_array, 1, GL_RGBA8, 4, 4, 2);
  for (GLuint u = 0; u < 15; ++u) {
    glBindSampler(u, sampler);
    glActiveTexture(GL_TEXTURE0 + u);
    glBindTexture(GL_TEXTURE_2D, tex);
    glBindTexture(GL_TEXTURE_2D_ARRAY, user_array);
  }
  glActiveTexture(GL_TEXTURE3);
  const std::array<std::pair<GLenum, GLint>, 14> store = {{{GL_UNPACK_ALIGNMENT, 8},
                                                          {GL_UNPACK_ROW_LENGTH, 7},
                                                          {GL_UNPACK_IMAGE_HEIGHT, 5},
                                                          {GL_UNPACK_SKIP_PIXELS, 3},
                                                          {GL_UNPACK_SKIP_ROWS, 2},
                                                          {GL_UNPACK_SKIP_IMAGES, 1},
                                                          {GL_UNPACK_SWAP_BYTES, 1},
                                                          {GL_PACK_ALIGNMENT, 2},
                                                          {GL_PACK_ROW_LENGTH, 9},
                                                          {GL_PACK_IMAGE_HEIGHT, 4},
                                                          {GL_PACK_SKIP_PIXELS, 1},
                                                          {GL_PACK_SKIP_ROWS, 3},
                                                          {GL_PACK_SKIP_IMAGES, 2},
                                                          {GL_PACK_SWAP_BYTES, 1}}};
  for (const auto& [name, v] : store) glPixelStorei(name, v);
  const Drawn hostile = draw_all();
  {
    SCOPED_TRACE("the user's state afterwards");
    GLint v = 0, mode[2] = {0, 0};
    GLboolean m[4];
    EXPECT_TRUE(glIsEnabled(GL_CULL_FACE) && glIsEnabled(GL_SCISSOR_TEST) && glIsEnabled(GL_STENCIL_TEST) &&
                glIsEnabled(GL_COLOR_LOGIC_OP) && glIsEnabled(GL_RASTERIZER_DISCARD) && glIsEnabled(GL_CLIP_DISTANCE0));
    EXPECT_FALSE(glIsEnabled(GL_DITHER));
    EXPECT_FALSE(glIsEnabledi(GL_BLEND, 0));
    EXPECT_TRUE(glIsEnabledi(GL_BLEND, 1));
    glGetIntegeri_v(GL_BLEND_SRC_RGB, 1, &v);
    EXPECT_EQ(v, GL_DST_COLOR);
    glGetIntegeri_v(GL_BLEND_EQUATION_ALPHA, 1, &v);
    EXPECT_EQ(v, GL_MAX);
    glGetIntegeri_v(GL_BLEND_SRC_RGB, 0, &v);
    EXPECT_EQ(v, GL_ONE);
    glGetBooleani_v(GL_COLOR_WRITEMASK, 0, m);
    EXPECT_TRUE(!m[0] && m[1] && !m[2] && m[3]);
    glGetBooleani_v(GL_COLOR_WRITEMASK, 1, m);
    EXPECT_TRUE(!m[0] && !m[1] && !m[2] && !m[3]);
    glGetIntegerv(GL_POLYGON_MODE, mode);
    EXPECT_EQ(mode[0], GL_LINE);
    glGetIntegerv(GL_PROVOKING_VERTEX, &v);
    EXPECT_EQ(v, GL_FIRST_VERTEX_CONVENTION);
    glGetIntegerv(GL_CLAMP_READ_COLOR, &v);
    EXPECT_EQ(v, GL_TRUE);
    glGetIntegerv(GL_PIXEL_UNPACK_BUFFER_BINDING, &v);
    EXPECT_EQ(static_cast<GLuint>(v), buf[0]);
    glGetIntegerv(GL_PIXEL_PACK_BUFFER_BINDING, &v);
    EXPECT_EQ(static_cast<GLuint>(v), buf[1]);
    for (const auto& [name, want] : store) {
      glGetIntegerv(name, &v);
      EXPECT_EQ(v, want) << "pixel-store parameter 0x" << std::hex << name;
    }
    glGetIntegerv(GL_ACTIVE_TEXTURE, &v);
    EXPECT_EQ(v, GL_TEXTURE3);
    for (GLuint u = 0; u < 15; ++u) {
      glActiveTexture(GL_TEXTURE0 + u);
      glGetIntegerv(GL_SAMPLER_BINDING, &v);
      EXPECT_EQ(static_cast<GLuint>(v), sampler) << "unit " << u;
      glGetIntegerv(GL_TEXTURE_BINDING_2D, &v);
      EXPECT_EQ(static_cast<GLuint>(v), tex) << "unit " << u;
      glGetIntegerv(GL_TEXTURE_BINDING_2D_ARRAY, &v);
      EXPECT_EQ(static_cast<GLuint>(v), user_array) << "unit " << u;
    }
  }
  for (GLuint u = 0; u < 15; ++u) {
    glBindSampler(u, 0);
    glActiveTexture(GL_TEXTURE0 + u);
    glBindTexture(GL_TEXTURE_2D, 0);
    glBindTexture(GL_TEXTURE_2D_ARRAY, 0);
  }
  glActiveTexture(GL_TEXTURE0);
  glDeleteSamplers(1, &sampler);
  glDeleteTextures(1, &user_array);
  // back to default state, then compare
  glDisable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glDisable(GL_SCISSOR_TEST);
  glDisable(GL_STENCIL_TEST);
  glDisable(GL_COLOR_LOGIC_OP);
  glLogicOp(GL_COPY);
  glDisable(GL_RASTERIZER_DISCARD);
  glDisable(GL_CLIP_DISTANCE0);
  glEnable(GL_DITHER);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glDisable(GL_BLEND);
  glBlendFunc(GL_ONE, GL_ZERO);
  glBlendEquation(GL_FUNC_ADD);
  glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
  glProvokingVertex(GL_LAST_VERTEX_CONVENTION);
  glClampColor(GL_CLAMP_READ_COLOR, GL_FIXED_ONLY);
  glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  for (const auto& [name, v] : store)
    glPixelStorei(name, name == GL_UNPACK_ALIGNMENT || name == GL_PACK_ALIGNMENT ? 4 : 0);
  ASSERT_NO_THROW(ctx->check("drawing in the hostile state"));
  const std::vector<std::uint8_t> presented = read_presented();
  auto same = [](const ls::RenderedFrame& a, const ls::RenderedFrame& b, const char* what) {
    SCOPED_TRACE(what);
    ASSERT_EQ(a.pixels.size(), b.pixels.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < a.pixels.size(); ++i)
      differ += std::memcmp(&a.pixels[i], &b.pixels[i], sizeof(glm::vec3)) != 0 || a.coverage[i] != b.coverage[i];
    EXPECT_EQ(differ, 0u) << "of " << a.pixels.size() << " pixels";
  };
  same(clean.exact, hostile.exact, "the exact pass 1");
  same(clean.fans, hostile.fans, "the triangle fans");
  same(clean.vq, hostile.vq, "the paper's VQ parity passes");
  EXPECT_TRUE(presented == clean.presented) << "the presented image differs";
  glDeleteBuffers(2, buf);
  glDeleteFramebuffers(1, &fbo);
  glDeleteTextures(1, &tex);
}

TEST(GlRenderer, HighlightsInTheShadersMatchTheCpusRelight) {
  // set_highlights: a third pass adds relight's highlights on the GPU. Against the CPU frame
  // relit by relight with the same surface field, lights and lobe (GGX and Phong; a point and a
  // directional light; a one-slab field and a SlabSet of it), and back to no highlights.
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  const Scene& s = Scene::get();
  using Surf = ls::LightField<ls::Covered<ls::Surface<ls::Half>>, ls::TwoPlane>;
  ls::Tracer first(s.scene, {.max_interactions = 1});
  const Surf surf = std::move(ls::bake<ls::Covered<ls::Surface<ls::Half>>>(first, s.slab).slabs[0]);
  const ls::SlabSet<ls::Covered<ls::Surface<ls::Half>>> surf_set(std::vector<Surf>{surf});
  const auto env = make_env(ls::LatLong(128, 64));
  const std::vector<ls::LocalLight> lights{ls::LocalLight::point({2.0f, 2.5f, 3.0f}, glm::vec3(40.0f)),
                                           ls::LocalLight::directional({-0.6f, 0.3f, 1.0f}, glm::vec3(3.0f, 2.5f, 2.0f))};
  ls::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<ls::LatLong>> cpu(s.refr, &s.refl, env);
  ls::gl::TwoPassRenderer<Refr, Refl, ls::EnvironmentMap<ls::LatLong>> gpu(*ctx, s.refr, &s.refl, env);
  const ls::RenderedFrame plain = gpu.render(camera, ls::shading::Fresnel{});
  auto check = [&](const auto& field, auto lobe, const char* what) {
    SCOPED_TRACE(what);
    ls::RenderedFrame a = cpu.render(camera, ls::shading::Fresnel{});
    ls::relight(a, camera, surf, lights, lobe, 1.5f);
    gpu.set_highlights(&field, lights, lobe, 1.5f);
    const ls::RenderedFrame b = gpu.render(camera, ls::shading::Fresnel{});
    const auto d = compare_frames(a, b);
    EXPECT_EQ(d.coverage_mismatch, 0u) << d;
    // measured on llvmpipe: mean 1.0e-6 (GGX and Phong), max 1.1e-5 and 9.1e-6 (the unlit frames alike)
    EXPECT_LT(d.mean, 1e-5) << d;
    EXPECT_LT(d.max, 1e-3) << d;
    double lit = 0.0;  // the highlights are there: the frame moved from the unlit one
    for (std::size_t i = 0; i < b.pixels.size(); ++i) lit = std::max(lit, double(glm::length(b.pixels[i] - plain.pixels[i])));
    EXPECT_GT(lit, 0.2);
    std::cout << "[ measure  ] highlights, " << what << ": GL against CPU " << d << "; largest highlight " << lit << "\n";
  };
  check(surf, ls::lobe::Ggx{0.15f}, "GGX, one slab");
  check(surf_set, ls::lobe::Phong{40.0f}, "Phong, a SlabSet");
  gpu.set_highlights(static_cast<const Surf*>(nullptr));
  const auto d = compare_frames(plain, gpu.render(camera, ls::shading::Fresnel{}));
  EXPECT_EQ(d.max, 0.0) << "no highlights after set_highlights(nullptr): " << d;
  // bad input is refused as relight refuses it, and too many lights
  EXPECT_THROW(gpu.set_highlights(&surf, lights, ls::lobe::Ggx{0.0f}, 1.5f), ls::Error);
  EXPECT_THROW(gpu.set_highlights(&surf, std::vector<ls::LocalLight>(17, lights[1]), ls::lobe::Ggx{}, 1.5f), ls::Error);
}

TEST(GlRenderer, SurfaceReflectionsInALightFieldAndAMapMatchTheCpu) {
  // A SurfaceReflection (render/surface_reflection.hpp): pass 2 reads the surface field, reflects
  // each camera ray at its first surface and looks the reflected ray up in the illumination light
  // field (the glass sphere in the near-field room, Ray4 codes in the atlas of six slabs), or its
  // direction in an environment map; F from the IOR at the ray's angle. Against the CPU
  // renderer: the Fresnel and mirror models, a one-slab surface field and a SlabSet of it.
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  NearFieldAtlas nf;
  using Env = NearFieldAtlas::Env;
  using Illum = NearFieldAtlas::Illum;
  using R4 = NearFieldAtlas::R4;
  using Surf = ls::LightField<ls::Covered<ls::Surface<ls::Half>>, ls::TwoPlane>;
  using SurfSet = ls::SlabSet<ls::Covered<ls::Surface<ls::Half>>>;
  const ls::Tracer& tracer = *nf.tracer;
  const ls::Tracer first(nf.scene, {.max_interactions = 1});
  const ls::PinholeCamera& cam = nf.cam;
  const ls::TwoPlane& view = nf.view;
  const Env& fallback = *nf.fallback;
  Illum& illum = *nf.illum;
  illum.set_free_volume(ls::test::near_field_volume);
  const R4& codes = nf.codes;
  const Surf surf = std::move(ls::bake<ls::Covered<ls::Surface<ls::Half>>>(first, view).slabs[0]);
  const SurfSet surf_set(std::vector<Surf>{surf});
  auto check = [&](const ls::RenderedFrame& a, const ls::RenderedFrame& b, const ls::RenderedFrame& refract,
                   const std::string& what) {
    SCOPED_TRACE(what);
    const auto d = compare_frames(a, b);
    double reflected = 0.0;  // the reflection is there: the frame moved from the refraction alone
    for (std::size_t i = 0; i < a.pixels.size(); ++i)
      reflected = std::max(reflected, double(glm::length(a.pixels[i] - refract.pixels[i])));
    std::cout << "[ measure  ] surface reflection, " << what << ": GL against CPU " << d << "; largest change from the "
              << "refraction " << reflected << "\n";
    EXPECT_EQ(d.coverage_mismatch, 0u) << d;
    EXPECT_GT(d.pixels, 1000u) << d;
    // measured on llvmpipe: mean <= 5.9e-7, max <= 8.7e-6
    EXPECT_LT(d.mean, 1e-5) << d;
    EXPECT_LT(d.max, 1e-3) << d;
    EXPECT_GT(reflected, 0.05);
  };
  auto run = [&]<class SF>(const SF& field, const char* what) {
    const ls::SurfaceReflection<SF> refl(field, 1.5f);
    ls::TwoPassRenderer<R4, ls::SurfaceReflection<SF>, Illum> cpu(codes, &refl, illum);
    ls::gl::TwoPassRenderer<R4, ls::SurfaceReflection<SF>, Illum> gpu(*ctx, codes, &refl, illum);
    const ls::RenderedFrame refract = cpu.render(cam, ls::shading::Refract{});
    check(cpu.render(cam, ls::shading::Fresnel{}), gpu.render(cam, ls::shading::Fresnel{}), refract,
          std::string("light field, Fresnel, ") + what);
    check(cpu.render(cam, ls::shading::Mirror{}), gpu.render(cam, ls::shading::Mirror{}), refract,
          std::string("light field, mirror, ") + what);
  };
  run(surf, "one slab");
  run(surf_set, "a SlabSet");
  // by direction in an environment map: the direction codes of the same view, the map of the
  // room seen from the centre
  using Dir = ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane>;
  const Dir dirs = std::move(ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, view).slabs[0]);
  const ls::SurfaceReflection<Surf> refl(surf, 1.5f);
  ls::TwoPassRenderer<Dir, ls::SurfaceReflection<Surf>, Env> cpu(dirs, &refl, fallback);
  ls::gl::TwoPassRenderer<Dir, ls::SurfaceReflection<Surf>, Env> gpu(*ctx, dirs, &refl, fallback);
  const ls::RenderedFrame refract = cpu.render(cam, ls::shading::Refract{});  // a copy: render reuses its frame
  check(cpu.render(cam, ls::shading::Fresnel{}), gpu.render(cam, ls::shading::Fresnel{}), refract, "map, Fresnel");
  // an IOR per channel (a dispersive object's reflectances): the shader's F per channel
  const ls::SurfaceReflection<Surf> disp(surf, glm::vec3(1.3f, 1.5f, 1.9f));
  ls::TwoPassRenderer<Dir, ls::SurfaceReflection<Surf>, Env> cpu_d(dirs, &disp, fallback);
  ls::gl::TwoPassRenderer<Dir, ls::SurfaceReflection<Surf>, Env> gpu_d(*ctx, dirs, &disp, fallback);
  const ls::RenderedFrame one = cpu.render(cam, ls::shading::Fresnel{});
  const ls::RenderedFrame per_channel = cpu_d.render(cam, ls::shading::Fresnel{});
  check(per_channel, gpu_d.render(cam, ls::shading::Fresnel{}), refract, "map, Fresnel, an IOR per channel");
  double moved = 0.0;  // the red and blue channels' F differ from the green one's
  for (std::size_t i = 0; i < one.pixels.size(); ++i)
    moved = std::max({moved, double(std::abs(per_channel.pixels[i].r - one.pixels[i].r)),
                      double(std::abs(per_channel.pixels[i].b - one.pixels[i].b))});
  EXPECT_GT(moved, 0.01);
}

TEST(GlRenderer, GlossyReflectionsAlongRaysReadTheReflectionsIlluminationAsOnTheCpu) {
  // set_reflection_environment with an Illumination: a SurfaceReflection's reflected rays read the
  // illumination prefiltered with the GGX lobe (render/prefilter_illumination.hpp), the refracted
  // rays the original, in the shader as on the CPU; an illumination of other slabs is refused.
  LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx);
  NearFieldAtlas nf;
  using Illum = NearFieldAtlas::Illum;
  using R4 = NearFieldAtlas::R4;
  using Surf = ls::LightField<ls::Covered<ls::Surface<ls::Half>>, ls::TwoPlane>;
  Illum& illum = *nf.illum;
  illum.set_free_volume(ls::test::near_field_volume);
  ls::PrefilterOptions opt;
  opt.samples = 8;
  const Illum glossy = ls::prefilter_ggx(illum, 0.5f, opt);
  const ls::Tracer first(nf.scene, {.max_interactions = 1});
  const Surf surf = std::move(ls::bake<ls::Covered<ls::Surface<ls::Half>>>(first, nf.view).slabs[0]);
  const ls::SurfaceReflection<Surf> refl(surf, 1.5f);
  ls::TwoPassRenderer<R4, ls::SurfaceReflection<Surf>, Illum> cpu(nf.codes, &refl, illum);
  ls::gl::TwoPassRenderer<R4, ls::SurfaceReflection<Surf>, Illum> gpu(*ctx, nf.codes, &refl, illum);
  const ls::RenderedFrame sharp = cpu.render(nf.cam, ls::shading::Mirror{});
  cpu.set_reflection_environment(&glossy);
  gpu.set_reflection_environment(&glossy);
  for (const bool mirror : {true, false}) {
    SCOPED_TRACE(mirror ? "mirror" : "Fresnel");
    const ls::RenderedFrame a = mirror ? cpu.render(nf.cam, ls::shading::Mirror{}) : cpu.render(nf.cam, ls::shading::Fresnel{});
    const ls::RenderedFrame b = mirror ? gpu.render(nf.cam, ls::shading::Mirror{}) : gpu.render(nf.cam, ls::shading::Fresnel{});
    const auto d = compare_frames(a, b);
    std::cout << "[ measure  ] glossy reflection along rays, " << (mirror ? "mirror" : "Fresnel") << ": GL against CPU " << d
              << "\n";
    EXPECT_EQ(d.coverage_mismatch, 0u) << d;
    EXPECT_GT(d.pixels, 1000u) << d;
    EXPECT_LT(d.mean, 1e-5) << d;
    EXPECT_LT(d.max, 1e-3) << d;
    if (mirror) {
      double moved = 0.0;  // the glossy frame is not the sharp one
      for (std::size_t i = 0; i < a.pixels.size(); ++i) moved = std::max(moved, double(glm::length(a.pixels[i] - sharp.pixels[i])));
      EXPECT_GT(moved, 0.05);
    }
  }
  // back to the illumination itself: the sharp frame again
  gpu.set_reflection_environment(nullptr);
  EXPECT_LT(compare_frames(sharp, gpu.render(nf.cam, ls::shading::Mirror{})).mean, 1e-5);
  // its own free volume: without one, the reflected rays whose lines miss the volume read the
  // slabs, not the map, on the GPU as on the CPU
  Illum no_volume = glossy;
  no_volume.set_free_volume(std::nullopt);
  cpu.set_reflection_environment(&no_volume);
  gpu.set_reflection_environment(&no_volume);
  EXPECT_LT(compare_frames(cpu.render(nf.cam, ls::shading::Mirror{}), gpu.render(nf.cam, ls::shading::Mirror{})).mean, 1e-5);
  // an illumination of other slabs is refused
  const auto other_box = ls::fit_box_slabs(ls::Sphere{{0, 0, 0}, 0.7f}, {2, 2}, {2, 2});
  std::vector<Illum::slab_field> other_slabs;
  for (const ls::TwoPlane& p : other_box) other_slabs.emplace_back(p);
  const Illum other(std::move(other_slabs));
  EXPECT_THROW(gpu.set_reflection_environment(&other), ls::Error);
}
