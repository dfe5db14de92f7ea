// SPDX-License-Identifier: MIT
// The hard-case suite's bad inputs, traced (issue 8, item 3: "denormal and huge coordinates; NaN
// and infinity in every input"): the Embree tracer with NaN and infinite origins and directions,
// directions of denormal to FLT_MAX length and origins up to FLT_MAX away; a baked field queried
// with such rays; the two-pass renderer and the direct reference from cameras 1e20 to FLT_MAX
// away, with a denormal field of view, inside the object or looking away, and the cameras and
// lights they refuse. Each case group prints what it measured and asserts a bound: the documented
// flag (miss, invalid, coverage 0, an Error at the boundary) or a finite result within k epsilon
// of its ordinary twin, never NaN pixels, out-of-range indices or undefined behaviour.
// (Held elsewhere: NaN origin / infinite direction / zero direction of one ray in
// tracer_test.InvalidRaysPassUnchanged, far-from-origin scenes in tracer_test.)
#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/bake/surroundings.hpp>
#include <lightslab/bake/tracer.hpp>
#include <lightslab/core/camera.hpp>
#include <lightslab/core/mesh.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/relight.hpp>
#include <lightslab/render/two_pass.hpp>

#include "support/measure.hpp"
#include "support/hard_inputs.hpp"

namespace ls = lightslab;
using ls::QueryStatus;
using ls::Ray;
using namespace lightslab::test;  // tests/support: the shared hard inputs, within_bound

namespace {

double angle(const glm::vec3& a, const glm::vec3& b) {
  const glm::dvec3 x = glm::normalize(glm::dvec3(a)), y = glm::normalize(glm::dvec3(b));
  return std::atan2(glm::length(glm::cross(x, y)), glm::dot(x, y));
}

/// Every field of two trace results, bit for bit.
bool same_result(const ls::TraceResult& a, const ls::TraceResult& b) {
  return same_bits(a.out, b.out) && a.end == b.end && a.interactions == b.interactions && a.segments == b.segments &&
         same_bits(a.fresnel, b.fresnel) && same_bits(a.transmittance, b.transmittance) &&
         same_bits(a.reflected, b.reflected) && same_bits(a.first_point, b.first_point) &&
         same_bits(a.first_normal, b.first_normal);
}

/// Rays with NaN or an infinity in one component of the origin or the direction, and zero directions.
std::vector<Ray> non_finite_rays() {
  const Ray base{{0.1f, 0.2f, 5.0f}, {0.0f, 0.0f, -1.0f}};
  std::vector<Ray> rays = non_finite_variants(base);
  rays.push_back({base.origin, glm::vec3(0.0f)});
  rays.push_back({base.origin, glm::vec3(-0.0f)});
  return rays;
}

/// Rays from z = 5 towards points of the unit disk around the z axis (most hit a unit sphere).
std::vector<Ray> ordinary_rays() {
  std::vector<Ray> rays;
  for (int i = 0; i < 24; ++i) {
    const float a = 0.7f * float(i), r = 1.1f * float(i % 8) / 8.0f;
    const glm::vec3 o(0.05f * float(i % 3), -0.04f * float(i % 5), 5.0f);
    const glm::vec3 t(r * std::cos(a), r * std::sin(a), 0.0f);
    rays.push_back({o, glm::normalize(t - o)});
  }
  return rays;
}

}  // namespace

