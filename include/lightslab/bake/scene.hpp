// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Scene: solid objects (triangle meshes and analytic spheres) with their materials and
/// transforms, built into one Embree 3 scene (robust BVH; Embree's watertight triangle test).
///
/// Precision: the scene is stored relative to its own centre (the centre of the world bounds of
/// all objects, taken in double precision), and the tracer works in those local coordinates. So a
/// scene translated far from the world origin gives the same outgoing directions as at the origin;
/// only the float representation of the input rays themselves limits it.
///
/// Materials:
///  - `Material::glass(ior)`: a solid dielectric (index of refraction against vacuum/air, per
///    colour channel for dispersion; `Material::dispersive`).
///  - `Material::mirror()`: a perfect mirror; rays never enter it.
///
/// Orientation: a mesh must be closed and its triangles counter-clockwise seen from outside
/// (see core/mesh.hpp); the tracer relies on the geometric normal to know whether a ray enters or
/// leaves, and flags paths where that is inconsistent (open meshes).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>
#include <glm/vec3.hpp>

#include "../core/error.hpp"
#include "../core/mesh.hpp"
#include "../detail/simd.hpp"
#include "embree.hpp"

namespace lightslab {

struct Material {
  enum class Kind : std::uint8_t { dielectric, mirror };
  Kind kind = Kind::dielectric;
  glm::vec3 ior{1.5f};  ///< per colour channel (R, G, B); dielectrics only

  static Material glass(float ior) { return validated({Kind::dielectric, glm::vec3(ior)}); }
  static Material dispersive(const glm::vec3& ior) { return validated({Kind::dielectric, ior}); }
  static Material mirror() { return {Kind::mirror, glm::vec3(1.0f)}; }

  bool is_mirror() const noexcept { return kind == Kind::mirror; }
  bool is_dispersive() const noexcept { return ior.x != ior.y || ior.y != ior.z; }

  /// @throws Error when an index of refraction is not finite or not positive.
  static Material validated(const Material& m) {
    for (int c = 0; c < 3; ++c)
      if (!(std::isfinite(m.ior[c]) && m.ior[c] > 0.0f))
        throw Error("Material: index of refraction " + std::to_string(m.ior[c]) + " (channel " + std::to_string(c) +
                    ") must be finite and positive");
    return m;
  }
  friend bool operator==(const Material&, const Material&) = default;
};

namespace detail {

/// What the tracer needs per Embree geometry (in scene-local coordinates).
struct SceneGeometry {
  enum class Shape : std::uint8_t { mesh, sphere };
  Shape shape = Shape::mesh;
  Material material;
  std::string name;
  std::vector<glm::vec3> positions;  // mesh
  std::vector<glm::vec3> normals;    // mesh, empty for flat shading
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<glm::vec4> planes;     // mesh: per triangle, unit geometric normal n and w = -dot(n, p0)
  glm::dvec3 center{0.0};  // sphere (double: the intersection is solved in double)
  double radius = 0.0;
};

}  // namespace detail

class Scene {
 public:
  /// A scene on its own Embree device.
  Scene() : Scene(EmbreeDevice{}) {}
  explicit Scene(EmbreeDevice device) : device_(std::move(device)) {}

  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;
  Scene(Scene&& o) noexcept { swap(o); }
  Scene& operator=(Scene&& o) noexcept {
    Scene tmp(std::move(o));
    swap(tmp);
    return *this;
  }
  ~Scene() {
    if (scene_) rtcReleaseScene(scene_);
  }

  /// Adds a triangle mesh, transformed by `transform` (any invertible affine map). Returns its id.
  /// @throws Error when the mesh is invalid (see TriangleMesh::validate) or the scene is committed.
  std::uint32_t add(TriangleMesh mesh, const Material& material, const glm::mat4& transform = glm::mat4(1.0f)) {
    require_open("add a mesh");
    mesh.validate();
    if (glm::determinant(glm::mat3(transform)) == 0.0f || !finite(transform))
      throw Error("Scene: the transform of mesh '" + mesh.name + "' is singular or not finite");
    pending_.push_back({std::move(mesh), Sphere{}, false, Material::validated(material), glm::dmat4(transform)});
    return static_cast<std::uint32_t>(pending_.size() - 1);
  }

