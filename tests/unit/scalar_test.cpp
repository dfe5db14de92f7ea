// SPDX-License-Identifier: MIT
// Storage scalars (core/half.hpp, core/unorm.hpp, core/scalar.hpp) against independent references:
//  - Unorm8/Unorm16: every code round-trips exactly; every float in [0, 1] encodes to a nearest
//    code and decodes within max_error; values outside [0, 1] clamp, NaN encodes as 0.
//  - Half: conversion from float is compared, around every one of the 2^16 binary16 values, with a
//    reference rounding written here in double arithmetic (nearest, ties to even, overflow to
//    infinity from 65520 up, subnormals kept, NaN stays NaN); conversion to float is exact.
//  - constant evaluation gives the same bits as run time.
//  - Direction3 over normalized scalars stores (d + 1) / 2, and a unit direction survives the
//    round trip within the documented step.
#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <lightslab/core/half.hpp>
#include <lightslab/core/scalar.hpp>
#include <lightslab/core/unorm.hpp>
#include <lightslab/sample/direction3.hpp>

#include "support/random.hpp"
#include "support/types.hpp"

namespace ls = lightslab;
using lightslab::test::Rng;

namespace {

// ---- an independent binary16 model ------------------------------------------------------------

/// Value of the binary16 with bits h (finite h only): (-1)^s * m * 2^(e - 25) with the implicit
/// bit, or m * 2^-24 for e = 0. With e = 31, m = 0 the formula gives 2^16, which is exactly where
/// rounding to nearest-even sends a value to infinity; the reference below relies on that.
double half_value(std::uint16_t h) {
  const int e = (h >> 10) & 31;
  const int m = h & 1023;
  const double mag = e == 0 ? std::ldexp(m, -24) : std::ldexp(1024 + m, e - 25);
  return (h & 0x8000u) ? -mag : mag;
}

bool half_is_nan(std::uint16_t h) { return (h & 0x7c00u) == 0x7c00u && (h & 0x03ffu) != 0; }

/// Nearest binary16 (ties to even) of a non-NaN float, by search over the ordered magnitudes.
std::uint16_t reference_half_bits(float f) {
  const std::uint16_t sign = std::signbit(f) ? 0x8000u : 0u;
  const double a = std::abs(static_cast<double>(f));
  if (a >= 65536.0) return sign | 0x7c00u;  // beyond the last "value" 0x7c00 stands for
  // largest lo in [0, 0x7bff] with value(lo) <= a; magnitudes grow with the bits.
  std::uint32_t lo = 0, hi = 0x7bff;
  while (lo < hi) {
    const std::uint32_t mid = (lo + hi + 1) / 2;
    if (half_value(static_cast<std::uint16_t>(mid)) <= a) lo = mid;
    else hi = mid - 1;
  }
  const std::uint32_t up = lo + 1;  // value(up) > a, up <= 0x7c00
  const double dlo = a - half_value(static_cast<std::uint16_t>(lo));
  const double dup = half_value(static_cast<std::uint16_t>(up)) - a;
  std::uint32_t r;
  if (dlo < dup) r = lo;
  else if (dup < dlo) r = up;
  else r = (lo % 2 == 0) ? lo : up;  // tie: even mantissa
  return static_cast<std::uint16_t>(sign | r);
}

/// Floats around the binary16 value with bits h: the value, its float neighbours, the midpoint to
/// the next binary16 up and the midpoint's neighbours, and the quarter points.
std::vector<float> probes_around(std::uint16_t h) {
  const double v = half_value(h);
  const double w = half_value(static_cast<std::uint16_t>(h + 1));
  const auto fv = static_cast<float>(v);
  const double mid = 0.5 * (v + w);
  const auto fm = static_cast<float>(mid);
  EXPECT_EQ(static_cast<double>(fv), v);
  EXPECT_EQ(static_cast<double>(fm), mid) << "midpoints of binary16 values are floats";
  const float inf = std::numeric_limits<float>::infinity();
  return {fv,
          std::nextafter(fv, inf),
          std::nextafter(fv, -inf),
          fm,
          std::nextafter(fm, inf),
          std::nextafter(fm, -inf),
          static_cast<float>(v + 0.25 * (w - v)),
          static_cast<float>(v + 0.75 * (w - v))};
}

std::string hex(std::uint32_t x) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%04x", x);
  return buf;
}

}  // namespace

// ============================================================================= Half

