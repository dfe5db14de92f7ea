// SPDX-License-Identifier: MIT
/// @file
/// lightslab::TwoPlane: the two-plane ("light slab") parameterization of rays (Levoy & Hanrahan,
/// Gortler et al.; the paper's section 3).
///
/// Conventions:
///  - A `Frame` places the slab in the world. In frame-local coordinates both planes are
///    perpendicular to the local z axis: the (s,t) eye-point plane at z = st.z and the (u,v)
///    image plane at z = uv.z (st.z != uv.z). Each plane is a rectangle [min, max] in local
///    (x, y) with its own resolution.
///  - Orientation: the field holds rays that travel from the (s,t) plane towards the (u,v)
///    plane. A ray going the other way is reported `backward`.
///  - Coordinates are ordered (u, v, s, t); each is normalized to [0, 1] over its rectangle
///    (u, s along local x; v, t along local y). Samples sit on the rectangles' grid *vertices*:
///    sample k of n is at k / (n - 1) (at 0.5 when n = 1), so the rectangle edges are sampled and
///    to_grid(c) = c * (n - 1).
///  - extents() = {nu, nv, ns, nt}: u varies fastest in memory, so each (s,t) sample owns one
///    contiguous (u,v) image, as in the paper.
///  - encode(ray) intersects the ray's line with both planes. Status: `invalid` for NaN,
///    infinity or a zero direction; `parallel` when the direction is parallel to the planes (or
///    so close to it that the intersections overflow float); `backward` as above; `outside`
///    when a coordinate leaves [0, 1] by more than 1e-5 (values within that tolerance are
///    clamped, so rays through the rectangle corners are `ok`); `ok` otherwise. The direction's
///    length does not matter: one of denormal components (whose 1 / z overflows) is encoded as
///    its rescaled self, the same line.
///  - decode(c) is the ray from the (s,t) point towards the (u,v) point, with a unit direction.
///    NaN coordinates read as 0 and +-infinity as the edges 1 and 0 (as the samplers clamp grid
///    positions); finite coordinates extrapolate, so the origin is infinite (never NaN) only
///    where the extrapolated point is beyond float's range. The direction is a unit vector for
///    any coordinates and any slab size.
///  - jacobian(c) is the etendue (geometric ray measure, cos th1 cos th2 / r^2 dA_st dA_uv) per
///    unit volume of normalized coordinates (computed in double and rounded once: infinite or 0
///    only where the true value is beyond float's range; coordinates read as decode reads them).
///  - Rectangles whose size or inverse size is not a finite float (sides below about 3e-39 or
///    above FLT_MAX) are refused: their coordinates would be infinite or NaN.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <type_traits>

#include <glm/geometric.hpp>

#include "../concepts/parameterization.hpp"
#include "../core/error.hpp"
#include "../core/ray.hpp"
#include "../detail/simd.hpp"

namespace lightslab {

/// One plane of a slab: its height along the frame's z axis, its rectangle, its resolution.
struct PlaneRect {
  float z = 0.0f;
  glm::vec2 min{-1.0f};
  glm::vec2 max{1.0f};
  glm::uvec2 resolution{2u};
  friend constexpr bool operator==(const PlaneRect&, const PlaneRect&) noexcept = default;
};

class TwoPlane {
 public:
  static constexpr std::size_t rank = 4;
  using query_type = Ray;
  using coord_type = glm::vec4;  ///< (u, v, s, t)

  /// Tolerance (in normalized coordinates) within which a coordinate just outside [0, 1] is
  /// clamped and still reported `ok`.
  static constexpr float edge_tolerance = 1e-5f;

