// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Ray4<T>: the normalized coordinates (u, v, s, t) in [0, 1]^4 of a ray in another
/// light field's TwoPlane parameterization (the paper's section 4.1 code, RGBA in 8 bits).
/// Unorm scalars clamp to [0, 1]. Decodes to glm::vec4 ordered (u, v, s, t).
#pragma once

#include <glm/vec4.hpp>

#include "../detail/vector_sample.hpp"

namespace lightslab {

template <StorageScalar T>
struct Ray4 {
  T u{}, v{}, s{}, t{};
  friend constexpr bool operator==(const Ray4&, const Ray4&) noexcept = default;
};

template <StorageScalar T>
struct sample_traits<Ray4<T>> : detail::VectorSampleTraits<Ray4<T>, T, 4, false> {
  using value_type = glm::vec4;
  using base = detail::VectorSampleTraits<Ray4<T>, T, 4, false>;
  static constexpr value_type decode(const Accum<4>& a) noexcept { return {a[0], a[1], a[2], a[3]}; }
  static constexpr Ray4<T> encode(const value_type& v) noexcept {
    return base::store({v.x, v.y, v.z, v.w});
  }
};

static_assert(SampleType<Ray4<float>> && SampleType<Ray4<Half>> && SampleType<Ray4<Unorm8>> &&
              SampleType<Ray4<Unorm16>>);

}  // namespace lightslab
