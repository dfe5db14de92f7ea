// SPDX-License-Identifier: MIT
/// @file
/// lightslab::SeamMask: one bit per cell of a two-plane field of coordinate codes
/// (`Covered<TexCoord2<T>>`), set where the cell's covered samples spread over more than
/// `max_spread` in u or in v of the environment map: the cells whose linear interpolation of
/// coordinates is not meaningful (a seam of the map, or far-apart places of it, between the
/// taps). A cell is the 2^4 samples that `Linear` blends for a position in it (the taps of
/// field/taps.hpp; at the grid's last sample the cell below, as the samplers clamp). The
/// renderer's `blend::Detect` builds one per field and blends in direction space only the pixels
/// whose cell is flagged, so the other pixels keep the fast batch lookup.
///
/// Building it reads every sample four times (the four (s,t) corners of each (s,t) cell) and runs
/// in parallel over the (s,t) cells; memory is one bit per cell.
#pragma once

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "../backend/reconstruct.hpp"
#include "../core/error.hpp"
#include "../core/parallel.hpp"
#include "../field/light_field.hpp"
#include "../param/slab_atlas.hpp"
#include "../param/two_plane.hpp"
#include "../sample/covered.hpp"
#include "../sample/ray4.hpp"
#include "../sample/texcoord2.hpp"

namespace lightslab {

class SeamMask {
 public:
  SeamMask() = default;

  /// @throws Error when max_spread is not positive.
  template <StorageScalar T, class B, ExecutionPolicy E = Parallel>
  SeamMask(const LightField<Covered<TexCoord2<T>>, TwoPlane, B>& field, float max_spread, const E& exec = {}) {
    if (!(max_spread > 0.0f)) throw Error("SeamMask: max_spread must be positive");
    using tr = sample_traits<Covered<TexCoord2<T>>>;
    build(
        field,
        [](const Covered<TexCoord2<T>>& s, glm::vec3& key) {
          const auto a = tr::load(s);
          if (!(a[2] > 0.0f)) return false;
          key = {a[0] / a[2], a[1] / a[2], 0.0f};
          return true;
        },
        glm::vec3(max_spread, max_spread, std::numeric_limits<float>::infinity()), exec);
  }

  /// The mask of a field of `Covered<Ray4<T>>` codes in a SlabAtlas (param/slab_atlas.hpp): a
  /// cell is flagged where its covered samples lie in different bands (slabs, or a slab and the
  /// fallback band), or all in the fallback band with directions whose octahedral coordinates
  /// spread over more than `max_spread` (its folds).
  /// @throws Error when max_spread is not positive.
  template <StorageScalar T, class B, ExecutionPolicy E = Parallel>
  SeamMask(const LightField<Covered<Ray4<T>>, TwoPlane, B>& field, const SlabAtlas& atlas, float max_spread,
           const E& exec = {}) {
    if (!(max_spread > 0.0f)) throw Error("SeamMask: max_spread must be positive");
    using tr = sample_traits<Covered<Ray4<T>>>;
    build(
        field,
        [&atlas](const Covered<Ray4<T>>& s, glm::vec3& key) {
          const auto a = tr::load(s);
          if (!(a[4] > 0.0f)) return false;
          const glm::vec4 c(a[0] / a[4], a[1] / a[4], a[2] / a[4], a[3] / a[4]);
          const std::size_t b = atlas.band_of(c);
          const bool fb = b == atlas.fallback_band();
          key = {float(b), fb ? c.x : 0.0f, fb ? c.y : 0.0f};
          return true;
        },
        glm::vec3(0.5f, max_spread, max_spread), exec);
  }

  /// Whether the cell with lower corner `i0` (as axis_tap gives it) is flagged.
  bool flagged(const Extents<4>& i0) const noexcept {
    const std::size_t i = std::size_t{i0[1]} * cells_[0] + i0[0];
    const std::size_t st = std::size_t{i0[3]} * cells_[2] + i0[2];
    return (bits_[st * words_per_plane_ + i / 64] >> (i % 64)) & 1u;
  }

  /// Whether the cell that linear reconstruction of grid position g reads is flagged.
  bool flagged_at(const glm::vec4& g) const noexcept {
    Extents<4> i0;
    for (std::size_t d = 0; d < 4; ++d) i0[d] = detail::axis_tap(g[static_cast<int>(d)], axes_[d]).i0;
    return flagged(i0);
  }

