// SPDX-License-Identifier: MIT
// Illumination from light fields (the paper's section 4.1): capturing radiance light fields of
// surroundings, baking Ray4 codes in a SlabAtlas, and pass 2 as a 4D lookup, against independent
// truth: an analytic textured plane, and the direct Embree reference tracing the same near-field
// scene.
#include <gtest/gtest.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
#include <random>
#include <vector>

#include <glm/geometric.hpp>

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/capture.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/bake/surroundings.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/field/illumination.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/prefilter.hpp>
#include <lightslab/render/prefilter_illumination.hpp>
#include <lightslab/render/two_pass.hpp>

#include "near_field.hpp"

namespace ls = lightslab;

namespace {

using Refl = ls::LightField<ls::Covered<ls::Reflection<float>>, ls::TwoPlane, ls::Cpu<>>;
using Env = ls::EnvironmentMap<ls::LatLong>;
using Illum = ls::Illumination<ls::Rgb<ls::Half>, Env>;
using Ray4Field = ls::LightField<ls::Covered<ls::Ray4<ls::Half>>, ls::TwoPlane, ls::Cpu<>>;
using DirField = ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane, ls::Cpu<>>;

glm::vec3 plane_texture(const glm::vec2& uv) {
  return glm::vec3(0.5f + 0.4f * std::sin(6.2831853f * 2.0f * uv.x), 0.5f + 0.3f * std::cos(6.2831853f * 1.5f * uv.y),
                   0.4f + 0.3f * std::sin(6.2831853f * (uv.x + uv.y)));
}

}  // namespace

TEST(Capture, ARadianceFieldOfAnAnalyticPlaneConvergesWithResolution) {
  // A plane z = -3 (16 x 16: every line of the slab hits it) with a smooth texture, lit by ambient light 1 alone: its radiance along a ray
  // is the texture at the ray's hit, computed here in closed form.
  ls::Surroundings sur;
  auto tex = std::make_shared<ls::Texture>(ls::Texture::from_function(512, 512, plane_texture));
  sur.add_quad({-8.0f, -8.0f, -3.0f}, {16.0f, 0.0f, 0.0f}, {0.0f, 16.0f, 0.0f}, ls::Diffuse{tex}, "plane");
  sur.set_ambient(glm::vec3(1.0f));
  const ls::Sphere volume{{0, 0, 0}, 0.6f};
  const auto truth = [](const ls::Ray& r) {
    const float t = (-3.0f - r.origin.z) / r.direction.z;
    const glm::vec3 p = r.origin + t * r.direction;
    return plane_texture({(p.x + 8.0f) / 16.0f, (p.y + 8.0f) / 16.0f});
  };
  std::mt19937 g(17);
  std::uniform_real_distribution<float> u(-0.55f, 0.55f);
  std::vector<ls::Ray> rays;
  for (int k = 0; k < 3000; ++k) {
    const glm::vec3 a(u(g), u(g), 0.4f), b(u(g), u(g), -0.4f);
    rays.push_back({a, glm::normalize(b - a)});
  }
  double previous = 1e9;
  for (const unsigned n : {4u, 8u, 16u}) {
    const ls::TwoPlane slab(ls::PlaneRect{0.4f, {-0.6f, -0.6f}, {0.6f, 0.6f}, {n, n}},
                            ls::PlaneRect{-0.4f, {-0.6f, -0.6f}, {0.6f, 0.6f}, {2 * n, 2 * n}});
    const auto fields = ls::capture<ls::Rgb<float>>(sur, std::span(&slab, 1), volume, [](const glm::vec3&) {
      return glm::vec3(0.0f);
    });
    ASSERT_EQ(fields.size(), 1u);
    double se = 0.0, worst = 0.0;
    for (const ls::Ray& r : rays) {
      const auto l = fields[0].lookup(r);
      ASSERT_EQ(l.status, ls::QueryStatus::ok);
      const glm::vec3 d = l.value - truth(r);
      se += glm::dot(d, d) / 3.0;
      worst = std::max(worst, double(std::max({std::abs(d.x), std::abs(d.y), std::abs(d.z)})));
    }
    const double rmse = std::sqrt(se / double(rays.size()));
    std::printf("[ measure  ] capture %ux%u x %ux%u: rmse %.5f, max %.4f\n", n, n, 2 * n, 2 * n, rmse, worst);
    EXPECT_LT(rmse, 0.35 * previous) << "the error must shrink with resolution (quadrilinear: about 4x per doubling)";
    EXPECT_LT(worst, 3.5 * rmse + 1e-3);
    previous = rmse;
  }
  EXPECT_LT(previous, 0.002);
}

TEST(Capture, SamplesAreTheLinesSeenFromInsideTheFreeVolume) {
  // A wall right behind the slab's (s,t) plane: the lines start where they enter the volume,
  // so they see the plane in front, not the wall behind.
  ls::Surroundings sur;
  sur.add_quad({-4.0f, -4.0f, -3.0f}, {8.0f, 0.0f, 0.0f}, {0.0f, 8.0f, 0.0f}, ls::Diffuse{nullptr, {0.2f, 0.4f, 0.6f}});
  sur.add_quad({-4.0f, -4.0f, 0.8f}, {8.0f, 0.0f, 0.0f}, {0.0f, 8.0f, 0.0f}, ls::Diffuse{nullptr, {1.0f, 0.0f, 0.0f}});
  sur.set_ambient(glm::vec3(1.0f));
  const ls::TwoPlane slab(ls::PlaneRect{1.0f, {-0.5f, -0.5f}, {0.5f, 0.5f}, {3, 3}},
                          ls::PlaneRect{-0.4f, {-0.5f, -0.5f}, {0.5f, 0.5f}, {3, 3}});
  const auto f = ls::capture<ls::Rgb<float>>(sur, std::span(&slab, 1), ls::Sphere{{0, 0, 0}, 0.7f},
                                             [](const glm::vec3&) { return glm::vec3(9.0f); });
  for (std::uint32_t i = 0; i < f[0].size(); ++i) {
    const auto s = f[0].at({i % 3, (i / 3) % 3, (i / 9) % 3, i / 27});
    EXPECT_NEAR(float(s.r), 0.2f, 1e-6f);
    EXPECT_NEAR(float(s.b), 0.6f, 1e-6f);
  }
  EXPECT_THROW(ls::capture<ls::Rgb<float>>(sur, {}, ls::Sphere{}, [](const glm::vec3&) { return glm::vec3(0.0f); }),
               ls::Error);
  ls::CaptureOptions bad;
  bad.spp = 0;
  EXPECT_THROW(ls::capture<ls::Rgb<float>>(sur, std::span(&slab, 1), ls::Sphere{}, [](const glm::vec3&) {
    return glm::vec3(0.0f);
  }, bad), ls::Error);
}

