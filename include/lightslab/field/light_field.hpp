// SPDX-License-Identifier: MIT
/// @file
/// lightslab::LightField<Sample, Param, Backend>: a grid of samples over a parameterization,
/// stored by a backend. The one type behind geometry fields (codes per ray), radiance light
/// fields (RGB per ray) and environment maps (RGB per direction).
///
/// A lookup is always the same three steps: the parameterization encodes the query into
/// normalized coordinates (reporting queries outside its domain), the backend reconstructs a
/// filtered accumulator at the grid position, and the sample traits decode it.
///
/// @code
///   lightslab::TwoPlane slab({.z = 2, .resolution = {32, 32}}, {.z = 0, .resolution = {256, 256}});
///   lightslab::LightField<lightslab::Rgb<lightslab::Half>, lightslab::TwoPlane> field(slab);
///   field.fill([](const lightslab::Ray& r) { return glm::abs(r.direction); });
///   auto [rgb, status] = field.lookup(camera.ray(i, j));           // quadrilinear
///   field.lookup(rays, colours, statuses, lightslab::Linear{}, lightslab::Parallel{});  // a frame
/// @endcode
#pragma once

#include <cstddef>
#include <cstring>
#include <span>
#include <sstream>
#include <type_traits>
#include <utility>

#include "../backend/cpu.hpp"
#include "../backend/filter.hpp"
#include "../backend/reconstruct.hpp"
#include "../backend/seam.hpp"
#include "../concepts/backend.hpp"
#include "../concepts/parameterization.hpp"
#include "../concepts/sample.hpp"
#include "../core/config.hpp"
#include "../core/error.hpp"
#include "../core/parallel.hpp"
#include "../detail/simd.hpp"
#include "../fwd.hpp"

namespace lightslab {

/// A lookup's value together with what the parameterization said about the query.
template <class V>
struct Lookup {
  V value{};
  QueryStatus status = QueryStatus::invalid;
};

template <SampleType S, Parameterization P, class B>
  requires BackendFor<B, S, P::rank>
class LightField {
 public:
  using sample_type = S;
  using parameterization_type = P;
  using backend_type = B;
  using storage_type = typename B::template storage<S, P::rank>;
  using traits_type = sample_traits<S>;
  using value_type = typename traits_type::value_type;
  using accum_type = sample_accum_t<S>;
  using query_type = typename P::query_type;
  using coord_type = typename P::coord_type;
  using index_type = Extents<P::rank>;
  static constexpr std::size_t rank = P::rank;

  /// Queries per chunk of a parallel batch lookup.
  static constexpr std::size_t default_grain = 4096;

  /// A zero-initialized field with the parameterization's extents.
  explicit LightField(const P& param) : param_(param), storage_(param.extents()) {}

  /// Adopts existing storage. @throws Error when its extents differ from the parameterization's.
  LightField(const P& param, storage_type storage) : param_(param), storage_(std::move(storage)) {
    const index_type want = param_.extents();
    const index_type have = storage_.extents();
    if (want != have) {
      std::ostringstream s;
      s << "lightslab::LightField: storage extents (";
      for (std::size_t d = 0; d < rank; ++d) s << (d ? " x " : "") << have[d];
      s << ") differ from the parameterization's (";
      for (std::size_t d = 0; d < rank; ++d) s << (d ? " x " : "") << want[d];
      s << ")";
      throw Error(s.str());
    }
  }

  const P& param() const noexcept { return param_; }
  const storage_type& storage() const noexcept { return storage_; }
  storage_type& storage() noexcept { return storage_; }
  index_type extents() const noexcept { return storage_.extents(); }
  std::size_t size() const noexcept { return storage_.size(); }
  std::size_t size_bytes() const noexcept { return storage_.size_bytes(); }

  // ---- samples ------------------------------------------------------------------------------

