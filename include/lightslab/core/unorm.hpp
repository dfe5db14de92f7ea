// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Unorm<Bits>, a normalized unsigned fixed-point storage scalar: the integer v in
/// [0, 2^Bits - 1] stands for v / (2^Bits - 1) in [0, 1]. Encoding clamps to [0, 1] (NaN encodes
/// as 0) and rounds to nearest, so the round-trip error within [0, 1] is at most half a step,
/// 0.5 / (2^Bits - 1). `Unorm8` is the paper's 8-bit colour coding; `Unorm16` its 16-bit sibling.
#pragma once

#include <cstdint>
#include <type_traits>

namespace lightslab {

template <int Bits>
struct Unorm {
  static_assert(Bits == 8 || Bits == 16, "lightslab::Unorm supports 8 and 16 bits");
  using storage_type = std::conditional_t<Bits == 8, std::uint8_t, std::uint16_t>;
  static constexpr std::uint32_t max_code = (1u << Bits) - 1u;
  /// Distance between neighbouring representable values.
  static constexpr float step = 1.0f / static_cast<float>(max_code);

  storage_type code = 0;

  constexpr Unorm() noexcept = default;
  constexpr explicit Unorm(float f) noexcept : code(encode(f)) {}
  static constexpr Unorm from_code(storage_type c) noexcept {
    Unorm u;
    u.code = c;
    return u;
  }
  constexpr explicit operator float() const noexcept {
    return static_cast<float>(code) / static_cast<float>(max_code);  // exact at 0 and 1
  }
  friend constexpr bool operator==(Unorm, Unorm) noexcept = default;

  static constexpr storage_type encode(float f) noexcept {
    // `!(f > 0)` also catches NaN.
    if (!(f > 0.0f)) return 0;
    if (f >= 1.0f) return static_cast<storage_type>(max_code);
    return static_cast<storage_type>(f * static_cast<float>(max_code) + 0.5f);
  }
};

using Unorm8 = Unorm<8>;
using Unorm16 = Unorm<16>;

static_assert(sizeof(Unorm8) == 1 && sizeof(Unorm16) == 2);

}  // namespace lightslab
