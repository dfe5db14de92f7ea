// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Surroundings: the near-field scene around a glass or mirror object (a room, a wall
/// and a floor, other objects), diffusely lit, in its own Embree scene. It is what an
/// illumination light field is captured from (bake/capture.hpp) and what the direct reference
/// sees along the rays that leave the object (`SurroundingsRadiance`, bake/reference.hpp).
///
/// Geometry: textured quads (a rectangle given by a corner and two edge vectors, texture
/// coordinates (0,0) at the corner and `uv_scale` at the opposite one, repeating) and triangle
/// meshes of one albedo. Shading is Lambertian and two-sided (the side a ray arrives from):
///     L = albedo(uv) * (ambient + sum over lights of E_k * max(0, n . l_k) * V_k),
/// with directional lights (E = intensity) and point lights (E = intensity / r^2), and V_k = 0
/// where another surface of the surroundings shadows the light (an occlusion ray). The glass
/// object casts no shadow and no caustic here, in the captured field and in the reference alike.
/// A ray that hits nothing sees the `background` callable's radiance along its direction (an
/// environment map seen through a window or over a wall).
///
/// Textures are linear RGB images in memory (core/texture.hpp; io/image.hpp's `read_texture`
/// reads one from a file), sampled bilinearly with wrap-around.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "../core/error.hpp"
#include "../core/mesh.hpp"
#include "../core/ray.hpp"
#include "../core/texture.hpp"
#include "../detail/env_map.hpp"
#include "embree.hpp"

namespace lightslab {

/// A diffuse surface: albedo = texture(uv) * tint.
struct Diffuse {
  std::shared_ptr<const Texture> texture;  ///< null: white
  glm::vec3 tint{1.0f};
  glm::vec2 uv_scale{1.0f};  ///< quads: texture repeats over the rectangle
};

struct Light {
  enum class Kind : std::uint8_t { directional, point };
  Kind kind = Kind::directional;
  glm::vec3 vector{0.0f, 1.0f, 0.0f};  ///< directional: towards the light; point: its position
  glm::vec3 intensity{1.0f};
  static Light directional(const glm::vec3& towards, const glm::vec3& irradiance) {
    return {Kind::directional, glm::normalize(towards), irradiance};
  }
  static Light point(const glm::vec3& position, const glm::vec3& intensity) { return {Kind::point, position, intensity}; }
};

/// What a ray sees in the surroundings.
struct SurroundingsHit {
  bool hit = false;
  float distance = 0.0f;
  glm::vec3 radiance{0.0f};  ///< zero for a miss (the caller adds the background)
};

class Surroundings {
 public:
  explicit Surroundings(EmbreeDevice device = EmbreeDevice{}) : device_(std::move(device)) {}
  Surroundings(const Surroundings&) = delete;
  Surroundings& operator=(const Surroundings&) = delete;
  Surroundings(Surroundings&& o) noexcept { swap(o); }
  Surroundings& operator=(Surroundings&& o) noexcept {
    Surroundings t(std::move(o));
    swap(t);
    return *this;
  }
  ~Surroundings() {
    if (scene_) rtcReleaseScene(scene_);
  }

  /// A textured rectangle: corner + a edge_u + b edge_v for a, b in [0, 1]. Returns its id.
  /// @throws Error when the edges are not finite or are parallel, or the scene is committed.
  std::uint32_t add_quad(const glm::vec3& corner, const glm::vec3& edge_u, const glm::vec3& edge_v, Diffuse material,
                         std::string name = "quad") {
    require_open("add a quad");
    const glm::vec3 n = glm::cross(edge_u, edge_v);
    if (!finite(corner) || !finite(edge_u) || !finite(edge_v) || !(glm::length(n) > 0.0f))
      throw Error("Surroundings: quad '" + name + "' needs a finite corner and two non-parallel finite edges");
    Object o;
    o.name = std::move(name);
    o.material = std::move(material);
    o.positions = {corner, corner + edge_u, corner + edge_u + edge_v, corner + edge_v};
    o.uvs = {{0, 0}, {o.material.uv_scale.x, 0}, o.material.uv_scale, {0, o.material.uv_scale.y}};
    o.triangles = {{0u, 1u, 2u}, {0u, 2u, 3u}};
    objects_.push_back(std::move(o));
    return static_cast<std::uint32_t>(objects_.size() - 1);
  }

