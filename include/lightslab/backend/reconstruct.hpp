// SPDX-License-Identifier: MIT
/// @file
/// Reconstruction of a sample accumulator at a continuous grid position, for any storage.
///
/// A *sampler* is prepared once per storage and filter (`make_sampler(storage, Linear{})`) and then
/// evaluated at many grid positions; `reconstruct(storage, g, filter)` is the sampler of one call.
/// `Linear` evaluates nested linear interpolations, innermost along dimension 0: in rank 4 that is
/// the quadrilinear interpolation of the 16 surrounding samples, exact (to float rounding) for any
/// function multilinear in the grid position. `Nearest` returns the closest sample. Both clamp to
/// the edge (positions below 0 or above n - 1 go to the border; NaN goes to 0).
/// Storages exposing `data()` and `strides()` (dense CPU storage) take a pointer-arithmetic path;
/// others go through `fetch(index)`, so a vector-quantized storage is sampled without
/// decompressing. Both paths give identical results.
/// Batch lookups prepare the taps of detail::block_lanes positions at once (LinearSampler::taps,
/// lane-wise vector code equal bit for bit to axis_tap) and then reconstruct each lane.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>

#include <glm/vec2.hpp>
#include <glm/vec4.hpp>

#include "../concepts/backend.hpp"
#include "../detail/simd.hpp"
#include "filter.hpp"

namespace lightslab {

namespace detail {

/// What a linear filter needs to know of one dimension of n samples.
struct Axis {
  float top;                // n - 1
  std::uint32_t last_cell;  // the last valid lower index: n - 2 (0 when n == 1)
  std::uint32_t has_next;   // 1 when an upper neighbour exists (n > 1)
};

inline Axis make_axis(std::uint32_t n) noexcept {
  return {static_cast<float>(n - 1), n > 1 ? n - 2 : 0u, n > 1 ? 1u : 0u};
}

/// Lower tap index and upper weight of position x, clamped to the edge.
struct Tap {
  std::uint32_t i0;
  float f;
};

inline Tap axis_tap(float x, const Axis& a) noexcept {
  x = x > 0.0f ? x : 0.0f;  // also NaN -> 0
  x = x < a.top ? x : a.top;
  std::uint32_t i = static_cast<std::uint32_t>(static_cast<std::int32_t>(x));
  i = i < a.last_cell ? i : a.last_cell;
  return {i, x - static_cast<float>(static_cast<std::int32_t>(i))};
}

inline std::uint32_t nearest_index(float x, const Axis& a) noexcept {
  x = x > 0.0f ? x : 0.0f;
  x = x < a.top ? x : a.top;
  return static_cast<std::uint32_t>(static_cast<std::int32_t>(x + 0.5f));
}

template <std::size_t N>
inline Accum<N> lerp_accum(const Accum<N>& a, const Accum<N>& b, float f) noexcept {
  Accum<N> r;
  const float g = 1.0f - f;
#if defined(__FMA__)
  // Fused explicitly, so that the compiler's contraction of `g * a + f * b` cannot differ
  // between the dense and the fetch paths (or between call sites) when FMA is available.
  for (std::size_t c = 0; c < N; ++c) r[c] = std::fma(f, b[c], g * a[c]);
#else
  for (std::size_t c = 0; c < N; ++c) r[c] = g * a[c] + f * b[c];
#endif
  return r;
}

/// Dense path: p points at the sample with all lower indices; dimensions D and below remain.
template <SampleType S, std::size_t R, std::size_t D>
inline sample_accum_t<S> lerp_dense(const S* p, const std::array<std::size_t, R>& step,
                                    const std::array<float, R>& f) noexcept {
  using T = sample_traits<S>;
  if constexpr (D == 0) {
    return lerp_accum(T::load(p[0]), T::load(p[step[0]]), f[0]);
  } else {
    return lerp_accum(lerp_dense<S, R, D - 1>(p, step, f), lerp_dense<S, R, D - 1>(p + step[D], step, f), f[D]);
  }
}

/// Generic path through fetch(index).
template <class St, SampleType S, std::size_t R, std::size_t D>
inline sample_accum_t<S> lerp_fetch(const St& st, Extents<R> idx, const std::array<std::uint32_t, R>& next,
                                    const std::array<float, R>& f) noexcept {
  using T = sample_traits<S>;
  if constexpr (D == 0) {
    const auto a = T::load(st.fetch(idx));
    idx[0] += next[0];
    return lerp_accum(a, T::load(st.fetch(idx)), f[0]);
  } else {
    const auto a = lerp_fetch<St, S, R, D - 1>(st, idx, next, f);
    idx[D] += next[D];
    return lerp_accum(a, lerp_fetch<St, S, R, D - 1>(st, idx, next, f), f[D]);
  }
}

template <class St>
concept DenseStorage = requires(const St& st) {
  { st.data() };
  { st.strides() };
};

}  // namespace detail

/// Linear (bilinear, quadrilinear) reconstruction of a storage, prepared for many lookups.
template <class St>
  requires SampleType<typename St::sample_type>
class LinearSampler {
 public:
  using sample_type = typename St::sample_type;
  using accum_type = sample_accum_t<sample_type>;
  static constexpr std::size_t rank = St::rank;
  using position_type = glm::vec<static_cast<int>(rank), float>;
  static_assert(InterpolableSample<sample_type>,
                "Linear reconstruction needs an interpolable sample type; use Nearest");

