// SPDX-License-Identifier: MIT
/// @file
/// lightslab::CoverageTiles: where a two-plane geometry field's samples all missed the object,
/// so that pass 1 skips the lookups whose result is known without them.
///
/// A linear lookup at grid position g reads the 16 samples at the lower taps (i_u, i_v, i_s,
/// i_t) of g and one step up in each dimension (backend/reconstruct.hpp: axis_tap). When every
/// one of them has coverage <= 0 (or NaN), the interpolated coverage is not > 0 and the lookup's
/// value is the code's default with coverage 0 (sample/covered.hpp: decode), whatever the other
/// channels hold. CoverageTiles records, for each (s,t) cell (the lower (s,t) taps) and each tile
/// of (u,v) lower taps, whether any of the samples such a footprint reads is covered: a tile of
/// 2^k x 2^k lower taps, with k the smallest >= 3 that keeps at most 64 tiles per dimension.
/// `empty_at(g)` is then exact in one direction: true only where a lookup at g gives exactly the
/// default value with coverage 0 (false may still give it). In the demo's 512 x 512 frame of the
/// bunny, about 60% of the pixels' lookups are skipped this way.
///
/// Built once from a field's samples (one pass over them, parallel over the (s,t) samples); a
/// field changed afterwards needs its tiles rebuilt. Memory: at most 512 bytes per (s,t) cell
/// (120 KiB for 32 x 32 (s,t) samples).
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <type_traits>
#include <vector>

#include "../backend/filter.hpp"
#include "../backend/reconstruct.hpp"
#include "../core/parallel.hpp"
#include "../core/scalar.hpp"
#include "../detail/simd.hpp"
#include "../core/ray.hpp"
#include "../param/two_plane.hpp"

namespace lightslab {

class CoverageTiles {
 public:
  /// No tiles: empty_at is false everywhere (nothing is skipped).
  CoverageTiles() = default;

  /// The tiles of a field of covered samples over one two-plane slab (LightField<Covered<...>,
  /// TwoPlane, B>, any storage: samples are read through it, so a Vq field is scanned without
  /// decompressing it).
  template <class Field, ExecutionPolicy E = Parallel>
    requires(Field::rank == 4 && requires(const typename Field::sample_type& s) { s.coverage; })
  explicit CoverageTiles(const Field& field, const E& exec = {}) {
    const Extents<4> e = field.extents();
    for (std::size_t d = 0; d < 4; ++d) axes_[d] = detail::make_axis(e[d]);
    shift_u_ = tile_shift(e[0]);
    shift_v_ = tile_shift(e[1]);
    tiles_u_ = ((e[0] - 1) >> shift_u_) + 1;
    tiles_v_ = ((e[1] - 1) >> shift_v_) + 1;
    words_ = (tiles_u_ * tiles_v_ + 63) / 64;
    cells_s_ = e[2] > 1 ? e[2] - 1 : 1;
    cells_t_ = e[3] > 1 ? e[3] - 1 : 1;
    // Per (s,t) sample: the tiles of lower taps whose footprint reads a covered sample of it.
    std::vector<std::uint64_t> per_sample(std::size_t{e[2]} * e[3] * words_, 0);
    const auto& storage = field.storage();
    using scalar = decltype(field.storage().fetch(Extents<4>{}).coverage);
    parallel_for(exec, std::size_t{e[2]} * e[3], 1, [&](std::size_t b, std::size_t end) {
      for (std::size_t st = b; st < end; ++st) {
        std::uint64_t* mask = per_sample.data() + st * words_;
        const std::uint32_t s = static_cast<std::uint32_t>(st % e[2]), t = static_cast<std::uint32_t>(st / e[2]);
        for (std::uint32_t v = 0; v < e[1]; ++v)
          for (std::uint32_t u = 0; u < e[0]; ++u) {
            const float c = scalar_traits<scalar>::to_float(storage.fetch(Extents<4>{u, v, s, t}).coverage);
            if (!(c > 0.0f)) continue;
            // sample u is the lower tap of lower tap u and the upper tap of lower tap u - 1
            for (std::uint32_t lv = v > 0 ? v - 1 : v; lv <= v; ++lv)
              for (std::uint32_t lu = u > 0 ? u - 1 : u; lu <= u; ++lu) set(mask, lu, lv);
          }
      }
    });
    // Per (s,t) cell: the union over its (up to) four corner samples.
    cells_.assign(std::size_t{cells_s_} * cells_t_ * words_, 0);
    for (std::uint32_t ct = 0; ct < cells_t_; ++ct)
      for (std::uint32_t cs = 0; cs < cells_s_; ++cs) {
        std::uint64_t* out = cells_.data() + (std::size_t{ct} * cells_s_ + cs) * words_;
        for (std::uint32_t t = ct; t <= std::min(ct + 1, e[3] - 1); ++t)
          for (std::uint32_t s = cs; s <= std::min(cs + 1, e[2] - 1); ++s) {
            const std::uint64_t* in = per_sample.data() + (std::size_t{t} * e[2] + s) * words_;
            for (std::size_t w = 0; w < words_; ++w) out[w] |= in[w];
          }
      }
    enabled_ = true;
  }

