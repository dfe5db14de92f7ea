// SPDX-License-Identifier: MIT
/// @file
/// Rays and orthonormal frames on GLM vectors.
#pragma once

#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

namespace lightslab {

/// A ray: origin and direction. Most of the library expects a unit direction and says so
/// where it does; a Ray itself is just the pair.
struct Ray {
  glm::vec3 origin{0.0f};
  glm::vec3 direction{0.0f, 0.0f, -1.0f};
  friend constexpr bool operator==(const Ray&, const Ray&) noexcept = default;
  /// The point at parameter t.
  glm::vec3 at(float t) const noexcept { return origin + t * direction; }
};

/// True when every component is a finite number (no NaN, no infinity).
inline bool all_finite(const glm::vec3& v) noexcept {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

/// v times the power of two that brings its largest component into [1, 2), exactly (v itself
/// when it is zero or not finite): the same direction, whose length squared neither underflows
/// nor overflows, for vectors of any finite length, denormal to FLT_MAX.
inline glm::vec3 pow2_scaled(const glm::vec3& v) noexcept {
  const float m = std::fmax(std::fabs(v.x), std::fmax(std::fabs(v.y), std::fabs(v.z)));
  if (!(m > 0.0f) || !(m <= 3.402823466e+38f)) return v;
  const int k = -std::ilogb(m);
  return {std::ldexp(v.x, k), std::ldexp(v.y, k), std::ldexp(v.z, k)};
}

/// An orthonormal right-handed frame: world = origin + x * e_x + y * e_y + z * e_z.
struct Frame {
  glm::vec3 origin{0.0f};
  glm::vec3 x{1.0f, 0.0f, 0.0f};
  glm::vec3 y{0.0f, 1.0f, 0.0f};
  glm::vec3 z{0.0f, 0.0f, 1.0f};

  glm::vec3 to_local_point(const glm::vec3& p) const noexcept {
    const glm::vec3 d = p - origin;
    return {glm::dot(d, x), glm::dot(d, y), glm::dot(d, z)};
  }
  glm::vec3 to_local_vector(const glm::vec3& v) const noexcept {
    return {glm::dot(v, x), glm::dot(v, y), glm::dot(v, z)};
  }
  glm::vec3 to_world_point(const glm::vec3& p) const noexcept {
    return origin + p.x * x + p.y * y + p.z * z;
  }
  glm::vec3 to_world_vector(const glm::vec3& v) const noexcept {
    return v.x * x + v.y * y + v.z * z;
  }
  friend constexpr bool operator==(const Frame&, const Frame&) noexcept = default;
};

}  // namespace lightslab
