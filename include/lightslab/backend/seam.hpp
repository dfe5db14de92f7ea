// SPDX-License-Identifier: MIT
/// @file
/// Reconstruction across the seams of a rank-2 parameterization (environment maps).
///
/// A parameterization that models `SeamAware` says, through `remap_texel(glm::ivec2)`, which
/// in-grid texel is the true neighbour of a texel up to one step outside the grid: a lat-long map
/// wraps around in u and continues over the poles, an octahedral map folds its edges, a cube map
/// steps onto the adjacent face (a cube map's strip also needs `remap_tap(anchor, t)`: its inner
/// face boundaries are not neighbours on the sphere, so every tap is continued from the face of
/// the texel holding the lookup position). The samplers here take the four taps of a bilinear footprint
/// (or the one of a nearest lookup) and send the ones outside the grid through remap_texel, so a
/// lookup just across a seam blends the texels that are neighbours on the sphere instead of
/// clamping to the edge. Positions are first clamped to [-1, n] per dimension (NaN to 0), so a
/// tap is never more than one texel outside. The arithmetic (lerp along x, then y) is that of
/// LinearSampler, so away from the seams both give the same values.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstring>

#include <glm/vec2.hpp>

#include "../concepts/backend.hpp"
#include "../concepts/parameterization.hpp"
#include "../detail/simd.hpp"
#include "reconstruct.hpp"

namespace lightslab {

/// A rank-2 parameterization whose texel neighbourhoods continue across its seams.
template <class P>
concept SeamAware = Parameterization<P> && P::rank == 2 && requires(const P& p, glm::ivec2 t) {
  { p.remap_texel(t) } -> std::convertible_to<glm::ivec2>;
};

namespace detail {

/// Lower texel and upper weight of position x on a grid of n texels, x clamped to [-1, n].
inline void seam_tap(float x, std::uint32_t n, int& i0, float& f) noexcept {
  const float hi = static_cast<float>(n);
  if (!(x == x)) x = 0.0f;  // NaN
  x = x > -1.0f ? x : -1.0f;
  x = x < hi ? x : hi;
  const float fl = std::floor(x);
  i0 = static_cast<int>(fl);
  f = x - fl;
  if (i0 >= static_cast<int>(n)) {  // x == n: the footprint [n - 1, n] with all weight on n
    i0 = static_cast<int>(n) - 1;
    f = 1.0f;
  }
}

/// A parameterization whose taps depend on where the footprint is anchored (a cube map's strip:
/// a tap beside a face belongs to the neighbouring face on the sphere, not in the strip).
template <class P>
concept AnchoredSeams = requires(const P& p, glm::ivec2 a, glm::ivec2 t) {
  { p.remap_tap(a, t) } -> std::convertible_to<glm::ivec2>;
};

/// The texel holding grid position (gx, gy), clamped to the grid: the anchor of its footprint.
inline glm::ivec2 seam_anchor(float gx, float gy, std::uint32_t w, std::uint32_t h) noexcept {
  auto a = [](float g, std::uint32_t n) {
    if (!(g == g)) g = 0.0f;
    const float r = std::floor(std::clamp(g, -1.0f, static_cast<float>(n)) + 0.5f);
    return std::clamp(static_cast<int>(r), 0, static_cast<int>(n) - 1);
  };
  return {a(gx, w), a(gy, h)};
}

template <class St, class P>
inline typename St::sample_type seam_fetch(const St& st, const P& p, int x, int y, glm::ivec2 anchor) noexcept {
  const auto& e = st.extents();
  const int w = static_cast<int>(e[0]), h = static_cast<int>(e[1]);
  glm::ivec2 t{x, y};
  if constexpr (AnchoredSeams<P>) {
    t = p.remap_tap(anchor, t);
  } else if (x < 0 || y < 0 || x >= w || y >= h) {
    t = p.remap_texel(t);
  }
  t.x = std::clamp(t.x, 0, w - 1);  // a remap that still points outside is clamped, never read out of bounds
  t.y = std::clamp(t.y, 0, h - 1);
  return st.fetch(Extents<2>{static_cast<std::uint32_t>(t.x), static_cast<std::uint32_t>(t.y)});
}

}  // namespace detail

namespace detail {

#if defined(LIGHTSLAB_QUAD_AVX)
/// Whether a bilinear seam lookup of samples S in storage St runs in the AVX kernel below:
/// dense storage, and 4 raw float/Half channels (or a covered 3-channel code), or 3 raw
/// channels where St is padded (Rgb<Half>, the environment maps' sample).
template <class S, class St>
inline constexpr bool uses_bilinear_kernel =
    DenseStorage<St> && uses_quad_kernel<S, St> && sample_traits<S>::channels != 2;

/// Bilinear interpolation of the 2x2 samples at p00, p10 (upper in x), p01, p11 (upper in y) in
/// AVX registers: lerp_accum along x, then y, lane for lane (fma(f, b, (1 - f) * a)), so the
/// result is bit-identical to the nested scalar lerps of SeamLinearSampler.
/// (The four lanes: the channels and one lane of padding. gx = 1 - fx, gy = 1 - fy: a caller
/// may have them for a block of lanes.)
template <class S>
[[gnu::always_inline]] inline __m128 lerp_bilinear_avx4(const S* p00, const S* p10, const S* p01, const S* p11, float fx,
                                                       float fy, float gx, float gy) noexcept {
  const __m256 lo = load_split4(p00, p01);  // [t00 | t01]
  const __m256 hi = load_split4(p10, p11);  // [t10 | t11]
  const __m256 ab = lerp8(lo, hi, fx, gx);  // [a | b]
  return lerp4(_mm256_castps256_ps128(ab), _mm256_extractf128_ps(ab, 1), fy, gy);
}
/// The three low lanes of r at p (the fourth lane is the kernels' padding).
[[gnu::always_inline]] inline void store3(float* p, __m128 r) noexcept {
  _mm_storel_pi(reinterpret_cast<__m64*>(p), r);
  _mm_store_ss(p + 2, _mm_movehl_ps(r, r));
}
template <class S>
[[gnu::always_inline]] inline sample_accum_t<S> lerp_bilinear_avx(const S* p00, const S* p10, const S* p01, const S* p11, float fx,
                                           float fy) noexcept {
  const __m128 r = lerp_bilinear_avx4(p00, p10, p01, p11, fx, fy, 1.0f - fx, 1.0f - fy);
  alignas(16) float out[4];
  _mm_store_ps(out, r);
  sample_accum_t<S> acc;
  for (std::size_t c = 0; c < sample_traits<S>::channels; ++c) acc[c] = out[c];
  return acc;
}
#endif

}  // namespace detail

/// Bilinear reconstruction across seams.
///
/// A footprint wholly inside the grid reads its four texels directly (for a dense storage, by
/// offset, and with the AVX kernel where the sample type allows); one that touches a seam goes
/// through remap_texel (or remap_tap). Batch lookups prepare the taps of detail::block_lanes
/// positions at once (`taps`, lane-wise code equal bit for bit to seam_tap).
template <class St, SeamAware P>
  requires(St::rank == 2)
class SeamLinearSampler {
 public:
  using sample_type = typename St::sample_type;
  using accum_type = sample_accum_t<sample_type>;
  static constexpr std::size_t rank = 2;
  using position_type = glm::vec2;
  static_assert(InterpolableSample<sample_type>, "Linear reconstruction needs an interpolable sample type; use Nearest");