  explicit LinearSampler(const St& st) noexcept : st_(&st) {
    const auto& e = st.extents();
    for (std::size_t d = 0; d < rank; ++d) {
      axes_[d] = detail::make_axis(e[d]);
      next_[d] = axes_[d].has_next;
    }
    if constexpr (detail::DenseStorage<St>) {
      for (std::size_t d = 0; d < rank; ++d) {
        stride_[d] = st.strides()[d];
        step_[d] = next_[d] ? stride_[d] : 0;
      }
      std::size_t last = 0;  // the largest offset, of the sample with all indices at their maximum
      for (std::size_t d = 0; d < rank; ++d) last += std::size_t{e[d] - 1} * stride_[d];
      small_offsets_ = last <= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max());
    }
  }

  /// The filtered accumulator at grid position g.
  accum_type operator()(const position_type& g) const noexcept {
    Extents<rank> i0;
    std::array<float, rank> f;
    for (std::size_t d = 0; d < rank; ++d) {
      const detail::Tap t = detail::axis_tap(g[static_cast<int>(d)], axes_[d]);
      i0[d] = t.i0;
      f[d] = t.f;
    }
    return at_taps(i0, f);
  }

  /// The taps of detail::block_lanes grid positions at once, structure of arrays: for lane i,
  /// i0[d][i] and f[d][i] are axis_tap(g[d][i]) of dimension d (bit for bit).
  /// For dense storage whose offsets fit in int32 (small_offsets_), base[i] is also the
  /// offset of the lower corner sample of lane i.
  struct TapBlock {
    std::int32_t i0[rank][detail::block_lanes];
    float f[rank][detail::block_lanes];
    std::int32_t base[detail::block_lanes];
  };
  void taps(const float (&g)[rank][detail::block_lanes], TapBlock& t) const noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
    detail::i32xN base{};
#endif
    for (std::size_t d = 0; d < rank; ++d) {
#if defined(LIGHTSLAB_VECTOR_EXT)
      const detail::f32xN x = detail::clamp0(detail::load(g[d]), detail::splat(axes_[d].top));
      const detail::i32xN i =
          detail::min(detail::to_int(x), detail::i32xN{} + static_cast<std::int32_t>(axes_[d].last_cell));
      detail::store(t.i0[d], i);
      detail::store(t.f[d], x - detail::to_float(i));
      if constexpr (detail::DenseStorage<St>) base += i * static_cast<std::int32_t>(small_offsets_ ? stride_[d] : 0);
#else
      for (std::size_t k = 0; k < detail::block_lanes; ++k) {
        const detail::Tap a = detail::axis_tap(g[d][k], axes_[d]);
        t.i0[d][k] = static_cast<std::int32_t>(a.i0);
        t.f[d][k] = a.f;
      }
#endif
    }
#if defined(LIGHTSLAB_VECTOR_EXT)
    detail::store(t.base, base);
#else
    for (std::size_t k = 0; k < detail::block_lanes; ++k) {
      std::int32_t b = 0;
      if constexpr (detail::DenseStorage<St>)
        for (std::size_t d = 0; d < rank; ++d) b += t.i0[d][k] * static_cast<std::int32_t>(small_offsets_ ? stride_[d] : 0);
      t.base[k] = b;
    }
#endif
  }
  /// The filtered accumulator at the taps of lane k of a block (== operator() of its position).
  accum_type operator()(const TapBlock& t, std::size_t k) const noexcept {
    std::array<float, rank> f;
    for (std::size_t d = 0; d < rank; ++d) f[d] = t.f[d][k];
    if constexpr (detail::DenseStorage<St>) {
      if (small_offsets_)
        return detail::lerp_dense<sample_type, rank, rank - 1>(st_->data() + t.base[k], step_, f);
    }
    Extents<rank> i0;
    for (std::size_t d = 0; d < rank; ++d) i0[d] = static_cast<std::uint32_t>(t.i0[d][k]);
    return at_taps(i0, f);
  }

 private:
  /// Interpolation between the samples at lower indices i0 and i0 + 1 (clamped) with upper weights f.
  accum_type at_taps(const Extents<rank>& i0, const std::array<float, rank>& f) const noexcept {
    if constexpr (detail::DenseStorage<St>) {
      std::size_t base = 0;
      for (std::size_t d = 0; d < rank; ++d) base += std::size_t{i0[d]} * stride_[d];
      return detail::lerp_dense<sample_type, rank, rank - 1>(st_->data() + base, step_, f);
    } else {
      return detail::lerp_fetch<St, sample_type, rank, rank - 1>(*st_, i0, next_, f);
    }
  }

  const St* st_;
  std::array<detail::Axis, rank> axes_{};
  std::array<std::uint32_t, rank> next_{};
  std::array<std::size_t, rank> stride_{}, step_{};
  bool small_offsets_ = false;  ///< dense, and every sample offset fits in int32
};

