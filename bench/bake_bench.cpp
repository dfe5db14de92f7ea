// SPDX-License-Identifier: MIT
// REQUIRES: embree mesh
// Baking rate and direct-reference frame time: the library's bake<Covered<Direction3<Half>>> and
// render_reference against a plain hand-written Embree loop over the same lines (and the same
// camera rays), for solid glass (IOR 1.5, up to 8 interactions) in three objects, each scaled to
// the unit bounding sphere at the origin: the bunny (examples/data/bunny.obj, 3,674 triangles,
// flat), the analytic sphere (an Embree user geometry) and an icosphere of 6 subdivisions
// (81,920 triangles, flat shaded so that both loops refract at the same normals). 2 threads.
//
// The plain loop is written here from Embree's API alone (own device and scene with the same
// robust flag and build quality; Snell + total internal reflection at Embree's geometric normal;
// a fixed offset epsilon; the same interaction limit), traces the lines of the same auto-fitted
// slab (16x16 (s,t) x 64x64 (u,v) = 1M lines, each moved back outside the bounding sphere as the
// baker does) in the baker's order (rows of u, packets of 16), and counts segments the same way
// (every intersection query). Variants: rtcIntersect1, rtcIntersect16 (the library's structure),
// and "16+1": the first, coherent segment of 16 lines as a packet, the rest of each path by
// rtcIntersect1. The analytic sphere's plain twin is a float user geometry (the library's solves in
// double). Before timing, the library's and the plain loop's outgoing directions are compared line
// by line. The summary at the end gives the ratio library / plain segments per second of each
// object from the medians of one run, from real time and from process CPU time (the machine is
// shared; CPU time is what stays comparable when others load it). Repetitions are interleaved.
// The direct reference renders 512x512 with render_reference (shading::Refract) beside the plain
// rtcIntersect16 loop shading the same camera rays with the same analytic environment.
#include <benchmark/benchmark.h>

#include <embree3/rtcore.h>

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/bake/scene.hpp>
#include <lightslab/bake/tracer.hpp>
#include <lightslab/core/mesh.hpp>
#include <lightslab/io/mesh.hpp>
#include <lightslab/lightslab.hpp>
#include <lightslab/param/slab_fit.hpp>

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "reporter_color.hpp"

namespace ls = lightslab;

