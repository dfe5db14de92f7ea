// SPDX-License-Identifier: MIT
/// @file
/// The SampleType concept and its customization point, `sample_traits<S>`.
///
/// A sample is what one grid point of a light field stores (an RGB radiance, a 2D texture
/// coordinate, a 4D ray, a direction, optionally with a coverage flag). Reconstruction works on
/// float *accumulators*: `load` turns a stored sample into `channels` floats, filters sum weighted
/// accumulators, and `decode` turns the filtered accumulator into the user-facing `value_type`
/// (renormalizing a direction, dividing out coverage, ...). `store` is the inverse of `load` up to
/// the storage scalar's quantization.
///
/// To add a sample type, specialize `lightslab::sample_traits<T>` with:
///   using scalar_type   = ...;            // a StorageScalar (float, Half, Unorm8, Unorm16, ...)
///   using value_type    = ...;            // what a lookup returns
///   static constexpr std::size_t channels;  // stored channels, 1..8
///   static constexpr bool has_coverage;   // a coverage channel says where the ray missed
///   static constexpr bool interpolable;   // false: only nearest lookup makes sense
///   static accum_type load(const T&);     // accum_type = std::array<float, channels>
///   static T store(const accum_type&);
///   static value_type decode(const accum_type&);  // of a filtered accumulator
///   static T encode(const value_type&);           // a user value to a stored sample
#pragma once

#include <array>
#include <concepts>
#include <cstddef>
#include <type_traits>

#include "../core/scalar.hpp"

namespace lightslab {

/// Customization point; specialize for each sample type. The primary template is left
/// incomplete so that a missing specialization is caught by the SampleType concept.
template <class T>
struct sample_traits;

/// Float accumulator of N channels, the currency of reconstruction filters.
template <std::size_t N>
using Accum = std::array<float, N>;

namespace detail {
template <class T>
concept HasSampleTraits = requires { sample_traits<T>::channels; };
}  // namespace detail

/// A type a light field can store: regular, trivially copyable, and described by sample_traits.
template <class T>
concept SampleType =
    std::regular<T> && std::is_trivially_copyable_v<T> && detail::HasSampleTraits<T> &&
    StorageScalar<typename sample_traits<T>::scalar_type> &&
    (sample_traits<T>::channels >= 1 && sample_traits<T>::channels <= 8) &&
    std::copyable<typename sample_traits<T>::value_type> &&
    requires(const T& s, const Accum<sample_traits<T>::channels>& a,
             const typename sample_traits<T>::value_type& v) {
      { sample_traits<T>::has_coverage } -> std::convertible_to<bool>;
      { sample_traits<T>::interpolable } -> std::convertible_to<bool>;
      { sample_traits<T>::load(s) } -> std::same_as<Accum<sample_traits<T>::channels>>;
      { sample_traits<T>::store(a) } -> std::same_as<T>;
      { sample_traits<T>::decode(a) } -> std::same_as<typename sample_traits<T>::value_type>;
      { sample_traits<T>::encode(v) } -> std::same_as<T>;
    };

/// A SampleType that may be interpolated (linear and quadrilinear filters need this).
template <class T>
concept InterpolableSample = SampleType<T> && sample_traits<T>::interpolable;

/// Shorthands.
template <SampleType S>
using sample_value_t = typename sample_traits<S>::value_type;
template <SampleType S>
using sample_accum_t = Accum<sample_traits<S>::channels>;

}  // namespace lightslab