// =============================================================================================
// The tracer (bake/tracer.hpp): NaN and infinity anywhere pass unchanged as a miss with no segment
// traced (one ray and in packets); a direction of any finite non-zero length traces exactly the
// path of its rescaled self; origins 1e3 to FLT_MAX away give finite, flagged results.
TEST(HardInputsTraced, TracerWithNonFiniteTinyAndHugeRays) {
  ls::Scene sphere_scene, mesh_scene;
  sphere_scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  mesh_scene.add(ls::make_icosphere({{0, 0, 0}, 1.0f}, 2, true), ls::Material::glass(1.5f));
  for (ls::Scene* scene : {&sphere_scene, &mesh_scene}) {
    const char* name = scene == &sphere_scene ? "analytic sphere" : "icosphere (320 triangles)";
    SCOPED_TRACE(name);
    const ls::Tracer tracer(*scene);

    // NaN and infinity: a miss, unchanged, no segment traced; in packets too.
    const std::vector<Ray> bad = non_finite_rays();
    std::vector<ls::TraceResult> packet(bad.size());
    tracer.trace(bad, packet, ls::Packets::whole_paths);
    for (std::size_t i = 0; i < bad.size(); ++i) {
      for (const ls::TraceResult& r : {tracer.trace(bad[i]), packet[i]}) {
        EXPECT_EQ(r.end, ls::PathEnd::miss) << str(bad[i]);
        EXPECT_EQ(r.segments, 0) << str(bad[i]);
        EXPECT_TRUE(same_bits(r.out, bad[i])) << str(bad[i]);
      }
    }

    // Directions of denormal to FLT_MAX length trace exactly as their rescaled selves.
    int scaled = 0, hits = 0;
    for (const Ray& r : ordinary_rays())
      for (const float k : {0x1p-140f, 1e-30f, 1e30f, big}) {
        const Ray q{r.origin, r.direction * k};
        if (q.direction == glm::vec3(0.0f)) continue;
        const ls::TraceResult a = tracer.trace(q), b = tracer.trace(Ray{q.origin, rescaled(q.direction)});
        if (b.end == ls::PathEnd::miss) {  // a miss keeps its own incoming ray
          ASSERT_EQ(a.end, ls::PathEnd::miss) << str(q);
          ASSERT_TRUE(same_bits(a.out, q) && a.segments == b.segments) << str(q);
        } else {
          ASSERT_TRUE(same_result(a, b)) << str(q) << ": " << ls::to_string(a.end) << " " << str(a.out) << " against "
                                         << ls::to_string(b.end) << " " << str(b.out);
        }
        hits += a.hit();
        ++scaled;
      }
    std::printf("[ measure  ] Tracer::trace (%s): %zu rays with NaN or infinity (single and packets): miss, unchanged, "
                "0 segments; %d directions scaled by 2^-140 .. FLT_MAX (%d hits): results bit-identical to the "
                "rescaled direction's\n",
                name, bad.size(), scaled, hits);

    // Origins far away on the axis, looking at the object: a finite, valid or flagged result;
    // the exit direction against the same line started at z = 5.
    const Ray near{{0.3f, 0.2f, 5.0f}, {0.0f, 0.0f, -1.0f}};
    const ls::TraceResult want = tracer.trace(near);
    ASSERT_EQ(want.end, ls::PathEnd::exit);
    char line[512];
    int at = std::snprintf(line, sizeof line, "[ measure  ] Tracer::trace (%s): origin z from 1e3 to FLT_MAX along the line "
                           "(0.3, 0.2, z) -> -z: exit direction error against z = 5 (rad; bound 1e-3 at 1e3, 1e-5 beyond):", name);
    for (const float z : {1e3f, 1e6f, 1e10f, 1e20f, 1e30f, 1e38f, big}) {
      const ls::TraceResult r = tracer.trace(Ray{{0.3f, 0.2f, z}, {0.0f, 0.0f, -1.0f}});
      ASSERT_TRUE(finite(r.out.origin) && finite(r.out.direction)) << z << ": " << str(r.out);
      ASSERT_LE(unit_error(r.out.direction), 4 * eps) << z;
      const double err = r.end == ls::PathEnd::exit ? angle(r.out.direction, want.out.direction) : -1.0;
      at += std::snprintf(line + at, sizeof line - std::size_t(at), " %g: %s %.2g%s", double(z), ls::to_string(r.end), err,
                          z == big ? "\n" : ",");
      // Up to 65536 scene radii Embree traces from the origin itself (the hit's t resolved to about
      // z epsilon); beyond, the tracer starts at the bounding sphere, found in double.
      EXPECT_EQ(r.end, ls::PathEnd::exit) << z;
      EXPECT_LE(err, z <= 1e3f ? 1e-3 : 1e-5) << z;
    }
    std::fputs(line, stdout);
    // Far away and looking past or away from the object: a miss, unchanged.
    for (const Ray& r : {Ray{{1e30f, 1e30f, 1e30f}, {1.0f, 0.0f, 0.0f}}, Ray{{big, -big, big}, {0.0f, 1.0f, 0.0f}},
                         Ray{{0.0f, 0.0f, 1e30f}, {0.0f, 0.0f, 1.0f}}, Ray{{-big, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}}}) {
      const ls::TraceResult t = tracer.trace(r);
      EXPECT_EQ(t.end, ls::PathEnd::miss) << str(r);
      EXPECT_TRUE(same_bits(t.out, r)) << str(r);
    }
    // Far away, aimed at the object from FLT_MAX off every axis: finite, whatever the end.
    for (const Ray& r : {Ray{{big, big, big}, -glm::normalize(glm::vec3(1.0f))},
                         Ray{{-1e30f, 1e30f, -1e30f}, glm::normalize(glm::vec3(1.0f, -1.0f, 1.0f))}}) {
      const ls::TraceResult t = tracer.trace(r);
      EXPECT_TRUE(finite(t.out.origin) && finite(t.out.direction) && finite(t.first_point)) << str(r);
      std::printf("[ measure  ] Tracer::trace (%s): %s: %s, out %s, finite\n", name, str(r).c_str(), ls::to_string(t.end),
                  str(t.out.direction).c_str());
    }
  }
}