TEST(Capture, PacketsTraceWhatOneRayAtATimeTraces) {
  // The near-field room with a point light, a directional one and an occluder (shadows of both),
  // rays from inside and outside it in every direction, batches of every size around a packet's
  // 16: Surroundings::trace of a batch against the per-ray call. Embree's packet and single-ray
  // kernels may differ in a hit's last bits; here they never do.
  ls::Surroundings sur;
  ls::test::add_near_field_room(sur, 1.0f);
  sur.add_quad({-0.4f, 1.4f, -0.4f}, {0.8f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.8f}, ls::Diffuse{nullptr, {0.7f, 0.7f, 0.7f}},
               "occluder");
  sur.add_light(ls::Light::point({0.3f, 1.7f, 0.5f}, glm::vec3(2.0f)));
  sur.commit();
  std::mt19937 g(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<ls::Ray> rays;
  for (int k = 0; k < 4000; ++k) rays.push_back({glm::vec3(2.5f * u(g), 1.0f + 1.5f * u(g), 1.0f + 2.0f * u(g)),
                                                 glm::vec3(u(g), u(g), u(g))});
  rays[7].direction = glm::vec3(0.0f);  // sees nothing, beside rays that see something
  rays[21].origin.x = std::numeric_limits<float>::quiet_NaN();
  std::size_t differ = 0, compared = 0, hits = 0, shadowed = 0;
  for (const bool shadows : {true, false}) {
    sur.set_shadows(shadows);
    for (const std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{15}, std::size_t{16}, std::size_t{17},
                                rays.size()}) {
      const std::span<const ls::Ray> batch(rays.data(), n);
      std::vector<ls::SurroundingsHit> out(n, ls::SurroundingsHit{true, -1.0f, glm::vec3(-1.0f)});
      sur.trace(batch, out);
      for (std::size_t i = 0; i < n; ++i) {
        const ls::SurroundingsHit one = sur.trace(rays[i]);
        ASSERT_EQ(one.hit, out[i].hit) << "ray " << i << " of " << n;
        ++compared;
        if (std::memcmp(&one.distance, &out[i].distance, sizeof(float)) ||
            std::memcmp(&one.radiance, &out[i].radiance, sizeof(glm::vec3))) {
          ++differ;
          EXPECT_NEAR(one.distance, out[i].distance, 1e-5f * one.distance) << "ray " << i;
        }
      }
    }
  }
  for (const ls::Ray& r : rays) {  // the rays that shadows darken (both lights cast some)
    sur.set_shadows(true);
    const ls::SurroundingsHit a = sur.trace(r);
    sur.set_shadows(false);
    hits += a.hit;
    shadowed += a.hit && a.radiance != sur.trace(r).radiance;
  }
  EXPECT_FALSE(sur.trace(rays[7]).hit);
  EXPECT_FALSE(sur.trace(rays[21]).hit);
  std::printf("[ measure  ] Surroundings::trace in packets of 16, with shadows and without: %zu of %zu results differ "
              "from the per-ray call's bits (%zu of %zu rays hit, %zu of them in a shadow)\n",
              differ, compared, hits, rays.size(), shadowed);
  EXPECT_EQ(differ, 0u);
  EXPECT_GT(hits, rays.size() / 5);
  EXPECT_GT(shadowed, hits / 20);
}

TEST(Capture, ARowOfLinesInPacketsIsEachLineTracedOnItsOwn) {
  // capture traces each row of u's lines (every offset) as one batch: its samples are what each
  // sample's lines traced one at a time give (the definition: their mean, in the offsets' order),
  // on one thread or many.
  ls::Surroundings sur;
  ls::test::add_near_field_room(sur, 1.0f);
  const auto box = ls::fit_box_slabs(ls::test::near_field_volume, {5, 5}, {7, 7});
  const std::vector<ls::TwoPlane> slabs(box.begin(), box.begin() + 3);
  for (const unsigned spp : {1u, 3u}) {
    const auto par = ls::capture<ls::Rgb<float>>(sur, slabs, ls::test::near_field_volume, ls::test::Sky{},
                                                 ls::CaptureOptions{ls::Parallel{0, 1}, spp});
    const auto ser = ls::capture<ls::Rgb<float>>(sur, slabs, ls::test::near_field_volume, ls::test::Sky{},
                                                 ls::CaptureOptions{ls::Parallel{1}, spp});
    // the offsets, as capture's file comment defines them (the R4 sequence)
    std::vector<glm::vec4> offsets(spp, glm::vec4(0.0f));
    if (spp > 1) {
      const double gr = 1.1673039782614187;
      const glm::dvec4 a(1.0 / gr, 1.0 / (gr * gr), 1.0 / (gr * gr * gr), 1.0 / (gr * gr * gr * gr));
      for (unsigned k = 0; k < spp; ++k) offsets[k] = glm::vec4(glm::fract(glm::dvec4(0.5) + a * double(k + 1))) - 0.5f;
    }
    std::size_t differ = 0, n = 0;
    for (std::size_t k = 0; k < slabs.size(); ++k) {
      ASSERT_EQ(0, std::memcmp(par[k].storage().data(), ser[k].storage().data(), par[k].size_bytes()))
          << "slab " << k << ": one thread and many differ";
      const auto e = par[k].extents();
      for (std::uint32_t i = 0; i < par[k].size(); ++i) {
        const ls::Extents<4> idx{i % e[0], i / e[0] % e[1], i / (e[0] * e[1]) % e[2], i / (e[0] * e[1] * e[2])};
        const glm::vec4 gi{float(idx[0]), float(idx[1]), float(idx[2]), float(idx[3])};
        glm::vec3 L(0.0f);
        for (const glm::vec4& o : offsets) {
          const glm::vec4 c = glm::clamp(slabs[k].from_grid(gi + o), glm::vec4(0.0f), glm::vec4(1.0f));
          const ls::Ray line = ls::detail::entry_into(slabs[k].decode(c), ls::test::near_field_volume);
          const ls::SurroundingsHit h = sur.trace(line);
          L += h.hit ? h.radiance : ls::test::Sky{}(line.direction);
        }
        L /= float(offsets.size());
        const auto s = par[k].at(idx);
        const glm::vec3 got(s.r, s.g, s.b);
        ++n;
        if (std::memcmp(&got, &L, sizeof L)) {
          ++differ;
          EXPECT_LT(glm::length(got - L), 1e-3f) << "slab " << k << " sample " << i;
        }
      }
    }
    std::printf("[ measure  ] capture, %u line(s) per sample, rows in packets: %zu of %zu samples differ from the "
                "lines traced one at a time\n", spp, differ, n);
    EXPECT_EQ(differ, 0u);
  }
}

