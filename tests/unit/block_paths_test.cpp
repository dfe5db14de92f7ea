// SPDX-License-Identifier: MIT
// Block paths against their per-element twins, bit for bit, with the lanes this build has
// (detail::block_lanes: 4 without AVX, 8 with it, 16 with AVX-512, where tests/simd runs the
// same checks again): the lat-long block encoder, the camera's row generator, the seam-aware
// bilinear sampler's interior and block paths, the Vq storage's block corner addressing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include <lightslab/detail/sincos.hpp>

#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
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
    ls::detail::f32xN s, c;
    ls::detail::sincos_poly(ls::detail::load(xs), s, c);
    for (std::size_t k = 0; k < W; ++k) {
      float s1, c1;
      ls::detail::sincos_poly(xs[k], s1, c1);
      ASSERT_TRUE(ls::test::same_bits(s1, s[k]) && ls::test::same_bits(c1, c[k])) << "lane " << k << ": x = " << xs[k];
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
