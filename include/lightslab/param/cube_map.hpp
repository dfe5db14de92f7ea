// SPDX-License-Identifier: MIT
/// @file
/// lightslab::CubeMap: a cube map of six square faces in one horizontal strip, a rank-2
/// parameterization of directions, each face oriented as OpenGL's cube maps.
///
/// Conventions:
///  - Layout: width = 6 * height; face f (order +X, -X, +Y, -Y, +Z, -Z, i.e. f = 0..5) is the
///    square of texels x in [f n, (f + 1) n), n = height, i.e. u in [f / 6, (f + 1) / 6].
///  - Faces (OpenGL 4.6, table 8.19): a direction d goes to the face of its major axis ma, with
///    face coordinates s = (sc / |ma| + 1) / 2, t = (tc / |ma| + 1) / 2, then u = (f + s) / 6 to
///    the right and v = t downwards (t = 0 is row 0, the top of the face, as in OpenGL's face
///    images):
///        face   ma    sc    tc
///         +X    +x    -z    -y
///         -X    -x    +z    -y
///         +Y    +y    +x    +z
///         -Y    -y    +x    -z
///         +Z    +z    +x    -y
///         -Z    -z    -x    -y
///    Ties between axes (edges and corners of the cube) go to X before Y before Z; a face's
///    u stays inside its own interval (encode steps it inward by an ulp where rounding would put
///    it on the next face's first u).
///  - Domain: the whole sphere; every finite non-zero direction is `ok`. NaN, infinite or zero
///    directions are `invalid` with coordinates 0. encode normalizes its argument.
///  - Seams: along the 12 cube edges (each face edge meets another face's edge) and at the 8
///    corners (three faces meet). None of the five face boundaries inside the strip joins
///    neighbours on the sphere (+X's right edge meets -Z, not -X), so a filter must treat each
///    face as its own grid: see remap_face_texel. No singular points.
///  - decode(c): u picks the face (floor(6 u), the last face for u = 1); coordinates outside
///    [0, 1]^2 are clamped (the nearest point of the strip); NaN coordinates read as 0.
///  - Texel centres: texels are cells, as in image files: texel k of n covers [k/n, (k+1)/n],
///    its centre at (k + 0.5) / n, so to_grid(c) = c * n - 0.5 per dimension over the whole strip
///    (6n texels in u; unlike TwoPlane, whose samples sit on grid vertices).
///  - jacobian(c) = 24 / (1 + sc^2 + tc^2)^(3/2) sr per unit normalized texture area (the face
///    plane at distance 1 seen from the centre, dw = dA cos / r^2, times 4 * 6 for the face's
///    [-1, 1]^2 in a sixth of u).
///  - remap_texel / remap_face_texel: a texel one step off a face goes onto the adjacent face
///    (`wraps` is true). Face-local texel (i, j) of face f, i along s, j along t, with i or j
///    equal to -1 or n, maps to the face across that edge (derived from the table above in
///    `edge_table`, checked against the geometry in the tests):
///        face  i = -1          i = n           j = -1          j = n
///         +X   +Z (n-1, j)     -Z (0, j)       +Y (n-1, n-1-i) -Y (n-1, i)
///         -X   -Z (n-1, j)     +Z (0, j)       +Y (0, i)       -Y (0, n-1-i)
///         +Y   -X (j, 0)       +X (n-1-j, 0)   -Z (n-1-i, 0)   +Z (i, 0)
///         -Y   -X (n-1-j, n-1) +X (j, n-1)     +Z (i, n-1)     -Z (n-1-i, n-1)
///         +Z   -X (n-1, j)     +X (0, j)       +Y (i, n-1)     -Y (i, 0)
///         -Z   +X (n-1, j)     -X (0, j)       +Y (n-1-i, 0)   -Y (n-1-i, n-1)
///    At a corner (both i and j off the face) the row is clamped first, so the result is the
///    corner texel of the face across the i edge (left/right): one of the three texels touching
///    the cube corner.
#pragma once

#include <array>
#include <algorithm>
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

