// SPDX-License-Identifier: MIT
// Relighting (issue 5, item 6): the first-surface normal and distance stored in a geometry field
// (Covered<Surface<T>>) against the analytic sphere's closed form, and the highlights `relight`
// adds against the same formula evaluated at traced first hits.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <cstdio>
#include <cstring>
#include <vector>

#include <glm/geometric.hpp>

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/bake/tracer.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/field/slab_set.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/relight.hpp>
#include <lightslab/render/two_pass.hpp>

namespace ls = lightslab;

namespace {

using SurfaceField = ls::LightField<ls::Covered<ls::Surface<float>>, ls::TwoPlane>;
using Refl = ls::LightField<ls::Covered<ls::Reflection<float>>, ls::TwoPlane>;
using Env = ls::EnvironmentMap<ls::LatLong>;

const glm::vec3 kEye(0.2f, 0.15f, 3.5f);

SurfaceField bake_surface(ls::Scene& scene, unsigned st, unsigned uv) {
  const ls::Tracer first(scene, {.max_interactions = 1});
  const ls::TwoPlane view = ls::fit_view_slab(ls::Sphere{{0, 0, 0}, 1.0f}, kEye, 0.25f, {st, st}, {uv, uv});
  return std::move(ls::bake<ls::Covered<ls::Surface<float>>>(first, view).slabs[0]);
}

}  // namespace

TEST(Relight, SurfaceCodesOfTheSphereMatchItsClosedForm) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  const ls::PinholeCamera cam(kEye + glm::vec3(0.03f, -0.02f, 0.0f), {0, 0, 0}, {0, 1, 0}, 40.0f, 64, 64);
  double previous_n = 1e9, previous_p = 1e9;
  for (const unsigned uv : {32u, 64u, 128u}) {
    const SurfaceField f = bake_surface(scene, 8, uv);
    double worst_n = 0.0, worst_p = 0.0;
    std::size_t n = 0;
    for (std::uint32_t y = 0; y < 64; ++y)
      for (std::uint32_t x = 0; x < 64; ++x) {
        const ls::Ray r = cam.ray(x, y);
        const glm::vec3 d = glm::normalize(r.direction);
        const float b = glm::dot(r.origin, d), disc = b * b - (glm::dot(r.origin, r.origin) - 1.0f);
        if (disc < 0.1f) continue;  // the interior (away from the silhouette)
        const glm::vec3 p = r.origin + (-b - std::sqrt(disc)) * d;  // closed form: first hit, normal p
        const auto s = f.lookup(r);
        ASSERT_EQ(s.status, ls::QueryStatus::ok);
        if (s.value.coverage < 1.0f) continue;  // a tap beyond the silhouette (coarse (u,v) cells)
        const ls::Ray line = f.param().decode(f.param().encode(r).coord);
        const glm::vec3 q = line.origin + s.value.value.distance * line.direction;
        worst_n = std::max(worst_n, double(std::acos(std::min(1.0f, glm::dot(s.value.value.normal, p)))));
        worst_p = std::max(worst_p, double(glm::length(q - p)));
        ++n;
      }
    std::printf("[ measure  ] surface 8x8 x %ux%u: worst normal %.4f rad, worst point %.4f (%zu pixels)\n", uv, uv, worst_n,
                worst_p, n);
    EXPECT_GT(n, 400u);
    EXPECT_LT(worst_n, 0.6 * previous_n);
    EXPECT_LT(worst_p, 0.6 * previous_p);
    previous_n = worst_n;
    previous_p = worst_p;
  }
  EXPECT_LT(previous_n, 0.003);  // measured 0.0015 rad
  EXPECT_LT(previous_p, 0.003);  // measured 0.0011
}

