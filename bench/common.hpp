// SPDX-License-Identifier: MIT
// What the benchmarks share: wall time, medians, the CPU's name, and the float -> other precision
// conversion of direction fields (what a bake at that precision stores, see speed_error_bench).
// Not part of the library.
#pragma once

#include <algorithm>
#include <chrono>
#include <fstream>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include <lightslab/field/light_field.hpp>
#include <lightslab/param/two_plane.hpp>
#include <lightslab/sample/covered.hpp>
#include <lightslab/sample/direction3.hpp>

namespace lightslab_bench {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// The median wall time (ms) of n runs of f after one untimed run: the steady state, as the
/// frames of a renderer that keeps its buffers (a first run pays for page faults on fresh ones).
template <class F>
double warm_median_ms(int n, F&& f) {
  f();
  std::vector<double> t;
  for (int i = 0; i < n; ++i) {
    const auto a = Clock::now();
    f();
    t.push_back(seconds_since(a) * 1e3);
  }
  return median(t);
}

/// The "model name" of /proc/cpuinfo, or "unknown CPU".
inline std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      const auto c = line.find(':');
      if (c != std::string::npos) {
        std::string m = line.substr(c + 1);
        m.erase(0, m.find_first_not_of(" \t"));
        return m;
      }
    }
  return "unknown CPU";
}

/// The float direction field in the code of Dst: for every sample, encode(its value, its
/// coverage), which is what bake<Dst> stores for the same trace.
template <class Dst>
lightslab::LightField<Dst, lightslab::TwoPlane> convert_directions(
    const lightslab::LightField<lightslab::Covered<lightslab::Direction3<float>>, lightslab::TwoPlane>& src,
    const lightslab::Parallel& exec) {
  using DT = lightslab::sample_traits<Dst>;
  lightslab::LightField<Dst, lightslab::TwoPlane> out(src.param());
  out.fill_index(
      [&](const lightslab::Extents<4>& idx) {
        const auto s = src.at(idx);
        return DT::encode({glm::vec3(s.value.x, s.value.y, s.value.z), s.coverage});
      },
      exec);
  return out;
}

}  // namespace lightslab_bench
