// SPDX-License-Identifier: MIT
/// @file
/// The environment-map parameterizations by name, for code that picks one at run time (the
/// command line, file metadata): `visit_env_param("cube_map", 64, fn)` calls
/// `fn(CubeMap(6 * 64, 64))`. Each is built in its natural layout from one size n (the texels
/// across one disk, face or square):
///
///   name              type            width x height
///   lat_long          LatLong         2n x n
///   sphere_map        SphereMap       n x n
///   parabolic         Parabolic       n x n      (one hemisphere, +Z)
///   dual_paraboloid   DualParaboloid  2n x n
///   cube_map          CubeMap         6n x n
///   octahedral        Octahedral      n x n
///
/// `make_env_param<P>(n)` builds a type directly (`env_param_size(p)` is its n);
/// `env_param_like<P>(latlong)` sizes one to hold
/// about a lat-long map's detail. `env_param_name<P>` is the name of a type. Coordinates do not depend on the resolution, so
/// any n gives the same encode and decode.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>

#include "../core/error.hpp"
#include "cube_map.hpp"
#include "dual_paraboloid.hpp"
#include "lat_long.hpp"
#include "octahedral.hpp"
#include "parabolic.hpp"
#include "sphere_map.hpp"

namespace lightslab {

template <class P>
inline constexpr std::string_view env_param_name = "";
template <>
inline constexpr std::string_view env_param_name<LatLong> = "lat_long";
template <>
inline constexpr std::string_view env_param_name<SphereMap> = "sphere_map";
template <>
inline constexpr std::string_view env_param_name<Parabolic> = "parabolic";
template <>
inline constexpr std::string_view env_param_name<DualParaboloid> = "dual_paraboloid";
template <>
inline constexpr std::string_view env_param_name<CubeMap> = "cube_map";
template <>
inline constexpr std::string_view env_param_name<Octahedral> = "octahedral";

inline constexpr std::array<std::string_view, 6> env_param_names = {"lat_long",        "sphere_map", "parabolic",
                                                                    "dual_paraboloid", "cube_map",   "octahedral"};

/// Parameterization P of size n in its natural layout (see the file comment).
/// @throws Error for a size outside [1, 2^20].
template <class P>
P make_env_param(std::uint32_t n) {
  if (n < 1 || n > (1u << 20)) throw Error("make_env_param: size " + std::to_string(n) + " is not in [1, 2^20]");
  if constexpr (std::is_same_v<P, LatLong> || std::is_same_v<P, DualParaboloid>) return P(2 * n, n);
  else if constexpr (std::is_same_v<P, CubeMap>) return P(6 * n, n);
  else return P(n, n);
}

/// The size n of p in make_env_param's terms (the texels across one disk, face or square; a
/// lat-long map's height), whatever its layout: make_env_param<P>(env_param_size(p)) is p in
/// its natural layout.
template <class P>
std::uint32_t env_param_size(const P& p) {
  if constexpr (std::is_same_v<P, LatLong> || std::is_same_v<P, DualParaboloid> || std::is_same_v<P, CubeMap>)
    return p.height();
  else
    return p.width();
}

/// Parameterization P with about as many texels per steradian as the lat-long map `src`
/// (2 h^2 texels over the sphere; Parabolic, one hemisphere, gets half as many), at least 16
/// across: the size to resample `src` into without losing or inventing detail.
template <class P>
P env_param_like(const LatLong& src) {
  if constexpr (std::is_same_v<P, LatLong>) {
    return src;
  } else {
    const double h = src.height();
    double n = h;  // dual paraboloid: 2 n^2 texels; parabolic: n^2 over one hemisphere
    if constexpr (std::is_same_v<P, CubeMap>) n = h / std::sqrt(3.0);
    if constexpr (std::is_same_v<P, Octahedral> || std::is_same_v<P, SphereMap>) n = h * std::sqrt(2.0);
    return make_env_param<P>(static_cast<std::uint32_t>(std::max(16.0, std::round(n))));
  }
}

/// Calls fn with the parameterization called `name`, of size n (see the file comment).
/// @throws Error for an unknown name (the message lists the known ones) or a bad size.
template <class Fn>
decltype(auto) visit_env_param(std::string_view name, std::uint32_t n, Fn&& fn) {
  if (name == "lat_long") return fn(make_env_param<LatLong>(n));
  if (name == "sphere_map") return fn(make_env_param<SphereMap>(n));
  if (name == "parabolic") return fn(make_env_param<Parabolic>(n));
  if (name == "dual_paraboloid") return fn(make_env_param<DualParaboloid>(n));
  if (name == "cube_map") return fn(make_env_param<CubeMap>(n));
  if (name == "octahedral") return fn(make_env_param<Octahedral>(n));
  std::string known;
  for (auto k : env_param_names) known += (known.empty() ? "" : ", ") + std::string(k);
  throw Error("unknown environment map parameterization '" + std::string(name) + "' (known: " + known + ")");
}

}  // namespace lightslab
