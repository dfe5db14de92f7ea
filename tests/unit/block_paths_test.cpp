// SPDX-License-Identifier: MIT
// Block paths against their per-element twins, bit for bit, with the lanes this build has
// (detail::block_lanes: 4 without AVX, 8 with it, 16 with AVX-512, where tests/simd runs the
// same checks again): the lat-long block encoder, the camera's row generator, the seam-aware
// bilinear sampler's interior and block paths, the Vq storage's block corner addressing, the
// prefilter's lobe samples and mip-chain lookups.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <lightslab/detail/log2.hpp>
#include <lightslab/detail/sincos.hpp>

#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/render/env_resample.hpp>
#include <lightslab/render/prefilter.hpp>
#include <lightslab/sample/rgb.hpp>
#include <lightslab/sample/texcoord2.hpp>

#include "block_paths.hpp"
#include "measure.hpp"

namespace ls = lightslab;

TEST(BlockPaths, LatLongBlockEncodeIsEncodeBitForBit) { ls::test::expect_latlong_block_matches_encode(20000); }

TEST(BlockPaths, EnvironmentMapBlockEncodesAreEncodeBitForBit) { ls::test::expect_env_maps_block_match_encode(20000); }

TEST(BlockPaths, EnvironmentMapBlockDecodesAreDecodeBitForBit) {
  ls::test::expect_env_maps_decode_block_match_decode(20000);
}

// sincos_poly (the lat-long decode's sines) against sin and cos in double over [-4 pi, 4 pi],
// uniform, and down to tiny arguments; lane-wise and for a float the same bits. Measured max
// 9.2e-8 (std::sin and std::cos of float: 3.3e-8); asserted 1.5e-7.
TEST(BlockPaths, SincosPolyIsAccurateAndTheSameInLanes) {
  ls::test::Rng rng("BlockPaths.sincos");
  SCOPED_TRACE(ls::test::seed_trace());
  constexpr std::size_t W = ls::detail::block_lanes;
  double worst = 0.0;
  float xs[W];
  for (int i = 0; i < 400000 / static_cast<int>(W); ++i) {
    for (std::size_t k = 0; k < W; ++k) {
      const float pi4 = 4.0f * std::numbers::pi_v<float>;
      xs[k] = rng.coin(0.2) ? std::ldexp(rng.uniformf(-1.0f, 1.0f), -rng.integer(0, 60)) : rng.uniformf(-pi4, pi4);
      if (rng.coin(0.05)) xs[k] = static_cast<float>(rng.integer(-16, 16)) * (std::numbers::pi_v<float> / 4.0f);
    }
#if defined(LIGHTSLAB_VECTOR_EXT)
    ls::detail::f32xN s, c;
    ls::detail::sincos_poly(ls::detail::load(xs), s, c);
#endif
    for (std::size_t k = 0; k < W; ++k) {
      float s1, c1;
      ls::detail::sincos_poly(xs[k], s1, c1);
#if defined(LIGHTSLAB_VECTOR_EXT)
      ASSERT_TRUE(ls::test::same_bits(s1, s[k]) && ls::test::same_bits(c1, c[k])) << "lane " << k << ": x = " << xs[k];
#endif
      const double x = xs[k];
      const double err = std::max(std::abs(s1 - std::sin(x)), std::abs(c1 - std::cos(x)));
      worst = std::max(worst, err);
      ASSERT_LE(err, 1.5e-7) << "sincos(" << xs[k] << ") = " << s1 << ", " << c1;
    }
  }
  EXPECT_TRUE(ls::test::within_bound("sincos_poly (the lat-long decode's sines), 4e5 arguments in [-4 pi, 4 pi]: "
                                      "max error against double",
                                      worst, 1.5e-7));
  float s0, c0;
  ls::detail::sincos_poly(0.0f, s0, c0);
  EXPECT_TRUE(ls::test::same_bits(s0, 0.0f) && c0 == 1.0f);
  ls::detail::sincos_poly(-0.0f, s0, c0);  // (the sign of -0 is not kept: the lat-long decode never has it)
  EXPECT_TRUE(s0 == 0.0f && c0 == 1.0f);
}

