// SPDX-License-Identifier: MIT
/// @file
/// log2 by one polynomial, for a float and for lanes of floats (detail::f32xN) alike: the same
/// operations in the same order, multiply-adds through madd, so that a mip chain's level
/// selection gives the same bits one query at a time and in blocks (as sincos_poly does for
/// the lat-long decode). x = m 2^e with m in [sqrt(1/2), sqrt(2)) from the bits (denormals
/// scaled by 2^64 first); ln m = 2 atanh(s), s = (m - 1) / (m + 1), |s| <= 0.172, by its series
/// to s^9. Measured against log2 in double over 2e6 arguments of magnitudes 2^-149 to 2^127:
/// at most 1.14e-7 off (absolute below 1, relative above; exact at powers of two);
/// tests/unit/block_paths_test.cpp asserts 3e-7. Not part of the API.
#pragma once

#include <cstdint>
#include <cstring>

#include "simd.hpp"

namespace lightslab::detail {

/// log2(x), lane-wise for V = f32xN.
/// @pre x > 0 (+infinity gives 128; zero, negative and NaN arguments unspecified values)
template <class V>
inline V log2_poly(V x) noexcept {
  using I = decltype(to_int(x));
  static_assert(sizeof(I) == sizeof(V));
  const V zero{};
  const auto tiny = x < 0x1p-126f;
  const V xs = tiny ? x * 0x1p64f : x;
  I b;
  std::memcpy(&b, &xs, sizeof b);
  const I e = (b - 0x3f3504f3) >> 23;  // floor(log2(x / sqrt(1/2))): the arithmetic shift floors
  const I mb = b - e * 8388608;         // m = x 2^-e, in [sqrt(1/2), sqrt(2)) (e 2^23: no shift of a negative)
  V m;
  std::memcpy(&m, &mb, sizeof m);
  const V s = (m - 1.0f) / (m + 1.0f);
  const V z = s * s;
  // ln m / (2 s) = 1 + z / 3 + z^2 / 5 + z^3 / 7 + z^4 / 9
  const V p = madd(madd(madd(madd(zero + (1.0f / 9.0f), z, zero + (1.0f / 7.0f)), z, zero + 0.2f), z,
                        zero + (1.0f / 3.0f)),
                   z, zero + 1.0f);
  constexpr float two_log2e = 2.88539008f;  // 2 / ln 2
  const V ef = to_float(e) - (tiny ? zero + 64.0f : zero);
  return madd(s * p, zero + two_log2e, ef);
}

}  // namespace lightslab::detail