  /// @throws Error when the frame is not orthonormal and right-handed, a rectangle is empty or
  ///         not finite, a resolution is zero, or both planes are at the same height.
  TwoPlane(const Frame& frame, const PlaneRect& st, const PlaneRect& uv) : frame_(frame), st_(st), uv_(uv) {
    validate();
    st_size_ = st_.max - st_.min;
    uv_size_ = uv_.max - uv_.min;
    inv_st_size_ = 1.0f / st_size_;
    inv_uv_size_ = 1.0f / uv_size_;
    direction_sign_ = uv_.z > st_.z ? 1.0f : -1.0f;
    grid_scale_ = {scale(uv_.resolution.x), scale(uv_.resolution.y), scale(st_.resolution.x), scale(st_.resolution.y)};
  }

  /// Both planes axis-aligned in world space (the identity frame).
  TwoPlane(const PlaneRect& st, const PlaneRect& uv) : TwoPlane(Frame{}, st, uv) {}

  const Frame& frame() const noexcept { return frame_; }
  const PlaneRect& st_plane() const noexcept { return st_; }
  const PlaneRect& uv_plane() const noexcept { return uv_; }

  Extents<4> extents() const noexcept {
    return {uv_.resolution.x, uv_.resolution.y, st_.resolution.x, st_.resolution.y};
  }

  /// See the file comment for the statuses. The common case (a finite ray crossing both
  /// rectangles forwards) takes a short path; everything else is classified in full.
  Encoded<4> encode(const Ray& ray) const noexcept {
    const glm::vec3 o = to_local(ray.origin - frame_.origin);
    const glm::vec3 d = to_local(ray.direction);
    const float inv_dz = 1.0f / d.z;
    const float ts = (st_.z - o.z) * inv_dz;
    const float tu = (uv_.z - o.z) * inv_dz;
    Encoded<4> e;
    e.coord = {(detail::madd(tu, d.x, o.x) - uv_.min.x) * inv_uv_size_.x,
               (detail::madd(tu, d.y, o.y) - uv_.min.y) * inv_uv_size_.y,
               (detail::madd(ts, d.x, o.x) - st_.min.x) * inv_st_size_.x,
               (detail::madd(ts, d.y, o.y) - st_.min.y) * inv_st_size_.y};
    // NaN fails every comparison below. A NaN or infinite input makes some coordinate NaN or
    // infinite, except an infinite local d.z (which zeroes ts and tu), checked on its own.
    const glm::vec4& c = e.coord;
    if ((c.x >= 0.0f) & (c.x <= 1.0f) & (c.y >= 0.0f) & (c.y <= 1.0f) & (c.z >= 0.0f) & (c.z <= 1.0f) &
        (c.w >= 0.0f) & (c.w <= 1.0f) & (d.z * direction_sign_ > 0.0f) & (std::abs(d.z) <= 3.402823466e+38f)) {
      e.status = QueryStatus::ok;
      return e;
    }
    classify(ray, d, e);
    return e;
  }

  /// encode and to_grid of detail::block_lanes rays at once (the batch lookup's setup), in
  /// structure-of-arrays form: g[k][i] = to_grid(encode(q[i]).coord)[k], status[i] =
  /// encode(q[i]).status, bit for bit (the lanes run the same arithmetic as encode, see
  /// detail/simd.hpp). @pre q points at detail::block_lanes rays
  void encode_grid_block(const Ray* q, float (&g)[4][detail::block_lanes], QueryStatus* status) const noexcept {
    encode_block(q, g, status);
    for (std::size_t k = 0; k < 4; ++k)
      for (std::size_t i = 0; i < detail::block_lanes; ++i) g[k][i] *= grid_scale_[static_cast<int>(k)];
  }

#if defined(LIGHTSLAB_VECTOR_EXT)
  /// encode_block's constants as lanes: lane i holds those of lane i's slab, so that one pass
  /// encodes rays of several slabs (SlabAtlas::encode_block). The same arithmetic as encode's.
  struct Lanes {
    detail::f32xN o[3], x[3], y[3], z[3];  ///< the frame's origin and axes
    detail::f32xN st_z, uv_z, uv_min[2], st_min[2], inv_uv[2], inv_st[2], sign;
  };
  /// Every lane of k takes this slab's constants.
  void set_lanes(Lanes& k) const noexcept {
    visit_lanes(k, [](detail::f32xN& v, float x) { v = detail::splat(x); });
  }
  /// The lanes of k where `mask` is set take this slab's constants.
  void set_lanes(Lanes& k, detail::i32xN mask) const noexcept {
    visit_lanes(k, [mask](detail::f32xN& v, float x) { v = mask ? detail::splat(x) : v; });
  }