  /// The inside of an axis-aligned box (a room): five or six inward quads, each with its
  /// material (order -X, +X, -Y (floor), +Y (ceiling), -Z, +Z); a null entry leaves that side
  /// open. Returns the id of the first quad added.
  std::uint32_t add_room(const Bounds3& box, const std::array<const Diffuse*, 6>& sides) {
    const glm::vec3 lo = box.min, hi = box.max, e = hi - lo;
    if (!(e.x > 0.0f && e.y > 0.0f && e.z > 0.0f)) throw Error("Surroundings: the room's box is empty");
    const auto first = static_cast<std::uint32_t>(objects_.size());
    const glm::vec3 X(e.x, 0, 0), Y(0, e.y, 0), Z(0, 0, e.z);
    if (sides[0]) add_quad(lo + Z, -Z, Y, *sides[0], "wall -x");                  // x = lo, facing +x
    if (sides[1]) add_quad(glm::vec3(hi.x, lo.y, lo.z), Z, Y, *sides[1], "wall +x");
    if (sides[2]) add_quad(lo + Z, X, -Z, *sides[2], "floor");                      // y = lo, facing +y
    if (sides[3]) add_quad(glm::vec3(lo.x, hi.y, lo.z), X, Z, *sides[3], "ceiling");
    if (sides[4]) add_quad(lo, X, Y, *sides[4], "wall -z");                          // z = lo, facing +z
    if (sides[5]) add_quad(glm::vec3(hi.x, lo.y, hi.z), -X, Y, *sides[5], "wall +z");
    return first;
  }

  /// A triangle mesh of one albedo (the texture's mean is not taken: meshes carry no texture
  /// coordinates, so the texture is ignored and `tint` is the albedo), transformed.
  std::uint32_t add(const TriangleMesh& mesh, Diffuse material, const glm::mat4& transform = glm::mat4(1.0f)) {
    require_open("add a mesh");
    mesh.validate();
    Object o;
    o.name = mesh.name;
    material.texture.reset();
    o.material = std::move(material);
    for (const auto& p : mesh.positions) o.positions.push_back(glm::vec3(transform * glm::vec4(p, 1.0f)));
    o.uvs.assign(o.positions.size(), glm::vec2(0.0f));
    o.triangles = mesh.triangles;
    objects_.push_back(std::move(o));
    return static_cast<std::uint32_t>(objects_.size() - 1);
  }

  void add_light(const Light& l) {
    if (!finite(l.vector) || !finite(l.intensity)) throw Error("Surroundings: a light is not finite");
    lights_.push_back(l);
  }
  void set_ambient(const glm::vec3& a) { ambient_ = a; }
  /// Shadows from the lights (default on).
  void set_shadows(bool on) { shadows_ = on; }

  const std::vector<Light>& lights() const noexcept { return lights_; }
  std::size_t object_count() const noexcept { return objects_.size(); }
  const Bounds3& bounds() const noexcept { return bounds_; }

