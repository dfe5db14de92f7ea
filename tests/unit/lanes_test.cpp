// SPDX-License-Identifier: MIT
// detail::sqrt_lanes and detail::madd (detail/simd.hpp), the building blocks of the loops over a
// packet's lanes (the tracer's arithmetic, the sphere's roots, the bakers' line setup): the
// square roots are std::sqrt's bit for bit (positive, zero, negative zero, subnormal, huge,
// infinite, NaN and negative inputs) at every count across the vector widths, and madd is fused
// exactly when the target has FMA; split_by_unit (pass 2's background/object lists) lists what a
// scalar loop does, in order, NaN in neither list. Also built into the AVX-512 suite.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include <lightslab/core/half.hpp>
#include <lightslab/core/unorm.hpp>
#include <lightslab/detail/simd.hpp>
#include <lightslab/sample/covered.hpp>
#include <lightslab/sample/direction3.hpp>

#include "support/random.hpp"

namespace {

template <class T>
std::vector<T> hard_values(lightslab::test::Rng& rng, std::size_t n) {
  using L = std::numeric_limits<T>;
  const T special[] = {T(0), -T(0), T(1), T(2), T(0.25), L::denorm_min(), L::min(), L::max(), L::infinity(),
                       -L::infinity(), L::quiet_NaN(), -T(1), -L::denorm_min(), T(1) + L::epsilon()};
  std::vector<T> v;
  for (std::size_t i = 0; i < n; ++i) {
    if (i % 3 == 0) v.push_back(special[(i / 3) % (sizeof special / sizeof special[0])]);
    else v.push_back(static_cast<T>(std::ldexp(rng.uniform(0.5, 1.0), static_cast<int>(rng.integer(-60, 60)))));
  }
  return v;
}

template <class T>
void expect_sqrt_lanes_is_std_sqrt(const char* name) {
  SCOPED_TRACE(name);
  using Bits = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
  lightslab::test::Rng rng(std::string("Lanes.SqrtLanesIsStdSqrt.") + name);
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (std::size_t n : {0u, 1u, 3u, 4u, 7u, 8u, 9u, 15u, 16u, 17u, 33u, 64u}) {
    const std::vector<T> in = hard_values<T>(rng, n);
    std::vector<T> out = in;
    lightslab::detail::sqrt_lanes(out.data(), n);
    for (std::size_t i = 0; i < n; ++i) {
      const T want = std::sqrt(in[i]);
      if (std::isnan(want)) {
        EXPECT_TRUE(std::isnan(out[i])) << "n " << n << " lane " << i << " input " << in[i];
      } else {
        EXPECT_EQ(std::bit_cast<Bits>(out[i]), std::bit_cast<Bits>(want)) << "n " << n << " lane " << i << " input " << in[i];
      }
    }
  }
}

}  // namespace

TEST(Lanes, SqrtLanesIsStdSqrtForFloat) { expect_sqrt_lanes_is_std_sqrt<float>("float"); }
TEST(Lanes, SqrtLanesIsStdSqrtForDouble) { expect_sqrt_lanes_is_std_sqrt<double>("double"); }

TEST(Lanes, MaddIsFusedExactlyWithFma) {
  // (1 + 2^-30)^2 - 1 - 2^-29 = 2^-60: a fused multiply-add keeps it, a rounded product loses it.
  const double a = 1.0 + 0x1p-30, c = -(1.0 + 0x1p-29);
  const float af = 1.0f + 0x1p-12f, cf = -(1.0f + 0x1p-11f);
#if defined(LIGHTSLAB_FMA)  // FMA3, or AVX-512F's own fused multiply-adds
  EXPECT_EQ(lightslab::detail::madd(a, a, c), 0x1p-60);
  EXPECT_EQ(lightslab::detail::madd(af, af, cf), 0x1p-24f);
#else
  EXPECT_EQ(lightslab::detail::madd(a, a, c), 0.0);
  EXPECT_EQ(lightslab::detail::madd(af, af, cf), 0.0f);
#endif
  EXPECT_EQ(lightslab::detail::madd(3.0, 4.0, 5.0), 17.0);
}