  SeamLinearSampler(const St& st, const P& p) noexcept : st_(&st), p_(&p) {}

  /// Inlined always, as the block form below.
  [[gnu::always_inline]] accum_type operator()(const position_type& g) const noexcept {
    const auto& e = st_->extents();
    int x0, y0;
    float fx, fy;
    detail::seam_tap(g.x, e[0], x0, fx);
    detail::seam_tap(g.y, e[1], y0, fy);
    return at_taps(g, x0, y0, fx, fy);
  }

  /// The taps of detail::block_lanes grid positions: for lane i, x0[i], fx[i] (y0, fy) are
  /// seam_tap of g[0][i] (g[1][i]), bit for bit; gx, gy keep the positions (a seam's anchor).
  struct TapBlock {
    std::int32_t x0[detail::block_lanes], y0[detail::block_lanes];
    float fx[detail::block_lanes], fy[detail::block_lanes];
    float gx[detail::block_lanes], gy[detail::block_lanes];
  };
  void taps(const float (&g)[2][detail::block_lanes], TapBlock& t) const noexcept {
    const auto& e = st_->extents();
#if defined(LIGHTSLAB_VECTOR_EXT)
    auto axis = [](const float* gp, std::uint32_t n, std::int32_t* i0, float* f) {
      using detail::f32xN;
      using detail::i32xN;
      f32xN x = detail::load(gp);
      x = x == x ? x : f32xN{};  // NaN -> 0
      x = x > -1.0f ? x : detail::splat(-1.0f);
      const float hi = static_cast<float>(n);
      x = x < hi ? x : detail::splat(hi);
      i32xN i = detail::to_int(x);  // truncation; floor below for negative non-integers
      i += (detail::to_float(i) > x);  // the comparison's true is -1
      f32xN fr = x - detail::to_float(i);
      const i32xN top = i >= static_cast<std::int32_t>(n);  // x == n: [n - 1, n], all weight on n
      i = top ? i32xN{} + (static_cast<std::int32_t>(n) - 1) : i;
      fr = top ? detail::splat(1.0f) : fr;
      detail::store(i0, i);
      detail::store(f, fr);
    };
    axis(g[0], e[0], t.x0, t.fx);
    axis(g[1], e[1], t.y0, t.fy);
#else
    for (std::size_t k = 0; k < detail::block_lanes; ++k) {
      int x0, y0;
      detail::seam_tap(g[0][k], e[0], x0, t.fx[k]);
      detail::seam_tap(g[1][k], e[1], y0, t.fy[k]);
      t.x0[k] = x0;
      t.y0[k] = y0;
    }
#endif
    std::memcpy(t.gx, g[0], sizeof t.gx);
    std::memcpy(t.gy, g[1], sizeof t.gy);
  }
  /// The filtered accumulator at the taps of lane k of a block (== operator() of its position).
  /// Inlined always (as is the interior case below): in a large program GCC otherwise calls it
  /// once per lookup, which made the demo's pass 2 a third slower than a small driver's.
  [[gnu::always_inline]] accum_type operator()(const TapBlock& t, std::size_t k) const noexcept {
    return at_taps(position_type(t.gx[k], t.gy[k]), t.x0[k], t.y0[k], t.fx[k], t.fy[k]);
  }

#if defined(LIGHTSLAB_VECTOR_EXT) && defined(LIGHTSLAB_QUAD_AVX)
  /// Whether interior_lanes serves this sampler: a dense storage of three channels that the
  /// bilinear AVX kernel reads (Rgb<float>, Rgb<Half>: environment maps).
  static constexpr bool block_interior = [] {
    if constexpr (detail::DenseStorage<St>) {
      return detail::uses_bilinear_kernel<sample_type, St> && sample_traits<sample_type>::channels == 3;
    } else {
      return false;
    }
  }();

