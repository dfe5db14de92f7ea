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
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>

#include <glm/vec2.hpp>
#include <glm/vec4.hpp>

#include "../concepts/backend.hpp"
#include "../core/scalar.hpp"
#include "../detail/simd.hpp"
#include "../detail/vector_sample.hpp"
#include "../sample/covered.hpp"
#include "filter.hpp"

#if defined(__AVX__) && defined(__FMA__)
#include <immintrin.h>
#define LIGHTSLAB_QUAD_AVX 1
#endif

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

#if defined(LIGHTSLAB_VECTOR_EXT)
/// axis_tap of block_lanes positions x at once, lane for lane the same: the lower indices, and
/// in f the upper weights.
inline i32xN axis_tap_lanes(f32xN x, const Axis& a, f32xN& f) noexcept {
  x = clamp0(x, splat(a.top));
  const i32xN i = min(to_int(x), i32xN{} + static_cast<std::int32_t>(a.last_cell));
  f = x - to_float(i);
  return i;
}
#endif

inline std::uint32_t nearest_index(float x, const Axis& a) noexcept {
  x = x > 0.0f ? x : 0.0f;
  x = x < a.top ? x : a.top;
  return static_cast<std::uint32_t>(static_cast<std::int32_t>(x + 0.5f));
}

template <std::size_t N>
inline Accum<N> lerp_accum(const Accum<N>& a, const Accum<N>& b, float f) noexcept {
  Accum<N> r;
  const float g = 1.0f - f;
#if defined(LIGHTSLAB_FMA)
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

/// Samples of N float, Half or unorm channels whose load is VectorSampleTraits' (float and Half
/// as they are, a unorm channel as code / max, then 2 f - 1 where the channels are signed), in
/// memory order (TexCoord2, Ray4, Direction3, Rgb, Reflection): the quadrilinear kernels below
/// read a pair of dimension-0 neighbours with one vector load and convert lane by lane.
template <class S>
inline constexpr bool raw_float_channels = [] {
  using Tr = sample_traits<S>;
  using T = typename Tr::scalar_type;
  if constexpr (!std::is_same_v<T, float> && !std::is_same_v<T, Half> && !std::is_same_v<T, Unorm8> &&
                !std::is_same_v<T, Unorm16>) {
    return false;
  } else {
    return std::is_base_of_v<VectorSampleTraits<S, T, Tr::channels, false>, Tr> ||
           std::is_base_of_v<VectorSampleTraits<S, T, Tr::channels, true>, Tr>;
  }
}();

#if defined(LIGHTSLAB_QUAD_AVX)
/// Quadrilinear interpolation in AVX registers, for rank 4 and raw_float_channels samples whose
/// scalar the target converts in vector registers (float; Half with F16C; unorm with AVX2),
/// when the upper dimension-0 neighbour is the next sample (step[0] == 1). Lane for lane the
/// same operations as lerp_dense (fma(f, b, (1 - f) * a) at each of the four levels, in the same
/// nesting), so the result is bit-identical to it and to the fetch path.
template <class S>
inline constexpr bool raw_half_or_float_lanes =
    raw_float_channels<S> &&
    (std::is_same_v<typename sample_traits<S>::scalar_type, float>
#if defined(__AVX2__)  // the unorm conversion's integer widening
     || std::is_same_v<typename sample_traits<S>::scalar_type, Unorm8> ||
     std::is_same_v<typename sample_traits<S>::scalar_type, Unorm16>
#endif
#if defined(__F16C__)
     || std::is_same_v<typename sample_traits<S>::scalar_type, Half>
#endif
    );

/// The lanes of one sample that load as 2 f - 1 (bit i: lane i): the channels of a signed unorm
/// sample (Direction3, Reflection of Unorm8/16), not a Covered sample's coverage; none for float
/// and Half.
template <class S>
struct signed_lanes : std::integral_constant<unsigned, 0u> {};
template <class S>
  requires requires { sample_traits<S>::signed_channels; }
struct signed_lanes<S>
    : std::integral_constant<unsigned, sample_traits<S>::signed_channels ? (1u << sample_traits<S>::channels) - 1u : 0u> {};
template <class S>
struct signed_lanes<Covered<S>> : signed_lanes<S> {};

/// n lanes (2, 4 or 8) of scalars at p as floats, as scalar_traits::to_float converts them
/// (float: as is; Half: F16C; unorm: code / max, both exact in float and correctly rounded).
template <class S, int L>
[[gnu::always_inline]] inline auto load_lanes(const void* p) noexcept {
  using T = typename sample_traits<S>::scalar_type;
  if constexpr (std::is_same_v<T, float>) {
    if constexpr (L == 2) return _mm_castpd_ps(_mm_load_sd(static_cast<const double*>(p)));
    else if constexpr (L == 4) return _mm_loadu_ps(static_cast<const float*>(p));
    else return _mm256_loadu_ps(static_cast<const float*>(p));
  } else if constexpr (std::is_same_v<T, Half>) {
    if constexpr (L == 2) {
      std::uint32_t x;
      std::memcpy(&x, p, 4);
      return _mm_cvtph_ps(_mm_cvtsi32_si128(static_cast<int>(x)));
    } else if constexpr (L == 4) {
      return _mm_cvtph_ps(_mm_loadl_epi64(static_cast<const __m128i*>(p)));
    } else {
      return _mm256_cvtph_ps(_mm_loadu_si128(static_cast<const __m128i*>(p)));
    }
  } else {  // Unorm8, Unorm16
    constexpr std::size_t B = sizeof(T), bytes = B * L;
    // one load of exactly the lanes' bytes (a wider read of a stack copy would stall store forwarding)
    __m128i raw;
    if constexpr (bytes == 16) {
      raw = _mm_loadu_si128(static_cast<const __m128i*>(p));
    } else if constexpr (bytes == 8) {
      raw = _mm_loadl_epi64(static_cast<const __m128i*>(p));
    } else if constexpr (bytes == 4) {
      std::uint32_t x;
      std::memcpy(&x, p, 4);
      raw = _mm_cvtsi32_si128(static_cast<int>(x));
    } else {
      static_assert(bytes == 2);
      std::uint16_t x;
      std::memcpy(&x, p, 2);
      raw = _mm_cvtsi32_si128(x);
    }
    const float top = static_cast<float>(T::max_code);
    if constexpr (L <= 4) {
      const __m128i w = B == 1 ? _mm_cvtepu8_epi32(raw) : _mm_cvtepu16_epi32(raw);
      return _mm_div_ps(_mm_cvtepi32_ps(w), _mm_set1_ps(top));
    } else {
      const __m256i w = B == 1 ? _mm256_cvtepu8_epi32(raw) : _mm256_cvtepu16_epi32(raw);
      return _mm256_div_ps(_mm256_cvtepi32_ps(w), _mm256_set1_ps(top));
    }
  }
}
/// 2 f - 1 on the lanes of `mask` (VectorSampleTraits::load_channel of a signed channel: 2 f is
/// exact, so the one rounding is the subtraction's, as in the scalar code).
template <unsigned Mask>
[[gnu::always_inline]] inline __m128 signed_fix(__m128 y) noexcept {
  if constexpr (Mask == 0) return y;
  else return _mm_blend_ps(y, _mm_sub_ps(_mm_add_ps(y, y), _mm_set1_ps(1.0f)), static_cast<int>(Mask & 0xFu));
}
template <unsigned Mask>
[[gnu::always_inline]] inline __m256 signed_fix(__m256 y) noexcept {
  if constexpr (Mask == 0) return y;
  else return _mm256_blend_ps(y, _mm256_sub_ps(_mm256_add_ps(y, y), _mm256_set1_ps(1.0f)), static_cast<int>(Mask & 0xFFu));
}
/// Covered<S> of a raw 3-channel S (Covered<Direction3<Half>>, the renderer's direction code):
/// four channels, premultiplied by coverage on load.
template <class S>
struct covered_raw3 : std::false_type {};
template <class S>
struct covered_raw3<Covered<S>> : std::bool_constant<raw_half_or_float_lanes<S> && sample_traits<S>::channels == 3> {};

template <class S>
inline constexpr bool has_quad_kernel =
    (raw_half_or_float_lanes<S> && (sample_traits<S>::channels == 2 || sample_traits<S>::channels == 4)) ||
    covered_raw3<S>::value;
/// Covered<S> of a raw 2-channel S (Covered<TexCoord2<Half>>, the environment-map coordinate
/// code): three channels, premultiplied by coverage on load.
template <class S>
struct covered_raw2 : std::false_type {};
template <class S>
struct covered_raw2<Covered<S>> : std::bool_constant<raw_half_or_float_lanes<S> && sample_traits<S>::channels == 2> {};
/// Three raw channels (Rgb, Direction3 of float or Half), or a covered coordinate code, in the
/// kernels: each sample is read as four lanes, the fourth being the next sample's first channel
/// (or padding), unused. Only for storages that keep one readable sample past their last
/// (`pads_one_sample`: Cpu, Vq).
template <class S>
inline constexpr bool has_padded_quad_kernel =
    (raw_half_or_float_lanes<S> && sample_traits<S>::channels == 3) || covered_raw2<S>::value;

/// The channels of the sample at q and of its successor, as floats: 2 channels -> 4 floats,
/// 4 channels -> 8 floats (low half: q, high half: q + 1).
template <class S>
[[gnu::always_inline]] inline __m128 load_pair2(const S* q) noexcept {
  constexpr unsigned m = signed_lanes<S>::value;
  return signed_fix<m | (m << 2)>(load_lanes<S, 4>(q));
}
template <class S>
[[gnu::always_inline]] inline __m256 load_pair4(const S* q) noexcept {
  constexpr unsigned m = signed_lanes<S>::value;
  __m256 y = signed_fix<m | (m << 4)>(load_lanes<S, 8>(q));
  if constexpr (covered_raw3<S>::value) {  // (x c, y c, z c, c), as sample_traits<Covered<S>>::load
    const __m256 c = _mm256_permute_ps(y, 0xFF);
    y = _mm256_mul_ps(y, _mm256_blend_ps(c, _mm256_set1_ps(1.0f), 0x88));
  }
  return y;
}
/// fma(f, b, g a) lane-wise, g = 1 - f (lerp_accum's form).
[[gnu::always_inline]] inline __m256 lerp8(__m256 a, __m256 b, float f, float g) noexcept {
  return _mm256_fmadd_ps(_mm256_set1_ps(f), b, _mm256_mul_ps(_mm256_set1_ps(g), a));
}
[[gnu::always_inline]] inline __m256 lerp8(__m256 a, __m256 b, float f) noexcept { return lerp8(a, b, f, 1.0f - f); }
[[gnu::always_inline]] inline __m128 lerp4(__m128 a, __m128 b, float f, float g) noexcept {
  return _mm_fmadd_ps(_mm_set1_ps(f), b, _mm_mul_ps(_mm_set1_ps(g), a));
}
[[gnu::always_inline]] inline __m128 lerp4(__m128 a, __m128 b, float f) noexcept { return lerp4(a, b, f, 1.0f - f); }

/// The 4-lane tree of the kernels: y[j] = [a_j | b_j] (lower and upper dimension-0 tap of
/// kernel corner j, bit 2: dimension 1, bit 1: 2, bit 0: 3) -> the interpolated 4 lanes.
[[gnu::always_inline]] inline __m128 lerp_tree4(const __m256 (&y)[8], const std::array<float, 4>& f) noexcept {
  // Level 0: [r_c | r_c+1] for c = 0, 2, 4, 6.
  __m256 l0[4];
  for (int k = 0; k < 4; ++k)
    l0[k] = lerp8(_mm256_permute2f128_ps(y[2 * k], y[2 * k + 1], 0x20),
                  _mm256_permute2f128_ps(y[2 * k], y[2 * k + 1], 0x31), f[0]);
  // Level 1: corners c and c + 4 -> [s0 | s1], [s2 | s3]; level 2: [t0 | t1]; level 3.
  const __m256 s01 = lerp8(l0[0], l0[2], f[1]);
  const __m256 s23 = lerp8(l0[1], l0[3], f[1]);
  const __m256 t01 = lerp8(s01, s23, f[2]);
  return lerp4(_mm256_castps256_ps128(t01), _mm256_extractf128_ps(t01, 1), f[3]);
}

/// The kernel over any source of corner pairs: pair(j) is the [a | b] vector (lower and upper
/// dimension-0 tap) of corner j of dimensions 1..3 (bit 2: dimension 1, bit 1: 2, bit 0: 3),
/// 4 floats (2 channels) or 8 (4 channels).
template <class S, class Pair>
[[gnu::always_inline]] inline sample_accum_t<S> lerp_quad_avx_pairs(Pair&& pair, const std::array<float, 4>& f) noexcept {
  constexpr std::size_t N = sample_traits<S>::channels;
  sample_accum_t<S> r;
  if constexpr (N == 2) {
    // [a_c b_c] per corner (a: lower dimension-0 tap, b: upper), two corners per register.
    const __m256 y0 = _mm256_set_m128(pair(1), pair(0));
    const __m256 y1 = _mm256_set_m128(pair(3), pair(2));
    const __m256 y2 = _mm256_set_m128(pair(5), pair(4));
    const __m256 y3 = _mm256_set_m128(pair(7), pair(6));
    // Level 0 (dimension 0): a = [a0 a2 | a1 a3], b likewise; corners 4..7 in the second pair.
    const __m256 r03 = lerp8(_mm256_shuffle_ps(y0, y1, 0x44), _mm256_shuffle_ps(y0, y1, 0xEE), f[0]);
    const __m256 r47 = lerp8(_mm256_shuffle_ps(y2, y3, 0x44), _mm256_shuffle_ps(y2, y3, 0xEE), f[0]);
    // Level 1 (dimension 1): corner c with c + 4 -> [s0 s2 | s1 s3].
    const __m256 l1 = lerp8(r03, r47, f[1]);
    // Level 2 (dimension 2): s0 with s2, s1 with s3 -> [t0 t0 | t1 t1].
    const __m256 l2 = lerp8(_mm256_shuffle_ps(l1, l1, 0x44), _mm256_shuffle_ps(l1, l1, 0xEE), f[2]);
    // Level 3 (dimension 3): t0 with t1.
    const __m128 l3 = lerp4(_mm256_castps256_ps128(l2), _mm256_extractf128_ps(l2, 1), f[3]);
    alignas(16) float out[4];
    _mm_store_ps(out, l3);
    r[0] = out[0];
    r[1] = out[1];
  } else {
    __m256 y[8];
    for (int c = 0; c < 8; ++c) y[c] = pair(c);  // [a_c | b_c]
    alignas(16) float out[4];
    _mm_store_ps(out, lerp_tree4(y, f));
    for (std::size_t k = 0; k < N; ++k) r[k] = out[k];
  }
  return r;
}

/// Covered<S> of a raw 4-channel S (Covered<Reflection<Half>>, the reflection code;
/// Covered<Ray4<Half>>, the ray code of illumination light fields): five channels, each sample
/// read as eight lanes (three past it: the next sample's, or the padding sample of a storage
/// that keeps one), premultiplied by coverage on load.
template <class S>
struct covered_raw4 : std::false_type {};
template <class S>
struct covered_raw4<Covered<S>> : std::bool_constant<raw_half_or_float_lanes<S> && sample_traits<S>::channels == 4> {};

/// The eight lanes at q as floats (a 5-channel sample and three lanes past it).
template <class S>
[[gnu::always_inline]] inline __m256 load8(const S* q) noexcept {
  return signed_fix<signed_lanes<S>::value>(load_lanes<S, 8>(q));
}

/// The 5-channel kernel (covered_raw4) over any source of corner pairs: pair(j) gives the
/// lower and upper dimension-0 taps of kernel corner j (as lerp_quad_avx_pairs). The four
/// premultiplied code channels and the coverage run through the 4-lane tree separately, each
/// lane with lerp_dense's operations, so the result is bit-identical to it.
template <class S, class Pair>
[[gnu::always_inline]] inline sample_accum_t<S> lerp_quad_avx5_pairs(Pair&& pair, const std::array<float, 4>& f) noexcept {
  __m256 code[8], cov[8];
  for (int j = 0; j < 8; ++j) {
    const auto [a, b] = pair(j);
    const __m256 la = load8(a), lb = load8(b);  // (x y z f | c . . .) of each
    const __m256 hi = _mm256_permute2f128_ps(la, lb, 0x31);  // [c_a . . . | c_b . . .]
    // [x y z f of a | of b], times each sample's coverage, as sample_traits<Covered<S>>::load
    code[j] = _mm256_mul_ps(_mm256_permute2f128_ps(la, lb, 0x20), _mm256_permute_ps(hi, 0x00));
    cov[j] = hi;
  }
  alignas(16) float c4[4], v4[4];
  _mm_store_ps(c4, lerp_tree4(code, f));
  _mm_store_ps(v4, lerp_tree4(cov, f));
  sample_accum_t<S> r;
  for (std::size_t k = 0; k < 4; ++k) r[k] = c4[k];
  r[4] = v4[0];
  return r;
}

/// [a | b] as floats from two samples at separate addresses (gathered corners, Vq): a's 2 or 4
/// channels in the low lanes, b's in the high ones, as load_pair2 / load_pair4 give them (3
/// channels: load_split4 reads a fourth lane past each, unused; has_padded_quad_kernel).
template <class S>
[[gnu::always_inline]] inline __m128 load_split2(const S* a, const S* b) noexcept {
  using T = typename sample_traits<S>::scalar_type;
  if constexpr (!std::is_same_v<T, float> && !std::is_same_v<T, Half>) {
    constexpr unsigned m = signed_lanes<S>::value;
    return signed_fix<m | (m << 2)>(_mm_movelh_ps(load_lanes<S, 2>(a), load_lanes<S, 2>(b)));
  } else if constexpr (std::is_same_v<T, float>) {
    return _mm_castpd_ps(_mm_loadh_pd(_mm_load_sd(reinterpret_cast<const double*>(a)), reinterpret_cast<const double*>(b)));
  } else {
    std::uint32_t x, y;
    std::memcpy(&x, a, 4);
    std::memcpy(&y, b, 4);
    return _mm_cvtph_ps(_mm_unpacklo_epi32(_mm_cvtsi32_si128(static_cast<int>(x)), _mm_cvtsi32_si128(static_cast<int>(y))));
  }
}
template <class S>
[[gnu::always_inline]] inline __m256 load_split4(const S* a, const S* b) noexcept {
  using T = typename sample_traits<S>::scalar_type;
  __m256 y;
  if constexpr (!std::is_same_v<T, float> && !std::is_same_v<T, Half>) {
    constexpr unsigned m = signed_lanes<S>::value;
    y = signed_fix<m | (m << 4)>(_mm256_set_m128(load_lanes<S, 4>(b), load_lanes<S, 4>(a)));
  } else if constexpr (std::is_same_v<T, float>) {
    y = _mm256_set_m128(_mm_loadu_ps(reinterpret_cast<const float*>(b)), _mm_loadu_ps(reinterpret_cast<const float*>(a)));
  } else {
    y = _mm256_cvtph_ps(_mm_unpacklo_epi64(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(a)),
                                           _mm_loadl_epi64(reinterpret_cast<const __m128i*>(b))));
  }
  if constexpr (covered_raw3<S>::value) {
    const __m256 c = _mm256_permute_ps(y, 0xFF);
    y = _mm256_mul_ps(y, _mm256_blend_ps(c, _mm256_set1_ps(1.0f), 0x88));
  } else if constexpr (covered_raw2<S>::value) {  // (u c, v c, c, .), as sample_traits<Covered<S>>::load
    const __m256 c = _mm256_permute_ps(y, 0xAA);
    y = _mm256_mul_ps(y, _mm256_blend_ps(c, _mm256_set1_ps(1.0f), 0xCC));
  }
  return y;
}

