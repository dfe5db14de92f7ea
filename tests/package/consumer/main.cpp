// SPDX-License-Identifier: MIT
// Package-test consumer (tests/package): proves that an installed / exported / add_subdirectory'd
// lightslab is usable from an outside project. Keep it trivial: it only has to compile, link
// against the requested components (see CMakeLists.txt) and run.
#include <lightslab/lightslab.hpp>

static_assert(LIGHTSLAB_VERSION_MAJOR == 0);

int main() {
  const lightslab::TwoPlane param{lightslab::PlaneRect{.z = 0.0f}, lightslab::PlaneRect{.z = 1.0f}};
  const lightslab::LightField<lightslab::Rgb<float>, lightslab::TwoPlane, lightslab::Cpu<>> field{param};
  (void)field;
  return 0;
}
