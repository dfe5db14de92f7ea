// SPDX-License-Identifier: MIT
/// @file
/// What the environment-map parameterizations (param/lat_long.hpp ... octahedral.hpp) share: a
/// robust normalization of query directions, clamping of coordinates, and the texel-centred grid
/// (texel k of n covers [k/n, (k+1)/n]: to_grid(c) = c * n - 0.5). Not part of the API.
#pragma once

#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "../concepts/parameterization.hpp"
#include "../core/error.hpp"
#include "simd.hpp"

namespace lightslab::detail {

/// Largest width or height of the maps whose sides are free (lat-long, octahedral, parabolic,
/// sphere map): beyond 2^24 texels float coordinates cannot address a texel.
inline constexpr std::uint32_t free_map_max_resolution = 1u << 24;

/// Those maps' resolution check. @throws Error naming the map when width or height is 0 or
/// above free_map_max_resolution.
inline void check_free_map_resolution(const char* map, std::uint32_t width, std::uint32_t height) {
  constexpr std::uint32_t max = free_map_max_resolution;
  if (width < 1 || height < 1 || width > max || height > max)
    throw Error(std::string("lightslab::") + map + ": resolution must be between 1 and 2^24 texels in each dimension, got " +
                std::to_string(width) + " x " + std::to_string(height));
}

/// Clamps to [0, 1]; NaN becomes 0.
inline float clamp01(float x) noexcept { return x > 0.0f ? (x < 1.0f ? x : 1.0f) : 0.0f; }

/// The unit vector along d, robust to tiny and huge finite lengths; false for a zero, NaN or
/// infinite d.
inline bool unit_direction(const glm::vec3& d, glm::vec3& n) noexcept {
  if (!std::isfinite(d.x) || !std::isfinite(d.y) || !std::isfinite(d.z)) return false;
  const float m = std::fmax(std::fabs(d.x), std::fmax(std::fabs(d.y), std::fabs(d.z)));
  if (!(m > 0.0f)) return false;
  const glm::vec3 s = d / m;  // largest component +-1: no overflow or underflow below
  n = s / std::sqrt(madd(s.z, s.z, madd(s.y, s.y, s.x * s.x)));  // madd: as the lanes below
  return true;
}

#if defined(LIGHTSLAB_VECTOR_EXT)
/// unit_direction of block_lanes directions (x, y, z) at once, lane for lane the same bits:
/// returns the lanes where it returns true (-1) and sets (nx, ny, nz) there; elsewhere they are 0.
inline i32xN unit_direction(f32xN x, f32xN y, f32xN z, f32xN& nx, f32xN& ny, f32xN& nz) noexcept {
  const f32xN ax = abs_of(x), ay = abs_of(y), az = abs_of(z);
  const auto finite = (ax <= 3.402823466e+38f) & (ay <= 3.402823466e+38f) & (az <= 3.402823466e+38f);
  const f32xN mxy = ax > ay ? ax : ay;
  const f32xN m = mxy > az ? mxy : az;  // == fmax of the three where they are finite
  const i32xN ok = finite & (m > 0.0f);
  const f32xN one = splat(1.0f), zero{};
  const f32xN mm = ok ? m : one;
  const f32xN sx = (ok ? x : zero) / mm, sy = (ok ? y : zero) / mm, sz = (ok ? z : zero) / mm;
  const f32xN l = sqrt_of(madd(sz, sz, madd(sy, sy, sx * sx)));
  const f32xN ll = ok ? l : one;
  nx = sx / ll;
  ny = sy / ll;
  nz = sz / ll;
  return ok;
}

/// texel_to_grid of block_lanes coordinates (u, v), lane-wise (fused as there): the end of the
/// environment maps' block encoders.
inline void store_texel_grid(f32xN u, f32xN v, std::uint32_t w, std::uint32_t h, float (&g)[2][block_lanes]) noexcept {
  store(g[0], madd(u, splat(static_cast<float>(w)), splat(-0.5f)));
  store(g[1], madd(v, splat(static_cast<float>(h)), splat(-0.5f)));
}

/// Query statuses of block_lanes lanes (QueryStatus values in int32 lanes): `if_ok`
/// (QueryStatus::ok unless given) where ok, QueryStatus::invalid elsewhere.
inline i32xN status_lanes(QueryStatus s) noexcept { return i32xN{} + static_cast<std::int32_t>(s); }
inline i32xN status_where(i32xN ok, i32xN if_ok = status_lanes(QueryStatus::ok)) noexcept {
  return ok ? if_ok : status_lanes(QueryStatus::invalid);
}

/// The paraboloid maps' decode, lane-wise: the point p (px, py) pulled onto the unit disk where
/// it lies outside, s = |p|^2 (1 there) and k = 1 / (1 + s); the direction is (2 p k, (1 - s) k)
/// on the front paraboloid.
inline void paraboloid_disk(f32xN& px, f32xN& py, f32xN& s, f32xN& k) noexcept {
  const f32xN one = splat(1.0f);
  s = madd(py, py, px * px);
  const auto out = s > 1.0f;
  const f32xN r = sqrt_of(out ? s : one);
  px = out ? px / r : px;
  py = out ? py / r : py;
  s = out ? one : s;
  k = one / (one + s);
}

#endif

/// What an environment map's decode_block gives, one lane at a time (its form without vector
/// extensions): (x, y, z)[i] = p.decode((u[i], v[i])).
template <class P>
inline void decode_lanes(const P& p, const float* u, const float* v, float* x, float* y, float* z) noexcept {
  for (std::size_t i = 0; i < block_lanes; ++i) {
    const glm::vec3 d = p.decode(glm::vec2(u[i], v[i]));
    x[i] = d.x;
    y[i] = d.y;
    z[i] = d.z;
  }
}

/// An environment map's decode of block_lanes coordinates (its decode_block where it has
/// one), bit for bit.
template <class P>
inline void decode_any_block(const P& p, const float* u, const float* v, float* x, float* y, float* z) noexcept {
  if constexpr (requires { p.decode_block(u, v, x, y, z); }) p.decode_block(u, v, x, y, z);
  else decode_lanes(p, u, v, x, y, z);
}

/// What an environment map's encode_grid_block gives, one lane at a time (its form without
/// vector extensions): g[k][i] = p.to_grid(p.encode(q[i]).coord)[k], status[i] its status.
template <class P>
inline void encode_grid_lanes(const P& p, const glm::vec3* q, float (&g)[2][block_lanes], QueryStatus* status) noexcept {
  for (std::size_t i = 0; i < block_lanes; ++i) {
    const Encoded<2> e = p.encode(q[i]);
    const glm::vec2 gi = p.to_grid(e.coord);
    g[0][i] = gi.x;
    g[1][i] = gi.y;
    status[i] = e.status;
  }
}

#if defined(LIGHTSLAB_VECTOR_EXT)
/// A map with the lanes form of its encode: p.encode_lanes(x, y, z, u, v) gives encode's
/// coordinates and (as its result) statuses of block_lanes directions at once, bit for bit.
template <class P>
concept EncodesLanes = requires(const P& p, f32xN x, f32xN& u) {
  { p.encode_lanes(x, x, x, u, u) } -> std::same_as<i32xN>;
};
#endif

/// An environment map's encode_grid_block: encode and to_grid of the block_lanes directions q,
/// through p.encode_lanes where the build has vector lanes: g[k][i] =
/// p.to_grid(p.encode(q[i]).coord)[k], status[i] = p.encode(q[i]).status, bit for bit.
template <class P>
inline void encode_grid_block(const P& p, const glm::vec3* q, float (&g)[2][block_lanes], QueryStatus* status) noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
  static_assert(EncodesLanes<P>);
  static_assert(sizeof(glm::vec3) == 3 * sizeof(float) && std::is_trivially_copyable_v<glm::vec3>);
  f32xN in[3], u, v;
  load_soa<3>(q, in);
  const i32xN st = p.encode_lanes(in[0], in[1], in[2], u, v);
  store_texel_grid(u, v, p.extents()[0], p.extents()[1], g);
  static_assert(sizeof(QueryStatus) == 1);
  store_bytes(status, st);
#else
  encode_grid_lanes(p, q, g, status);
#endif
}

