// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Tracer: follows a ray through the solid glass and mirror objects of a Scene and
/// returns the ray that leaves them (the paper's geometry light-field sample), with the Fresnel
/// terms of the path.
///
/// Physics: at a dielectric surface the ray refracts by Snell's law (n1 sin th1 = n2 sin th2),
/// or, past the critical angle, is totally internally reflected and followed as a mirror bounce.
/// The exact unpolarized Fresnel reflectance F = (rs^2 + rp^2) / 2 is computed at every
/// refraction; the result records F at the first surface (with the first-surface mirror direction,
/// the reflection part of the paper's section 4.2) and the product of (1 - F) over the refractions
/// of the followed path (its transmittance). A mirror reflects every ray (F = 1).
///
/// Robustness:
///  - Each new segment starts at the hit point offset along the geometric normal to the side the
///    ray continues on, by an amount proportional to the hit point's magnitude (in the scene's local
///    coordinates, see scene.hpp) with a floor proportional to the scene's size: no fixed epsilon.
///  - A hit on a triangle's edge or vertex (within edge_barycentric) may round to a point just
///    beyond the neighbouring face: it is moved into its own triangle by the offset; a touch that
///    passes (below) steps the offset through the face as well as along the ray.
///  - Shading normals (interpolated vertex normals) are used for the refraction direction, but a
///    direction they would send to the wrong side of the true surface falls back to the geometric
///    normal.
///  - Whether a ray enters or leaves is decided by the geometric normal. A ray that leaves a
///    surface it never entered, enters a second object while inside one, or escapes to infinity
///    while inside, found the mesh open: the path ends `leak`. The exception: a ray that entered
///    at a tangent or exactly on an edge or vertex and then finds no way out only touched the
///    surface (its refracted ray left at once through the neighbouring face): the touch is undone
///    and the ray goes on as it came, so a line exactly through an edge gets the answer of one of
///    its neighbours on either side (tests/embree/hard_cases_test.cpp). A touch (a tangent, an
///    edge or a vertex) seen from the side the ray is already on, and any touch of a mirror's back
///    face, passes: the ray goes on unchanged. A path still inside after the
///    allowed number of interactions ends `bounce_limit`. Both are counted by the bakers and never
///    stored as if they were valid. A path that leaks is first traced again with its line moved by
///    a few offsets across its direction (twice at most, `retry_leak`): a ray exactly through a
///    closed mesh's shared edge can slip between its faces, and its neighbour's answer is the
///    answer; an open mesh leaks again.
///
/// Rays that hit nothing pass unchanged (end `miss`, outgoing = incoming).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <type_traits>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "../core/error.hpp"
#include "../core/ray.hpp"
#include "../detail/simd.hpp"
#include "../render/shading.hpp"
#include "scene.hpp"

namespace lightslab {

/// How a traced path ended.
enum class PathEnd : std::uint8_t {
  miss,          ///< hit nothing; the outgoing ray is the incoming one
  exit,          ///< entered and left the objects; the outgoing ray is the last segment
  bounce_limit,  ///< still inside after the allowed interactions
  leak,          ///< the geometry is open (or inconsistently oriented) along this path
};

inline const char* to_string(PathEnd e) noexcept {
  switch (e) {
    case PathEnd::miss: return "miss";
    case PathEnd::exit: return "exit";
    case PathEnd::bounce_limit: return "bounce_limit";
    case PathEnd::leak: return "leak";
  }
  return "?";
}

struct TraceOptions {
  /// Surface interactions (refractions and reflections) followed before a path ends `bounce_limit`.
  unsigned max_interactions = 8;
  /// The colour channel (0 R, 1 G, 2 B) whose index of refraction is used.
  unsigned channel = 1;
};

struct TraceResult {
  Ray out;  ///< the outgoing ray: for `exit`, its origin is the last surface point (world space)
  PathEnd end = PathEnd::miss;
  std::uint16_t interactions = 0;  ///< refractions + reflections
  std::uint16_t segments = 0;      ///< intersection queries traced
  float fresnel = 0.0f;            ///< F at the first surface (1 for a mirror; 0 for a miss)
  float transmittance = 1.0f;      ///< product of (1 - F) over the path's refractions
  glm::vec3 reflected{0.0f};       ///< first-surface mirror direction (zero for a miss)
  glm::vec3 first_point{0.0f};     ///< first hit point (world space)
  glm::vec3 first_normal{0.0f};    ///< shading normal at the first hit, facing the incoming ray

  bool hit() const noexcept { return end != PathEnd::miss; }
  bool valid() const noexcept { return end == PathEnd::miss || end == PathEnd::exit; }
};

namespace detail {
/// The tracer's lanes as its loops see them: one (a ray alone; plain scalars) or block_lanes (a
/// packet's; GNU vectors). The tracer's lane code is written once over these, with element-wise
/// IEEE arithmetic only and every multiply-add through madd, so that a lane's result is the same
/// bits in either.
struct OneLane {
  static constexpr std::size_t width = 1;
  using F = float;
  using I = std::int32_t;
  using U = std::uint32_t;
  static F ld(const float* p) noexcept { return *p; }
  static I ld(const std::int32_t* p) noexcept { return *p; }
  static U ld(const std::uint32_t* p) noexcept { return *p; }
  template <class T>
  static void st(T* p, T v) noexcept { *p = v; }
  static F f(float x) noexcept { return x; }
  static I i(std::int32_t x) noexcept { return x; }
  static U u(std::uint32_t x) noexcept { return x; }
  static I as_int(bool m) noexcept { return m ? 1 : 0; }
  static bool any(bool m) noexcept { return m; }
};
#if defined(LIGHTSLAB_VECTOR_EXT)
struct VectorLanes {
  static constexpr std::size_t width = block_lanes;
  using F = f32xN;
  using I = i32xN;
  using U = u32xN;
  static F ld(const float* p) noexcept { return load(p); }
  static I ld(const std::int32_t* p) noexcept { return load(p); }
  static U ld(const std::uint32_t* p) noexcept { return load(p); }
  static void st(float* p, F v) noexcept { store(p, v); }
  static void st(std::int32_t* p, I v) noexcept { store(p, v); }
  static void st(std::uint32_t* p, U v) noexcept { store(p, v); }
  static F f(float x) noexcept { return F{} + x; }
  static I i(std::int32_t x) noexcept { return I{} + x; }
  static U u(std::uint32_t x) noexcept { return U{} + x; }
  static I as_int(I m) noexcept { return m & 1; }
  static bool any(I m) noexcept { return mask_bits(m) != 0; }
};
using PacketLanes = VectorLanes;
#else
using PacketLanes = OneLane;
#endif
}  // namespace detail

/// How the batch interface uses Embree's packets.
enum class Packets : std::uint8_t {
  automatic,      ///< whole paths in scenes with analytic geometry, else first segments only
  first_segment,  ///< the first segment of 16 rays as a packet, the rest of each path ray by ray
  whole_paths,    ///< every segment in packets (coherent rays that stay coherent: camera views)
};

class Tracer {
 public:
  /// Rays per packet of the batch interface.
  static constexpr std::size_t packet_size = 16;
  /// An entry whose |cos| to the geometric normal is below this is a tangent touch: if the ray
  /// then finds no surface to leave by, it passed the silhouette and the path ends `exit`.
  static constexpr float grazing_cos = 1e-3f;
  /// Likewise an entry this close to a triangle's edge or vertex (in barycentric coordinates): the
  /// ray may have clipped a silhouette edge, entering and leaving at one point.
  static constexpr float edge_barycentric = 1e-4f;

