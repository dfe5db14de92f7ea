// SPDX-License-Identifier: MIT
/// @file
/// lightslab::DualParaboloid: two parabolic maps side by side in one texture (Heidrich & Seidel
/// 1998; the paper's section 4 "a dual-paraboloid pair covers the sphere"), a rank-2
/// parameterization of the whole sphere of directions.
///
/// Conventions:
///  - Layout: width = 2 * height. The left half u in [0, 0.5] holds the front hemisphere
///    (z >= 0, +Z at its centre (0.25, 0.5)), the right half u in [0.5, 1] the back hemisphere
///    (z < 0, -Z at its centre (0.75, 0.5)). Each half is a square of height x height texels
///    holding a disk.
///  - Axes: each disk shows its hemisphere as seen from outside along its axis, +Y up in both:
///    front p = (x, y) / (1 + z), seen from +Z (+X to the right); back p = (-x, y) / (1 - z),
///    seen from -Z (+X to the left). Then u = 0.25 + 0.25 p.x (front) or 0.75 + 0.25 p.x (back),
///    v = 0.5 - 0.5 p.y downwards (row 0, the top, is +Y).
///  - Seam: the equator z = 0 is the rim of both disks. The mirror above makes the two rims
///    agree: the equator direction (x, y, 0) sits at (u, v) on the front rim and at (1 - u, v) on
///    the back rim (mirror images across u = 0.5), and the disks touch at (0.5, 0.5), which is +X
///    in both. encode puts the equator (z = 0 or -0) on the front rim. No singular points.
///  - Domain: the whole sphere; every finite non-zero direction is `ok` (z >= 0 front, z < 0
///    back), its coordinates inside its own half (the front's u stays below 0.5). NaN, infinite
///    or zero directions are `invalid` with coordinates 0. encode normalizes its argument.
///  - Outside the disks: decode picks the half by u (u < 0.5 front), and a point outside that
///    half's disk gives the nearest valid direction, that of the nearest rim point (on the
///    equator). jacobian is 0 there.
///  - Texel centres: texels are cells, as in image files: texel k of n covers [k/n, (k+1)/n],
///    its centre at (k + 0.5) / n, so to_grid(c) = c * n - 0.5 per dimension (unlike TwoPlane,
///    whose samples sit on grid vertices).
///  - jacobian(c) = 32 / (1 + |p|^2)^2 sr per unit normalized texture area inside either disk
///    (the stereographic 4 / (1 + |p|^2)^2 times 8 for p's [-1, 1]^2 on a half texture); 2 pi
///    per disk, 4 pi in all.
///  - remap_texel clamps to the grid: the rims are handled by the decode-to-nearest rule above
///    (texels past a rim hold equator directions), so a bilinear footprint on a rim blends
///    directions close to the rim. `wraps` is false.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "../concepts/parameterization.hpp"
#include "../core/error.hpp"
#include "../detail/env_map.hpp"

namespace lightslab {

class DualParaboloid {
 public:
  static constexpr std::size_t rank = 2;
  using query_type = glm::vec3;  ///< a direction (any length; encode normalizes it)
  using coord_type = glm::vec2;  ///< (u, v), u to the right, v downwards
  /// remap_texel clamps: the rims are handled by decode-to-nearest.
  static constexpr bool wraps = false;
  /// Largest height accepted (the width is twice it): beyond 2^24 texels float coordinates
  /// cannot address a texel.
  static constexpr std::uint32_t max_resolution = 1u << 23;

  /// @throws Error when height is 0 or above max_resolution, or width != 2 * height.
  DualParaboloid(std::uint32_t width, std::uint32_t height) : w_(width), h_(height) {
    if (height < 1 || height > max_resolution)
      throw Error("lightslab::DualParaboloid: height must be between 1 and 2^23 texels, got " +
                  std::to_string(width) + " x " + std::to_string(height));
    if (width != 2 * height)
      throw Error("lightslab::DualParaboloid: width must be 2 * height (two square halves, one disk each), got " +
                  std::to_string(width) + " x " + std::to_string(height));
  }

  std::uint32_t width() const noexcept { return w_; }
  std::uint32_t height() const noexcept { return h_; }
  Extents<2> extents() const noexcept { return {w_, h_}; }

