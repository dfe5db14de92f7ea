// SPDX-License-Identifier: MIT
/// @file
/// `visit_taps(field, query, fn)`: the samples that linear reconstruction of `query` blends,
/// each with its weight, for reconstructions the sample traits cannot express (e.g. decoding
/// every tap of an environment-map coordinate code to a direction before blending them, so a
/// code interpolated across a seam of the map stays meaningful: render/two_pass.hpp).
///
/// The taps are those of `Linear`: the 2^rank grid samples around `to_grid(encode(query))`,
/// clamped to the edge exactly as the samplers clamp (backend/reconstruct.hpp), so the weighted
/// sum of `sample_traits<S>::load(tap)` is the field's own `Linear` reconstruction (up to the
/// order of float additions). Weights are products of per-dimension linear weights; they sum to
/// 1 and may be 0 (a corner beyond a grid of one sample in a dimension is the same sample, with
/// weight 0). Queries without coordinates (parallel, backward, invalid) visit nothing. A SlabSet
/// visits the taps of the slab it selects for the ray.
/// Seam-aware (wrapping) parameterizations are not continued across their seams here: the taps
/// clamp, as TwoPlane's do.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>

#include "../backend/reconstruct.hpp"
#include "light_field.hpp"
#include "slab_set.hpp"

namespace lightslab {

/// Calls `fn(const S& sample, float weight)` for each tap of the grid position g (what
/// to_grid(encode(query).coord) gives for a query with coordinates).
template <SampleType S, Parameterization P, class B, class Fn>
void visit_taps_at(const LightField<S, P, B>& field, const typename P::coord_type& g, Fn&& fn) {
  constexpr std::size_t R = P::rank;
  const Extents<R> ext = field.extents();
  std::array<std::uint32_t, R> i0{}, next{};
  std::array<float, R> f{};
  for (std::size_t d = 0; d < R; ++d) {
    const detail::Axis a = detail::make_axis(ext[d]);
    const detail::Tap t = detail::axis_tap(g[static_cast<int>(d)], a);
    i0[d] = t.i0;
    f[d] = t.f;
    next[d] = a.has_next;
  }
  for (std::uint32_t corner = 0; corner < (1u << R); ++corner) {
    Extents<R> idx{};
    float w = 1.0f;
    for (std::size_t d = 0; d < R; ++d) {
      const bool up = (corner >> d) & 1u;
      idx[d] = i0[d] + (up ? next[d] : 0u);
      w *= up ? f[d] : 1.0f - f[d];
    }
    fn(field.storage().fetch(idx), w);
  }
}

/// Calls `fn(const S& sample, float weight)` for each tap of `query`; returns the query's status.
template <SampleType S, Parameterization P, class B, class Fn>
QueryStatus visit_taps(const LightField<S, P, B>& field, const typename P::query_type& query, Fn&& fn) {
  const Encoded<P::rank> e = field.param().encode(query);
  if (!has_coordinates(e.status)) return e.status;
  visit_taps_at(field, field.param().to_grid(e.coord), std::forward<Fn>(fn));
  return e.status;
}

/// The taps of a ray in a SlabSet: those of the slab the set selects for it (as its lookup does).
template <SampleType S, class B, class Fn>
QueryStatus visit_taps(const SlabSet<S, B>& set, const Ray& ray, Fn&& fn) {
  return visit_taps(set[set.select(ray)], ray, std::forward<Fn>(fn));
}

}  // namespace lightslab