  /// The stored sample at a grid index. @pre idx is inside extents()
  S at(const index_type& idx) const noexcept {
    LIGHTSLAB_ASSERT(in_bounds(idx), "grid index out of range");
    return storage_.fetch(idx);
  }
  /// Writes a stored sample. @pre idx is inside extents()
  void set(const index_type& idx, const S& s) noexcept
    requires WritableStorage<storage_type, S, rank>
  {
    LIGHTSLAB_ASSERT(in_bounds(idx), "grid index out of range");
    storage_.store(idx, s);
  }
  /// The query (ray or direction) that the sample at grid index idx represents.
  query_type sample_query(const index_type& idx) const noexcept { return param_.decode(param_.from_grid(to_coord(idx))); }

  /// Sets every sample to encode(fn(sample_query(idx))): fills the field from a function of rays
  /// (or directions). Runs in parallel by default; fn must be safe to call concurrently.
  template <class Fn, ExecutionPolicy E = Parallel>
    requires WritableStorage<storage_type, S, rank> &&
             std::convertible_to<std::invoke_result_t<Fn&, const query_type&>, value_type>
  void fill(Fn&& fn, const E& exec = {}) {
    fill_index([&](const index_type& idx) { return traits_type::encode(fn(sample_query(idx))); }, exec);
  }

  /// Sets every sample to fn(idx) (fn returns a stored sample S).
  template <class Fn, ExecutionPolicy E = Parallel>
    requires WritableStorage<storage_type, S, rank> && std::convertible_to<std::invoke_result_t<Fn&, const index_type&>, S>
  void fill_index(Fn&& fn, const E& exec = {}) {
    const index_type e = extents();
    const std::size_t rows = size() / e[0];  // one task per line along dimension 0
    parallel_for(exec, rows, 64, [&](std::size_t begin, std::size_t end) {
      for (std::size_t r = begin; r < end; ++r) {
        index_type idx{};
        std::size_t rest = r;
        for (std::size_t d = 1; d < rank; ++d) {
          idx[d] = static_cast<std::uint32_t>(rest % e[d]);
          rest /= e[d];
        }
        for (std::uint32_t i = 0; i < e[0]; ++i) {
          idx[0] = i;
          storage_.store(idx, fn(std::as_const(idx)));
        }
      }
    });
  }

  // ---- lookups --------------------------------------------------------------------------------

  /// Filtered value at normalized coordinates (clamped to the edge outside [0, 1]^rank).
  template <ReconstructionFilter F = Linear>
  value_type at_coord(const coord_type& c, F filter = {}) const noexcept {
    return traits_type::decode(sampler_for(filter)(param_.to_grid(c)));
  }

  /// Filtered value along a query, with the query's status. Queries with no coordinates
  /// (parallel, invalid) and backward rays give value_type{}; `outside` queries are clamped
  /// to the edge. The same results as the batch lookup of one query, bit for bit (whose block
  /// setup runs the same operations lane by lane), without its setup of a whole block of
  /// lanes (half of a single lookup's time in a lat-long map).
  template <ReconstructionFilter F = Linear>
  Lookup<value_type> lookup(const query_type& q, F filter = {}) const noexcept {
    Lookup<value_type> r;
    const Encoded<rank> e = param_.encode(q);
    r.status = e.status;
    if (has_coordinates(e.status)) r.value = traits_type::decode(sampler_for(filter)(param_.to_grid(e.coord)));
    return r;
  }

  /// The stored sample nearest to a query (bit-exact; no decoding), with the query's status.
  Lookup<S> nearest_sample(const query_type& q) const noexcept {
    const Encoded<rank> e = param_.encode(q);
    Lookup<S> r;
    r.status = e.status;
    if (has_coordinates(e.status))
      r.value = sampler_for(Nearest{}).sample(param_.to_grid(e.coord));
    return r;
  }