TEST(Half, ReferenceModelSanity) {
  // The reference itself, on values anyone can check by hand.
  EXPECT_EQ(half_value(0x3c00), 1.0);
  EXPECT_EQ(half_value(0x7bff), 65504.0);
  EXPECT_EQ(half_value(0x0001), std::ldexp(1.0, -24));
  EXPECT_EQ(half_value(0x0400), std::ldexp(1.0, -14));
  EXPECT_EQ(half_value(0xc000), -2.0);
  EXPECT_EQ(reference_half_bits(1.0f), 0x3c00);
  EXPECT_EQ(reference_half_bits(65520.0f), 0x7c00);
  EXPECT_EQ(reference_half_bits(std::nextafter(65520.0f, 0.0f)), 0x7bff);
  EXPECT_EQ(reference_half_bits(std::ldexp(1.0f, -25)), 0x0000);        // tie 0 | 1 -> 0
  EXPECT_EQ(reference_half_bits(3.0f * std::ldexp(1.0f, -25)), 0x0002);  // tie 1 | 2 -> 2
}

TEST(Half, ToFloatIsExactForEveryCode) {
  for (std::uint32_t b = 0; b <= 0xffff; ++b) {
    const auto h = static_cast<std::uint16_t>(b);
    const float rt = ls::half_bits_to_float(h);
    const float ct = ls::detail::half_bits_to_float_portable(h);
    if (half_is_nan(h)) {
      ASSERT_TRUE(std::isnan(rt)) << hex(b);
      ASSERT_TRUE(std::isnan(ct)) << hex(b);
      ASSERT_EQ(std::signbit(rt), (b & 0x8000u) != 0) << hex(b);
      continue;
    }
    if ((h & 0x7fffu) == 0x7c00u) {
      ASSERT_TRUE(std::isinf(rt) && std::isinf(ct)) << hex(b);
      ASSERT_EQ(std::signbit(rt), (b & 0x8000u) != 0) << hex(b);
      continue;
    }
    ASSERT_EQ(static_cast<double>(rt), half_value(h)) << hex(b);
    ASSERT_EQ(std::bit_cast<std::uint32_t>(ct), std::bit_cast<std::uint32_t>(rt)) << hex(b);  // -0 too
  }
}

TEST(Half, EveryCodeRoundTripsThroughFloat) {
  for (std::uint32_t b = 0; b <= 0xffff; ++b) {
    const auto h = static_cast<std::uint16_t>(b);
    const std::uint16_t back = ls::float_to_half_bits(ls::half_bits_to_float(h));
    if (half_is_nan(h)) {
      ASSERT_TRUE(half_is_nan(back)) << hex(b) << " -> " << hex(back);
    } else {
      ASSERT_EQ(back, h) << hex(b);
    }
  }
}