namespace {

constexpr unsigned kThreads = 2, kMaxInteractions = 8, kImage = 512;
constexpr float kIor = 1.5f;
using Code = ls::Covered<ls::Direction3<ls::Half>>;
const char* const kObjectNames[] = {"bunny", "sphere", "icosphere6"};

std::filesystem::path data_dir() {
#ifdef LIGHTSLAB_BENCH_DATA
  return LIGHTSLAB_BENCH_DATA;
#else
  return std::filesystem::path(__FILE__).parent_path().parent_path() / "examples" / "data";
#endif
}

// Scaled to the unit bounding sphere at the origin, so that one camera fits every object.
ls::TriangleMesh normalized(ls::TriangleMesh m) {
  const ls::Bounds3 b = m.bounds();
  m.transform(glm::scale(glm::mat4(1.0f), glm::vec3(1.0f / b.radius())) * glm::translate(glm::mat4(1.0f), -b.center()));
  return m;
}

// A cheap analytic environment: a sky gradient with a warm band, a function of direction only.
glm::vec3 environment(const glm::vec3& d) {
  const float up = 0.5f + 0.5f * d.y;
  return glm::vec3(0.2f + 0.8f * up, 0.3f + 0.6f * up, 0.5f + 0.5f * up) + glm::vec3(0.6f, 0.3f, 0.0f) * std::abs(d.x);
}

ls::PinholeCamera make_camera() {
  return ls::PinholeCamera({0.15f, 0.1f, 4.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, 35.0f, kImage, kImage);
}

// ---- the plain loop: Embree alone ------------------------------------------------------------

struct PlainSphere {
  float cx, cy, cz, r;
};

void plain_sphere_bounds(const RTCBoundsFunctionArguments* a) {
  const auto* s = static_cast<const PlainSphere*>(a->geometryUserPtr);
  *a->bounds_o = {s->cx - s->r, s->cy - s->r, s->cz - s->r, 0.0f, s->cx + s->r, s->cy + s->r, s->cz + s->r, 0.0f};
}

void plain_sphere_intersect(const RTCIntersectFunctionNArguments* a) {
  const auto* s = static_cast<const PlainSphere*>(a->geometryUserPtr);
  RTCRayN* ray = RTCRayHitN_RayN(a->rayhit, a->N);
  RTCHitN* hit = RTCRayHitN_HitN(a->rayhit, a->N);
  const unsigned N = a->N;
  for (unsigned i = 0; i < N; ++i) {
    if (a->valid[i] != -1) continue;
    const float fx = RTCRayN_org_x(ray, N, i) - s->cx, fy = RTCRayN_org_y(ray, N, i) - s->cy,
                fz = RTCRayN_org_z(ray, N, i) - s->cz;
    const float dx = RTCRayN_dir_x(ray, N, i), dy = RTCRayN_dir_y(ray, N, i), dz = RTCRayN_dir_z(ray, N, i);
    const float A = dx * dx + dy * dy + dz * dz, B = fx * dx + fy * dy + fz * dz;
    const float C = fx * fx + fy * fy + fz * fz - s->r * s->r;
    const float disc = B * B - A * C;
    if (disc < 0.0f) continue;
    const float q = std::sqrt(disc);
    float t = (-B - q) / A;
    const float tnear = RTCRayN_tnear(ray, N, i), tfar = RTCRayN_tfar(ray, N, i);
    if (!(t > tnear)) t = (-B + q) / A;
    if (!(t > tnear && t <= tfar)) continue;
    RTCRayN_tfar(ray, N, i) = t;
    RTCHitN_Ng_x(hit, N, i) = fx + t * dx;
    RTCHitN_Ng_y(hit, N, i) = fy + t * dy;
    RTCHitN_Ng_z(hit, N, i) = fz + t * dz;
    RTCHitN_u(hit, N, i) = 0.0f;
    RTCHitN_v(hit, N, i) = 0.0f;
    RTCHitN_primID(hit, N, i) = a->primID;
    RTCHitN_geomID(hit, N, i) = a->geomID;
    RTCHitN_instID(hit, N, i, 0) = a->context->instID[0];
  }
}

class PlainScene {
 public:
  PlainScene(const ls::TriangleMesh* mesh, const PlainSphere& sphere) : sphere_(sphere) {
    device_ = rtcNewDevice(nullptr);
    scene_ = rtcNewScene(device_);
    rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);
    RTCGeometry g;
    if (mesh) {
      g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                             3 * sizeof(float), mesh->positions.size()));
      auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                3 * sizeof(unsigned), mesh->triangles.size()));
      std::memcpy(vb, mesh->positions.data(), mesh->positions.size() * 3 * sizeof(float));
      std::memcpy(ib, mesh->triangles.data(), mesh->triangles.size() * 3 * sizeof(unsigned));
    } else {
      g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_USER);
      rtcSetGeometryUserPrimitiveCount(g, 1);
      rtcSetGeometryUserData(g, &sphere_);
      rtcSetGeometryBoundsFunction(g, &plain_sphere_bounds, nullptr);
      rtcSetGeometryIntersectFunction(g, &plain_sphere_intersect);
    }
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene_, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene_);
    if (rtcGetDeviceError(device_) != RTC_ERROR_NONE) {
      std::fprintf(stderr, "plain Embree scene failed\n");
      std::exit(1);
    }
  }
  PlainScene(const PlainScene&) = delete;
  PlainScene& operator=(const PlainScene&) = delete;
  ~PlainScene() {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
  }
  RTCScene handle() const { return scene_; }

 private:
  PlainSphere sphere_;
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

enum class Query { one = 0, packet = 1, hybrid = 2 };

