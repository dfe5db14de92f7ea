// SPDX-License-Identifier: MIT
// SlabAtlas: Ray4 codes over several slabs and a fallback band. Round trips of rays (the point on
// the planes and the direction), grazing rays, the band edges under 8-bit quantization, the
// fallback band, and the Illumination field's lookups against its slabs' own.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include <glm/geometric.hpp>

#include <lightslab/field/illumination.hpp>
#include <lightslab/field/light_field.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/slab_atlas.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/sample/covered.hpp>
#include <lightslab/sample/ray4.hpp>
#include <lightslab/sample/rgb.hpp>

namespace ls = lightslab;

namespace {

/// Distance of point p from the line of r, and 1 - cos of the angle between the directions.
struct LineError {
  double distance, angle;
};
LineError line_error(const ls::Ray& truth, const ls::Ray& r) {
  const glm::dvec3 d = glm::normalize(glm::dvec3(truth.direction));
  const glm::dvec3 p = glm::dvec3(r.origin) - glm::dvec3(truth.origin);
  const glm::dvec3 perp = p - glm::dot(p, d) * d;
  return {glm::length(perp), 1.0 - glm::dot(d, glm::normalize(glm::dvec3(r.direction)))};
}

glm::vec3 random_unit(std::mt19937& g) {
  std::normal_distribution<float> n;
  for (;;) {
    const glm::vec3 v(n(g), n(g), n(g));
    if (glm::length(v) > 1e-3f) return glm::normalize(v);
  }
}

}  // namespace

TEST(SlabAtlas, RoundTripOfRaysThroughOneSlabIncludingGrazingOnes) {
  // One wide slab (planes 1 apart, 400 wide): rays up to 89.5 degrees from its axis still cross both.
  const ls::TwoPlane slab(ls::PlaneRect{0.0f, {-200.0f, -200.0f}, {200.0f, 200.0f}, {16, 16}},
                          ls::PlaneRect{1.0f, {-200.0f, -200.0f}, {200.0f, 200.0f}, {32, 32}});
  const ls::SlabAtlas atlas({slab});
  EXPECT_EQ(atlas.band_count(), 2u);
  std::mt19937 g(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), phi(0.0f, 6.2831853f);
  double worst_d = 0.0, worst_a = 0.0;
  for (const float deg : {0.0f, 30.0f, 60.0f, 80.0f, 85.0f, 88.0f, 89.0f, 89.5f}) {
    for (int k = 0; k < 200; ++k) {
      const float th = glm::radians(deg), ph = phi(g);
      const glm::vec3 d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
      const ls::Ray ray{glm::vec3(20.0f * u(g), 20.0f * u(g), 0.5f), d};
      const ls::Encoded<4> e = atlas.encode(ray);
      ASSERT_EQ(e.status, ls::QueryStatus::ok);
      ASSERT_EQ(atlas.band_of(e.coord), 0u) << "a ray through both rectangles is in the slab, at " << deg << " deg";
      const ls::Ray back = atlas.decode(e.coord);
      EXPECT_NEAR(back.origin.z, 0.0f, 1e-6f);  // on the (s,t) plane
      const LineError err = line_error(ray, back);
      worst_d = std::max(worst_d, err.distance);
      worst_a = std::max(worst_a, err.angle);
    }
  }
  // Float coordinates over 400 units resolve about 3e-5 units on each plane; measured worst
  // distance of the decoded line from the true one 4.6e-5, its direction within 1e-9 of 1 - cos.
  std::printf("[ measure  ] one slab: worst line distance %.3g, worst 1 - cos %.3g\n", worst_d, worst_a);
  EXPECT_LT(worst_d, 3e-4);
  EXPECT_LT(worst_a, 1e-8);
}

