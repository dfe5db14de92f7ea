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
    glm::vec3 dir = ray.direction;
    const float dm = std::max({std::abs(dir.x), std::abs(dir.y), std::abs(dir.z)});
    if (!(dm > 0.0f) || !finite(dir) || !finite(ray.origin)) return out;
    if (!(dm >= 0x1p-60f && dm <= 0x1p60f)) dir = pow2_scaled(dir);
    const glm::vec3 d = dir / glm::length(dir);
    glm::vec3 org = ray.origin;
    float skipped = 0.0f;
    if (std::max({std::abs(org.x), std::abs(org.y), std::abs(org.z)}) > 0x1p56f) {
      const glm::dvec3 c = 0.5 * (glm::dvec3(bounds_.min) + glm::dvec3(bounds_.max)), dd(d);
      const double r = 0.5 * glm::length(glm::dvec3(bounds_.max) - glm::dvec3(bounds_.min)) * 1.01 + 1e-30;
      const glm::dvec3 o = glm::dvec3(org) - c;
      const double tc = -glm::dot(o, dd);
      const glm::dvec3 pc = o + tc * dd;
      if (!(tc > 0.0) || !(glm::dot(pc, pc) < r * r)) return out;
      const double back = std::sqrt(r * r - glm::dot(pc, pc));
      org = glm::vec3(c + pc - back * dd);
      skipped = static_cast<float>(std::min(tc - back, 3.4028234663852886e+38));  // within float's range
    }
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh{};
    rh.ray.org_x = org.x;
    rh.ray.org_y = org.y;
    rh.ray.org_z = org.z;
    rh.ray.dir_x = d.x;
    rh.ray.dir_y = d.y;
    rh.ray.dir_z = d.z;
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.mask = ~0u;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
    const Object& o = objects_[rh.hit.geomID];
    const auto& t = o.triangles[rh.hit.primID];
    const float u = rh.hit.u, v = rh.hit.v;
    const glm::vec2 uv = (1.0f - u - v) * o.uvs[t[0]] + u * o.uvs[t[1]] + v * o.uvs[t[2]];
    glm::vec3 n = o.planes[rh.hit.primID];
    if (glm::dot(n, d) > 0.0f) n = -n;  // two-sided: the side the ray arrives from
    const glm::vec3 p = org + rh.ray.tfar * d;
    glm::vec3 albedo = o.material.tint;
    if (o.material.texture) albedo *= o.material.texture->sample(uv);
    glm::vec3 E = ambient_;
    const float m = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)});
    const glm::vec3 start = p + (m + offset_floor_) * 0x1p-18f * n;
    for (const Light& l : lights_) {
      glm::vec3 towards;
      float dist, fall = 1.0f;
      if (l.kind == Light::Kind::directional) {
        towards = l.vector;
        dist = std::numeric_limits<float>::infinity();
      } else {
        const glm::vec3 to = l.vector - p;
        dist = glm::length(to);
        if (!(dist > 0.0f)) continue;
        towards = to / dist;
        fall = 1.0f / (dist * dist);
      }
      const float c = glm::dot(n, towards);
      if (!(c > 0.0f)) continue;
      if (shadows_ && occluded(start, towards, dist)) continue;
      E += l.intensity * (c * fall);
    }
    out.hit = true;
    out.distance = skipped + rh.ray.tfar;
    out.radiance = albedo * E;
    return out;
  }

 private:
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
    r.tfar = std::isfinite(dist) ? dist * (1.0f - 1e-4f) : std::numeric_limits<float>::infinity();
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
  glm::vec3 operator()(const Ray& r) const {
    const SurroundingsHit h = surroundings->trace(r);
    if (h.hit) return h.radiance;
    glm::vec3 d = r.direction;  // a direction of any finite length; NaN, infinite or zero ones as they are
    if (!detail::unit_direction(r.direction, d)) d = r.direction;
    return glm::vec3(background(d));
  }
};
template <class Background>
SurroundingsRadiance(const Surroundings*, Background) -> SurroundingsRadiance<Background>;

}  // namespace lightslab