namespace {

struct NearFieldResult {
  double psnr_light_field = 0.0, psnr_environment = 0.0, psnr_between = 0.0;
  double psnr_codes = 0.0;  ///< the light field with blend::Codes (interpolated across slab seams)
  std::size_t blended = 0;   ///< pixels blended in ray space (blend::Detect)
  std::size_t pixels = 0, fallback = 0;
};

double masked_psnr(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b, const std::vector<char>& mask) {
  double se = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!mask[i]) continue;
    const glm::vec3 d = a[i] - b[i];
    se += glm::dot(d, d) / 3.0;
    ++n;
  }
  return 10.0 * std::log10(1.0 / std::max(se / double(std::max<std::size_t>(n, 1)), 1e-20));
}

/// The glass sphere in the near-field room at `scale`: the room, the object, the camera and view
/// slab, the map seen from the centre and the light field of the box slabs around the volume.
struct NearFieldScene {
  ls::Surroundings sur;
  ls::Scene scene;
  ls::PinholeCamera cam{ls::test::near_field_eye, {0, 0, 0}, {0, 1, 0}, 26.0f, 72, 72};
  ls::TwoPlane view = ls::test::near_field_view(6, 64);
  std::optional<Env> env;
  std::optional<Illum> illum;
  NearFieldScene(float scale, unsigned st, unsigned uv) {
    ls::test::add_near_field_room(sur, scale);
    ls::test::add_near_field_object(scene);
    const auto box = ls::fit_box_slabs(ls::test::near_field_volume, {st, st}, {uv, uv});
    const std::vector<ls::TwoPlane> slabs(box.begin(), box.end());
    env.emplace(ls::capture_environment(sur, glm::vec3(0.0f), ls::LatLong(128, 64), ls::test::Sky{}));
    illum.emplace(ls::capture<ls::Rgb<ls::Half>>(sur, slabs, ls::test::near_field_volume, ls::test::Sky{}), *env);
  }
};

/// The glass sphere in the near-field room at `scale`, three ways: Ray4 codes into an
/// illumination light field, direction codes into an environment map captured at the sphere's
/// centre, and the direct reference; PSNR over the pixels all three see as object.
NearFieldResult near_field(float scale, unsigned st = 16, unsigned uv = 24) {
  NearFieldScene nf(scale, st, uv);
  auto& [sur, scene, cam, view, env_, illum_] = nf;
  const Env& env = *env_;
  const Illum& illum = *illum_;
  const ls::Tracer tracer(scene);

  auto ray4 = ls::bake(tracer, view, ls::BakeOptions{}, ls::AtlasRay4Code<ls::Half>{illum.atlas()});
  auto dirs = ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, view);
  const Ray4Field& r4 = ray4.slabs[0];
  const DirField& d3 = dirs.slabs[0];

  ls::TwoPassRenderer<Ray4Field, Refl, Illum> lf(r4, nullptr, illum);
  ls::TwoPassRenderer<DirField, Refl, Env> em(d3, nullptr, env);
  const auto a = lf.render(cam);
  ls::TwoPassRenderer<Ray4Field, Refl, Illum, ls::blend::Codes> lf_codes(r4, nullptr, illum);
  const auto c = lf_codes.render(cam);
  const auto b = em.render(cam);
  const auto ref = ls::render_reference(scene, cam, ls::SurroundingsRadiance{&sur, ls::test::Sky{}});

  NearFieldResult r;
  std::vector<char> mask(cam.pixel_count(), 0);
  for (std::size_t i = 0; i < mask.size(); ++i) {
    mask[i] = ref.coverage[i] >= 1.0f && a.coverage[i] >= 1.0f && b.coverage[i] >= 1.0f;
    r.pixels += mask[i];
  }
  for (std::uint32_t i = 0; i < r4.size(); ++i) {
    const auto s = ls::sample_traits<ls::Covered<ls::Ray4<ls::Half>>>::decode(ls::sample_traits<ls::Covered<ls::Ray4<ls::Half>>>::load(
        r4.storage().data()[i]));
    if (s.coverage > 0.0f && illum.atlas().band_of(s.value) == illum.atlas().fallback_band()) ++r.fallback;
  }
  r.psnr_light_field = masked_psnr(a.pixels, ref.pixels, mask);
  r.psnr_environment = masked_psnr(b.pixels, ref.pixels, mask);
  r.psnr_between = masked_psnr(a.pixels, b.pixels, mask);
  r.psnr_codes = masked_psnr(c.pixels, ref.pixels, mask);
  r.blended = a.direction_blended;
  std::printf("[ measure  ] surroundings at %gx: light field %.2f dB, environment map %.2f dB, between them %.2f dB "
              "(%zu object pixels; %zu samples fell back to the map); codes interpolated across slab seams %.2f dB (%zu pixels "
              "blended as rays)\n",
              scale, r.psnr_light_field, r.psnr_environment, r.psnr_between, r.pixels, r.fallback, r.psnr_codes, r.blended);
  return r;
}

}  // namespace

TEST(NearField, AtlasRay4CodesMadeInBlocksAreThePerSampleCodesBitForBit) {
  // AtlasRay4Code::make_block (the bakers use it: the hits' rays encoded in lanes) against the
  // same maker one sample at a time (a maker without make_block), on a view slab whose lines hit
  // and miss the sphere (blocks of hits with misses between them, short last blocks), whole and
  // in a part of the bake.
  NearFieldScene nf(1.0f, 4, 6);
  const ls::Tracer tracer(nf.scene);
  const ls::AtlasRay4Code<ls::Half> blocks{nf.illum->atlas()};
  struct OneAtATime {
    ls::AtlasRay4Code<ls::Half> m;
    ls::Covered<ls::Ray4<ls::Half>> operator()(const ls::TraceResult& r, const ls::Ray& l) const noexcept { return m(r, l); }
  };
  static_assert(ls::BlockCodeMaker<ls::AtlasRay4Code<ls::Half>> && !ls::BlockCodeMaker<OneAtATime>);
  for (const ls::BakePart part : {ls::BakePart{0, 1}, ls::BakePart{1, 3}}) {
    ls::BakeOptions bo;
    bo.part = part;
    const auto a = ls::bake(tracer, std::span<const ls::TwoPlane>(&nf.view, 1), bo, blocks);
    const auto b = ls::bake(tracer, std::span<const ls::TwoPlane>(&nf.view, 1), bo, OneAtATime{blocks});
    const auto& fa = a.slabs[0];
    const auto& fb = b.slabs[0];
    ASSERT_EQ(fa.size(), fb.size());
    ASSERT_EQ(std::memcmp(fa.storage().data(), fb.storage().data(), fa.size_bytes()), 0) << part.index;
    std::size_t hits = 0;
    std::uint64_t bands = 0;
    for (std::uint32_t i = 0; i < fa.size(); ++i) {
      const auto c = ls::sample_traits<ls::Covered<ls::Ray4<ls::Half>>>::decode(
          ls::sample_traits<ls::Covered<ls::Ray4<ls::Half>>>::load(fa.storage().data()[i]));
      if (!(c.coverage > 0.0f)) continue;
      ++hits;
      bands |= std::uint64_t{1} << nf.illum->atlas().band_of(c.value);
    }
    EXPECT_GT(hits, fa.size() / 20);
    EXPECT_LT(hits, fa.size() * 9 / 10);  // and misses (measured: 74% of the whole bake hit)
    if (part.count == 1) {
      EXPECT_GE(std::popcount(bands), 4);  // rays through most slabs of the box
    }
  }
}