TEST(SlabAtlas, SixBoxSlabsHoldEveryRayThroughTheBound) {
  const ls::Sphere bound{{0.3f, -0.2f, 0.1f}, 1.0f};
  const auto box = ls::fit_box_slabs(bound, {8, 8}, {16, 16});
  const ls::SlabAtlas atlas(std::vector<ls::TwoPlane>(box.begin(), box.end()));
  EXPECT_EQ(atlas.band_count(), 7u);
  std::mt19937 g(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<int> used(7, 0);
  double worst = 0.0;
  for (int k = 0; k < 4000; ++k) {
    glm::vec3 p;
    do p = glm::vec3(u(g), u(g), u(g));
    while (glm::length(p) > 1.0f);
    const ls::Ray ray{bound.center + 0.999f * p, random_unit(g)};
    const ls::Encoded<4> e = atlas.encode(ray);
    ASSERT_EQ(e.status, ls::QueryStatus::ok);
    const std::size_t b = atlas.band_of(e.coord);
    ASSERT_LT(b, 6u) << "a ray from inside the bound found no slab";
    ++used[b];
    const ls::Ray back = atlas.decode(e.coord);
    const LineError err = line_error(ray, back);
    worst = std::max(worst, err.distance);
    EXPECT_LT(err.angle, 1e-9);
  }
  for (int b = 0; b < 6; ++b) EXPECT_GT(used[b], 300) << "slab " << b;
  EXPECT_LT(worst, 1e-5);
}

TEST(SlabAtlas, SelectIsTheSlabOfTheClosestAxisAmongThoseThatHoldTheRay) {
  // select's definition, trying every slab: the largest axis . direction (above -2, the first of
  // equal ones) among the slabs whose encode is ok. select tries them in that order instead.
  // Slabs of a box and of a second, offset box (overlapping, with equal axes: ties), rays from
  // inside and outside, axis-aligned and diagonal directions (equal dots), NaN directions.
  const auto box = ls::fit_box_slabs(ls::Sphere{{0, 0, 0}, 1.0f}, {4, 4}, {6, 6});
  const auto box2 = ls::fit_box_slabs(ls::Sphere{{0.4f, 0.1f, -0.2f}, 0.8f}, {4, 4}, {6, 6});
  std::vector<ls::TwoPlane> slabs(box.begin(), box.end());
  slabs.insert(slabs.end(), box2.begin(), box2.end());
  const ls::SlabAtlas atlas(slabs);
  auto brute = [&](const ls::Ray& r, ls::Encoded<4>& local) {
    std::size_t best = atlas.fallback_band();
    float best_dot = -2.0f;
    local = {};
    for (std::size_t k = 0; k < slabs.size(); ++k) {
      const ls::TwoPlane& p = slabs[k];  // its axis: from the (s,t) plane towards the (u,v) plane
      const glm::vec3 axis = p.uv_plane().z > p.st_plane().z ? p.frame().z : -p.frame().z;
      const float d = glm::dot(axis, r.direction);
      if (!(d > best_dot)) continue;
      const ls::Encoded<4> e = slabs[k].encode(r);
      if (e.status != ls::QueryStatus::ok) continue;
      best = k;
      best_dot = d;
      local = e;
    }
    return best;
  };
  std::mt19937 g(5);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  const float h = std::sqrt(0.5f), t = 1.0f / std::sqrt(3.0f), nan = std::nanf("");
  const glm::vec3 special[] = {{1, 0, 0}, {0, -1, 0}, {0, 0, 1}, {h, h, 0}, {-h, 0, h}, {t, -t, t}, {nan, 0, 0}};
  std::size_t fallback = 0, n = 0;
  for (int k = 0; k < 6000; ++k) {
    const glm::vec3 o(u(g), u(g), u(g));
    const glm::vec3 d = k % 3 == 0 ? special[static_cast<std::size_t>(k / 3) % std::size(special)] : random_unit(g);
    const ls::Ray ray{o, d};
    ls::Encoded<4> want, got;
    const std::size_t b = brute(ray, want), a = atlas.select(ray, &got);
    ASSERT_EQ(a, b) << "ray " << k;
    ASSERT_EQ(got.status, want.status);
    ASSERT_EQ(got.coord, want.coord) << "ray " << k;
    fallback += a == atlas.fallback_band();
    ++n;
  }
  EXPECT_GT(fallback, 100u);  // the outside rays that miss both boxes' slabs
  EXPECT_LT(fallback, n - 1000u);
}

TEST(SlabAtlas, RaysNoSlabHoldsGoToTheFallbackBandWithTheirDirection) {
  const ls::TwoPlane slab(ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}},
                          ls::PlaneRect{-1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}});
  const ls::SlabAtlas atlas({slab});
  std::mt19937 g(3);
  for (int k = 0; k < 500; ++k) {
    const glm::vec3 d = random_unit(g);
    const ls::Ray ray{glm::vec3(5.0f, 0.0f, 0.0f), d};  // beside the slab: never through both rectangles
    const ls::Encoded<4> e = atlas.encode(ray);
    ASSERT_EQ(e.status, ls::QueryStatus::ok);
    ASSERT_EQ(atlas.band_of(e.coord), atlas.fallback_band());
    EXPECT_GT(glm::dot(atlas.decode(e.coord).direction, d), 1.0f - 1e-5f);
  }
  // A backward ray through both rectangles is not held either.
  EXPECT_EQ(atlas.band_of(atlas.encode(ls::Ray{{0, 0, 0}, {0, 0, 1}}).coord), atlas.fallback_band());
  EXPECT_EQ(atlas.band_of(atlas.encode(ls::Ray{{0, 0, 0}, {0, 0, -1}}).coord), 0u);
  // Invalid rays have no coordinates.
  EXPECT_EQ(atlas.encode(ls::Ray{{0, 0, 0}, {0, 0, 0}}).status, ls::QueryStatus::invalid);
  EXPECT_EQ(atlas.encode(ls::Ray{{NAN, 0, 0}, {0, 0, -1}}).status, ls::QueryStatus::invalid);
  EXPECT_EQ(atlas.encode(ls::Ray{{0, 0, 0}, {0, INFINITY, -1}}).status, ls::QueryStatus::invalid);
}

