// SPDX-License-Identifier: MIT
// The AVX quadrilinear kernel (backend/reconstruct.hpp, LIGHTSLAB_QUAD_AVX) against the generic
// fetch path, bit for bit. This suite is compiled with -mavx2 -mfma -mf16c (tests/CMakeLists.txt),
// the rest of the tests without: so the kernel is tested whatever the build's own flags.
#include <cstring>
#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include <lightslab/backend/cpu.hpp>
#include <lightslab/backend/reconstruct.hpp>
#include <lightslab/backend/vq.hpp>
#include <lightslab/sample/covered.hpp>
#include <lightslab/sample/direction3.hpp>
#include <lightslab/sample/ray4.hpp>
#include <lightslab/sample/reflection.hpp>
#include <lightslab/sample/rgb.hpp>
#include <lightslab/sample/texcoord2.hpp>

#include "archetypes.hpp"
#include "block_paths.hpp"
#include "random.hpp"

namespace ls = lightslab;

#if !defined(LIGHTSLAB_QUAD_AVX) || !defined(__F16C__)
#error "tests/simd must be compiled with AVX, FMA and F16C"
#endif
#if defined(__AVX512F__)  // lightslab_simd512_tests: the batch setup in 16 lanes
static_assert(ls::detail::block_lanes == 16);
#else
static_assert(ls::detail::block_lanes == 8);
#endif

static_assert(ls::detail::has_quad_kernel<ls::TexCoord2<float>> && ls::detail::has_quad_kernel<ls::TexCoord2<ls::Half>> &&
              ls::detail::has_quad_kernel<ls::Ray4<float>> && ls::detail::has_quad_kernel<ls::Ray4<ls::Half>> &&
              ls::detail::has_quad_kernel<ls::Covered<ls::Direction3<ls::Half>>> &&
              ls::detail::has_quad_kernel<ls::Covered<ls::Direction3<float>>>);
static_assert(!ls::detail::has_quad_kernel<ls::Covered<ls::TexCoord2<ls::Half>>> &&
                  ls::detail::has_padded_quad_kernel<ls::Covered<ls::TexCoord2<ls::Half>>>,
              "a covered coordinate code: 3 channels, read as four lanes from padded storage");
static_assert(ls::detail::has_padded_quad_kernel<ls::Rgb<ls::Half>> && ls::detail::has_padded_quad_kernel<ls::Rgb<float>> &&
              ls::detail::has_padded_quad_kernel<ls::Rgb<ls::Unorm8>>);
static_assert(ls::detail::PadsOneSample<ls::PaperVq::storage<ls::Rgb<ls::Half>, 4>> &&
              ls::detail::PadsOneSample<ls::Cpu<>::storage<ls::Rgb<ls::Half>, 4>> &&
              !ls::detail::PadsOneSample<ls::test::detail::NamedFetchOnlyStorage<ls::Rgb<ls::Half>, 4>>,
              "Cpu's grid and Vq's codebook are padded for the 3-channel kernel");
static_assert(ls::detail::uses_quad_kernel<ls::Rgb<ls::Half>, ls::Cpu<>::storage<ls::Rgb<ls::Half>, 4>> &&
              !ls::detail::uses_quad_kernel<ls::Rgb<ls::Half>, ls::test::detail::NamedFetchOnlyStorage<ls::Rgb<ls::Half>, 4>> &&
              ls::detail::uses_quad_kernel<ls::TexCoord2<ls::Half>, ls::test::detail::NamedFetchOnlyStorage<ls::TexCoord2<ls::Half>, 4>>);
static_assert(ls::detail::has_quad_kernel<ls::TexCoord2<ls::Unorm8>> && ls::detail::has_quad_kernel<ls::Ray4<ls::Unorm16>> &&
                  ls::detail::has_quad_kernel<ls::Covered<ls::Direction3<ls::Unorm16>>>,
              "unorm lanes: converted (code / max, then 2 f - 1 where signed) in the loads");