/// Dense samples: corner pairs are neighbours in memory, one load each.
template <class S>
[[gnu::always_inline]] inline sample_accum_t<S> lerp_quad_avx(const S* p, const std::array<std::size_t, 4>& step,
                                       const std::array<float, 4>& f) noexcept {
  constexpr std::size_t N = sample_traits<S>::channels;
  const std::size_t s1 = step[1], s2 = step[2], s3 = step[3];
  const S* q[8] = {p, p + s3, p + s2, p + s2 + s3, p + s1, p + s1 + s3, p + s1 + s2, p + s1 + s2 + s3};
  if constexpr (covered_raw4<S>::value) {  // uses_quad_kernel5: eight lanes from each of q and q + 1
    return lerp_quad_avx5_pairs<S>([&](int j) { return std::pair{q[j], q[j] + 1}; }, f);
  } else if constexpr (N == 2) {
    return lerp_quad_avx_pairs<S>([&](int j) { return load_pair2(q[j]); }, f);
  } else if constexpr (N == 3) {  // has_padded_quad_kernel: four lanes from each of q and q + 1
    return lerp_quad_avx_pairs<S>([&](int j) { return load_split4(q[j], q[j] + 1); }, f);
  } else {
    return lerp_quad_avx_pairs<S>([&](int j) { return load_pair4(q[j]); }, f);
  }
}

