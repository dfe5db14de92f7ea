// SPDX-License-Identifier: MIT
// Block paths against their per-element twins, bit for bit, with the lanes this build has
// (detail::block_lanes: 4 without AVX, 8 with it, 16 with AVX-512, where tests/simd runs the
// same checks again): the lat-long block encoder, the camera's row generator, the seam-aware
// bilinear sampler's interior and block paths, the Vq storage's block corner addressing.
#include <gtest/gtest.h>

#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/sample/rgb.hpp>
#include <lightslab/sample/texcoord2.hpp>

#include "block_paths.hpp"

namespace ls = lightslab;

TEST(BlockPaths, LatLongBlockEncodeIsEncodeBitForBit) { ls::test::expect_latlong_block_matches_encode(20000); }

TEST(BlockPaths, EnvironmentMapBlockEncodesAreEncodeBitForBit) { ls::test::expect_env_maps_block_match_encode(20000); }

TEST(BlockPaths, EnvironmentMapBlockDecodesAreDecodeBitForBit) {
  ls::test::expect_env_maps_decode_block_match_decode(20000);
}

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