TEST(NearField, LightFieldIlluminationIsCloserToTheReferenceThanAnEnvironmentMap) {
  const NearFieldResult r = near_field(1.0f);
  ASSERT_GT(r.pixels, 1000u);
  EXPECT_GT(r.psnr_light_field, r.psnr_environment + 10.0);  // measured 31.0 against 16.2 dB
  EXPECT_GT(r.psnr_light_field, 28.0);
  // Codes interpolated across the seams between slabs read between them; blend::Detect blends
  // those pixels' taps as rays (measured 31.0 against 21.9 dB).
  EXPECT_GT(r.blended, 50u);
  EXPECT_GT(r.psnr_light_field, r.psnr_codes + 5.0);
  EXPECT_EQ(r.fallback, 0u) << "every ray leaving the sphere starts inside the box slabs' bound";
}

TEST(NearField, FarAwaySurroundingsGiveBothTheSameAnswer) {
  // 100 times farther: the map seen from the centre is now right, and the light field differs
  // from the map by what it differs from the reference: its own (angular) sampling error.
  const NearFieldResult r = near_field(100.0f);
  ASSERT_GT(r.pixels, 1000u);
  EXPECT_GT(r.psnr_environment, 35.0);
  EXPECT_NEAR(r.psnr_between, r.psnr_light_field, 1.0);
  EXPECT_GT(r.psnr_between, 22.0);  // at 1x the two differ by parallax: 16.7 dB
}

namespace {

using SurfField = ls::LightField<ls::Covered<ls::Surface<ls::Half>>, ls::TwoPlane, ls::Cpu<>>;
using ReflField = ls::LightField<ls::Covered<ls::Reflection<ls::Half>>, ls::TwoPlane, ls::Cpu<>>;

struct ReflectionResult {
  double lf_fresnel = 0.0, env_fresnel = 0.0, lf_mirror = 0.0, env_mirror = 0.0, lf_refract = 0.0;
  double env_by_surface = 0.0;  ///< the map's Fresnel frame, a SurfaceReflection's against a Reflection field's
  bool ior_one_is_refraction = false;  ///< IOR 1's Fresnel frame is the refraction frame, bit for bit
  bool finite = false;                 ///< every pixel of the Fresnel and mirror frames (silhouettes too) is finite
  std::size_t silhouette = 0;          ///< pixels of fractional coverage in the Fresnel frame
  std::size_t pixels = 0;
};

/// The glass sphere in the near-field room with its first-surface reflection: through a
/// SurfaceReflection along rays in the illumination light field, and by direction in the map
/// seen from the centre (a Reflection field), for the Fresnel and mirror models, against the
/// direct reference of each model; PSNR over the pixels all see as object.
ReflectionResult near_field_reflections(float scale) {
  NearFieldScene nf(scale, 16, 24);
  auto& [sur, scene, cam, view, env_, illum_] = nf;
  const Env& env = *env_;
  const Illum& illum = *illum_;
  const ls::Tracer tracer(scene);
  const ls::Tracer first_surface(scene, {.max_interactions = 1});

  const auto ray4 = ls::bake(tracer, view, ls::BakeOptions{}, ls::AtlasRay4Code<ls::Half>{illum.atlas()});
  const auto dirs = ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, view);
  const auto surf = ls::bake<ls::Covered<ls::Surface<ls::Half>>>(first_surface, view);
  const auto refl = ls::bake<ls::Covered<ls::Reflection<ls::Half>>>(tracer, view);
  const ls::SurfaceReflection<SurfField> by_surface(surf.slabs[0], 1.5f), ior_one(surf.slabs[0], 1.0f);

  ls::TwoPassRenderer<Ray4Field, ls::SurfaceReflection<SurfField>, Illum> lf(ray4.slabs[0], &by_surface, illum);
  ls::TwoPassRenderer<Ray4Field, ls::SurfaceReflection<SurfField>, Illum> lf_one(ray4.slabs[0], &ior_one, illum);
  ls::TwoPassRenderer<DirField, ReflField, Env> em(dirs.slabs[0], &refl.slabs[0], env);
  ls::TwoPassRenderer<DirField, ls::SurfaceReflection<SurfField>, Env> em_surface(dirs.slabs[0], &by_surface, env);
  const ls::RenderedFrame lf_f = lf.render(cam, ls::shading::Fresnel{});
  const ls::RenderedFrame lf_m = lf.render(cam, ls::shading::Mirror{});
  const ls::RenderedFrame lf_r = lf.render(cam, ls::shading::Refract{});
  const ls::RenderedFrame lf_one_f = lf_one.render(cam, ls::shading::Fresnel{});
  const ls::RenderedFrame em_f = em.render(cam, ls::shading::Fresnel{});
  const ls::RenderedFrame em_m = em.render(cam, ls::shading::Mirror{});
  const ls::RenderedFrame em_sf = em_surface.render(cam, ls::shading::Fresnel{});
  const ls::SurroundingsRadiance radiance{&sur, ls::test::Sky{}};
  const auto ref_f = ls::render_reference(scene, cam, radiance, ls::shading::Fresnel{});
  const auto ref_m = ls::render_reference(scene, cam, radiance, ls::shading::Mirror{});
  const auto ref_r = ls::render_reference(scene, cam, radiance, ls::shading::Refract{});

  ReflectionResult r;
  std::vector<char> mask(cam.pixel_count(), 0);
  for (std::size_t i = 0; i < mask.size(); ++i) {
    mask[i] = ref_f.coverage[i] >= 1.0f && lf_f.coverage[i] >= 1.0f && em_f.coverage[i] >= 1.0f;
    r.pixels += mask[i];
  }
  r.lf_fresnel = masked_psnr(lf_f.pixels, ref_f.pixels, mask);
  r.env_fresnel = masked_psnr(em_f.pixels, ref_f.pixels, mask);
  r.lf_mirror = masked_psnr(lf_m.pixels, ref_m.pixels, mask);
  r.env_mirror = masked_psnr(em_m.pixels, ref_m.pixels, mask);
  r.lf_refract = masked_psnr(lf_r.pixels, ref_r.pixels, mask);
  r.env_by_surface = masked_psnr(em_sf.pixels, em_f.pixels, mask);
  r.ior_one_is_refraction = lf_one_f.pixels == lf_r.pixels;
  r.finite = true;  // grazing taps at the silhouette: interpolated normals facing away give F = 1, not NaN
  for (const auto* f : {&lf_f, &lf_m})
    for (const glm::vec3& p : f->pixels) r.finite = r.finite && std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
  for (float c : lf_f.coverage) r.silhouette += c > 0.0f && c < 1.0f;
  std::printf("[ measure  ] surroundings at %gx, %zu object pixels: Fresnel light field %.2f dB, map %.2f dB; mirror "
              "light field %.2f dB, map %.2f dB; refraction alone %.2f dB; the map's Fresnel frame by surface against by "
              "Reflection field %.2f dB\n",
              scale, r.pixels, r.lf_fresnel, r.env_fresnel, r.lf_mirror, r.env_mirror, r.lf_refract, r.env_by_surface);
  return r;
}

}  // namespace