  /// Builds the Embree scene (idempotent). @throws Error when it is empty or Embree fails.
  void commit() {
    if (scene_) return;
    if (objects_.empty()) throw Error("Surroundings: nothing to trace (no surfaces were added)");
    RTCScene scene = rtcNewScene(device_.get());
    device_.check("rtcNewScene");
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    for (auto& o : objects_) {
      for (const auto& p : o.positions) bounds_.extend(p);
      o.planes.clear();
      for (const auto& t : o.triangles) {
        const glm::vec3 n = glm::cross(o.positions[t[1]] - o.positions[t[0]], o.positions[t[2]] - o.positions[t[0]]);
        const float l = glm::length(n);
        o.planes.push_back(l > 0.0f ? n / l : glm::vec3(0, 0, 1));
      }
      RTCGeometry g = rtcNewGeometry(device_.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                             3 * sizeof(float), o.positions.size()));
      auto* ib = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                     3 * sizeof(std::uint32_t), o.triangles.size()));
      if (!vb || !ib) {
        rtcReleaseGeometry(g);
        rtcReleaseScene(scene);
        device_.check("rtcSetNewGeometryBuffer");
        throw Error("Embree: rtcSetNewGeometryBuffer failed for '" + o.name + "'");
      }
      for (std::size_t i = 0; i < o.positions.size(); ++i)
        for (int c = 0; c < 3; ++c) vb[3 * i + c] = o.positions[i][c];
      for (std::size_t i = 0; i < o.triangles.size(); ++i)
        for (int c = 0; c < 3; ++c) ib[3 * i + c] = o.triangles[i][c];
      rtcCommitGeometry(g);
      rtcAttachGeometry(scene, g);
      rtcReleaseGeometry(g);
    }
    rtcCommitScene(scene);
    device_.check("rtcCommitScene");
    scene_ = scene;
    const glm::vec3 ext = bounds_.max - bounds_.min;
    offset_floor_ = std::max({ext.x, ext.y, ext.z}) * 1e-3f;
  }
  bool committed() const noexcept { return scene_ != nullptr; }

  /// What the ray (origin, direction of any length) sees first, lit. A ray with NaN, infinity or
  /// a zero direction sees nothing. Directions of denormal to FLT_MAX length are normalized
  /// (scaled by a power of two first), and an origin beyond 2^56 (Embree takes origins up to
  /// 1.8e18 only) starts at the ray's point on the surroundings' bounding sphere, found in double
  /// (a ray that passes it by sees nothing); the distance still counts from the ray's origin.
  /// @pre committed()
  SurroundingsHit trace(const Ray& ray) const noexcept {
    SurroundingsHit out;
    Start s;
    if (!start_of(ray, s)) return out;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh{};
    rh.ray.org_x = s.org.x;
    rh.ray.org_y = s.org.y;
    rh.ray.org_z = s.org.z;
    rh.ray.dir_x = s.d.x;
    rh.ray.dir_y = s.d.y;
    rh.ray.dir_z = s.d.z;
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.mask = ~0u;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
    const Surface f = surface(s, rh.hit.geomID, rh.hit.primID, rh.hit.u, rh.hit.v, rh.ray.tfar);
    glm::vec3 E = ambient_;
    for (const Light& l : lights_) {
      const LightTerm t = light_term(l, f);
      if (t.lit && !(shadows_ && occluded(f.start, t.towards, t.dist))) E += t.irradiance;
    }
    out.hit = true;
    out.distance = s.skipped + rh.ray.tfar;
    out.radiance = f.albedo * E;
    return out;
  }

  /// The rays traced in packets of 16 (rtcIntersect16 and, for each light's shadows,
  /// rtcOccluded16), with the per-ray call's preparation and shading: out[i] is trace(rays[i])
  /// wherever Embree's packet kernels find the hit the single-ray kernel finds, bit for bit (the
  /// two may differ in the last bits of a hit's distance and barycentrics, or in which of two
  /// triangles an edge's hit belongs to). The results are deterministic: a ray's result depends
  /// on it and on the other rays of its packet only (the packets are the batch's 16 at a time).
  /// @pre committed(), out.size() == rays.size()
  void trace(std::span<const Ray> rays, std::span<SurroundingsHit> out) const {
    if (out.size() != rays.size()) throw Error("Surroundings::trace: output size differs from input size");
    RTCIntersectContext coherent;  // a capture's row, a lobe, a band of pixels: rays of one bundle
    rtcInitIntersectContext(&coherent);
    coherent.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) RTCRayHit16 rh;
    alignas(64) RTCRay16 sh;
    alignas(64) int valid[W], lit[W];
    Start st[W];
    Surface f[W];
    glm::vec3 E[W];
    for (std::size_t i = 0; i < W; ++i) {  // the fields Embree only reads
      rh.ray.tnear[i] = sh.tnear[i] = 0.0f;
      rh.ray.time[i] = sh.time[i] = 0.0f;
      rh.ray.mask[i] = sh.mask[i] = ~0u;
      rh.ray.id[i] = sh.id[i] = static_cast<unsigned>(i);
      rh.ray.flags[i] = sh.flags[i] = 0;
    }
    for (std::size_t b = 0; b < rays.size(); b += W) {
      const std::size_t n = std::min(W, rays.size() - b);
      int any = 0;
      for (std::size_t i = 0; i < W; ++i) {
        if (i < n) out[b + i] = SurroundingsHit{};
        const bool go = i < n && start_of(rays[b + i], st[i]);
        if (!go) st[i] = Start{};
        valid[i] = go ? -1 : 0;
        any |= go;
        rh.ray.org_x[i] = st[i].org.x;
        rh.ray.org_y[i] = st[i].org.y;
        rh.ray.org_z[i] = st[i].org.z;
        rh.ray.dir_x[i] = st[i].d.x;
        rh.ray.dir_y[i] = st[i].d.y;
        rh.ray.dir_z[i] = st[i].d.z;
        rh.ray.tfar[i] = go ? std::numeric_limits<float>::infinity() : -1.0f;
        rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
      }
      if (!any) continue;
      rtcIntersect16(valid, scene_, &coherent, &rh);
      int hits = 0;
      for (std::size_t i = 0; i < W; ++i) {
        valid[i] = valid[i] && rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID ? -1 : 0;
        if (!valid[i]) continue;
        ++hits;
        f[i] = surface(st[i], rh.hit.geomID[i], rh.hit.primID[i], rh.hit.u[i], rh.hit.v[i], rh.ray.tfar[i]);
        E[i] = ambient_;
      }
      if (!hits) continue;
      for (const Light& l : lights_) {  // in the per-ray call's order: the same sums
        LightTerm t[W];
        int shadowed = 0;
        for (std::size_t i = 0; i < W; ++i) {
          lit[i] = 0;
          if (!valid[i]) continue;
          t[i] = light_term(l, f[i]);
          if (!t[i].lit) continue;
          lit[i] = -1;
          if (!shadows_) continue;
          ++shadowed;
          sh.org_x[i] = f[i].start.x;
          sh.org_y[i] = f[i].start.y;
          sh.org_z[i] = f[i].start.z;
          sh.dir_x[i] = t[i].towards.x;
          sh.dir_y[i] = t[i].towards.y;
          sh.dir_z[i] = t[i].towards.z;
          sh.tfar[i] = shadow_length(t[i].dist);
        }
        if (shadowed) rtcOccluded16(lit, scene_, &coherent, &sh);
        for (std::size_t i = 0; i < W; ++i)
          if (lit[i] && !(shadows_ && sh.tfar[i] < 0.0f)) E[i] += t[i].irradiance;
      }
      for (std::size_t i = 0; i < n; ++i) {
        if (!valid[i]) continue;
        out[b + i].hit = true;
        out[b + i].distance = st[i].skipped + rh.ray.tfar[i];
        out[b + i].radiance = f[i].albedo * E[i];
      }
    }
  }

 private:
  static constexpr std::size_t W = 16;  ///< rays per packet

  /// Where a ray starts in Embree's terms (see trace).
  struct Start {
    glm::vec3 org{0.0f}, d{0.0f, 0.0f, 1.0f};
    float skipped = 0.0f;  ///< from the ray's origin to org
  };
  /// false: the ray sees nothing (not finite, a zero direction, or far away and passing by)
  bool start_of(const Ray& ray, Start& s) const noexcept {
    glm::vec3 dir = ray.direction;
    const float dm = std::max({std::abs(dir.x), std::abs(dir.y), std::abs(dir.z)});
    if (!(dm > 0.0f) || !finite(dir) || !finite(ray.origin)) return false;
    if (!(dm >= 0x1p-60f && dm <= 0x1p60f)) dir = pow2_scaled(dir);
    s.d = dir / glm::length(dir);
    s.org = ray.origin;
    s.skipped = 0.0f;
    if (std::max({std::abs(s.org.x), std::abs(s.org.y), std::abs(s.org.z)}) > 0x1p56f) {
      const glm::dvec3 c = 0.5 * (glm::dvec3(bounds_.min) + glm::dvec3(bounds_.max)), dd(s.d);
      const double r = 0.5 * glm::length(glm::dvec3(bounds_.max) - glm::dvec3(bounds_.min)) * 1.01 + 1e-30;
      const glm::dvec3 o = glm::dvec3(s.org) - c;
      const double tc = -glm::dot(o, dd);
      const glm::dvec3 pc = o + tc * dd;
      if (!(tc > 0.0) || !(glm::dot(pc, pc) < r * r)) return false;
      const double back = std::sqrt(r * r - glm::dot(pc, pc));
      s.org = glm::vec3(c + pc - back * dd);
      s.skipped = static_cast<float>(std::min(tc - back, 3.4028234663852886e+38));  // within float's range
    }
    return true;
  }

  /// A hit point: its position, normal (towards the ray's side), albedo and where its shadow rays start.
  struct Surface {
    glm::vec3 p{0.0f}, n{0.0f}, albedo{0.0f}, start{0.0f};
  };
  Surface surface(const Start& s, unsigned geom, unsigned prim, float u, float v, float t) const noexcept {
    Surface f;
    const Object& o = objects_[geom];
    const auto& tri = o.triangles[prim];
    const glm::vec2 uv = (1.0f - u - v) * o.uvs[tri[0]] + u * o.uvs[tri[1]] + v * o.uvs[tri[2]];
    f.n = o.planes[prim];
    if (glm::dot(f.n, s.d) > 0.0f) f.n = -f.n;  // two-sided: the side the ray arrives from
    f.p = s.org + t * s.d;
    f.albedo = o.material.tint;
    if (o.material.texture) f.albedo *= o.material.texture->sample(uv);
    const float m = std::max({std::abs(f.p.x), std::abs(f.p.y), std::abs(f.p.z)});
    f.start = f.p + (m + offset_floor_) * 0x1p-18f * f.n;
    return f;
  }

  /// A light's irradiance at a surface point where nothing shadows it (lit: it faces the light).
  struct LightTerm {
    bool lit = false;
    glm::vec3 towards{0.0f}, irradiance{0.0f};
    float dist = 0.0f;
  };
  static LightTerm light_term(const Light& l, const Surface& f) noexcept {
    LightTerm t;
    float fall = 1.0f;
    if (l.kind == Light::Kind::directional) {
      t.towards = l.vector;
      t.dist = std::numeric_limits<float>::infinity();
    } else {
      const glm::vec3 to = l.vector - f.p;
      t.dist = glm::length(to);
      if (!(t.dist > 0.0f)) return t;
      t.towards = to / t.dist;
      fall = 1.0f / (t.dist * t.dist);
    }
    const float c = glm::dot(f.n, t.towards);
    if (!(c > 0.0f)) return t;
    t.lit = true;
    t.irradiance = l.intensity * (c * fall);
    return t;
  }
  static float shadow_length(float dist) noexcept {
    return std::isfinite(dist) ? dist * (1.0f - 1e-4f) : std::numeric_limits<float>::infinity();
  }

  struct Object {
    std::string name;
    Diffuse material;
    std::vector<glm::vec3> positions;
    std::vector<glm::vec2> uvs;
    std::vector<std::array<std::uint32_t, 3>> triangles;
    std::vector<glm::vec3> planes;
  };

  bool occluded(const glm::vec3& o, const glm::vec3& d, float dist) const noexcept {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay r{};
    r.org_x = o.x;
    r.org_y = o.y;
    r.org_z = o.z;
    r.dir_x = d.x;
    r.dir_y = d.y;
    r.dir_z = d.z;
    r.tnear = 0.0f;
    r.tfar = shadow_length(dist);
    r.mask = ~0u;
    rtcOccluded1(scene_, &ctx, &r);
    return r.tfar < 0.0f;
  }
  void require_open(const char* what) const {
    if (scene_) throw Error(std::string("Surroundings: cannot ") + what + " after commit");
  }
  static bool finite(const glm::vec3& v) noexcept { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
  void swap(Surroundings& o) noexcept {
    std::swap(device_, o.device_);
    std::swap(scene_, o.scene_);
    std::swap(objects_, o.objects_);
    std::swap(lights_, o.lights_);
    std::swap(ambient_, o.ambient_);
    std::swap(shadows_, o.shadows_);
    std::swap(bounds_, o.bounds_);
    std::swap(offset_floor_, o.offset_floor_);
  }

  EmbreeDevice device_;
  RTCScene scene_ = nullptr;
  std::vector<Object> objects_;
  std::vector<Light> lights_;
  glm::vec3 ambient_{0.0f};
  bool shadows_ = true;
  Bounds3 bounds_;
  float offset_floor_ = 0.0f;
};