TEST(SlabAtlas, EncodeBlockIsEncodeBitForBit) {
  // encode_block normalizes the directions and picks each ray's first slab in lanes, encodes
  // every ray in its first slab in one pass (each lane with its slab's constants) and sends the
  // rest (first slab does not hold it, invalid) down encode's own path: every lane must be
  // encode's answer, bits and status. Blocks
  // of rays from inside and outside the box (several first slabs in a block, first slabs that
  // fail, rays no slab holds), on the slabs' edges, invalid and tiny.
  const auto box = ls::fit_box_slabs(ls::Sphere{{0.2f, -0.1f, 0.3f}, 1.0f}, {5, 5}, {7, 7});
  const ls::SlabAtlas atlas(std::vector<ls::TwoPlane>(box.begin(), box.end()));
  std::mt19937 g(17);
  std::uniform_real_distribution<float> u(-2.5f, 2.5f);
  constexpr std::size_t W = ls::detail::block_lanes;
  std::size_t first_fails = 0, fallback = 0, invalid = 0, mixed_blocks = 0;
  for (int b = 0; b < 400; ++b) {
    ls::Ray q[W];
    for (std::size_t i = 0; i < W; ++i) {
      ls::Ray r{{u(g), u(g), u(g)}, random_unit(g)};
      if (b % 3 == 0) r.origin = 0.2f * r.origin + glm::vec3(0.2f, -0.1f, 0.3f);  // inside: one slab each
      if ((b * W + i) % 61 == 0) r.direction = glm::vec3(0.0f);
      if ((b * W + i) % 67 == 0) r.origin.y = INFINITY;
      if ((b * W + i) % 71 == 0) r.direction *= 1e-35f;  // denormal but valid
      if ((b * W + i) % 73 == 0) r.direction = glm::vec3(0.0f, 0.0f, 1.0f);  // along an axis: equal dots
      q[i] = r;
    }
    ls::Encoded<4> out[W];
    atlas.encode_block(q, out);
    std::size_t slabs_in_block = 0;
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < W; ++i) {
      const ls::Encoded<4> one = atlas.encode(q[i]);
      ASSERT_EQ(out[i].status, one.status) << b << " " << i;
      ASSERT_EQ(std::memcmp(&out[i].coord, &one.coord, sizeof(glm::vec4)), 0) << b << " " << i;
      if (one.status != ls::QueryStatus::ok) {
        ++invalid;
        continue;
      }
      const std::size_t band = atlas.band_of(one.coord);
      fallback += band == atlas.fallback_band();
      glm::vec3 d;
      ASSERT_TRUE(ls::detail::unit_direction(q[i].direction, d));
      // the slab select tries first: the largest axis . direction
      std::size_t first = 0;
      float best = -2.0f;
      for (std::size_t k = 0; k < atlas.slab_count(); ++k) {
        const ls::TwoPlane& p = atlas.slab(k);
        const glm::vec3 axis = p.uv_plane().z > p.st_plane().z ? p.frame().z : -p.frame().z;
        const float dot = ls::detail::madd(d.z, axis.z, ls::detail::madd(d.y, axis.y, d.x * axis.x));
        if (dot > best) best = dot, first = k;
      }
      first_fails += band != first;
      if (!((seen >> first) & 1u)) ++slabs_in_block, seen |= std::uint64_t{1} << first;
    }
    mixed_blocks += slabs_in_block > 1;
  }
  std::printf("[ measure  ] encode_block: %zu rays, %zu not in their first slab (%zu of them in the fallback band), "
              "%zu invalid, %zu of 400 blocks with several first slabs\n",
              400 * W, first_fails, fallback, invalid, mixed_blocks);
  EXPECT_GE(first_fails - fallback, 10u);  // held by a later slab
  EXPECT_GT(fallback, 20u);
  EXPECT_GT(invalid, 10u);
  EXPECT_GT(mixed_blocks, 100u);
}