// Both the run-time conversion (F16C where compiled for it) and the portable one that constant
// evaluation uses, against the reference, in the neighbourhood of every finite binary16.
TEST(Half, FromFloatRoundsToNearestEvenAroundEveryCode) {
  std::size_t checked = 0;
  for (std::uint32_t b = 0; b <= 0x7bff; ++b) {
    for (const float p : probes_around(static_cast<std::uint16_t>(b))) {
      for (const float x : {p, -p}) {
        const std::uint16_t want = reference_half_bits(x);
        const std::uint16_t got = ls::float_to_half_bits(x);
        const std::uint16_t portable = ls::detail::float_to_half_bits_portable(x);
        ASSERT_EQ(got, want) << "x = " << x << " (float bits " << hex(std::bit_cast<std::uint32_t>(x)) << ")";
        ASSERT_EQ(portable, want) << "x = " << x << " (float bits " << hex(std::bit_cast<std::uint32_t>(x))
                                  << ")";
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 400'000u);
}

TEST(Half, FromFloatRandomFloatsOfEveryMagnitude) {
  Rng rng("Half.FromFloatRandomFloatsOfEveryMagnitude");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int i = 0; i < 200'000; ++i) {
    // uniform over float bit patterns of finite values: every exponent equally likely
    const auto bits = static_cast<std::uint32_t>(rng.bits());
    const float x = std::bit_cast<float>(bits);
    if (!std::isfinite(x)) continue;
    ASSERT_EQ(ls::float_to_half_bits(x), reference_half_bits(x)) << "float bits " << hex(bits);
    ASSERT_EQ(ls::detail::float_to_half_bits_portable(x), reference_half_bits(x)) << "float bits " << hex(bits);
  }
}

TEST(Half, OverflowSpecialsAndSubnormals) {
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_EQ(ls::float_to_half_bits(65504.0f), 0x7bff);
  EXPECT_EQ(ls::float_to_half_bits(std::nextafter(65520.0f, 0.0f)), 0x7bff);
  EXPECT_EQ(ls::float_to_half_bits(65520.0f), 0x7c00) << "65520 is the tie 65504 | inf: even is inf";
  EXPECT_EQ(ls::float_to_half_bits(-65520.0f), 0xfc00);
  EXPECT_EQ(ls::float_to_half_bits(1e10f), 0x7c00);
  EXPECT_EQ(ls::float_to_half_bits(std::numeric_limits<float>::max()), 0x7c00);
  EXPECT_EQ(ls::float_to_half_bits(inf), 0x7c00);
  EXPECT_EQ(ls::float_to_half_bits(-inf), 0xfc00);
  EXPECT_EQ(ls::float_to_half_bits(0.0f), 0x0000);
  EXPECT_EQ(ls::float_to_half_bits(-0.0f), 0x8000);
  EXPECT_EQ(ls::float_to_half_bits(std::numeric_limits<float>::denorm_min()), 0x0000);
  EXPECT_EQ(ls::float_to_half_bits(std::ldexp(1.0f, -24)), 0x0001) << "smallest subnormal half";
  EXPECT_EQ(ls::float_to_half_bits(std::ldexp(1023.0f, -24)), 0x03ff) << "largest subnormal half";
  EXPECT_EQ(ls::float_to_half_bits(std::ldexp(1.0f, -14)), 0x0400) << "smallest normal half";
  EXPECT_EQ(ls::float_to_half_bits(std::ldexp(2047.0f, -25)), 0x0400) << "subnormal tie rounds up to even normal";

  // NaN stays NaN, whatever its payload and sign (quiet, signalling, tiny payload that a
  // truncating conversion would turn into infinity).
  for (const std::uint32_t nan_bits : {0x7fc00000u, 0xffc00000u, 0x7f800001u, 0x7fa00000u, 0xff800001u, 0x7fffffffu}) {
    const float nan = std::bit_cast<float>(nan_bits);
    for (const std::uint16_t h : {ls::float_to_half_bits(nan), ls::detail::float_to_half_bits_portable(nan)}) {
      EXPECT_TRUE(half_is_nan(h)) << hex(nan_bits) << " -> " << hex(h);
      EXPECT_EQ((h & 0x8000u) != 0, (nan_bits & 0x80000000u) != 0) << hex(nan_bits);
    }
  }
}

TEST(Half, MaxErrorBoundsTheRoundTripOverTheFiniteRange) {
  Rng rng("Half.MaxErrorBoundsTheRoundTripOverTheFiniteRange");
  SCOPED_TRACE(lightslab::test::seed_trace());
  using Tr = ls::scalar_traits<ls::Half>;
  for (int i = 0; i < 200'000; ++i) {
    // log-uniform magnitudes from deep in the subnormal range up to just below the overflow point
    const double mag = std::exp2(rng.uniform(-30.0, std::log2(65519.0)));
    const auto x = static_cast<float>(rng.coin() ? -mag : mag);
    const float back = Tr::to_float(Tr::from_float(x));
    ASSERT_LE(std::abs(static_cast<double>(back) - x), Tr::max_error(x)) << "x = " << x;
  }
  EXPECT_FLOAT_EQ(Tr::max_error(1.0f), std::ldexp(1.0f, -11));
  EXPECT_FLOAT_EQ(Tr::max_error(0.0f), std::ldexp(1.0f, -25));
}

TEST(Half, StructIsItsBits) {
  EXPECT_EQ(ls::Half(1.5f).bits, 0x3e00);
  EXPECT_EQ(static_cast<float>(ls::Half::from_bits(0xc100)), -2.5f);
  EXPECT_EQ(ls::Half(0.0f), ls::Half(0.0f));
  EXPECT_NE(ls::Half(0.0f), ls::Half(-0.0f)) << "equality is bitwise";
  const ls::Half nan = ls::Half::from_bits(0x7e00);
  EXPECT_EQ(nan, nan) << "equality is bitwise, so Half is regular even for NaN";
  EXPECT_EQ(ls::Half{}.bits, 0);
}

// ---- constant evaluation ------------------------------------------------------------------------

namespace {
constexpr std::array<float, 14> k_half_inputs = {1.0f,        -2.5f,         65504.0f,     65520.0f,     65519.0f,
                                                 6.1035156e-5f, 5.9604645e-8f, 2.9802322e-8f, 8.9406967e-8f, 0.1f,
                                                 -0.0f,       1e-10f,        3.14159265f,  1e6f};
constexpr auto k_half_ct = [] {
  std::array<std::uint16_t, k_half_inputs.size()> r{};
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = ls::float_to_half_bits(k_half_inputs[i]);
  return r;
}();
constexpr auto k_half_back_ct = [] {
  std::array<float, k_half_inputs.size()> r{};
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = ls::half_bits_to_float(k_half_ct[i]);
  return r;
}();

static_assert(ls::float_to_half_bits(1.0f) == 0x3c00);
static_assert(ls::float_to_half_bits(-2.0f) == 0xc000);
static_assert(ls::float_to_half_bits(65504.0f) == 0x7bff);
static_assert(ls::float_to_half_bits(65520.0f) == 0x7c00);
static_assert(ls::float_to_half_bits(5.9604644775390625e-8f) == 0x0001);
static_assert(ls::float_to_half_bits(2.98023223876953125e-8f) == 0x0000);  // tie -> even 0
static_assert(ls::float_to_half_bits(8.94069671630859375e-8f) == 0x0002);  // tie 1|2 -> 2
static_assert(ls::float_to_half_bits(1.00048828125f) == 0x3c00);           // tie 1|1+2^-10 -> 1
static_assert(ls::float_to_half_bits(1.00146484375f) == 0x3c02);           // tie 1+2^-10|1+2^-9 -> even
static_assert(ls::half_bits_to_float(0x7bff) == 65504.0f);
static_assert(ls::half_bits_to_float(0x0001) == 5.9604644775390625e-8f);
static_assert(ls::half_bits_to_float(0x3555) == 0.333251953125f);
static_assert(ls::Half(0.5f).bits == 0x3800);
static_assert(ls::Unorm8(0.5f).code == 128);   // 127.5 rounds up
static_assert(ls::Unorm8(1.0f).code == 255 && ls::Unorm8(-1.0f).code == 0 && ls::Unorm8(2.0f).code == 255);
static_assert(static_cast<float>(ls::Unorm8::from_code(255)) == 1.0f);
static_assert(static_cast<float>(ls::Unorm16::from_code(0)) == 0.0f);
static_assert(ls::Unorm16(1.0f / 65535.0f).code == 1);
static_assert(ls::scalar_traits<float>::max_error(1.0f) == 0.0f);
}  // namespace

TEST(Half, ConstantEvaluationMatchesRunTime) {
  for (std::size_t i = 0; i < k_half_inputs.size(); ++i) {
    volatile float in = k_half_inputs[i];  // keeps the run-time call at run time
    const float x = in;
    const std::uint16_t rt = ls::float_to_half_bits(x);
    EXPECT_EQ(rt, k_half_ct[i]) << "x = " << x;
    EXPECT_EQ(rt, reference_half_bits(x)) << "x = " << x;
    volatile std::uint16_t hb = k_half_ct[i];
    EXPECT_EQ(std::bit_cast<std::uint32_t>(ls::half_bits_to_float(hb)), std::bit_cast<std::uint32_t>(k_half_back_ct[i]));
  }
}

// ============================================================================= Unorm

template <class U>
class UnormTest : public ::testing::Test {};
using Unorms = ::testing::Types<ls::Unorm8, ls::Unorm16>;
TYPED_TEST_SUITE(UnormTest, Unorms, lightslab::test::TypeNames);

TYPED_TEST(UnormTest, ConstantsAndTraits) {
  using U = TypeParam;
  constexpr int bits = sizeof(typename U::storage_type) * 8;
  EXPECT_EQ(U::max_code, (1u << bits) - 1u);
  EXPECT_FLOAT_EQ(U::step, static_cast<float>(1.0 / U::max_code));
  EXPECT_TRUE(ls::scalar_traits<U>::normalized);
  EXPECT_EQ(sizeof(U), sizeof(typename U::storage_type));
  EXPECT_FLOAT_EQ(ls::scalar_traits<U>::max_error(0.3f), 0.5f * U::step + std::numeric_limits<float>::epsilon());
}

TYPED_TEST(UnormTest, EveryCodeRoundTripsExactly) {
  using U = TypeParam;
  for (std::uint32_t c = 0; c <= U::max_code; ++c) {
    const U u = U::from_code(static_cast<typename U::storage_type>(c));
    const float f = static_cast<float>(u);
    // decode is c / max_code correctly rounded: within half an ulp of a value <= 1 (2^-25)
    ASSERT_LE(std::abs(static_cast<double>(f) - static_cast<double>(c) / U::max_code), std::ldexp(1.0, -25)) << c;
    ASSERT_EQ(U(f).code, c) << "code -> float -> code";
    ASSERT_EQ(ls::scalar_traits<U>::from_float(ls::scalar_traits<U>::to_float(u)), u);
  }
  EXPECT_EQ(static_cast<float>(U::from_code(0)), 0.0f);
  EXPECT_EQ(static_cast<float>(U::from_code(static_cast<typename U::storage_type>(U::max_code))), 1.0f);
}

// Every float in [0, 1] encodes to a nearest code (up to float rounding of x * max_code + 0.5,
// at most max_code * 2^-23 code units near a tie) and decodes within max_error.
TYPED_TEST(UnormTest, FloatsInUnitIntervalRoundTripWithinHalfAStep) {
  using U = TypeParam;
  Rng rng("UnormTest.FloatsInUnitIntervalRoundTripWithinHalfAStep." + lightslab::test::TypeName<U>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  const double max = U::max_code;
  const double tie_slack = max * std::ldexp(1.0, -23);
  auto check = [&](float x) {
    const U u(x);
    const double back = static_cast<float>(u);
    ASSERT_LE(std::abs(back - x), ls::scalar_traits<U>::max_error(x)) << "x = " << x << " code " << u.code;
    ASSERT_LE(std::abs(static_cast<double>(u.code) - x * max), 0.5 + tie_slack) << "x = " << x;
  };
  for (int i = 0; i < 200'000; ++i) check(rng.uniformf());
  // the hardest inputs: the decision points (k + 1/2) / max_code and their float neighbours
  for (std::uint32_t k = 0; k < U::max_code; ++k) {
    const auto mid = static_cast<float>((k + 0.5) / max);
    check(mid);
    check(std::nextafter(mid, 0.0f));
    check(std::nextafter(mid, 1.0f));
  }
  // tiny, subnormal, and values next to 1
  check(std::numeric_limits<float>::denorm_min());
  check(std::numeric_limits<float>::min());
  check(std::nextafter(1.0f, 0.0f));
}

TYPED_TEST(UnormTest, ClampsOutsideTheUnitIntervalAndNaNIsZero) {
  using U = TypeParam;
  const auto top = static_cast<typename U::storage_type>(U::max_code);
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_EQ(U(-0.25f).code, 0);
  EXPECT_EQ(U(-0.0f).code, 0);
  EXPECT_EQ(U(-inf).code, 0);
  EXPECT_EQ(U(-1e30f).code, 0);
  EXPECT_EQ(U(1.0f).code, top);
  EXPECT_EQ(U(1.5f).code, top);
  EXPECT_EQ(U(1e30f).code, top);
  EXPECT_EQ(U(inf).code, top);
  EXPECT_EQ(U(std::numeric_limits<float>::quiet_NaN()).code, 0);
  EXPECT_EQ(U(-std::numeric_limits<float>::quiet_NaN()).code, 0);
  EXPECT_EQ(U(std::bit_cast<float>(0x7f800001u)).code, 0) << "signalling NaN";
}

TYPED_TEST(UnormTest, ConstantEvaluationMatchesRunTime) {
  using U = TypeParam;
  static constexpr std::array<float, 9> in = {0.0f, 1.0f, 0.5f, 0.25f, 1.0f / 3.0f, 0.999f, -3.0f, 7.0f, 1e-6f};
  static constexpr auto ct = [] {
    std::array<typename U::storage_type, in.size()> r{};
    for (std::size_t i = 0; i < in.size(); ++i) r[i] = U(in[i]).code;
    return r;
  }();
  static constexpr auto ct_back = [] {
    std::array<float, in.size()> r{};
    for (std::size_t i = 0; i < in.size(); ++i) r[i] = static_cast<float>(U::from_code(ct[i]));
    return r;
  }();
  for (std::size_t i = 0; i < in.size(); ++i) {
    volatile float v = in[i];
    const U u{static_cast<float>(v)};
    EXPECT_EQ(u.code, ct[i]) << in[i];
    EXPECT_EQ(std::bit_cast<std::uint32_t>(static_cast<float>(u)), std::bit_cast<std::uint32_t>(ct_back[i]));
  }
}

// ============================================================================= float

TEST(FloatScalar, IsTheIdentity) {
  using Tr = ls::scalar_traits<float>;
  Rng rng("FloatScalar.IsTheIdentity");
  SCOPED_TRACE(lightslab::test::seed_trace());
  EXPECT_FALSE(Tr::normalized);
  for (int i = 0; i < 10'000; ++i) {
    const float x = std::bit_cast<float>(static_cast<std::uint32_t>(rng.bits()));
    const float back = Tr::to_float(Tr::from_float(x));
    ASSERT_EQ(std::bit_cast<std::uint32_t>(back), std::bit_cast<std::uint32_t>(x));
  }
}

// ============================================================================= Direction3 coding

namespace {
glm::dvec3 random_unit(Rng& rng) {
  for (;;) {
    const glm::dvec3 v{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
    const double l = glm::length(v);
    if (l > 0.1 && l <= 1.0) return v / l;
  }
}
}  // namespace

template <class T>
class Direction3Coding : public ::testing::Test {};
TYPED_TEST_SUITE(Direction3Coding, lightslab::test::Scalars, lightslab::test::TypeNames);

// Normalized scalars hold each component c of [-1, 1] as (c + 1) / 2 (the paper's colour coding
// of directions): the stored code is a nearest code of (c + 1) / 2, computed here in double.
template <class U>
class Direction3UnormCoding : public ::testing::Test {};
TYPED_TEST_SUITE(Direction3UnormCoding, Unorms, lightslab::test::TypeNames);

TYPED_TEST(Direction3UnormCoding, StoresHalfOfDPlusOne) {
  using T = TypeParam;
  Rng rng("Direction3UnormCoding.StoresHalfOfDPlusOne." + lightslab::test::TypeName<T>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  using Tr = ls::sample_traits<ls::Direction3<T>>;
  const double max = T::max_code;
  for (int i = 0; i < 20'000; ++i) {
    const glm::vec3 d(random_unit(rng));
    const ls::Direction3<T> s = Tr::encode(d);
    const std::array<std::uint32_t, 3> code = {s.x.code, s.y.code, s.z.code};
    for (int k = 0; k < 3; ++k) {
      const double want = (static_cast<double>(d[k]) + 1.0) / 2.0 * max;
      ASSERT_LE(std::abs(code[k] - want), 0.5 + max * std::ldexp(1.0, -22))
          << "component " << k << " of " << d.x << ", " << d.y << ", " << d.z;
    }
  }
  // the corners of the colour cube
  EXPECT_EQ(Tr::encode({1.0f, 0.0f, -1.0f}).x.code, T::max_code);
  EXPECT_EQ(Tr::encode({1.0f, 0.0f, -1.0f}).z.code, 0u);
}

// A unit direction decodes within the documented step: each loaded component within
// sample_traits::max_error (twice the scalar's, for the (c + 1) / 2 coding), so the raw vector is
// within e = sqrt(3) * max_error of d, and renormalizing moves a vector within e of a unit vector
// by at most 2e (|v/|v| - d| <= |v/|v| - v| + |v - d| = ||v| - 1| + |v - d| <= 2 |v - d|).
TYPED_TEST(Direction3Coding, RoundTripWithinTheStep) {
  using T = TypeParam;
  using Tr = ls::sample_traits<ls::Direction3<T>>;
  Rng rng("Direction3Coding.RoundTripWithinTheStep." + lightslab::test::TypeName<T>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  double worst = 0.0;
  for (int i = 0; i < 20'000; ++i) {
    const glm::dvec3 dd = random_unit(rng);
    const glm::vec3 d(dd);
    const auto acc = Tr::load(Tr::encode(d));
    double e2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double err = std::abs(acc[k] - dd[k]);
      ASSERT_LE(err, Tr::max_error(d[k]) + 1e-7) << "component " << k;  // + float rounding of d itself
      e2 += err * err;
    }
    const glm::vec3 back = Tr::decode(acc);
    const double bound = 2.0 * std::sqrt(3.0) * (Tr::max_error(1.0f) + 1e-7);
    const double dist = glm::length(glm::dvec3(back) - dd);
    ASSERT_LE(dist, bound);
    ASSERT_NEAR(glm::length(glm::dvec3(back)), 1.0, 1e-6);
    worst = std::max(worst, dist);
  }
  this->RecordProperty("worst_error", std::to_string(worst));
}