TEST(Lanes, SplitByUnitListsBelowOneAndAboveZeroInOrder) {
  // coverage-like values and the hard ones: 0, 1, just inside, outside, signed zero, NaN, inf
  const float special[] = {0.0f, 1.0f, 0.5f, -0.0f, 1e-30f, std::nextafter(1.0f, 0.0f), 1.5f, -0.25f,
                           std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                           -std::numeric_limits<float>::infinity(), std::numeric_limits<float>::denorm_min()};
  lightslab::test::Rng rng("Lanes.SplitByUnit");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (std::size_t n : {0u, 1u, 5u, 15u, 16u, 17u, 31u, 32u, 33u, 100u, 512u}) {
    for (int pattern = 0; pattern < 4; ++pattern) {
      std::vector<float> v(n);
      for (std::size_t i = 0; i < n; ++i) {
        if (pattern == 0) v[i] = special[i % (sizeof special / sizeof special[0])];
        else if (pattern == 1) v[i] = rng.integer(0, 2) == 0 ? 1.0f : static_cast<float>(rng.uniform(0.0, 1.0));
        else if (pattern == 2) v[i] = 1.0f;                                   // all object
        else v[i] = i % 37 < 20 ? 0.0f : (i % 37 < 30 ? 1.0f : 0.5f);       // runs
      }
      const std::uint32_t first = 1000u + static_cast<std::uint32_t>(n);
      std::vector<std::uint32_t> want_below, want_above;
      for (std::size_t i = 0; i < n; ++i) {
        if (v[i] < 1.0f) want_below.push_back(first + static_cast<std::uint32_t>(i));
        if (v[i] > 0.0f) want_above.push_back(first + static_cast<std::uint32_t>(i));
      }
      std::vector<std::uint32_t> below(n + lightslab::detail::split_slack), above(n + lightslab::detail::split_slack);
      std::size_t nb = 99, na = 99;
      lightslab::detail::split_by_unit(v.data(), n, first, below.data(), nb, above.data(), na);
      ASSERT_EQ(nb, want_below.size()) << "n " << n << " pattern " << pattern;
      ASSERT_EQ(na, want_above.size()) << "n " << n << " pattern " << pattern;
      for (std::size_t k = 0; k < nb; ++k) EXPECT_EQ(below[k], want_below[k]) << "n " << n << " k " << k;
      for (std::size_t k = 0; k < na; ++k) EXPECT_EQ(above[k], want_above[k]) << "n " << n << " k " << k;
    }
  }
}

#if defined(LIGHTSLAB_VECTOR_EXT)
namespace {
// load_soa<C> and store_aos<C> against the element loops, bit for bit (NaN payloads, signed
// zeros and denormals are data like any other), with a guard past the records.
template <std::size_t C>
void expect_soa_round_trip(lightslab::test::Rng& rng) {
  SCOPED_TRACE(::testing::Message() << "C " << C);
  namespace d = lightslab::detail;
  constexpr std::size_t W = d::block_lanes, N = C * W;
  std::uint32_t bits[N + 2];
  for (std::size_t k = 0; k < N + 2; ++k) bits[k] = static_cast<std::uint32_t>(rng.bits());
  bits[0] = 0x7fc01234u;  // a NaN with a payload
  bits[N - 1] = 0x80000000u;
  const std::uint32_t guard = bits[N];
  d::f32xN soa[C];
  d::load_soa<C>(bits, soa);
  for (std::size_t j = 0; j < C; ++j)
    for (std::size_t i = 0; i < W; ++i)
      EXPECT_EQ(std::bit_cast<std::uint32_t>(soa[j][i]), bits[C * i + j]) << "component " << j << " lane " << i;
  std::uint32_t back[N + 1];
  back[N] = 0xdeadbeefu;
  d::store_aos<C>(back, soa);
  for (std::size_t k = 0; k < N; ++k) EXPECT_EQ(back[k], bits[k]) << "float " << k;
  EXPECT_EQ(back[N], 0xdeadbeefu) << "store_aos wrote past its records";
  EXPECT_EQ(bits[N], guard);
}
template <std::size_t... C>
void expect_soa_round_trips(lightslab::test::Rng& rng, std::index_sequence<C...>) {
  (expect_soa_round_trip<C + 1>(rng), ...);
}
}  // namespace

TEST(Lanes, LoadSoaAndStoreAosMoveEveryFloatBitForBit) {
  lightslab::test::Rng rng("Lanes.LoadSoa");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int round = 0; round < 8; ++round) expect_soa_round_trips(rng, std::make_index_sequence<7>{});
}

TEST(Lanes, MaskBitsHasOneBitPerTrueLane) {
  namespace d = lightslab::detail;
  lightslab::test::Rng rng("Lanes.MaskBits");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int round = 0; round < 200; ++round) {
    d::i32xN m{};
    unsigned want = 0;
    for (std::size_t k = 0; k < d::block_lanes; ++k) {
      const bool on = round == 1 || (round > 1 && rng.integer(0, 1) == 1);
      m[k] = on ? -1 : 0;
      want |= (on ? 1u : 0u) << k;
    }
    EXPECT_EQ(d::mask_bits(m), want) << "round " << round;
  }
}
#endif

