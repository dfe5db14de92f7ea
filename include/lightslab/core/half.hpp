// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Half, an IEEE 754 binary16 storage scalar (1 sign, 5 exponent, 10 mantissa bits).
///
/// Conversion from float rounds to nearest, ties to even; overflow gives infinity, NaN stays NaN
/// (quiet), subnormals are kept. Conversion to float is exact. When the compiler targets F16C
/// (`-mf16c`, implied by `-march=native` on x86-64 since Ivy Bridge) the hardware instructions are
/// used at run time; the portable path gives bit-identical results and is what constant
/// evaluation uses. Half is a storage type only: it has no arithmetic, convert to float first.
#pragma once

#include <bit>
#include <cstdint>
#include <type_traits>

#if defined(__F16C__)
#include <immintrin.h>
#endif

namespace lightslab {

namespace detail {

constexpr std::uint16_t float_to_half_bits_portable(float f) noexcept {
  const std::uint32_t x = std::bit_cast<std::uint32_t>(f);
  const std::uint32_t sign = (x >> 16) & 0x8000u;
  std::uint32_t a = x & 0x7fffffffu;
  if (a >= 0x7f800000u) {  // infinity or NaN (NaN stays quiet NaN, payload top bits kept)
    return static_cast<std::uint16_t>(sign | 0x7c00u |
                                      (a > 0x7f800000u ? (0x200u | ((a >> 13) & 0x3ffu)) : 0u));
  }
  if (a >= 0x477ff000u) return static_cast<std::uint16_t>(sign | 0x7c00u);  // rounds to inf
  if (a < 0x38800000u) {
    // Below the smallest normal half (2^-14): add 0.5f so that the FPU rounds the mantissa
    // into the position of a half subnormal (round to nearest even), then take the low bits.
    const float shifted = std::bit_cast<float>(a) + 0.5f;
    return static_cast<std::uint16_t>(sign | (std::bit_cast<std::uint32_t>(shifted) - 0x3f000000u));
  }
  const std::uint32_t odd = (a >> 13) & 1u;
  a += (static_cast<std::uint32_t>(15 - 127) << 23) + 0xfffu + odd;  // rebias, round to even
  return static_cast<std::uint16_t>(sign | (a >> 13));
}

constexpr float half_bits_to_float_portable(std::uint16_t h) noexcept {
  // Branch-free: shift exponent and mantissa into float position, then rescale by 2^112, which
  // rebiases normal halves and turns subnormal halves into the right normal floats exactly (a
  // power-of-two scaling). Halves with the top exponent (inf, NaN) get the float's top exponent.
  const std::uint32_t em = (static_cast<std::uint32_t>(h) & 0x7fffu) << 13;
  const float scaled = std::bit_cast<float>(em) * 5.192296858534828e+33f;  // 2^112
  std::uint32_t bits = std::bit_cast<std::uint32_t>(scaled);
  bits |= em >= (0x7c00u << 13) ? 0x7f800000u : 0u;
  bits |= em > (0x7c00u << 13) ? 0x00400000u : 0u;  // NaN comes out quiet, as F16C's does
  return std::bit_cast<float>(bits | ((static_cast<std::uint32_t>(h) & 0x8000u) << 16));
}

}  // namespace detail

/// Bits of the binary16 nearest to `f` (ties to even).
constexpr std::uint16_t float_to_half_bits(float f) noexcept {
#if defined(__F16C__)
  if (!std::is_constant_evaluated())
    return static_cast<std::uint16_t>(_cvtss_sh(f, _MM_FROUND_TO_NEAREST_INT));
#endif
  return detail::float_to_half_bits_portable(f);
}

/// The float equal to the binary16 with bits `h` (exact).
constexpr float half_bits_to_float(std::uint16_t h) noexcept {
#if defined(__F16C__)
  if (!std::is_constant_evaluated()) return _cvtsh_ss(h);
#endif
  return detail::half_bits_to_float_portable(h);
}

/// A 16-bit IEEE float used as a storage scalar. Equality compares bits (so it is regular;
/// a NaN equals itself, and +0 differs from -0).
struct Half {
  std::uint16_t bits = 0;

  constexpr Half() noexcept = default;
  constexpr explicit Half(float f) noexcept : bits(float_to_half_bits(f)) {}
  static constexpr Half from_bits(std::uint16_t b) noexcept {
    Half h;
    h.bits = b;
    return h;
  }
  constexpr explicit operator float() const noexcept { return half_bits_to_float(bits); }
  friend constexpr bool operator==(Half, Half) noexcept = default;
};

static_assert(sizeof(Half) == 2 && std::is_trivially_copyable_v<Half>);

}  // namespace lightslab
