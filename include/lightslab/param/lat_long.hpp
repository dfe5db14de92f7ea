// SPDX-License-Identifier: MIT
/// @file
/// lightslab::LatLong: the latitude-longitude (equirectangular) environment map, a rank-2
/// parameterization of directions (the layout of most HDR panoramas).
///
/// Conventions:
///  - Axes: +Y is up. Longitude phi = atan2(d.x, -d.z) in [-pi, pi], zero at -Z; polar angle
///    theta = angle from +Y in [0, pi].
///  - Coordinates: u = 0.5 + phi / (2 pi) to the right, v = theta / pi downwards, so the centre
///    of the image looks along -Z, +X is at u = 0.75, -X at u = 0.25, and row 0 (the top) is
///    +Y, as in image files. Any width/height ratio is allowed (2:1 gives square texels at the
///    equator).
///  - Domain: the whole sphere; every finite non-zero direction is `ok` with coordinates in
///    [0, 1]^2. NaN, infinite or zero directions are `invalid` with coordinates 0. encode
///    normalizes its argument (any finite length, including tiny and huge ones).
///  - Seam: u = 0 and u = 1 are the same meridian, the half-plane towards +Z (d = +Z itself
///    encodes to u = 1 or u = 0 by the sign of d.x, either decodes to +Z). Singular points: the
///    poles v = 0 (+Y) and v = 1 (-Y), each a whole row of the texture; encode puts a pole at
///    the u that atan2 gives for its (zero) x and z.
///  - Texel centres: texels are cells, as in image files: texel k of n covers [k/n, (k+1)/n],
///    its centre at (k + 0.5) / n, so to_grid(c) = c * n - 0.5 per dimension (unlike TwoPlane,
///    whose samples sit on grid vertices). The edges u = 0, 1 and v = 0, 1 lie half a texel
///    outside the outermost centres.
///  - decode(c) is the unit direction at c. u outside [0, 1] wraps (it is periodic); v outside
///    [0, 1] is clamped (the nearest valid direction, a pole); NaN coordinates read as 0.
///  - jacobian(c) = 2 pi^2 sin(pi v): steradians per unit normalized texture area (exact).
///  - remap_texel: wraps x modulo the width; past a pole (y = -1 or y = height) it reflects y
///    back into the grid and moves x by width / 2 (the texel on the far side of the pole; exact
///    for even widths, half a texel to one side for odd widths). `wraps` is true.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <numbers>
#include <type_traits>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "../concepts/parameterization.hpp"
#include "../detail/atan2.hpp"
#include "../detail/env_map.hpp"
#include "../detail/sincos.hpp"
#include "../detail/simd.hpp"

namespace lightslab {

class LatLong {
 public:
  static constexpr std::size_t rank = 2;
  using query_type = glm::vec3;  ///< a direction (any length; encode normalizes it)
  using coord_type = glm::vec2;  ///< (u, v), u to the right, v downwards
  /// remap_texel continues the texture across its seams (the u seam and the poles).
  static constexpr bool wraps = true;
  /// Largest width or height accepted: beyond 2^24 texels float coordinates cannot address a texel.
  static constexpr std::uint32_t max_resolution = detail::free_map_max_resolution;

  /// @throws Error when width or height is 0 or above max_resolution.
  LatLong(std::uint32_t width, std::uint32_t height) : w_(width), h_(height) {
    detail::check_free_map_resolution("LatLong", width, height);
  }

  std::uint32_t width() const noexcept { return w_; }
  std::uint32_t height() const noexcept { return h_; }
  Extents<2> extents() const noexcept { return {w_, h_}; }

