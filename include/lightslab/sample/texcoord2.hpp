// SPDX-License-Identifier: MIT
/// @file
/// lightslab::TexCoord2<T>: a 2D texture coordinate (u, v), normally in [0, 1]^2, into an
/// environment map's parameterization: the code a geometry field stores for each ray. Unorm
/// scalars clamp to [0, 1]. Decodes to glm::vec2.
#pragma once

#include <glm/vec2.hpp>

#include "../detail/vector_sample.hpp"

namespace lightslab {

template <StorageScalar T>
struct TexCoord2 {
  T u{}, v{};
  friend constexpr bool operator==(const TexCoord2&, const TexCoord2&) noexcept = default;
};

template <StorageScalar T>
struct sample_traits<TexCoord2<T>> : detail::VectorSampleTraits<TexCoord2<T>, T, 2, false> {
  using value_type = glm::vec2;
  using base = detail::VectorSampleTraits<TexCoord2<T>, T, 2, false>;
  static constexpr value_type decode(const Accum<2>& a) noexcept { return {a[0], a[1]}; }
  static constexpr TexCoord2<T> encode(const value_type& v) noexcept { return base::store({v.x, v.y}); }
};

static_assert(SampleType<TexCoord2<float>> && SampleType<TexCoord2<Half>> &&
              SampleType<TexCoord2<Unorm8>> && SampleType<TexCoord2<Unorm16>>);

}  // namespace lightslab
