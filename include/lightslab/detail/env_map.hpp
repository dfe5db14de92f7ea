// SPDX-License-Identifier: MIT
/// @file
/// What the environment-map parameterizations (param/lat_long.hpp ... octahedral.hpp) share: a
/// robust normalization of query directions, clamping of coordinates, and the texel-centred grid
/// (texel k of n covers [k/n, (k+1)/n]: to_grid(c) = c * n - 0.5). Not part of the API.
#pragma once

#include <cmath>
#include <cstdint>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "simd.hpp"

namespace lightslab::detail {

/// Clamps to [0, 1]; NaN becomes 0.
inline float clamp01(float x) noexcept { return x > 0.0f ? (x < 1.0f ? x : 1.0f) : 0.0f; }

/// The unit vector along d, robust to tiny and huge finite lengths; false for a zero, NaN or
/// infinite d.
inline bool unit_direction(const glm::vec3& d, glm::vec3& n) noexcept {
  if (!std::isfinite(d.x) || !std::isfinite(d.y) || !std::isfinite(d.z)) return false;
  const float m = std::fmax(std::fabs(d.x), std::fmax(std::fabs(d.y), std::fabs(d.z)));
  if (!(m > 0.0f)) return false;
  const glm::vec3 s = d / m;  // largest component +-1: no overflow or underflow below
  n = s / std::sqrt(s.x * s.x + s.y * s.y + s.z * s.z);
  return true;
}

/// Texel-centred grid position of normalized coordinates c on a w x h grid, and its inverse.
inline glm::vec2 texel_to_grid(const glm::vec2& c, std::uint32_t w, std::uint32_t h) noexcept {
  // fused where the target has FMA, as the lat-long block encoder's lanes (detail/simd.hpp)
  return {madd(c.x, static_cast<float>(w), -0.5f), madd(c.y, static_cast<float>(h), -0.5f)};
}
inline glm::vec2 texel_from_grid(const glm::vec2& g, std::uint32_t w, std::uint32_t h) noexcept {
  return {(g.x + 0.5f) / static_cast<float>(w), (g.y + 0.5f) / static_cast<float>(h)};
}

}  // namespace lightslab::detail