/// Gathered corners: corner[c] points at the sample i0 + bits of c (bit d: dimension d).
template <class S>
[[gnu::always_inline]] inline sample_accum_t<S> lerp_quad_avx_corners(const S* const* corner, const std::array<float, 4>& f) noexcept {
  constexpr std::size_t N = sample_traits<S>::channels;
  // kernel corner j (bit 2: dimension 1, bit 1: 2, bit 0: 3) -> corner index of its lower tap
  constexpr int lower[8] = {0, 8, 4, 12, 2, 10, 6, 14};
  if constexpr (covered_raw4<S>::value) {
    return lerp_quad_avx5_pairs<S>([&](int j) { return std::pair{corner[lower[j]], corner[lower[j] + 1]}; }, f);
  } else if constexpr (N == 2) {
    return lerp_quad_avx_pairs<S>([&](int j) { return load_split2(corner[lower[j]], corner[lower[j] + 1]); }, f);
  } else {
    return lerp_quad_avx_pairs<S>([&](int j) { return load_split4(corner[lower[j]], corner[lower[j] + 1]); }, f);
  }
}
#endif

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

/// A storage whose samples are followed by one more readable sample (St::pads_one_sample), so
/// that a vector load may read past any of them.
template <class St>
concept PadsOneSample = requires { requires St::pads_one_sample; };

