// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Rgb<T>: linear RGB radiance stored in scalar T (float, Half, Unorm8, Unorm16).
/// Unorm scalars hold radiance in [0, 1] (values outside are clamped when stored); float and
/// Half hold any radiance (Half saturates to infinity above 65504). Decodes to glm::vec3.
#pragma once

#include <glm/vec3.hpp>

#include "../detail/vector_sample.hpp"

namespace lightslab {

template <StorageScalar T>
struct Rgb {
  T r{}, g{}, b{};
  friend constexpr bool operator==(const Rgb&, const Rgb&) noexcept = default;
};

template <StorageScalar T>
struct sample_traits<Rgb<T>> : detail::VectorSampleTraits<Rgb<T>, T, 3, false> {
  using value_type = glm::vec3;
  using base = detail::VectorSampleTraits<Rgb<T>, T, 3, false>;
  static constexpr value_type decode(const Accum<3>& a) noexcept { return {a[0], a[1], a[2]}; }
  /// decode gives the accumulator's channels as they are (block lookups store them directly).
  static constexpr bool decodes_as_is = true;
  static constexpr Rgb<T> encode(const value_type& v) noexcept { return base::store({v.x, v.y, v.z}); }
};

static_assert(SampleType<Rgb<float>> && SampleType<Rgb<Half>> && SampleType<Rgb<Unorm8>> &&
              SampleType<Rgb<Unorm16>>);

}  // namespace lightslab
