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
///  - Shading normals (interpolated vertex normals) are used for the refraction direction, but a
///    direction they would send to the wrong side of the true surface falls back to the geometric
///    normal.
///  - Whether a ray enters or leaves is decided by the geometric normal. A ray that leaves a
///    surface it never entered, enters a second object while inside one, or escapes to infinity
///    while inside, found the mesh open: the path ends `leak`. The exception: a ray that entered
///    at a tangent or exactly on an edge or vertex and then finds no way out only touched the
///    surface (its refracted ray left at once through the neighbouring face): the touch is undone
///    and the ray goes on as it came, so a line exactly through an edge gets the answer of one of
///    its neighbours on either side (tests/embree/hard_cases_test.cpp). A path still inside after the
///    allowed number of interactions ends `bounce_limit`. Both are counted by the bakers and never
///    stored as if they were valid.
///
/// Rays that hit nothing pass unchanged (end `miss`, outgoing = incoming).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "../core/error.hpp"
#include "../core/ray.hpp"
#include "../detail/simd.hpp"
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
/// sin^2 of the refracted angle, (n1 / n2)^2 (1 - c^2), for c = cos_i in [0, 1] and eta = n1 / n2;
/// 1 or more past the critical angle. Shared by fresnel_dielectric and the tracer's lanes.
inline float sin2_refracted(float c, float eta) noexcept {
  const float k = madd(-c, c, 1.0f);
  return eta * eta * (k > 0.0f ? k : 0.0f);
}
/// The unpolarized reflectance (rs^2 + rp^2) / 2 from cos_i (in [0, 1]) and cos_t (>= 0).
inline float fresnel_from_cosines(float cos_i, float cos_t, float n1, float n2) noexcept {
  const float rs = madd(n1, cos_i, -(n2 * cos_t)) / madd(n1, cos_i, n2 * cos_t);
  const float rp = madd(n2, cos_i, -(n1 * cos_t)) / madd(n2, cos_i, n1 * cos_t);
  return 0.5f * madd(rs, rs, rp * rp);
}
}  // namespace detail

/// Unpolarized Fresnel reflectance of a dielectric interface for a ray arriving at cos_i (> 0)
/// from index n1 into index n2; 1 past the critical angle. Also gives cos of the refracted angle.
inline float fresnel_dielectric(float cos_i, float n1, float n2, float* cos_t_out = nullptr) noexcept {
  cos_i = std::clamp(cos_i, 0.0f, 1.0f);
  const float sin2_t = detail::sin2_refracted(cos_i, n1 / n2);
  if (sin2_t >= 1.0f) {
    if (cos_t_out) *cos_t_out = 0.0f;
    return 1.0f;
  }
  const float cos_t = std::sqrt(1.0f - sin2_t);
  if (cos_t_out) *cos_t_out = cos_t;
  return detail::fresnel_from_cosines(cos_i, cos_t, n1, n2);
}