namespace detail::cube {

using Axis = std::array<int, 3>;
/// A face: the point of face coordinates (sc, tc) is a + sc s + tc t.
struct Frame {
  Axis a, s, t;
};
inline constexpr std::array<Frame, 6> frames{{
    {{1, 0, 0}, {0, 0, -1}, {0, -1, 0}},   // +X: sc = -z, tc = -y
    {{-1, 0, 0}, {0, 0, 1}, {0, -1, 0}},   // -X: sc = +z, tc = -y
    {{0, 1, 0}, {1, 0, 0}, {0, 0, 1}},     // +Y: sc = +x, tc = +z
    {{0, -1, 0}, {1, 0, 0}, {0, 0, -1}},   // -Y: sc = +x, tc = -z
    {{0, 0, 1}, {1, 0, 0}, {0, -1, 0}},    // +Z: sc = +x, tc = -y
    {{0, 0, -1}, {-1, 0, 0}, {0, -1, 0}},  // -Z: sc = -x, tc = -y
}};

/// Where a face edge continues: the neighbour face, which of its coordinates is pinned to its
/// border (i when fixed_i, else j) and to which end, and whether the index along the edge runs
/// the other way there.
struct Edge {
  int face = 0;
  bool fixed_i = false;
  bool at_end = false;
  bool reversed = false;
};

constexpr int idot(const Axis& a, const Axis& b) noexcept { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/// Edge e of face f (0: i = -1, 1: i = n, 2: j = -1, 3: j = n). The edge point
/// P = a + sigma dir + x along (x in [-1, 1] along the edge) has major axis sigma dir, so it lies
/// on the face g with that axis, at sc' = dot(P, s_g), tc' = dot(P, t_g): one of s_g, t_g is
/// +-a (that coordinate is +-1, the border) and the other +-along.
constexpr Edge make_edge(int f, int e) noexcept {
  const Frame& fr = frames[static_cast<std::size_t>(f)];
  const Axis& dir = e < 2 ? fr.s : fr.t;
  const Axis& along = e < 2 ? fr.t : fr.s;
  const int sigma = e % 2 == 0 ? -1 : 1;
  const Axis target{sigma * dir[0], sigma * dir[1], sigma * dir[2]};
  Edge r;
  for (int g = 0; g < 6; ++g)
    if (frames[static_cast<std::size_t>(g)].a == target) r.face = g;
  const Frame& fg = frames[static_cast<std::size_t>(r.face)];
  r.fixed_i = idot(fr.a, fg.s) != 0;
  r.at_end = (r.fixed_i ? idot(fr.a, fg.s) : idot(fr.a, fg.t)) > 0;
  r.reversed = (r.fixed_i ? idot(along, fg.t) : idot(along, fg.s)) < 0;
  return r;
}
constexpr std::array<std::array<Edge, 4>, 6> make_edge_table() noexcept {
  std::array<std::array<Edge, 4>, 6> t{};
  for (int f = 0; f < 6; ++f)
    for (int e = 0; e < 4; ++e) t[static_cast<std::size_t>(f)][static_cast<std::size_t>(e)] = make_edge(f, e);
  return t;
}
/// edge_table[f][e]: where edge e of face f continues (see make_edge).
inline constexpr std::array<std::array<Edge, 4>, 6> edge_table = make_edge_table();

}  // namespace detail::cube

class CubeMap {
 public:
  static constexpr std::size_t rank = 2;
  using query_type = glm::vec3;  ///< a direction (any length; encode normalizes it)
  using coord_type = glm::vec2;  ///< (u, v), u to the right along the strip, v downwards
  /// remap_texel continues the texture across the cube's edges.
  static constexpr bool wraps = true;
  /// Largest face size accepted (the width is six times it): beyond 2^24 texels float
  /// coordinates cannot address a texel.
  static constexpr std::uint32_t max_resolution = (1u << 24) / 6u;

  /// @throws Error when height is 0 or above max_resolution, or width != 6 * height.
  CubeMap(std::uint32_t width, std::uint32_t height) : w_(width), n_(height) {
    if (height < 1 || height > max_resolution)
      throw Error("lightslab::CubeMap: height (the face size) must be between 1 and " + std::to_string(max_resolution) +
                  " texels, got " + std::to_string(width) + " x " + std::to_string(height));
    if (width != 6 * height)
      throw Error("lightslab::CubeMap: width must be 6 * height (six square faces in a row), got " +
                  std::to_string(width) + " x " + std::to_string(height));
  }

  std::uint32_t width() const noexcept { return w_; }
  std::uint32_t height() const noexcept { return n_; }
  std::uint32_t face_size() const noexcept { return n_; }
  Extents<2> extents() const noexcept { return {w_, n_}; }

