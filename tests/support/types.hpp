// SPDX-License-Identifier: MIT
/// @file
/// Type lists for typed test suites, readable names for them (`TypeNames`, a gtest name
/// generator: "Rgb_unorm8"), per-sample tolerance helpers, a bitwise comparison, and random
/// stored samples.
#pragma once

#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>

#include <gtest/gtest.h>

#include <lightslab/lightslab.hpp>

#include "archetypes.hpp"
#include "random.hpp"

namespace lightslab::test {

using Scalars = ::testing::Types<float, Half, Unorm8, Unorm16>;

// ---- names ------------------------------------------------------------------------------------

template <class T>
struct TypeName;
template <>
struct TypeName<float> {
  static std::string get() { return "float"; }
};
template <>
struct TypeName<Half> {
  static std::string get() { return "half"; }
};
template <>
struct TypeName<Unorm8> {
  static std::string get() { return "unorm8"; }
};
template <>
struct TypeName<Unorm16> {
  static std::string get() { return "unorm16"; }
};
template <class T>
struct TypeName<Rgb<T>> {
  static std::string get() { return "Rgb_" + TypeName<T>::get(); }
};
template <class T>
struct TypeName<Ray4<T>> {
  static std::string get() { return "Ray4_" + TypeName<T>::get(); }
};
template <class T>
struct TypeName<TexCoord2<T>> {
  static std::string get() { return "TexCoord2_" + TypeName<T>::get(); }
};
template <class T>
struct TypeName<Direction3<T>> {
  static std::string get() { return "Direction3_" + TypeName<T>::get(); }
};
template <class S>
struct TypeName<Covered<S>> {
  static std::string get() { return "Covered_" + TypeName<S>::get(); }
};
template <>
struct TypeName<MinimalSample> {
  static std::string get() { return "MinimalSample"; }
};
template <>
struct TypeName<ObjectId> {
  static std::string get() { return "ObjectId"; }
};

/// gtest name generator for TYPED_TEST_SUITE.
struct TypeNames {
  template <class T>
  static std::string GetName(int) {
    return TypeName<T>::get();
  }
};

// ---- bits -------------------------------------------------------------------------------------

/// Bitwise equality of two objects without padding (floats compared as bits: a NaN equals itself,
/// +0 differs from -0). This is what "bit for bit" means in the tests.
template <class T>
bool same_bits(const T& a, const T& b) noexcept {
  static_assert(std::is_trivially_copyable_v<T>, "same_bits needs a trivially copyable type");
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

// ---- channels of a value ----------------------------------------------------------------------

/// Channel k of a sample's decoded value (a GLM vector, or MinimalValue).
template <int L>
float channel(const glm::vec<L, float>& v, std::size_t k) noexcept {
  return v[static_cast<int>(k)];
}
inline float channel(const MinimalValue& v, std::size_t) noexcept { return v.level; }

// ---- tolerances -------------------------------------------------------------------------------

template <SampleType S>
using scalar_of = typename sample_traits<S>::scalar_type;

/// Largest error a scalar T stores a value of magnitude up to |x| with.
template <class T>
float scalar_error(double x) noexcept {
  return scalar_traits<T>::max_error(static_cast<float>(std::abs(x)));
}

// ---- random stored samples --------------------------------------------------------------------

/// A random stored scalar: any code for Unorm, any finite bit pattern for Half, a finite float
/// spread over many magnitudes for float (no NaN: samples compare with operator==).
template <class T>
T random_scalar(Rng& rng) {
  if constexpr (std::is_same_v<T, float>) {
    const float mag = std::ldexp(rng.uniformf(0.5f, 1.0f), rng.integer(-20, 20));
    return rng.coin() ? -mag : mag;
  } else if constexpr (std::is_same_v<T, Half>) {
    for (;;) {
      const auto b = static_cast<std::uint16_t>(rng.integer<unsigned>(0, 0xffff));
      if ((b & 0x7c00u) != 0x7c00u) return Half::from_bits(b);
    }
  } else {
    return T::from_code(static_cast<typename T::storage_type>(rng.integer<std::uint32_t>(0, T::max_code)));
  }
}

/// A random stored sample made of `channels` scalars, built channel by channel.
template <SampleType S>
S random_sample(Rng& rng) {
  if constexpr (std::is_same_v<S, ObjectId>) {
    return ObjectId{static_cast<std::uint32_t>(rng.bits())};
  } else {
    using T = scalar_of<S>;
    constexpr std::size_t N = sample_traits<S>::channels;
    static_assert(sizeof(S) == N * sizeof(T), "random_sample: S must be N packed scalars");
    std::array<T, N> c;
    for (auto& x : c) x = random_scalar<T>(rng);
    return std::bit_cast<S>(c);
  }
}

}  // namespace lightslab::test