  Encoded<2> encode(const glm::vec3& d) const noexcept {
    Encoded<2> e;
    if (!std::isfinite(d.x) || !std::isfinite(d.y) || !std::isfinite(d.z)) return e;  // invalid, coordinates 0
    const float m = std::fmax(std::fabs(d.x), std::fmax(std::fabs(d.y), std::fabs(d.z)));
    if (!(m > 0.0f)) return e;
    // Both angles are ratios, so the direction is not normalized, only brought to its largest
    // component in [1/2, 1) by a power of two: exact, so every power-of-two multiple of d
    // encodes to the same bits, with no overflow or underflow in the horizontal length. A unit
    // direction is there already (largest component 3^-1/2 to 1) and is used as it is (where a
    // division by m cost a tenth of a lookup).
    float x = d.x, y = d.y, z = d.z;
    if (!(m >= 0.5f && m < 1.0f)) {
      float sm = m;
      if (sm < 0x1p-126f) {  // denormal: up by 2^64 first (exact)
        x *= 0x1p64f;
        y *= 0x1p64f;
        z *= 0x1p64f;
        sm *= 0x1p64f;
      }
      const float f = to_half_binade(sm);
      x *= f;
      y *= f;
      z *= f;
    }
    const float phi = detail::atan2_poly(x, -z);
    // atan2 of the horizontal length and y: accurate at the poles, where acos(y) is not
    const float theta = detail::atan2_poly(std::sqrt(detail::madd(x, x, z * z)), y);
    e.coord = {detail::clamp01(detail::madd(phi, inv_two_pi, 0.5f)), detail::clamp01(theta * inv_pi)};
    e.status = QueryStatus::ok;
    return e;
  }

#if defined(LIGHTSLAB_VECTOR_EXT)
  /// encode of detail::block_lanes directions (dx, dy, dz) at once, lane for lane the same bits
  /// (the same operations, detail/atan2.hpp): (u, v) = encode(d).coord (0 where invalid); returns
  /// the lanes' statuses. The kernel of encode_grid_block and detail::encode_block.
  detail::i32xN encode_lanes(detail::f32xN dx, detail::f32xN dy, detail::f32xN dz, detail::f32xN& u,
                             detail::f32xN& v) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
    using detail::f32xN;
    const f32xN ax = detail::abs_of(dx), ay = detail::abs_of(dy), az = detail::abs_of(dz);
    const auto finite = (ax <= 3.402823466e+38f) & (ay <= 3.402823466e+38f) & (az <= 3.402823466e+38f);
    const f32xN mxy = ax > ay ? ax : ay;
    const f32xN m = mxy > az ? mxy : az;  // == fmax of the three where they are finite
    const auto ok = finite & (m > 0.0f);
    // encode's power of two, lane-wise (see there): none where every lane is a unit direction
    f32xN x = dx, y = dy, z = dz;
    if (detail::mask_bits((m >= 0.5f) & (m < 1.0f)) != (1u << W) - 1u) {
      const auto denormal = m < 0x1p-126f;
      const f32xN up = denormal ? detail::splat(0x1p64f) : detail::splat(1.0f);
      const f32xN f = to_half_binade(m * up);
      x = dx * up * f;
      y = dy * up * f;
      z = dz * up * f;
    }
    const f32xN phi = detail::atan2_poly(x, -z);
    const f32xN theta = detail::atan2_poly(detail::sqrt_of(detail::madd(x, x, z * z)), y);
    const f32xN one = detail::splat(1.0f);
    const f32xN cu = detail::clamp0(detail::madd(phi, detail::splat(inv_two_pi), detail::splat(0.5f)), one);
    const f32xN cv = detail::clamp0(theta * inv_pi, one);
    u = ok ? cu : f32xN{};
    v = ok ? cv : f32xN{};
    return detail::status_where(ok);
  }
#endif

  /// encode and to_grid of detail::block_lanes directions at once (the batch lookup's setup), in
  /// structure-of-arrays form: g[k][i] = to_grid(encode(q[i]).coord)[k], status[i] =
  /// encode(q[i]).status, bit for bit.
  /// @pre q points at detail::block_lanes directions
  void encode_grid_block(const glm::vec3* q, float (&g)[2][detail::block_lanes], QueryStatus* status) const noexcept {
    detail::encode_grid_block(*this, q, g, status);
  }

  /// The power of two 2^-(e + 1) that brings a normal m = 1.x 2^e into [1/2, 1) (exactly 1 for
  /// an m there); for e = 126 and 127 it is a denormal, exact too.
  static float to_half_binade(float m) noexcept {
    std::uint32_t b;
    std::memcpy(&b, &m, sizeof b);
    const int e = static_cast<int>((b >> 23) & 0xffu) - 127;
    const std::uint32_t fb = e <= 125 ? static_cast<std::uint32_t>(126 - e) << 23 : 1u << (148 - e);
    float f;
    std::memcpy(&f, &fb, sizeof f);
    return f;
  }
#if defined(LIGHTSLAB_VECTOR_EXT)
  static detail::f32xN to_half_binade(detail::f32xN m) noexcept {
    detail::i32xN b;
    std::memcpy(&b, &m, sizeof b);
    const detail::i32xN e = ((b >> 23) & 0xff) - 127;
    const detail::i32xN one = detail::i32xN{} + 1;
    const detail::i32xN fb = e <= 125 ? (126 - e) << 23 : one << ((148 - e) & 31);
    detail::f32xN f;
    std::memcpy(&f, &fb, sizeof f);
    return f;
  }
#endif