  Encoded<2> encode(const glm::vec3& d) const noexcept {
    Encoded<2> e;
    glm::vec3 q;
    if (!detail::unit_direction(d, q)) return e;  // invalid, coordinates 0
    const float ax = std::fabs(q.x), ay = std::fabs(q.y), az = std::fabs(q.z);
    int f;
    float ma;
    if (ax >= ay && ax >= az) {
      f = q.x >= 0.0f ? 0 : 1;
      ma = ax;
    } else if (ay >= az) {
      f = q.y >= 0.0f ? 2 : 3;
      ma = ay;
    } else {
      f = q.z >= 0.0f ? 4 : 5;
      ma = az;
    }
    const float sc = dot(q, frames[static_cast<std::size_t>(f)].s) / ma,
                tc = dot(q, frames[static_cast<std::size_t>(f)].t) / ma;
    const float s = detail::clamp01(detail::madd(0.5f, sc, 0.5f)), t = detail::clamp01(detail::madd(0.5f, tc, 0.5f));
    float u = (static_cast<float>(f) + s) / 6.0f;
    // keep u on its own face, as decode reads it
    while (face_of(u) > f) u = std::nextafter(u, 0.0f);
    while (face_of(u) < f) u = std::nextafter(u, 1.0f);
    e.coord = {u, t};
    e.status = QueryStatus::ok;
    return e;
  }

#if defined(LIGHTSLAB_VECTOR_EXT)
  /// encode of detail::block_lanes directions (dx, dy, dz) at once, lane for lane the same bits
  /// (the same operations; the rare lane whose u must be stepped back onto its face goes
  /// through encode itself): (u, v) = encode(d).coord (0 where invalid); returns the lanes'
  /// statuses. The kernel of encode_grid_block and detail::encode_block.
  detail::i32xN encode_lanes(detail::f32xN dx, detail::f32xN dy, detail::f32xN dz, detail::f32xN& u,
                             detail::f32xN& v) const noexcept {
    using detail::f32xN;
    using detail::i32xN;
    f32xN x, y, z;
    const i32xN ok = detail::unit_direction(dx, dy, dz, x, y, z);
    const f32xN ax = detail::abs_of(x), ay = detail::abs_of(y), az = detail::abs_of(z);
    // the major axis as encode picks it (ties to X, then Y), and the table's (sc, tc) on its face
    const i32xN on_x = (ax >= ay) & (ax >= az), on_y = ~on_x & (ay >= az);
    const f32xN ma = on_x ? ax : (on_y ? ay : az);
    const i32xN face = on_x ? (x >= 0.0f ? i32xN{} : i32xN{} + 1)
                            : (on_y ? (y >= 0.0f ? i32xN{} + 2 : i32xN{} + 3) : (z >= 0.0f ? i32xN{} + 4 : i32xN{} + 5));
    // dot(q, s) and dot(q, t) of the face's axes (+-1 in one component, 0 elsewhere) are exact:
    // the component itself, negated where the axis is
    const f32xN sc_num = on_x ? (x >= 0.0f ? -z : z) : (on_y ? x : (z >= 0.0f ? x : -x));
    const f32xN tc_num = on_x ? -y : (on_y ? (y >= 0.0f ? z : -z) : -y);
    const f32xN one = detail::splat(1.0f), half = detail::splat(0.5f), zero{};
    const f32xN mm = ok ? ma : one;
    const f32xN s = detail::clamp0(detail::madd(half, sc_num / mm, half), one);
    const f32xN t = detail::clamp0(detail::madd(half, tc_num / mm, half), one);
    const f32xN cu = (detail::to_float(face) + s) / 6.0f;
    // face_of(u) (u >= 0 here, so truncation is floor)
    const i32xN fu = detail::min(detail::to_int(detail::clamp0(cu, one) * 6.0f), i32xN{} + 5);
    u = ok ? cu : zero;
    v = ok ? t : zero;
    if (const unsigned off = detail::mask_bits(ok & (fu != face))) {
      for (std::size_t k = 0; k < detail::block_lanes; ++k) {
        if (!(off >> k & 1u)) continue;
        const glm::vec2 ck = encode(glm::vec3(dx[k], dy[k], dz[k])).coord;
        u[k] = ck.x;
        v[k] = ck.y;
      }
    }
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

  /// The unit direction at c: the point (sc, tc) of face floor(6 u) (see the file comment).
  glm::vec3 decode(const glm::vec2& c) const noexcept {
    const float u = detail::clamp01(c.x);
    const int f = face_of(u);
    const float s = detail::clamp01(detail::madd(u, 6.0f, -static_cast<float>(f)));
    const float sc = 2.0f * s - 1.0f, tc = 2.0f * detail::clamp01(c.y) - 1.0f;
    // a + sc s + tc t of the face's frame (the table above), written out per face: each
    // component is one of +-1, +-sc, +-tc
    glm::vec3 p;
    switch (f) {
      case 0: p = {1.0f, -tc, -sc}; break;
      case 1: p = {-1.0f, -tc, sc}; break;
      case 2: p = {sc, 1.0f, tc}; break;
      case 3: p = {sc, -1.0f, -tc}; break;
      case 4: p = {sc, -tc, 1.0f}; break;
      default: p = {-sc, -tc, -1.0f}; break;
    }
    return p / std::sqrt(detail::madd(tc, tc, detail::madd(sc, sc, 1.0f)));  // madd: as decode_block
  }

  /// decode of detail::block_lanes coordinates at once, structure of arrays: (x, y, z)[i] =
  /// decode((u[i], v[i])), bit for bit (the same operations, lane by lane).
  void decode_block(const float* uu, const float* vv, float* x, float* y, float* z) const noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
    using detail::f32xN;
    using detail::i32xN;
    const f32xN one = detail::splat(1.0f), two = detail::splat(2.0f);
    const f32xN u = detail::clamp0(detail::load(uu), one);
    const i32xN f = detail::min(detail::to_int(u * 6.0f), i32xN{} + 5);  // face_of (u >= 0: truncation is floor)
    const f32xN s = detail::clamp0(detail::madd(u, detail::splat(6.0f), -detail::to_float(f)), one);
    const f32xN sc = two * s - one, tc = two * detail::clamp0(detail::load(vv), one) - one;
    const f32xN px = f == 0 ? one : (f == 1 ? -one : (f == 5 ? -sc : sc));
    const f32xN py = f == 0 || f == 1 || f == 4 || f == 5 ? -tc : (f == 2 ? one : -one);
    const f32xN pz = f == 0 ? -sc : (f == 1 ? sc : (f == 2 ? tc : (f == 3 ? -tc : (f == 4 ? one : -one))));
    const f32xN l = detail::sqrt_of(detail::madd(tc, tc, detail::madd(sc, sc, one)));
    detail::store(x, px / l);
    detail::store(y, py / l);
    detail::store(z, pz / l);
#else
    detail::decode_lanes(*this, uu, vv, x, y, z);
#endif
  }

