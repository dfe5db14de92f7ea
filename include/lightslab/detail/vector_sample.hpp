// SPDX-License-Identifier: MIT
/// @file
/// Shared implementation of sample_traits for samples made of N channels of one scalar.
/// Not part of the API.
#pragma once

#include <array>
#include <bit>
#include <cstddef>

#include "../concepts/sample.hpp"

namespace lightslab::detail {

/// Traits for a standard-layout struct S holding exactly N scalars T and nothing else.
/// `Signed`: the channels live in [-1, 1]; normalized scalars store (x + 1) / 2.
template <class S, class T, std::size_t N, bool Signed>
struct VectorSampleTraits {
  static_assert(sizeof(S) == sizeof(std::array<T, N>), "sample must be N packed scalars");
  using scalar_type = T;
  static constexpr std::size_t channels = N;
  static constexpr bool has_coverage = false;
  static constexpr bool interpolable = true;
  static constexpr bool signed_channels = Signed && scalar_traits<T>::normalized;

  static constexpr float load_channel(T v) noexcept {
    const float f = scalar_traits<T>::to_float(v);
    if constexpr (signed_channels) return 2.0f * f - 1.0f;
    return f;
  }
  static constexpr T store_channel(float f) noexcept {
    if constexpr (signed_channels) return scalar_traits<T>::from_float(0.5f * f + 0.5f);
    return scalar_traits<T>::from_float(f);
  }
  static constexpr Accum<N> load(const S& s) noexcept {
    const auto c = std::bit_cast<std::array<T, N>>(s);
    Accum<N> a{};
    for (std::size_t i = 0; i < N; ++i) a[i] = load_channel(c[i]);
    return a;
  }
  static constexpr S store(const Accum<N>& a) noexcept {
    std::array<T, N> c{};
    for (std::size_t i = 0; i < N; ++i) c[i] = store_channel(a[i]);
    return std::bit_cast<S>(c);
  }
  /// Largest round-trip error of one channel of value x.
  static constexpr float max_error(float x) noexcept {
    if constexpr (signed_channels) return 2.0f * scalar_traits<T>::max_error(0.5f * x + 0.5f);
    return scalar_traits<T>::max_error(x);
  }
};

}  // namespace lightslab::detail
