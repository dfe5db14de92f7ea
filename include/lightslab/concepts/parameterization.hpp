// SPDX-License-Identifier: MIT
/// @file
/// The Parameterization concept: how a query (a ray for a 4D light field, a direction for a 2D
/// environment map) becomes coordinates, and how coordinates become grid positions.
///
/// Like mdspan's layout mapping, a parameterization is a small copyable value built from a
/// resolution. Its contract:
///   - `P::rank`: 4 for two-plane light fields, 2 for environment maps;
///   - `P::query_type`: what is looked up (Ray, or glm::vec3 direction);
///   - `P::coord_type` = glm::vec<rank, float>: normalized coordinates, [0, 1]^rank over the
///     domain. These are what a geometry field stores as a code (TexCoord2, Ray4), so they do not
///     depend on the resolution;
///   - `p.extents()`: samples per dimension, dimension 0 fastest in memory;
///   - `p.encode(q)` -> `Encoded<rank>`: coordinates plus a QueryStatus; a query outside the domain,
///     parallel to it or not finite is reported there, never turned into NaN coordinates;
///   - `p.decode(c)`: the query at normalized coordinates c (inverse of encode on the domain);
///   - `p.to_grid(c)`: continuous grid position of c, where integer k is sample k (so the filter
///     taps of c are floor and floor + 1 of it), and `p.from_grid(g)` its inverse;
///   - `p.jacobian(c)`: measure of the query domain per unit coordinate volume at c (steradians
///     for environment maps, etendue for two-plane fields).
#pragma once

#include <array>
#include <concepts>
#include <cstddef>
#include <cstdint>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

namespace lightslab {

/// What encode says about a query.
enum class QueryStatus : std::uint8_t {
  ok = 0,        ///< inside the domain; coordinates in [0, 1]^rank
  outside,       ///< finite coordinates, but outside [0, 1]^rank (lookups clamp to the edge)
  parallel,      ///< the ray is parallel to the planes: it has no coordinates (they are 0)
  backward,      ///< the ray crosses the slab against its orientation (coordinates are finite)
  invalid,       ///< NaN, infinity or a zero direction in the query (coordinates are 0)
};

constexpr const char* to_string(QueryStatus s) noexcept {
  switch (s) {
    case QueryStatus::ok: return "ok";
    case QueryStatus::outside: return "outside";
    case QueryStatus::parallel: return "parallel";
    case QueryStatus::backward: return "backward";
    case QueryStatus::invalid: return "invalid";
  }
  return "unknown";
}

/// True when a lookup at the encoded coordinates means something (possibly clamped to the edge).
constexpr bool has_coordinates(QueryStatus s) noexcept {
  return s == QueryStatus::ok || s == QueryStatus::outside;
}

/// Extents of a rank-R grid, dimension 0 fastest.
template <std::size_t R>
using Extents = std::array<std::uint32_t, R>;

/// Coordinates plus the status of the query they came from.
template <std::size_t R>
struct Encoded {
  glm::vec<static_cast<int>(R), float> coord{0.0f};
  QueryStatus status = QueryStatus::invalid;
};

template <class P>
concept Parameterization =
    std::copyable<P> && requires { P::rank; typename P::query_type; typename P::coord_type; } &&
    (P::rank == 2 || P::rank == 4) &&
    std::same_as<typename P::coord_type, glm::vec<static_cast<int>(P::rank), float>> &&
    requires(const P& p, const typename P::query_type& q, const typename P::coord_type& c) {
      { p.extents() } -> std::convertible_to<Extents<P::rank>>;
      { p.encode(q) } -> std::same_as<Encoded<P::rank>>;
      { p.decode(c) } -> std::same_as<typename P::query_type>;
      { p.to_grid(c) } -> std::same_as<typename P::coord_type>;
      { p.from_grid(c) } -> std::same_as<typename P::coord_type>;
      { p.jacobian(c) } -> std::convertible_to<float>;
    };

}  // namespace lightslab