 private:
  /// put(k's vector, this slab's constant) for each of encode_block's constants (set_lanes').
  template <class Put>
  void visit_lanes(Lanes& k, Put&& put) const noexcept {
    for (int j = 0; j < 3; ++j) {
      put(k.o[j], frame_.origin[j]);
      put(k.x[j], frame_.x[j]);
      put(k.y[j], frame_.y[j]);
      put(k.z[j], frame_.z[j]);
    }
    put(k.st_z, st_.z);
    put(k.uv_z, uv_.z);
    for (int j = 0; j < 2; ++j) {
      put(k.uv_min[j], uv_.min[j]);
      put(k.st_min[j], st_.min[j]);
      put(k.inv_uv[j], inv_uv_size_[j]);
      put(k.inv_st[j], inv_st_size_[j]);
    }
    put(k.sign, direction_sign_);
  }

 public:
  /// encode_block of rays each in its own slab: lane i is slab[i]->encode(q[i]) bit for bit,
  /// where L's lane i holds slab[i]'s constants (set_lanes). @pre q points at detail::block_lanes rays
  [[gnu::always_inline]] static void encode_lanes(const Ray* q, const Lanes& L, const TwoPlane* const* slab,
                                                  float (&g)[4][detail::block_lanes], QueryStatus* status) noexcept {
    constexpr std::size_t W = detail::block_lanes;
    using detail::f32xN;
    using detail::splat;
    // AoS -> SoA
    static_assert(sizeof(Ray) == 6 * sizeof(float) && std::is_trivially_copyable_v<Ray>);
    f32xN in[6];
    detail::load_soa<6>(q, in);
    const f32xN px = in[0] - L.o[0], py = in[1] - L.o[1], pz = in[2] - L.o[2];
    const f32xN vx = in[3], vy = in[4], vz = in[5];
    auto dot = [](f32xN a, f32xN b, f32xN c, const f32xN (&axis)[3]) {
      return detail::madd(c, axis[2], detail::madd(b, axis[1], a * axis[0]));
    };
    const f32xN ox = dot(px, py, pz, L.x), oy = dot(px, py, pz, L.y), oz = dot(px, py, pz, L.z);
    const f32xN dx = dot(vx, vy, vz, L.x), dy = dot(vx, vy, vz, L.y), dz = dot(vx, vy, vz, L.z);
    const f32xN inv_dz = splat(1.0f) / dz;
    const f32xN ts = (L.st_z - oz) * inv_dz;
    const f32xN tu = (L.uv_z - oz) * inv_dz;
    const f32xN c[4] = {(detail::madd(tu, dx, ox) - L.uv_min[0]) * L.inv_uv[0],
                        (detail::madd(tu, dy, oy) - L.uv_min[1]) * L.inv_uv[1],
                        (detail::madd(ts, dx, ox) - L.st_min[0]) * L.inv_st[0],
                        (detail::madd(ts, dy, oy) - L.st_min[1]) * L.inv_st[1]};
    const f32xN sz = dz * L.sign;
    auto ok = (c[0] >= 0.0f) & (c[0] <= 1.0f) & (c[1] >= 0.0f) & (c[1] <= 1.0f) & (c[2] >= 0.0f) &
              (c[2] <= 1.0f) & (c[3] >= 0.0f) & (c[3] <= 1.0f) & (sz > 0.0f) & (dz <= 3.402823466e+38f) &
              (dz >= -3.402823466e+38f);
    if (detail::mask_bits(ok) == (1u << W) - 1u) {
      for (std::size_t k = 0; k < 4; ++k) detail::store(g[k], c[k]);
      for (std::size_t i = 0; i < W; ++i) status[i] = QueryStatus::ok;
      return;
    }
    // Some lane is off the short path. Lanes with finite coordinates, a finite non-zero d.z and
    // a direction not tiny (so finite inputs: a non-finite one makes some coordinate non-finite)
    // are classified here lane-wise, as classify does them: coordinates within edge_tolerance
    // outside [0, 1] clamped onto it, then backward, ok or outside. The rest go to classify.
    auto finite = [](f32xN x) { return (x <= 3.402823466e+38f) & (x >= -3.402823466e+38f); };
    const f32xN ax = detail::abs_of(vx), ay = detail::abs_of(vy), az = detail::abs_of(vz);
    const f32xN m = ax > ay ? (ax > az ? ax : az) : (ay > az ? ay : az);
    const auto simple = finite(c[0]) & finite(c[1]) & finite(c[2]) & finite(c[3]) & finite(dz) & (dz != 0.0f) &
                        (m >= 0x1p-60f);
    const auto handled = simple | ok;  // ok lanes: encode's short path (c in [0, 1] already)
    auto inside = handled;
    for (std::size_t k = 0; k < 4; ++k) {
      f32xN x = c[k];
      x = (x < 0.0f) & (x >= -edge_tolerance) ? f32xN{} : x;
      x = (x > 1.0f) & (x <= 1.0f + edge_tolerance) ? detail::splat(1.0f) : x;
      inside &= (x >= 0.0f) & (x <= 1.0f);
      detail::store(g[k], x);
    }
    const auto backward = sz < 0.0f;
    // ok where ok, else backward, else ok inside (within the tolerance), else outside: lane-wise
    static_assert(sizeof(QueryStatus) == 1);
    using detail::i32xN;
    const i32xN sv = ok ? i32xN{} + static_cast<std::int32_t>(QueryStatus::ok)
                        : (backward ? i32xN{} + static_cast<std::int32_t>(QueryStatus::backward)
                                    : (inside ? i32xN{} + static_cast<std::int32_t>(QueryStatus::ok)
                                              : i32xN{} + static_cast<std::int32_t>(QueryStatus::outside)));
    detail::store_bytes(status, sv);
    if (detail::mask_bits(handled) == (1u << W) - 1u) return;
    for (std::size_t i = 0; i < W; ++i) {
      if (handled[i]) continue;
      Encoded<4> e;
      e.coord = {c[0][i], c[1][i], c[2][i], c[3][i]};
      slab[i]->classify(q[i], {dx[i], dy[i], dz[i]}, e);
      for (int k = 0; k < 4; ++k) g[k][i] = e.coord[k];
      status[i] = e.status;
    }
  }
#endif