  /// The filtered channels of the lanes k < m of block t whose footprint lies inside the grid
  /// (and on one face of a cube map's strip), at rec[3 k, 3 k + 3): the lanes to be done found
  /// for the whole block at once, then each lane's four texels through the AVX kernel of at_taps,
  /// so each is operator()(t, k) bit for bit. The result's bit k is set for the lanes written;
  /// the others (footprints across a seam) are left to operator()(t, k). Written so that the
  /// storage's pointer, strides and extents stay in registers: at_taps' lanes reload them, as
  /// its out-of-line seam path might change them for all the compiler knows.
  [[gnu::always_inline]] std::uint32_t interior_lanes(const TapBlock& t, std::size_t m, float* rec) const noexcept
    requires block_interior
  {
    using detail::i32xN;
    const auto& e = st_->extents();
    const i32xN x0 = detail::load(t.x0), y0 = detail::load(t.y0);
    i32xN in = x0 >= 0 && y0 >= 0 && x0 + 1 < static_cast<std::int32_t>(e[0]) && y0 + 1 < static_cast<std::int32_t>(e[1]);
    if constexpr (requires { p_->footprints_on_one_face(x0); }) in &= p_->footprints_on_one_face(x0);
    std::uint32_t done = detail::mask_bits(in) & ((1u << m) - 1u);
    if constexpr (detail::AnchoredSeams<P> && !requires { p_->footprints_on_one_face(x0); }) {
      for (std::uint32_t rest = done; rest != 0; rest &= rest - 1) {
        const int k = std::countr_zero(rest);
        if (!p_->footprint_on_one_face(t.x0[k], t.y0[k])) done &= ~(1u << k);
      }
    }
    const std::size_t sx = st_->strides()[0], sy = st_->strides()[1];
    const sample_type* const base = st_->data();
    // each lane's offset in samples (int32 where the storage's size allows), and 1 - f
    alignas(64) std::int32_t off[detail::block_lanes];
    alignas(64) float gx[detail::block_lanes], gy[detail::block_lanes];
    // (every lane's x0 and y0 lie in [-1, n - 1], so x0 sx + y0 sy lies within size + 1 of 0 in every lane)
    const bool fits = st_->size() < std::size_t{0x7fffffff};
    if (fits) detail::store(off, in ? x0 * static_cast<std::int32_t>(sx) + y0 * static_cast<std::int32_t>(sy) : i32xN{});
    detail::store(gx, 1.0f - detail::load(t.fx));
    detail::store(gy, 1.0f - detail::load(t.fy));
    const auto lane = [&](std::size_t k) {
      const sample_type* p = fits ? base + off[k]
                                  : base + static_cast<std::size_t>(t.x0[k]) * sx + static_cast<std::size_t>(t.y0[k]) * sy;
      detail::store3(rec + 3 * k, detail::lerp_bilinear_avx4(p, p + sx, p + sy, p + sx + sy, t.fx[k], t.fy[k], gx[k], gy[k]));
    };
    if (done == 0xFFFFu >> (16 - detail::block_lanes)) {
      for (std::size_t k = 0; k < detail::block_lanes; ++k) lane(k);
    } else {
      for (std::uint32_t rest = done; rest != 0; rest &= rest - 1) lane(static_cast<std::size_t>(std::countr_zero(rest)));
    }
    return done;
  }
#endif

