// SPDX-License-Identifier: MIT
// The environment-map paths of pass 2 in vector code, compiled with -mavx2 -mfma -mf16c (and
// again with -mavx512f, lightslab_simd512_tests) whatever the build's own flags: the seam-aware
// bilinear sampler's AVX kernel and block taps against its per-tap seam path, the lat-long block
// encoder and the camera's row generator against their scalar twins, all bit for bit; and the
// accuracy of the encoders' atan2 (detail/atan2.hpp) against double precision.
#include <cmath>
#include <cstdio>
#include <limits>

#include <gtest/gtest.h>

#include <lightslab/detail/atan2.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/sample/covered.hpp>
#include <lightslab/sample/direction3.hpp>
#include <lightslab/sample/rgb.hpp>

#include "block_paths.hpp"

namespace ls = lightslab;

#if !defined(LIGHTSLAB_QUAD_AVX) || !defined(__F16C__)
#error "tests/simd must be compiled with AVX, FMA and F16C"
#endif

static_assert(ls::detail::uses_bilinear_kernel<ls::Rgb<ls::Half>, ls::Cpu<>::storage<ls::Rgb<ls::Half>, 2>> &&
              ls::detail::uses_bilinear_kernel<ls::Rgb<float>, ls::Cpu<>::storage<ls::Rgb<float>, 2>> &&
              ls::detail::uses_bilinear_kernel<ls::Covered<ls::Direction3<ls::Half>>,
                                               ls::Cpu<>::storage<ls::Covered<ls::Direction3<ls::Half>>, 2>>,
              "environment maps' samples take the AVX bilinear kernel");
static_assert(ls::detail::uses_bilinear_kernel<ls::Rgb<ls::Unorm8>, ls::Cpu<>::storage<ls::Rgb<ls::Unorm8>, 2>>,
              "unorm samples too: the loads convert them lane by lane");
static_assert(!ls::detail::uses_bilinear_kernel<ls::Rgb<ls::Half>, ls::test::detail::NamedFetchOnlyStorage<ls::Rgb<ls::Half>, 2>>,
              "fetch-only storage takes the nested path");

namespace {

bool cpu_has_kernel_isa() {
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("f16c");
}

TEST(EnvKernel, SeamSamplerKernelIsTheSeamPathBitForBit) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  ls::test::expect_seam_sampler_paths_agree<ls::Rgb<ls::Half>>(ls::LatLong(16, 8));
  ls::test::expect_seam_sampler_paths_agree<ls::Rgb<float>>(ls::LatLong(5, 3));
  ls::test::expect_seam_sampler_paths_agree<ls::Rgb<ls::Half>>(ls::LatLong(2, 1));
  ls::test::expect_seam_sampler_paths_agree<ls::Covered<ls::Direction3<ls::Half>>>(ls::Octahedral(9, 9));
  ls::test::expect_seam_sampler_paths_agree<ls::Rgb<ls::Half>>(ls::CubeMap(24, 4));
}

TEST(EnvKernel, LatLongBlockEncodeIsEncodeBitForBit) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  ls::test::expect_latlong_block_matches_encode(100000);
}

TEST(EnvKernel, EnvironmentMapBlockEncodesAreEncodeBitForBit) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  ls::test::expect_env_maps_block_match_encode(50000);
}

TEST(EnvKernel, EnvironmentMapBlockDecodesAreDecodeBitForBit) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  ls::test::expect_env_maps_decode_block_match_decode(50000);
}

TEST(EnvKernel, TwoPlaneBlockEncodeIsEncodeBitForBit) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  ls::test::expect_two_plane_block_matches_encode(100000);
}

TEST(EnvKernel, GenerateRowsIsRayBitForBit) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  ls::test::expect_generate_rows_matches_ray();
}

// atan2_poly against atan2 in double over 2e6 random (y, x) of every magnitude (and on the axes
// and diagonals), float and lane-wise. Measured max 2.2e-7 rad (std::atan2f: 2.5e-7);
// asserted 3e-7. Signed zeros give std::atan2's results exactly (the lat-long seam depends on it).
TEST(EnvKernel, Atan2IsAccurateAndAgreesWithTheStandardOnSpecialValues) {
  ls::test::Rng rng("EnvKernel.atan2");
  SCOPED_TRACE(ls::test::seed_trace());
  constexpr std::size_t W = ls::detail::block_lanes;
  double worst = 0.0;
  float ys[W], xs[W];
  for (int i = 0; i < 2000000 / static_cast<int>(W); ++i) {
    for (std::size_t k = 0; k < W; ++k) {
      const int e = rng.integer(-60, 60);
      ys[k] = std::ldexp(rng.uniformf(-1.0f, 1.0f), e + rng.integer(-3, 3));
      xs[k] = std::ldexp(rng.uniformf(-1.0f, 1.0f), e);
      if (rng.coin(0.02)) xs[k] = rng.coin() ? ys[k] : -ys[k];  // diagonals
      if (rng.coin(0.01)) (rng.coin() ? xs[k] : ys[k]) = 0.0f;
    }
    const ls::detail::f32xN lanes = ls::detail::atan2_poly(ls::detail::load(ys), ls::detail::load(xs));
    for (std::size_t k = 0; k < W; ++k) {
      const float r = ls::detail::atan2_poly(ys[k], xs[k]);
      ASSERT_TRUE(ls::test::same_bits(r, lanes[k])) << "lane " << k << ": atan2(" << ys[k] << ", " << xs[k] << ")";
      const double err = std::abs(static_cast<double>(r) - std::atan2(static_cast<double>(ys[k]), static_cast<double>(xs[k])));
      worst = std::max(worst, err);
      ASSERT_LE(err, 3e-7) << "atan2(" << ys[k] << ", " << xs[k] << ") = " << r;
    }
  }
  std::printf("[ measured ] atan2_poly: max error %.3g rad over 2e6 random arguments\n", worst);
  for (float y : {0.0f, -0.0f})
    for (float x : {0.0f, -0.0f, 1.0f, -1.0f, 1e-40f, -1e30f})
      EXPECT_TRUE(ls::test::same_bits(ls::detail::atan2_poly(y, x), std::atan2(y, x))) << "atan2(" << y << ", " << x << ")";
  EXPECT_NEAR(ls::detail::atan2_poly(1.0f, 0.0f), std::atan2(1.0, 0.0), 1.2e-7);
  EXPECT_NEAR(ls::detail::atan2_poly(-3e38f, -0.0f), std::atan2(-3e38, -0.0), 1.2e-7);
  EXPECT_NEAR(ls::detail::atan2_poly(std::numeric_limits<float>::denorm_min(), -1.0f), std::atan2(0.0, -1.0), 2.4e-7);
}

}  // namespace