  /// @throws Error when the scene cannot be committed or the options are out of range.
  Tracer(Scene& scene, const TraceOptions& options = {}) : scene_(&scene), options_(options) {
    if (options_.channel > 2) throw Error("Tracer: channel " + std::to_string(options_.channel) + " is not 0, 1 or 2");
    if (options_.max_interactions > 60000) throw Error("Tracer: max_interactions is too large");
    scene.commit();
    origin_ = scene.origin();
    offset_floor_ = static_cast<float>(scene.radius()) * 1e-3f;
    reach_ = scene.radius() * 1.01 + 1e-30;
    far_ = std::min(65536.0 * reach_, 0x1p56);
  }

  const TraceOptions& options() const noexcept { return options_; }
  const Scene& scene() const noexcept { return *scene_; }

  /// Traces one ray (any finite non-zero direction length, denormal to FLT_MAX; it is normalized).
  /// A ray with a non-finite or zero direction, or a non-finite origin, is returned unchanged as a
  /// miss. An origin more than 65536 scene radii away (up to FLT_MAX) is first moved along the ray
  /// to the scene's bounding sphere (a ray that passes it by is a miss with no segment traced).
  TraceResult trace(const Ray& ray) const {
    TraceResult r = trace_one(ray, 0);
    if (r.end == PathEnd::leak) retry_leak(ray, r);
    return r;
  }

  /// Traces a batch, in packets of 16 rays (rtcIntersect16; in scenes of triangles only, the
  /// first segment in packets and the rest of each path ray by ray). out.size() must equal rays.size().
  /// Each result is a deterministic function of its ray and its packet's position in the batch.
  void trace(std::span<const Ray> rays, std::span<TraceResult> out, Packets packets = Packets::automatic) const {
    if (out.size() != rays.size()) throw Error("Tracer::trace: output size differs from input size");
    const bool whole = packets == Packets::whole_paths ||
                       (packets == Packets::automatic && scene_->has_user_geometry());
    for (std::size_t b = 0; b < rays.size(); b += packet_size) {
      const std::size_t n = std::min(packet_size, rays.size() - b);
      trace_packet(rays.subspan(b, n), out.subspan(b, n), whole);
      for (std::size_t i = b; i < b + n; ++i)
        if (out[i].end == PathEnd::leak) retry_leak(rays[i], out[i]);
    }
  }

  /// How many times a path that leaks is traced again with its line moved (see retry_leak).
  static constexpr int leak_retries = 2;

 private:
  static constexpr std::size_t W = packet_size;

  /// The state of up to W paths, one per lane, as structure of arrays (local coordinates), so
  /// that a packet's bookkeeping runs in loops over its lanes that vectorize. A path ray by ray
  /// is one lane of it, through the same code: a lane's result is the same bits either way.
  struct Paths {
    alignas(64) float ox[W], oy[W], oz[W], dx[W], dy[W], dz[W];  // the segment to trace
    alignas(64) float lx[W], ly[W], lz[W];                       // the last surface point
    alignas(64) std::uint32_t inside[W];  // the object the path is inside, or RTC_INVALID_GEOMETRY_ID
    alignas(64) std::int32_t active[W], grazing[W], first_set[W];  // 0 or 1; grazing: see begin()
    alignas(64) std::int32_t interactions[W], segments[W], end[W];  // end: a PathEnd, once inactive
    alignas(64) float fresnel[W], trans[W];
    alignas(64) float rfx[W], rfy[W], rfz[W], fpx[W], fpy[W], fpz[W], fnx[W], fny[W], fnz[W];  // first surface
    // The path as it was before a tangent entry, to undo it (see begin()).
    alignas(64) float bdx[W], bdy[W], bdz[W], blx[W], bly[W], blz[W], btr[W];
  };

  /// Embree's answers for the lanes' segments (a packet's, or one lane's).
  struct Found {
    alignas(64) std::uint32_t geom[W], prim[W];
    alignas(64) float t[W], u[W], v[W], nx[W], ny[W], nz[W];
  };

  /// Starts lanes [k, k + V::width) on the rays with origins o and directions d (world space):
  /// the direction normalized, the origin made local. Lanes with a non-finite origin or
  /// direction, or a zero direction, stay inactive (a miss, unchanged); those whose direction's
  /// length is denormal or huge, or whose origin lies far away, are marked in `special` for
  /// start_special.
  template <class V>
  [[gnu::always_inline]] void start_at(Paths& P, std::size_t k, typename V::F ox, typename V::F oy, typename V::F oz,
                                       typename V::F dx, typename V::F dy, typename V::F dz,
                                       std::int32_t* special) const noexcept {
    using detail::madd;
    using F = typename V::F;
    const F zero = V::f(0.0f), one = V::f(1.0f);
    const auto iz = V::i(0);
    for (float* a : {P.lx, P.ly, P.lz, P.fresnel, P.rfx, P.rfy, P.rfz, P.fpx, P.fpy, P.fpz, P.fnx, P.fny, P.fnz, P.bdx,
                     P.bdy, P.bdz, P.blx, P.bly, P.blz})
      V::st(a + k, zero);
    V::st(P.trans + k, one), V::st(P.btr + k, one);
    for (std::int32_t* a : {P.grazing, P.first_set, P.interactions, P.segments}) V::st(a + k, iz);
    V::st(P.end + k, V::i(static_cast<std::int32_t>(PathEnd::miss)));
    V::st(P.inside + k, V::u(RTC_INVALID_GEOMETRY_ID));
    const auto finite = ox - ox == 0.0f && oy - oy == 0.0f && oz - oz == 0.0f && dx - dx == 0.0f && dy - dy == 0.0f &&
                        dz - dz == 0.0f;
    const F ax = detail::abs_of(dx), ay = detail::abs_of(dy), az = detail::abs_of(dz);
    const F mxy = ax < ay ? ay : ax;
    const F m = mxy < az ? az : mxy;
    // A direction of denormal or huge length (whose square underflows or overflows) is scaled
    // by a power of two first (start_special).
    const auto plain = finite && m >= 0x1p-60f && m <= 0x1p60f;
    const auto rescale = finite && m > 0.0f && !plain;
    const F len = detail::sqrt_of(madd(dz, dz, madd(dy, dy, dx * dx)));
    V::st(P.dx + k, plain ? dx / len : zero), V::st(P.dy + k, plain ? dy / len : zero);
    V::st(P.dz + k, plain ? dz / len : one);
    V::st(P.ox + k, plain ? ox : zero), V::st(P.oy + k, plain ? oy : zero), V::st(P.oz + k, plain ? oz : zero);
    V::st(P.active + k, V::as_int(plain));
    V::st(special + k, V::as_int(rescale));
    // The origin in local coordinates, in double; far ones go to start_special.
    const double cx = origin_.x, cy = origin_.y, cz = origin_.z, far = far_;
    for (std::size_t i = k; i < k + V::width; ++i) {
      const double x = double(P.ox[i]) - cx, y = double(P.oy[i]) - cy, z = double(P.oz[i]) - cz;
      // (Bitwise, not logical operators: the loop has no branches, so that it vectorizes.)
      const std::int32_t away = (std::fabs(x) > far) | (std::fabs(y) > far) | (std::fabs(z) > far);
      const std::int32_t on = P.active[i];
      special[i] |= on & away;
      P.active[i] = on & (away ^ 1);
      P.ox[i] = static_cast<float>(x), P.oy[i] = static_cast<float>(y), P.oz[i] = static_cast<float>(z);
    }
  }