// log2_poly (the mip chains' level selection) against log2 in double over every binade of the
// positive floats, denormals and +infinity included; exact at powers of two; lane-wise and for a
// float the same bits.
TEST(BlockPaths, Log2PolyIsAccurateAndTheSameInLanes) {
  ls::test::Rng rng("BlockPaths.log2");
  SCOPED_TRACE(ls::test::seed_trace());
  constexpr std::size_t W = ls::detail::block_lanes;
  double worst = 0.0;
  float xs[W];
  for (int i = 0; i < 2000000 / static_cast<int>(W); ++i) {
    for (std::size_t k = 0; k < W; ++k) {
      xs[k] = std::ldexp(rng.uniformf(1.0f, 2.0f), rng.integer(-149, 127));
      if (rng.coin(0.02)) xs[k] = std::ldexp(1.0f, rng.integer(-149, 127));
      if (rng.coin(0.01)) xs[k] = std::nextafter(std::ldexp(1.0f, rng.integer(-126, 127)), 0.0f);
      if (!(xs[k] > 0.0f) || !std::isfinite(xs[k])) xs[k] = 1.0f;
    }
#if defined(LIGHTSLAB_VECTOR_EXT)
    const ls::detail::f32xN lanes = ls::detail::log2_poly(ls::detail::load(xs));
#endif
    for (std::size_t k = 0; k < W; ++k) {
      const float one = ls::detail::log2_poly(xs[k]);
#if defined(LIGHTSLAB_VECTOR_EXT)
      ASSERT_TRUE(ls::test::same_bits(one, lanes[k])) << "lane " << k << ": x = " << xs[k];
#endif
      const double exact = std::log2(static_cast<double>(xs[k]));
      // absolute below 1, relative above (a float result near 127 is 7.6e-6 apart)
      const double err = std::abs(one - exact) / std::max(1.0, std::abs(exact));
      worst = std::max(worst, err);
      ASSERT_LE(err, 3e-7) << "log2(" << xs[k] << ") = " << one;
      if (xs[k] == std::ldexp(1.0f, static_cast<int>(exact))) {
        ASSERT_EQ(one, static_cast<float>(exact)) << xs[k];
      }
    }
  }
  EXPECT_TRUE(ls::test::within_bound("log2_poly (the mip level selection), 2e6 arguments of magnitudes 2^-149 to "
                                      "2^127: max error against double (absolute below 1, relative above)",
                                      worst, 3e-7));
  EXPECT_EQ(ls::detail::log2_poly(std::numeric_limits<float>::infinity()), 128.0f);
}

// The lat-long jacobian in lanes (the prefilter's texel weights, the mip level's local density)
// against the scalar one, over [0, 1] with its poles, its equator and out-of-range and NaN rows;
// and against 2 pi^2 sin(pi v) in double.
TEST(BlockPaths, LatLongJacobianLanesAreTheJacobianBitForBit) {
  ls::test::Rng rng("BlockPaths.jacobian");
  SCOPED_TRACE(ls::test::seed_trace());
  constexpr std::size_t W = ls::detail::block_lanes;
  const ls::LatLong p(64, 32);
  double worst = 0.0;
  for (int i = 0; i < 20000; ++i) {
    float u[W], v[W], j[W];
    for (std::size_t k = 0; k < W; ++k) {
      u[k] = rng.uniformf(0.0f, 1.0f);
      v[k] = rng.coin(0.9) ? rng.uniformf(0.0f, 1.0f)
                           : std::array<float, 7>{0.0f, 1.0f, 0.5f, -0.25f, 1.5f, std::nanf(""), 1e-30f}[rng.integer(0, 6)];
    }
    ls::detail::jacobian_block(p, u, v, j);
    for (std::size_t k = 0; k < W; ++k) {
      const float one = p.jacobian({u[k], v[k]});
      ASSERT_TRUE(ls::test::same_bits(one, j[k])) << "v = " << v[k];
      ASSERT_GE(one, 0.0f);
      if (!(v[k] >= 0.0f && v[k] <= 1.0f)) continue;
      const double pi = std::numbers::pi;
      const double exact = 2.0 * pi * pi * std::sin(pi * std::min<double>(v[k], 1.0 - v[k]));
      worst = std::max(worst, std::abs(one - exact) / (2.0 * pi * pi));
    }
  }
  EXPECT_TRUE(ls::test::within_bound("lat-long jacobian: max error against 2 pi^2 sin(pi v) in double, relative to "
                                      "its maximum 2 pi^2",
                                      worst, 3e-7));
}