TEST(NearField, ReflectionsAlongRaysInTheLightFieldAreCloserToTheReferenceThanByDirectionInAMap) {
  const ReflectionResult r = near_field_reflections(1.0f);
  ASSERT_GT(r.pixels, 1000u);
  // measured: Fresnel 31.6 against 16.9 dB, the refraction alone 31.0 dB (the reflection adds no
  // error of its own); mirror 21.7 against 15.9 dB (the light field's resolution limits it: 18.8,
  // 21.7, 23.8 and 25.4 dB at 8, 16, 24 and 32 (s,t) samples, 1.5 times as many (u,v); a finer
  // surface field changes nothing)
  EXPECT_GT(r.lf_fresnel, r.env_fresnel + 10.0);
  EXPECT_GT(r.lf_fresnel, 29.0);
  EXPECT_GT(r.lf_fresnel, r.lf_refract - 1.0);
  EXPECT_GT(r.lf_mirror, r.env_mirror + 4.0);
  EXPECT_GT(r.lf_mirror, 20.0);
  // by direction in a map, the reflection computed from the surface field is the Reflection
  // field's (measured 59.1 dB between the two frames)
  EXPECT_GT(r.env_by_surface, 50.0);
  EXPECT_TRUE(r.ior_one_is_refraction) << "IOR 1 reflects nothing: F = 0 exactly";
  EXPECT_TRUE(r.finite);
  EXPECT_GT(r.silhouette, 50u);
}

TEST(NearField, ASurfaceReflectionRefusesAnIndexOfRefractionThatIsNotFiniteAndPositive) {
  const ls::LightField<ls::Covered<ls::Surface<ls::Half>>, ls::TwoPlane> surface(ls::test::near_field_view(2, 4));
  using R = ls::SurfaceReflection<std::decay_t<decltype(surface)>>;
  for (const float bad : {0.0f, -1.5f, std::nanf(""), INFINITY}) {
    EXPECT_THROW(R(surface, bad), ls::Error) << bad;
    EXPECT_THROW(R(surface, glm::vec3(1.5f, 1.5f, bad)), ls::Error) << bad;  // one channel's
  }
  try {
    R(surface, glm::vec3(1.5f, -1.0f, 1.5f));
    ADD_FAILURE() << "a negative green IOR was taken";
  } catch (const ls::Error& e) {
    EXPECT_NE(std::string(e.what()).find("of channel G"), std::string::npos) << e.what();
  }
  EXPECT_EQ(R(surface, 1.33f).ior(), glm::vec3(1.33f));
  EXPECT_FALSE(R(surface, 1.33f).dispersive());
  EXPECT_TRUE(R(surface, glm::vec3(1.33f, 1.33f, 1.34f)).dispersive());
}


TEST(GlossyIllumination, EachSampleIsTheLobesIntegralOfTheSourceAlongRaysFromItsPivot) {
  // The definition of the prefilter (render/prefilter_illumination.hpp): a slab sample's value is
  // the GGX lobe's integral about its line's direction of the source illumination along rays
  // from the pivot (the line's point closest to the free volume's centre). GlossyRadiance
  // computes that integral by quadrature, a different estimator from the prefilter's importance
  // sampling; and a pivot elsewhere on the line (its (s,t) point) gives other values.
  const ls::Sphere volume{{0.1f, 0.0f, 0.0f}, 1.0f};
  const auto box = ls::fit_box_slabs(volume, {6, 6}, {12, 12});
  std::vector<Illum::slab_field> slabs;
  // a field that depends on the line's position as well as its direction (near surroundings)
  auto radiance = [](const ls::Ray& r) {
    const glm::vec3 d = glm::normalize(r.direction);
    return glm::vec3(0.6f + 0.4f * d.x * d.y + 0.1f * r.origin.y, 0.5f + 0.45f * std::sin(4.0f * d.z),
                     0.4f + 0.3f * d.y + 0.05f * r.origin.x);
  };
  for (const ls::TwoPlane& p : box) {
    auto& f = slabs.emplace_back(p);
    f.fill([&](const ls::Ray& r) {
      // the line's point closest to the volume's centre: a value of the line, not of its (s,t) point
      const glm::vec3 c = r.origin + glm::dot(volume.center - r.origin, r.direction) * r.direction;
      return radiance(ls::Ray{c, r.direction});
    });
  }
  Env map(ls::LatLong(64, 32));
  map.fill([&](const glm::vec3& d) { return radiance(ls::Ray{volume.center, d}); });
  Illum illum(std::move(slabs), map);
  illum.set_free_volume(volume);
  ls::PrefilterOptions opt;
  opt.samples = 32;
  const float roughness = 0.5f;
  const Illum glossy = ls::prefilter_ggx(illum, roughness, opt);
  ASSERT_TRUE(glossy.free_volume());
  EXPECT_EQ(glossy.free_volume()->radius, 1.0f);
  const ls::GlossyRadiance lobe{[&](const ls::Ray& r) { return illum.lookup(r).value; }, roughness};
  std::mt19937 g(5);
  double se = 0.0, se_st = 0.0, spread = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < glossy.slabs().size(); ++k) {
    const auto& f = glossy[k];
    const auto e = f.extents();
    for (int j = 0; j < 40; ++j) {
      const ls::Extents<4> idx{static_cast<std::uint32_t>(g() % e[0]), static_cast<std::uint32_t>(g() % e[1]),
                               static_cast<std::uint32_t>(g() % e[2]), static_cast<std::uint32_t>(g() % e[3])};
      const ls::Ray line = f.sample_query(idx);
      const glm::vec3 pivot = line.origin + glm::dot(volume.center - line.origin, line.direction) * line.direction;
      if (glm::distance(pivot, volume.center) > volume.radius) continue;  // kept as they were: never read
      const glm::vec3 got = ls::sample_traits<ls::Rgb<ls::Half>>::decode(ls::sample_traits<ls::Rgb<ls::Half>>::load(f.at(idx)));
      const glm::vec3 want = lobe(ls::Ray{pivot, line.direction}), at_st = lobe(line);
      const glm::vec3 d = got - want, d_st = got - at_st, sharp = got - illum.lookup(ls::Ray{pivot, line.direction}).value;
      se += glm::dot(d, d) / 3.0;
      se_st += glm::dot(d_st, d_st) / 3.0;
      spread += glm::dot(sharp, sharp) / 3.0;
      ++n;
    }
  }
  ASSERT_GT(n, 100);
  const double rmse = std::sqrt(se / n), rmse_st = std::sqrt(se_st / n), blur = std::sqrt(spread / n);
  std::printf("[ measure  ] GGX %.1f, %u samples, %d slab samples: RMSE %.4f against the lobe's quadrature from the pivot, "
              "%.4f from the (s,t) point; the prefilter moved the samples by %.4f (RMS)\n",
              roughness, opt.samples, n, rmse, rmse_st, blur);
  // measured (32 samples): 0.0031 from the pivot, 0.0520 from the (s,t) point; moved by 0.0575
  // (64 samples: 0.0015)
  EXPECT_LT(rmse, 0.01);
  EXPECT_LT(rmse, 0.5 * rmse_st);
  EXPECT_GT(blur, 5.0 * rmse);
}