  /// The unit direction of d (of a length between 2^-60 and 2^60), as start_at computes it.
  static glm::vec3 unit(const glm::vec3& d) noexcept {
    const float len = detail::sqrt_of(detail::madd(d.z, d.z, detail::madd(d.y, d.y, d.x * d.x)));
    return glm::vec3(d.x / len, d.y / len, d.z / len);
  }

  /// Lane k's start where start_at marked it special: a direction of denormal or huge length is
  /// scaled by a power of two first (exactly the same unit direction as its rescaled self); an
  /// origin more than far_ away is moved along the ray to the scene's bounding sphere.
  [[gnu::noinline]] void start_special(const Ray& ray, Paths& P, std::size_t k) const noexcept {
    P.active[k] = 0;
    P.ox[k] = P.oy[k] = P.oz[k] = 0.0f;
    P.dx[k] = P.dy[k] = 0.0f, P.dz[k] = 1.0f;
    const glm::vec3 d = unit(pow2_scaled(ray.direction));
    glm::dvec3 o = glm::dvec3(ray.origin) - origin_;
    if (std::max({std::abs(o.x), std::abs(o.y), std::abs(o.z)}) > far_) {
      // Far from the scene (Embree takes origins up to 1.8e18 only, and resolves the hit's t to
      // about |o| epsilon): start at the ray's point just outside the scene's bounding sphere,
      // found in double from the closest approach to its centre; a ray that points away or passes
      // the sphere by is a miss. (The line is then known to about |o| 2^-52.)
      const glm::dvec3 dd(d);
      const double tc = -glm::dot(o, dd);
      const glm::dvec3 pc = o + tc * dd;
      if (!(tc > 0.0) || !(glm::dot(pc, pc) < reach_ * reach_)) return;
      o = pc - std::sqrt(reach_ * reach_ - glm::dot(pc, pc)) * dd;
    }
    const glm::vec3 of(o);
    P.ox[k] = of.x, P.oy[k] = of.y, P.oz[k] = of.z;
    P.dx[k] = d.x, P.dy[k] = d.y, P.dz[k] = d.z;
    P.active[k] = 1;
  }

  /// Starts lane k on a ray.
  void start(const Ray& ray, Paths& P, std::size_t k) const noexcept {
    std::int32_t special[W];
    start_at<detail::OneLane>(P, k, ray.origin.x, ray.origin.y, ray.origin.z, ray.direction.x, ray.direction.y,
                              ray.direction.z, special);
    if (special[k]) start_special(ray, P, k);
  }

  /// One ray's path, ray by ray; nudge k > 0 first moves the started line across its direction by
  /// 4 offsets (offset_at of its start) along one of two axes (retry_leak).
  TraceResult trace_one(const Ray& ray, int nudge) const {
    Paths P;
    Found f;
    start(ray, P, 0);
    if (nudge > 0 && P.active[0]) {
      const glm::vec3 d(P.dx[0], P.dy[0], P.dz[0]);
      const glm::vec3 a = glm::normalize(glm::cross(d, std::fabs(d.x) < 0.6f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0)));
      const glm::vec3 axis = nudge == 1 ? a : glm::cross(d, a);
      const float shift = 4.0f * offset_at(P.ox[0], P.oy[0], P.oz[0]);
      P.ox[0] += shift * axis.x, P.oy[0] += shift * axis.y, P.oz[0] += shift * axis.z;
    }
    continue_single(P, f, 0);
    TraceResult r;
    result(P, 0, ray, r);
    return r;
  }

  /// A path that leaks through a closed mesh has most likely slipped through a shared edge
  /// (Embree's float intersection is not watertight for a ray exactly through one: the ray
  /// meets neither face and then the inside of another) or met a rounding at a vertex. It is
  /// traced again with its line moved by a few offsets across its direction, leak_retries times
  /// at most; the first path that does not leak is the answer, the answer of a neighbour (a miss
  /// keeps the ray as given). A mesh that is open leaks again and stays `leak`.
  void retry_leak(const Ray& ray, TraceResult& r) const {
    for (int k = 1; k <= leak_retries; ++k) {
      const TraceResult t = trace_one(ray, k);
      if (t.end == PathEnd::leak) continue;
      r = t;
      return;
    }
  }

  /// Starts the lanes of a packet of n rays (the rest idle).
  void start_packet(std::span<const Ray> rays, Paths& P) const noexcept {
    const std::size_t n = rays.size();
#if defined(LIGHTSLAB_VECTOR_EXT)
    if (n == W) {
      using V = detail::VectorLanes;
      alignas(64) std::int32_t special[W];
      bool any = false;
      for (std::size_t k = 0; k < W; k += V::width) {
        detail::f32xN v[6];
        detail::load_soa<6>(&rays[k], v);
        start_at<V>(P, k, v[0], v[1], v[2], v[3], v[4], v[5], special);
        any |= V::any(V::ld(special + k) != 0);
      }
      if (any)
        for (std::size_t k = 0; k < W; ++k)
          if (special[k]) start_special(rays[k], P, k);
      return;
    }
#endif
    for (std::size_t i = 0; i < W; ++i) start(i < n ? rays[i] : Ray{glm::vec3(0.0f), glm::vec3(0.0f)}, P, i);
  }