  /// Batch lookup: out[i] = lookup(queries[i]).value, status[i] = its status (status may be
  /// empty). Results are identical to the per-query call, whatever the execution policy.
  /// @pre out.size() == queries.size(), status.empty() || status.size() == queries.size()
  template <ReconstructionFilter F = Linear, ExecutionPolicy E = Parallel>
  void lookup(std::span<const query_type> queries, std::span<value_type> out, std::span<QueryStatus> status = {},
              F filter = {}, const E& exec = {}) const {
    LIGHTSLAB_ASSERT(out.size() == queries.size(), "output span size differs from the query count");
    LIGHTSLAB_ASSERT(status.empty() || status.size() == queries.size(), "status span size differs");
    parallel_for(exec, queries.size(), default_grain, [&](std::size_t begin, std::size_t end) {
      lookup_block(queries.data() + begin, end - begin, out.data() + begin,
                   status.empty() ? nullptr : status.data() + begin, filter);
    });
  }

  /// Lookups at n grid positions given as structure of arrays, on the calling thread: out[i] is
  /// the filtered value at (g[0][i], ..., g[rank - 1][i]). For positions that the
  /// parameterization's encode_grid_block gave for queries with coordinates, out[i] is
  /// lookup(query).value bit for bit (the same taps and kernel), without encoding the queries
  /// again: for callers that encoded them already (the renderer's culled pass 1).
  template <ReconstructionFilter F = Linear>
  void lookup_grid(const std::array<const float*, rank>& g, std::size_t n, value_type* out, F filter = {}) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
    const auto sampler = sampler_for(filter);
    for (std::size_t i = 0; i < n; i += W) {
      const std::size_t m = n - i < W ? n - i : W;
      float gb[rank][W];
      for (std::size_t d = 0; d < rank; ++d) {
        if (m == W) {
          std::memcpy(gb[d], g[d] + i, sizeof gb[d]);  // whole registers: the taps' loads forward from them
        } else {
          for (std::size_t k = 0; k < W; ++k) gb[d][k] = g[d][i + (k < m ? k : m - 1)];
        }
      }
      if constexpr (requires { sampler.taps(gb, std::declval<typename decltype(sampler)::TapBlock&>()); }) {
        typename decltype(sampler)::TapBlock taps;
        sampler.taps(gb, taps);
        interpolate_block(sampler, taps, nullptr, m, out + i);
      } else {
        for (std::size_t k = 0; k < m; ++k) {
          coord_type p;
          for (std::size_t d = 0; d < rank; ++d) p[static_cast<int>(d)] = gb[d][k];
          out[i + k] = traits_type::decode(sampler(p));
        }
      }
    }
  }

  /// Batch lookup at normalized coordinates (what pass 2 does with a frame of codes).
  template <ReconstructionFilter F = Linear, ExecutionPolicy E = Parallel>
  void lookup_coords(std::span<const coord_type> coords, std::span<value_type> out, F filter = {},
                     const E& exec = {}) const {
    LIGHTSLAB_ASSERT(out.size() == coords.size(), "output span size differs from the coordinate count");
    parallel_for(exec, coords.size(), default_grain, [&](std::size_t begin, std::size_t end) {
      // A block of grid positions at a time through lookup_grid (the block taps and kernel, the
      // same bits as at_coord: the sampler at to_grid(c)).
      constexpr std::size_t W = detail::block_lanes;
      float g[rank][W];
      std::array<const float*, rank> rows{};
      for (std::size_t d = 0; d < rank; ++d) rows[d] = g[d];
      for (std::size_t i = begin; i < end; i += W) {
        const std::size_t m = end - i < W ? end - i : W;
        for (std::size_t k = 0; k < m; ++k) {
          const coord_type p = param_.to_grid(coords[i + k]);
          for (std::size_t d = 0; d < rank; ++d) g[d][k] = p[static_cast<int>(d)];
        }
        lookup_grid(rows, m, out.data() + i, filter);
      }
    });
  }