TEST(GlossyIllumination, ConstantsStayConstantRoughnessZeroIsACopyAndBadInputIsRefused) {
  const ls::Sphere volume{{0, 0, 0}, 1.0f};
  const auto box = ls::fit_box_slabs(volume, {4, 4}, {6, 6});
  std::vector<Illum::slab_field> slabs;
  for (const ls::TwoPlane& p : box) {
    auto& f = slabs.emplace_back(p);
    f.fill([](const ls::Ray& r) { return glm::vec3(0.5f, 0.25f, 2.0f) + 0.0f * r.direction; });
  }
  Env map(ls::LatLong(32, 16));
  map.fill([](const glm::vec3&) { return glm::vec3(0.5f, 0.25f, 2.0f); });
  Illum illum(std::move(slabs), map);
  illum.set_free_volume(volume);
  ls::PrefilterOptions opt;
  opt.samples = 16;
  const Illum glossy = ls::prefilter_ggx(illum, 0.7f, opt);
  // every stored sample of every slab, decoded, in the order of its grid indices
  auto samples = [](const Illum& il) {
    std::vector<glm::vec3> out;
    for (const auto& f : il.slabs()) {
      const auto e = f.extents();
      for (std::uint32_t t = 0; t < e[3]; ++t)
        for (std::uint32_t s = 0; s < e[2]; ++s)
          for (std::uint32_t v = 0; v < e[1]; ++v)
            for (std::uint32_t u = 0; u < e[0]; ++u)
              out.push_back(ls::sample_traits<ls::Rgb<ls::Half>>::decode(ls::sample_traits<ls::Rgb<ls::Half>>::load(f.at({u, v, s, t}))));
    }
    return out;
  };
  const std::vector<glm::vec3> prefiltered = samples(glossy);
  ASSERT_FALSE(prefiltered.empty());
  for (std::size_t i = 0; i < prefiltered.size(); ++i) ASSERT_EQ(prefiltered[i], glm::vec3(0.5f, 0.25f, 2.0f)) << i;
  EXPECT_EQ(ls::sample_traits<ls::Rgb<ls::Half>>::decode(ls::sample_traits<ls::Rgb<ls::Half>>::load(glossy.fallback()->at({3, 5}))), glm::vec3(0.5f, 0.25f, 2.0f));
  EXPECT_EQ(samples(ls::prefilter_ggx(illum, 0.0f, opt)), samples(illum));
  for (const float bad : {-0.1f, 1.5f, std::nanf("")}) EXPECT_THROW(ls::prefilter_ggx(illum, bad, opt), ls::Error) << bad;
  opt.samples = 0;
  EXPECT_THROW(ls::prefilter_ggx(illum, 0.5f, opt), ls::Error);
}

TEST(GlossyIllumination, ALobeSizedFallbackChangesTheFallbackOnly) {
  // prefilter_ggx with a fallback parameterization: the slabs are the same bits as with the
  // source's (their lobe rays read the source's own fallback), the fallback is the map's
  // prefilter_ggx into it, and the coarse glossy map glossy_param sizes is as close as the full
  // size one to a less noisy prefilter at lookups (bilinear between texels a quarter of the
  // lobe's width apart; measured relative RMS 0.0346 and 0.0352 at 16 samples against 128).
  const ls::Sphere volume{{0, 0, 0}, 1.0f};
  const auto box = ls::fit_box_slabs(volume, {4, 4}, {6, 6});
  std::vector<Illum::slab_field> slabs;
  for (const ls::TwoPlane& p : box) {
    auto& f = slabs.emplace_back(p);
    f.fill([](const ls::Ray& r) {
      return glm::vec3(0.5f + 0.4f * r.direction.x, 0.6f + 0.3f * std::sin(2.0f * r.origin.y), 1.0f + r.direction.z);
    });
  }
  Env map(ls::LatLong(128, 64));
  map.fill([](const glm::vec3& d) {
    return glm::vec3(0.3f + 0.2f * d.x, 0.5f + 0.5f * std::max(0.0f, d.y) * d.y, 1.0f + 0.5f * std::sin(3.0f * d.z));
  });
  Illum illum(std::move(slabs), map);
  illum.set_free_volume(volume);
  ls::PrefilterOptions opt;
  opt.samples = 16;
  auto slab_values = [](const Illum& il) {
    std::vector<glm::vec3> out;
    for (const auto& f : il.slabs())
      for (std::size_t i = 0; i < f.size(); ++i) {
        const auto e = f.extents();
        const ls::Extents<4> idx{static_cast<std::uint32_t>(i % e[0]), static_cast<std::uint32_t>(i / e[0] % e[1]),
                                 static_cast<std::uint32_t>(i / (e[0] * e[1]) % e[2]),
                                 static_cast<std::uint32_t>(i / (e[0] * e[1] * e[2]))};
        out.push_back(ls::sample_traits<ls::Rgb<ls::Half>>::decode(ls::sample_traits<ls::Rgb<ls::Half>>::load(f.at(idx))));
      }
    return out;
  };
  auto map_values = [](const Env& m) {
    std::vector<glm::vec3> out;
    const auto e = m.extents();
    for (std::uint32_t y = 0; y < e[1]; ++y)
      for (std::uint32_t x = 0; x < e[0]; ++x)
        out.push_back(ls::sample_traits<ls::Rgb<ls::Half>>::decode(ls::sample_traits<ls::Rgb<ls::Half>>::load(m.at({x, y}))));
    return out;
  };
  for (const float r : {0.0f, 0.7f}) {
    SCOPED_TRACE(r);
    const ls::LatLong small = ls::glossy_param(map.param(), r);
    EXPECT_EQ(small.width(), r == 0.0f ? 128u : 52u);  // 4 pi / 0.49 -> 26 texels over pi
    const Illum full = ls::prefilter_ggx(illum, r, opt);
    const Illum coarse = ls::prefilter_ggx(illum, r, small, opt);
    EXPECT_EQ(slab_values(coarse), slab_values(full));
    ASSERT_TRUE(coarse.fallback().has_value());
    EXPECT_EQ(coarse.fallback()->extents(), small.extents());
    EXPECT_EQ(map_values(*coarse.fallback()), map_values(ls::prefilter_ggx(map, small, r, opt)));
    ASSERT_TRUE(coarse.free_volume().has_value());
    EXPECT_EQ(coarse.free_volume()->radius, 1.0f);
    if (r == 0.0f) continue;
    // Both against the full size map at 128 samples (8 times less noise variance), at lookups in random
    // directions: the coarse map's error is its noise and its bilinear reconstruction.
    ls::PrefilterOptions fine = opt;
    fine.samples = 128;
    const Env truth = ls::prefilter_ggx(map, map.param(), r, fine);
    std::mt19937 g(4);
    std::normal_distribution<float> n01;
    double err_full = 0.0, err_coarse = 0.0, worst_coarse = 0.0;
    const int count = 4000;
    for (int k = 0; k < count; ++k) {
      const glm::vec3 d = glm::normalize(glm::vec3(n01(g), n01(g), n01(g)));
      const glm::vec3 t = truth.lookup(d, ls::Linear{}).value;
      const glm::vec3 a = full.fallback()->lookup(d, ls::Linear{}).value, b = coarse.fallback()->lookup(d, ls::Linear{}).value;
      for (int c = 0; c < 3; ++c) {
        const double ea = (double(a[c]) - t[c]) / t[c], eb = (double(b[c]) - t[c]) / t[c];
        err_full += ea * ea;
        err_coarse += eb * eb;
        worst_coarse = std::max(worst_coarse, std::abs(eb));
      }
    }
    err_full = std::sqrt(err_full / (3.0 * count));
    err_coarse = std::sqrt(err_coarse / (3.0 * count));
    std::printf("[ measure  ] GGX %.1f fallback at 16 samples against 128, relative RMS at lookups: 128 x 64 %.4f, "
                "52 x 26 %.4f (worst %.4f)\n", double(r), err_full, err_coarse, worst_coarse);
    EXPECT_LT(err_coarse, 1.5 * err_full);
  }
}