  /// Writes lane k's result to r; `ray` is its incoming ray (a miss keeps it). Field by field:
  /// a TraceResult built on the stack and copied stalled on store forwarding.
  void result(const Paths& P, std::size_t k, const Ray& ray, TraceResult& r) const {
    r.end = static_cast<PathEnd>(P.end[k]);
    if (r.end != PathEnd::miss) {
      r.out.origin = to_world(glm::vec3(P.lx[k], P.ly[k], P.lz[k]));
      r.out.direction = glm::vec3(P.dx[k], P.dy[k], P.dz[k]);
    } else {
      r.out = ray;
    }
    r.interactions = static_cast<std::uint16_t>(P.interactions[k]);
    r.segments = static_cast<std::uint16_t>(P.segments[k]);
    r.fresnel = P.fresnel[k];
    r.transmittance = P.trans[k];
    r.reflected = glm::vec3(P.rfx[k], P.rfy[k], P.rfz[k]);
    r.first_point = P.first_set[k] ? to_world(glm::vec3(P.fpx[k], P.fpy[k], P.fpz[k])) : glm::vec3(0.0f);
    r.first_normal = glm::vec3(P.fnx[k], P.fny[k], P.fnz[k]);
  }

  /// Follows lane k's path one ray at a time (rtcIntersect1) until it ends.
  void continue_single(Paths& P, Found& f, std::size_t k) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    while (P.active[k]) {
      RTCRayHit rh;
      rh.ray.org_x = P.ox[k];
      rh.ray.org_y = P.oy[k];
      rh.ray.org_z = P.oz[k];
      rh.ray.dir_x = P.dx[k];
      rh.ray.dir_y = P.dy[k];
      rh.ray.dir_z = P.dz[k];
      rh.ray.tnear = 0.0f;
      rh.ray.tfar = std::numeric_limits<float>::infinity();
      rh.ray.time = 0.0f;
      rh.ray.mask = ~0u;
      rh.ray.id = 0;
      rh.ray.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene_->handle(), &ctx, &rh);
      f.geom[k] = rh.hit.geomID, f.prim[k] = rh.hit.primID;
      f.t[k] = rh.ray.tfar, f.u[k] = rh.hit.u, f.v[k] = rh.hit.v;
      f.nx[k] = rh.hit.Ng_x, f.ny[k] = rh.hit.Ng_y, f.nz[k] = rh.hit.Ng_z;
      step<detail::OneLane>(P, f, k, k + 1);
    }
  }

  glm::vec3 to_world(const glm::vec3& p) const noexcept { return glm::vec3(glm::dvec3(p) + origin_); }

  /// The surfaces that a round's segments found, lane by lane.
  struct Surfaces {
    alignas(64) float px[W], py[W], pz[W];  // the point
    alignas(64) float gx[W], gy[W], gz[W], sx[W], sy[W], sz[W];  // the outward geometric and shading normals
    alignas(64) float ior[W];
    alignas(64) double cx[W], cy[W], cz[W], r[W], len[W];  // spheres: centre and radius; |p - c|
    alignas(64) std::int32_t hit[W], on_edge[W], mirror[W], sphere[W], slow[W];
  };

  /// The refraction and reflection arithmetic of an interaction: the normals facing the ray,
  /// the first-surface mirror direction, the exact Fresnel reflectance (fresnel_dielectric's
  /// formulas) and the refracted direction.
  template <class F>
  struct Optics {
    F dn;             // dot(d, ng)
    F fx, fy, fz;     // the shading normal facing the ray (the geometric one where it faces away)
    F ux, uy, uz;     // reflect(d, nsf)
    F rx, ry, rz;     // its normalized twin
    F cos_i, Fr, cos_t;  // -dot(d, nsf); F; cos of the refracted angle (0 past the critical angle)
    F tx, ty, tz;     // the refracted direction (where F < 1)
  };

  /// The optics of lanes [k, k + V::width), from the ray directions in P and the surfaces in S.
  template <class V>
  [[gnu::always_inline]] static Optics<typename V::F> optics(const Paths& P, const Surfaces& S, std::size_t k) noexcept {
    using detail::madd;
    using F = typename V::F;
    Optics<F> o;
    const F d0 = V::ld(P.dx + k), d1 = V::ld(P.dy + k), d2 = V::ld(P.dz + k);
    const F gx = V::ld(S.gx + k), gy = V::ld(S.gy + k), gz = V::ld(S.gz + k);
    const F sx = V::ld(S.sx + k), sy = V::ld(S.sy + k), sz = V::ld(S.sz + k);
    const F ior = V::ld(S.ior + k), one = V::f(1.0f), zero = V::f(0.0f);
    const F ndot = madd(d2, gz, madd(d1, gy, d0 * gx));
    o.dn = ndot;
    const auto ent = ndot < 0.0f;
    const F gf0 = ent ? gx : -gx, gf1 = ent ? gy : -gy, gf2 = ent ? gz : -gz;
    F f0 = ent ? sx : -sx, f1 = ent ? sy : -sy, f2 = ent ? sz : -sz;
    const auto away = madd(f2, d2, madd(f1, d1, f0 * d0)) >= 0.0f;
    f0 = away ? gf0 : f0, f1 = away ? gf1 : f1, f2 = away ? gf2 : f2;
    o.fx = f0, o.fy = f1, o.fz = f2;
    const F dd = madd(d2, f2, madd(d1, f1, d0 * f0));
    const F two = 2.0f * dd;
    const F r0 = madd(-two, f0, d0), r1 = madd(-two, f1, d1), r2 = madd(-two, f2, d2);
    o.ux = r0, o.uy = r1, o.uz = r2;
    const F rl = detail::sqrt_of(madd(r2, r2, madd(r1, r1, r0 * r0)));
    const F ci = -dd;
    o.cos_i = ci;
    const F c = ci < 0.0f ? zero : (ci > 1.0f ? one : ci);
    const F a = ent ? one : ior, b = ent ? ior : one;  // n1, n2
    const F e = a / b;
    const F kc = madd(-c, c, one);
    const F sin2_t = e * e * (kc > 0.0f ? kc : zero);  // detail::sin2_refracted
    const auto past = sin2_t >= 1.0f;                 // the critical angle
    const F t = detail::sqrt_of(past ? zero : 1.0f - sin2_t);
    const F inv = 1.0f / rl;
    o.rx = r0 * inv, o.ry = r1 * inv, o.rz = r2 * inv;
    // detail::fresnel_from_cosines written out
    const F rs = madd(a, c, -(b * t)) / madd(a, c, b * t);
    const F rp = madd(b, c, -(a * t)) / madd(b, c, a * t);
    o.Fr = past ? one : 0.5f * madd(rs, rs, rp * rp);
    o.cos_t = t;
    const F kt = madd(e, ci, -t);
    const F t0 = madd(kt, f0, e * d0), t1 = madd(kt, f1, e * d1), t2 = madd(kt, f2, e * d2);
    const F tinv = 1.0f / detail::sqrt_of(madd(t2, t2, madd(t1, t1, t0 * t0)));
    o.tx = t0 * tinv, o.ty = t1 * tinv, o.tz = t2 * tinv;
    return o;
  }

  /// The outcome of the segments of lanes [lo, hi) (those active when they were traced), found
  /// by Embree in f: each counted, the paths that miss or reach the limit ended (begin), the
  /// surfaces of the rest found (surfaces), and their interactions (interact). V::width lanes at
  /// a time; lo and hi are multiples of it.
  template <class V>
  [[gnu::always_inline]] void step(Paths& P, const Found& f, std::size_t lo, std::size_t hi) const {
    Surfaces S;
    bool any_hit = false, any_undo = false;
    alignas(64) std::int32_t undo[W];
    for (std::size_t k = lo; k < hi; k += V::width) begin<V>(P, f, S, undo, k, any_hit, any_undo);
    if (any_undo)
      for (std::size_t k = lo; k < hi; ++k)
        if (undo[k]) undo_touch(P, k);
    if (!any_hit) return;
    surfaces<V>(P, f, S, lo, hi);
    bool any_slow = false;
    for (std::size_t k = lo; k < hi; k += V::width) any_slow |= interact<V>(P, f, S, k);
    if (any_slow)
      for (std::size_t k = lo; k < hi; ++k)
        if (S.slow[k]) interact_slow(P, f, S, k);
  }

  /// Counts each active lane's segment and ends its path at a miss or at the interaction limit:
  /// a path that misses while inside an object leaks, unless it entered that object at a tangent
  /// or exactly on an edge or vertex (a silhouette, or a face's rim where the refracted ray leaves
  /// at once through the neighbouring face, beyond the offset): then the ray only touched the
  /// surface, so the touch is to be undone (undo) and the path goes on as it came (a miss, when
  /// it was the first interaction). Marks the lanes that hit a surface (S.hit).
  template <class V>
  [[gnu::always_inline]] void begin(Paths& P, const Found& f, Surfaces& S, std::int32_t* undo, std::size_t k,
                                    bool& any_hit, bool& any_undo) const {
    using I = typename V::I;
    const auto max_i = static_cast<std::int32_t>(options_.max_interactions), max_seg = 2 * max_i + 64;
    const auto a = V::ld(P.active + k) != 0;
    const I seg0 = V::ld(P.segments + k);
    const I seg = a && seg0 < 0xFFFF ? seg0 + 1 : seg0;
    V::st(P.segments + k, seg);
    const auto miss = V::ld(f.geom + k) == V::u(RTC_INVALID_GEOMETRY_ID);
    const auto in = V::ld(P.inside + k) != V::u(RTC_INVALID_GEOMETRY_ID);
    const auto touched = miss && in && V::ld(P.grazing + k) != 0;
    const I inter0 = V::ld(P.interactions + k);
    const I inter = touched ? inter0 - 1 : inter0;
    const auto ends = a && (miss || inter >= max_i || seg > max_seg);
    I e = inter == 0 ? V::i(static_cast<std::int32_t>(PathEnd::miss)) : V::i(static_cast<std::int32_t>(PathEnd::exit));
    e = in && !touched ? V::i(static_cast<std::int32_t>(PathEnd::leak)) : e;
    e = !miss ? V::i(static_cast<std::int32_t>(PathEnd::bounce_limit)) : e;
    V::st(P.end + k, ends ? e : V::ld(P.end + k));
    const auto hit = a && !ends;
    V::st(P.active + k, V::as_int(hit));
    V::st(S.hit + k, V::as_int(hit));
    const auto un = a && touched;
    V::st(undo + k, V::as_int(un));
    any_hit |= V::any(hit);
    any_undo |= V::any(un);
  }

  /// Fills S with the surfaces that the hitting lanes found: a sphere's point refined in double
  /// and put on the sphere (Embree hands its t back in float), V::width lanes at a time; a mesh's
  /// from its triangle's plane and vertex normals, lane by lane.
  template <class V>
  [[gnu::always_inline]] void surfaces(const Paths& P, const Found& f, Surfaces& S, std::size_t lo,
                                       std::size_t hi) const {
    // The common case: every hitting lane found the same object (a scene of one).
    std::uint32_t g0 = RTC_INVALID_GEOMETRY_ID;
    bool uniform = true;
    for (std::size_t k = lo; k < hi; ++k)
      if (S.hit[k]) {
        if (g0 == RTC_INVALID_GEOMETRY_ID) g0 = f.geom[k];
        uniform &= f.geom[k] == g0;
      }
    const unsigned channel = options_.channel;
    bool any_mesh = false, any_sphere = false;
    if (uniform) {
      const detail::SceneGeometry& g = scene_->geometry(g0);
      const bool sph = g.shape == detail::SceneGeometry::Shape::sphere;
      any_mesh = !sph, any_sphere = sph;
      for (std::size_t k = lo; k < hi; k += V::width) {
        V::st(S.ior + k, V::f(g.material.ior[channel]));
        V::st(S.mirror + k, V::i(g.material.is_mirror()));
        V::st(S.sphere + k, V::i(sph));
        V::st(S.on_edge + k, V::i(0));
      }
      for (std::size_t k = lo; k < hi; ++k) S.cx[k] = g.center.x, S.cy[k] = g.center.y, S.cz[k] = g.center.z, S.r[k] = g.radius;
    } else {
      for (std::size_t k = lo; k < hi; ++k) {
        const detail::SceneGeometry& g = scene_->geometry(S.hit[k] ? f.geom[k] : g0);
        const bool sph = g.shape == detail::SceneGeometry::Shape::sphere;
        any_mesh |= S.hit[k] && !sph, any_sphere |= S.hit[k] && sph;
        S.cx[k] = g.center.x, S.cy[k] = g.center.y, S.cz[k] = g.center.z, S.r[k] = g.radius;
        S.ior[k] = g.material.ior[channel];
        S.mirror[k] = g.material.is_mirror();
        S.sphere[k] = sph;
        S.on_edge[k] = 0;
      }
    }
    bool centre = false;
    if (any_sphere)
      centre = sphere_points<V>(P, f, S, lo, hi);
    else  // the lanes that hit nothing get a surface too (the lane code runs on every lane)
      for (std::size_t k = lo; k < hi; k += V::width) {
        const auto zero = V::f(0.0f), one = V::f(1.0f);
        V::st(S.px + k, zero), V::st(S.py + k, zero), V::st(S.pz + k, zero);
        V::st(S.gx + k, zero), V::st(S.gy + k, zero), V::st(S.gz + k, one);
        V::st(S.sx + k, zero), V::st(S.sy + k, zero), V::st(S.sz + k, one);
      }
    if (centre)
      for (std::size_t k = lo; k < hi; ++k)
        if (S.hit[k] && S.sphere[k] && !(S.len[k] > 0.0)) sphere_centre_hit(f, S, k);
    if (any_mesh)
      for (std::size_t k = lo; k < hi; ++k)
        if (S.hit[k] && !S.sphere[k]) mesh_surface(P, f, S, k);
  }

  /// Lanes [lo, hi) as points on their spheres: o + t d relative to the centre in double,
  /// normalized, scaled by the radius; V::width > 1: detail::double_lanes at a time in vectors,
  /// with the same element-wise operations as one lane. True where a lane lies at the centre.
  template <class V>
  [[gnu::always_inline]] static bool sphere_points(const Paths& P, const Found& f, Surfaces& S, std::size_t lo,
                                                   std::size_t hi) noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
    if constexpr (V::width > 1) {
      using detail::f64xR, detail::load_wide, detail::load;
      bool centre = false;
      for (std::size_t k = lo; k < hi; k += detail::double_lanes)
        centre |= sphere_point(load_wide(f.t + k), load_wide(P.ox + k), load_wide(P.oy + k), load_wide(P.oz + k),
                               load_wide(P.dx + k), load_wide(P.dy + k), load_wide(P.dz + k), load(S.cx + k),
                               load(S.cy + k), load(S.cz + k), load(S.r + k), S, k);
      return centre;
    }