#if defined(LIGHTSLAB_QUAD_AVX)
/// Whether a rank-4 lookup in storage St of samples S runs in the AVX kernels: 2 or 4 raw
/// channels (or a covered 3-channel code) anywhere, 3 raw channels where St is padded.
template <class S, class St>
inline constexpr bool uses_quad_kernel = has_quad_kernel<S> || (has_padded_quad_kernel<S> && PadsOneSample<St>);
/// Whether a rank-4 lookup runs in the 5-channel kernel: a covered 4-channel code
/// (Covered<Reflection<Half or float>>) in a padded storage (its eight-lane loads).
template <class S, class St>
inline constexpr bool uses_quad_kernel5 = covered_raw4<S>::value && PadsOneSample<St>;
#endif

template <class St>
concept DenseStorage = requires(const St& st) {
  { st.data() };
  { st.strides() };
};

/// A storage that finds the 2^R corner samples of a linear footprint in one call (Vq: one index
/// and parity computation per dimension instead of one per tap): corners(i0, next, out) sets
/// out[c] to the address of the sample at i0 + (bit d of c) * next[d], dimension 0 in the lowest bit.
template <class St, std::size_t R>
concept CornerStorage = requires(const St& st, const Extents<R>& i0, const std::array<std::uint32_t, R>& next,
                                 const typename St::sample_type** out) { st.corners(i0, next, out); };