TEST(Relight, HighlightsMatchTheFormulaAtTracedFirstHitsAndAddUp) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  const ls::Tracer tracer(scene), first(scene, {.max_interactions = 1});
  const ls::TwoPlane view = ls::fit_view_slab(ls::Sphere{{0, 0, 0}, 1.0f}, kEye, 0.25f, {8, 8}, {96, 96});
  const auto refr = ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, view);
  const SurfaceField surf = bake_surface(scene, 8, 96);
  Env env(ls::LatLong(64, 32));
  env.fill([](const glm::vec3& d) { return glm::vec3(0.3f + 0.2f * d.y); });
  const ls::PinholeCamera cam(kEye + glm::vec3(0.03f, -0.02f, 0.0f), {0, 0, 0}, {0, 1, 0}, 40.0f, 80, 80);
  ls::TwoPassRenderer<std::decay_t<decltype(refr.slabs[0])>, Refl, Env> renderer(refr.slabs[0], nullptr, env);
  const ls::RenderedFrame base = renderer.render(cam);

  const std::vector<ls::LocalLight> a{ls::LocalLight::point({2.0f, 2.5f, 3.0f}, glm::vec3(40.0f))},
      b{ls::LocalLight::directional({-0.6f, 0.3f, 1.0f}, glm::vec3(3.0f, 2.5f, 2.0f))}, ab{a[0], b[0]};
  for (int which = 0; which < 2; ++which) {
    auto run = [&](const std::vector<ls::LocalLight>& lights) {
      ls::RenderedFrame f = base;
      if (which == 0) ls::relight(f, cam, surf, lights, ls::lobe::Ggx{0.15f}, 1.5f);
      else ls::relight(f, cam, surf, lights, ls::lobe::Phong{40.0f}, 1.5f);
      return f;
    };
    const auto fa = run(a), fb = run(b), fab = run(ab);
    double se = 0.0, peak = 0.0, additivity = 0.0, se_lit = 0.0;
    std::size_t n = 0, lit = 0;
    for (std::uint32_t y = 0; y < 80; ++y)
      for (std::uint32_t x = 0; x < 80; ++x) {
        const std::size_t i = std::size_t{y} * 80 + x;
        // The lights are run-time arguments: relit by both equals relit by each, added.
        additivity = std::max(additivity, double(glm::length((fa.pixels[i] - base.pixels[i]) + (fb.pixels[i] - base.pixels[i]) -
                                                          (fab.pixels[i] - base.pixels[i]))));
        if (base.coverage[i] < 1.0f) continue;
        const ls::Ray r = cam.ray(x, y);
        const ls::TraceResult t = tracer.trace(r);
        if (!t.hit()) continue;
        const glm::vec3 h = which == 0 ? ls::local_highlight(ls::lobe::Ggx{0.15f}, t.first_point, t.first_normal,
                                                              -glm::normalize(r.direction), ab, 1.5f)
                                       : ls::local_highlight(ls::lobe::Phong{40.0f}, t.first_point, t.first_normal,
                                                              -glm::normalize(r.direction), ab, 1.5f);
        const glm::vec3 d = (fab.pixels[i] - base.pixels[i]) - h;
        se += glm::dot(d, d) / 3.0;
        peak = std::max(peak, double(std::max({h.x, h.y, h.z})));
        ++n;
        if (std::max({h.x, h.y, h.z}) > 0.05f) {  // inside the highlights
          se_lit += glm::dot(d, d) / 3.0;
          ++lit;
        }
      }
    const double rmse = std::sqrt(se / double(std::max<std::size_t>(n, 1)));
    const double rmse_lit = std::sqrt(se_lit / double(std::max<std::size_t>(lit, 1)));
    std::printf("[ measure  ] %s highlights: RMSE %.5f against the traced ones over %zu object pixels, %.5f over the %zu "
                "pixels inside the highlights (peak %.3f); additivity %.2g\n",
                which == 0 ? "GGX" : "Phong", rmse, n, rmse_lit, lit, peak, additivity);
    EXPECT_GT(n, 1500u);
    EXPECT_GT(lit, 50u);
    EXPECT_GT(peak, 0.5) << "the lights must make visible highlights for the test to mean something";
    EXPECT_LT(rmse, 1e-3 * peak);      // measured 6e-5 of the peak (GGX), 6e-5 (Phong)
    EXPECT_LT(rmse_lit, 2e-3 * peak);  // measured 1.5e-4, 2.2e-4
    // The reference's own highlights (add_highlights) are this formula at traced first hits.
    ls::ReferenceImage ref;
    ref.width = ref.height = 80;
    ref.pixels.assign(80 * 80, glm::vec3(0.0f));
    ref.coverage.assign(80 * 80, 0.0f);
    if (which == 0) ls::add_highlights(ref, scene, cam, ab, ls::lobe::Ggx{0.15f}, 1.5f);
    else ls::add_highlights(ref, scene, cam, ab, ls::lobe::Phong{40.0f}, 1.5f);
    double worst = 0.0;
    for (std::uint32_t i = 0; i < 80 * 80; ++i) {
      const ls::Ray r = cam.ray(i % 80, i / 80);
      const ls::TraceResult t = tracer.trace(r);
      const glm::vec3 h = !t.hit() ? glm::vec3(0.0f)
                          : which == 0 ? ls::local_highlight(ls::lobe::Ggx{0.15f}, t.first_point, t.first_normal,
                                                             -glm::normalize(r.direction), ab, 1.5f)
                                       : ls::local_highlight(ls::lobe::Phong{40.0f}, t.first_point, t.first_normal,
                                                             -glm::normalize(r.direction), ab, 1.5f);
      worst = std::max(worst, double(glm::length(ref.pixels[i] - h)));
    }
    EXPECT_LT(worst, 1e-6);
    EXPECT_LT(additivity, 1e-5);
  }
  // A frame of another size is refused.
  ls::RenderedFrame wrong = base;
  wrong.width = 10;
  EXPECT_THROW(ls::relight(wrong, cam, surf, ab, ls::lobe::Ggx{}, 1.5f), ls::Error);
}