TEST(SlabAtlas, DecodeBlockIsDecodeBitForBit) {
  // decode_block decodes the coordinates of each slab band present as one block
  // (TwoPlane::decode_block) and the fallback band's one by one: every ray must be decode's, bit
  // for bit. Coordinates in every band, on and off the bands' edges, extrapolated far beyond a
  // slab (decode's double-precision path), NaN and infinite, in blocks of every length.
  const auto box = ls::fit_box_slabs(ls::Sphere{{0.2f, -0.1f, 0.3f}, 1.0f}, {5, 5}, {7, 7});
  const ls::SlabAtlas atlas(std::vector<ls::TwoPlane>(box.begin(), box.end()));
  std::mt19937 g(23);
  std::uniform_real_distribution<float> u(-0.05f, 1.05f);
  constexpr std::size_t W = ls::detail::block_lanes;
  std::size_t bands_seen = 0, precise = 0, rays = 0;
  std::uint64_t seen = 0;
  for (int b = 0; b < 600; ++b) {
    glm::vec4 c[W];
    const std::size_t n = 1 + static_cast<std::size_t>(b) % W;
    for (std::size_t i = 0; i < n; ++i) {
      c[i] = {u(g), u(g), u(g), u(g)};
      const std::size_t j = static_cast<std::size_t>(b) * W + i;
      if (j % 37 == 0) c[i].x = std::nanf("");
      if (j % 41 == 0) c[i].w = INFINITY;
      if (j % 43 == 0) c[i].y = -INFINITY;
      if (j % 47 == 0) c[i].x = 3e30f;  // far beyond the slab: decode's precise path
      if (j % 53 == 0) c[i].z = (float(j % 7) + 1.0f) / 7.0f;  // on a band's edge
    }
    ls::Ray out[W];
    atlas.decode_block(c, n, out);
    for (std::size_t i = 0; i < n; ++i) {
      const ls::Ray one = atlas.decode(c[i]);
      ASSERT_EQ(std::memcmp(&out[i], &one, sizeof(ls::Ray)), 0) << b << " " << i;
      ++rays;
      const std::size_t band = atlas.band_of(c[i]);
      if (!((seen >> band) & 1u)) ++bands_seen, seen |= std::uint64_t{1} << band;
      precise += c[i].x == 3e30f && band < atlas.slab_count();
    }
  }
  std::printf("[ measure  ] decode_block: %zu coordinates in %zu of %zu bands, %zu far beyond a slab\n", rays, bands_seen,
              atlas.band_count(), precise);
  EXPECT_EQ(bands_seen, atlas.band_count());
  EXPECT_GT(precise, 5u);
}