  /// encode of detail::block_lanes rays at once, in structure-of-arrays form: g[k][i] =
  /// encode(q[i]).coord[k], status[i] = encode(q[i]).status, bit for bit (the kernel of
  /// encode_grid_block and of SlabAtlas::encode_block). @pre q points at detail::block_lanes rays
  void encode_block(const Ray* q, float (&g)[4][detail::block_lanes], QueryStatus* status) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
#if defined(LIGHTSLAB_VECTOR_EXT)
    Lanes k;
    set_lanes(k);
    const TwoPlane* slab[W];
    for (std::size_t i = 0; i < W; ++i) slab[i] = this;
    encode_lanes(q, k, slab, g, status);
#else
    for (std::size_t i = 0; i < W; ++i) {
      const Encoded<4> e = encode(q[i]);
      for (int k = 0; k < 4; ++k) g[k][i] = e.coord[k];
      status[i] = e.status;
    }
#endif
  }

  /// World position of the (s,t) point and the (u,v) point of coordinates c.
  glm::vec3 st_point(const glm::vec4& c) const noexcept {
    return world_point(detail::madd(c.z, st_size_.x, st_.min.x), detail::madd(c.w, st_size_.y, st_.min.y), st_.z);
  }
  glm::vec3 uv_point(const glm::vec4& c) const noexcept {
    return world_point(detail::madd(c.x, uv_size_.x, uv_.min.x), detail::madd(c.y, uv_size_.y, uv_.min.y), uv_.z);
  }

