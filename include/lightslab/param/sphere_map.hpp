// SPDX-License-Identifier: MIT
/// @file
/// lightslab::SphereMap: the sphere map (the image of a mirrored ball seen from far away along
/// -Z; OpenGL's GL_SPHERE_MAP), a rank-2 parameterization of directions: the paper's Fig. 2 and
/// section 4 code for environment maps.
///
/// Conventions:
///  - Axes: the viewer looks along -Z, so +Z points towards the viewer; +X is to the right and +Y
///    up in the image. The texture point of a direction d is given by the normalized halfway
///    vector h = normalize(d + Z) (the ball's normal that reflects the view ray into d):
///    u = 0.5 + 0.5 h.x to the right, v = 0.5 - 0.5 h.y downwards (row 0, the top, is the +Y
///    side of the ball, as in an image file of the photographed ball).
///  - Domain: the whole sphere, inside the disk of radius 0.5 around (0.5, 0.5): +Z at the
///    centre, the equator z = 0 on the circle of radius 0.5 / sqrt(2), -Z on the rim. Every
///    finite non-zero direction is `ok`; NaN, infinite or zero directions are `invalid` with
///    coordinates 0. encode normalizes its argument.
///  - Singular point: d = -Z maps to the whole rim circle. encode gives exactly -Z the rim point
///    (1, 0.5) (h = +X); directions near -Z go to the rim point along their own (x, y), computed
///    without cancellation (in double, so that the coordinates are rounded once). Near the rim
///    the map is ill-conditioned: a direction at angle a from -Z lies about a^2 / 16 inside the
///    rim in u, so float coordinates (steps of 6e-8 there) resolve it to about 2.4e-7 / a
///    radians (measured decode(encode(d)): within 3.5e-7 / a; about 1e-3 rad next to -Z, and
///    exactly -Z at -Z).
///  - Outside the disk: decode of a texture point outside the disk (the corners of the square)
///    gives the nearest valid direction, that of the nearest rim point, which is -Z. jacobian is
///    0 there.
///  - Texel centres: texels are cells, as in image files: texel k of n covers [k/n, (k+1)/n],
///    its centre at (k + 0.5) / n, so to_grid(c) = c * n - 0.5 per dimension (unlike TwoPlane,
///    whose samples sit on grid vertices).
///  - jacobian(c) = 16 sr per unit normalized texture area inside the disk: the sphere map is
///    equal-area (dw = 4 dA in h coordinates: the doubled angle gives 4 h.z, the projection of the
///    hemisphere of h onto its disk 1 / h.z), so 4 pi over the disk's area pi / 4.
///  - remap_texel clamps to the grid: the map has no seam inside the square, and its rim is
///    handled by the decode-to-nearest rule above (texels past the rim hold -Z). `wraps` is
///    false.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "../concepts/parameterization.hpp"
#include "../detail/env_map.hpp"

namespace lightslab {

class SphereMap {
 public:
  static constexpr std::size_t rank = 2;
  using query_type = glm::vec3;  ///< a direction (any length; encode normalizes it)
  using coord_type = glm::vec2;  ///< (u, v), u to the right, v downwards
  /// remap_texel clamps: there is no seam to continue across.
  static constexpr bool wraps = false;
  /// Largest width or height accepted: beyond 2^24 texels float coordinates cannot address a texel.
  static constexpr std::uint32_t max_resolution = detail::free_map_max_resolution;

  /// @throws Error when width or height is 0 or above max_resolution. A square texture gives
  ///         round texels' footprints; other ratios are allowed.
  SphereMap(std::uint32_t width, std::uint32_t height) : w_(width), h_(height) {
    detail::check_free_map_resolution("SphereMap", width, height);
  }

  std::uint32_t width() const noexcept { return w_; }
  std::uint32_t height() const noexcept { return h_; }
  Extents<2> extents() const noexcept { return {w_, h_}; }