  /// Adds an analytic sphere (an Embree user geometry with an exact intersection), transformed by
  /// `transform`, which must scale uniformly (a sphere stays a sphere). Returns its id.
  std::uint32_t add(const Sphere& sphere, const Material& material, const glm::mat4& transform = glm::mat4(1.0f),
                    std::string name = "sphere") {
    require_open("add a sphere");
    if (!(std::isfinite(sphere.radius) && sphere.radius > 0.0f) || !all_finite3(sphere.center))
      throw Error("Scene: sphere '" + name + "' needs a finite centre and a positive radius");
    const glm::mat3 l(transform);
    const float sx = glm::length(l[0]), sy = glm::length(l[1]), sz = glm::length(l[2]);
    const float tol = 1e-5f * std::max({sx, sy, sz});
    if (!finite(transform) || std::abs(sx - sy) > tol || std::abs(sy - sz) > tol ||
        std::abs(glm::dot(l[0], l[1])) > tol * sx || std::abs(glm::dot(l[1], l[2])) > tol * sy ||
        std::abs(glm::dot(l[0], l[2])) > tol * sx || sx == 0.0f)
      throw Error("Scene: sphere '" + name + "': the transform must be a similarity (rotation, uniform scale, "
                  "translation), or the sphere would not stay a sphere");
    TriangleMesh none;
    none.name = std::move(name);
    pending_.push_back({std::move(none), Sphere{sphere.center, sphere.radius * sx}, true, Material::validated(material),
                        glm::dmat4(transform)});
    return static_cast<std::uint32_t>(pending_.size() - 1);
  }

  /// Builds the Embree scene. Called by the tracer when needed; idempotent.
  /// @throws Error when the scene is empty or Embree fails.
  void commit() {
    if (scene_) return;
    if (pending_.empty()) throw Error("Scene: nothing to trace (no objects were added)");
    // World coordinates in double (transforms applied here, not in float), then the local origin.
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
    std::vector<std::vector<glm::dvec3>> world_positions(pending_.size());
    std::vector<glm::dvec3> sphere_centers(pending_.size());
    for (std::size_t k = 0; k < pending_.size(); ++k) {
      const auto& p = pending_[k];
      if (p.is_sphere) {
        const glm::dvec3 c = glm::dvec3(p.transform * glm::dvec4(glm::dvec3(p.sphere.center), 1.0));
        sphere_centers[k] = c;
        lo = glm::min(lo, c - glm::dvec3(p.sphere.radius));
        hi = glm::max(hi, c + glm::dvec3(p.sphere.radius));
      } else {
        auto& w = world_positions[k];
        w.reserve(p.mesh.positions.size());
        for (const auto& v : p.mesh.positions) {
          w.push_back(glm::dvec3(p.transform * glm::dvec4(glm::dvec3(v), 1.0)));
          lo = glm::min(lo, w.back());
          hi = glm::max(hi, w.back());
        }
      }
    }
    bounds_.min = glm::vec3(lo);
    bounds_.max = glm::vec3(hi);
    origin_ = 0.5 * (lo + hi);
    radius_ = 0.5 * glm::length(hi - lo);

    RTCScene scene = rtcNewScene(device_.get());
    device_.check("rtcNewScene");
    struct Guard {
      RTCScene s;
      ~Guard() {
        if (s) rtcReleaseScene(s);
      }
    } guard{scene};
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);