  bool enabled() const noexcept { return enabled_; }
  std::size_t size_bytes() const noexcept { return cells_.size() * sizeof(std::uint64_t); }

  /// empty_at of detail::block_lanes grid positions (g[d][k]: dimension d of lane k): bit k of
  /// the result is empty_at(g[0][k], g[1][k], g[2][k], g[3][k]) (the taps lane-wise, as
  /// LinearSampler::taps computes them). 0 without tiles.
  unsigned empty_block(const float (&g)[4][detail::block_lanes]) const noexcept {
    if (!enabled_) return 0;
    constexpr std::size_t W = detail::block_lanes;
    unsigned r = 0;
#if defined(LIGHTSLAB_VECTOR_EXT)
    using detail::i32xN;
    i32xN i[4];
    for (std::size_t d = 0; d < 4; ++d)
      i[d] = detail::min(detail::to_int(detail::clamp0(detail::load(g[d]), detail::splat(axes_[d].top))),
                         i32xN{} + static_cast<std::int32_t>(axes_[d].last_cell));
    const i32xN cell = (i[3] * static_cast<std::int32_t>(cells_s_) + i[2]) * static_cast<std::int32_t>(words_);
    const i32xN bit = (i[1] >> static_cast<std::int32_t>(shift_v_)) * static_cast<std::int32_t>(tiles_u_) +
                      (i[0] >> static_cast<std::int32_t>(shift_u_));
    const i32xN word = cell + (bit >> 6), shift = bit & 63;
#if defined(__AVX512F__) && defined(__FMA__)
    if (cells_.size() * 2 <= 0x7fffffffu) {
      // the 32-bit half of each lane's word that holds its bit, gathered at once
      static_assert(W == 16 && std::endian::native == std::endian::little);
      const i32xN half = word * 2 + (shift >> 5), bit32 = shift & 31;
      // (masked, from zero: GCC 12 warns of the unmasked form's undefined source)
      const __m512i v = _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), 0xFFFF, reinterpret_cast<__m512i>(half),
                                                    cells_.data(), 4);
      i32xN words;
      std::memcpy(&words, &v, sizeof words);
      return detail::mask_bits((words & ((i32xN{} + 1) << bit32)) == 0);
    }
#endif
    for (std::size_t k = 0; k < W; ++k)
      r |= static_cast<unsigned>(((cells_[static_cast<std::size_t>(word[k])] >> shift[k]) & 1u) == 0) << k;
#else
    for (std::size_t k = 0; k < W; ++k) r |= static_cast<unsigned>(empty_at(g[0][k], g[1][k], g[2][k], g[3][k])) << k;
#endif
    return r;
  }

  /// Whether every sample a linear lookup at grid position (gu, gv, gs, gt) reads has coverage
  /// <= 0 (so the lookup gives the default value with coverage 0). False without tiles.
  bool empty_at(float gu, float gv, float gs, float gt) const noexcept {
    if (!enabled_) return false;
    const std::uint32_t u = detail::axis_tap(gu, axes_[0]).i0, v = detail::axis_tap(gv, axes_[1]).i0;
    const std::uint32_t s = detail::axis_tap(gs, axes_[2]).i0, t = detail::axis_tap(gt, axes_[3]).i0;
    const std::uint64_t* cell = cells_.data() + (std::size_t{t} * cells_s_ + s) * words_;
    const std::size_t bit = std::size_t{v >> shift_v_} * tiles_u_ + (u >> shift_u_);
    return ((cell[bit / 64] >> (bit % 64)) & 1u) == 0;
  }

 private:
  static std::uint32_t tile_shift(std::uint32_t n) noexcept {
    std::uint32_t k = 3;
    while (((n - 1) >> k) + 1 > 64) ++k;
    return k;
  }
  void set(std::uint64_t* mask, std::uint32_t lu, std::uint32_t lv) const noexcept {
    const std::size_t bit = std::size_t{lv >> shift_v_} * tiles_u_ + (lu >> shift_u_);
    mask[bit / 64] |= std::uint64_t{1} << (bit % 64);
  }

  bool enabled_ = false;
  std::array<detail::Axis, 4> axes_{};
  std::uint32_t shift_u_ = 3, shift_v_ = 3, tiles_u_ = 0, tiles_v_ = 0, cells_s_ = 0, cells_t_ = 0;
  std::size_t words_ = 0;
  std::vector<std::uint64_t> cells_;
};