  glm::vec2 to_grid(const glm::vec2& c) const noexcept {
    return detail::texel_to_grid(c, w_, n_);
  }
  glm::vec2 from_grid(const glm::vec2& g) const noexcept {
    return detail::texel_from_grid(g, w_, n_);
  }

  /// Steradians per unit normalized texture area: 24 / (1 + sc^2 + tc^2)^(3/2).
  float jacobian(const glm::vec2& c) const noexcept {
    const float u = detail::clamp01(c.x);
    const float s = detail::clamp01(u * 6.0f - static_cast<float>(face_of(u)));
    const float sc = 2.0f * s - 1.0f, tc = 2.0f * detail::clamp01(c.y) - 1.0f;
    const float r2 = 1.0f + sc * sc + tc * tc;
    return 24.0f / (r2 * std::sqrt(r2));
  }

  /// Seam-aware filtering (backend/seam.hpp) asks this for every tap t of a footprint whose
  /// lookup position lies in texel `anchor`: taps are continued from the anchor's face, so a
  /// footprint never blends across the strip's inner face boundaries (which are not neighbours
  /// on the sphere). @pre anchor inside the grid; t at most one texel off the anchor's face.
  /// Whether the 2x2 footprint whose lower texel is (x0, y0), inside the strip, lies on one
  /// face: then remap_tap leaves its four taps as they are (the seam-aware filter reads them
  /// directly).
  bool footprint_on_one_face(int x0, int y0) const noexcept {
    (void)y0;  // rows: the caller's footprint is inside the strip, so on its face
    const int h = static_cast<int>(n_);
    return x0 >= 0 && x0 / h == (x0 + 1) / h;
  }
#if defined(LIGHTSLAB_VECTOR_EXT)
  /// footprint_on_one_face of detail::block_lanes footprints inside the strip (x0 + 1 < 6 n),
  /// as a lane mask: x0 / n == (x0 + 1) / n exactly where x0 + 1 is no multiple of n, so five
  /// comparisons instead of two divisions a lane.
  detail::i32xN footprints_on_one_face(detail::i32xN x0) const noexcept {
    const auto h = static_cast<std::int32_t>(n_);
    detail::i32xN edge = x0 < 0;
    for (std::int32_t f = 1; f < 6; ++f) edge |= (x0 + 1 == f * h);
    return ~edge;
  }
#endif
  glm::ivec2 remap_tap(glm::ivec2 anchor, glm::ivec2 t) const noexcept {
    const int h = static_cast<int>(n_);
    const int face = std::clamp(anchor.x / h, 0, 5);
    return remap_face_texel(face, {t.x - face * h, t.y});
  }