TEST(SlabAtlas, BandEdgesSurviveEightBitCodes) {
  const auto box = ls::fit_box_slabs(ls::Sphere{{0, 0, 0}, 1.0f}, {4, 4}, {4, 4});
  for (std::size_t K : {1u, 2u, 6u}) {
    const ls::SlabAtlas atlas(std::vector<ls::TwoPlane>(box.begin(), box.begin() + K));
    using tr = ls::sample_traits<ls::Ray4<ls::Unorm8>>;
    for (std::size_t k = 0; k < K; ++k)
      for (float s : {0.0f, 1e-3f, 0.5f, 0.999f, 1.0f}) {
        const glm::vec4 c = atlas.to_atlas(k, {0.25f, 0.75f, s, 0.5f});
        const glm::vec4 q = tr::decode(tr::load(tr::encode(c)));  // through 8 bits
        EXPECT_EQ(atlas.band_of(q), k) << "K " << K << " slab " << k << " s " << s;
        EXPECT_NEAR(atlas.local(q, k).z, s, 1.0f * K / 255.0f + 1e-6f);
        EXPECT_NEAR(atlas.local(c, k).z, s, 1e-6f);  // exact in float
      }
  }
}

TEST(Illumination, LookupsAreTheSlabsOwnAndTheFallbackMapsOutsideThem) {
  using F = ls::LightField<ls::Rgb<float>, ls::TwoPlane>;
  using Map = ls::LightField<ls::Rgb<float>, ls::Octahedral>;
  const auto box = ls::fit_box_slabs(ls::Sphere{{0, 0, 0}, 1.0f}, {6, 6}, {10, 10});
  std::vector<F> slabs;
  for (int k = 0; k < 2; ++k) {
    F f(box[k]);
    f.fill([k](const ls::Ray& r) { return glm::vec3(0.5f + 0.3f * r.origin.y, 0.4f + 0.2f * r.direction.x, float(k)); });
    slabs.push_back(std::move(f));
  }
  Map map(ls::Octahedral(64, 64));
  map.fill([](const glm::vec3& d) { return glm::vec3(0.0f, 0.0f, 2.0f + d.z); });
  const ls::Illumination<ls::Rgb<float>, Map> illum(slabs, map);
  std::mt19937 g(5);
  std::vector<ls::Ray> rays;
  for (int k = 0; k < 1000; ++k) rays.push_back({glm::vec3(0.0f), random_unit(g)});
  std::vector<glm::vec3> batch(rays.size());
  std::vector<ls::QueryStatus> st(rays.size());
  illum.lookup(rays, batch, st);
  int in_slab = 0, in_map = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    ASSERT_EQ(st[i], ls::QueryStatus::ok);
    const std::size_t b = illum.atlas().select(rays[i]);
    glm::vec3 want;
    if (b < 2) {
      want = slabs[b].lookup(rays[i]).value;
      ++in_slab;
    } else {
      want = map.lookup(rays[i].direction).value;
      ++in_map;
    }
    EXPECT_LT(glm::length(batch[i] - want), 1e-5f) << i;
    EXPECT_LT(glm::length(illum.lookup(rays[i]).value - batch[i]), 1e-6f);
  }
  EXPECT_GT(in_slab, 100);
  EXPECT_GT(in_map, 100);
  // With a free volume, a ray whose line passes by it reads the map, one through it the slab.
  ls::Illumination<ls::Rgb<float>, Map> bounded(slabs, map);
  bounded.set_free_volume(ls::Sphere{{0, 0, 0}, 1.0f});
  const ls::Ray through{{0.0f, 0.0f, 0.0f}, box[0].frame().z * (box[0].uv_plane().z > box[0].st_plane().z ? 1.0f : -1.0f)};
  ASSERT_EQ(illum.atlas().select(through), 0u);
  EXPECT_EQ(bounded.lookup(through).value, illum.lookup(through).value);
  const glm::vec3 side = glm::normalize(glm::cross(through.direction, glm::vec3(0.3f, 0.5f, 0.7f)));
  const ls::Ray by{1.2f * side, through.direction};  // parallel, 1.2 from the centre
  if (illum.atlas().select(by) == 0u) {
    EXPECT_EQ(bounded.lookup(by).value, map.lookup(by.direction).value);
    EXPECT_NE(illum.lookup(by).value, map.lookup(by.direction).value);
  }
  // No map: the fallback band is black.
  const ls::Illumination<ls::Rgb<float>, Map> bare(slabs);
  EXPECT_EQ(bare.lookup(ls::Ray{{0, 0, 0}, {0, 0, 1}}).value, glm::vec3(0.0f));
  EXPECT_EQ(bare.size_bytes(), slabs[0].size_bytes() + slabs[1].size_bytes());
}

