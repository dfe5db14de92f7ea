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

#include "../concepts/sample.hpp"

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