    geometries_.clear();
    geometries_.reserve(pending_.size());
    for (std::size_t k = 0; k < pending_.size(); ++k) {
      auto& p = pending_[k];
      auto g = std::make_unique<detail::SceneGeometry>();
      g->material = p.material;
      g->name = p.mesh.name;
      RTCGeometry geom = nullptr;
      if (p.is_sphere) {
        has_user_geometry_ = true;
        g->shape = detail::SceneGeometry::Shape::sphere;
        g->center = sphere_centers[k] - origin_;
        g->radius = p.sphere.radius;
        geom = rtcNewGeometry(device_.get(), RTC_GEOMETRY_TYPE_USER);
        device_.check("rtcNewGeometry(user)");
        rtcSetGeometryUserPrimitiveCount(geom, 1);
        rtcSetGeometryUserData(geom, g.get());
        rtcSetGeometryBoundsFunction(geom, &sphere_bounds, nullptr);
        rtcSetGeometryIntersectFunction(geom, &sphere_intersect);
        rtcSetGeometryOccludedFunction(geom, &sphere_occluded);
      } else {
        g->shape = detail::SceneGeometry::Shape::mesh;
        g->positions.reserve(world_positions[k].size());
        for (const auto& v : world_positions[k]) g->positions.push_back(glm::vec3(v - origin_));
        if (p.mesh.has_normals()) {
          const glm::dmat3 nm = glm::transpose(glm::inverse(glm::dmat3(p.transform)));
          g->normals.reserve(p.mesh.normals.size());
          for (const auto& n : p.mesh.normals) {
            const glm::dvec3 t = nm * glm::dvec3(n);
            const double len = glm::length(t);
            g->normals.push_back(len > 0.0 ? glm::vec3(t / len) : n);
          }
        }
        g->triangles = std::move(p.mesh.triangles);
        if (glm::determinant(glm::dmat3(p.transform)) < 0.0)  // a mirroring transform turns triangles inside out
          for (auto& t : g->triangles) std::swap(t[1], t[2]);
        g->planes.reserve(g->triangles.size());
        for (const auto& t : g->triangles) {
          const glm::dvec3 p0(g->positions[t[0]]), p1(g->positions[t[1]]), p2(g->positions[t[2]]);
          glm::dvec3 n = glm::cross(p1 - p0, p2 - p0);
          const double len = glm::length(n);
          n = len > 0.0 ? n / len : glm::dvec3(0.0, 0.0, 1.0);  // degenerate: Embree never reports it
          g->planes.emplace_back(glm::vec3(n), static_cast<float>(-glm::dot(n, p0)));
        }
        geom = rtcNewGeometry(device_.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
        device_.check("rtcNewGeometry(triangle)");
        auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                               3 * sizeof(float), g->positions.size()));
        auto* ib = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(std::uint32_t), g->triangles.size()));
        if (!vb || !ib) {
          rtcReleaseGeometry(geom);
          device_.check("rtcSetNewGeometryBuffer");
          throw Error("Embree: rtcSetNewGeometryBuffer failed for mesh '" + g->name + "'");
        }
        for (std::size_t i = 0; i < g->positions.size(); ++i)
          for (int c = 0; c < 3; ++c) vb[3 * i + c] = g->positions[i][c];
        for (std::size_t i = 0; i < g->triangles.size(); ++i)
          for (int c = 0; c < 3; ++c) ib[3 * i + c] = g->triangles[i][c];
      }
      rtcCommitGeometry(geom);
      const unsigned id = rtcAttachGeometry(scene, geom);
      rtcReleaseGeometry(geom);
      device_.check("rtcAttachGeometry");
      if (id != geometries_.size()) throw Error("Embree: unexpected geometry id");
      geometries_.push_back(std::move(g));
    }
    rtcCommitScene(scene);
    device_.check("rtcCommitScene");
    pending_.clear();
    scene_ = std::exchange(guard.s, nullptr);
  }

  bool committed() const noexcept { return scene_ != nullptr; }
  /// True when the scene holds an analytic (user) geometry: the tracer then keeps whole paths in
  /// packets, which pays for the cheap user intersection; triangle scenes trace only the coherent
  /// first segment in packets.
  bool has_user_geometry() const noexcept { return has_user_geometry_; }
  RTCScene handle() const noexcept { return scene_; }
  const EmbreeDevice& device() const noexcept { return device_; }

  /// World-space bounds of all objects (valid after commit).
  const Bounds3& bounds() const noexcept { return bounds_; }
  /// The scene's local origin in world space (the centre of bounds()), and its bounding radius.
  const glm::dvec3& origin() const noexcept { return origin_; }
  double radius() const noexcept { return radius_; }
  std::size_t object_count() const noexcept { return committed() ? geometries_.size() : pending_.size(); }
  const detail::SceneGeometry& geometry(std::uint32_t id) const noexcept { return *geometries_[id]; }
  /// The object's material (valid after commit).
  const Material& material(std::uint32_t id) const noexcept { return geometries_[id]->material; }

 private:
  struct Pending {
    TriangleMesh mesh;
    Sphere sphere;
    bool is_sphere = false;
    Material material;
    glm::dmat4 transform{1.0};
  };

  void swap(Scene& o) noexcept {
    std::swap(device_, o.device_);
    std::swap(scene_, o.scene_);
    std::swap(pending_, o.pending_);
    std::swap(geometries_, o.geometries_);
    std::swap(bounds_, o.bounds_);
    std::swap(origin_, o.origin_);
    std::swap(radius_, o.radius_);
    std::swap(has_user_geometry_, o.has_user_geometry_);
  }
  void require_open(const char* what) const {
    if (scene_) throw Error(std::string("Scene: cannot ") + what + " after the scene was committed");
  }
  static bool all_finite3(const glm::vec3& v) noexcept {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
  }
  static bool finite(const glm::mat4& m) noexcept {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!std::isfinite(m[c][r])) return false;
    return true;
  }

  // ---- the analytic sphere as an Embree user geometry -----------------------------------------
  static void sphere_bounds(const RTCBoundsFunctionArguments* args) {
    const auto* g = static_cast<const detail::SceneGeometry*>(args->geometryUserPtr);
    const double pad = g->radius * 1e-6;
    RTCBounds* b = args->bounds_o;
    b->lower_x = static_cast<float>(g->center.x - g->radius - pad);
    b->lower_y = static_cast<float>(g->center.y - g->radius - pad);
    b->lower_z = static_cast<float>(g->center.z - g->radius - pad);
    b->upper_x = static_cast<float>(g->center.x + g->radius + pad);
    b->upper_y = static_cast<float>(g->center.y + g->radius + pad);
    b->upper_z = static_cast<float>(g->center.z + g->radius + pad);
  }

  static constexpr unsigned max_packet = 16;

  /// The nearest roots of |o + t d - c| = r in (tnear, tfar) of the valid lanes of a packet of
  /// N <= 16 rays, solved in double with the stable quadratic formula (Ray Tracing Gems, ch. 7),
  /// NaN for invalid lanes and misses; and the unnormalized outward normals at them. A packet
  /// runs detail::double_lanes at a time in GNU vectors (a compiler does not always vectorize a
  /// loop over the lanes), a ray alone (or an odd packet size) lane by lane, both through
  /// sphere_root: the same element-wise operations, so a lane's root is the same bits in any
  /// packet, alone or not (tested).
  template <class RayN>
  static void sphere_roots(const detail::SceneGeometry& g, const int* valid, RayN* ray, unsigned N, double* t,
                           float* nx, float* ny, float* nz) noexcept {
    const float* org_x = &RTCRayN_org_x(ray, N, 0);
    const float* org_y = &RTCRayN_org_y(ray, N, 0);
    const float* org_z = &RTCRayN_org_z(ray, N, 0);
    const float* dir_x = &RTCRayN_dir_x(ray, N, 0);
    const float* dir_y = &RTCRayN_dir_y(ray, N, 0);
    const float* dir_z = &RTCRayN_dir_z(ray, N, 0);
    const float* tnear = &RTCRayN_tnear(ray, N, 0);
    const float* tfar = &RTCRayN_tfar(ray, N, 0);
    const double cx = g.center.x, cy = g.center.y, cz = g.center.z, rr = g.radius * g.radius;
    const double nan = std::numeric_limits<double>::quiet_NaN();
#if defined(LIGHTSLAB_VECTOR_EXT)
    if (N % detail::double_lanes == 0) {
      using detail::load_wide, detail::splat_d;
      for (unsigned i = 0; i < N; i += detail::double_lanes) {
        detail::f64xR ti, px, py, pz;
        detail::store(t + i, sphere_root(load_wide(org_x + i), load_wide(org_y + i), load_wide(org_z + i),
                                         load_wide(dir_x + i), load_wide(dir_y + i), load_wide(dir_z + i),
                                         load_wide(tnear + i), load_wide(tfar + i), load_wide(valid + i) == -1,
                                         splat_d(cx), splat_d(cy), splat_d(cz), rr, splat_d(nan), ti, px, py, pz));
        detail::store_narrow(nx + i, px), detail::store_narrow(ny + i, py), detail::store_narrow(nz + i, pz);
      }
      return;
    }
#endif
    for (unsigned i = 0; i < N; ++i) {
      double ti, px, py, pz;
      t[i] = sphere_root(double(org_x[i]), double(org_y[i]), double(org_z[i]), double(dir_x[i]), double(dir_y[i]),
                         double(dir_z[i]), double(tnear[i]), double(tfar[i]), valid[i] == -1, cx, cy, cz, rr, nan, ti,
                         px, py, pz);
      nx[i] = static_cast<float>(px), ny[i] = static_cast<float>(py), nz[i] = static_cast<float>(pz);
    }
  }

  /// sphere_roots' formula for one lane (D = double, M = bool) or detail::double_lanes of them
  /// (D = detail::f64xR, M its mask): returns the root of the valid lanes that hit, NaN
  /// elsewhere; ti is the root whether the lane is valid or not, p the point o + ti d - c.
  template <class D, class M>
  static D sphere_root(D ox, D oy, D oz, D dx, D dy, D dz, D tn, D tf, M valid, D cx, D cy, D cz, double rr, D nan,
                       D& ti, D& px, D& py, D& pz) noexcept {
    const D zero = D{} + 0.0;
    const D fx = ox - cx, fy = oy - cy, fz = oz - cz;
    const D a = dx * dx + dy * dy + dz * dz;
    const D b = -(fx * dx + fy * dy + fz * dz);  // t of the closest approach times a
    const D ba = b / a;
    const D lx = fx + ba * dx, ly = fy + ba * dy, lz = fz + ba * dz;  // closest approach, accurate far out
    const D disc = a * (rr - (lx * lx + ly * ly + lz * lz));
    const D c = (fx * fx + fy * fy + fz * fz) - rr;
    const D root = detail::sqrt_of(disc >= 0.0 ? disc : zero);
    const D q = b + detail::copysign_of(root, b);
    const D r0 = q != 0.0 ? c / q : zero, r1 = q / a;
    const D t0 = r0 > r1 ? r1 : r0, t1 = r0 > r1 ? r0 : r1;
    ti = t0 > tn && t0 <= tf ? t0 : (t1 > tn && t1 <= tf ? t1 : nan);
    px = ox + ti * dx - cx, py = oy + ti * dy - cy, pz = oz + ti * dz - cz;
    return valid && disc >= 0.0 ? ti : nan;
  }

  static void sphere_intersect(const RTCIntersectFunctionNArguments* args) {
    const auto* g = static_cast<const detail::SceneGeometry*>(args->geometryUserPtr);
    const unsigned N = args->N;
    if (N > max_packet) abort_unexpected_packet(N);
    RTCRayN* ray = RTCRayHitN_RayN(args->rayhit, N);
    RTCHitN* hit = RTCRayHitN_HitN(args->rayhit, N);
    alignas(64) double t[max_packet];
    alignas(64) float nx[max_packet], ny[max_packet], nz[max_packet];
    sphere_roots(*g, args->valid, ray, N, t, nx, ny, nz);
    for (unsigned i = 0; i < N; ++i) {
      if (!(t[i] == t[i])) continue;
      RTCRayN_tfar(ray, N, i) = static_cast<float>(t[i]);
      RTCHitN_Ng_x(hit, N, i) = nx[i];
      RTCHitN_Ng_y(hit, N, i) = ny[i];
      RTCHitN_Ng_z(hit, N, i) = nz[i];
      RTCHitN_u(hit, N, i) = 0.0f;
      RTCHitN_v(hit, N, i) = 0.0f;
      RTCHitN_primID(hit, N, i) = args->primID;
      RTCHitN_geomID(hit, N, i) = args->geomID;
      RTCHitN_instID(hit, N, i, 0) = args->context->instID[0];
    }
  }

  static void sphere_occluded(const RTCOccludedFunctionNArguments* args) {
    const auto* g = static_cast<const detail::SceneGeometry*>(args->geometryUserPtr);
    const unsigned N = args->N;
    if (N > max_packet) abort_unexpected_packet(N);
    alignas(64) double t[max_packet];
    alignas(64) float nx[max_packet], ny[max_packet], nz[max_packet];
    sphere_roots(*g, args->valid, args->ray, N, t, nx, ny, nz);
    for (unsigned i = 0; i < N; ++i)
      if (t[i] == t[i]) RTCRayN_tfar(args->ray, N, i) = -std::numeric_limits<float>::infinity();
  }

  // Embree passes packets of at most 16 rays (its widest); anything else is a broken contract
  // that must not write past the buffers (an exception cannot cross Embree's C frames).
  [[noreturn]] static void abort_unexpected_packet(unsigned N) noexcept {
    std::fprintf(stderr, "lightslab: Embree called a user geometry with a packet of %u rays (at most 16 expected)\n", N);
    std::abort();
  }

  EmbreeDevice device_;
  RTCScene scene_ = nullptr;
  std::vector<Pending> pending_;
  std::vector<std::unique_ptr<detail::SceneGeometry>> geometries_;
  Bounds3 bounds_;
  glm::dvec3 origin_{0.0};
  double radius_ = 0.0;
  bool has_user_geometry_ = false;
};

}  // namespace lightslab