#if defined(LIGHTSLAB_VECTOR_EXT)
namespace {
template <class S>
void expect_decode_lanes_is_decode(const char* name) {
  SCOPED_TRACE(name);
  namespace ls = lightslab;
  using T = ls::sample_traits<ls::Covered<S>>;
  using A = ls::Accum<4>;
  constexpr std::size_t W = ls::detail::block_lanes;
  using L = std::numeric_limits<float>;
  ls::test::Rng rng(std::string("Lanes.DecodeLanes.") + name);
  SCOPED_TRACE(ls::test::seed_trace());
  const float zl = ls::sample_traits<S>::zero_length;
  // hard accumulators: uncovered, signed zero, NaN and infinite coverage, a denormal coverage
  // (its inverse overflows), a vector at and just above zero_length, zero, non-finite and
  // huge channels (their squares overflow)
  const A hard[] = {{0, 0, 1, 0},          {0.5f, 0, 0, -0.0f},        {1, 0, 0, L::quiet_NaN()},
                    {1, 0, 0, L::infinity()}, {1e-40f, 0, 0, 1e-40f}, {zl, 0, 0, 1},
                    {std::nextafter(zl, 1.0f), 0, 0, 1}, {0, 0, 0, 1}, {L::quiet_NaN(), 0, 0, 1},
                    {L::infinity(), 1, 0, 1}, {3e19f, -2e19f, 1e19f, 1}, {1, 2, 3, L::max()},
                    {-0.0f, -0.0f, -1e-30f, 0.25f}, {0.3f, -0.4f, 0.5f, 0.5f}};
  std::size_t compared = 0;
  for (int round = 0; round < 64; ++round) {
    A a[W];
    for (std::size_t k = 0; k < W; ++k) {
      if (round % 2 == 0 && rng.integer(0, 2) == 0) {
        a[k] = hard[rng.integer<std::size_t>(0, sizeof hard / sizeof hard[0] - 1)];
      } else {
        const float c = rng.integer(0, 3) == 0 ? 1.0f : rng.uniformf(0.0f, 1.0f);
        for (std::size_t j = 0; j < 3; ++j) a[k][j] = c * rng.uniformf(-1.0f, 1.0f);
        a[k][3] = c;
      }
    }
    const std::size_t m = 1 + static_cast<std::size_t>(round) % W;
    typename T::value_type out[W + 1];
    out[m].coverage = 42.0f;
    T::decode_lanes(a, m, out);
    EXPECT_EQ(out[m].coverage, 42.0f) << "decode_lanes wrote past m";
    for (std::size_t k = 0; k < m; ++k) {
      const auto want = T::decode(a[k]);
      for (int j = 0; j < 3; ++j)
        EXPECT_EQ(std::bit_cast<std::uint32_t>(out[k].value[j]), std::bit_cast<std::uint32_t>(want.value[j]))
            << "round " << round << " lane " << k << " channel " << j << " accum " << a[k][0] << " " << a[k][1] << " "
            << a[k][2] << " " << a[k][3];
      EXPECT_EQ(std::bit_cast<std::uint32_t>(out[k].coverage), std::bit_cast<std::uint32_t>(want.coverage))
          << "round " << round << " lane " << k;
      ++compared;
    }
  }
  EXPECT_GT(compared, 0u);
}
}  // namespace

TEST(Lanes, CoveredDirectionDecodeLanesIsDecode) {
  expect_decode_lanes_is_decode<lightslab::Direction3<lightslab::Half>>("Half");
  expect_decode_lanes_is_decode<lightslab::Direction3<float>>("float");
  expect_decode_lanes_is_decode<lightslab::Direction3<lightslab::Unorm8>>("Unorm8");
}
#endif

#if defined(LIGHTSLAB_VECTOR_EXT)
TEST(Lanes, PadRecordsCopiesTheLastRecordIntoTheRest) {
  namespace d = lightslab::detail;
  constexpr std::size_t W = d::block_lanes;
  lightslab::test::Rng rng("Lanes.PadRecords");
  SCOPED_TRACE(lightslab::test::seed_trace());
  auto check = [&]<std::size_t C>(std::integral_constant<std::size_t, C>) {
    for (std::size_t m = 1; m <= W; ++m) {
      std::uint32_t q[C * W], pad[C * W + 1];
      for (auto& x : q) x = static_cast<std::uint32_t>(rng.bits());
      pad[C * W] = 0xdeadbeefu;
      d::pad_records<C>(q, m, pad);
      for (std::size_t k = 0; k < W; ++k)
        for (std::size_t j = 0; j < C; ++j)
          ASSERT_EQ(pad[C * k + j], q[C * (k < m ? k : m - 1) + j]) << "C " << C << " m " << m << " record " << k;
      ASSERT_EQ(pad[C * W], 0xdeadbeefu) << "C " << C << " m " << m;
    }
  };
  check(std::integral_constant<std::size_t, 2>{});
  check(std::integral_constant<std::size_t, 3>{});
  check(std::integral_constant<std::size_t, 6>{});
}
#endif

#if defined(LIGHTSLAB_VECTOR_EXT)
TEST(Lanes, StoreBytesWritesEachLanesLowByte) {
  namespace d = lightslab::detail;
  lightslab::test::Rng rng("Lanes.StoreBytes");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int round = 0; round < 50; ++round) {
    d::i32xN v;
    for (std::size_t k = 0; k < d::block_lanes; ++k) v[k] = static_cast<std::int32_t>(rng.integer(0, 255));
    unsigned char out[d::block_lanes + 1];
    out[d::block_lanes] = 0xA5;
    d::store_bytes(out, v);
    for (std::size_t k = 0; k < d::block_lanes; ++k) EXPECT_EQ(out[k], static_cast<unsigned char>(v[k])) << "lane " << k;
    EXPECT_EQ(out[d::block_lanes], 0xA5) << "store_bytes wrote past its lanes";
  }
}
#endif