constexpr float kEps = 1e-4f;  // offset along the normal; the objects have radius 1

// A path's state: position, direction, interactions, inside or not.
struct Path {
  float ox, oy, oz, dx, dy, dz;
  unsigned interactions;
  bool inside;
};

inline Path start_path(const ls::Ray& r) {
  return {r.origin.x, r.origin.y, r.origin.z, r.direction.x, r.direction.y, r.direction.z, 0, false};
}

// One segment's outcome; false when the path ends. Snell + TIR at the geometric normal.
inline bool plain_step(Path& p, unsigned geom, float t, float nx, float ny, float nz) {
  if (geom == RTC_INVALID_GEOMETRY_ID || p.interactions >= kMaxInteractions) return false;
  ++p.interactions;
  const float px = p.ox + t * p.dx, py = p.oy + t * p.dy, pz = p.oz + t * p.dz;
  const float inv = 1.0f / std::sqrt(nx * nx + ny * ny + nz * nz);
  nx *= inv, ny *= inv, nz *= inv;
  float dn = p.dx * nx + p.dy * ny + p.dz * nz;
  if (dn > 0.0f) nx = -nx, ny = -ny, nz = -nz, dn = -dn;  // facing the ray
  const float cos_i = -dn;
  const float eta = p.inside ? kIor : 1.0f / kIor;
  const float k = 1.0f - eta * eta * (1.0f - cos_i * cos_i);
  if (k < 0.0f) {  // total internal reflection
    p.dx += 2.0f * cos_i * nx, p.dy += 2.0f * cos_i * ny, p.dz += 2.0f * cos_i * nz;
    p.ox = px + kEps * nx, p.oy = py + kEps * ny, p.oz = pz + kEps * nz;
    return true;
  }
  const float c = eta * cos_i - std::sqrt(k);
  p.dx = eta * p.dx + c * nx, p.dy = eta * p.dy + c * ny, p.dz = eta * p.dz + c * nz;
  p.ox = px - kEps * nx, p.oy = py - kEps * ny, p.oz = pz - kEps * nz;
  p.inside = !p.inside;
  return true;
}

// What the plain loop keeps per line: the outgoing direction, zero for a miss.
inline void plain_finish(const Path& p, glm::vec3& out) {
  out = p.interactions ? glm::vec3(p.dx, p.dy, p.dz) : glm::vec3(0.0f);
}

std::uint64_t plain_trace_one(RTCScene scene, const ls::Ray* rays, std::size_t n, glm::vec3* out) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  std::uint64_t segments = 0;
  for (std::size_t i = 0; i < n; ++i) {
    Path p = start_path(rays[i]);
    for (;;) {
      RTCRayHit rh;
      rh.ray.org_x = p.ox, rh.ray.org_y = p.oy, rh.ray.org_z = p.oz;
      rh.ray.dir_x = p.dx, rh.ray.dir_y = p.dy, rh.ray.dir_z = p.dz;
      rh.ray.tnear = 0.0f, rh.ray.tfar = std::numeric_limits<float>::infinity();
      rh.ray.time = 0.0f, rh.ray.mask = ~0u, rh.ray.id = 0, rh.ray.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID, rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene, &ctx, &rh);
      ++segments;
      if (!plain_step(p, rh.hit.geomID, rh.ray.tfar, rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z)) break;
    }
    plain_finish(p, out[i]);
  }
  return segments;
}