/// Mirror direction of d about the unit normal n.
inline glm::vec3 reflect_direction(const glm::vec3& d, const glm::vec3& n) noexcept {
  return d - 2.0f * glm::dot(d, n) * n;
}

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
    State s;
    if (!start(ray, s)) return s.result;
    continue_single(s);
    return s.result;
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
    }
  }

 private:
  struct State {
    TraceResult result;
    glm::vec3 o{0.0f}, d{0.0f};  // local
    glm::vec3 last_point{0.0f};  // local
    std::uint32_t inside = RTC_INVALID_GEOMETRY_ID;
    bool active = false;
    bool grazing_entry = false;  // the last interaction entered a surface at a tangent
    // The path as it was before that tangent entry, to undo it (see begin_step()).
    struct {
      glm::vec3 d{0.0f}, last_point{0.0f};
      float transmittance = 1.0f;
    } before_touch;
  };

  bool start(const Ray& ray, State& s) const {
    s.result.out = ray;
    s.result.end = PathEnd::miss;
    glm::vec3 d = ray.direction;
    const float m = std::max({std::abs(d.x), std::abs(d.y), std::abs(d.z)});
    if (!all_finite(ray.origin) || !all_finite(d) || !(m > 0.0f)) {
      s.active = false;
      return false;
    }
    // A direction of denormal or huge length (whose square underflows or overflows) is scaled
    // by a power of two first: exactly the same unit direction as its rescaled self.
    if (!(m >= 0x1p-60f && m <= 0x1p60f)) d = pow2_scaled(d);
    s.d = d / glm::length(d);
    glm::dvec3 o = glm::dvec3(ray.origin) - origin_;
    if (std::max({std::abs(o.x), std::abs(o.y), std::abs(o.z)}) > far_) {
      // Far from the scene (Embree takes origins up to 1.8e18 only, and resolves the hit's t to
      // about |o| epsilon): start at the ray's point just outside the scene's bounding sphere,
      // found in double from the closest approach to its centre; a ray that points away or passes
      // the sphere by is a miss. (The line is then known to about |o| 2^-52.)
      const glm::dvec3 dd(s.d);
      const double tc = -glm::dot(o, dd);
      const glm::dvec3 pc = o + tc * dd;
      if (!(tc > 0.0) || !(glm::dot(pc, pc) < reach_ * reach_)) {
        s.active = false;
        return false;
      }
      o = pc - std::sqrt(reach_ * reach_ - glm::dot(pc, pc)) * dd;
    }
    s.o = glm::vec3(o);
    s.active = true;
    return true;
  }

  /// Follows a path one ray at a time (rtcIntersect1) until it ends.
  void continue_single(State& s) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    Hit h;
    while (s.active) {
      RTCRayHit rh;
      rh.ray.org_x = s.o.x;
      rh.ray.org_y = s.o.y;
      rh.ray.org_z = s.o.z;
      rh.ray.dir_x = s.d.x;
      rh.ray.dir_y = s.d.y;
      rh.ray.dir_z = s.d.z;
      rh.ray.tnear = 0.0f;
      rh.ray.tfar = std::numeric_limits<float>::infinity();
      rh.ray.time = 0.0f;
      rh.ray.mask = ~0u;
      rh.ray.id = 0;
      rh.ray.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene_->handle(), &ctx, &rh);
      if (begin_step(s, rh.hit.geomID, rh.ray.tfar, rh.hit.primID, rh.hit.u, rh.hit.v,
                     glm::vec3(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z), h))
        interact(&h, 1);
    }
  }

  glm::vec3 to_world(const glm::vec3& p) const noexcept { return glm::vec3(glm::dvec3(p) + origin_); }

  float offset(const glm::vec3& p) const noexcept {
    const float m = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)});
    return (m + offset_floor_) * 0x1p-20f;
  }

  void finish(State& s, PathEnd end) const {
    s.active = false;
    s.result.end = end;
    if (end != PathEnd::miss) {  // a miss keeps the incoming ray
      s.result.out.origin = to_world(s.last_point);
      s.result.out.direction = s.d;
    }
  }

  /// One surface interaction between the phases of a segment's outcome (begin_step, interact).
  struct Hit {
    State* s = nullptr;
    const detail::SceneGeometry* g = nullptr;
    unsigned geom_id = 0;
    bool on_edge = false;         // mesh: within edge_barycentric of an edge or vertex
    float t = 0.0f;               // Embree's hit distance
    glm::vec3 embree_ng{0.0f};    // Embree's geometric normal (sphere: its fallback)
    glm::vec3 p{0.0f}, ng{0.0f}, ns{0.0f};  // the point, the outward geometric and shading normals
  };

  /// The first phase of a segment's outcome (the hit or miss of the ray (s.o, s.d)): counts the
  /// segment, ends the path at a miss or at the interaction limit (false), else fills h with
  /// the surface: a mesh's point and normals here, a sphere's by refine_spheres.
  bool begin_step(State& s, unsigned geom_id, float t, unsigned prim, float u, float v, const glm::vec3& embree_ng,
                  Hit& h) const {
    if (s.result.segments < 0xFFFF) ++s.result.segments;
    if (geom_id == RTC_INVALID_GEOMETRY_ID) {
      if (s.inside != RTC_INVALID_GEOMETRY_ID) {
        // Entered at a tangent or exactly on an edge or vertex (a silhouette, or a face's rim
        // where the refracted ray leaves at once through the neighbouring face, beyond the
        // offset) and found no way out: the ray only touched the surface, so the touch is undone
        // and the path goes on as it came (a miss, when it was the first interaction). Otherwise
        // the mesh is open.
        if (!s.grazing_entry) {
          finish(s, PathEnd::leak);
          return false;
        }
        undo_touch(s);
        finish(s, s.result.interactions == 0 ? PathEnd::miss : PathEnd::exit);
      } else
        finish(s, s.result.interactions == 0 ? PathEnd::miss : PathEnd::exit);
      return false;
    }
    if (s.result.interactions >= options_.max_interactions || s.result.segments > 2 * options_.max_interactions + 64) {
      finish(s, PathEnd::bounce_limit);
      return false;
    }
    const detail::SceneGeometry& g = scene_->geometry(geom_id);
    h.s = &s;
    h.g = &g;
    h.geom_id = geom_id;
    h.t = t;
    h.embree_ng = embree_ng;
    h.on_edge = false;
    if (g.shape == detail::SceneGeometry::Shape::sphere) return true;  // refine_spheres
    const glm::vec4 plane = g.planes[prim];
    h.ng = glm::vec3(plane);
    // The float t puts the point slightly off the plane: project it back (one Newton step).
    h.p = s.o + t * s.d;
    h.p -= (glm::dot(h.p, h.ng) + plane.w) * h.ng;
    if (!g.normals.empty()) {
      const auto& tri = g.triangles[prim];
      glm::vec3 ns = (1.0f - u - v) * g.normals[tri[0]] + u * g.normals[tri[1]] + v * g.normals[tri[2]];
      const float ls = glm::length(ns);
      ns = ls > 0.0f ? ns / ls : h.ng;
      if (glm::dot(ns, h.ng) <= 0.0f) ns = h.ng;
      h.ns = ns;
    } else {
      h.ns = h.ng;
    }
    h.on_edge = std::min({u, v, 1.0f - u - v}) < edge_barycentric;
    return true;
  }

  /// Embree hands a sphere's t back in float: the points of the hits on spheres are refined in
  /// double and put on their spheres, lane by lane in loops that vectorize.
  static void refine_spheres(Hit* h, std::size_t n) noexcept {
    constexpr std::size_t W = packet_size;
    std::size_t at[W], m = 0;
    for (std::size_t k = 0; k < n; ++k)
      if (h[k].g->shape == detail::SceneGeometry::Shape::sphere) at[m++] = k;
    if (m == 0) return;
    struct {
      double x[W], y[W], z[W], cx[W], cy[W], cz[W], r[W], len[W];
    } a;
    for (std::size_t i = 0; i < m; ++i) {
      const Hit& hi = h[at[i]];
      const glm::vec3 &o = hi.s->o, &d = hi.s->d;
      a.cx[i] = hi.g->center.x, a.cy[i] = hi.g->center.y, a.cz[i] = hi.g->center.z, a.r[i] = hi.g->radius;
      const double t = hi.t;
      a.x[i] = detail::madd(t, double(d.x), double(o.x)) - a.cx[i];  // relative to the centre
      a.y[i] = detail::madd(t, double(d.y), double(o.y)) - a.cy[i];
      a.z[i] = detail::madd(t, double(d.z), double(o.z)) - a.cz[i];
    }
    for (std::size_t i = 0; i < m; ++i) a.len[i] = detail::madd(a.z[i], a.z[i], detail::madd(a.y[i], a.y[i], a.x[i] * a.x[i]));
    detail::sqrt_lanes(a.len, m);
    for (std::size_t i = 0; i < m; ++i) {
      const double l = a.len[i] > 0.0 ? a.len[i] : 1.0;
      a.x[i] /= l, a.y[i] /= l, a.z[i] /= l;
    }
    for (std::size_t i = 0; i < m; ++i) {
      Hit& hi = h[at[i]];
      glm::dvec3 nd(a.x[i], a.y[i], a.z[i]);
      if (!(a.len[i] > 0.0)) nd = glm::dvec3(glm::normalize(hi.embree_ng));  // the centre itself
      hi.ng = glm::vec3(nd);  // outward
      hi.ns = hi.ng;
      hi.p = glm::vec3(detail::madd(a.r[i], nd.x, a.cx[i]), detail::madd(a.r[i], nd.y, a.cy[i]),
                       detail::madd(a.r[i], nd.z, a.cz[i]));
    }
  }

  /// The refraction and reflection arithmetic of up to packet_size interactions, lane by lane in
  /// loops that vectorize (through detail::madd and sqrt_lanes, so that a lane's results are the
  /// same bits in a packet as alone): the normals facing the ray, the first-surface mirror
  /// direction, the exact Fresnel reflectance (fresnel_dielectric's formulas) and the refracted
  /// direction.
  struct Lanes {
    static constexpr std::size_t W = packet_size;
    // in: the unit ray direction, the outward geometric and shading normals, the index of refraction
    float dx[W], dy[W], dz[W], gx[W], gy[W], gz[W], sx[W], sy[W], sz[W], ior[W];
    // out: dot(d, ng); the shading normal facing the ray (the geometric one where the shading
    // normal faces away); normalize(reflect(d, nsf)); -dot(d, nsf); F; cos of the refracted
    // angle (0 past the critical angle); the refracted direction (where F < 1)
    float dn[W], fx[W], fy[W], fz[W], rx[W], ry[W], rz[W], cos_i[W], F[W], cos_t[W], tx[W], ty[W], tz[W];
    // between the loops
    float rl[W], ct[W], tl[W], eta[W], n1[W], n2[W], ci[W];

    void compute(std::size_t n) noexcept {
      using detail::madd;
      for (std::size_t i = 0; i < n; ++i) {
        const float d0 = dx[i], d1 = dy[i], d2 = dz[i];
        const float ndot = madd(d2, gz[i], madd(d1, gy[i], d0 * gx[i]));
        dn[i] = ndot;
        const bool ent = ndot < 0.0f;
        const float gf0 = ent ? gx[i] : -gx[i], gf1 = ent ? gy[i] : -gy[i], gf2 = ent ? gz[i] : -gz[i];
        float f0 = ent ? sx[i] : -sx[i], f1 = ent ? sy[i] : -sy[i], f2 = ent ? sz[i] : -sz[i];
        const bool away = madd(f2, d2, madd(f1, d1, f0 * d0)) >= 0.0f;
        f0 = away ? gf0 : f0, f1 = away ? gf1 : f1, f2 = away ? gf2 : f2;
        fx[i] = f0, fy[i] = f1, fz[i] = f2;
        const float dd = madd(d2, f2, madd(d1, f1, d0 * f0));
        const float two = 2.0f * dd;
        const float r0 = madd(-two, f0, d0), r1 = madd(-two, f1, d1), r2 = madd(-two, f2, d2);
        rx[i] = r0, ry[i] = r1, rz[i] = r2;
        rl[i] = madd(r2, r2, madd(r1, r1, r0 * r0));
        cos_i[i] = -dd;
        const float c = -dd < 0.0f ? 0.0f : (-dd > 1.0f ? 1.0f : -dd);
        ci[i] = c;
        const float a = ent ? 1.0f : ior[i], b = ent ? ior[i] : 1.0f;
        n1[i] = a, n2[i] = b;
        const float e = a / b;
        eta[i] = e;
        const float sin2_t = detail::sin2_refracted(c, e);
        ct[i] = sin2_t >= 1.0f ? 0.0f : 1.0f - sin2_t;
        F[i] = sin2_t >= 1.0f ? 1.0f : 0.0f;  // 1: past the critical angle
      }
      detail::sqrt_lanes(rl, n);
      detail::sqrt_lanes(ct, n);
      for (std::size_t i = 0; i < n; ++i) {
        const float inv = 1.0f / rl[i];
        rx[i] *= inv, ry[i] *= inv, rz[i] *= inv;
        const float t = ct[i];
        // detail::fresnel_from_cosines written out: calling it here made the sphere's bake 8% slower
        // (GCC 12, the same bits)
        const float c = ci[i], a = n1[i], b = n2[i];
        const float rs = madd(a, c, -(b * t)) / madd(a, c, b * t);
        const float rp = madd(b, c, -(a * t)) / madd(b, c, a * t);
        F[i] = F[i] >= 1.0f ? 1.0f : 0.5f * madd(rs, rs, rp * rp);
        cos_t[i] = t;
        const float e = eta[i], k = madd(e, cos_i[i], -t);
        const float t0 = madd(k, fx[i], e * dx[i]), t1 = madd(k, fy[i], e * dy[i]), t2 = madd(k, fz[i], e * dz[i]);
        tx[i] = t0, ty[i] = t1, tz[i] = t2;
        tl[i] = madd(t2, t2, madd(t1, t1, t0 * t0));
      }
      detail::sqrt_lanes(tl, n);
      for (std::size_t i = 0; i < n; ++i) {
        const float inv = 1.0f / tl[i];
        tx[i] *= inv, ty[i] *= inv, tz[i] *= inv;
      }
    }
  };

  /// The rest of n segments' outcomes (after begin_step): spheres refined, the arithmetic of the
  /// interactions lane by lane (Lanes), then each path's bookkeeping (apply).
  void interact(Hit* h, std::size_t n) const {
    refine_spheres(h, n);
    Lanes L;
    for (std::size_t k = 0; k < n; ++k) {
      const glm::vec3& d = h[k].s->d;
      L.dx[k] = d.x, L.dy[k] = d.y, L.dz[k] = d.z;
      L.gx[k] = h[k].ng.x, L.gy[k] = h[k].ng.y, L.gz[k] = h[k].ng.z;
      L.sx[k] = h[k].ns.x, L.sy[k] = h[k].ns.y, L.sz[k] = h[k].ns.z;
      L.ior[k] = h[k].g->material.ior[options_.channel];
    }
    L.compute(n);
    for (std::size_t k = 0; k < n; ++k) apply(h[k], L, k);
  }

  /// One interaction's bookkeeping, from its lane k of L.
  void apply(const Hit& h, const Lanes& L, std::size_t k) const {
    State& s = *h.s;
    const detail::SceneGeometry& g = *h.g;
    const glm::vec3 p = h.p;
    const float dn = L.dn[k];
    const bool entering = dn < 0.0f;
    // Normals facing the incoming ray.
    const glm::vec3 ngf = entering ? h.ng : -h.ng;
    const glm::vec3 nsf(L.fx[k], L.fy[k], L.fz[k]);

    const bool first = s.result.interactions == 0;
    const bool touch = std::abs(dn) < grazing_cos || h.on_edge;
    const float eps = offset(p);
    const unsigned geom_id = h.geom_id;
    if (!g.material.is_mirror() && touch && (entering ? s.inside != RTC_INVALID_GEOMETRY_ID : s.inside != geom_id)) {
      // A tangent touch at a silhouette edge or vertex, seen from the side the ray is already on
      // (e.g. the back face below a rim vertex): the ray passes the point unchanged.
      s.o = p + eps * s.d;
      return;
    }
    s.grazing_entry = entering && touch;
    if (s.grazing_entry) s.before_touch = {s.d, s.last_point, s.result.transmittance};
    ++s.result.interactions;
    s.last_point = p;

    if (g.material.is_mirror()) {
      glm::vec3 r = reflect_direction(s.d, nsf);
      if (glm::dot(r, ngf) <= 0.0f) r = reflect_direction(s.d, ngf);
      if (first) record_first(s, p, nsf, 1.0f, r);
      s.d = glm::normalize(r);
      s.o = p + eps * ngf;
      return;
    }

    // Dielectric. Consistency of the inside/outside state with the surface's orientation.
    if (entering ? s.inside != RTC_INVALID_GEOMETRY_ID : s.inside != geom_id) {
      finish(s, PathEnd::leak);
      return;
    }
    const float ior = g.material.ior[options_.channel];
    const float n1 = entering ? 1.0f : ior, n2 = entering ? ior : 1.0f;
    const glm::vec3 r(L.rx[k], L.ry[k], L.rz[k]);
    float cos_t = L.cos_t[k];
    float cos_i = L.cos_i[k];
    float F = L.F[k];
    glm::vec3 tdir{0.0f};
    bool tir = F >= 1.0f;
    if (!tir) {
      tdir = glm::vec3(L.tx[k], L.ty[k], L.tz[k]);
      if (glm::dot(tdir, ngf) >= 0.0f) {  // the shading normal sent it back: use the true surface
        const float eta = n1 / n2;
        cos_i = -glm::dot(s.d, ngf);
        F = fresnel_dielectric(cos_i, n1, n2, &cos_t);
        tir = F >= 1.0f;
        if (!tir) tdir = glm::normalize(eta * s.d + (eta * cos_i - cos_t) * ngf);
      }
    }
    if (first) record_first(s, p, nsf, F, r);
    if (tir) {
      glm::vec3 rr = r;
      if (glm::dot(rr, ngf) <= 0.0f) rr = glm::normalize(reflect_direction(s.d, ngf));
      s.d = rr;
      s.o = p + eps * ngf;
      return;
    }
    s.result.transmittance *= 1.0f - F;
    s.d = tdir;
    s.o = p - eps * ngf;
    s.inside = entering ? geom_id : RTC_INVALID_GEOMETRY_ID;
  }

  /// Undoes the last interaction, a tangent entry (grazing_entry): the ray goes on as it came.
  static void undo_touch(State& s) noexcept {
    --s.result.interactions;
    s.d = s.before_touch.d;
    s.last_point = s.before_touch.last_point;
    s.result.transmittance = s.before_touch.transmittance;
    s.inside = RTC_INVALID_GEOMETRY_ID;
    s.grazing_entry = false;
    if (s.result.interactions == 0) {  // it was the first surface: there was none
      s.result.fresnel = 0.0f;
      s.result.reflected = glm::vec3(0.0f);
      s.result.first_point = glm::vec3(0.0f);
      s.result.first_normal = glm::vec3(0.0f);
    }
  }

  void record_first(State& s, const glm::vec3& p, const glm::vec3& n, float F, const glm::vec3& r) const {
    s.result.fresnel = F;
    s.result.reflected = r;
    s.result.first_point = to_world(p);
    s.result.first_normal = n;
  }

  void trace_packet(std::span<const Ray> rays, std::span<TraceResult> out, bool whole_paths) const {
    std::array<State, packet_size> st;
    const std::size_t n = rays.size();
    for (std::size_t i = 0; i < n; ++i) start(rays[i], st[i]);
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) RTCRayHit16 rh;
    alignas(64) int valid[packet_size];
    std::array<Hit, packet_size> hits;  // the round's interactions (begin_step fills each it counts)
    for (std::size_t i = 0; i < packet_size; ++i) {  // the fields Embree only reads
      rh.ray.tnear[i] = 0.0f;
      rh.ray.time[i] = 0.0f;
      rh.ray.mask[i] = ~0u;
      rh.ray.id[i] = static_cast<unsigned>(i);
      rh.ray.flags[i] = 0;
    }
    for (;;) {
      bool any = false;
      for (std::size_t i = 0; i < packet_size; ++i) {
        const bool a = i < n && st[i].active;
        valid[i] = a ? -1 : 0;
        any |= a;
        const State& s = st[i];
        rh.ray.org_x[i] = a ? s.o.x : 0.0f;
        rh.ray.org_y[i] = a ? s.o.y : 0.0f;
        rh.ray.org_z[i] = a ? s.o.z : 0.0f;
        rh.ray.dir_x[i] = a ? s.d.x : 0.0f;
        rh.ray.dir_y[i] = a ? s.d.y : 0.0f;
        rh.ray.dir_z[i] = a ? s.d.z : 1.0f;
        rh.ray.tfar[i] = a ? std::numeric_limits<float>::infinity() : -1.0f;
        rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
      }
      if (!any) break;
      rtcIntersect16(valid, scene_->handle(), &ctx, &rh);
      std::size_t nh = 0;
      for (std::size_t i = 0; i < n; ++i) {
        if (!valid[i]) continue;
        nh += begin_step(st[i], rh.hit.geomID[i], rh.ray.tfar[i], rh.hit.primID[i], rh.hit.u[i], rh.hit.v[i],
                         glm::vec3(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]), hits[nh]);
      }
      interact(hits.data(), nh);
      // In triangle scenes the paths diverge after the coherent first segment, and Embree's
      // single-ray traversal is then faster than half-empty packets (measured in bench/bake_bench).
      if (!whole_paths) {
        for (std::size_t i = 0; i < n; ++i) continue_single(st[i]);
        break;
      }
    }
    for (std::size_t i = 0; i < n; ++i) out[i] = st[i].result;
  }

  Scene* scene_;
  TraceOptions options_;
  glm::dvec3 origin_{0.0};
  float offset_floor_ = 0.0f;
  double reach_ = 0.0;  ///< a little beyond the scene's bounding sphere (local coordinates)
  double far_ = 0.0;    ///< origins beyond this (max norm, local) start at the sphere: see start()
};

}  // namespace lightslab