// =============================================================================================
// The near-field surroundings (bake/surroundings.hpp), Embree's other user: NaN and infinity see
// nothing (the background), directions of any length see what their rescaled selves see, origins
// 1e20 to FLT_MAX away see what the near origin on the same line sees, at their own distance.
TEST(HardInputsTraced, SurroundingsWithNonFiniteTinyAndHugeRays) {
  ls::Surroundings sur;
  sur.add_quad({-1, -1, 0}, {2, 0, 0}, {0, 2, 0}, ls::Diffuse{nullptr, {0.8f, 0.6f, 0.4f}});
  sur.add_light(ls::Light::directional({0.2f, 0.1f, 1.0f}, glm::vec3(1.0f)));
  sur.set_ambient(glm::vec3(0.1f));
  sur.commit();
  const auto background = [](const glm::vec3& d) { return glm::vec3(0.5f) + 0.5f * d; };
  const ls::SurroundingsRadiance radiance(&sur, background);
  std::vector<Ray> all;  // every ray below, traced again in packets at the end
  int bad = 0;
  for (const Ray& r : non_finite_rays()) {
    EXPECT_FALSE(sur.trace(r).hit) << str(r);
    all.push_back(r);
    ++bad;
  }
  int scaled = 0;
  for (const Ray& r : ordinary_rays())
    for (const float k : {0x1p-140f, 1e-30f, 1e30f, big}) {
      const Ray q{r.origin, r.direction * k};
      if (q.direction == glm::vec3(0.0f)) continue;
      const ls::SurroundingsHit a = sur.trace(q), b = sur.trace(Ray{q.origin, rescaled(q.direction)});
      ASSERT_TRUE(a.hit == b.hit && same_bits(a.distance, b.distance) && same_bits(a.radiance, b.radiance)) << str(q);
      ASSERT_TRUE(same_bits(radiance(q), radiance(Ray{q.origin, rescaled(q.direction)}))) << str(q);
      all.push_back(q);
      ++scaled;
    }
  // A miss with a huge direction sees the background along its unit direction.
  const Ray up{{0, 0, 5}, {0, 0, 1e30f}};
  EXPECT_EQ(radiance(up), background(glm::vec3(0, 0, 1)));
  const ls::SurroundingsHit near = sur.trace(Ray{{0.2f, 0.3f, 5.0f}, {0, 0, -1}});
  ASSERT_TRUE(near.hit);
  double worst = 0.0;
  for (const float z : {1e20f, 1e30f, 1e38f, big}) {
    const ls::SurroundingsHit h = sur.trace(Ray{{0.2f, 0.3f, z}, {0, 0, -1}});
    ASSERT_TRUE(h.hit) << z;
    EXPECT_TRUE(same_bits(h.radiance, near.radiance)) << z << ": " << str(h.radiance) << " against " << str(near.radiance);
    worst = std::max(worst, std::abs(double(h.distance) / double(z) - 1.0));
    EXPECT_FALSE(sur.trace(Ray{{0.2f, 0.3f, z}, {0, 0, 1}}).hit) << "pointing away from " << z;
    EXPECT_FALSE(sur.trace(Ray{{5.0f, 0.3f, z}, {0, 0, -1}}).hit) << "passing by from " << z;
    for (const Ray& r : {Ray{{0.2f, 0.3f, z}, {0, 0, -1}}, Ray{{0.2f, 0.3f, z}, {0, 0, 1}}, Ray{{5.0f, 0.3f, z}, {0, 0, -1}}})
      all.push_back(r);
  }
  // The same rays in packets of 16 (the nonfinite ones beside finite ones in a packet): each the
  // per-ray call's result, bit for bit (one quad: no edge is shared by two of its triangles that a
  // ray here meets).
  std::vector<ls::SurroundingsHit> batch(all.size());
  sur.trace(all, batch);
  int hits = 0;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const ls::SurroundingsHit one = sur.trace(all[i]);
    ASSERT_TRUE(one.hit == batch[i].hit && same_bits(one.distance, batch[i].distance) &&
                same_bits(one.radiance, batch[i].radiance))
        << str(all[i]) << " (ray " << i << " of the batch)";
    hits += one.hit;
  }
  EXPECT_GT(hits, 0);
  EXPECT_LT(hits, int(all.size()));
  std::vector<ls::SurroundingsHit> wrong(all.size() + 1);
  EXPECT_THROW(sur.trace(all, wrong), ls::Error);
  std::printf("[ measure  ] Surroundings::trace / SurroundingsRadiance: %d rays with NaN or infinity: nothing seen; %d "
              "directions scaled by 2^-140 .. FLT_MAX: bit-identical to the rescaled direction's; origins 1e20 to "
              "FLT_MAX away on the line (0.2, 0.3, z) -> -z: the near origin's radiance bit for bit, distance relative "
              "error %.3g (bound %.3g); all %zu traced again in packets of 16: the same bits\n",
              bad, scaled, worst, 2 * eps, all.size());
  EXPECT_LE(worst, 2 * eps);
}