TEST(NearField, GlossyReflectionsAlongRaysReadAPrefilteredLightField) {
  // The glass sphere in the near-field room as a glossy mirror (GGX roughness 0.5): its
  // reflected rays (SurfaceReflection) read the illumination light field prefiltered with the
  // lobe, against the same renderer reading the unfiltered field, and against the reflection
  // by direction in the map seen from the centre, prefiltered alike. The reference reflects at
  // the traced first hit and integrates the lobe there (GlossyRadiance over the room).
  NearFieldScene nf(1.0f, 12, 16);
  nf.illum->set_free_volume(ls::test::near_field_volume);
  auto& [sur, scene, cam, view, env_, illum_] = nf;
  const Env& env = *env_;
  const Illum& illum = *illum_;
  const ls::Tracer tracer(scene);
  const ls::Tracer first_surface(scene, {.max_interactions = 1});
  const float roughness = 0.5f;
  ls::PrefilterOptions opt;
  opt.samples = 16;  // CI's sanitizer builds run this test too
  const auto t0 = std::chrono::steady_clock::now();
  const Illum glossy = ls::prefilter_ggx(illum, roughness, opt);
  const double prefilter_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Env glossy_map = ls::prefilter_ggx(env, env.param(), roughness);

  const auto ray4 = ls::bake(tracer, view, ls::BakeOptions{}, ls::AtlasRay4Code<ls::Half>{illum.atlas()});
  const auto dirs = ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, view);
  const auto surf = ls::bake<ls::Covered<ls::Surface<ls::Half>>>(first_surface, view);
  const auto refl = ls::bake<ls::Covered<ls::Reflection<ls::Half>>>(tracer, view);
  const ls::SurfaceReflection<SurfField> by_surface(surf.slabs[0], 1.5f);
  ls::TwoPassRenderer<Ray4Field, ls::SurfaceReflection<SurfField>, Illum> lf(ray4.slabs[0], &by_surface, illum);
  const ls::RenderedFrame sharp = lf.render(cam, ls::shading::Mirror{});
  lf.set_reflection_environment(&glossy);
  const ls::RenderedFrame lf_m = lf.render(cam, ls::shading::Mirror{});
  const ls::RenderedFrame lf_f = lf.render(cam, ls::shading::Fresnel{});
  ls::TwoPassRenderer<DirField, ReflField, Env> em(dirs.slabs[0], &refl.slabs[0], env);
  em.set_reflection_environment(&glossy_map);
  const ls::RenderedFrame em_m = em.render(cam, ls::shading::Mirror{});
  const ls::RenderedFrame em_f = em.render(cam, ls::shading::Fresnel{});
  const ls::SurroundingsRadiance radiance{&sur, ls::test::Sky{}};
  const ls::GlossyRadiance lobe{radiance, roughness, 24u, 16u};
  const auto ref_m = ls::render_reference(scene, cam, radiance, lobe, ls::shading::Mirror{});
  const auto ref_f = ls::render_reference(scene, cam, radiance, lobe, ls::shading::Fresnel{});
  std::vector<char> mask(cam.pixel_count(), 0);
  std::size_t pixels = 0;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    mask[i] = ref_m.coverage[i] >= 1.0f && lf_m.coverage[i] >= 1.0f && em_m.coverage[i] >= 1.0f;
    pixels += mask[i];
  }
  const double p_lf = masked_psnr(lf_m.pixels, ref_m.pixels, mask), p_em = masked_psnr(em_m.pixels, ref_m.pixels, mask),
               p_sharp = masked_psnr(sharp.pixels, ref_m.pixels, mask),
               p_lf_f = masked_psnr(lf_f.pixels, ref_f.pixels, mask), p_em_f = masked_psnr(em_f.pixels, ref_f.pixels, mask);
  std::printf("[ measure  ] glossy (GGX %.1f) reflections, %zu object pixels: prefiltered light field %.2f dB, unfiltered "
              "%.2f dB, prefiltered map %.2f dB; Fresnel %.2f against %.2f dB; prefilter %.2f s (%u samples)\n",
              roughness, pixels, p_lf, p_sharp, p_em, p_lf_f, p_em_f, prefilter_s, opt.samples);
  ASSERT_GT(pixels, 1000u);
  // measured (12 x 16 slabs, 16 samples): 27.60 dB, unfiltered 24.52, map 25.62 (24 samples and
  // 768 reference rays: 27.89, 24.54, 25.65); with 6 x 16^2 x 24^2 slabs
  // 30.0, 23.6 and 25.7 (examples and bench: a finer field for a narrower lobe)
  EXPECT_GT(p_lf, p_em + 1.5);
  EXPECT_GT(p_lf, p_sharp + 2.0);
  EXPECT_GT(p_lf_f, p_em_f);
}

