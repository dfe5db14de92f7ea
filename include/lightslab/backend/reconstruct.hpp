// SPDX-License-Identifier: MIT
/// @file
/// Reconstruction of a sample accumulator at a continuous grid position, for any storage:
/// `reconstruct(storage, grid_position, Nearest{} | Linear{})`.
///
/// `Linear` evaluates nested linear interpolations, innermost along dimension 0: in rank 4 that
/// is the quadrilinear interpolation of the 16 surrounding samples, exact (to float rounding)
/// for any function multilinear in the grid position. Storages exposing `data()` and `strides()`
/// (dense CPU storage) take a pointer-arithmetic path; others go through `fetch(index)` (so a
/// vector-quantized storage is sampled without decompressing). Both give identical results.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <glm/vec2.hpp>
#include <glm/vec4.hpp>

#include "../concepts/backend.hpp"
#include "filter.hpp"

namespace lightslab {

namespace detail {

/// Per-dimension taps of a clamped-to-edge linear filter: lower index, whether an upper
/// neighbour exists, and the weight of the upper one.
struct AxisTaps {
  std::uint32_t i0;
  std::uint32_t has_next;  // 0 or 1
  float f;
};

inline AxisTaps axis_taps(float x, std::uint32_t n) noexcept {
  const float top = static_cast<float>(n - 1);
  if (!(x > 0.0f)) x = 0.0f;  // also NaN
  if (x > top) x = top;
  const std::uint32_t last_cell = n > 1 ? n - 2 : 0;
  std::uint32_t i = static_cast<std::uint32_t>(x);
  if (i > last_cell) i = last_cell;
  return {i, n > 1 ? 1u : 0u, x - static_cast<float>(i)};
}

inline std::uint32_t nearest_index(float x, std::uint32_t n) noexcept {
  const float top = static_cast<float>(n - 1);
  if (!(x > 0.0f)) x = 0.0f;
  if (x > top) x = top;
  std::uint32_t i = static_cast<std::uint32_t>(x + 0.5f);
  return i > n - 1 ? n - 1 : i;
}

template <std::size_t N>
inline Accum<N> lerp_accum(const Accum<N>& a, const Accum<N>& b, float f) noexcept {
  Accum<N> r;
  const float g = 1.0f - f;
  for (std::size_t c = 0; c < N; ++c) r[c] = g * a[c] + f * b[c];
  return r;
}

/// Dense path: p points at the sample with all lower indices; dimension D and below remain.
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
inline sample_accum_t<S> lerp_fetch(const St& st, Extents<R> idx, const std::array<AxisTaps, R>& taps) noexcept {
  using T = sample_traits<S>;
  if constexpr (D == 0) {
    const auto a = T::load(st.fetch(idx));
    idx[0] += taps[0].has_next;
    return lerp_accum(a, T::load(st.fetch(idx)), taps[0].f);
  } else {
    const auto a = lerp_fetch<St, S, R, D - 1>(st, idx, taps);
    idx[D] += taps[D].has_next;
    return lerp_accum(a, lerp_fetch<St, S, R, D - 1>(st, idx, taps), taps[D].f);
  }
}

template <class St>
concept DenseStorage = requires(const St& st) {
  { st.data() };
  { st.strides() };
};

}  // namespace detail

/// Reconstructs the filtered accumulator of the sample grid `st` at grid position g.
template <class St>
  requires SampleType<typename St::sample_type>
inline sample_accum_t<typename St::sample_type> reconstruct(
    const St& st, const glm::vec<static_cast<int>(St::rank), float>& g, Linear) noexcept {
  using S = typename St::sample_type;
  constexpr std::size_t R = St::rank;
  static_assert(InterpolableSample<S>, "Linear reconstruction needs an interpolable sample type; use Nearest");
  const auto& e = st.extents();
  std::array<detail::AxisTaps, R> taps;
  for (std::size_t d = 0; d < R; ++d) taps[d] = detail::axis_taps(g[static_cast<int>(d)], e[d]);
  if constexpr (detail::DenseStorage<St>) {
    const auto& stride = st.strides();
    std::array<std::size_t, R> step;
    std::array<float, R> f;
    std::size_t base = 0;
    for (std::size_t d = 0; d < R; ++d) {
      base += std::size_t{taps[d].i0} * stride[d];
      step[d] = taps[d].has_next ? stride[d] : 0;
      f[d] = taps[d].f;
    }
    return detail::lerp_dense<S, R, R - 1>(st.data() + base, step, f);
  } else {
    Extents<R> idx;
    for (std::size_t d = 0; d < R; ++d) idx[d] = taps[d].i0;
    return detail::lerp_fetch<St, S, R, R - 1>(st, idx, taps);
  }
}

template <class St>
  requires SampleType<typename St::sample_type>
inline sample_accum_t<typename St::sample_type> reconstruct(
    const St& st, const glm::vec<static_cast<int>(St::rank), float>& g, Nearest) noexcept {
  using S = typename St::sample_type;
  constexpr std::size_t R = St::rank;
  const auto& e = st.extents();
  Extents<R> idx;
  for (std::size_t d = 0; d < R; ++d) idx[d] = detail::nearest_index(g[static_cast<int>(d)], e[d]);
  return sample_traits<S>::load(st.fetch(idx));
}

/// The grid index of the sample a Nearest lookup at g returns.
template <std::size_t R, int L>
  requires(static_cast<std::size_t>(L) == R)
inline Extents<R> nearest_grid_index(const Extents<R>& e, const glm::vec<L, float>& g) noexcept {
  Extents<R> idx;
  for (std::size_t d = 0; d < R; ++d) idx[d] = detail::nearest_index(g[static_cast<int>(d)], e[d]);
  return idx;
}

}  // namespace lightslab
