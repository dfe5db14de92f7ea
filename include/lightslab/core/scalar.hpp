// SPDX-License-Identifier: MIT
/// @file
/// Storage scalars and their traits: float, Half, Unorm8 and Unorm16.
///
/// `scalar_traits<T>` is the customization point; the `StorageScalar` concept checks it.
/// Every scalar converts to and from float; `max_error(x)` bounds |decode(encode(x)) - x| for
/// x inside the scalar's range (`[0, 1]` for normalized scalars, the finite half range for Half).
#pragma once

#include <cmath>
#include <concepts>
#include <limits>

#include "half.hpp"
#include "unorm.hpp"

namespace lightslab {

template <class T>
struct scalar_traits;  // specialize for a new storage scalar

template <>
struct scalar_traits<float> {
  static constexpr bool normalized = false;
  static constexpr const char* name = "float";
  static constexpr float to_float(float v) noexcept { return v; }
  static constexpr float from_float(float v) noexcept { return v; }
  static constexpr float max_error(float) noexcept { return 0.0f; }
};

template <>
struct scalar_traits<Half> {
  static constexpr bool normalized = false;
  static constexpr const char* name = "half";
  static constexpr float to_float(Half v) noexcept { return static_cast<float>(v); }
  static constexpr Half from_float(float v) noexcept { return Half(v); }
  /// Half an ulp: 2^-11 relative for normal halves, 2^-25 absolute in the subnormal range.
  static constexpr float max_error(float x) noexcept {
    const float rel = (x < 0 ? -x : x) * 0.00048828125f;  // 2^-11
    return rel > 2.98023223876953125e-8f ? rel : 2.98023223876953125e-8f;
  }
};

template <int Bits>
struct scalar_traits<Unorm<Bits>> {
  static constexpr bool normalized = true;
  static constexpr const char* name = Bits == 8 ? "unorm8" : "unorm16";
  static constexpr float to_float(Unorm<Bits> v) noexcept { return static_cast<float>(v); }
  static constexpr Unorm<Bits> from_float(float v) noexcept { return Unorm<Bits>(v); }
  /// Half a step, plus float rounding of the decode.
  static constexpr float max_error(float) noexcept {
    return 0.5f * Unorm<Bits>::step + std::numeric_limits<float>::epsilon();
  }
};

/// A type usable as the per-channel storage of a sample.
template <class T>
concept StorageScalar = std::regular<T> && std::is_trivially_copyable_v<T> && requires(T v, float f) {
  { scalar_traits<T>::normalized } -> std::convertible_to<bool>;
  { scalar_traits<T>::to_float(v) } -> std::same_as<float>;
  { scalar_traits<T>::from_float(f) } -> std::same_as<T>;
  { scalar_traits<T>::max_error(f) } -> std::same_as<float>;
};

static_assert(StorageScalar<float> && StorageScalar<Half> && StorageScalar<Unorm8> &&
              StorageScalar<Unorm16>);

}  // namespace lightslab
