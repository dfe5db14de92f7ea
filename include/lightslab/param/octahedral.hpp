// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Octahedral: the octahedral map (Praun & Hoppe 2003; Cigolle et al., "A Survey of
/// Efficient Representations for Independent Unit Vectors", JCGT 2014), a rank-2
/// parameterization of the whole sphere of directions in one square.
///
/// Conventions:
///  - Axes: +Z at the centre of the image, seen from +Z: +X to the right, +Y up. A direction d is
///    projected onto the octahedron |x| + |y| + |z| = 1, p = (x, y) / (|x| + |y| + |z|); the upper
///    hemisphere (z >= 0, including z = -0) fills the diamond |p.x| + |p.y| <= 1, and the lower
///    one is folded into the four corners: p = ((1 - |p.y|) sgn p.x, (1 - |p.x|) sgn p.y), with
///    sgn(0) = +1. Then u = 0.5 + 0.5 p.x to the right and v = 0.5 - 0.5 p.y downwards (row 0,
///    the top, is the +Y side).
///  - Domain: the whole sphere, the whole square [0, 1]^2; every finite non-zero direction is
///    `ok`. NaN, infinite or zero directions are `invalid` with coordinates 0. encode normalizes
///    its argument. The equator z = 0 is the diamond (not a seam). Any width/height ratio is
///    allowed; square textures give the usual map.
///  - Seams: the four outer edges of the square (the lower hemisphere's meridians x = 0 and
///    y = 0), each of which meets itself mirrored about its midpoint: (u, 0) ~ (1 - u, 0),
///    (u, 1) ~ (1 - u, 1), (0, v) ~ (0, 1 - v), (1, v) ~ (1, 1 - v). Their midpoints are +-X and
///    +-Y. All four corners are -Z (the one singular point: the four corner quarters of its
///    neighbourhood meet there). encode of a direction on a seam gives one of its two points.
///  - decode(c): coordinates outside [0, 1]^2 are clamped (the nearest point of the square);
///    NaN coordinates read as 0.
///  - Texel centres: texels are cells, as in image files: texel k of n covers [k/n, (k+1)/n],
///    its centre at (k + 0.5) / n, so to_grid(c) = c * n - 0.5 per dimension (unlike TwoPlane,
///    whose samples sit on grid vertices).
///  - jacobian(c) = 4 / |q|^3 sr per unit normalized texture area, q the (unfolded) octahedron
///    point of c: the fold is an isometry of the plane, and a face of the octahedron at distance
///    1 / sqrt(3) with area sqrt(3) per unit of p gives dw = dA_p / |q|^3; 4 for p's [-1, 1]^2.
///  - remap_texel mirrors across the outer edges, exactly (texel centres land on texel
///    centres): (-1, y) -> (0, h - 1 - y), (w, y) -> (w - 1, h - 1 - y), (x, -1) -> (w - 1 - x, 0),
///    (x, h) -> (w - 1 - x, h - 1); a corner applies both, so the diagonal neighbour across a
///    corner is the opposite corner texel ((-1, -1) -> (w - 1, h - 1)), the neighbour through -Z.
///    `wraps` is true.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "../concepts/parameterization.hpp"
#include "../detail/env_map.hpp"

namespace lightslab {

class Octahedral {
 public:
  static constexpr std::size_t rank = 2;
  using query_type = glm::vec3;  ///< a direction (any length; encode normalizes it)
  using coord_type = glm::vec2;  ///< (u, v), u to the right, v downwards
  /// remap_texel continues the texture across its folded edges.
  static constexpr bool wraps = true;
  /// Largest width or height accepted: beyond 2^24 texels float coordinates cannot address a texel.
  static constexpr std::uint32_t max_resolution = detail::free_map_max_resolution;

  /// @throws Error when width or height is 0 or above max_resolution.
  Octahedral(std::uint32_t width, std::uint32_t height) : w_(width), h_(height) {
    detail::check_free_map_resolution("Octahedral", width, height);
  }

  std::uint32_t width() const noexcept { return w_; }
  std::uint32_t height() const noexcept { return h_; }
  Extents<2> extents() const noexcept { return {w_, h_}; }