// the 5-channel kernel (the reflection code): eight-lane loads, so padded storages only
static_assert(ls::detail::uses_quad_kernel5<ls::Covered<ls::Reflection<ls::Half>>,
                                            ls::Cpu<>::storage<ls::Covered<ls::Reflection<ls::Half>>, 4>> &&
              ls::detail::uses_quad_kernel5<ls::Covered<ls::Reflection<float>>,
                                            ls::PaperVq::storage<ls::Covered<ls::Reflection<float>>, 4>> &&
              !ls::detail::uses_quad_kernel5<ls::Covered<ls::Reflection<ls::Half>>,
                                             ls::test::detail::NamedFetchOnlyStorage<ls::Covered<ls::Reflection<ls::Half>>, 4>> &&
              ls::detail::uses_quad_kernel5<ls::Covered<ls::Reflection<ls::Unorm8>>,
                                            ls::Cpu<>::storage<ls::Covered<ls::Reflection<ls::Unorm8>>, 4>>);

namespace {

bool cpu_has_kernel_isa() {
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("f16c");
}

template <class S>
class QuadKernel : public ::testing::Test {};
using KernelSamples = ::testing::Types<ls::TexCoord2<float>, ls::TexCoord2<ls::Half>, ls::Ray4<float>, ls::Ray4<ls::Half>,
                                       ls::Covered<ls::Direction3<float>>, ls::Covered<ls::Direction3<ls::Half>>>;
TYPED_TEST_SUITE(QuadKernel, KernelSamples);

/// Dense (kernel) and fetch-only (nested, generic) samplers over the same samples agree bit for
/// bit at random positions in and around the grid, through both the per-position and the block
/// entry points, for ordinary extents and for extents of 1 in each dimension.
template <class S>
void expect_dense_bit_identical_to_fetch_path() {
  using T = ls::sample_traits<S>;
  constexpr std::size_t N = T::channels;
  ls::test::Rng rng("quad_kernel_bits");
  const std::vector<ls::Extents<4>> shapes = {{7, 5, 4, 6}, {2, 2, 2, 2}, {5, 1, 3, 2}, {4, 3, 1, 1}, {1, 4, 3, 2}};
  std::size_t compared = 0, kernel_shapes = 0;
  for (const auto& e : shapes) {
    ls::Cpu<ls::ImageMajor>::storage<S, 4> dense(e);
    std::vector<S> samples(dense.size());
    for (auto& s : samples) {
      ls::Accum<N> a;
      for (auto& c : a) c = rng.uniformf(-3.0f, 3.0f);
      s = T::store(a);
    }
    std::memcpy(static_cast<void*>(dense.data()), samples.data(), samples.size() * sizeof(S));
    const ls::test::detail::NamedFetchOnlyStorage<S, 4> fetch(e, samples);
    const auto kernel = ls::make_sampler(dense, ls::Linear{});
    const auto generic = ls::make_sampler(fetch, ls::Linear{});
    if (e[0] > 1) ++kernel_shapes;  // the kernel needs an upper dimension-0 neighbour
    using Sampler = decltype(kernel);
    for (int block = 0; block < 200; ++block) {
      float g[4][ls::detail::block_lanes];
      for (std::size_t k = 0; k < ls::detail::block_lanes; ++k)
        for (std::size_t d = 0; d < 4; ++d)
          g[d][k] = rng.uniformf(-0.5f, static_cast<float>(e[d]) - 0.5f);
      typename Sampler::TapBlock taps;
      kernel.taps(g, taps);
      for (std::size_t k = 0; k < ls::detail::block_lanes; ++k) {
        const glm::vec4 p(g[0][k], g[1][k], g[2][k], g[3][k]);
        const auto want = generic(p);
        const auto direct = kernel(p);
        const auto blocked = kernel(taps, k);
        ASSERT_EQ(std::memcmp(&want, &direct, sizeof want), 0) << "at grid position " << p.x << "," << p.y << "," << p.z << "," << p.w;
        ASSERT_EQ(std::memcmp(&want, &blocked, sizeof want), 0) << "block lane " << k;
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, shapes.size() * 200 * ls::detail::block_lanes);
  EXPECT_EQ(kernel_shapes, 4u);
}
TYPED_TEST(QuadKernel, BitIdenticalToFetchPath) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  expect_dense_bit_identical_to_fetch_path<TypeParam>();
}

/// Gathered corners (Vq storage: corner addresses into the codebook, each dimension-0 pair
/// loaded from two places) give the same bits as the fetch path too.
template <class S>
void expect_vq_corners_bit_identical_to_fetch_path() {
  using T = ls::sample_traits<S>;
  constexpr std::size_t N = T::channels;
  ls::test::Rng rng("quad_kernel_vq");
  for (const ls::Extents<4> e : {ls::Extents<4>{7, 5, 4, 6}, ls::Extents<4>{4, 1, 3, 2}}) {
    ls::PaperVq::storage<S, 4> vq(e, 23);
    std::vector<S> block(16);
    for (std::size_t k = 0; k < 23; ++k) {
      for (auto& smp : block) {
        ls::Accum<N> a;
        for (auto& c : a) c = rng.uniformf(-3.0f, 3.0f);
        smp = T::store(a);
      }
      vq.set_codeword(k, block);
    }
    for (auto& i : vq.indices()) i = static_cast<std::uint16_t>(rng.integer<std::size_t>(0, 22));
    const auto dense = ls::decompress_storage(vq);
    std::vector<S> samples(dense.data(), dense.data() + dense.size());
    const ls::test::detail::NamedFetchOnlyStorage<S, 4> fetch(e, samples);
    const auto kernel = ls::make_sampler(vq, ls::Linear{});
    const auto generic = ls::make_sampler(fetch, ls::Linear{});
    for (int n = 0; n < 1000; ++n) {
      glm::vec4 p;
      for (int d = 0; d < 4; ++d) p[d] = rng.uniformf(-0.5f, static_cast<float>(e[static_cast<std::size_t>(d)]) - 0.5f);
      const auto want = generic(p), got = kernel(p);
      ASSERT_EQ(std::memcmp(&want, &got, sizeof want), 0) << "at " << p.x << "," << p.y << "," << p.z << "," << p.w;
    }
  }
}
TYPED_TEST(QuadKernel, VqCornersBitIdenticalToFetchPath) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  expect_vq_corners_bit_identical_to_fetch_path<TypeParam>();
}

/// Unorm samples in the kernels (2, 4, covered 3 channels): the loads convert lane by lane as
/// VectorSampleTraits::load does (code / max, then 2 f - 1 for signed channels, coverage not),
/// the same bits as the fetch path for dense and Vq storage.
template <class S>
class UnormQuadKernel : public ::testing::Test {};
using UnormKernelSamples = ::testing::Types<ls::TexCoord2<ls::Unorm8>, ls::Ray4<ls::Unorm16>,
                                            ls::Covered<ls::Direction3<ls::Unorm16>>, ls::Covered<ls::Direction3<ls::Unorm8>>>;
TYPED_TEST_SUITE(UnormQuadKernel, UnormKernelSamples);
TYPED_TEST(UnormQuadKernel, DenseBitIdenticalToFetchPath) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  expect_dense_bit_identical_to_fetch_path<TypeParam>();
}
TYPED_TEST(UnormQuadKernel, VqCornersBitIdenticalToFetchPath) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  expect_vq_corners_bit_identical_to_fetch_path<TypeParam>();
}