  /// The direction at coordinates c: u periodic (a non-finite u as 0), v clamped to [0, 1].
  /// Sines and cosines by detail::sincos_poly (within 1e-7 of the exact ones), so that
  /// decode_block gives the same bits.
  glm::vec3 decode(const glm::vec2& c) const noexcept {
    float u = std::isfinite(c.x) ? c.x : 0.0f;
    u -= std::floor(u);  // periodic
    const float phi = (u - 0.5f) * two_pi;
    const float theta = detail::clamp01(c.y) * pi;
    float sp, cp, st, ct;
    detail::sincos_poly(phi, sp, cp);
    detail::sincos_poly(theta, st, ct);
    return {st * sp, ct, -st * cp};
  }

  /// decode of detail::block_lanes coordinates at once, structure of arrays: (x, y, z)[i] =
  /// decode((u[i], v[i])), bit for bit (the same operations, lane by lane).
  void decode_block(const float* uu, const float* vv, float* x, float* y, float* z) const noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
    using detail::f32xN;
    const f32xN u0 = detail::load(uu), one = detail::splat(1.0f);
    f32xN u = detail::abs_of(u0) <= 3.402823466e+38f ? u0 : f32xN{};  // NaN and infinities -> 0
    // floor(u), exact: truncation stepped down for negative non-integers; |u| >= 2^23 is integral
    const f32xN tr = detail::to_float(detail::to_int(detail::abs_of(u) < 0x1p23f ? u : f32xN{}));
    const f32xN fl = detail::abs_of(u) < 0x1p23f ? (tr > u ? tr - one : tr) : u;
    u -= fl;
    const f32xN phi = (u - 0.5f) * two_pi;
    const f32xN v0 = detail::load(vv);
    const f32xN theta = (v0 > 0.0f ? (v0 < 1.0f ? v0 : one) : f32xN{}) * pi;  // clamp01
    f32xN sp, cp, st, ct;
    detail::sincos_poly(phi, sp, cp);
    detail::sincos_poly(theta, st, ct);
    detail::store(x, st * sp);
    detail::store(y, ct);
    detail::store(z, -st * cp);
#else
    detail::decode_lanes(*this, uu, vv, x, y, z);
#endif
  }

  glm::vec2 to_grid(const glm::vec2& c) const noexcept {
    return detail::texel_to_grid(c, w_, h_);
  }
  glm::vec2 from_grid(const glm::vec2& g) const noexcept {
    return detail::texel_from_grid(g, w_, h_);
  }

  /// Steradians per unit normalized texture area: dw = sin(theta) dtheta dphi, theta = pi v,
  /// phi = 2 pi u.
  float jacobian(const glm::vec2& c) const noexcept {
    // sin(pi v) = sin(pi (1 - v)): the argument kept in [0, pi / 2], where the float pi (above
    // the true one) cannot make sin negative at v = 1.
    // Its sine by detail::sincos_poly, so that jacobian_lanes gives the same bits.
    const float v = detail::clamp01(c.y);
    float s, co;
    detail::sincos_poly(pi * std::fmin(v, 1.0f - v), s, co);
    return 2.0f * pi * pi * s;
  }
#if defined(LIGHTSLAB_VECTOR_EXT)
  /// jacobian of detail::block_lanes coordinates at once, lane for lane the same bits.
  detail::f32xN jacobian_lanes(detail::f32xN, detail::f32xN cv) const noexcept {
    const detail::f32xN v = detail::clamp0(cv, detail::splat(1.0f)), w = 1.0f - v;
    detail::f32xN s, co;
    detail::sincos_poly(pi * (v < w ? v : w), s, co);
    return (2.0f * pi * pi) * s;
  }
#endif

  /// The in-grid texel that neighbours `texel` across a seam. @pre texel is at most one texel
  /// outside the grid in x and in y (further out, y is clamped into the grid after the pole
  /// reflection). In-grid texels come back unchanged.
  glm::ivec2 remap_texel(glm::ivec2 t) const noexcept {
    const int w = static_cast<int>(w_), h = static_cast<int>(h_);
    if (t.y < 0) {  // over the north pole
      t.y = -1 - t.y;
      t.x += w / 2;
    } else if (t.y >= h) {  // over the south pole
      t.y = 2 * h - 1 - t.y;
      t.x += w / 2;
    }
    t.y = t.y < 0 ? 0 : (t.y >= h ? h - 1 : t.y);
    t.x %= w;
    if (t.x < 0) t.x += w;
    return t;
  }

  friend bool operator==(const LatLong&, const LatLong&) noexcept = default;

 private:
  static constexpr float pi = std::numbers::pi_v<float>;
  static constexpr float two_pi = 2.0f * std::numbers::pi_v<float>;
  static constexpr float inv_pi = std::numbers::inv_pi_v<float>;
  static constexpr float inv_two_pi = 0.5f * std::numbers::inv_pi_v<float>;



  std::uint32_t w_, h_;
};

static_assert(Parameterization<LatLong>);

}  // namespace lightslab
