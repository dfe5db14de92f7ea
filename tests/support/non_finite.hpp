// SPDX-License-Identifier: MIT
// The hard-inputs suites' non-finite rays (tests/unit/hard_inputs_test.cpp,
// tests/embree/hard_inputs_test.cpp): a ray with NaN (both signs) or an infinity (both signs) in
// one component of its origin or of its direction, every one of the 24 ways.
#pragma once

#include <limits>
#include <vector>

#include <lightslab/core/ray.hpp>

namespace lightslab::test {

inline std::vector<Ray> non_finite_variants(const Ray& base) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  std::vector<Ray> rays;
  for (int k = 0; k < 3; ++k)
    for (const float v : {nan, -nan, inf, -inf}) {
      Ray a = base, b = base;
      a.origin[k] = v;
      b.direction[k] = v;
      rays.push_back(a);
      rays.push_back(b);
    }
  return rays;
}

}  // namespace lightslab::test