#if defined(LIGHTSLAB_VECTOR_EXT)
// The cube map's lane-wise one-face test (the seam sampler's interior lanes) against the scalar
// one, for every lower texel of a footprint inside the strip, of faces of 1 to 128 texels.
TEST(BlockPaths, CubeFootprintLanesAreFootprintOnOneFace) {
  constexpr std::size_t W = ls::detail::block_lanes;
  for (const std::uint32_t n : {1u, 2u, 4u, 7u, 128u}) {
    const ls::CubeMap cube(6 * n, n);
    const int last = 6 * static_cast<int>(n) - 2;  // x0 + 1 < 6 n
    for (int x = -1; x <= last; x += static_cast<int>(W)) {
      std::int32_t x0[W];
      for (std::size_t k = 0; k < W; ++k) x0[k] = std::min(x + static_cast<int>(k), last);
      const ls::detail::i32xN mask = cube.footprints_on_one_face(ls::detail::load(x0));
      for (std::size_t k = 0; k < W; ++k)
        ASSERT_EQ(mask[k] != 0, cube.footprint_on_one_face(x0[k], 0)) << "n = " << n << ", x0 = " << x0[k];
    }
  }
}
#endif

TEST(BlockPaths, TwoPlaneBlockEncodeIsEncodeBitForBit) { ls::test::expect_two_plane_block_matches_encode(20000); }

TEST(BlockPaths, GenerateRowsIsRayBitForBit) { ls::test::expect_generate_rows_matches_ray(); }

TEST(BlockPaths, SeamSamplerFastPathsAreTheSeamPathBitForBit) {
  ls::test::expect_seam_sampler_paths_agree<ls::Rgb<ls::Half>>(ls::LatLong(16, 8));
  ls::test::expect_seam_sampler_paths_agree<ls::Rgb<float>>(ls::LatLong(5, 3));
  ls::test::expect_seam_sampler_paths_agree<ls::Rgb<ls::Unorm8>>(ls::LatLong(12, 6));
  ls::test::expect_seam_sampler_paths_agree<ls::Rgb<ls::Half>>(ls::Octahedral(9, 9));
  ls::test::expect_seam_sampler_paths_agree<ls::TexCoord2<float>>(ls::Octahedral(8, 8));
  ls::test::expect_seam_sampler_paths_agree<ls::Rgb<ls::Half>>(ls::CubeMap(24, 4));
}

TEST(BlockPaths, VqCornerBlockIsCornersBitForBit) {
  for (const ls::Extents<4> e : {ls::Extents<4>{7, 5, 4, 6}, ls::Extents<4>{4, 1, 3, 2}, ls::Extents<4>{2, 2, 2, 2},
                                 ls::Extents<4>{1, 3, 1, 5}, ls::Extents<4>{70, 5, 4, 6}, ls::Extents<4>{129, 2, 3, 1}}) {
    ls::test::expect_vq_corner_block_matches_corners<ls::Rgb<ls::Half>, std::uint16_t>(e, 37, "vq_block_rgb16");
    ls::test::expect_vq_corner_block_matches_corners<ls::TexCoord2<float>, std::uint16_t>(e, 5, "vq_block_tc16");
    ls::test::expect_vq_corner_block_matches_corners<ls::Rgb<ls::Half>, std::uint8_t>(e, 200, "vq_block_rgb8");
    ls::test::expect_vq_corner_block_matches_corners<ls::TexCoord2<ls::Half>, std::uint32_t>(e, 70000, "vq_block_tc32");
  }
}