 private:
  [[gnu::always_inline]] accum_type at_taps(const position_type& g, int x0, int y0, float fx, float fy) const noexcept {
    using T = sample_traits<sample_type>;
    const auto& e = st_->extents();
    // (a cube map's strip: inside the grid and on one face, where remap_tap leaves every tap)
    constexpr bool direct = !detail::AnchoredSeams<P> || requires(const P& p) { p.footprint_on_one_face(0, 0); };
    if constexpr (detail::DenseStorage<St> && direct) {
      // inside the grid: no seam, the four texels by offset
      bool inside = x0 >= 0 && y0 >= 0 && x0 + 1 < static_cast<int>(e[0]) && y0 + 1 < static_cast<int>(e[1]);
      if constexpr (detail::AnchoredSeams<P>) inside = inside && p_->footprint_on_one_face(x0, y0);
      if (inside) {
        const std::size_t sx = st_->strides()[0], sy = st_->strides()[1];
        const sample_type* p = st_->data() + static_cast<std::size_t>(x0) * sx + static_cast<std::size_t>(y0) * sy;
#if defined(LIGHTSLAB_QUAD_AVX)
        if constexpr (detail::uses_bilinear_kernel<sample_type, St>)
          return detail::lerp_bilinear_avx(p, p + sx, p + sy, p + sx + sy, fx, fy);
#endif
        const auto a = detail::lerp_accum(T::load(p[0]), T::load(p[sx]), fx);
        const auto b = detail::lerp_accum(T::load(p[sy]), T::load(p[sx + sy]), fx);
        return detail::lerp_accum(a, b, fy);
      }
    }
    return across_seams(g, x0, y0, fx, fy);
  }

  /// A footprint that touches a seam (or any footprint of other storages): out of line.
  [[gnu::noinline]] accum_type across_seams(const position_type& g, int x0, int y0, float fx, float fy) const noexcept {
    using T = sample_traits<sample_type>;
    const auto& e = st_->extents();
    const glm::ivec2 an = detail::seam_anchor(g.x, g.y, e[0], e[1]);
    const auto a = detail::lerp_accum(T::load(detail::seam_fetch(*st_, *p_, x0, y0, an)),
                                      T::load(detail::seam_fetch(*st_, *p_, x0 + 1, y0, an)), fx);
    const auto b = detail::lerp_accum(T::load(detail::seam_fetch(*st_, *p_, x0, y0 + 1, an)),
                                      T::load(detail::seam_fetch(*st_, *p_, x0 + 1, y0 + 1, an)), fx);
    return detail::lerp_accum(a, b, fy);
  }

  const St* st_;
  const P* p_;
};

/// Nearest-texel reconstruction across seams (a position just outside the grid returns the texel
/// across the seam).
template <class St, SeamAware P>
  requires(St::rank == 2)
class SeamNearestSampler {
 public:
  using sample_type = typename St::sample_type;
  using accum_type = sample_accum_t<sample_type>;
  static constexpr std::size_t rank = 2;
  using position_type = glm::vec2;

  SeamNearestSampler(const St& st, const P& p) noexcept : st_(&st), p_(&p) {}

  sample_type sample(const position_type& g) const noexcept {
    const auto& e = st_->extents();
    auto near = [](float x, std::uint32_t n) {
      const float hi = static_cast<float>(n) - 0.5f;
      if (!(x == x)) x = 0.0f;  // NaN
      x = x > -1.0f ? x : -1.0f;
      x = x < hi ? x : hi;
      return static_cast<int>(std::floor(x + 0.5f));
    };
    return detail::seam_fetch(*st_, *p_, near(g.x, e[0]), near(g.y, e[1]), detail::seam_anchor(g.x, g.y, e[0], e[1]));
  }
  accum_type operator()(const position_type& g) const noexcept { return sample_traits<sample_type>::load(sample(g)); }

 private:
  const St* st_;
  const P* p_;
};

template <class St, SeamAware P>
SeamLinearSampler<St, P> make_seam_sampler(const St& st, const P& p, Linear) noexcept {
  return {st, p};
}
template <class St, SeamAware P>
SeamNearestSampler<St, P> make_seam_sampler(const St& st, const P& p, Nearest) noexcept {
  return {st, p};
}

}  // namespace lightslab
