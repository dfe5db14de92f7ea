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
/// `env_param_name<P>` is the name of a type. Coordinates do not depend on the resolution, so
/// any n gives the same encode and decode.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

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

/// Calls fn with the parameterization called `name`, of size n (see the file comment).
/// @throws Error for an unknown name (the message lists the known ones) or a bad size.
template <class Fn>
decltype(auto) visit_env_param(std::string_view name, std::uint32_t n, Fn&& fn) {
  if (n < 1 || n > (1u << 20)) throw Error("visit_env_param: size " + std::to_string(n) + " is not in [1, 2^20]");
  if (name == "lat_long") return fn(LatLong(2 * n, n));
  if (name == "sphere_map") return fn(SphereMap(n, n));
  if (name == "parabolic") return fn(Parabolic(n, n));
  if (name == "dual_paraboloid") return fn(DualParaboloid(2 * n, n));
  if (name == "cube_map") return fn(CubeMap(6 * n, n));
  if (name == "octahedral") return fn(Octahedral(n, n));
  std::string known;
  for (auto k : env_param_names) known += (known.empty() ? "" : ", ") + std::string(k);
  throw Error("unknown environment map parameterization '" + std::string(name) + "' (known: " + known + ")");
}

}  // namespace lightslab