// =============================================================================================
// A baked field (bake/bake.hpp) queried with the rays of the tracer test: NaN and infinity give
// invalid and the zero value, scaled directions the value of their rescaled selves, huge origins
// on a line through the slab the value of that line; batch == single.
TEST(HardInputsTraced, BakedFieldQueriedWithExtremeRays) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  const ls::Tracer tracer(scene);
  const ls::TwoPlane slab = ls::fit_slab(ls::Sphere{{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {4, 4}, {8, 8});
  auto baked = ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slab);
  const auto& field = baked.slabs[0];
  std::vector<Ray> rays = non_finite_rays();
  const std::size_t n_bad = rays.size();
  int scaled = 0, far = 0;
  double worst = 0.0;
  for (const Ray& r : ordinary_rays()) {
    rays.push_back(r);
    for (const float k : {0x1p-140f, 1e-30f, 1e30f, big}) {
      const Ray q{r.origin, r.direction * k};
      if (q.direction == glm::vec3(0.0f)) continue;
      const auto a = field.lookup(q), b = field.lookup(Ray{q.origin, rescaled(q.direction)});
      ASSERT_EQ(a.status, b.status) << str(q);
      worst = std::max({worst, double(std::abs(a.value.coverage - b.value.coverage)),
                        double(glm::length(a.value.value - b.value.value))});
      rays.push_back(q);
      ++scaled;
    }
  }
  // Origins 1e30 and FLT_MAX away on the axis: the same line as from z = 5 (x and y exact).
  for (const float z : {1e30f, big}) {
    const Ray r{{0.3f, 0.2f, z}, {0.0f, 0.0f, -1.0f}};
    const auto a = field.lookup(r), b = field.lookup(Ray{{0.3f, 0.2f, 5.0f}, {0.0f, 0.0f, -1.0f}});
    EXPECT_EQ(a.status, QueryStatus::ok) << z;
    EXPECT_TRUE(same_bits(a.value, b.value)) << z;
    rays.push_back(r);
    ++far;
  }
  std::vector<ls::CoveredValue<glm::vec3>> batch(rays.size());
  std::vector<QueryStatus> status(rays.size());
  field.lookup(std::span<const Ray>(rays), std::span(batch), std::span(status), ls::Linear{}, ls::Parallel{.threads = 2, .grain = 3});
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const auto l = field.lookup(rays[i]);
    ASSERT_TRUE(same_bits(l.value, batch[i]) && l.status == status[i]) << str(rays[i]);
    ASSERT_TRUE(l.value.coverage >= 0.0f && l.value.coverage <= 1.0f + 1e-6f) << str(rays[i]);
    ASSERT_TRUE(l.value.value == glm::vec3(0.0f) || (finite(l.value.value) && unit_error(l.value.value) <= 4 * eps))
        << str(rays[i]);
    if (i < n_bad) {
      EXPECT_EQ(l.status, QueryStatus::invalid) << str(rays[i]);
      EXPECT_TRUE(l.value.value == glm::vec3(0.0f) && l.value.coverage == 0.0f) << str(rays[i]);
    }
  }
  std::printf("[ measure  ] baked LightField<Covered<Direction3<half>>> (sphere, 4x4 x 8x8) lookup: %zu rays with NaN or "
              "infinity: invalid, zero value; %d directions scaled by 2^-140 .. FLT_MAX: worst difference from the "
              "rescaled direction's value %.3g (bound 1e-5); %d origins 1e30 and FLT_MAX away: the near line's value "
              "bit for bit; %zu in all, batch == single, coverage in [0, 1], directions unit or zero (bake: %llu lines, "
              "%llu hits)\n",
              n_bad, scaled, worst, far, rays.size(), static_cast<unsigned long long>(baked.stats.lines),
              static_cast<unsigned long long>(baked.stats.hits));
  EXPECT_LE(worst, 1e-5);
}