  Encoded<2> encode(const glm::vec3& d) const noexcept {
    Encoded<2> e;
    glm::vec3 n;
    if (!detail::unit_direction(d, n)) return e;  // invalid, coordinates 0
    if (n.z >= 0.0f) {
      const glm::vec2 p = glm::vec2(n.x, n.y) / (1.0f + n.z);
      const float u = clamp(detail::madd(0.25f, p.x, 0.25f), 0.0f, front_max_u);
      e.coord = {u, clamp(detail::madd(-0.5f, p.y, 0.5f), 0.0f, 1.0f)};
    } else {
      const glm::vec2 p = glm::vec2(-n.x, n.y) / (1.0f - n.z);
      e.coord = {clamp(detail::madd(0.25f, p.x, 0.75f), 0.5f, 1.0f), clamp(detail::madd(-0.5f, p.y, 0.5f), 0.0f, 1.0f)};
    }
    e.status = QueryStatus::ok;
    return e;
  }

#if defined(LIGHTSLAB_VECTOR_EXT)
  /// encode of detail::block_lanes directions (dx, dy, dz) at once, lane for lane the same bits
  /// (the same operations): (u, v) = encode(d).coord (0 where invalid); returns the lanes'
  /// statuses. The kernel of encode_grid_block and detail::encode_block.
  detail::i32xN encode_lanes(detail::f32xN dx, detail::f32xN dy, detail::f32xN dz, detail::f32xN& u,
                             detail::f32xN& v) const noexcept {
    using detail::f32xN;
    using detail::i32xN;
    f32xN x, y, z;
    const i32xN ok = detail::unit_direction(dx, dy, dz, x, y, z);
    const f32xN one = detail::splat(1.0f), zero{};
    const i32xN front = z >= 0.0f;
    const f32xN den = front ? one + z : one - z;
    const f32xN px = (front ? x : -x) / den, py = y / den;
    // clamp(c, lo, hi) = c > lo ? (c < hi ? c : hi) : lo, lane-wise
    const auto clamp = [](f32xN c, f32xN lo, f32xN hi) { return c > lo ? (c < hi ? c : hi) : lo; };
    const f32xN uf = clamp(detail::madd(detail::splat(0.25f), px, detail::splat(0.25f)), zero, detail::splat(front_max_u));
    const f32xN ub = clamp(detail::madd(detail::splat(0.25f), px, detail::splat(0.75f)), detail::splat(0.5f), one);
    const f32xN cv = clamp(detail::madd(detail::splat(-0.5f), py, detail::splat(0.5f)), zero, one);
    u = ok ? (front ? uf : ub) : zero;
    v = ok ? cv : zero;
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

  /// The unit direction at c (see the file comment); a point outside its half's disk is first
  /// moved to the nearest rim point. NaN coordinates read as 0.
  glm::vec3 decode(const glm::vec2& c) const noexcept {
    const float u = clamp(c.x, 0.0f, 1.0f);
    const bool front = u < 0.5f;
    glm::vec2 p{4.0f * (u - (front ? 0.25f : 0.75f)), 1.0f - 2.0f * clamp(c.y, 0.0f, 1.0f)};
    float s = detail::madd(p.y, p.y, p.x * p.x);  // madd: as decode_block
    if (s > 1.0f) {
      p /= std::sqrt(s);
      s = 1.0f;
    }
    const float k = 1.0f / (1.0f + s);
    if (front) return {2.0f * p.x * k, 2.0f * p.y * k, (1.0f - s) * k};
    return {-2.0f * p.x * k, 2.0f * p.y * k, (s - 1.0f) * k};
  }

  /// decode of detail::block_lanes coordinates at once, structure of arrays: (x, y, z)[i] =
  /// decode((u[i], v[i])), bit for bit (the same operations, lane by lane).
  void decode_block(const float* uu, const float* vv, float* x, float* y, float* z) const noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
    using detail::f32xN;
    const f32xN one = detail::splat(1.0f), two = detail::splat(2.0f), zero{};
    const auto clamp = [](f32xN a, f32xN lo, f32xN hi) { return a > lo ? (a < hi ? a : hi) : lo; };
    const f32xN u = clamp(detail::load(uu), zero, one);
    const auto front = u < 0.5f;
    f32xN px = 4.0f * (u - (front ? detail::splat(0.25f) : detail::splat(0.75f)));
    f32xN py = one - two * clamp(detail::load(vv), zero, one);
    f32xN s, k;
    detail::paraboloid_disk(px, py, s, k);
    detail::store(x, ((front ? two : -two) * px) * k);
    detail::store(y, (two * py) * k);
    detail::store(z, (front ? one - s : s - one) * k);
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

  /// Steradians per unit normalized texture area: 32 / (1 + |p|^2)^2 inside either disk, 0
  /// outside.
  float jacobian(const glm::vec2& c) const noexcept {
    const float px = 4.0f * (c.x - (c.x < 0.5f ? 0.25f : 0.75f)), py = 1.0f - 2.0f * c.y;
    const float s = px * px + py * py;
    if (!(s <= 1.0f)) return 0.0f;
    const float k = 1.0f + s;
    return 32.0f / (k * k);
  }

  /// `texel` clamped to the grid (see the file comment).
  glm::ivec2 remap_texel(glm::ivec2 t) const noexcept {
    const int w = static_cast<int>(w_), h = static_cast<int>(h_);
    return {t.x < 0 ? 0 : (t.x >= w ? w - 1 : t.x), t.y < 0 ? 0 : (t.y >= h ? h - 1 : t.y)};
  }

  friend bool operator==(const DualParaboloid&, const DualParaboloid&) noexcept = default;

 private:
  /// The largest float below 0.5: the front's u stays in the front half.
  static constexpr float front_max_u = 0.5f - 0x1p-25f;

  /// Clamps to [lo, hi]; NaN becomes lo.
  static float clamp(float x, float lo, float hi) noexcept { return x > lo ? (x < hi ? x : hi) : lo; }


  std::uint32_t w_, h_;
};

static_assert(Parameterization<DualParaboloid>);

}  // namespace lightslab