// Packets of 16, each traced until all its paths end (the library's structure).
std::uint64_t plain_trace_16(RTCScene scene, const ls::Ray* rays, std::size_t n, glm::vec3* out) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  Path path[16];
  std::uint64_t segments = 0;
  for (std::size_t b = 0; b < n; b += 16) {
    const std::size_t m = std::min<std::size_t>(16, n - b);
    for (std::size_t i = 0; i < 16; ++i) {
      valid[i] = i < m ? -1 : 0;
      if (i < m) path[i] = start_path(rays[b + i]);
    }
    for (std::size_t live = m; live;) {
      for (int i = 0; i < 16; ++i) {
        const Path& p = path[i];
        rh.ray.org_x[i] = p.ox, rh.ray.org_y[i] = p.oy, rh.ray.org_z[i] = p.oz;
        rh.ray.dir_x[i] = p.dx, rh.ray.dir_y[i] = p.dy, rh.ray.dir_z[i] = p.dz;
        rh.ray.tnear[i] = 0.0f;
        rh.ray.tfar[i] = valid[i] ? std::numeric_limits<float>::infinity() : -1.0f;
        rh.ray.mask[i] = ~0u, rh.ray.flags[i] = 0, rh.ray.time[i] = 0.0f;
        rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID, rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect16(valid, scene, &ctx, &rh);
      for (std::size_t i = 0; i < m; ++i) {
        if (!valid[i]) continue;
        ++segments;
        if (plain_step(path[i], rh.hit.geomID[i], rh.ray.tfar[i], rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]))
          continue;
        plain_finish(path[i], out[b + i]);
        valid[i] = 0, --live;
      }
    }
  }
  return segments;
}

// The first segment of 16 lines as a packet (coherent), the rest of each path with rtcIntersect1.
std::uint64_t plain_trace_hybrid(RTCScene scene, const ls::Ray* rays, std::size_t n, glm::vec3* out) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  RTCIntersectContext ctx1;
  rtcInitIntersectContext(&ctx1);
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  std::uint64_t segments = 0;
  for (std::size_t b = 0; b < n; b += 16) {
    const std::size_t m = std::min<std::size_t>(16, n - b);
    Path path[16];
    for (std::size_t i = 0; i < 16; ++i) {
      valid[i] = i < m ? -1 : 0;
      if (i < m) path[i] = start_path(rays[b + i]);
      const Path& p = path[i];
      rh.ray.org_x[i] = p.ox, rh.ray.org_y[i] = p.oy, rh.ray.org_z[i] = p.oz;
      rh.ray.dir_x[i] = p.dx, rh.ray.dir_y[i] = p.dy, rh.ray.dir_z[i] = p.dz;
      rh.ray.tnear[i] = 0.0f;
      rh.ray.tfar[i] = valid[i] ? std::numeric_limits<float>::infinity() : -1.0f;
      rh.ray.mask[i] = ~0u, rh.ray.flags[i] = 0, rh.ray.time[i] = 0.0f;
      rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID, rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, scene, &ctx, &rh);
    segments += m;
    for (std::size_t i = 0; i < m; ++i) {
      Path& p = path[i];
      if (plain_step(p, rh.hit.geomID[i], rh.ray.tfar[i], rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i])) {
        for (;;) {
          RTCRayHit r1;
          r1.ray.org_x = p.ox, r1.ray.org_y = p.oy, r1.ray.org_z = p.oz;
          r1.ray.dir_x = p.dx, r1.ray.dir_y = p.dy, r1.ray.dir_z = p.dz;
          r1.ray.tnear = 0.0f, r1.ray.tfar = std::numeric_limits<float>::infinity();
          r1.ray.time = 0.0f, r1.ray.mask = ~0u, r1.ray.id = 0, r1.ray.flags = 0;
          r1.hit.geomID = RTC_INVALID_GEOMETRY_ID, r1.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
          rtcIntersect1(scene, &ctx1, &r1);
          ++segments;
          if (!plain_step(p, r1.hit.geomID, r1.ray.tfar, r1.hit.Ng_x, r1.hit.Ng_y, r1.hit.Ng_z)) break;
        }
      }
      plain_finish(p, out[b + i]);
    }
  }
  return segments;
}

std::uint64_t plain_trace(Query q, RTCScene scene, const ls::Ray* rays, std::size_t n, glm::vec3* out) {
  switch (q) {
    case Query::one: return plain_trace_one(scene, rays, n, out);
    case Query::packet: return plain_trace_16(scene, rays, n, out);
    case Query::hybrid: return plain_trace_hybrid(scene, rays, n, out);
  }
  return 0;
}