TEST(Illumination, BatchLookupsAreThePerRayAndPerCoordinateLookupsBitForBit) {
  // The batch lookups group the codes by band, look each slab's group up in blocks of lanes and
  // the fallback band's directions in the map as one batch; the per-ray lookup and at_coord take
  // one at a time. With and without a free volume (a line that misses it reads the map, tested
  // before the slabs are), rays from inside and outside the box, invalid rays, and coordinates
  // in every band, off the bands and NaN.
  using F = ls::LightField<ls::Rgb<ls::Half>, ls::TwoPlane>;
  using Map = ls::LightField<ls::Rgb<ls::Half>, ls::LatLong>;
  const auto box = ls::fit_box_slabs(ls::Sphere{{0, 0, 0}, 1.0f}, {5, 5}, {7, 7});
  std::vector<F> slabs;
  for (std::size_t k = 0; k < 6; ++k) {
    F f(box[k]);
    f.fill([k](const ls::Ray& r) {
      return glm::vec3(0.5f + 0.3f * std::sin(3.0f * r.origin.y + r.direction.x), 0.4f + 0.2f * r.direction.z,
                       0.1f * float(k));
    });
    slabs.push_back(std::move(f));
  }
  Map map(ls::LatLong(32, 16));
  map.fill([](const glm::vec3& d) { return glm::vec3(0.2f + 0.1f * d.x, 0.5f + 0.4f * d.y * d.y, 2.0f + d.z); });
  std::mt19937 g(9);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  std::vector<ls::Ray> rays;
  for (int k = 0; k < 3000; ++k) {
    ls::Ray r{{u(g), u(g), u(g)}, random_unit(g)};
    if (k % 5 == 0) r.origin *= 0.3f;                        // deep inside
    if (k % 97 == 0) r.direction = glm::vec3(0.0f);          // invalid
    if (k % 89 == 0) r.origin.x = std::nanf("");             // invalid
    if (k % 83 == 0) r.direction *= 1e-30f;                  // tiny but valid
    rays.push_back(r);
  }
  for (const bool bounded : {false, true}) {
    SCOPED_TRACE(bounded ? "free volume" : "no free volume");
    ls::Illumination<ls::Rgb<ls::Half>, Map> illum(slabs, map);
    if (bounded) illum.set_free_volume(ls::Sphere{{0.1f, 0.0f, -0.1f}, 0.9f});  // `volume` below
    std::vector<glm::vec3> batch(rays.size());
    std::vector<ls::QueryStatus> st(rays.size());
    illum.lookup(rays, batch, st, ls::Linear{}, ls::Parallel{.threads = 2, .grain = 64});
    std::size_t in_map = 0;
    const ls::Sphere volume{{0.1f, 0.0f, -0.1f}, 0.9f};
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const auto one = illum.lookup(rays[i]);
      ASSERT_EQ(st[i], one.status) << i;
      ASSERT_EQ(std::memcmp(&batch[i], &one.value, sizeof(glm::vec3)), 0) << "ray " << i;
      // the definition: the atlas's coordinates, the fallback band's where a slab's ray's line
      // misses the free volume
      ls::Encoded<4> e = illum.atlas().encode(rays[i]);
      ASSERT_EQ(e.status, one.status);
      if (e.status != ls::QueryStatus::ok) continue;
      if (bounded && illum.atlas().band_of(e.coord) < 6) {
        glm::vec3 d;  // the unit direction, also of a tiny one (whose squares underflow)
        ASSERT_TRUE(ls::detail::unit_direction(rays[i].direction, d));
        const glm::vec3 f = rays[i].origin - volume.center;
        const glm::vec3 closest = f - glm::dot(f, d) * d;
        if (glm::dot(closest, closest) > volume.radius * volume.radius + 1e-4f) e = illum.atlas().encode_fallback(d);
        else if (glm::dot(closest, closest) > volume.radius * volume.radius - 1e-4f) continue;  // too close to call
      }
      const glm::vec3 want = illum.at_coord(e.coord);
      ASSERT_LT(glm::length(want - one.value), 1e-5f) << "ray " << i;
      in_map += one.status == ls::QueryStatus::ok && one.value.z >= 1.0f;
    }
    EXPECT_GT(in_map, 100u);  // the map is read (its blue is above 1, the slabs' below)
    EXPECT_LT(in_map, rays.size() - 1000u);
    std::vector<glm::vec4> coords;
    for (int k = 0; k < 2000; ++k) coords.push_back({u(g), u(g), 0.5f + 0.4f * u(g), u(g)});
    coords.push_back({std::nanf(""), 0.5f, 0.5f, 0.5f});
    coords.push_back({0.5f, 0.5f, std::nanf(""), 0.5f});
    std::vector<glm::vec3> at(coords.size());
    illum.lookup_coords(coords, at, ls::Linear{}, ls::Serial{});
    for (std::size_t i = 0; i < coords.size(); ++i) {
      const glm::vec3 one = illum.at_coord(coords[i]);
      ASSERT_EQ(std::memcmp(&at[i], &one, sizeof(glm::vec3)), 0) << "coordinate " << i;
    }
    // Batches of several of the lookups' chunks (4096 rays): serial, parallel in the default
    // grain and in a grain above a chunk; the same bits as one ray at a time.
    std::vector<ls::Ray> many;
    for (int r = 0; r < 4; ++r) many.insert(many.end(), rays.begin(), rays.end());
    for (const bool serial : {true, false})
      for (const std::size_t grain : {std::size_t{0}, std::size_t{10000}}) {
        std::vector<glm::vec3> big(many.size());
        std::vector<ls::QueryStatus> big_st(many.size());
        if (serial) illum.lookup(many, big, big_st, ls::Linear{}, ls::Serial{});
        else illum.lookup(many, big, big_st, ls::Linear{}, ls::Parallel{.threads = 2, .grain = grain});
        for (std::size_t i = 0; i < many.size(); ++i) {
          ASSERT_EQ(big_st[i], st[i % rays.size()]) << i;
          ASSERT_EQ(std::memcmp(&big[i], &batch[i % rays.size()], sizeof(glm::vec3)), 0) << "ray " << i;
        }
        if (serial) break;
      }
  }
}