/// encode of the block_lanes directions (x, y, z)[i] in structure-of-arrays form: (u, v)[i] =
/// p.encode(d).coord, status[i] its status, bit for bit; in vector lanes where p has them.
template <class P>
inline void encode_block(const P& p, const float* x, const float* y, const float* z, float* u, float* v,
                         QueryStatus* status) noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
  if constexpr (EncodesLanes<P>) {
    f32xN uu, vv;
    const i32xN st = p.encode_lanes(load(x), load(y), load(z), uu, vv);
    store(u, uu);
    store(v, vv);
    store_bytes(status, st);
    return;
  }
#endif
  for (std::size_t i = 0; i < block_lanes; ++i) {
    const Encoded<2> e = p.encode(glm::vec3(x[i], y[i], z[i]));
    u[i] = e.coord.x;
    v[i] = e.coord.y;
    status[i] = e.status;
  }
}

/// The jacobian of block_lanes coordinates (u, v)[i]: j[i] = p.jacobian((u[i], v[i])), bit for
/// bit; in vector lanes where p has them (jacobian_lanes).
template <class P>
inline void jacobian_block(const P& p, const float* u, const float* v, float* j) noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
  if constexpr (requires(f32xN x) {
                  { p.jacobian_lanes(x, x) } -> std::same_as<f32xN>;
                }) {
    store(j, p.jacobian_lanes(load(u), load(v)));
    return;
  }
#endif
  for (std::size_t i = 0; i < block_lanes; ++i) j[i] = static_cast<float>(p.jacobian(glm::vec2(u[i], v[i])));
}

/// Texel-centred grid position of normalized coordinates c on a w x h grid, and its inverse.
inline glm::vec2 texel_to_grid(const glm::vec2& c, std::uint32_t w, std::uint32_t h) noexcept {
  // fused where the target has FMA, as the lat-long block encoder's lanes (detail/simd.hpp)
  return {madd(c.x, static_cast<float>(w), -0.5f), madd(c.y, static_cast<float>(h), -0.5f)};
}
inline glm::vec2 texel_from_grid(const glm::vec2& g, std::uint32_t w, std::uint32_t h) noexcept {
  return {(g.x + 0.5f) / static_cast<float>(w), (g.y + 0.5f) / static_cast<float>(h)};
}

}  // namespace lightslab::detail