/// Vq's block corner addressing with this suite's lanes (8 with AVX2: the 256-bit index gather;
/// 16 in the AVX-512 build), as tests/unit checks it with 4.
TEST(QuadKernelBlock, VqCornerBlockIsCornersBitForBit) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  for (const ls::Extents<4> e : {ls::Extents<4>{7, 5, 4, 6}, ls::Extents<4>{2, 2, 2, 2}, ls::Extents<4>{1, 3, 1, 5},
                                 ls::Extents<4>{70, 5, 4, 6}, ls::Extents<4>{129, 2, 3, 1}}) {
    ls::test::expect_vq_corner_block_matches_corners<ls::Rgb<ls::Half>, std::uint16_t>(e, 37, "simd_vq_block_rgb16");
    ls::test::expect_vq_corner_block_matches_corners<ls::Covered<ls::Direction3<ls::Half>>, std::uint16_t>(
        e, 300, "simd_vq_block_dir16");
    ls::test::expect_vq_corner_block_matches_corners<ls::TexCoord2<float>, std::uint32_t>(e, 9, "simd_vq_block_tc32");
  }
}

/// Three raw channels, and the covered four of the reflection code: the kernels read each sample
/// as four lanes (eight for the reflection code; Cpu's grid and Vq's codebook keep a padding
/// sample after their last), with the same bits as the fetch path.
template <class S>
class PaddedQuadKernel : public ::testing::Test {};
using PaddedKernelSamples = ::testing::Types<ls::Rgb<ls::Half>, ls::Rgb<float>, ls::Direction3<ls::Half>,
                                             ls::Covered<ls::Reflection<ls::Half>>, ls::Covered<ls::Reflection<float>>,
                                             ls::Covered<ls::Ray4<ls::Half>>, ls::Covered<ls::TexCoord2<ls::Half>>,
                                             ls::Covered<ls::TexCoord2<float>>, ls::Rgb<ls::Unorm8>, ls::Direction3<ls::Unorm16>,
                                             ls::Covered<ls::Reflection<ls::Unorm8>>, ls::Covered<ls::TexCoord2<ls::Unorm16>>>;