/// Fields whose empty tiles a culled lookup skips: one two-plane slab of covered samples.
template <class F>
concept culls_tiles = requires(const F& f) { CoverageTiles(f); };

/// culled_lookup with enabled tiles of a culls_tiles field; grid: null, or four arrays of
/// rays.size() that receive every ray's grid position (its encode_grid_block, whatever its
/// status: what to_grid(encode(ray).coord) gives, bit for bit).
template <class F>
void culled_lookup_tiled(const F& field, const CoverageTiles& tiles, std::span<const Ray> rays,
                         std::span<typename F::value_type> out, std::span<QueryStatus> status,
                         float* const* grid = nullptr) {
  constexpr std::size_t W = detail::block_lanes, chunk = 512;  // rays kept per lookup_grid call
  using value = typename F::value_type;
  const auto& param = field.param();
  for (std::size_t b = 0; b < rays.size(); b += chunk) {
    const std::size_t m = rays.size() - b < chunk ? rays.size() - b : chunk;
    // the kept rays' grid positions (looked up as they are: encoded once) and pixels
    float kept[4][chunk + W];
    std::uint32_t where[chunk + W];
    std::size_t nk = 0;
    for (std::size_t i = 0; i < m; i += W) {
      float g[4][W];
      QueryStatus st[W];
      const std::size_t lanes = m - i < W ? m - i : W;
      if (lanes == W) {
        param.encode_grid_block(rays.data() + b + i, g, st);
      } else {
        Ray pad[W];
#if defined(LIGHTSLAB_VECTOR_EXT)
        static_assert(std::is_trivially_copyable_v<Ray> && sizeof(Ray) == 6 * sizeof(float));
        detail::pad_records<6>(rays.data() + b + i, lanes, pad);  // whole-register stores (see there)
#else
        for (std::size_t k = 0; k < W; ++k) pad[k] = rays[b + i + (k < lanes ? k : lanes - 1)];
#endif
        param.encode_grid_block(pad, g, st);
      }
      if (grid)
        for (std::size_t d = 0; d < 4; ++d)
          for (std::size_t k = 0; k < lanes; ++k) grid[d][b + i + k] = g[d][k];
      // every lane's status and the default value (the kept ones get theirs below); the
      // kept lanes (ok and not in an empty tile) appended in order, a block at a time
      unsigned keep = 0;
      for (std::size_t k = 0; k < lanes; ++k) {
        status[b + i + k] = st[k];
        out[b + i + k] = value{};
        keep |= static_cast<unsigned>(st[k] == QueryStatus::ok) << k;
      }
      if (keep != 0) keep &= ~tiles.empty_block(g);
      if (keep == 0) continue;  // most blocks: outside the slab, or in empty tiles
      for (std::size_t d = 0; d < 4; ++d) detail::compress_block(g[d], keep, kept[d] + nk);
      nk += detail::compress_positions(static_cast<std::uint32_t>(b + i), keep, where + nk);
    }
    value v[chunk];
    field.lookup_grid({kept[0], kept[1], kept[2], kept[3]}, nk, v, Linear{});
    for (std::size_t k = 0; k < nk; ++k) out[where[k]] = v[k];
  }
}

/// field.lookup(rays, out, status) on the calling thread, except that a ray whose encoding is
/// not `ok` or whose footprint's samples all missed the object (`tiles`: the lookup would give
/// the default value with coverage 0) gets the default value with coverage 0 and its status,
/// without the 16-tap interpolation (the renderer's pass 1, relight). A field that is not
/// culls_tiles, or tiles not enabled: the plain batch lookup.
template <class F>
void culled_lookup(const F& field, const CoverageTiles& tiles, std::span<const Ray> rays,
                   std::span<typename F::value_type> out, std::span<QueryStatus> status) {
  if constexpr (!culls_tiles<F>) {
    (void)tiles;
    field.lookup(rays, out, status, Linear{}, Serial{});
  } else {
    if (!tiles.enabled()) {
      field.lookup(rays, out, status, Linear{}, Serial{});
      return;
    }
    culled_lookup_tiled(field, tiles, rays, out, status);
  }
}

}  // namespace lightslab