// =============================================================================================
// The renderers at extreme cameras: a camera with a NaN or infinite eye, target, up or field of
// view is refused where it is made (PinholeCamera throws), so the two-pass renderer and the direct
// reference never see one; cameras 1e20 to FLT_MAX away, with a denormal field of view, inside the
// object or looking away render finite pixels with coverage in [0, 1] in both, and where no ray
// reaches the object every pixel is the environment along its ray. Relighting refuses NaN lights.
TEST(HardInputsTraced, RenderersAtExtremeCamerasRefuseOrDegrade) {
  for (const glm::vec3& eye : {glm::vec3(nan_, 0, 3), glm::vec3(0, inf, 3), glm::vec3(0, 0, -inf)}) {
    try {
      (void)ls::PinholeCamera(eye, {0, 0, 0}, {0, 1, 0}, 30.0f, 8, 8);
      ADD_FAILURE() << "a camera at " << str(eye) << " was made";
    } catch (const ls::Error& e) {
      std::printf("[ measure  ] PinholeCamera (for render_two_pass / render_reference): eye %s: refused: %s\n",
                  str(eye).c_str(), e.what());
      EXPECT_NE(std::string(e.what()).find("finite"), std::string::npos) << e.what();
    }
  }
  for (const float fov : {nan_, inf, -den, 0.0f}) EXPECT_THROW(ls::PinholeCamera({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, fov, 8, 8), ls::Error) << fov;

  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  const ls::Tracer tracer(scene);
  const ls::TwoPlane slab = ls::fit_slab(ls::Sphere{{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {4, 4}, {8, 8});
  using Refr = ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane>;
  using Refl = ls::LightField<ls::Covered<ls::Reflection<ls::Half>>, ls::TwoPlane>;
  using Env = ls::EnvironmentMap<ls::LatLong>;
  const Refr refr = std::move(ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slab).slabs[0]);
  const Refl refl = std::move(ls::bake<ls::Covered<ls::Reflection<ls::Half>>>(tracer, slab).slabs[0]);
  Env env(ls::LatLong(32, 16));
  env.fill([](const glm::vec3& d) { return glm::vec3(0.6f + 0.4f * d.x, 0.5f + 0.5f * d.y, 0.7f - 0.3f * d.z); }, ls::Serial{});
  const auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };

  struct CamCase {
    const char* what;
    glm::vec3 eye, target;
    float fov;
    bool background_only;  // no pixel's ray can reach the object
  };
  const std::vector<CamCase> cams = {
      {"eye 1e20 away on the slab's axis", {0, 0, 1e20f}, {0, 0, 0}, 10.0f, false},
      {"eye 1e30 away on the slab's axis", {0, 0, 1e30f}, {0, 0, 0}, 10.0f, false},
      {"eye FLT_MAX away on the slab's axis", {0, 0, big}, {0, 0, 0}, 10.0f, false},
      {"eye FLT_MAX away off every axis", {big, -big, big}, {0, 0, 0}, 10.0f, false},
      {"eye 1e30 away looking away", {0, 0, 1e30f}, {0, 0, 2e30f}, 60.0f, true},
      {"denormal field of view", {0.01f, 0.02f, 4.0f}, {0, 0, 0}, den, false},
      {"eye at the object's centre", {0, 0, 0}, {0, 0, -1}, 60.0f, false},
      {"eye 1e-40 from the object's centre", {0, 0, 1e-40f}, {0, 0, -1}, 60.0f, false},
  };
  for (const CamCase& c : cams) {
    SCOPED_TRACE(c.what);
    const ls::PinholeCamera cam(c.eye, c.target, {0, 1, 0}, c.fov, 8, 8);
    ls::TwoPassRenderer<Refr, Refl, Env> r(refr, &refl, env);
    const ls::RenderedFrame& frame = r.render(cam, ls::shading::Fresnel{}, ls::Serial{});
    const ls::ReferenceImage ref = ls::render_reference(scene, cam, env_fn, ls::shading::Fresnel{});
    double worst_bg = 0.0, worst_diff = 0.0, cov = 0.0, ref_cov = 0.0;
    const std::vector<Ray> rays = cam.generate();
    for (std::size_t i = 0; i < rays.size(); ++i) {
      ASSERT_TRUE(finite(frame.pixels[i]) && finite(ref.pixels[i])) << i << ": " << str(frame.pixels[i]) << " / " << str(ref.pixels[i]);
      ASSERT_TRUE(frame.coverage[i] >= 0.0f && frame.coverage[i] <= 1.0f + 1e-6f) << i;
      ASSERT_TRUE(ref.coverage[i] == 0.0f || ref.coverage[i] == 1.0f) << i;
      cov += frame.coverage[i];
      ref_cov += ref.coverage[i];
      worst_diff = std::max(worst_diff, double(glm::length(frame.pixels[i] - ref.pixels[i])));
      if (c.background_only) {
        EXPECT_EQ(frame.coverage[i], 0.0f);
        EXPECT_EQ(ref.coverage[i], 0.0f);
        const glm::vec3 bg = env_fn(rays[i].direction);
        worst_bg = std::max({worst_bg, double(glm::length(frame.pixels[i] - bg)), double(glm::length(ref.pixels[i] - bg))});
      }
    }
    std::printf("[ measure  ] render_two_pass / render_reference (Fresnel, 8x8): %s: all pixels finite, coverage %.3g "
                "(two-pass) and %.3g (reference) of 64 pixels, largest pixel difference between them %.3g%s\n",
                c.what, cov, ref_cov, worst_diff,
                c.background_only ? (", background error " + std::to_string(worst_bg) + " (bound 0)").c_str() : "");
    if (c.background_only) {
      EXPECT_EQ(worst_bg, 0.0);
    }
  }

  // A camera 1e30 away with a field of view of 1.6e-28 degrees, which the object fills, sees what
  // a camera 1e4 away with 1.6e-2 degrees sees (both all but orthographic), in both renderers.
  {
    const ls::PinholeCamera far_cam({0, 0, 1e30f}, {0, 0, 0}, {0, 1, 0}, 1.6e-28f, 8, 8);
    const ls::PinholeCamera near_cam({0, 0, 1e4f}, {0, 0, 0}, {0, 1, 0}, 1.6e-2f, 8, 8);
    ls::TwoPassRenderer<Refr, Refl, Env> r_far(refr, &refl, env), r_near(refr, &refl, env);
    const ls::RenderedFrame& f_far = r_far.render(far_cam, ls::shading::Fresnel{}, ls::Serial{});
    const ls::RenderedFrame& f_near = r_near.render(near_cam, ls::shading::Fresnel{}, ls::Serial{});
    const ls::ReferenceImage g_far = ls::render_reference(scene, far_cam, env_fn, ls::shading::Fresnel{});
    const ls::ReferenceImage g_near = ls::render_reference(scene, near_cam, env_fn, ls::shading::Fresnel{});
    double two_pass = 0.0, reference = 0.0, cov = 0.0;
    for (std::size_t i = 0; i < 64; ++i) {
      ASSERT_TRUE(finite(f_far.pixels[i]) && finite(g_far.pixels[i])) << i;
      two_pass = std::max({two_pass, double(glm::length(f_far.pixels[i] - f_near.pixels[i])),
                           double(std::abs(f_far.coverage[i] - f_near.coverage[i]))});
      reference = std::max({reference, double(glm::length(g_far.pixels[i] - g_near.pixels[i])),
                            double(std::abs(g_far.coverage[i] - g_near.coverage[i]))});
      cov += g_far.coverage[i];
    }
    std::printf("[ measure  ] render_two_pass / render_reference (Fresnel, 8x8): eye 1e30 away, field of view 1.6e-28 "
                "degrees (%g of 64 pixels on the object): largest pixel or coverage difference from the view 1e4 away "
                "with 1.6e-2 degrees: two-pass %.3g, reference %.3g (bound 1e-3)\n",
                cov, two_pass, reference);
    EXPECT_GT(cov, 20.0);
    EXPECT_LE(two_pass, 1e-3);
    EXPECT_LE(reference, 1e-3);
  }

  // Relighting and the reference's highlights refuse lights and parameters that cannot give a
  // finite highlight.
  const ls::PinholeCamera cam({0.1f, 0.1f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 30.0f, 4, 4);
  ls::ReferenceImage img = ls::render_reference(scene, cam, env_fn);
  using K = ls::LocalLight::Kind;
  int refused = 0;
  for (const ls::LocalLight& l : {ls::LocalLight{K::point, {0, nan_, 2}, glm::vec3(1.0f)},
                                  ls::LocalLight{K::point, {0, 0, 2}, {inf, 1, 1}},
                                  ls::LocalLight{K::directional, glm::vec3(0.0f), glm::vec3(1.0f)},
                                  ls::LocalLight{K::directional, {0, -inf, 1}, glm::vec3(1.0f)}}) {
    const std::vector<ls::LocalLight> lights = {l};
    try {
      ls::add_highlights(img, scene, cam, lights, ls::lobe::Phong{}, 1.5f);
      ADD_FAILURE() << "add_highlights accepted a light at " << str(l.vector) << " of power " << str(l.power);
    } catch (const ls::Error& e) {
      EXPECT_NE(std::string(e.what()).find("add_highlights"), std::string::npos) << e.what();
      ++refused;
    }
  }
  EXPECT_THROW(ls::add_highlights(img, scene, cam, std::vector<ls::LocalLight>{}, ls::lobe::Ggx{nan_}, 1.5f), ls::Error);
  EXPECT_THROW(ls::add_highlights(img, scene, cam, std::vector<ls::LocalLight>{}, ls::lobe::Phong{}, -inf), ls::Error);
  for (const glm::vec3& p : img.pixels) ASSERT_TRUE(finite(p));
  std::printf("[ measure  ] add_highlights: %d lights with NaN, infinity or a zero direction and a NaN GGX alpha and an "
              "infinite IOR: refused with an Error naming add_highlights, the image left finite\n",
              refused);
}
