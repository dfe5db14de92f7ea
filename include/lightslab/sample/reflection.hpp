// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Reflection<T>: the reflection part of a glass object's geometry field (the paper's
/// section 4.2): the first-surface mirror direction (x, y, z) and the Fresnel reflectance f there.
///
/// Interpolation sums the four channels linearly; `decode` renormalizes the direction (zero where
/// the interpolated vector vanishes, as for Direction3) and returns f as interpolated. Unorm scalars
/// store every channel c in [-1, 1] as (c + 1) / 2 (f in [0, 1] thus uses half the code range).
#pragma once

#include <cmath>

#include <glm/vec3.hpp>

#include "../detail/vector_sample.hpp"
#include "direction3.hpp"

namespace lightslab {

template <StorageScalar T>
struct Reflection {
  T x{}, y{}, z{}, f{};
  friend constexpr bool operator==(const Reflection&, const Reflection&) noexcept = default;
};

/// A decoded reflection sample.
struct ReflectionValue {
  glm::vec3 direction{0.0f};
  float fresnel = 0.0f;
  friend constexpr bool operator==(const ReflectionValue&, const ReflectionValue&) noexcept = default;
};

template <StorageScalar T>
struct sample_traits<Reflection<T>> : detail::VectorSampleTraits<Reflection<T>, T, 4, true> {
  using value_type = ReflectionValue;
  using base = detail::VectorSampleTraits<Reflection<T>, T, 4, true>;
  /// As Direction3's: below this length the interpolated direction is indistinguishable from zero.
  static constexpr float zero_length = 2.0f * 1.7320508f * base::max_error(0.0f) + 1e-15f;

  static value_type decode(const Accum<4>& a) noexcept { return {detail::unit_or_zero(a, zero_length), a[3]}; }
  static constexpr Reflection<T> encode(const value_type& v) noexcept {
    return base::store({v.direction.x, v.direction.y, v.direction.z, v.fresnel});
  }
};

static_assert(SampleType<Reflection<float>> && SampleType<Reflection<Half>> && SampleType<Reflection<Unorm8>> &&
              SampleType<Reflection<Unorm16>>);

}  // namespace lightslab