TEST(Relight, LobesAreZeroBelowTheHorizonAndFollowTheMirrorDirection) {
  const glm::vec3 n(0, 0, 1), v = glm::normalize(glm::vec3(0.3f, 0.0f, 1.0f));
  const glm::vec3 mirror(-v.x, -v.y, v.z);  // v reflected about n
  const std::vector<ls::LocalLight> at_mirror{ls::LocalLight::directional(mirror, glm::vec3(1.0f))};
  const std::vector<ls::LocalLight> below{ls::LocalLight::directional({0, 0.2f, -1.0f}, glm::vec3(1.0f))};
  const std::vector<ls::LocalLight> off{ls::LocalLight::directional(glm::normalize(mirror + glm::vec3(0.0f, 0.8f, 0.0f)),
                                                                    glm::vec3(1.0f))};
  for (int k = 0; k < 2; ++k) {
    auto h = [&](const std::vector<ls::LocalLight>& l) {
      return k == 0 ? ls::local_highlight(ls::lobe::Ggx{0.2f}, {}, n, v, l, 1.5f)
                    : ls::local_highlight(ls::lobe::Phong{30.0f}, {}, n, v, l, 1.5f);
    };
    EXPECT_EQ(h(below), glm::vec3(0.0f));
    EXPECT_EQ(ls::local_highlight(ls::lobe::Ggx{0.2f}, {}, n, -v, at_mirror, 1.5f), glm::vec3(0.0f));  // viewer below
    EXPECT_GT(h(at_mirror).x, 4.0f * h(off).x) << "the lobe peaks at the mirror direction";
    EXPECT_GT(h(off).x, 0.0f);
  }
  // The normalized Phong lobe's closed form at the mirror direction (r . v = 1):
  // F (k + 2) / (2 pi) E (n . l), F Schlick's at v . h = n . l.
  {
    const float nl = glm::dot(n, mirror), f0 = 0.04f;  // ((1.5 - 1) / (1.5 + 1))^2
    const float F = f0 + (1.0f - f0) * std::pow(1.0f - nl, 5.0f);
    const float want = F * 32.0f / (2.0f * std::numbers::pi_v<float>) * nl;
    EXPECT_NEAR(ls::local_highlight(ls::lobe::Phong{30.0f}, {}, n, v, at_mirror, 1.5f).x, want, 1e-5f * want);
  }
  // IOR 1: no reflection at all (F0 = 0, and Schlick's term at normal incidence).
  const std::vector<ls::LocalLight> head_on{ls::LocalLight::directional(n, glm::vec3(1.0f))};
  EXPECT_LT(ls::local_highlight(ls::lobe::Ggx{0.2f}, {}, n, n, head_on, 1.0f).x, 1e-6f);
}