#endif
    bool centre = false;
    for (std::size_t k = lo; k < hi; ++k)
      centre |= sphere_point(double(f.t[k]), double(P.ox[k]), double(P.oy[k]), double(P.oz[k]), double(P.dx[k]),
                             double(P.dy[k]), double(P.dz[k]), S.cx[k], S.cy[k], S.cz[k], S.r[k], S, k);
    return centre;
  }

  /// sphere_points' lanes from k: D is double (one lane) or detail::f64xR.
  template <class D>
  [[gnu::always_inline]] static bool sphere_point(D t, D ox, D oy, D oz, D dx, D dy, D dz, D cx, D cy, D cz, D r,
                                                  Surfaces& S, std::size_t k) noexcept {
    using detail::madd;
    const D x = madd(t, dx, ox) - cx, y = madd(t, dy, oy) - cy, z = madd(t, dz, oz) - cz;  // relative to the centre
    const D len = detail::sqrt_of(madd(z, z, madd(y, y, x * x)));
    const auto positive = len > 0.0;
    const D l = positive ? len : D{} + 1.0;
    const D nx = x / l, ny = y / l, nz = z / l;
    const D px = madd(r, nx, cx), py = madd(r, ny, cy), pz = madd(r, nz, cz);
    if constexpr (std::is_same_v<D, double>) {
      S.len[k] = len;
      const float gx = static_cast<float>(nx), gy = static_cast<float>(ny), gz = static_cast<float>(nz);  // outward
      S.gx[k] = gx, S.gy[k] = gy, S.gz[k] = gz;
      S.sx[k] = gx, S.sy[k] = gy, S.sz[k] = gz;
      S.px[k] = static_cast<float>(px), S.py[k] = static_cast<float>(py), S.pz[k] = static_cast<float>(pz);
      return !positive;
    } else {
#if defined(LIGHTSLAB_VECTOR_EXT)
      using detail::store_narrow;
      detail::store(S.len + k, len);
      store_narrow(S.gx + k, nx), store_narrow(S.gy + k, ny), store_narrow(S.gz + k, nz);
      store_narrow(S.sx + k, nx), store_narrow(S.sy + k, ny), store_narrow(S.sz + k, nz);
      store_narrow(S.px + k, px), store_narrow(S.py + k, py), store_narrow(S.pz + k, pz);
      return detail::any_of(!positive);
#endif
    }
  }

  /// A sphere's "hit" at its very centre (a zero radius): Embree's normal, normalized.
  [[gnu::noinline]] static void sphere_centre_hit(const Found& f, Surfaces& S, std::size_t k) noexcept {
    const glm::dvec3 nd(glm::normalize(glm::vec3(f.nx[k], f.ny[k], f.nz[k])));
    const glm::vec3 ng(nd);
    S.gx[k] = S.sx[k] = ng.x, S.gy[k] = S.sy[k] = ng.y, S.gz[k] = S.sz[k] = ng.z;
    S.px[k] = static_cast<float>(detail::madd(S.r[k], nd.x, S.cx[k]));
    S.py[k] = static_cast<float>(detail::madd(S.r[k], nd.y, S.cy[k]));
    S.pz[k] = static_cast<float>(detail::madd(S.r[k], nd.z, S.cz[k]));
  }

  /// Lane k's point on a mesh: its triangle's plane, the shading normal interpolated from the
  /// vertex normals, and whether it lies on an edge or vertex.
  void mesh_surface(const Paths& P, const Found& f, Surfaces& S, std::size_t k) const noexcept {
    const detail::SceneGeometry& g = scene_->geometry(f.geom[k]);
    const unsigned prim = f.prim[k];
    const float u = f.u[k], v = f.v[k];
    const glm::vec4 plane = g.planes[prim];
    const glm::vec3 ng = glm::vec3(plane);
    // The float t puts the point slightly off the plane: project it back (one Newton step).
    glm::vec3 p = glm::vec3(P.ox[k], P.oy[k], P.oz[k]) + f.t[k] * glm::vec3(P.dx[k], P.dy[k], P.dz[k]);
    p -= (glm::dot(p, ng) + plane.w) * ng;
    glm::vec3 ns = ng;
    if (!g.normals.empty()) {
      const auto& tri = g.triangles[prim];
      ns = (1.0f - u - v) * g.normals[tri[0]] + u * g.normals[tri[1]] + v * g.normals[tri[2]];
      const float ls = glm::length(ns);
      ns = ls > 0.0f ? ns / ls : ng;
      if (glm::dot(ns, ng) <= 0.0f) ns = ng;
    }
    const bool on_edge = std::min({u, v, 1.0f - u - v}) < edge_barycentric;
    if (on_edge) {
      // On an edge or vertex the rounded point may lie just beyond the neighbouring face (outside
      // a convex corner): moved into its own triangle by the offset (at most half the way to
      // the centroid), the segments that start there, refracted or reflected, are on the right
      // side of both faces.
      const auto& tri = g.triangles[prim];
      const glm::vec3 to = (g.positions[tri[0]] + g.positions[tri[1]] + g.positions[tri[2]]) / 3.0f - p;
      const float l = glm::length(to);
      if (l > 0.0f) p += std::min(offset_at(p.x, p.y, p.z), 0.5f * l) / l * to;
    }
    S.px[k] = p.x, S.py[k] = p.y, S.pz[k] = p.z;
    S.gx[k] = ng.x, S.gy[k] = ng.y, S.gz[k] = ng.z;
    S.sx[k] = ns.x, S.sy[k] = ns.y, S.sz[k] = ns.z;
    S.on_edge[k] = on_edge;
  }

  /// The interactions of lanes [k, k + V::width) that hit a surface: their optics and their
  /// paths' bookkeeping. Robustness: each new segment starts at the hit point offset along the
  /// geometric normal to the side the ray goes on, by (max norm of the point + a floor) 2^-20.
  /// The rare lanes whose shading normal sends the new direction to the wrong side of the true
  /// surface are marked in S.slow and finish in interact_slow; true if there are any.
  template <class V>
  [[gnu::always_inline]] bool interact(Paths& P, const Found& f, Surfaces& S, std::size_t k) const noexcept {
    using detail::madd;
    using F = typename V::F;
    using I = typename V::I;
    using U = typename V::U;
    const Optics<F> o = optics<V>(P, S, k);
    const auto h = V::ld(S.hit + k) != 0;
    const F px = V::ld(S.px + k), py = V::ld(S.py + k), pz = V::ld(S.pz + k);
    const F dx = V::ld(P.dx + k), dy = V::ld(P.dy + k), dz = V::ld(P.dz + k);
    const F dn = o.dn;
    const auto ent = dn < 0.0f;
    // The normals facing the incoming ray.
    const F g0 = V::ld(S.gx + k), g1 = V::ld(S.gy + k), g2 = V::ld(S.gz + k);
    const F gx = ent ? g0 : -g0, gy = ent ? g1 : -g1, gz = ent ? g2 : -g2;
    const I inter = V::ld(P.interactions + k);
    const auto first = inter == 0;
    const auto touch = detail::abs_of(dn) < grazing_cos || V::ld(S.on_edge + k) != 0;
    const F eps = offset_at(px, py, pz);
    const U gid = V::ld(f.geom + k), ins = V::ld(P.inside + k);
    const auto wrong_side = ent ? ins != V::u(RTC_INVALID_GEOMETRY_ID) : ins != gid;
    const auto mir = V::ld(S.mirror + k) != 0;
    // A tangent touch at a silhouette edge or vertex, seen from the side the ray is already on
    // (e.g. the back face below a rim vertex; for a mirror, whose inside rays never reach, any
    // touch of a back face): the ray passes the point unchanged. (A mirror's back face hit away
    // from its edges and not at a tangent, where a mesh is open, reflects.)
    const auto pass = h && touch && (mir ? !ent : wrong_side);
    const auto act = h && !pass;  // an interaction
    const auto graze = ent && touch;
    const auto save = act && graze;
    V::st(P.bdx + k, save ? dx : V::ld(P.bdx + k)), V::st(P.bdy + k, save ? dy : V::ld(P.bdy + k));
    V::st(P.bdz + k, save ? dz : V::ld(P.bdz + k));
    const F lx = V::ld(P.lx + k), ly = V::ld(P.ly + k), lz = V::ld(P.lz + k), tr = V::ld(P.trans + k);
    V::st(P.blx + k, save ? lx : V::ld(P.blx + k)), V::st(P.bly + k, save ? ly : V::ld(P.bly + k));
    V::st(P.blz + k, save ? lz : V::ld(P.blz + k)), V::st(P.btr + k, save ? tr : V::ld(P.btr + k));
    V::st(P.grazing + k, act ? V::as_int(graze) : V::ld(P.grazing + k));
    V::st(P.interactions + k, act ? inter + 1 : inter);
    V::st(P.lx + k, act ? px : lx), V::st(P.ly + k, act ? py : ly), V::st(P.lz + k, act ? pz : lz);
    // A dielectric's inside/outside state must agree with the surface's orientation.
    const auto leak = act && !mir && wrong_side;
    const auto tir = o.Fr >= 1.0f;
    const auto mirror_back = madd(o.uz, gz, madd(o.uy, gy, o.ux * gx)) <= 0.0f;
    const auto tir_back = madd(o.rz, gz, madd(o.ry, gy, o.rx * gx)) <= 0.0f;
    const auto t_back = madd(o.tz, gz, madd(o.ty, gy, o.tx * gx)) >= 0.0f;
    const auto slow = act && (mir ? mirror_back : !wrong_side && (tir ? tir_back : t_back));
    V::st(S.slow + k, V::as_int(slow));
    const auto go = act && !slow && !leak;  // the lanes finished here
    const auto refract = go && !mir && !tir;
    // The first surface: F and the mirror direction (a mirror's F is 1, its direction as reflected).
    const auto rec = go && first;
    V::st(P.fresnel + k, rec ? (mir ? V::f(1.0f) : o.Fr) : V::ld(P.fresnel + k));
    V::st(P.rfx + k, rec ? (mir ? o.ux : o.rx) : V::ld(P.rfx + k));
    V::st(P.rfy + k, rec ? (mir ? o.uy : o.ry) : V::ld(P.rfy + k));
    V::st(P.rfz + k, rec ? (mir ? o.uz : o.rz) : V::ld(P.rfz + k));
    V::st(P.fpx + k, rec ? px : V::ld(P.fpx + k)), V::st(P.fpy + k, rec ? py : V::ld(P.fpy + k));
    V::st(P.fpz + k, rec ? pz : V::ld(P.fpz + k));
    V::st(P.fnx + k, rec ? o.fx : V::ld(P.fnx + k)), V::st(P.fny + k, rec ? o.fy : V::ld(P.fny + k));
    V::st(P.fnz + k, rec ? o.fz : V::ld(P.fnz + k));
    V::st(P.first_set + k, rec ? V::i(1) : V::ld(P.first_set + k));
    // The new segment: reflected (mirror, total internal reflection) from the side it came
    // from, refracted from the other side; a pass goes on along the ray. (At an edge or vertex
    // the point is already inside its own triangle: mesh_surface.)
    const F side = refract ? -eps : eps;
    auto start = [&](F pc, F gc) { return madd(side, gc, pc); };
    // A pass also steps eps through the face (a ray almost in its plane would find it again).
    auto beyond = [&](F pc, F gc, F dc) { return madd(eps, dc, madd(-eps, gc, pc)); };
    V::st(P.ox + k, pass ? beyond(px, gx, dx) : (go ? start(px, gx) : V::ld(P.ox + k)));
    V::st(P.oy + k, pass ? beyond(py, gy, dy) : (go ? start(py, gy) : V::ld(P.oy + k)));
    V::st(P.oz + k, pass ? beyond(pz, gz, dz) : (go ? start(pz, gz) : V::ld(P.oz + k)));
    V::st(P.dx + k, go ? (refract ? o.tx : o.rx) : dx);
    V::st(P.dy + k, go ? (refract ? o.ty : o.ry) : dy);
    V::st(P.dz + k, go ? (refract ? o.tz : o.rz) : dz);
    V::st(P.trans + k, refract ? tr * (1.0f - o.Fr) : tr);
    V::st(P.inside + k, refract ? (ent ? gid : V::u(RTC_INVALID_GEOMETRY_ID)) : ins);
    V::st(P.end + k, leak ? V::i(static_cast<std::int32_t>(PathEnd::leak)) : V::ld(P.end + k));
    V::st(P.active + k, leak ? V::i(0) : V::ld(P.active + k));
    return V::any(slow);
  }

  /// The rest of lane k's interaction (after interact's common part) where its shading normal
  /// sent the new direction to the wrong side of the true surface: the geometric normal decides.
  [[gnu::noinline]] void interact_slow(Paths& P, const Found& f, const Surfaces& S, std::size_t k) const noexcept {
    const Optics<float> op = optics<detail::OneLane>(P, S, k);  // the same bits as the lane's
    const glm::vec3 p(S.px[k], S.py[k], S.pz[k]), d(P.dx[k], P.dy[k], P.dz[k]);
    const bool entering = op.dn < 0.0f;
    const glm::vec3 ng(S.gx[k], S.gy[k], S.gz[k]);
    const glm::vec3 ngf = entering ? ng : -ng;
    const glm::vec3 nsf(op.fx, op.fy, op.fz);
    const bool first = P.interactions[k] == 1;
    const float eps = offset_at(p.x, p.y, p.z);
    glm::vec3 o{0.0f}, nd{0.0f};
    float F = 1.0f;
    glm::vec3 r(op.rx, op.ry, op.rz);
    if (S.mirror[k]) {
      r = glm::vec3(op.ux, op.uy, op.uz);
      if (glm::dot(r, ngf) <= 0.0f) r = reflect_direction(d, ngf);
      nd = glm::normalize(r);
      o = p + eps * ngf;
    } else {
      const float ior = S.ior[k];
      const float n1 = entering ? 1.0f : ior, n2 = entering ? ior : 1.0f;
      float cos_t = op.cos_t;
      float cos_i = op.cos_i;
      F = op.Fr;
      glm::vec3 tdir{0.0f};
      bool tir = F >= 1.0f;
      if (!tir) {
        tdir = glm::vec3(op.tx, op.ty, op.tz);
        if (glm::dot(tdir, ngf) >= 0.0f) {  // the shading normal sent it back: use the true surface
          const float eta = n1 / n2;
          cos_i = -glm::dot(d, ngf);
          F = fresnel_dielectric(cos_i, n1, n2, &cos_t);
          tir = F >= 1.0f;
          if (!tir) tdir = glm::normalize(eta * d + (eta * cos_i - cos_t) * ngf);
        }
      }
      if (tir) {
        nd = r;
        if (glm::dot(nd, ngf) <= 0.0f) nd = glm::normalize(reflect_direction(d, ngf));
        o = p + eps * ngf;
      } else {
        P.trans[k] *= 1.0f - F;
        nd = tdir;
        o = p - eps * ngf;
        P.inside[k] = entering ? f.geom[k] : RTC_INVALID_GEOMETRY_ID;
      }
    }
    if (first) {
      P.fresnel[k] = F;
      P.rfx[k] = r.x, P.rfy[k] = r.y, P.rfz[k] = r.z;
      P.fpx[k] = p.x, P.fpy[k] = p.y, P.fpz[k] = p.z;
      P.fnx[k] = nsf.x, P.fny[k] = nsf.y, P.fnz[k] = nsf.z;
      P.first_set[k] = 1;
    }
    P.ox[k] = o.x, P.oy[k] = o.y, P.oz[k] = o.z;
    P.dx[k] = nd.x, P.dy[k] = nd.y, P.dz[k] = nd.z;
  }

  /// How far a new ray starts off the surface point (px, py, pz), in lanes (F a float vector)
  /// or for one point (F float): 2^-20 of its largest coordinate's magnitude plus the scene's floor.
  template <class F>
  F offset_at(F px, F py, F pz) const noexcept {
    const F ax = detail::abs_of(px), ay = detail::abs_of(py), az = detail::abs_of(pz);
    const F mxy = ax < ay ? ay : ax;
    return ((mxy < az ? az : mxy) + offset_floor_) * 0x1p-20f;
  }

  /// Undoes lane k's last interaction, a tangent entry (grazing): the ray goes on as it came.
  static void undo_touch(Paths& P, std::size_t k) noexcept {
    --P.interactions[k];
    P.dx[k] = P.bdx[k], P.dy[k] = P.bdy[k], P.dz[k] = P.bdz[k];
    P.lx[k] = P.blx[k], P.ly[k] = P.bly[k], P.lz[k] = P.blz[k];
    P.trans[k] = P.btr[k];
    P.inside[k] = RTC_INVALID_GEOMETRY_ID;
    P.grazing[k] = 0;
    if (P.interactions[k] == 0) {  // it was the first surface: there was none
      P.fresnel[k] = 0.0f;
      P.rfx[k] = P.rfy[k] = P.rfz[k] = 0.0f;
      P.fpx[k] = P.fpy[k] = P.fpz[k] = 0.0f;
      P.fnx[k] = P.fny[k] = P.fnz[k] = 0.0f;
      P.first_set[k] = 0;
    }
  }

  void trace_packet(std::span<const Ray> rays, std::span<TraceResult> out, bool whole_paths) const {
    Paths P;
    Found f;
    const std::size_t n = rays.size();
    start_packet(rays, P);
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) RTCRayHit16 rh;
    alignas(64) int valid[W];
    for (std::size_t i = 0; i < W; ++i) {  // the fields Embree only reads
      rh.ray.tnear[i] = 0.0f;
      rh.ray.time[i] = 0.0f;
      rh.ray.mask[i] = ~0u;
      rh.ray.id[i] = static_cast<unsigned>(i);
      rh.ray.flags[i] = 0;
    }
    for (;;) {
      int any = 0;
      for (std::size_t i = 0; i < W; ++i) {
        const bool a = P.active[i] != 0;
        valid[i] = a ? -1 : 0;
        any |= a;
        rh.ray.org_x[i] = P.ox[i];
        rh.ray.org_y[i] = P.oy[i];
        rh.ray.org_z[i] = P.oz[i];
        rh.ray.dir_x[i] = P.dx[i];
        rh.ray.dir_y[i] = P.dy[i];
        rh.ray.dir_z[i] = P.dz[i];
        rh.ray.tfar[i] = a ? std::numeric_limits<float>::infinity() : -1.0f;
        rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
      }
      if (!any) break;
      rtcIntersect16(valid, scene_->handle(), &ctx, &rh);
      for (std::size_t i = 0; i < W; ++i) {
        f.geom[i] = rh.hit.geomID[i], f.prim[i] = rh.hit.primID[i];
        f.t[i] = rh.ray.tfar[i], f.u[i] = rh.hit.u[i], f.v[i] = rh.hit.v[i];
        f.nx[i] = rh.hit.Ng_x[i], f.ny[i] = rh.hit.Ng_y[i], f.nz[i] = rh.hit.Ng_z[i];
      }
      step<detail::PacketLanes>(P, f, 0, W);
      // In triangle scenes the paths diverge after the coherent first segment, and Embree's
      // single-ray traversal is then faster than half-empty packets (measured in bench/bake_bench).
      if (!whole_paths) {
        for (std::size_t i = 0; i < n; ++i) continue_single(P, f, i);
        break;
      }
    }
    for (std::size_t i = 0; i < n; ++i) result(P, i, rays[i], out[i]);
  }

  Scene* scene_;
  TraceOptions options_;
  glm::dvec3 origin_{0.0};
  float offset_floor_ = 0.0f;
  double reach_ = 0.0;  ///< a little beyond the scene's bounding sphere (local coordinates)
  double far_ = 0.0;    ///< origins beyond this (max norm, local) start at the sphere: see start()
};

}  // namespace lightslab