// ---- the objects ------------------------------------------------------------------------------

struct Object {
  std::string name;
  ls::TriangleMesh mesh;  // empty for the analytic sphere
  ls::Scene scene;
  std::unique_ptr<ls::Tracer> tracer;
  std::unique_ptr<PlainScene> plain;
  std::unique_ptr<ls::LightField<Code, ls::TwoPlane>> field;  // the slab: its lines, and BM_bake_library's output
  glm::dvec3 center{0.0};
  double radius = 1.0;
  std::vector<glm::vec3> plain_out;  // per line (plain bake) / per pixel (plain frame)

  explicit Object(int k) : name(kObjectNames[k]) {
    const bool analytic = k == 1;
    if (k == 0) mesh = normalized(ls::load_mesh(data_dir() / "bunny.obj"));
    if (k == 2) mesh = ls::make_icosphere(ls::Sphere{glm::vec3(0.0f), 1.0f}, 6, /*smooth=*/false);
    if (analytic)
      scene.add(ls::Sphere{glm::vec3(0.0f), 1.0f}, ls::Material::glass(kIor));
    else
      scene.add(mesh, ls::Material::glass(kIor));
    tracer = std::make_unique<ls::Tracer>(scene, ls::TraceOptions{.max_interactions = kMaxInteractions, .channel = 1});
    center = scene.origin();
    radius = scene.radius();
    plain = std::make_unique<PlainScene>(analytic ? nullptr : &mesh, PlainSphere{0.0f, 0.0f, 0.0f, 1.0f});
    const ls::Sphere bound{glm::vec3(center), static_cast<float>(radius)};
    field = std::make_unique<ls::LightField<Code, ls::TwoPlane>>(ls::fit_slab(bound, {0, 0, 1}, 35.0f, {16, 16}, {64, 64}));
  }

  std::size_t lines() const { return field->size(); }
  std::size_t rows() const { return lines() / field->extents()[0]; }

  // The lines of the baker's row `row` (u fastest; rows over v, then s, then t).
  void row_lines(std::size_t row, std::vector<ls::Ray>& out) const {
    const auto e = field->extents();
    ls::Extents<4> idx{0, static_cast<std::uint32_t>(row % e[1]), static_cast<std::uint32_t>(row / e[1] % e[2]),
                       static_cast<std::uint32_t>(row / e[1] / e[2])};
    thread_local std::vector<std::uint32_t> us, vs;
    thread_local std::vector<ls::Ray> queries;
    out.resize(e[0]);
    us.resize(e[0]);
    vs.assign(e[0], idx[1]);
    queries.resize(e[0]);
    for (std::uint32_t u = 0; u < e[0]; ++u) us[u] = u;
    // The baker's own line setup (several lines at a time), so that both sides pay the same for it.
    ls::detail::sample_lines(field->param(), idx[2], idx[3], us.data(), vs.data(), e[0], center, radius, queries.data(),
                             out.data());
  }

  // The plain bake: every line of the slab, in parallel over chunks of rows.
  std::uint64_t plain_bake(Query q) {
    plain_out.resize(lines());
    std::atomic<std::uint64_t> segments{0};
    const std::size_t row_len = field->extents()[0];
    ls::parallel_for(ls::Parallel{.threads = kThreads}, rows(), 8, [&](std::size_t b, std::size_t e) {
      std::vector<ls::Ray> row;
      std::uint64_t local = 0;
      for (std::size_t r = b; r < e; ++r) {
        row_lines(r, row);
        local += plain_trace(q, plain->handle(), row.data(), row.size(), plain_out.data() + r * row_len);
      }
      segments.fetch_add(local, std::memory_order_relaxed);
    });
    return segments.load();
  }

