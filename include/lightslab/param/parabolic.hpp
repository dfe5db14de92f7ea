// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Parabolic: the parabolic map of one hemisphere (Heidrich & Seidel 1998; the map
/// the paper uses, its section 4), a rank-2 parameterization of directions.
///
/// Conventions:
///  - Axes: the hemisphere z >= 0, +Z at the centre of the image, seen from +Z (as the
///    paraboloid's reflection is seen by a viewer on +Z): +X to the right, +Y up. The texture
///    point of d is p = (x, y) / (1 + z) (the un-normalized halfway vector d + Z divided by its z,
///    i.e. the stereographic projection from -Z), mapped from [-1, 1] to [0, 1]:
///    u = 0.5 + 0.5 p.x to the right, v = 0.5 - 0.5 p.y downwards (row 0, the top, is +Y).
///  - Domain: the disk of radius 0.5 around (0.5, 0.5); its rim is the equator z = 0.
///    Directions with z >= 0 (including z = -0) are `ok`. The other hemisphere (z < 0, however
///    slightly) is `outside`, with finite clamped coordinates: the rim point of the equator
///    direction with the same azimuth, (x, y) / |(x, y)| (the nearest direction of the domain);
///    d = -Z, which has no azimuth, gives the rim point (1, 0.5). NaN, infinite or zero
///    directions are `invalid` with coordinates 0. encode normalizes its argument.
///  - Outside the disk: decode of a texture point outside the disk (the corners of the square)
///    gives the nearest valid direction, that of the nearest rim point (on the equator).
///    jacobian is 0 there. No seams and no singular points inside the disk.
///  - Texel centres: texels are cells, as in image files: texel k of n covers [k/n, (k+1)/n],
///    its centre at (k + 0.5) / n, so to_grid(c) = c * n - 0.5 per dimension (unlike TwoPlane,
///    whose samples sit on grid vertices).
///  - jacobian(c) = 16 / (1 + |p|^2)^2 sr per unit normalized texture area inside the disk (the
///    stereographic area element 4 / (1 + |p|^2)^2, times 4 for p's [-1, 1]^2); it integrates to
///    2 pi over the disk.
///  - remap_texel clamps to the grid: the rim is handled by the decode-to-nearest rule above
///    (texels past the rim hold equator directions). `wraps` is false.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "../concepts/parameterization.hpp"
#include "../detail/env_map.hpp"

namespace lightslab {

class Parabolic {
 public:
  static constexpr std::size_t rank = 2;
  using query_type = glm::vec3;  ///< a direction (any length; encode normalizes it)
  using coord_type = glm::vec2;  ///< (u, v), u to the right, v downwards
  /// remap_texel clamps: there is no seam to continue across.
  static constexpr bool wraps = false;
  /// Largest width or height accepted: beyond 2^24 texels float coordinates cannot address a texel.
  static constexpr std::uint32_t max_resolution = detail::free_map_max_resolution;

  /// @throws Error when width or height is 0 or above max_resolution.
  Parabolic(std::uint32_t width, std::uint32_t height) : w_(width), h_(height) {
    detail::check_free_map_resolution("Parabolic", width, height);
  }

  std::uint32_t width() const noexcept { return w_; }
  std::uint32_t height() const noexcept { return h_; }
  Extents<2> extents() const noexcept { return {w_, h_}; }

  Encoded<2> encode(const glm::vec3& d) const noexcept {
    Encoded<2> e;
    glm::vec3 n;
    if (!detail::unit_direction(d, n)) return e;  // invalid, coordinates 0
    glm::vec2 p;
    if (n.z >= 0.0f) {
      p = glm::vec2(n.x, n.y) / (1.0f + n.z);
      e.status = QueryStatus::ok;
    } else {
      p = rim(n.x, n.y);
      e.status = QueryStatus::outside;
    }
    e.coord = {detail::clamp01(detail::madd(0.5f, p.x, 0.5f)), detail::clamp01(detail::madd(-0.5f, p.y, 0.5f))};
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
    const i32xN upper = z >= 0.0f;
    // the upper hemisphere's paraboloid point; below, rim(x, y): the unit (x, y) (1, 0 for none)
    const f32xN pu = one + z;
    const f32xN m = detail::abs_of(x) > detail::abs_of(y) ? detail::abs_of(x) : detail::abs_of(y);
    const i32xN round = m > 0.0f;
    const f32xN mm = round ? m : one;
    const f32xN a = round ? x / mm : one, b = round ? y / mm : zero;
    const f32xN l = detail::sqrt_of(detail::madd(b, b, a * a));
    const f32xN px = upper ? x / pu : a / l, py = upper ? y / pu : b / l;
    const f32xN cu = detail::clamp0(detail::madd(detail::splat(0.5f), px, detail::splat(0.5f)), one);
    const f32xN cv = detail::clamp0(detail::madd(detail::splat(-0.5f), py, detail::splat(0.5f)), one);
    u = ok ? cu : zero;
    v = ok ? cv : zero;
    return detail::status_where(ok, upper ? detail::status_lanes(QueryStatus::ok) : detail::status_lanes(QueryStatus::outside));
  }
#endif

