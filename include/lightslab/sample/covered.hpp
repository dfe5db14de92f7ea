// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Covered<S>: a sample S plus a coverage channel saying whether the sample's ray hit
/// the object (1) or missed it (0), stored in S's own scalar (the alpha of the paper's RGBA).
///
/// Interpolation is premultiplied: `load` scales S's channels by the coverage, filters sum the
/// result, and `decode` divides the coverage back out. So a filtered code at a silhouette is the
/// average of the *covered* neighbours only (missed samples carry no code and never drag it
/// towards garbage), while the filtered coverage is the fraction of the footprint that hit,
/// which pass 2 uses to blend the object over the background. Where no neighbour is covered the
/// decoded value is S's default value with coverage 0; so it is where the filtered coverage is
/// NaN or infinite (garbage in the storage). `encode` clamps the coverage, a fraction, to [0, 1]
/// (NaN to 0). A coverage interpolated down to denormal size (the only covered tap weighted
/// 1e-40) still decodes a finite value, as precise as the premultiplied channels' resolution.
#pragma once

#include <cstddef>
#include <limits>
#include <type_traits>

#include "../concepts/sample.hpp"
#include "../detail/simd.hpp"

namespace lightslab {

template <class V>
struct CoveredValue {
  V value{};
  float coverage = 0.0f;
  friend constexpr bool operator==(const CoveredValue&, const CoveredValue&) noexcept = default;
};

template <SampleType S>
  requires(!sample_traits<S>::has_coverage && sample_traits<S>::channels < 8)
struct Covered {
  using scalar_type = typename sample_traits<S>::scalar_type;
  S value{};
  scalar_type coverage{};
  friend constexpr bool operator==(const Covered&, const Covered&) noexcept = default;
};

template <SampleType S>
struct sample_traits<Covered<S>> {
  using inner = sample_traits<S>;
  using scalar_type = typename inner::scalar_type;
  using value_type = CoveredValue<typename inner::value_type>;
  static constexpr std::size_t channels = inner::channels + 1;
  static constexpr bool has_coverage = true;
  static constexpr bool interpolable = inner::interpolable;

  static constexpr Accum<channels> load(const Covered<S>& s) noexcept {
    const auto a = inner::load(s.value);
    const float c = scalar_traits<scalar_type>::to_float(s.coverage);
    Accum<channels> r{};
    for (std::size_t i = 0; i < inner::channels; ++i) r[i] = a[i] * c;
    r[inner::channels] = c;
    return r;
  }
  static constexpr Covered<S> store(const Accum<channels>& a) noexcept {
    const float c = a[inner::channels];
    Covered<S> s{};
    s.coverage = scalar_traits<scalar_type>::from_float(c);
    if (c > 0.0f) s.value = inner::store(unpremultiply(a));
    return s;
  }
  static constexpr value_type decode(const Accum<channels>& a) noexcept {
    const float c = a[inner::channels];
    if (!(c > 0.0f) || !(c <= std::numeric_limits<float>::max())) return {typename inner::value_type{}, 0.0f};
    return {inner::decode(unpremultiply(a)), c};
  }
#if defined(LIGHTSLAB_VECTOR_EXT)
  /// decode of detail::block_lanes accumulators at once, for a covered unit vector (an inner
  /// type whose decode is detail::unit_or_zero: Direction3): out[k] = decode(a[k]) for k < m,
  /// bit for bit. The common case (covered, the inverse coverage finite, the length above
  /// zero_length and finite) runs in vector registers, one division and one square root for
  /// all lanes; the other lanes go through decode. The batch lookups use it where it exists.
  static void decode_lanes(const Accum<channels> (&a)[detail::block_lanes], std::size_t m, value_type* out) noexcept
    requires(requires { inner::decodes_to_unit; } && channels == 4)
  {
    namespace d = detail;
    static_assert(sizeof(Accum<channels>) == 4 * sizeof(float) && sizeof(value_type) == 4 * sizeof(float) &&
                  std::is_trivially_copyable_v<value_type>);
    constexpr float fmax = std::numeric_limits<float>::max();
    constexpr float zl = inner::zero_length;
    d::f32xN v[4];
    d::load_soa<4>(a, v);  // x c, y c, z c, c
    const d::f32xN c = v[3];
    // unpremultiply's common case, then unit_or_zero's, the same operations lane by lane
    const d::f32xN inv = d::splat(1.0f) / c;
    const d::f32xN r0 = v[0] * inv, r1 = v[1] * inv, r2 = v[2] * inv;
    const d::f32xN len2 = d::madd(r2, r2, d::madd(r1, r1, r0 * r0));
    const auto common = (c > 0.0f) & (c <= fmax) & (inv <= fmax) & (len2 > zl * zl) & (len2 <= fmax);
    const d::f32xN n = d::splat(1.0f) / d::sqrt_of(len2);
    const d::f32xN o[4] = {r0 * n, r1 * n, r2 * n, c};
    value_type lanes[d::block_lanes];
    d::store_aos<4>(lanes, o);
    const unsigned bits = d::mask_bits(common);
    for (std::size_t k = 0; k < m; ++k) out[k] = (bits >> k) & 1u ? lanes[k] : decode(a[k]);
  }
#endif
  static constexpr Covered<S> encode(const value_type& v) noexcept {
    Covered<S> s{};
    s.value = inner::encode(v.value);
    const float c = v.coverage > 0.0f ? (v.coverage < 1.0f ? v.coverage : 1.0f) : 0.0f;  // NaN -> 0
    s.coverage = scalar_traits<scalar_type>::from_float(c);
    return s;
  }

 private:
  static constexpr Accum<inner::channels> unpremultiply(const Accum<channels>& a) noexcept {
    const float c = a[inner::channels];
    const float inv = 1.0f / c;
    Accum<inner::channels> r{};
    if (inv <= std::numeric_limits<float>::max()) {
      for (std::size_t i = 0; i < inner::channels; ++i) r[i] = a[i] * inv;
    } else {  // a denormal coverage, whose inverse overflows: divide (the channels are as small)
      for (std::size_t i = 0; i < inner::channels; ++i) r[i] = a[i] / c;
    }
    return r;
  }
};

}  // namespace lightslab