  Ray decode(const glm::vec4& coord) const noexcept {
    const glm::vec4 c = readable(coord);
    const glm::vec3 ps = st_point(c);
    const glm::vec3 v = uv_point(c) - ps;
    const float l2 = detail::madd(v.z, v.z, detail::madd(v.y, v.y, v.x * v.x));
    if (l2 >= 0x1p-100f && l2 <= 0x1p100f && all_finite(ps)) return {ps, v * (1.0f / std::sqrt(l2))};
    return decode_precise(c);  // a slab far below or above unit size, or extrapolated far out
  }

  /// decode of detail::block_lanes coordinates at once, in structure-of-arrays form: out[i] =
  /// decode((c[0][i], c[1][i], c[2][i], c[3][i])), bit for bit (the same operations, lane by lane;
  /// the lanes decode_precise takes go through decode).
  void decode_block(const float (&c)[4][detail::block_lanes], Ray* out) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
#if defined(LIGHTSLAB_VECTOR_EXT)
    using detail::f32xN;
    using detail::splat;
    f32xN x[4];
    for (std::size_t k = 0; k < 4; ++k) {  // readable: NaN as 0, +-infinity as the edges 1 and 0
      const f32xN v = detail::load(c[k]);
      const f32xN edges = v > 3.402823466e+38f ? splat(1.0f) : (v < -3.402823466e+38f ? f32xN{} : v);
      x[k] = v == v ? edges : f32xN{};
    }
    auto world = [&](f32xN a, f32xN b, float z, int k) {
      return detail::madd(splat(z), splat(frame_.z[k]),
                          detail::madd(b, splat(frame_.y[k]), detail::madd(a, splat(frame_.x[k]), splat(frame_.origin[k]))));
    };
    const f32xN sx = detail::madd(x[2], splat(st_size_.x), splat(st_.min.x));
    const f32xN sy = detail::madd(x[3], splat(st_size_.y), splat(st_.min.y));
    const f32xN ux = detail::madd(x[0], splat(uv_size_.x), splat(uv_.min.x));
    const f32xN uy = detail::madd(x[1], splat(uv_size_.y), splat(uv_.min.y));
    const f32xN px = world(sx, sy, st_.z, 0), py = world(sx, sy, st_.z, 1), pz = world(sx, sy, st_.z, 2);
    const f32xN vx = world(ux, uy, uv_.z, 0) - px, vy = world(ux, uy, uv_.z, 1) - py, vz = world(ux, uy, uv_.z, 2) - pz;
    const f32xN l2 = detail::madd(vz, vz, detail::madd(vy, vy, vx * vx));
    auto finite = [](f32xN a) { return (a <= 3.402823466e+38f) & (a >= -3.402823466e+38f); };
    const auto ok = (l2 >= 0x1p-100f) & (l2 <= 0x1p100f) & finite(px) & finite(py) & finite(pz);
    const f32xN inv = splat(1.0f) / detail::sqrt_of(ok ? l2 : splat(1.0f));
    const f32xN dx = vx * inv, dy = vy * inv, dz = vz * inv;
    for (std::size_t i = 0; i < W; ++i)
      out[i] = ok[i] ? Ray{{px[i], py[i], pz[i]}, {dx[i], dy[i], dz[i]}}
                     : decode(glm::vec4(c[0][i], c[1][i], c[2][i], c[3][i]));
#else
    for (std::size_t i = 0; i < W; ++i) out[i] = decode(glm::vec4(c[0][i], c[1][i], c[2][i], c[3][i]));
#endif
  }

  /// decode(from_grid(g_i)) of the n grid points g_i = (u[i], v[i], s, t), which share one (s,t)
  /// point (the rays of one eye point: a baker's lines), bit for bit, several lanes at a time
  /// (detail/simd.hpp).
  void decode_grid_fan(std::uint32_t s, std::uint32_t t, const std::uint32_t* u, const std::uint32_t* v, std::size_t n,
                       Ray* out) const noexcept {
    std::size_t i = 0;
#if defined(LIGHTSLAB_VECTOR_EXT)
    constexpr std::size_t W = detail::block_lanes;
    using detail::f32xN;
    using detail::splat;
    const glm::vec3 ps = st_point(from_grid({0.0f, 0.0f, static_cast<float>(s), static_cast<float>(t)}));
    if (all_finite(ps)) {
      const std::uint32_t nu = uv_.resolution.x, nv = uv_.resolution.y;
      for (; i + W <= n; i += W) {
        float gu[W], gv[W];
        for (std::size_t k = 0; k < W; ++k) gu[k] = static_cast<float>(u[i + k]), gv[k] = static_cast<float>(v[i + k]);
        const f32xN cu = nu > 1 ? detail::load(gu) / static_cast<float>(nu - 1) : splat(0.5f);
        const f32xN cv = nv > 1 ? detail::load(gv) / static_cast<float>(nv - 1) : splat(0.5f);
        const f32xN x = detail::madd(cu, splat(uv_size_.x), splat(uv_.min.x));
        const f32xN y = detail::madd(cv, splat(uv_size_.y), splat(uv_.min.y));
        auto world = [&](int k) {
          return detail::madd(splat(uv_.z), splat(frame_.z[k]),
                              detail::madd(y, splat(frame_.y[k]), detail::madd(x, splat(frame_.x[k]), splat(frame_.origin[k]))));
        };
        const f32xN vx = world(0) - ps.x, vy = world(1) - ps.y, vz = world(2) - ps.z;
        const f32xN l2 = detail::madd(vz, vz, detail::madd(vy, vy, vx * vx));
        const f32xN inv = splat(1.0f) / detail::sqrt_of(l2);
        const f32xN dx = vx * inv, dy = vy * inv, dz = vz * inv;
        const auto ok = (l2 >= 0x1p-100f) & (l2 <= 0x1p100f);
        for (std::size_t k = 0; k < W; ++k)
          out[i + k] = ok[k] ? Ray{ps, {dx[k], dy[k], dz[k]}}
                             : decode(from_grid({gu[k], gv[k], static_cast<float>(s), static_cast<float>(t)}));
      }
    }
#endif
    for (; i < n; ++i)
      out[i] = decode(from_grid({static_cast<float>(u[i]), static_cast<float>(v[i]), static_cast<float>(s), static_cast<float>(t)}));
  }

  glm::vec4 to_grid(const glm::vec4& c) const noexcept { return c * grid_scale_; }
  glm::vec4 from_grid(const glm::vec4& g) const noexcept {
    return {unscale(g.x, uv_.resolution.x), unscale(g.y, uv_.resolution.y), unscale(g.z, st_.resolution.x),
            unscale(g.w, st_.resolution.y)};
  }

  float jacobian(const glm::vec4& coord) const noexcept {
    // In double: in float the sizes' product and r^4 overflow (NaN) for slabs beyond about 1e9.
    const glm::dvec4 c(readable(coord));
    const double dz = double(uv_.z) - double(st_.z);
    const double lx = (st_.min.x + c.z * st_size_.x) - (uv_.min.x + c.x * uv_size_.x);
    const double ly = (st_.min.y + c.w * st_size_.y) - (uv_.min.y + c.y * uv_size_.y);
    const double r2 = dz * dz + lx * lx + ly * ly;
    return rounded(double(st_size_.x) * st_size_.y * uv_size_.x * uv_size_.y * dz * dz / (r2 * r2));
  }

  friend bool operator==(const TwoPlane& a, const TwoPlane& b) noexcept {
    return a.frame_ == b.frame_ && a.st_ == b.st_ && a.uv_ == b.uv_;
  }

 private:
  /// The full classification of encode, off its short path.
  void classify(const Ray& ray, const glm::vec3& d, Encoded<4>& e) const noexcept {
    const bool finite_in = all_finite(ray.origin) && all_finite(ray.direction);
    if (!finite_in || (d.x == 0.0f && d.y == 0.0f && d.z == 0.0f)) {
      e = {};  // invalid, coordinates 0
      return;
    }
    glm::vec3 dl = d;
    const float m = std::fmax(std::fabs(ray.direction.x), std::fmax(std::fabs(ray.direction.y), std::fabs(ray.direction.z)));
    if (m < 0x1p-60f && !(finite(e.coord.x) && finite(e.coord.y) && finite(e.coord.z) && finite(e.coord.w))) {
      // A tiny direction (denormal components: 1 / d.z overflows) stands for the same line as its
      // multiple by a power of two: encode that, its largest component in [1, 2).
      dl = to_local(pow2_scaled(ray.direction));
      const glm::vec3 o = to_local(ray.origin - frame_.origin);
      const float inv_dz = 1.0f / dl.z;
      const float ts = (st_.z - o.z) * inv_dz, tu = (uv_.z - o.z) * inv_dz;
      e.coord = {(detail::madd(tu, dl.x, o.x) - uv_.min.x) * inv_uv_size_.x,
                 (detail::madd(tu, dl.y, o.y) - uv_.min.y) * inv_uv_size_.y,
                 (detail::madd(ts, dl.x, o.x) - st_.min.x) * inv_st_size_.x,
                 (detail::madd(ts, dl.y, o.y) - st_.min.y) * inv_st_size_.y};
    }
    bool inside = true;
    for (int k = 0; k < 4; ++k) {
      float& c = e.coord[k];
      if (!finite(c) || dl.z == 0.0f) {
        e.coord = glm::vec4(0.0f);
        e.status = QueryStatus::parallel;
        return;
      }
      if (c < 0.0f) {
        if (c >= -edge_tolerance) c = 0.0f; else inside = false;
      } else if (c > 1.0f) {
        if (c <= 1.0f + edge_tolerance) c = 1.0f; else inside = false;
      }
    }
    if (dl.z * direction_sign_ < 0.0f) e.status = QueryStatus::backward;
    else e.status = inside ? QueryStatus::ok : QueryStatus::outside;
  }

  /// frame_.to_world_point({x, y, z}) through detail::madd (so that decode and decode_grid_fan
  /// round identically).
  glm::vec3 world_point(float x, float y, float z) const noexcept {
    auto c = [&](int k) {
      return detail::madd(z, frame_.z[k], detail::madd(y, frame_.y[k], detail::madd(x, frame_.x[k], frame_.origin[k])));
    };
    return {c(0), c(1), c(2)};
  }

  /// Frame-local components of a world vector: dot products with the axes, multiply-adds
  /// through detail::madd (so that encode and encode_grid_block round identically).
  glm::vec3 to_local(const glm::vec3& v) const noexcept {
    auto dot = [&](const glm::vec3& a) { return detail::madd(v.z, a.z, detail::madd(v.y, a.y, v.x * a.x)); };
    return {dot(frame_.x), dot(frame_.y), dot(frame_.z)};
  }

  static bool finite(float x) noexcept { return std::abs(x) <= 3.402823466e+38f; }  // false for NaN

  /// Coordinates as decode and jacobian read them: NaN as 0, +-infinity as the edges 1 and 0.
  static glm::vec4 readable(glm::vec4 c) noexcept {
    for (int k = 0; k < 4; ++k) c[k] = c[k] == c[k] ? (c[k] > 3.402823466e+38f ? 1.0f : (c[k] < -3.402823466e+38f ? 0.0f : c[k])) : 0.0f;
    return c;
  }

  /// decode in double, rounded once: for slabs whose point difference is too small or too large
  /// for glm::normalize in float, and for points extrapolated beyond float's range.
  Ray decode_precise(const glm::vec4& c) const noexcept {
    auto world = [&](double x, double y, double z) {
      return glm::dvec3(frame_.origin) + x * glm::dvec3(frame_.x) + y * glm::dvec3(frame_.y) + z * glm::dvec3(frame_.z);
    };
    const glm::dvec3 ps = world(st_.min.x + double(c.z) * st_size_.x, st_.min.y + double(c.w) * st_size_.y, st_.z);
    const glm::dvec3 pu = world(uv_.min.x + double(c.x) * uv_size_.x, uv_.min.y + double(c.y) * uv_size_.y, uv_.z);
    const glm::dvec3 v = pu - ps;
    return {{rounded(ps.x), rounded(ps.y), rounded(ps.z)}, glm::vec3(v / glm::length(v))};
  }

  /// x rounded to float, +-infinity beyond its range (a conversion C++ leaves undefined).
  static float rounded(double x) noexcept {
    return x > 3.4028234663852886e+38 ? INFINITY : (x < -3.4028234663852886e+38 ? -INFINITY : static_cast<float>(x));
  }
  static float scale(std::uint32_t n) noexcept { return n > 1 ? static_cast<float>(n - 1) : 0.0f; }
  static float unscale(float g, std::uint32_t n) noexcept {
    return n > 1 ? g / static_cast<float>(n - 1) : 0.5f;
  }

  void validate() const {
    auto fail = [](const std::string& what) { throw Error("lightslab::TwoPlane: " + what); };
    auto finite2 = [](glm::vec2 v) { return std::isfinite(v.x) && std::isfinite(v.y); };
    if (!all_finite(frame_.origin) || !all_finite(frame_.x) || !all_finite(frame_.y) || !all_finite(frame_.z))
      fail("frame is not finite");
    const float tol = 1e-4f;
    if (std::abs(glm::length(frame_.x) - 1.0f) > tol || std::abs(glm::length(frame_.y) - 1.0f) > tol ||
        std::abs(glm::length(frame_.z) - 1.0f) > tol || std::abs(glm::dot(frame_.x, frame_.y)) > tol ||
        std::abs(glm::dot(frame_.y, frame_.z)) > tol || std::abs(glm::dot(frame_.x, frame_.z)) > tol ||
        glm::dot(glm::cross(frame_.x, frame_.y), frame_.z) < 0.0f)
      fail("frame axes must be orthonormal and right-handed");
    for (const auto* p : {&st_, &uv_}) {
      const char* name = p == &st_ ? "(s,t) plane" : "(u,v) plane";
      std::ostringstream s;
      if (!std::isfinite(p->z) || !finite2(p->min) || !finite2(p->max)) {
        s << name << ": rectangle is not finite";
        fail(s.str());
      }
      if (!(p->max.x > p->min.x) || !(p->max.y > p->min.y)) {
        s << name << ": rectangle is empty (max must exceed min in x and y), got min (" << p->min.x << ", "
          << p->min.y << ") max (" << p->max.x << ", " << p->max.y << ")";
        fail(s.str());
      }
      const glm::vec2 size = p->max - p->min;
      if (!finite2(size) || !finite2(1.0f / size)) {
        s << name << ": rectangle of " << size.x << " x " << size.y
          << " is too large or too small for float coordinates (its size and 1 / size must be finite)";
        fail(s.str());
      }
      if (p->resolution.x == 0 || p->resolution.y == 0) {
        s << name << ": resolution must be at least 1x1";
        fail(s.str());
      }
    }
    if (!(st_.z != uv_.z)) fail("the (s,t) and (u,v) planes must be at different heights");
  }

  Frame frame_;
  PlaneRect st_, uv_;
  glm::vec2 st_size_{}, uv_size_{}, inv_st_size_{}, inv_uv_size_{};
  float direction_sign_ = 1.0f;
  glm::vec4 grid_scale_{0.0f};
};

static_assert(Parameterization<TwoPlane>);

}  // namespace lightslab