  Encoded<2> encode(const glm::vec3& d) const noexcept {
    Encoded<2> e;
    glm::vec3 n;
    if (!detail::unit_direction(d, n)) return e;  // invalid, coordinates 0
    double hx, hy;  // the halfway vector, in double: the coordinates are rounded once
    if (n.z >= 0.0f) {
      // |d + Z| = sqrt(2 (1 + z)) for a unit d
      const double k = 1.0 / std::sqrt(2.0 + 2.0 * n.z);
      hx = n.x * k;
      hy = n.y * k;
    } else {
      // 1 + z = r^2 / (1 - z) with r = |(x, y)|, so h.xy = (x, y) / r / sqrt(1 + (r / (1 - z))^2):
      // no cancellation near -Z, and (x, y) / r keeps its azimuth however small r is
      const double x = n.x, y = n.y, r2 = x * x + y * y;
      if (!(r2 > 0.0)) {
        hx = 1.0;  // d = -Z: the rim point (1, 0.5)
        hy = 0.0;
      } else {
        const double k2 = r2 / ((1.0 - n.z) * (1.0 - n.z));
        const double s = 1.0 / std::sqrt(r2 * (1.0 + k2));
        hx = x * s;
        hy = y * s;
      }
    }
    e.coord = {detail::clamp01(static_cast<float>(0.5 + 0.5 * hx)), detail::clamp01(static_cast<float>(0.5 - 0.5 * hy))};
    e.status = QueryStatus::ok;
    return e;
  }

#if defined(LIGHTSLAB_VECTOR_EXT)
  /// encode of detail::block_lanes directions (dx, dy, dz) at once, lane for lane the same bits:
  /// the same double operations, in loops that vectorize (every product encode adds to is exact
  /// in double, so fusing cannot change a bit). (u, v) = encode(d).coord (0 where invalid);
  /// returns the lanes' statuses. The kernel of encode_grid_block and detail::encode_block.
  detail::i32xN encode_lanes(detail::f32xN dx, detail::f32xN dy, detail::f32xN dz, detail::f32xN& u,
                             detail::f32xN& v) const noexcept {
    using detail::f32xN;
    using detail::i32xN;
    constexpr std::size_t W = detail::block_lanes;
    f32xN x, y, z;
    const i32xN ok = detail::unit_direction(dx, dy, dz, x, y, z);
    // both halves are h.xy = (x, y) / sqrt(R): R = 2 + 2 z above, r^2 (1 + r^2 / (1 - z)^2) below
    alignas(64) double root[W], hx[W], hy[W];
    for (std::size_t k = 0; k < W; ++k) {
      const double xk = x[k], yk = y[k], zk = z[k], r2 = xk * xk + yk * yk, c = 1.0 - zk;
      const double below = r2 > 0.0 ? r2 * (1.0 + r2 / (c * c)) : 1.0;
      root[k] = zk >= 0.0 ? 2.0 + 2.0 * zk : below;
    }
    detail::sqrt_lanes(root, W);
    for (std::size_t k = 0; k < W; ++k) {
      const double xk = x[k], yk = y[k], inv = 1.0 / root[k];
      const bool rim = !(z[k] >= 0.0f) && !(xk * xk + yk * yk > 0.0);  // d = -Z: the rim point (1, 0.5)
      hx[k] = rim ? 1.0 : xk * inv;
      hy[k] = rim ? 0.0 : yk * inv;
    }
    f32xN cu, cv;
    for (std::size_t k = 0; k < W; ++k) {
      cu[k] = static_cast<float>(0.5 + 0.5 * hx[k]);
      cv[k] = static_cast<float>(0.5 - 0.5 * hy[k]);
    }
    const f32xN one = detail::splat(1.0f), zero{};
    u = ok ? detail::clamp0(cu, one) : zero;
    v = ok ? detail::clamp0(cv, one) : zero;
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

  /// The unit direction at c: the reflection of Z about h = (2u - 1, 1 - 2v, sqrt(1 - |h.xy|^2)).
  /// Points on or outside the rim give -Z (see the file comment); NaN coordinates read as 0.
  glm::vec3 decode(const glm::vec2& c) const noexcept {
    const float hx = 2.0f * detail::clamp01(c.x) - 1.0f;
    const float hy = 1.0f - 2.0f * detail::clamp01(c.y);
    // 1 - |h.xy|^2 in double: the products of floats are exact there, so h.z is as accurate as
    // the coordinates allow even next to the rim
    const double hz2 = 1.0 - static_cast<double>(hx) * hx - static_cast<double>(hy) * hy;
    if (!(hz2 > 0.0)) return {0.0f, 0.0f, -1.0f};
    const double hz = std::sqrt(hz2);
    return {static_cast<float>(2.0 * hz * hx), static_cast<float>(2.0 * hz * hy), static_cast<float>(2.0 * hz2 - 1.0)};
  }

  /// decode of detail::block_lanes coordinates at once, structure of arrays: (x, y, z)[i] =
  /// decode((u[i], v[i])), bit for bit: the same float and double operations, in loops that
  /// vectorize (every product and doubling there is exact, so fusing cannot change a bit).
  void decode_block(const float* uu, const float* vv, float* x, float* y, float* z) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
    alignas(64) double hz2[W], root[W];
    alignas(64) float hx[W], hy[W];
    for (std::size_t k = 0; k < W; ++k) {
      hx[k] = 2.0f * detail::clamp01(uu[k]) - 1.0f;
      hy[k] = 1.0f - 2.0f * detail::clamp01(vv[k]);
      hz2[k] = 1.0 - static_cast<double>(hx[k]) * hx[k] - static_cast<double>(hy[k]) * hy[k];
      root[k] = hz2[k] > 0.0 ? hz2[k] : 0.0;
    }
    detail::sqrt_lanes(root, W);
    for (std::size_t k = 0; k < W; ++k) {
      const bool in = hz2[k] > 0.0;
      x[k] = in ? static_cast<float>(2.0 * root[k] * hx[k]) : 0.0f;
      y[k] = in ? static_cast<float>(2.0 * root[k] * hy[k]) : 0.0f;
      z[k] = in ? static_cast<float>(2.0 * hz2[k] - 1.0) : -1.0f;
    }
  }

  glm::vec2 to_grid(const glm::vec2& c) const noexcept {
    return detail::texel_to_grid(c, w_, h_);
  }
  glm::vec2 from_grid(const glm::vec2& g) const noexcept {
    return detail::texel_from_grid(g, w_, h_);
  }

  /// Steradians per unit normalized texture area: 16 inside the disk, 0 outside.
  float jacobian(const glm::vec2& c) const noexcept {
    const float hx = 2.0f * c.x - 1.0f, hy = 1.0f - 2.0f * c.y;
    return hx * hx + hy * hy <= 1.0f ? 16.0f : 0.0f;
  }

  /// `texel` clamped to the grid (no seams: see the file comment).
  glm::ivec2 remap_texel(glm::ivec2 t) const noexcept {
    const int w = static_cast<int>(w_), h = static_cast<int>(h_);
    return {t.x < 0 ? 0 : (t.x >= w ? w - 1 : t.x), t.y < 0 ? 0 : (t.y >= h ? h - 1 : t.y)};
  }

  friend bool operator==(const SphereMap&, const SphereMap&) noexcept = default;

 private:


  std::uint32_t w_, h_;
};

static_assert(Parameterization<SphereMap>);

}  // namespace lightslab