/// A CornerStorage that also finds the corners of detail::block_lanes footprints at once (Vq
/// with blocks of 2): corner_block(i0, next, out) sets out[c][k] to the offset in bytes from
/// corner_origin() of corner c of lane k, lower taps i0[d][k], where has_corner_block().
template <class St, std::size_t R>
concept BlockCornerStorage =
    CornerStorage<St, R> &&
    requires(const St& st, const std::int32_t (&i0)[R][block_lanes], const std::array<std::uint32_t, R>& next,
             std::int32_t (&out)[std::size_t{1} << R][block_lanes]) {
      st.corner_block(i0, next, out);
      { st.has_corner_block() } -> std::convertible_to<bool>;
      { st.corner_origin() } -> std::convertible_to<const typename St::sample_type*>;
    };

/// The corner offsets of a block of lanes (LinearSampler::TapBlock of a BlockCornerStorage).
template <std::size_t R>
struct CornerOffsets {
  std::int32_t at[std::size_t{1} << R][block_lanes];
};
struct NoCornerOffsets {};

/// lerp_fetch's nesting over corner addresses (corner c: bit d = upper in dimension d).
template <SampleType S, std::size_t R, std::size_t D>
inline sample_accum_t<S> lerp_corner_ptrs(const S* const* c, std::size_t base, const std::array<float, R>& f) noexcept {
  using T = sample_traits<S>;
  if constexpr (D == 0) {
    return lerp_accum(T::load(*c[base]), T::load(*c[base + 1]), f[0]);
  } else {
    return lerp_accum(lerp_corner_ptrs<S, R, D - 1>(c, base, f),
                      lerp_corner_ptrs<S, R, D - 1>(c, base + (std::size_t{1} << D), f), f[D]);
  }
}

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

  static constexpr bool block_corners = detail::BlockCornerStorage<St, rank>;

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
    if constexpr (block_corners) block_corners_ = st.has_corner_block();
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
  /// For a BlockCornerStorage (Vq), corner.at[c][i] is also the offset in bytes of corner c of
  /// lane i from the storage's corner_origin(), when its has_corner_block().
  struct TapBlock {
    std::int32_t i0[rank][detail::block_lanes];
    float f[rank][detail::block_lanes];
    std::int32_t base[detail::block_lanes];
    [[no_unique_address]] std::conditional_t<block_corners, detail::CornerOffsets<rank>, detail::NoCornerOffsets> corner;
  };
  void taps(const float (&g)[rank][detail::block_lanes], TapBlock& t) const noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
    detail::i32xN base{};