TYPED_TEST_SUITE(PaddedQuadKernel, PaddedKernelSamples);
TYPED_TEST(PaddedQuadKernel, VqCornersBitIdenticalToFetchPath) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  expect_vq_corners_bit_identical_to_fetch_path<TypeParam>();
}
TYPED_TEST(PaddedQuadKernel, DenseBitIdenticalToFetchPath) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  expect_dense_bit_identical_to_fetch_path<TypeParam>();
}

/// The kernel reproduces a multilinear function exactly (to float rounding) in the interior,
/// like the generic path: an independent check that the corners are combined with the right weights.
TYPED_TEST(QuadKernel, ReproducesMultilinearFunctions) {
  if (!cpu_has_kernel_isa()) GTEST_SKIP() << "this CPU lacks AVX2/FMA/F16C";
  using S = TypeParam;
  using T = ls::sample_traits<S>;
  constexpr std::size_t N = T::channels;
  const ls::Extents<4> e{6, 5, 4, 3};
  ls::Cpu<ls::ImageMajor>::storage<S, 4> dense(e);
  // f_c(x) = (1 + c) * x0 / 8 - x1 / 4 + x2 * x3 / 16 + c / 2, multilinear; exact in half at the grid points.
  // Covered samples: coverage 1 everywhere, so the premultiplied channels are f itself.
  auto f = [](std::size_t c, float x0, float x1, float x2, float x3) {
    if (T::has_coverage && c == N - 1) return 1.0f;
    return (1.0f + static_cast<float>(c)) * x0 / 8.0f - x1 / 4.0f + x2 * x3 / 16.0f + static_cast<float>(c) / 2.0f;
  };
  for (std::uint32_t l = 0; l < e[3]; ++l)
    for (std::uint32_t k = 0; k < e[2]; ++k)
      for (std::uint32_t j = 0; j < e[1]; ++j)
        for (std::uint32_t i = 0; i < e[0]; ++i) {
          ls::Accum<N> a;
          for (std::size_t c = 0; c < N; ++c)
            a[c] = f(c, static_cast<float>(i), static_cast<float>(j), static_cast<float>(k), static_cast<float>(l));
          dense.store({i, j, k, l}, T::store(a));
        }
  const auto sampler = ls::make_sampler(dense, ls::Linear{});
  ls::test::Rng rng("quad_kernel_multilinear");
  float worst = 0.0f;
  for (int n = 0; n < 2000; ++n) {
    glm::vec4 p;
    for (int d = 0; d < 4; ++d) p[d] = rng.uniformf(0.0f, static_cast<float>(e[static_cast<std::size_t>(d)] - 1));
    const auto got = sampler(p);
    for (std::size_t c = 0; c < N; ++c) worst = std::max(worst, std::abs(got[c] - f(c, p.x, p.y, p.z, p.w)));
  }
  EXPECT_LT(worst, 2e-5f);
}

}  // namespace
