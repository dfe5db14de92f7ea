// SPDX-License-Identifier: MIT
/// @file
/// atan2 for the environment maps' encoders, written once for a float and for a block of
/// detail::block_lanes floats (detail/simd.hpp), so that an encoder's block path (the batch
/// lookup's setup, 16 directions at a time with AVX-512) gives its per-direction results bit
/// for bit: every step is an IEEE operation, a select, or a `madd`, the same on both sides.
/// Not part of the API.
///
/// Method: the octant is reduced to a = min(|x|, |y|) / max(|x|, |y|) in [0, 1], then to
/// t = (a - 1) / (a + 1) when a > tan(pi/8) (computed as (min - max) / (min + max): one division),
/// so |t| <= tan(pi/8); atan(t) = t + t z p(z), z = t^2,
/// with p a degree-4 polynomial interpolating (atan(sqrt z) / sqrt z - 1) / z at the Chebyshev
/// nodes of [0, tan^2(pi/8)] (fitted in long double for this library). The octant is restored
/// in one rounding, with pi/2 and pi split into a float and its remainder. Measured over 2e7
/// random (y, x) of magnitudes 2^-63 to 2^63 against double atan2: at most 2.2e-7 rad
/// (std::atan2f 2.5e-7), 3.4e-8 of a lat-long map's width.
/// Special values: atan2(+-0, +0) = +-0, atan2(+-0, -0) = +-pi, as std::atan2 (the lat-long
/// map's seam and poles depend on it). Inputs must be finite (the encoders check that first).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#include "simd.hpp"

namespace lightslab::detail {

/// The sign bit of x as a select condition.
inline bool sign_of(float x) noexcept { return std::signbit(x); }
/// |r| with the sign of s.
inline float with_sign(float r, float s) noexcept { return std::copysign(r, s); }

#if defined(LIGHTSLAB_VECTOR_EXT)
inline i32xN sign_of(f32xN x) noexcept {
  i32xN b;
  std::memcpy(&b, &x, sizeof b);
  return b < 0;
}
inline f32xN with_sign(f32xN r, f32xN s) noexcept {
  i32xN a, b;
  std::memcpy(&a, &r, sizeof a);
  std::memcpy(&b, &s, sizeof b);
  a = (a & 0x7fffffff) | (b & static_cast<std::int32_t>(0x80000000u));
  std::memcpy(&r, &a, sizeof a);
  return r;
}
#endif

/// atan2(y, x) for finite y and x, in [-pi, pi]; V is float or detail::f32xN (lane-wise).
template <class V>
inline V atan2_poly(V y, V x) noexcept {
  constexpr float tan_pi_8 = 0.414213562f;
  constexpr float pi_4 = 0.785398163f;
  constexpr float pi_2_hi = 1.57079637f, pi_2_lo = -4.37113883e-8f;  // pi/2 = hi + lo
  constexpr float pi_hi = 3.14159274f, pi_lo = -8.74227766e-8f;      // pi = hi + lo
  constexpr float c0 = -3.333333135e-01f, c1 = 1.999953985e-01f, c2 = -1.426395625e-01f, c3 = 1.074373126e-01f,
                  c4 = -6.451927871e-02f;
  const V zero = V{};
  const V ax = abs_of(x), ay = abs_of(y);
  const auto steep = ay > ax;
  const V mx = steep ? ay : ax, mn = steep ? ax : ay;
  // t = a or (a - 1) / (a + 1) for a = mn / mx, in one division of the unrounded terms
  const auto any = mx > zero;
  const auto big = mn > tan_pi_8 * mx;
  const V num = big ? mn - mx : mn, den = big ? mn + mx : mx;
  const V t = any ? num / (any ? den : zero + 1.0f) : zero;
  const V z = t * t;
  V p = madd(zero + c4, z, zero + c3);
  p = madd(p, z, zero + c2);
  p = madd(p, z, zero + c1);
  p = madd(p, z, zero + c0);
  V r = madd(t * z, p, t);  // atan(t)
  r = big ? r + pi_4 : r;   // atan(a), in [0, pi/4]
  // The octant: atan2(|y|, x) = off +- atan(a), off in {0, pi/2, pi}, rounded once (and its
  // remainder added to the small term first).
  const auto neg = sign_of(x);
  const V off_hi = steep ? zero + pi_2_hi : (neg ? zero + pi_hi : zero);
  const V off_lo = steep ? zero + pi_2_lo : (neg ? zero + pi_lo : zero);
  const V signed_r = (steep ^ neg) ? -r : r;
  return with_sign(off_hi + (signed_r + off_lo), y);
}

}  // namespace lightslab::detail