// The prefilter's lanes (render/prefilter.hpp): GgxLobe::sample_block against sample, lobe by
// lobe (alpha^2 from 1 down to 1e-16, where c2 and s2 differ by 16 orders), to_world_v's lanes
// against to_world and rotate01's against rotate01, over points that include 0, the largest
// float below 1 and the lobe's horizon; bit for bit, so a prefiltered map does not depend on
// the lanes a build has.
TEST(BlockPaths, PrefilterLobeLanesAreTheScalarSampleBitForBit) {
  ls::test::Rng rng("BlockPaths.lobe");
  SCOPED_TRACE(ls::test::seed_trace());
  constexpr std::size_t W = ls::detail::block_lanes;
  const float below1 = std::nextafter(1.0f, 0.0f);
  std::size_t above = 0, total = 0;
  for (const float a2 : {1.0f, 0.5f, 0.0625f, 1e-4f, 1e-8f, 1e-16f}) {
    const ls::detail::GgxLobe lobe{a2};
    for (int b = 0; b < 2000; ++b) {
      float u1[W], u2[W], x[W], y[W], z[W], w[W], pdf[W];
      for (std::size_t k = 0; k < W; ++k) {
        u1[k] = rng.coin(0.05) ? (rng.coin(0.5) ? 0.0f : below1) : rng.uniformf(0.0f, 1.0f);
        u2[k] = rng.coin(0.05) ? (rng.coin(0.5) ? 0.0f : below1) : rng.uniformf(0.0f, 1.0f);
      }
      const unsigned ok = lobe.sample_block(u1, u2, x, y, z, w, pdf);
      for (std::size_t k = 0; k < W; ++k) {
        glm::vec3 l;
        float w1, pdf1;
        const bool one = lobe.sample(u1[k], u2[k], l, w1, pdf1);
        ++total;
        ASSERT_EQ(one, ((ok >> k) & 1u) != 0) << "a2 " << a2 << ", u " << u1[k] << ", " << u2[k];
        if (!one) continue;
        ++above;
        ASSERT_TRUE(ls::test::same_bits(l.x, x[k]) && ls::test::same_bits(l.y, y[k]) && ls::test::same_bits(l.z, z[k]) &&
                    ls::test::same_bits(w1, w[k]) && ls::test::same_bits(pdf1, pdf[k]))
            << "a2 " << a2 << ", u " << u1[k] << ", " << u2[k];
        ASSERT_NEAR(glm::length(l), 1.0f, 1e-6f);  // a unit direction
        ASSERT_TRUE(pdf1 > 0.0f && std::isfinite(pdf1));
      }
    }
  }
  EXPECT_GT(above, total / 2);  // most samples lie above the horizon
#if defined(LIGHTSLAB_VECTOR_EXT)
  for (int b = 0; b < 4000; ++b) {
    float nx[W], ny[W], nz[W], lx[W], ly[W], lz[W], rx[W], rs[W];
    for (std::size_t k = 0; k < W; ++k) {
      glm::vec3 n = glm::normalize(glm::vec3(rng.uniformf(-1, 1), rng.uniformf(-1, 1), rng.uniformf(-1, 1)));
      if (rng.coin(0.1)) n = glm::vec3(0.0f, 0.0f, rng.coin(0.5) ? 1.0f : -1.0f);  // the poles of the frame
      if (rng.coin(0.05)) n = glm::vec3(1.0f, 0.0f, -0.0f);  // sign(-0) is -1: the frame flips
      const glm::vec3 l = glm::normalize(glm::vec3(rng.uniformf(-1, 1), rng.uniformf(-1, 1), rng.uniformf(0, 1)));
      nx[k] = n.x, ny[k] = n.y, nz[k] = n.z, lx[k] = l.x, ly[k] = l.y, lz[k] = l.z;
      rx[k] = rng.coin(0.1) ? below1 : rng.uniformf(0.0f, 1.0f);
      rs[k] = rng.coin(0.1) ? below1 : rng.uniformf(0.0f, 1.0f);
    }
    namespace d = ls::detail;
    d::f32xN wx, wy, wz;
    d::to_world_v(d::load(nx), d::load(ny), d::load(nz), d::load(lx), d::load(ly), d::load(lz), wx, wy, wz);
    const d::f32xN rot = d::rotate01(d::load(rx), d::load(rs));
    for (std::size_t k = 0; k < W; ++k) {
      const glm::vec3 w1 = d::to_world({nx[k], ny[k], nz[k]}, {lx[k], ly[k], lz[k]});
      ASSERT_TRUE(ls::test::same_bits(w1.x, wx[k]) && ls::test::same_bits(w1.y, wy[k]) && ls::test::same_bits(w1.z, wz[k]))
          << "lane " << k;
      ASSERT_NEAR(glm::length(w1), 1.0f, 1e-5f);
      const float r1 = d::rotate01(rx[k], rs[k]);
      ASSERT_TRUE(ls::test::same_bits(r1, rot[k]) && r1 >= 0.0f && r1 < 1.0f) << rx[k] << " + " << rs[k];
    }
  }
#endif
}

