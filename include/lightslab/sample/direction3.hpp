// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Direction3<T>: a unit direction (x, y, z), the outgoing direction of a ray.
///
/// Unorm scalars store each component c in [-1, 1] as (c + 1) / 2, the paper's colour coding of
/// directions (0 itself is not representable in Unorm8: it decodes to +-1/255). Interpolation sums
/// components linearly; `decode` renormalizes the result to unit length. Where the interpolated
/// vector vanishes (antipodal samples weighted equally), that is, where it is shorter than the
/// scalar's quantization can tell from zero (`zero_length`), there is no meaningful direction and
/// decode returns the zero vector, never NaN.
#pragma once

#include <cmath>

#include <glm/vec3.hpp>

#include "../detail/simd.hpp"
#include "../detail/vector_sample.hpp"

namespace lightslab {

namespace detail {
/// unit_or_zero's rare cases (zero, tiny, huge or non-finite channels), out of line so that the
/// common case inlines into the lookup loops (a call per lookup cost 4% of a refraction frame).
[[gnu::noinline, gnu::cold]] inline glm::vec3 unit_or_zero_rare(float a0, float a1, float a2, float len2) noexcept {
  if (!(len2 > 3.402823466e+38f) || !std::isfinite(a0) || !std::isfinite(a1) || !std::isfinite(a2))
    return glm::vec3(0.0f);
  const float m = std::fmax(std::fabs(a0), std::fmax(std::fabs(a1), std::fabs(a2)));
  const glm::vec3 s{a0 / m, a1 / m, a2 / m};  // largest component +-1: no overflow
  return s / std::sqrt(s.x * s.x + s.y * s.y + s.z * s.z);
}
/// The unit vector along the first three channels of an accumulator, or zero where their length
/// is not above `zero_length` (indistinguishable from zero at the scalar's precision) or a
/// channel is not finite: the decode of every sample whose first channels are a direction or a
/// normal. Finite channels too large to square in float (beyond about 1.8e19: float storage)
/// are normalized, not zeroed.
template <std::size_t N>
[[gnu::always_inline]] inline glm::vec3 unit_or_zero(const Accum<N>& a, float zero_length) noexcept {
  static_assert(N >= 3);
  // multiply-adds through madd: the same rounding whatever the compiler contracts, and the
  // same as decode_lanes's vector lanes (Covered's)
  const float len2 = detail::madd(a[2], a[2], detail::madd(a[1], a[1], a[0] * a[0]));
  if (!(len2 > zero_length * zero_length) || !std::isfinite(len2)) [[unlikely]]
    return unit_or_zero_rare(a[0], a[1], a[2], len2);
  const float inv = 1.0f / std::sqrt(len2);
  return {a[0] * inv, a[1] * inv, a[2] * inv};
}
}  // namespace detail

template <StorageScalar T>
struct Direction3 {
  T x{}, y{}, z{};
  friend constexpr bool operator==(const Direction3&, const Direction3&) noexcept = default;
};

template <StorageScalar T>
struct sample_traits<Direction3<T>> : detail::VectorSampleTraits<Direction3<T>, T, 3, true> {
  using value_type = glm::vec3;
  using base = detail::VectorSampleTraits<Direction3<T>, T, 3, true>;
  /// Below this length an interpolated vector is indistinguishable from zero at the scalar's
  /// precision (each channel of a stored direction is off by up to max_error(0)).
  static constexpr float zero_length = 2.0f * 1.7320508f * base::max_error(0.0f) + 1e-15f;

  static value_type decode(const Accum<3>& a) noexcept { return detail::unit_or_zero(a, zero_length); }
  /// decode is unit_or_zero with zero_length (Covered's decode_lanes does it in vector lanes).
  static constexpr bool decodes_to_unit = true;
  static constexpr Direction3<T> encode(const value_type& v) noexcept {
    return base::store({v.x, v.y, v.z});
  }
};

static_assert(SampleType<Direction3<float>> && SampleType<Direction3<Half>> &&
              SampleType<Direction3<Unorm8>> && SampleType<Direction3<Unorm16>>);

}  // namespace lightslab