  // The plain frame: the camera's rays traced and shaded like render_reference with Refract.
  std::uint64_t plain_frame(const ls::PinholeCamera& cam, std::vector<glm::vec3>& pixels) {
    plain_out.resize(cam.pixel_count());
    pixels.resize(cam.pixel_count());
    std::atomic<std::uint64_t> segments{0};
    ls::parallel_for(ls::Parallel{.threads = kThreads}, cam.height(), 4, [&](std::size_t b, std::size_t e) {
      std::vector<ls::Ray> rays(cam.width());
      std::uint64_t local = 0;
      for (std::size_t row = b; row < e; ++row) {
        cam.generate_rows(static_cast<std::uint32_t>(row), static_cast<std::uint32_t>(row + 1), rays);
        glm::vec3* dir = plain_out.data() + row * cam.width();
        local += plain_trace_16(plain->handle(), rays.data(), rays.size(), dir);
        glm::vec3* px = pixels.data() + row * cam.width();
        for (std::uint32_t x = 0; x < cam.width(); ++x)
          px[x] = environment(dir[x] == glm::vec3(0.0f) ? rays[x].direction : glm::normalize(dir[x]));
      }
      segments.fetch_add(local, std::memory_order_relaxed);
    });
    return segments.load();
  }

  // Library and plain loop, line by line: same coverage, same outgoing direction (a loose check:
  // the library refines hit points and offsets differently, so a few chaotic paths differ).
  void check() {
    const std::uint64_t plain_segments = plain_bake(Query::packet);
    std::vector<ls::Ray> row;
    std::vector<ls::TraceResult> res;
    std::size_t coverage_differs = 0, direction_differs = 0, covered = 0;
    std::uint64_t lib_segments = 0;
    for (std::size_t r = 0; r < rows(); ++r) {
      row_lines(r, row);
      res.resize(row.size());
      tracer->trace(row, res);
      for (std::size_t u = 0; u < row.size(); ++u) {
        const ls::TraceResult& t = res[u];
        const glm::vec3 p = plain_out[r * row.size() + u];
        lib_segments += t.segments;
        const bool plain_hit = p != glm::vec3(0.0f);
        covered += t.hit();
        if (t.hit() != plain_hit) {
          ++coverage_differs;
        } else if (t.hit() && t.valid() && glm::length(glm::normalize(p) - t.out.direction) > 1e-2f) {
          ++direction_differs;
        }
      }
    }
    std::printf("check %-10s: %zu lines, %zu covered; coverage differs on %zu, direction (> 0.01) on %zu; "
                "segments library %llu, plain %llu (%.4f)\n",
                name.c_str(), lines(), covered, coverage_differs, direction_differs,
                static_cast<unsigned long long>(lib_segments), static_cast<unsigned long long>(plain_segments),
                double(lib_segments) / double(plain_segments));
    if (coverage_differs + direction_differs > lines() / 100) {
      std::fprintf(stderr, "library and plain loop disagree on more than 1%% of the lines: not timing\n");
      std::exit(1);
    }
  }

  static Object& get(int k) {
    static std::unique_ptr<Object> objects[3];
    if (!objects[k]) {
      objects[k] = std::make_unique<Object>(k);
      objects[k]->check();
    }
    return *objects[k];
  }
};

// Per benchmark name: the segments (or pixels) of one iteration, for the summary.
std::map<std::string, double>& work_per_iteration() {
  static std::map<std::string, double> m;
  return m;
}