 private:
  /// The one lookup loop, shared by the per-query and batch calls. Queries go in blocks of
  /// detail::block_lanes: the setup (encode, to_grid, filter taps) runs for the whole block in
  /// structure-of-arrays form, where the parameterization and the sampler offer it (TwoPlane,
  /// LinearSampler: lane-wise vector code), then each query is reconstructed on its own, the
  /// next block's setup running before this block's reconstruction (two blocks in flight). A
  /// short last block is padded with copies of its last query, so every query, whatever its
  /// block or position in it, goes through the same arithmetic: results are bit-identical to
  /// the per-query path (encode, to_grid, sampler) for any n and any split of a batch.
  template <ReconstructionFilter F>
  void lookup_block(const query_type* q, std::size_t n, value_type* out, QueryStatus* status, F filter) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
    const auto sampler = sampler_for(filter);
    using Sampler = std::remove_const_t<decltype(sampler)>;
    float g[rank][W];
    if constexpr (requires(typename Sampler::TapBlock& t) { sampler.taps(g, t); }) {
      // Two blocks in flight: block i + 1 is encoded and its taps found before block i is
      // interpolated, so that the interpolation's loads need not wait for the setup's chain.
      typename Sampler::TapBlock taps[2];
      QueryStatus st[2][W];
      const auto prepare = [&](std::size_t i, std::size_t slot) {
        encode_block_at(q, n, i, g, st[slot]);
        sampler.taps(g, taps[slot]);
      };
      if (n > 0) prepare(0, 0);
      std::size_t slot = 0;
      for (std::size_t i = 0; i < n; i += W, slot ^= 1) {
        const std::size_t m = n - i < W ? n - i : W;
        if (i + W < n) prepare(i + W, slot ^ 1);
        interpolate_block(sampler, taps[slot], st[slot], m, out + i);
        if (status)
          for (std::size_t k = 0; k < m; ++k) status[i + k] = st[slot][k];
      }
    } else {
      QueryStatus st[W];
      for (std::size_t i = 0; i < n; i += W) {
        const std::size_t m = n - i < W ? n - i : W;
        encode_block_at(q, n, i, g, st);
        for (std::size_t k = 0; k < m; ++k) {
          coord_type p;
          for (std::size_t d = 0; d < rank; ++d) p[static_cast<int>(d)] = g[d][k];
          out[i + k] = has_coordinates(st[k]) ? traits_type::decode(sampler(p)) : value_type{};
        }
        if (status)
          for (std::size_t k = 0; k < m; ++k) status[i + k] = st[k];
      }
    }
  }

  /// out[k] = the decoded value at lane k of taps t, for k < m (value_type{} where st[k] has no
  /// coordinates; st null: every lane has them), the same bits whichever way: where the sampler
  /// offers interior_lanes and the values are its channels as they are (Rgb), its lanes inside
  /// the grid straight into out, then the rest lane by lane; where the sample type decodes a
  /// block of accumulators at once (decode_lanes: Covered<Direction3>), the lanes' accumulators
  /// through it; else lane by lane through the sampler.
  template <class Sampler>
  [[gnu::always_inline]] static void interpolate_block(const Sampler& sampler, const typename Sampler::TapBlock& t,
                                                       const QueryStatus* st, std::size_t m, value_type* out) noexcept {
    constexpr std::size_t W = detail::block_lanes;
    const auto has = [st](std::size_t k) { return st == nullptr || has_coordinates(st[k]); };
#if defined(LIGHTSLAB_VECTOR_EXT) && defined(LIGHTSLAB_QUAD_AVX)
    if constexpr (requires { requires Sampler::block_interior; requires traits_type::decodes_as_is; } &&
                  sizeof(value_type) == 3 * sizeof(float) && std::is_trivially_copyable_v<value_type>) {
      const std::uint32_t done = sampler.interior_lanes(t, m, reinterpret_cast<float*>(out));
      bool all_ok = true;
      if (st)
        for (std::size_t k = 0; k < m; ++k) all_ok &= st[k] == QueryStatus::ok;
      if (done == (1u << m) - 1u && all_ok) return;
      for (std::size_t k = 0; k < m; ++k) {
        if (!has(k)) out[k] = value_type{};
        else if (!(done >> k & 1u)) out[k] = traits_type::decode(sampler(t, k));
      }
      return;
    }
#endif
    if constexpr (requires(const accum_type (&acc)[W], value_type* o) { traits_type::decode_lanes(acc, m, o); }) {
      accum_type acc[W]{};
      for (std::size_t k = 0; k < m; ++k)
        if (has(k)) acc[k] = sampler(t, k);
      traits_type::decode_lanes(acc, m, out);
      if (st)
        for (std::size_t k = 0; k < m; ++k)
          if (!has(k)) out[k] = value_type{};
    } else {
      for (std::size_t k = 0; k < m; ++k) out[k] = has(k) ? traits_type::decode(sampler(t, k)) : value_type{};
    }
  }

  /// g and st of the block of queries q[i, i + W) of n (a short last block padded with copies of
  /// its last query, so that every query goes through the same arithmetic).
  void encode_block_at(const query_type* q, std::size_t n, std::size_t i, float (&g)[rank][detail::block_lanes],
                       QueryStatus* st) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
    const std::size_t m = n - i < W ? n - i : W;
    if (m == W) {
      encode_grid_block(q + i, g, st);
    } else if constexpr (requires { param_.encode_grid_block(q, g, st); }) {
      query_type pad[W];
#if defined(LIGHTSLAB_VECTOR_EXT)
      if constexpr (std::is_trivially_copyable_v<query_type> && sizeof(query_type) % sizeof(float) == 0) {
        detail::pad_records<sizeof(query_type) / sizeof(float)>(q + i, m, pad);  // see there: no stall
      } else
#endif
      {
        for (std::size_t k = 0; k < W; ++k) pad[k] = q[i + (k < m ? k : m - 1)];
      }
      encode_grid_block(pad, g, st);
    } else {  // one query at a time anyway: encode only the m real ones, copy the last into the rest
      encode_grid_lanes(q + i, m, g, st);
      for (std::size_t k = m; k < W; ++k) {
        for (std::size_t d = 0; d < rank; ++d) g[d][k] = g[d][m - 1];
        st[k] = st[m - 1];
      }
    }
  }

  /// g[d][k] = to_grid(encode(q[k]).coord)[d], st[k] = its status, for a block of queries:
  /// the parameterization's own block encoder when it has one, else one query at a time.
  void encode_grid_block(const query_type* q, float (&g)[rank][detail::block_lanes], QueryStatus* st) const noexcept {
    if constexpr (requires { param_.encode_grid_block(q, g, st); }) {
      param_.encode_grid_block(q, g, st);
    } else {
      encode_grid_lanes(q, detail::block_lanes, g, st);
    }
  }
  void encode_grid_lanes(const query_type* q, std::size_t m, float (&g)[rank][detail::block_lanes],
                         QueryStatus* st) const noexcept {
    for (std::size_t k = 0; k < m; ++k) {
      const Encoded<rank> e = param_.encode(q[k]);
      const coord_type gk = param_.to_grid(e.coord);
      for (std::size_t d = 0; d < rank; ++d) g[d][k] = gk[static_cast<int>(d)];
      st[k] = e.status;
    }
  }

  /// The sampler of every lookup: across the parameterization's seams where it has them
  /// (backend/seam.hpp), else the storage's own, clamping to the edge.
  template <ReconstructionFilter F>
  auto sampler_for(F filter) const noexcept {
    if constexpr (SeamAware<P>) {
      return make_seam_sampler(storage_, param_, filter);
    } else {
      return make_sampler(storage_, filter);
    }
  }

  bool in_bounds(const index_type& idx) const noexcept {
    const index_type e = extents();
    for (std::size_t d = 0; d < rank; ++d)
      if (idx[d] >= e[d]) return false;
    return true;
  }
  static coord_type to_coord(const index_type& idx) noexcept {
    coord_type c;
    for (std::size_t d = 0; d < rank; ++d) c[static_cast<int>(d)] = static_cast<float>(idx[d]);
    return c;
  }

  [[no_unique_address]] P param_;
  storage_type storage_;
};

}  // namespace lightslab