// EnvMipChain::lookup_solid_angle_block against lookup_solid_angle, lane by lane, over hard
// directions (zero, NaN, infinities, seams, poles), footprints from none to the whole sphere and
// lane masks, in a lat-long chain (lanes encode) and a dual-paraboloid one; lanes outside the
// mask stay as they were.
template <class P>
static void expect_mip_block_lookup_matches(const P& param, const char* name) {
  ls::test::Rng rng(std::string("BlockPaths.mip_block.") + name);
  SCOPED_TRACE(ls::test::seed_trace());
  constexpr std::size_t W = ls::detail::block_lanes;
  ls::LightField<ls::Rgb<ls::Half>, P> map(param);
  const auto e = param.extents();
  for (std::uint32_t y = 0; y < e[1]; ++y)
    for (std::uint32_t x = 0; x < e[0]; ++x)
      map.set({x, y}, ls::sample_traits<ls::Rgb<ls::Half>>::encode(
                          glm::vec3(rng.uniformf(0.0f, 4.0f), rng.uniformf(0.0f, 1.0f), static_cast<float>(x % 7))));
  const ls::EnvMipChain<ls::Rgb<ls::Half>, P> chain(map, {}, ls::Serial{});
  ASSERT_GT(chain.levels(), 3u);
  std::vector<glm::vec3> dirs = ls::test::hard_directions(rng, 4000);
  while (dirs.size() % W != 0) dirs.push_back({0.3f, -0.2f, 0.9f});
  const float inf = std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < dirs.size(); i += W) {
    float x[W], y[W], z[W], om[W];
    for (std::size_t k = 0; k < W; ++k) {
      x[k] = dirs[i + k].x, y[k] = dirs[i + k].y, z[k] = dirs[i + k].z;
      om[k] = rng.coin(0.05) ? (rng.coin(0.5) ? 0.0f : inf) : std::ldexp(1.0f, rng.integer(-30, 4));
    }
    const unsigned lanes = rng.coin(0.2) ? static_cast<unsigned>(rng.integer(0, (1 << W) - 1)) : (1u << W) - 1u;
    const float bias = rng.coin(0.5) ? 0.5f : -1.0f;
    glm::vec3 v[W];
    ls::QueryStatus st[W];
    for (std::size_t k = 0; k < W; ++k) v[k] = glm::vec3(-7.0f), st[k] = ls::QueryStatus::outside;
    chain.lookup_solid_angle_block(x, y, z, om, bias, lanes, v, st);
    for (std::size_t k = 0; k < W; ++k) {
      if (((lanes >> k) & 1u) == 0) {
        ASSERT_TRUE(v[k] == glm::vec3(-7.0f) && st[k] == ls::QueryStatus::outside) << "lane " << k << " written";
        continue;
      }
      const ls::Lookup<glm::vec3> one = chain.lookup_solid_angle(dirs[i + k], om[k], bias);
      ASSERT_EQ(one.status, st[k]) << name << ", direction " << x[k] << ", " << y[k] << ", " << z[k];
      ASSERT_TRUE(ls::test::same_bits(one.value, v[k]))
          << name << ", direction " << x[k] << ", " << y[k] << ", " << z[k] << ", solid angle " << om[k];
    }
  }
}

TEST(BlockPaths, MipChainBlockLookupIsLookupSolidAngleBitForBit) {
  expect_mip_block_lookup_matches(ls::LatLong(64, 32), "lat_long");
  expect_mip_block_lookup_matches(ls::DualParaboloid(64, 32), "dual_paraboloid");
  expect_mip_block_lookup_matches(ls::CubeMap(6 * 16, 16), "cube_map");
}