#endif
    for (std::size_t d = 0; d < rank; ++d) {
#if defined(LIGHTSLAB_VECTOR_EXT)
      detail::f32xN f;
      const detail::i32xN i = detail::axis_tap_lanes(detail::load(g[d]), axes_[d], f);
      detail::store(t.i0[d], i);
      detail::store(t.f[d], f);
      if constexpr (detail::DenseStorage<St>) base += i * static_cast<std::int32_t>(small_offsets_ ? stride_[d] : 0);
#else
      for (std::size_t k = 0; k < detail::block_lanes; ++k) {
        const detail::Tap a = detail::axis_tap(g[d][k], axes_[d]);
        t.i0[d][k] = static_cast<std::int32_t>(a.i0);
        t.f[d][k] = a.f;
      }
#endif
    }
    if constexpr (block_corners) {
      if (block_corners_) st_->corner_block(t.i0, next_, t.corner.at);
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
  /// Inlined always, with its kernels: in a large program GCC otherwise calls it once per lookup.
  [[gnu::always_inline]] accum_type operator()(const TapBlock& t, std::size_t k) const noexcept {
    std::array<float, rank> f;
    for (std::size_t d = 0; d < rank; ++d) f[d] = t.f[d][k];
    if constexpr (detail::DenseStorage<St>) {
      if (small_offsets_) return dense_at(st_->data() + t.base[k], f);
    }
    if constexpr (block_corners) {
      if (block_corners_) {
        const auto* const origin = reinterpret_cast<const std::byte*>(st_->corner_origin());
        const sample_type* c[std::size_t{1} << rank];
        for (std::size_t j = 0; j < (std::size_t{1} << rank); ++j)
          c[j] = reinterpret_cast<const sample_type*>(origin + t.corner.at[j][k]);
        return corner_lerp(c, f);
      }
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
      return dense_at(st_->data() + base, f);
    } else if constexpr (detail::CornerStorage<St, rank>) {
      // the same nesting as lerp_fetch over the same samples, so the same bits
      const sample_type* c[std::size_t{1} << rank];
      st_->corners(i0, next_, c);
      return corner_lerp(c, f);
    } else {
      return detail::lerp_fetch<St, sample_type, rank, rank - 1>(*st_, i0, next_, f);
    }
  }

  /// The interpolation over gathered corner addresses c (corner c: bit d = upper in dimension d).
  [[gnu::always_inline]] static accum_type corner_lerp(const sample_type* const* c,
                                                       const std::array<float, rank>& f) noexcept {
#if defined(LIGHTSLAB_QUAD_AVX)
    if constexpr (rank == 4 && (detail::uses_quad_kernel<sample_type, St> || detail::uses_quad_kernel5<sample_type, St>))
      return detail::lerp_quad_avx_corners(c, f);
#endif
    return detail::lerp_corner_ptrs<sample_type, rank, rank - 1>(c, 0, f);
  }

  /// The dense interpolation from the lower corner sample p: the vector kernel where the
  /// sample type, rank and layout allow it (same result, bit for bit), else the nested one.
  template <class Ptr>
  [[gnu::always_inline]] accum_type dense_at(Ptr p, const std::array<float, rank>& f) const noexcept {
#if defined(LIGHTSLAB_QUAD_AVX)
    if constexpr (rank == 4 && (detail::uses_quad_kernel<sample_type, St> || detail::uses_quad_kernel5<sample_type, St>)) {
      if (step_[0] == 1) return detail::lerp_quad_avx(p, step_, f);
    }
#endif
    return detail::lerp_dense<sample_type, rank, rank - 1>(p, step_, f);
  }

  const St* st_;
  std::array<detail::Axis, rank> axes_{};
  std::array<std::uint32_t, rank> next_{};
  std::array<std::size_t, rank> stride_{}, step_{};
  bool small_offsets_ = false;  ///< dense, and every sample offset fits in int32
  bool block_corners_ = false;  ///< a BlockCornerStorage whose has_corner_block()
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
