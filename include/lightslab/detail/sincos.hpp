// SPDX-License-Identifier: MIT
/// @file
/// sin and cos of one argument by one polynomial, for a float and for lanes of floats
/// (detail::f32xN) alike: the same operations in the same order, multiply-adds through madd, so
/// that a lat-long map's decode and its block decode give the same bits (as atan2_poly does for
/// its encode). The argument is reduced to [-pi/4, pi/4] by the nearest multiple of pi/2 in
/// three parts (Cody and Waite); Cephes' minimax polynomials there. Measured against sin and cos
/// in double over [-4 pi, 4 pi]: at most 9.2e-8 off (std::sin and std::cos of float: 3.3e-8);
/// tests/unit/block_paths_test.cpp asserts 1.5e-7.
#pragma once

#include <cstdint>

#include "atan2.hpp"  // with_sign, lane-wise and for a float
#include "simd.hpp"

namespace lightslab::detail {

/// s = sin(x), c = cos(x), lane-wise for V = f32xN (sin(-0) is +0).
/// @pre |x| <= 2^20 (NaN and larger arguments give unspecified finite values or NaN)
template <class V>
inline void sincos_poly(V x, V& s, V& c) noexcept {
  constexpr float two_over_pi = 0.636619772f;
  // pi/2 = p1 + p2 + p3, p1 and p2 with few bits, so k p1 and k p2 are exact for the k here
  constexpr float p1 = 1.5703125f, p2 = 4.837512969970703125e-4f, p3 = 7.54978995489188216e-8f;
  constexpr float s1 = -1.6666654611e-1f, s2 = 8.3321608736e-3f, s3 = -1.9515295891e-4f;
  constexpr float c1 = 4.166664568298827e-2f, c2 = -1.388731625493765e-3f, c3 = 2.443315711809948e-5f;
  const V zero = V{};
  const V t = x * two_over_pi;
  const auto k = to_int(t + with_sign(zero + 0.5f, t));  // the nearest integer (ties away from 0)
  const V kf = to_float(k);
  V r = madd(kf, zero - p1, x);
  r = madd(kf, zero - p2, r);
  r = madd(kf, zero - p3, r);  // x - k pi/2, in [-pi/4, pi/4] (a little beyond for large k)
  const V z = r * r;
  const V sr = madd(r * z, madd(madd(zero + s3, z, zero + s2), z, zero + s1), r);
  const V cr = madd(z * z, madd(madd(zero + c3, z, zero + c2), z, zero + c1), madd(zero - 0.5f, z, zero + 1.0f));
  // the quadrant k mod 4: (sin, cos) = (sr, cr), (cr, -sr), (-sr, -cr), (-cr, sr)
  const auto odd = (k & 1) != 0;
  const V ss = odd ? cr : sr, cc = odd ? sr : cr;
  s = ((k & 2) != 0) ? -ss : ss;
  c = (((k + 1) & 2) != 0) ? -cc : cc;
}

}  // namespace lightslab::detail
