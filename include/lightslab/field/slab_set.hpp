// SPDX-License-Identifier: MIT
/// @file
/// lightslab::SlabSet<S, B>: a field made of several two-plane slabs of one sample type (e.g. the
/// six faces of a box, param/slab_fit.hpp), so an object can be seen from every side. A lookup
/// picks, for each ray, the slab whose travel axis (from its (s,t) towards its (u,v) plane) is
/// closest to the ray's direction, and looks the ray up there; the status is that slab's.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>

#include "../core/error.hpp"
#include "../core/parallel.hpp"
#include "light_field.hpp"
#include "../param/two_plane.hpp"

namespace lightslab {

/// The unit direction in which the rays of a slab travel (from the (s,t) to the (u,v) plane).
inline glm::vec3 travel_axis(const TwoPlane& p) noexcept {
  return p.uv_plane().z > p.st_plane().z ? p.frame().z : -p.frame().z;
}

template <SampleType S, class B = Cpu<>>
class SlabSet {
 public:
  using field_type = LightField<S, TwoPlane, B>;
  using sample_type = S;
  using value_type = typename field_type::value_type;
  using query_type = Ray;

  SlabSet() = default;
  /// @throws Error when `slabs` is empty.
  explicit SlabSet(std::vector<field_type> slabs) : slabs_(std::move(slabs)) {
    if (slabs_.empty()) throw Error("SlabSet: needs at least one slab");
    axes_.reserve(slabs_.size());
    for (const auto& f : slabs_) axes_.push_back(travel_axis(f.param()));
  }

  std::size_t size() const noexcept { return slabs_.size(); }
  const field_type& operator[](std::size_t i) const noexcept { return slabs_[i]; }
  field_type& operator[](std::size_t i) noexcept { return slabs_[i]; }
  std::span<const field_type> slabs() const noexcept { return slabs_; }
  std::size_t size_bytes() const noexcept {
    std::size_t n = 0;
    for (const auto& f : slabs_) n += f.size_bytes();
    return n;
  }

  /// The slab that serves a ray: the largest dot product of its travel axis with the direction.
  std::size_t select(const Ray& r) const noexcept {
    std::size_t best = 0;
    float best_dot = -2.0f;
    for (std::size_t i = 0; i < axes_.size(); ++i) {
      const float d = glm::dot(axes_[i], r.direction);
      if (d > best_dot) {
        best_dot = d;
        best = i;
      }
    }
    return best;
  }

  template <ReconstructionFilter F = Linear>
  Lookup<value_type> lookup(const Ray& r, F filter = {}) const noexcept {
    return slabs_[select(r)].lookup(r, filter);
  }

  /// Batch lookup; identical to the per-ray call. With one slab it is that slab's batch lookup.
  template <ReconstructionFilter F = Linear, ExecutionPolicy E = Parallel>
  void lookup(std::span<const Ray> rays, std::span<value_type> out, std::span<QueryStatus> status = {}, F filter = {},
              const E& exec = {}) const {
    if (out.size() != rays.size() || (!status.empty() && status.size() != rays.size()))
      throw Error("SlabSet::lookup: span sizes differ");
    if (slabs_.size() == 1) return slabs_[0].lookup(rays, out, status, filter, exec);
    parallel_for(exec, rays.size(), 1024, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        const auto l = lookup(rays[i], filter);
        out[i] = l.value;
        if (!status.empty()) status[i] = l.status;
      }
    });
  }

 private:
  std::vector<field_type> slabs_;
  std::vector<glm::vec3> axes_;
};

}  // namespace lightslab