/// The radiance along a ray in the surroundings, the background where it hits nothing: the
/// callable the direct reference takes for a near-field scene (render_reference).
template <class Background>
struct SurroundingsRadiance {
  const Surroundings* surroundings;
  Background background;  ///< glm::vec3(const glm::vec3& unit_direction)
  glm::vec3 operator()(const Ray& r) const { return seen(r, surroundings->trace(r)); }
  /// The radiance along each ray of a batch, traced in packets (Surroundings::trace of a span):
  /// out[i] is operator()(rays[i]) wherever the packets find the single ray's hit.
  /// @pre out.size() == rays.size()
  void operator()(std::span<const Ray> rays, std::span<glm::vec3> out) const {
    if (out.size() != rays.size()) throw Error("SurroundingsRadiance: output size differs from input size");
    constexpr std::size_t chunk = 256;
    SurroundingsHit hits[chunk];
    for (std::size_t b = 0; b < rays.size(); b += chunk) {
      const std::size_t n = std::min(chunk, rays.size() - b);
      surroundings->trace(rays.subspan(b, n), std::span<SurroundingsHit>(hits, n));
      for (std::size_t i = 0; i < n; ++i) out[b + i] = seen(rays[b + i], hits[i]);
    }
  }

 private:
  glm::vec3 seen(const Ray& r, const SurroundingsHit& h) const {
    if (h.hit) return h.radiance;
    glm::vec3 d = r.direction;  // a direction of any finite length; NaN, infinite or zero ones as they are
    if (!detail::unit_direction(r.direction, d)) d = r.direction;
    return glm::vec3(background(d));
  }
};
template <class Background>
SurroundingsRadiance(const Surroundings*, Background) -> SurroundingsRadiance<Background>;

}  // namespace lightslab
