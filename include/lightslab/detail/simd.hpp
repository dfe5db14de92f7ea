// SPDX-License-Identifier: MIT
/// @file
/// A minimal fixed-width float/int "vector" of `block_lanes` lanes for the per-query setup of
/// batch lookups (ray encoding, filter taps), processed for several queries at once in
/// structure-of-arrays form. Not part of the API.
///
/// With GCC or Clang (LIGHTSLAB_VECTOR_EXT) the lanes are GNU vector extensions, one register
/// of the target (AVX: 8 floats, else 4: SSE, NEON, or whatever the compiler lowers them to).
/// Elsewhere, or where LIGHTSLAB_NO_VECTOR_EXT is defined (the portable path: the tests build
/// it with GCC too), the block functions run their scalar twins lane by lane. Every operation is element-wise IEEE
/// arithmetic, so lane k of a result is bit-identical to the same scalar expression on lane k
/// of the inputs, provided that multiply-adds go through `madd` on both sides (see there).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

/// LIGHTSLAB_FMA: the target fuses multiply-adds, by FMA3 or by AVX-512F's own instructions.
/// Compilers contract `a * b + c` with either (GCC does with -mavx512f alone), so madd fuses
/// explicitly with either, and a scalar expression stays the same bits as its lane-wise twin.
/// The 256-bit FMA3 intrinsics are still used only where __FMA__ says they exist.
#if defined(__FMA__) || defined(__AVX512F__)
#define LIGHTSLAB_FMA 1
#endif

#if defined(LIGHTSLAB_FMA) && defined(__AVX__)
#include <immintrin.h>
#endif

