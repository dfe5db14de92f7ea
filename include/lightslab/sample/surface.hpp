// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Surface<T>: the first surface a ray meets, for relighting (the paper's closing
/// idea): the unit shading normal there (x, y, z; facing the incoming ray) and the distance d along
/// the ray from the point where it crosses its slab's (s,t) plane. A lookup thus gives the point,
/// `line.origin + d * line.direction` for the query's line in the slab (render/relight.hpp).
///
/// Interpolation sums the four channels linearly; `decode` renormalizes the normal (zero where the
/// interpolated vector vanishes, as for Direction3) and returns d as interpolated. Float and half
/// scalars only: a distance has no fixed range for a normalized code.
#pragma once

#include <cmath>
#include <concepts>

#include <glm/vec3.hpp>

#include "../detail/vector_sample.hpp"
#include "direction3.hpp"

namespace lightslab {

template <StorageScalar T>
  requires(!scalar_traits<T>::normalized)
struct Surface {
  T x{}, y{}, z{}, d{};
  friend constexpr bool operator==(const Surface&, const Surface&) noexcept = default;
};

/// A decoded surface sample.
struct SurfaceValue {
  glm::vec3 normal{0.0f};
  float distance = 0.0f;
  friend constexpr bool operator==(const SurfaceValue&, const SurfaceValue&) noexcept = default;
};

template <StorageScalar T>
struct sample_traits<Surface<T>> : detail::VectorSampleTraits<Surface<T>, T, 4, false> {
  using value_type = SurfaceValue;
  using base = detail::VectorSampleTraits<Surface<T>, T, 4, false>;
  static constexpr float zero_length = 2.0f * 1.7320508f * base::max_error(0.0f) + 1e-15f;

  static value_type decode(const Accum<4>& a) noexcept { return {detail::unit_or_zero(a, zero_length), a[3]}; }
  static constexpr Surface<T> encode(const value_type& v) noexcept {
    return base::store({v.normal.x, v.normal.y, v.normal.z, v.distance});
  }
};

static_assert(SampleType<Surface<float>> && SampleType<Surface<Half>>);

}  // namespace lightslab