  /// flagged_at of the detail::block_lanes grid positions g[.][k], as bits (bit k: lane k's
  /// cell is flagged), for the lanes set in `lanes` (the others' bits are 0): the same cells,
  /// the taps taken in vector lanes where the build has them.
  unsigned flagged_lanes(const float (&g)[4][detail::block_lanes], unsigned lanes) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
    alignas(64) std::int32_t i0[4][W];
    for (std::size_t d = 0; d < 4; ++d) {
#if defined(LIGHTSLAB_VECTOR_EXT)
      detail::f32xN f;
      detail::store(i0[d], detail::axis_tap_lanes(detail::load(g[d]), axes_[d], f));
#else
      for (std::size_t k = 0; k < W; ++k) i0[d][k] = static_cast<std::int32_t>(detail::axis_tap(g[d][k], axes_[d]).i0);
#endif
    }
    unsigned bits = 0;
    for (unsigned rest = lanes; rest; rest &= rest - 1) {
      const auto k = static_cast<std::size_t>(std::countr_zero(rest));
      const Extents<4> c{static_cast<std::uint32_t>(i0[0][k]), static_cast<std::uint32_t>(i0[1][k]),
                         static_cast<std::uint32_t>(i0[2][k]), static_cast<std::uint32_t>(i0[3][k])};
      bits |= static_cast<unsigned>(flagged(c)) << k;
    }
    return bits;
  }

  /// Number of flagged cells, and of cells.
  std::size_t count() const noexcept {
    std::size_t c = 0;
    for (std::uint64_t w : bits_) c += static_cast<std::size_t>(std::popcount(w));
    return c;
  }
  std::size_t cells() const noexcept { return std::size_t{cells_[0]} * cells_[1] * cells_[2] * cells_[3]; }
  bool empty() const noexcept { return bits_.empty(); }

 private:
  /// Sets the bit of each cell whose covered samples' keys (key(sample, out) -> covered) spread
  /// over more than `limit` in some component.
  template <class Field, class Key, ExecutionPolicy E>
  void build(const Field& field, Key&& key, const glm::vec3& limit, const E& exec) {
    const Extents<4> n = field.extents();
    for (std::size_t d = 0; d < 4; ++d) {
      cells_[d] = n[d] > 1 ? n[d] - 1 : 1;
      next_[d] = n[d] > 1 ? 1 : 0;
      axes_[d] = detail::make_axis(n[d]);
    }
    const std::size_t plane = std::size_t{cells_[0]} * cells_[1];
    words_per_plane_ = (plane + 63) / 64;
    bits_.assign(words_per_plane_ * cells_[2] * cells_[3], 0);
    constexpr float inf = std::numeric_limits<float>::infinity();
    struct Range {
      glm::vec3 lo{inf}, hi{-inf};
    };
    parallel_for(exec, std::size_t{cells_[2]} * cells_[3], 1, [&](std::size_t begin, std::size_t end) {
      std::vector<Range> mm(std::size_t{n[0]} * n[1]);
      for (std::size_t st = begin; st < end; ++st) {
        const auto cs = static_cast<std::uint32_t>(st % cells_[2]), ct = static_cast<std::uint32_t>(st / cells_[2]);
        // The (u,v) image of per-sample ranges over the cell's four (s,t) corners (covered only).
        std::fill(mm.begin(), mm.end(), Range{});
        for (std::uint32_t k = 0; k < 4; ++k) {
          const std::uint32_t s = cs + ((k & 1) ? next_[2] : 0), t = ct + ((k & 2) ? next_[3] : 0);
          for (std::uint32_t v = 0; v < n[1]; ++v)
            for (std::uint32_t u = 0; u < n[0]; ++u) {
              glm::vec3 c;
              if (!key(field.at({u, v, s, t}), c)) continue;
              Range& r = mm[std::size_t{v} * n[0] + u];
              r.lo = glm::min(r.lo, c);
              r.hi = glm::max(r.hi, c);
            }
        }
        std::uint64_t* out = bits_.data() + st * words_per_plane_;
        for (std::uint32_t cv = 0; cv < cells_[1]; ++cv)
          for (std::uint32_t cu = 0; cu < cells_[0]; ++cu) {
            Range r;
            for (std::uint32_t k = 0; k < 4; ++k) {
              const Range& q = mm[std::size_t{cv + ((k & 2) ? next_[1] : 0)} * n[0] + cu + ((k & 1) ? next_[0] : 0)];
              r.lo = glm::min(r.lo, q.lo);
              r.hi = glm::max(r.hi, q.hi);
            }
            const glm::vec3 spread = r.hi - r.lo;
            if (spread.x > limit.x || spread.y > limit.y || spread.z > limit.z) {
              const std::size_t i = std::size_t{cv} * cells_[0] + cu;
              out[i / 64] |= std::uint64_t{1} << (i % 64);
            }
          }
      }
    });
  }

  Extents<4> cells_{}, next_{};
  detail::Axis axes_[4]{};  // of the field's samples (cells_ + next_): flagged_at's taps
  std::size_t words_per_plane_ = 0;
  std::vector<std::uint64_t> bits_;
};

}  // namespace lightslab