  /// The face (0..5, order +X, -X, +Y, -Y, +Z, -Z) that decode reads at u.
  static int face_of(float u) noexcept {
    const float x = std::floor(detail::clamp01(u) * 6.0f);
    return x >= 5.0f ? 5 : static_cast<int>(x);
  }

  /// The strip texel (x, y) that neighbours face-local texel `local` = (i, j) of face `face`
  /// (i along s, j along t): on the face itself when (i, j) is inside it, else across the edge
  /// (see the table in the file comment). @pre 0 <= face < 6; i, j at most one texel off the face
  /// (further out they are clamped to one off it).
  glm::ivec2 remap_face_texel(int face, glm::ivec2 local) const noexcept {
    const int n = static_cast<int>(n_);
    face = face < 0 ? 0 : (face > 5 ? 5 : face);
    int i = local.x < -1 ? -1 : (local.x > n ? n : local.x);
    int j = local.y < -1 ? -1 : (local.y > n ? n : local.y);
    const bool i_off = i < 0 || i >= n, j_off = j < 0 || j >= n;
    if (!i_off && !j_off) return {face * n + i, j};
    if (i_off && j_off) j = j < 0 ? 0 : n - 1;  // a corner: across the i edge, at the clamped row
    const int edge = i_off ? (i < 0 ? 0 : 1) : (j < 0 ? 2 : 3);
    const detail::cube::Edge& g = detail::cube::edge_table[static_cast<std::size_t>(face)][static_cast<std::size_t>(edge)];
    const int k = i_off ? j : i;  // the index along the edge
    const int along = g.reversed ? n - 1 - k : k;
    const int fixed = g.at_end ? n - 1 : 0;
    return g.fixed_i ? glm::ivec2{g.face * n + fixed, along} : glm::ivec2{g.face * n + along, fixed};
  }

  /// The in-grid texel that neighbours `texel` across a seam. In-grid texels come back unchanged
  /// (a strip position alone cannot say that a footprint straddles two faces inside the strip:
  /// use remap_face_texel for that); a texel above or below the strip belongs to the face of its
  /// column, x = -1 to +X (f = 0) and x = 6 n to -Z (f = 5), and goes across the edge as in
  /// remap_face_texel. @pre texel at most one texel outside the grid in x and y.
  glm::ivec2 remap_texel(glm::ivec2 t) const noexcept {
    const int n = static_cast<int>(n_), w = static_cast<int>(w_);
    if (t.x >= 0 && t.x < w && t.y >= 0 && t.y < n) return t;
    if (t.x < 0) return remap_face_texel(0, {t.x, t.y});
    if (t.x >= w) return remap_face_texel(5, {t.x - 5 * n, t.y});
    return remap_face_texel(t.x / n, {t.x % n, t.y});
  }

  friend bool operator==(const CubeMap&, const CubeMap&) noexcept = default;

 private:
  using Axis = detail::cube::Axis;
  using Frame = detail::cube::Frame;
  static constexpr const auto& frames = detail::cube::frames;

  static glm::vec3 vec(const Axis& a) noexcept {
    return {static_cast<float>(a[0]), static_cast<float>(a[1]), static_cast<float>(a[2])};
  }
  static float dot(const glm::vec3& q, const Axis& a) noexcept {
    return static_cast<float>(a[0]) * q.x + static_cast<float>(a[1]) * q.y + static_cast<float>(a[2]) * q.z;
  }



  std::uint32_t w_, n_;
};

static_assert(Parameterization<CubeMap>);

}  // namespace lightslab