TEST(Relight, IsTheFormulaAtEachPixelsLookupBitForBit) {
  // relight looks its camera rays up in batches (rows generated a few at a time, a block of
  // lanes per lookup); the highlight of each pixel is still local_highlight at the point and
  // normal of that pixel's own lookup, the same bits, serial or parallel. A frame whose rows
  // are not a whole number of blocks and whose height is not a whole number of batches; the
  // same field as a SlabSet of one slab, and with its CoverageTiles, give the same bits.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  const SurfaceField surf = bake_surface(scene, 8, 64);
  const ls::PinholeCamera cam(kEye + glm::vec3(0.03f, -0.02f, 0.0f), {0, 0, 0}, {0, 1, 0}, 40.0f, 83, 61);
  ls::RenderedFrame base;
  base.width = cam.width();
  base.height = cam.height();
  base.pixels.assign(cam.pixel_count(), glm::vec3(0.25f));
  base.coverage.assign(cam.pixel_count(), 1.0f);
  const std::vector<ls::LocalLight> lights{ls::LocalLight::point({2.0f, 2.5f, 3.0f}, glm::vec3(40.0f)),
                                           ls::LocalLight::directional({-0.6f, 0.3f, 1.0f}, glm::vec3(3.0f, 2.5f, 2.0f))};
  const ls::lobe::Ggx lobe{0.15f};
  ls::RenderedFrame parallel = base, serial = base, set = base, tiled = base;
  ls::relight(parallel, cam, surf, lights, lobe, 1.5f);
  ls::relight(serial, cam, surf, lights, lobe, 1.5f, ls::Serial{});
  const ls::SlabSet<ls::Covered<ls::Surface<float>>> one_slab(std::vector<SurfaceField>{surf});  // as the tool loads files
  ls::relight(set, cam, one_slab, lights, lobe, 1.5f);
  const ls::CoverageTiles tiles(surf);  // the rays in empty tiles not looked up
  ASSERT_TRUE(tiles.enabled());
  ls::relight(tiled, cam, surf, tiles, lights, lobe, 1.5f);
  std::size_t lit = 0;
  for (std::uint32_t y = 0; y < cam.height(); ++y)
    for (std::uint32_t x = 0; x < cam.width(); ++x) {
      const std::size_t i = std::size_t{y} * cam.width() + x;
      const ls::Ray r = cam.ray(x, y);
      glm::vec3 want = base.pixels[i];
      const auto s = surf.lookup(r);
      if (s.status == ls::QueryStatus::ok && s.value.coverage > 0.0f && s.value.value.normal != glm::vec3(0.0f)) {
        // the point at the distance along the ray's line: from its crossing of the (s,t) plane
        // along the unit direction (render/surface_reflection.hpp), the decoded line's point to rounding
        const ls::Frame& f = surf.param().frame();
        const float t = (surf.param().st_plane().z - glm::dot(r.origin - f.origin, f.z)) / glm::dot(r.direction, f.z);
        const float d = s.value.value.distance;
        const glm::vec3 p = r.origin + t * r.direction + (d / std::sqrt(glm::dot(r.direction, r.direction))) * r.direction;
        const ls::Ray line = surf.param().decode(surf.param().encode(r).coord);
        ASSERT_LT(glm::distance(p, line.origin + d * line.direction), 1e-5f) << "pixel " << x << ", " << y;
        want += s.value.coverage * ls::local_highlight(lobe, p, s.value.value.normal, -glm::normalize(r.direction), lights, 1.5f);
      }
      lit += want != base.pixels[i];
      ASSERT_EQ(std::memcmp(&parallel.pixels[i], &want, sizeof want), 0) << "pixel " << x << ", " << y;
      ASSERT_EQ(std::memcmp(&serial.pixels[i], &want, sizeof want), 0) << "pixel " << x << ", " << y;
      ASSERT_EQ(std::memcmp(&set.pixels[i], &want, sizeof want), 0) << "pixel " << x << ", " << y;
      ASSERT_EQ(std::memcmp(&tiled.pixels[i], &want, sizeof want), 0) << "pixel " << x << ", " << y;
    }
  EXPECT_GT(lit, 500u);
}