namespace lightslab::detail {

/// Queries per block of the batch lookup setup: one vector register of floats (AVX-512: 16, AVX:
/// 8, else 4, so that no vector type wider than the target's registers appears in a function
/// signature).
#if defined(__AVX512F__)
inline constexpr std::size_t block_lanes = 16;
#elif defined(__AVX__)
inline constexpr std::size_t block_lanes = 8;
#else
inline constexpr std::size_t block_lanes = 4;
#endif

/// a * b + c, fused exactly when the target has FMA (and never otherwise), so that the
/// compiler's contraction choices cannot make a scalar expression differ from its lane-wise
/// twin (or one call site from another).
inline float madd(float a, float b, float c) noexcept {
#if defined(LIGHTSLAB_FMA)
  return std::fma(a, b, c);
#else
  return a * b + c;
#endif
}

/// The double twin of madd, for double lanes written as plain loops (which compilers vectorize).
inline double madd(double a, double b, double c) noexcept {
#if defined(LIGHTSLAB_FMA)
  return std::fma(a, b, c);
#else
  return a * b + c;
#endif
}

/// x[i] = std::sqrt(x[i]) for i < n, several at a time where the target has the instructions
/// (a loop calling std::sqrt does not vectorize: it may set errno). The same IEEE square roots.
inline void sqrt_lanes(double* x, std::size_t n) noexcept {
  std::size_t i = 0;
#if defined(__AVX512F__)
  for (; i + 8 <= n; i += 8) _mm512_storeu_pd(x + i, _mm512_maskz_sqrt_pd(0xFF, _mm512_loadu_pd(x + i)));
#elif defined(__AVX__) && defined(__FMA__)
  for (; i + 4 <= n; i += 4) _mm256_storeu_pd(x + i, _mm256_sqrt_pd(_mm256_loadu_pd(x + i)));
#endif
  for (; i < n; ++i) x[i] = std::sqrt(x[i]);
}

/// Correctly rounded square root (lane-wise for a vector): the same result on both sides.
inline float sqrt_of(float x) noexcept { return std::sqrt(x); }
inline double sqrt_of(double x) noexcept { return std::sqrt(x); }
/// |x| (lane-wise for a vector: the sign bit cleared).
inline float abs_of(float x) noexcept { return std::fabs(x); }
/// |x| with the sign of s (lane-wise for a vector).
inline double copysign_of(double x, double s) noexcept { return std::copysign(x, s); }
/// Truncation toward zero and back (the lane-wise to_int and to_float's scalar twins).
inline std::int32_t to_int(float x) noexcept { return static_cast<std::int32_t>(x); }
inline float to_float(std::int32_t i) noexcept { return static_cast<float>(i); }

#if defined(__GNUC__) && !defined(LIGHTSLAB_NO_VECTOR_EXT)
#define LIGHTSLAB_VECTOR_EXT 1
typedef float f32xN __attribute__((vector_size(block_lanes * sizeof(float))));
typedef std::int32_t i32xN __attribute__((vector_size(block_lanes * sizeof(float))));
typedef std::uint32_t u32xN __attribute__((vector_size(block_lanes * sizeof(float))));

inline f32xN splat(float x) noexcept { return f32xN{} + x; }
inline f32xN load(const float* p) noexcept {
  f32xN v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline i32xN load(const std::int32_t* p) noexcept {
  i32xN v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline u32xN load(const std::uint32_t* p) noexcept {
  u32xN v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store(float* p, f32xN v) noexcept { std::memcpy(p, &v, sizeof v); }
inline void store(std::int32_t* p, i32xN v) noexcept { std::memcpy(p, &v, sizeof v); }
inline void store(std::uint32_t* p, u32xN v) noexcept { std::memcpy(p, &v, sizeof v); }
inline f32xN madd(f32xN a, f32xN b, f32xN c) noexcept {
#if defined(__AVX512F__)
  static_assert(sizeof(f32xN) == sizeof(__m512));
  return reinterpret_cast<f32xN>(_mm512_fmadd_ps(reinterpret_cast<__m512>(a), reinterpret_cast<__m512>(b),
                                                 reinterpret_cast<__m512>(c)));
#elif defined(__FMA__) && defined(__AVX__)
  static_assert(block_lanes == 8);
  static_assert(sizeof(f32xN) == sizeof(__m256));
  return reinterpret_cast<f32xN>(_mm256_fmadd_ps(reinterpret_cast<__m256>(a), reinterpret_cast<__m256>(b),
                                                 reinterpret_cast<__m256>(c)));
#elif defined(LIGHTSLAB_FMA)
  f32xN r;
  for (std::size_t k = 0; k < block_lanes; ++k) r[k] = std::fma(a[k], b[k], c[k]);
  return r;
#else
  return a * b + c;
#endif
}
/// x > 0 ? x : 0 (NaN -> 0), then the result < hi ? it : hi, lane-wise.
inline f32xN clamp0(f32xN x, f32xN hi) noexcept {
  x = x > 0.0f ? x : f32xN{};
  return x < hi ? x : hi;
}
/// Truncation toward zero, as static_cast<std::int32_t> (inputs in int32 range).
inline i32xN to_int(f32xN x) noexcept { return __builtin_convertvector(x, i32xN); }
inline f32xN to_float(i32xN x) noexcept { return __builtin_convertvector(x, f32xN); }
inline i32xN min(i32xN a, i32xN b) noexcept { return a < b ? a : b; }
inline f32xN abs_of(f32xN x) noexcept {
  i32xN b;
  std::memcpy(&b, &x, sizeof b);
  b &= 0x7fffffff;
  std::memcpy(&x, &b, sizeof b);
  return x;
}
/// Correctly rounded lane-wise square root (as std::sqrt).
inline f32xN sqrt_of(f32xN x) noexcept {
#if defined(__AVX512F__)
  return reinterpret_cast<f32xN>(_mm512_maskz_sqrt_ps(0xFFFF, reinterpret_cast<__m512>(x)));  // maskz: GCC 12 warns of _mm512_sqrt_ps's undefined source
#elif defined(__AVX__) && defined(__FMA__)
  return reinterpret_cast<f32xN>(_mm256_sqrt_ps(reinterpret_cast<__m256>(x)));
#else
  for (std::size_t k = 0; k < block_lanes; ++k) x[k] = std::sqrt(x[k]);
  return x;
#endif
}
/// Bit mask of the lanes where m is true.
inline unsigned mask_bits(i32xN m) noexcept {
#if defined(__AVX512F__)
  static_assert(sizeof(i32xN) == sizeof(__m512i));
  return _mm512_test_epi32_mask(reinterpret_cast<__m512i>(m), reinterpret_cast<__m512i>(m));
#elif defined(__AVX__) && defined(__FMA__)
  static_assert(sizeof(i32xN) == sizeof(__m256));
  return static_cast<unsigned>(_mm256_movemask_ps(reinterpret_cast<__m256>(m)));  // the sign bits: -1 where true
#else
  unsigned r = 0;
  for (std::size_t k = 0; k < block_lanes; ++k) r |= (m[k] ? 1u : 0u) << k;
  return r;
#endif
}

/// Doubles in one register of the target (AVX-512: 8, AVX: 4, else 2), for lanes of doubles
/// (the analytic sphere's roots): f64xR, with its mask type i64xR. Loaded from and stored to
/// floats, ints and doubles; the half-width float and int vectors stay inside these functions.
inline constexpr std::size_t double_lanes = block_lanes / 2;
typedef double f64xR __attribute__((vector_size(double_lanes * sizeof(double))));
typedef std::int64_t i64xR __attribute__((vector_size(double_lanes * sizeof(double))));
inline f64xR splat_d(double x) noexcept { return f64xR{} + x; }
inline f64xR load(const double* p) noexcept {
  f64xR v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store(double* p, f64xR v) noexcept { std::memcpy(p, &v, sizeof v); }
/// double_lanes floats, widened.
inline f64xR load_wide(const float* p) noexcept {
  typedef float h __attribute__((vector_size(double_lanes * sizeof(float))));
  h v;
  std::memcpy(&v, p, sizeof v);
  return __builtin_convertvector(v, f64xR);
}
/// double_lanes int32s, widened (e.g. to a mask of -1 and 0).
inline i64xR load_wide(const std::int32_t* p) noexcept {
  typedef std::int32_t h __attribute__((vector_size(double_lanes * sizeof(std::int32_t))));
  h v;
  std::memcpy(&v, p, sizeof v);
  return __builtin_convertvector(v, i64xR);
}
/// The lanes rounded to float and stored (double_lanes floats).
inline void store_narrow(float* p, f64xR x) noexcept {
  typedef float h __attribute__((vector_size(double_lanes * sizeof(float))));
  const h v = __builtin_convertvector(x, h);
  std::memcpy(p, &v, sizeof v);
}
/// Correctly rounded lane-wise square root (as std::sqrt).
inline f64xR sqrt_of(f64xR x) noexcept {
#if defined(__AVX512F__)
  return reinterpret_cast<f64xR>(_mm512_maskz_sqrt_pd(0xFF, reinterpret_cast<__m512d>(x)));
#elif defined(__AVX__) && defined(__FMA__)
  return reinterpret_cast<f64xR>(_mm256_sqrt_pd(reinterpret_cast<__m256d>(x)));
#else
  for (std::size_t k = 0; k < double_lanes; ++k) x[k] = std::sqrt(x[k]);
  return x;
#endif
}
/// a * b + c, fused exactly when the target has FMA (madd's twin).
inline f64xR madd(f64xR a, f64xR b, f64xR c) noexcept {
#if defined(__AVX512F__)
  return reinterpret_cast<f64xR>(_mm512_fmadd_pd(reinterpret_cast<__m512d>(a), reinterpret_cast<__m512d>(b),
                                                 reinterpret_cast<__m512d>(c)));
#elif defined(__FMA__) && defined(__AVX__)
  return reinterpret_cast<f64xR>(_mm256_fmadd_pd(reinterpret_cast<__m256d>(a), reinterpret_cast<__m256d>(b),
                                                 reinterpret_cast<__m256d>(c)));
#elif defined(LIGHTSLAB_FMA)
  for (std::size_t k = 0; k < double_lanes; ++k) a[k] = std::fma(a[k], b[k], c[k]);
  return a;
#else
  return a * b + c;
#endif
}
/// Whether any lane of a mask is set.
inline bool any_of(i64xR m) noexcept {
  std::int64_t a = 0;
  for (std::size_t k = 0; k < double_lanes; ++k) a |= m[k];
  return a != 0;
}
/// |x| with the sign of s, lane-wise (as std::copysign).
inline f64xR copysign_of(f64xR x, f64xR s) noexcept {
  i64xR a, b;
  std::memcpy(&a, &x, sizeof a);
  std::memcpy(&b, &s, sizeof b);
  const std::int64_t sign = std::int64_t(1) << 63;
  a = (a & ~sign) | (b & sign);
  std::memcpy(&x, &a, sizeof a);
  return x;
}
#endif

/// The float twin of sqrt_lanes(double*, n): block_lanes at a time through sqrt_of.
inline void sqrt_lanes(float* x, std::size_t n) noexcept {
  std::size_t i = 0;
#if defined(LIGHTSLAB_VECTOR_EXT)
  for (; i + block_lanes <= n; i += block_lanes) store(x + i, sqrt_of(load(x + i)));
#endif
  for (; i < n; ++i) x[i] = std::sqrt(x[i]);
}

#if defined(LIGHTSLAB_VECTOR_EXT)
/// Records of C floats, block_lanes of them (record i's component j at float C * i + j of p,
/// e.g. glm::vec3 or Ray arrays), to structure of arrays and back: out[j][i] = record i's
/// component j. Pure data movement, so the same bits as the element-wise loop; with GCC whole
/// registers are loaded and the lanes permuted (two-source shuffles over pairs of registers,
/// then blends by lane), where the loop inserts one float at a time (a third of the camera's
/// and the encoders' block setup).
namespace soa {
template <std::size_t C>
inline constexpr std::size_t pairs = (C + 1) / 2;
/// For a load: lane i of the shuffle of register pair (2w, 2w + 1) that gives component j reads
/// the float s = C * i + j of the pair (0 where s lies in another pair); sel marks the lanes
/// whose float lies in pair w.
template <std::size_t C>
struct LoadTables {
  std::int32_t idx[C][pairs<C>][block_lanes]{}, sel[C][pairs<C>][block_lanes]{};
  constexpr LoadTables() {
    for (std::size_t j = 0; j < C; ++j)
      for (std::size_t w = 0; w < pairs<C>; ++w)
        for (std::size_t i = 0; i < block_lanes; ++i) {
          const std::size_t s = C * i + j, first = 2 * w * block_lanes;
          const bool here = s >= first && s < first + 2 * block_lanes;
          idx[j][w][i] = here ? static_cast<std::int32_t>(s - first) : 0;
          sel[j][w][i] = here ? -1 : 0;
        }
  }
};
/// For a store: float e of output register q holds component j = s mod C of lane s / C
/// (s = q * block_lanes + e), read from the component pair (2m, 2m + 1).
template <std::size_t C>
struct StoreTables {
  std::int32_t idx[C][pairs<C>][block_lanes]{}, sel[C][pairs<C>][block_lanes]{};
  constexpr StoreTables() {
    for (std::size_t q = 0; q < C; ++q)
      for (std::size_t m = 0; m < pairs<C>; ++m)
        for (std::size_t e = 0; e < block_lanes; ++e) {
          const std::size_t s = q * block_lanes + e, j = s % C, i = s / C;
          const bool here = j / 2 == m;
          idx[q][m][e] = here ? static_cast<std::int32_t>((j - 2 * m) * block_lanes + i) : 0;
          sel[q][m][e] = here ? -1 : 0;
        }
  }
};
template <std::size_t C>
inline constexpr LoadTables<C> load_tables{};
template <std::size_t C>
inline constexpr StoreTables<C> store_tables{};
inline i32xN row(const std::int32_t (&r)[block_lanes]) noexcept {
  i32xN v;
  std::memcpy(&v, r, sizeof v);
  return v;
}
#if !defined(__clang__)
/// out[q] = the lanes tables T pick for output q from the register pairs (2m, 2m + 1) of in:
/// load_soa's and store_aos's one permutation, with their tables.
template <std::size_t C, class Tables>
inline void permute(const Tables& T, const f32xN (&in)[C], f32xN (&out)[C]) noexcept {
  for (std::size_t q = 0; q < C; ++q) {
    f32xN r = __builtin_shuffle(in[0], in[C > 1 ? 1 : 0], row(T.idx[q][0]));
    for (std::size_t m = 1; m < pairs<C>; ++m) {
      const f32xN t = __builtin_shuffle(in[2 * m], in[2 * m + 1 < C ? 2 * m + 1 : 2 * m], row(T.idx[q][m]));
      r = row(T.sel[q][m]) ? t : r;
    }
    out[q] = r;
  }
}
#endif
}  // namespace soa

/// out[j][i] = the float at C * i + j of p (block_lanes records of C floats, any alignment).
template <std::size_t C>
inline void load_soa(const void* p, f32xN (&out)[C]) noexcept {
#if defined(__clang__)
  float x[C * block_lanes];
  std::memcpy(x, p, sizeof x);
  for (std::size_t j = 0; j < C; ++j)
    for (std::size_t i = 0; i < block_lanes; ++i) out[j][i] = x[C * i + j];
#else
  f32xN v[C];
  std::memcpy(v, p, sizeof v);
  soa::permute<C>(soa::load_tables<C>, v, out);
#endif
}

/// The float at C * i + j of p = in[j][i]: load_soa's inverse (all C * block_lanes floats written).
template <std::size_t C>
inline void store_aos(void* p, const f32xN (&in)[C]) noexcept {
#if defined(__clang__)
  float x[C * block_lanes];
  for (std::size_t j = 0; j < C; ++j)
    for (std::size_t i = 0; i < block_lanes; ++i) x[C * i + j] = in[j][i];
  std::memcpy(p, x, sizeof x);
#else
  f32xN v[C];
  soa::permute<C>(soa::store_tables<C>, in, v);
  std::memcpy(p, v, sizeof v);
#endif
}
/// Fills pad with block_lanes records of C floats, record k a copy of record min(k, m - 1) of
/// q (a short block padded to a whole one), with whole-register stores: load_soa of pad then
/// reads them back without stalling (a wide load of fresh narrow stores cannot be forwarded
/// from them, which made a single lookup's block encode a quarter slower).
/// @pre 1 <= m <= block_lanes
template <std::size_t C>
inline void pad_records(const void* q, std::size_t m, void* pad) noexcept {
  const unsigned char* const src = static_cast<const unsigned char*>(q);
  // zeroed first: the lanes are then set one by one, in registers, which GCC 12 otherwise takes
  // for reads of an uninitialized vector (-Wmaybe-uninitialized in the tool's -O3 build)
  f32xN v[C]{};
  for (std::size_t j = 0; j < C; ++j) {
    if (m == 1) {
      float x;
      std::memcpy(&x, src + sizeof(float) * j, sizeof x);
      v[j] = splat(x);
    } else {
      for (std::size_t k = 0; k < block_lanes; ++k) {
        float x;
        std::memcpy(&x, src + sizeof(float) * (C * (k < m ? k : m - 1) + j), sizeof x);
        v[j][k] = x;
      }
    }
  }
  store_aos<C>(pad, v);
}

#endif

#if defined(LIGHTSLAB_VECTOR_EXT)
/// dst[k] = the low byte of v[k], for the block_lanes lanes (one narrowing store with AVX-512).
inline void store_bytes(void* dst, i32xN v) noexcept {
#if defined(__AVX512F__) && defined(__FMA__)
  static_assert(sizeof(i32xN) == sizeof(__m512i));
  // (masked: GCC 12 warns of the unmasked form's undefined source)
  _mm_storeu_si128(static_cast<__m128i*>(dst), _mm512_maskz_cvtepi32_epi8(0xFFFF, reinterpret_cast<__m512i>(v)));
#else
  unsigned char b[block_lanes];
  for (std::size_t k = 0; k < block_lanes; ++k) b[k] = static_cast<unsigned char>(v[k]);
  std::memcpy(dst, b, sizeof b);
#endif
}
#endif

/// Appends the lanes of one block selected by `keep` (bit k: lane k) to dst in lane order:
/// dst[0, popcount(keep)) = src[k] for the set bits k. dst needs block_lanes entries (whole
/// blocks are stored with AVX-512); returns the count.
inline std::size_t compress_block(const float* src, unsigned keep, float* dst) noexcept {
#if defined(__AVX512F__) && defined(__FMA__)
  static_assert(block_lanes == 16);
  _mm512_storeu_ps(dst, _mm512_maskz_compress_ps(static_cast<__mmask16>(keep), _mm512_loadu_ps(src)));
  return static_cast<std::size_t>(__builtin_popcount(keep));
#else
  std::size_t n = 0;
  for (std::size_t k = 0; k < block_lanes; ++k) {
    dst[n] = src[k];
    n += (keep >> k) & 1u;
  }
  return n;
#endif
}
/// compress_block of the positions first + k: dst[0, popcount(keep)) = first + k for the set bits k
/// (compressed in a register, then stored whole: a compressing store to memory is slow on Zen 4).
inline std::size_t compress_positions(std::uint32_t first, unsigned keep, std::uint32_t* dst) noexcept {
#if defined(__AVX512F__) && defined(__FMA__)
  const __m512i at = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(first)),
                                      _mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0));
  _mm512_storeu_si512(dst, _mm512_maskz_compress_epi32(static_cast<__mmask16>(keep), at));
  return static_cast<std::size_t>(__builtin_popcount(keep));
#else
  std::size_t n = 0;
  for (std::size_t k = 0; k < block_lanes; ++k) {
    dst[n] = first + static_cast<std::uint32_t>(k);
    n += (keep >> k) & 1u;
  }
  return n;
#endif
}

/// Blocks of split_by_unit: its output arrays need this many entries past n (the vector path
/// stores whole blocks).
inline constexpr std::size_t split_slack = 16;

/// Splits the positions of v[0, n) by where v lies against [0, 1]: first + i goes to below[]
/// where v[i] < 1 and to above[] where v[i] > 0 (both for a v in (0, 1); neither for NaN), in
/// increasing order; n_below, n_above are the counts. below and above need n + split_slack
/// entries (the AVX-512 path compresses 16 positions at a time and stores whole blocks).
inline void split_by_unit(const float* v, std::size_t n, std::uint32_t first, std::uint32_t* below,
                          std::size_t& n_below, std::uint32_t* above, std::size_t& n_above) noexcept {
  std::size_t i = 0, nb = 0, na = 0;
#if defined(__AVX512F__) && defined(__FMA__)
  static_assert(split_slack >= block_lanes);
  const __m512 one = _mm512_set1_ps(1.0f), zero = _mm512_setzero_ps();
  for (; i + block_lanes <= n; i += block_lanes) {
    const __m512 x = _mm512_loadu_ps(v + i);
    const auto at = first + static_cast<std::uint32_t>(i);
    nb += compress_positions(at, _mm512_cmp_ps_mask(x, one, _CMP_LT_OQ), below + nb);
    na += compress_positions(at, _mm512_cmp_ps_mask(x, zero, _CMP_GT_OQ), above + na);
  }
#endif
  for (; i < n; ++i) {  // kept where it belongs, branch-free
    below[nb] = above[na] = first + static_cast<std::uint32_t>(i);
    nb += v[i] < 1.0f;
    na += v[i] > 0.0f;
  }
  n_below = nb;
  n_above = na;
}

}  // namespace lightslab::detail