  Encoded<2> encode(const glm::vec3& d) const noexcept {
    Encoded<2> e;
    glm::vec3 n;
    if (!detail::unit_direction(d, n)) return e;  // invalid, coordinates 0
    const float l1 = std::fabs(n.x) + std::fabs(n.y) + std::fabs(n.z);
    float px = n.x / l1, py = n.y / l1;
    if (n.z < 0.0f) {
      const float fx = (1.0f - std::fabs(py)) * sgn(px);
      py = (1.0f - std::fabs(px)) * sgn(py);
      px = fx;
    }
    e.coord = {detail::clamp01(detail::madd(0.5f, px, 0.5f)), detail::clamp01(detail::madd(-0.5f, py, 0.5f))};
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
    f32xN nx, ny, nz;
    const detail::i32xN ok = detail::unit_direction(dx, dy, dz, nx, ny, nz);
    const f32xN l1 = detail::abs_of(nx) + detail::abs_of(ny) + detail::abs_of(nz);
    const f32xN one = detail::splat(1.0f), zero{};
    const f32xN px = nx / (ok ? l1 : one), py = ny / (ok ? l1 : one);
    // the lower hemisphere folded into the corners, as encode
    const f32xN fx = (one - detail::abs_of(py)) * (px >= 0.0f ? one : -one);
    const f32xN fy = (one - detail::abs_of(px)) * (py >= 0.0f ? one : -one);
    const auto lower = nz < 0.0f;
    const f32xN x = lower ? fx : px, y = lower ? fy : py;
    const f32xN cu = detail::clamp0(detail::madd(detail::splat(0.5f), x, detail::splat(0.5f)), one);
    const f32xN cv = detail::clamp0(detail::madd(detail::splat(-0.5f), y, detail::splat(0.5f)), one);
    u = ok ? cu : zero;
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

  glm::vec3 decode(const glm::vec2& c) const noexcept {
    const glm::vec3 q = octahedron_point(c);
    return q / std::sqrt(detail::madd(q.z, q.z, detail::madd(q.y, q.y, q.x * q.x)));  // madd: as decode_block
  }

  /// decode of detail::block_lanes coordinates at once, structure of arrays: (x, y, z)[i] =
  /// decode((u[i], v[i])), bit for bit (the same operations, lane by lane).
  void decode_block(const float* u, const float* v, float* x, float* y, float* z) const noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
    using detail::f32xN;
    const f32xN one = detail::splat(1.0f), two = detail::splat(2.0f);
    f32xN px = two * detail::clamp0(detail::load(u), one) - one, py = one - two * detail::clamp0(detail::load(v), one);
    const f32xN pz = one - detail::abs_of(px) - detail::abs_of(py);
    const f32xN fx = (one - detail::abs_of(py)) * (px >= 0.0f ? one : -one);
    const f32xN fy = (one - detail::abs_of(px)) * (py >= 0.0f ? one : -one);
    const auto lower = pz < 0.0f;
    px = lower ? fx : px;
    py = lower ? fy : py;
    const f32xN l = detail::sqrt_of(detail::madd(pz, pz, detail::madd(py, py, px * px)));
    detail::store(x, px / l);
    detail::store(y, py / l);
    detail::store(z, pz / l);
#else
    detail::decode_lanes(*this, u, v, x, y, z);
#endif
  }

  glm::vec2 to_grid(const glm::vec2& c) const noexcept {
    return detail::texel_to_grid(c, w_, h_);
  }
  glm::vec2 from_grid(const glm::vec2& g) const noexcept {
    return detail::texel_from_grid(g, w_, h_);
  }

  /// Steradians per unit normalized texture area: 4 / |q|^3.
  float jacobian(const glm::vec2& c) const noexcept {
    const glm::vec3 q = octahedron_point(c);
    const float r2 = q.x * q.x + q.y * q.y + q.z * q.z;
    return 4.0f / (r2 * std::sqrt(r2));
  }

  /// The in-grid texel that neighbours `texel` across the folded edges (see the file comment).
  /// @pre texel at most one texel outside the grid in x and y (further out, the result is
  /// clamped into the grid). In-grid texels come back unchanged.
  glm::ivec2 remap_texel(glm::ivec2 t) const noexcept {
    const int w = static_cast<int>(w_), h = static_cast<int>(h_);
    if (t.x < 0) {
      t.x = -1 - t.x;
      t.y = h - 1 - t.y;
    } else if (t.x >= w) {
      t.x = 2 * w - 1 - t.x;
      t.y = h - 1 - t.y;
    }
    if (t.y < 0) {
      t.y = -1 - t.y;
      t.x = w - 1 - t.x;
    } else if (t.y >= h) {
      t.y = 2 * h - 1 - t.y;
      t.x = w - 1 - t.x;
    }
    return {t.x < 0 ? 0 : (t.x >= w ? w - 1 : t.x), t.y < 0 ? 0 : (t.y >= h ? h - 1 : t.y)};
  }

  friend bool operator==(const Octahedral&, const Octahedral&) noexcept = default;

 private:
  /// The point of the octahedron |x| + |y| + |z| = 1 at c, with the corners unfolded.
  static glm::vec3 octahedron_point(const glm::vec2& c) noexcept {
    float px = 2.0f * detail::clamp01(c.x) - 1.0f, py = 1.0f - 2.0f * detail::clamp01(c.y);
    const float pz = 1.0f - std::fabs(px) - std::fabs(py);
    if (pz < 0.0f) {
      const float fx = (1.0f - std::fabs(py)) * sgn(px);
      py = (1.0f - std::fabs(px)) * sgn(py);
      px = fx;
    }
    return {px, py, pz};
  }

  static float sgn(float x) noexcept { return x >= 0.0f ? 1.0f : -1.0f; }



  std::uint32_t w_, h_;
};

static_assert(Parameterization<Octahedral>);

}  // namespace lightslab