TEST(NearField, TheReferencesTraceTheirRaysInBatchesWithTheSameBits) {
  // SurroundingsRadiance traces a batch of rays in packets: render_reference looks up a band's
  // misses, refracted and reflected rays as batches, and GlossyRadiance a lobe's rays. The same
  // radiance called ray by ray (a lambda, which has no batch form) gives the same bits, and so
  // does SurroundingsRadiance's batch against its per-ray call, misses and bad rays included.
  ls::Surroundings sur;
  ls::test::add_near_field_room(sur, 1.0f);
  sur.commit();
  const ls::SurroundingsRadiance radiance{&sur, ls::test::Sky{}};
  const auto one_by_one = [&](const ls::Ray& r) { return radiance(r); };
  std::mt19937 g(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<ls::Ray> rays;
  for (int k = 0; k < 300; ++k) rays.push_back({glm::vec3(0.4f * u(g), 0.4f * u(g), 0.4f * u(g)), glm::vec3(u(g), u(g), u(g))});
  rays[3].direction = glm::vec3(std::numeric_limits<float>::infinity(), 0.0f, 0.0f);
  std::vector<glm::vec3> batch(rays.size());
  radiance(std::span<const ls::Ray>(rays), std::span<glm::vec3>(batch));
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const glm::vec3 one = radiance(rays[i]);
    ASSERT_EQ(0, std::memcmp(&one, &batch[i], sizeof one)) << "ray " << i;
  }
  for (const float roughness : {0.2f, 0.6f}) {
    const ls::GlossyRadiance packets{radiance, roughness, 12u, 8u};
    const ls::GlossyRadiance single{one_by_one, roughness, 12u, 8u};
    for (std::size_t i = 0; i < 40; ++i) {
      const glm::vec3 a = packets(rays[i]), b = single(rays[i]);
      ASSERT_EQ(0, std::memcmp(&a, &b, sizeof a)) << "ray " << i << ", GGX " << roughness;
    }
  }
  std::vector<glm::vec3> wrong(rays.size() - 1);
  EXPECT_THROW(radiance(std::span<const ls::Ray>(rays), std::span<glm::vec3>(wrong)), ls::Error);
  // the glass sphere in the room, Fresnel (reflected and refracted rays) and glossy reflections
  ls::Scene scene;
  ls::test::add_near_field_object(scene);
  const ls::PinholeCamera cam(ls::test::near_field_eye, {0, 0, 0}, {0, 1, 0}, 30.0f, 48, 40);
  const ls::GlossyRadiance lobe{radiance, 0.4f, 6u, 6u};
  const ls::GlossyRadiance lobe_single{one_by_one, 0.4f, 6u, 6u};
  const auto a = ls::render_reference(scene, cam, radiance, ls::shading::Fresnel{});
  const auto b = ls::render_reference(scene, cam, one_by_one, ls::shading::Fresnel{});
  const auto c = ls::render_reference(scene, cam, radiance, lobe, ls::shading::Fresnel{});
  const auto d = ls::render_reference(scene, cam, one_by_one, lobe_single, ls::shading::Fresnel{});
  std::size_t covered = 0;
  for (const float v : a.coverage) covered += v > 0.0f;
  EXPECT_GT(covered, 300u);
  EXPECT_LT(covered, cam.pixel_count() - 300);
  ASSERT_EQ(0, std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec3)));
  ASSERT_EQ(0, std::memcmp(c.pixels.data(), d.pixels.data(), c.pixels.size() * sizeof(glm::vec3)));
  EXPECT_NE(0, std::memcmp(a.pixels.data(), c.pixels.data(), a.pixels.size() * sizeof(glm::vec3)));
}

TEST(GlossyIllumination, TheReferencesLobeIsNormalizedAndIsotropic) {
  // GlossyRadiance's quadrature: a constant radiance stays that constant; a radiance linear in
  // the direction, L(l) = a . l, gives (a . r) times the lobe's mean cosine, the same for every
  // direction r (the kernel depends on the angle to r only), falling with the roughness; and
  // roughness 0 is the radiance itself. Rays from anywhere: the lobe's rays start at the origin.
  const ls::GlossyRadiance constant{[](const ls::Ray&) { return glm::vec3(0.25f, 1.5f, 3.0f); }, 0.6f};
  const glm::vec3 a(0.3f, -0.5f, 0.8f);
  auto linear = [&](const ls::Ray& r) { return glm::vec3(glm::dot(a, glm::normalize(r.direction))); };
  std::mt19937 g(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  double previous = 1.0;
  for (const float roughness : {0.2f, 0.5f, 0.8f}) {
    const ls::GlossyRadiance lobe{linear, roughness};
    double lo = 1e9, hi = -1e9;
    for (int k = 0; k < 40; ++k) {
      const glm::vec3 r = glm::normalize(glm::vec3(u(g), u(g), u(g)));
      const ls::Ray ray{glm::vec3(u(g), u(g), u(g)), 3.0f * r};  // any length
      const glm::vec3 c = constant(ray);
      EXPECT_NEAR(c.x, 0.25f, 1e-6f);
      EXPECT_NEAR(c.y, 1.5f, 1e-6f);
      EXPECT_NEAR(c.z, 3.0f, 1e-6f);
      const float ar = glm::dot(a, r);
      if (std::abs(ar) < 0.3f) continue;  // the ratio is ill-conditioned near a . r = 0
      const double factor = lobe(ray).x / ar;
      lo = std::min(lo, factor);
      hi = std::max(hi, factor);
    }
    // the mean cosine by a fine 1D rule over the polar angle (the kernel D(h) (r . l), h at half
    // the angle, times sin theta)
    double num = 0.0, den = 0.0;
    const double a2 = std::pow(double(roughness), 4.0), half_pi = 1.5707963267948966;
    for (int i = 0; i < 200000; ++i) {
      const double th = (i + 0.5) / 200000.0 * half_pi, ch = std::cos(0.5 * th), dd = ch * ch * (a2 - 1.0) + 1.0;
      const double w = a2 / (dd * dd) * std::cos(th) * std::sin(th);
      num += w * std::cos(th);
      den += w;
    }
    const double want = num / den;
    std::printf("[ measure  ] GlossyRadiance GGX %.1f: mean cosine %.5f to %.5f over directions, %.5f by the 1D rule\n",
                roughness, lo, hi, want);
    EXPECT_LT(hi - lo, 2e-3) << "the lobe is not the same about every direction";
    EXPECT_NEAR(lo, want, 2e-3);
    EXPECT_GT(lo, 0.0);
    EXPECT_LT(hi, previous);
    previous = lo;
  }
  const ls::GlossyRadiance sharp{linear, 0.0f};
  EXPECT_EQ(sharp(ls::Ray{{0, 0, 0}, {0, 0, 2}}).x, linear(ls::Ray{{0, 0, 0}, {0, 0, 2}}).x);
}
