// SPDX-License-Identifier: MIT
// What the hard-inputs suites (tests/unit/hard_inputs_test.cpp, tests/embree/hard_inputs_test.cpp)
// share: the extreme floats, the non-finite variants of a ray (NaN of both signs or an infinity
// of both signs in one component of its origin or of its direction, every one of the 24 ways),
// finiteness and bit-equality checks, printing, and the exact power-of-two rescaling of a
// direction the suites compare against (written here, not taken from the library under test).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <lightslab/core/ray.hpp>

namespace lightslab::test {

inline const float nan_ = std::numeric_limits<float>::quiet_NaN();
inline constexpr float inf = std::numeric_limits<float>::infinity();
inline constexpr float big = std::numeric_limits<float>::max();
inline constexpr float den = std::numeric_limits<float>::denorm_min();
inline constexpr double eps = std::numeric_limits<float>::epsilon();

inline std::vector<Ray> non_finite_variants(const Ray& base) {
  std::vector<Ray> rays;
  for (int k = 0; k < 3; ++k)
    for (const float v : {nan_, -nan_, inf, -inf}) {
      Ray a = base, b = base;
      a.origin[k] = v;
      b.direction[k] = v;
      rays.push_back(a);
      rays.push_back(b);
    }
  return rays;
}

inline bool finite(const glm::vec2& v) { return std::isfinite(v.x) && std::isfinite(v.y); }
inline bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
inline bool finite(const glm::vec4& v) { return finite(glm::vec3(v)) && std::isfinite(v.w); }

template <class V>
bool same_bits(const V& a, const V& b) {
  return std::memcmp(&a, &b, sizeof(V)) == 0;
}

/// | |v| - 1 |, in double.
inline double unit_error(const glm::vec3& v) { return std::abs(glm::length(glm::dvec3(v)) - 1.0); }

inline std::string str(float x) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", static_cast<double>(x));
  return b;
}
inline std::string str(const glm::vec2& v) { return "(" + str(v.x) + ", " + str(v.y) + ")"; }
inline std::string str(const glm::vec3& v) { return "(" + str(v.x) + ", " + str(v.y) + ", " + str(v.z) + ")"; }
inline std::string str(const glm::vec4& v) {
  return "(" + str(v.x) + ", " + str(v.y) + ", " + str(v.z) + ", " + str(v.w) + ")";
}
inline std::string str(const Ray& r) { return "ray " + str(r.origin) + " -> " + str(r.direction); }

/// v times the power of two that brings its largest component into [1, 2): exactly the same line.
inline glm::vec3 rescaled(const glm::vec3& v) {
  const int e = std::ilogb(std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}));
  return {std::ldexp(v.x, -e), std::ldexp(v.y, -e), std::ldexp(v.z, -e)};
}

}  // namespace lightslab::test