  /// encode and to_grid of detail::block_lanes directions at once (the batch lookup's setup), in
  /// structure-of-arrays form: g[k][i] = to_grid(encode(q[i]).coord)[k], status[i] =
  /// encode(q[i]).status, bit for bit.
  /// @pre q points at detail::block_lanes directions
  void encode_grid_block(const glm::vec3* q, float (&g)[2][detail::block_lanes], QueryStatus* status) const noexcept {
    detail::encode_grid_block(*this, q, g, status);
  }

  /// The unit direction (2p, 1 - |p|^2) / (1 + |p|^2) at c, p = (2u - 1, 1 - 2v); a point outside
  /// the disk is first moved to the nearest rim point. NaN coordinates read as 0.
  glm::vec3 decode(const glm::vec2& c) const noexcept {
    glm::vec2 p{2.0f * detail::clamp01(c.x) - 1.0f, 1.0f - 2.0f * detail::clamp01(c.y)};
    float s = detail::madd(p.y, p.y, p.x * p.x);  // madd: as decode_block
    if (s > 1.0f) {
      p /= std::sqrt(s);
      s = 1.0f;
    }
    const float k = 1.0f / (1.0f + s);
    return {2.0f * p.x * k, 2.0f * p.y * k, (1.0f - s) * k};
  }

  /// decode of detail::block_lanes coordinates at once, structure of arrays: (x, y, z)[i] =
  /// decode((u[i], v[i])), bit for bit (the same operations, lane by lane).
  void decode_block(const float* uu, const float* vv, float* x, float* y, float* z) const noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
    using detail::f32xN;
    const f32xN one = detail::splat(1.0f), two = detail::splat(2.0f);
    f32xN px = two * detail::clamp0(detail::load(uu), one) - one;
    f32xN py = one - two * detail::clamp0(detail::load(vv), one);
    f32xN s, k;
    detail::paraboloid_disk(px, py, s, k);
    detail::store(x, (two * px) * k);
    detail::store(y, (two * py) * k);
    detail::store(z, (one - s) * k);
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

  /// Steradians per unit normalized texture area: 16 / (1 + |p|^2)^2 inside the disk, 0 outside.
  float jacobian(const glm::vec2& c) const noexcept {
    const float px = 2.0f * c.x - 1.0f, py = 1.0f - 2.0f * c.y;
    const float s = px * px + py * py;
    if (!(s <= 1.0f)) return 0.0f;
    const float k = 1.0f + s;
    return 16.0f / (k * k);
  }

  /// `texel` clamped to the grid (no seams: see the file comment).
  glm::ivec2 remap_texel(glm::ivec2 t) const noexcept {
    const int w = static_cast<int>(w_), h = static_cast<int>(h_);
    return {t.x < 0 ? 0 : (t.x >= w ? w - 1 : t.x), t.y < 0 ? 0 : (t.y >= h ? h - 1 : t.y)};
  }

  friend bool operator==(const Parabolic&, const Parabolic&) noexcept = default;

 private:
  /// The rim point (x, y) / |(x, y)|, scaled first so that tiny (x, y) keep their azimuth;
  /// (1, 0) when x = y = 0.
  static glm::vec2 rim(float x, float y) noexcept {
    const float m = std::fmax(std::fabs(x), std::fabs(y));
    if (!(m > 0.0f)) return {1.0f, 0.0f};
    const float a = x / m, b = y / m;
    const float l = std::sqrt(detail::madd(b, b, a * a));  // madd: as encode_grid_block's lanes
    return {a / l, b / l};
  }



  std::uint32_t w_, h_;
};

static_assert(Parameterization<Parabolic>);

}  // namespace lightslab