void set_counters(benchmark::State& state, const std::string& key, std::uint64_t segments_per_iteration,
                  std::size_t lines) {
  state.counters["segments/s"] =
      benchmark::Counter(double(segments_per_iteration) * double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["seg/line"] = double(segments_per_iteration) / double(lines);
  work_per_iteration()[key] = double(segments_per_iteration);
}

void BM_bake_library(benchmark::State& state) {
  Object& ob = Object::get(static_cast<int>(state.range(0)));
  ls::BakeOptions options;
  options.exec = ls::Parallel{.threads = kThreads};
  std::uint64_t segments = 0;
  // Into a field held across iterations (bake_into), as the plain loop writes into a held buffer:
  // both sides trace and store, neither allocates.
  for (auto _ : state) {
    const auto stats = ls::bake_into(*ob.tracer, std::span<ls::LightField<Code, ls::TwoPlane>>(ob.field.get(), 1), options);
    segments = stats.segments;
    benchmark::DoNotOptimize(ob.field->storage().data());
    benchmark::ClobberMemory();
  }
  set_counters(state, "BM_bake_library/object:" + std::to_string(state.range(0)), segments, ob.lines());
}

void BM_bake_plain(benchmark::State& state) {
  Object& ob = Object::get(static_cast<int>(state.range(0)));
  const auto q = static_cast<Query>(state.range(1));
  std::uint64_t segments = 0;
  for (auto _ : state) {
    segments = ob.plain_bake(q);
    benchmark::DoNotOptimize(ob.plain_out.data());
    benchmark::ClobberMemory();
  }
  set_counters(state,
               "BM_bake_plain/object:" + std::to_string(state.range(0)) + "/query:" + std::to_string(state.range(1)),
               segments, ob.lines());
}

void BM_frame_library(benchmark::State& state) {
  Object& ob = Object::get(static_cast<int>(state.range(0)));
  const ls::PinholeCamera cam = make_camera();
  std::uint64_t segments = 0;
  for (auto _ : state) {
    auto img = ls::render_reference(ob.scene, cam, environment, ls::shading::Refract{},
                                    ls::TraceOptions{.max_interactions = kMaxInteractions, .channel = 1},
                                    ls::Parallel{.threads = kThreads});
    segments = img.stats.segments;
    benchmark::DoNotOptimize(img.pixels.data());
  }
  set_counters(state, "BM_frame_library/object:" + std::to_string(state.range(0)), segments, cam.pixel_count());
}

void BM_frame_plain(benchmark::State& state) {
  Object& ob = Object::get(static_cast<int>(state.range(0)));
  const ls::PinholeCamera cam = make_camera();
  std::vector<glm::vec3> pixels;
  std::uint64_t segments = 0;
  for (auto _ : state) {
    segments = ob.plain_frame(cam, pixels);
    benchmark::DoNotOptimize(pixels.data());
    benchmark::ClobberMemory();
  }
  set_counters(state, "BM_frame_plain/object:" + std::to_string(state.range(0)), segments, cam.pixel_count());
}

void common(benchmark::internal::Benchmark* b) {
  b->Unit(benchmark::kMillisecond)
      ->UseRealTime()
      ->MeasureProcessCPUTime()
      ->MinTime(0.3)
      ->Repetitions(7)
      ->ReportAggregatesOnly(true);
}

BENCHMARK(BM_bake_library)->ArgNames({"object"})->DenseRange(0, 2)->Apply(common);
BENCHMARK(BM_bake_plain)
    ->ArgNames({"object", "query"})
    ->ArgsProduct({{0, 1, 2}, {0, 1, 2}})
    ->Apply(common);
BENCHMARK(BM_frame_library)->ArgNames({"object"})->DenseRange(0, 2)->Apply(common);
BENCHMARK(BM_frame_plain)->ArgNames({"object"})->DenseRange(0, 2)->Apply(common);

// Collects medians so that the library / plain ratios are printed at the end.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  explicit RatioReporter(bool color) : ConsoleReporter(color ? OO_ColorTabular : OO_Tabular) {}
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs)
      if (r.aggregate_name == "median") {
        const std::string key = r.run_name.function_name + "/" + r.run_name.args;
        medians_[key] = r.GetAdjustedRealTime();
        cpu_medians_[key] = r.GetAdjustedCPUTime();
      }
    ConsoleReporter::ReportRuns(runs);
  }
  void print_ratios() const {
    for (const bool cpu : {false, true}) {
      std::printf("\nBaking, M segments per second, %u threads, 1M lines of a 16x16 (s,t) x 64x64 (u,v) slab, medians of\n"
                  "one run; %s\n",
                  kThreads,
                  cpu ? "from process CPU time (segments / (CPU s / 2)): what the 2 cores give when not shared"
                      : "from real time");
      std::printf("%-11s %9s %9s %9s %9s %8s %8s %8s\n", "object", "library", "plain1", "plain16", "plain16+1",
                  "lib/p16", "lib/p1", "lib/p16+1");
      for (int k = 0; k < 3; ++k) {
        const std::string o = "/object:" + std::to_string(k);
        const double lib = rate("BM_bake_library" + o, cpu), p1 = rate("BM_bake_plain" + o + "/query:0", cpu),
                     p16 = rate("BM_bake_plain" + o + "/query:1", cpu), p161 = rate("BM_bake_plain" + o + "/query:2", cpu);
        if (!(lib > 0 && p16 > 0)) continue;
        std::printf("%-11s %9.2f %9.2f %9.2f %9.2f %8.3f %8.3f %8.3f\n", kObjectNames[k], lib / 1e6, p1 / 1e6,
                    p16 / 1e6, p161 / 1e6, lib / p16, lib / p1, lib / p161);
      }
    }
    std::printf("(plain1 / plain16 = rtcIntersect1 / rtcIntersect16 loops; plain16+1 = the first segment of 16 lines\n"
                " by rtcIntersect16, the rest by rtcIntersect1. Target: lib/p16 >= 0.8 and library >= 10 M segments/s)\n");
    std::printf("\nDirect reference, %ux%u, up to %u interactions, median ms per frame (real time; in brackets\n"
                "process CPU time / 2); plain = the rtcIntersect16 loop with the same environment; ratios < 1: library faster\n",
                kImage, kImage, kMaxInteractions);
    std::printf("%-11s %18s %18s %8s %8s %11s %11s\n", "object", "library ms", "plain ms", "lib/pl", "(cpu)",
                "lib Mseg/s", "pl Mseg/s");
    for (int k = 0; k < 3; ++k) {
      const std::string l = "BM_frame_library/object:" + std::to_string(k), p = "BM_frame_plain/object:" + std::to_string(k);
      if (!medians_.count(l) || !medians_.count(p)) continue;
      std::printf("%-11s %8.2f (%7.2f) %8.2f (%7.2f) %8.3f %8.3f %11.2f %11.2f\n", kObjectNames[k], medians_.at(l),
                  cpu_medians_.at(l) / kThreads, medians_.at(p), cpu_medians_.at(p) / kThreads,
                  medians_.at(l) / medians_.at(p), cpu_medians_.at(l) / cpu_medians_.at(p), rate(l, false) / 1e6,
                  rate(p, false) / 1e6);
    }
  }

 private:
  // Segments per second from the median time (ms) and the segments of one iteration; with `cpu`,
  // from the median process CPU time spread over the threads.
  double rate(const std::string& name, bool cpu) const {
    const auto& m = cpu ? cpu_medians_ : medians_;
    const auto t = m.find(name);
    const auto w = work_per_iteration().find(name);
    if (t == m.end() || w == work_per_iteration().end()) return 0.0;
    return w->second / (t->second * 1e-3 / (cpu ? kThreads : 1));
  }
  std::map<std::string, double> medians_, cpu_medians_;
};

}  // namespace

int main(int argc, char** argv) {
  // Repetitions interleaved by default, so that the load of a shared machine spreads over all
  // configurations alike (--benchmark_enable_random_interleaving=false to turn it off).
  std::vector<char*> args(argv, argv + argc);
  static char interleave[] = "--benchmark_enable_random_interleaving=true";
  if (std::none_of(args.begin(), args.end(), [](const char* a) { return std::strstr(a, "random_interleaving"); }))
    args.insert(args.begin() + 1, interleave);
  argc = static_cast<int>(args.size());
  args.push_back(nullptr);
  argv = args.data();
  const bool color = lightslab_bench::reporter_color(argc, argv);
  benchmark::Initialize(&argc, argv);
  RatioReporter reporter(color);
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print_ratios();
  benchmark::Shutdown();
  return 0;
}