/// Nearest-sample reconstruction of a storage, prepared for many lookups.
template <class St>
  requires SampleType<typename St::sample_type>
class NearestSampler {
 public:
  using sample_type = typename St::sample_type;
  using accum_type = sample_accum_t<sample_type>;
  static constexpr std::size_t rank = St::rank;
  using position_type = glm::vec<static_cast<int>(rank), float>;

  explicit NearestSampler(const St& st) noexcept : st_(&st) {
    for (std::size_t d = 0; d < rank; ++d) axes_[d] = detail::make_axis(st.extents()[d]);
  }
  /// Grid index of the sample nearest to g.
  Extents<rank> index(const position_type& g) const noexcept {
    Extents<rank> idx;
    for (std::size_t d = 0; d < rank; ++d) idx[d] = detail::nearest_index(g[static_cast<int>(d)], axes_[d]);
    return idx;
  }
  /// The stored sample nearest to g.
  sample_type sample(const position_type& g) const noexcept { return st_->fetch(index(g)); }
  accum_type operator()(const position_type& g) const noexcept { return sample_traits<sample_type>::load(sample(g)); }

 private:
  const St* st_;
  std::array<detail::Axis, rank> axes_{};
};

template <class St>
LinearSampler<St> make_sampler(const St& st, Linear) noexcept {
  return LinearSampler<St>(st);
}
template <class St>
NearestSampler<St> make_sampler(const St& st, Nearest) noexcept {
  return NearestSampler<St>(st);
}

/// The grid index of the sample a Nearest lookup at grid position g returns, in extents e.
template <std::size_t R, int L>
  requires(static_cast<std::size_t>(L) == R)
inline Extents<R> nearest_grid_index(const Extents<R>& e, const glm::vec<L, float>& g) noexcept {
  Extents<R> idx;
  for (std::size_t d = 0; d < R; ++d) idx[d] = detail::nearest_index(g[static_cast<int>(d)], detail::make_axis(e[d]));
  return idx;
}

/// The filtered accumulator of storage st at grid position g (a sampler of one call).
template <class St, ReconstructionFilter F>
  requires SampleType<typename St::sample_type>
inline sample_accum_t<typename St::sample_type> reconstruct(
    const St& st, const glm::vec<static_cast<int>(St::rank), float>& g, F filter) noexcept {
  return make_sampler(st, filter)(g);
}

}  // namespace lightslab
