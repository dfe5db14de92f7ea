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
/// decoded value is S's default value with coverage 0.
#pragma once

#include <cstddef>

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
    if (!(c > 0.0f)) return {typename inner::value_type{}, 0.0f};
    return {inner::decode(unpremultiply(a)), c};
  }
  static constexpr Covered<S> encode(const value_type& v) noexcept {
    Covered<S> s{};
    s.value = inner::encode(v.value);
    s.coverage = scalar_traits<scalar_type>::from_float(v.coverage);
    return s;
  }

 private:
  static constexpr Accum<inner::channels> unpremultiply(const Accum<channels>& a) noexcept {
    const float inv = 1.0f / a[inner::channels];
    Accum<inner::channels> r{};
    for (std::size_t i = 0; i < inner::channels; ++i) r[i] = a[i] * inv;
    return r;
  }
};

}  // namespace lightslab
