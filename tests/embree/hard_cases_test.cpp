// SPDX-License-Identifier: MIT
// The hard-case suite (issue 8, item 3), the cases other suites do not already hold, each with
// its error printed and bounded (support/measure.hpp; scripts/hard-cases runs every hard case of
// every suite and lists what each measured against its bound): indices of refraction 1.0001 and
// 4.0 against the sphere's closed form, chains of total internal reflection in a Porro prism and
// a cube against their closed forms, the paper's 8-bit direction codes against half and float,
// baked lines exactly through mesh edges and vertices, rays totally reflected exactly at a cube's
// inner edges, rays aimed at glass and mirror cubes' and glass icospheres' edges and vertices from
// every direction, and fields far from the origin.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/tracer.hpp>
#include <lightslab/core/mesh.hpp>
#include <lightslab/param/slab_fit.hpp>

#include "support/measure.hpp"

namespace ls = lightslab;
using lightslab::test::within_bound;

namespace {

double angle_between(const glm::vec3& a, const glm::vec3& b) {
  const glm::dvec3 x = glm::normalize(glm::dvec3(a)), y = glm::normalize(glm::dvec3(b));
  return std::atan2(glm::length(glm::cross(x, y)), glm::dot(x, y));
}

/// The sphere's exit direction for a ray along -z at impact parameter b in +x (radius 1).
glm::dvec3 sphere_exit(double b, double n) {
  const double ti = std::asin(b), tt = std::asin(b / n), delta = 2.0 * (ti - tt);
  return {-std::sin(delta), 0.0, -std::cos(delta)};
}

}  // namespace

TEST(HardCases, IndicesOfRefractionNearOneAndFour) {
  for (const double n : {1.0001, 4.0}) {
    ls::Scene scene;
    scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(static_cast<float>(n)));
    const ls::Tracer tracer(scene);
    double worst = 0.0, worst_deviation = 0.0;
    for (int k = 0; k <= 200; ++k) {
      const double b = 0.995 * k / 200.0;
      const auto r = tracer.trace(ls::Ray{{static_cast<float>(b), 0.0f, 10.0f}, {0, 0, -1}});
      ASSERT_EQ(r.end, ls::PathEnd::exit) << "n " << n << " b " << b;
      ASSERT_EQ(r.interactions, 2);
      const glm::dvec3 want = sphere_exit(b, n);
      worst = std::max(worst, angle_between(r.out.direction, glm::vec3(want)));
      worst_deviation = std::max(worst_deviation, std::acos(std::min(1.0, -want.z)));
    }
    std::printf("[ measure  ] IOR %g: largest deviation %.3g rad\n", n, worst_deviation);
    // Float rays: 4.6e-7 rad measured at IOR 1.0001, 1.5e-5 at IOR 4 (its steepest inner paths
    // at b near 0.995, where the exit direction is most sensitive to the entry point).
    char ior_text[32];
    std::snprintf(ior_text, sizeof ior_text, "sphere of IOR %g", n);
    const std::string ior = ior_text;
    EXPECT_TRUE(within_bound(ior + ": exit direction against the closed form (rad)", worst, n < 2.0 ? 2e-6 : 3e-5));
    // IOR 1.0001 bends by at most a few hundredths of a degree: the error stays far below that.
    if (n < 1.01) {
      EXPECT_TRUE(within_bound(ior + ": exit direction error over the deviation", worst / worst_deviation, 0.01));
    }
  }
}

TEST(HardCases, PorroPrismRetroReflectsByTwoTotalInternalReflections) {
  // A right-angle prism (legs at 45 degrees to the hypotenuse face y = 0): a ray entering the
  // hypotenuse near normal incidence meets each leg at about 45 degrees, beyond the critical
  // angle of glass (41.8 degrees), and leaves through the hypotenuse again: the two reflections
  // flip x and y, the entry and exit refractions undo each other, so out = (-dx, -dy, dz).
  ls::Scene scene;
  scene.add(ls::make_prism({-1.0f, 0.0f}, {1.0f, 0.0f}, {0.0f, 1.0f}, -2.0f, 2.0f), ls::Material::glass(1.5f));
  const ls::Tracer tracer(scene);
  std::mt19937 g(21);
  std::uniform_real_distribution<float> x0(0.05f, 0.8f), sgn(-1.0f, 1.0f), tilt(-0.06f, 0.06f);
  double worst = 0.0, worst_point = 0.0;
  for (int k = 0; k < 400; ++k) {
    const float x = (sgn(g) < 0.0f ? -1.0f : 1.0f) * x0(g);
    const glm::vec3 d = glm::normalize(glm::vec3(tilt(g), 1.0f, tilt(g)));
    const glm::vec3 at(x, 0.0f, 0.3f * sgn(g));
    const auto r = tracer.trace(ls::Ray{at - 3.0f * d, d});
    ASSERT_EQ(r.end, ls::PathEnd::exit) << k;
    ASSERT_EQ(r.interactions, 4) << "entry, two total internal reflections, exit";
    worst = std::max(worst, angle_between(r.out.direction, {-d.x, -d.y, d.z}));
    worst_point = std::max(worst_point, double(std::abs(r.out.origin.y)));
  }
  EXPECT_TRUE(within_bound("Porro prism, two total internal reflections: exit direction (rad)", worst, 2e-6));
  EXPECT_TRUE(within_bound("Porro prism: exit point off the hypotenuse face", worst_point, 1e-5));
}

TEST(HardCases, TotalInternalReflectionChainsInACubeAndASquareRod) {
  // Rays entering the top of a glass block steeply bounce between the side faces (each a total
  // internal reflection at glass's index: the side incidence is beyond the critical angle) and
  // leave through the bottom: each reflection flips one component, the refractions at top and
  // bottom undo each other, so |out| = |in| component by component and out.z = in.z. A cube
  // holds chains of up to two reflections; a rod four times as tall, up to eight (a light pipe).
  for (const float h : {1.0f, 4.0f}) {
    ls::Scene scene;
    scene.add(ls::make_box({-1, -1, -h}, {1, 1, h}), ls::Material::glass(1.5f));
    const ls::Tracer tracer(scene, {.max_interactions = 32});
    std::mt19937 g(5);
    std::uniform_real_distribution<float> u(-0.9f, 0.9f), ang(0.6f, 1.4f), az(0.0f, 6.2831853f);
    double worst = 0.0;
    int chains = 0, longest = 0, bottom = 0;
    for (int k = 0; k < 600; ++k) {
      const float a = ang(g), b = az(g);
      const glm::vec3 d{std::sin(a) * std::cos(b), std::sin(a) * std::sin(b), -std::cos(a)};
      const glm::vec3 at{u(g), u(g), h};
      const auto r = tracer.trace(ls::Ray{at - 3.0f * d, d});
      ASSERT_EQ(r.end, ls::PathEnd::exit) << k;
      if (std::abs(r.out.origin.z + h) > 1e-4f * h) continue;  // not out through the bottom
      ++bottom;
      const glm::vec3 o = r.out.direction;
      worst = std::max({worst, double(std::abs(std::abs(o.x) - std::abs(d.x))),
                        double(std::abs(std::abs(o.y) - std::abs(d.y))), double(std::abs(o.z - d.z))});
      chains += r.interactions >= 4;  // entry, at least two reflections, exit
      longest = std::max<int>(longest, r.interactions - 2);
    }
    std::printf("[ measure  ] glass block 2 x 2 x %g: %d rays out through the bottom, %d after chains of 2 or more "
                "total internal reflections (longest %d); worst component error %.3g\n",
                2.0 * h, bottom, chains, longest, worst);
    EXPECT_GT(bottom, 300);
    EXPECT_GT(chains, h > 1.0f ? 200 : 50);
    EXPECT_GE(longest, h > 1.0f ? 6 : 2);
    EXPECT_TRUE(within_bound("glass block 2 x 2 x " + std::to_string(int(2 * h)) +
                                 ", chains of total internal reflection: |out| component error",
                             worst, 2e-5));
  }
}

TEST(HardCases, EightBitDirectionCodesAgainstHalfAndFloat) {
  // The paper's 8-bit coding of directions: each component as (d + 1) / 2 in 8 bits. Against the
  // float field at its own samples (the coding alone) and against the sphere's closed form
  // through interpolation (what a render sees).
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  const ls::Tracer tracer(scene);
  const ls::TwoPlane slab = ls::fit_slab(ls::Sphere{{0, 0, 0}, 1.0f}, {0, 0, 1}, 20.0f, {6, 6}, {48, 48});
  const auto f32 = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab).slabs[0]);
  const auto f16 = std::move(ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slab).slabs[0]);
  const auto u8 = std::move(ls::bake<ls::Covered<ls::Direction3<ls::Unorm8>>>(tracer, slab).slabs[0]);
  double code16 = 0.0, code8 = 0.0;
  for (std::uint32_t i = 0; i < f32.size(); ++i) {
    const ls::Extents<4> idx{i % 48, (i / 48) % 48, (i / 2304) % 6, i / 13824};
    const ls::Ray q = f32.sample_query(idx);
    const auto a = f32.nearest_sample(q);
    const auto b = f16.nearest_sample(q);
    const auto c = u8.nearest_sample(q);
    if (!(a.value.coverage > 0.0f)) continue;
    const glm::vec3 da(a.value.value.x, a.value.value.y, a.value.value.z);
    using T16 = ls::sample_traits<ls::Covered<ls::Direction3<ls::Half>>>;
    using T8 = ls::sample_traits<ls::Covered<ls::Direction3<ls::Unorm8>>>;
    code16 = std::max(code16, angle_between(da, T16::decode(T16::load(b.value)).value));
    code8 = std::max(code8, angle_between(da, T8::decode(T8::load(c.value)).value));
  }
  // Through interpolation, against the closed form, at rays along -z through the sphere.
  double lerp32 = 0.0, lerp16 = 0.0, lerp8 = 0.0;
  for (int k = 0; k <= 60; ++k) {
    const double b = 0.9 * k / 60.0;
    const ls::Ray r{{static_cast<float>(b), 0.0f, 5.0f}, {0, 0, -1}};
    const glm::vec3 want(sphere_exit(b, 1.5));
    lerp32 = std::max(lerp32, angle_between(f32.lookup(r).value.value, want));
    lerp16 = std::max(lerp16, angle_between(f16.lookup(r).value.value, want));
    lerp8 = std::max(lerp8, angle_between(u8.lookup(r).value.value, want));
  }
  std::printf("[ measure  ] direction codes at their samples: half %.3g rad, 8-bit %.3g rad from float; interpolated "
              "against the closed form: float %.3g, half %.3g, 8-bit %.3g rad\n",
              code16, code8, lerp32, lerp16, lerp8);
  EXPECT_TRUE(within_bound("half direction codes at their samples, from float (rad)", code16, 1e-3));
  // half a code step per component, at most
  EXPECT_TRUE(within_bound("8-bit direction codes at their samples, from float (rad)", code8, 1.5 * std::sqrt(3.0) / 255.0));
  EXPECT_TRUE(within_bound("half codes interpolated, beyond float's interpolation error (rad)", lerp16 - lerp32, 1e-3));
  EXPECT_TRUE(within_bound("8-bit codes interpolated, beyond float's interpolation error (rad)", lerp8 - lerp32,
                           1.5 * std::sqrt(3.0) / 255.0));
}

TEST(HardCases, BakedLinesExactlyThroughMeshEdgesAndVertices) {
  // A flat-faced box [-1, 1]^3 and a slab whose (u,v) plane is the box's top face, its samples
  // on a 9 x 9 grid with step 1/4: every baked line through a (u,v) sample at x or y = +-1 meets
  // the top face exactly at an edge (or a vertex at the corners), and those with x = y on the
  // face's diagonal meet the edge between its two triangles. What a line exactly on an edge does
  // is one of the answers of its neighbours on either side, so each baked sample is compared with
  // the same line traced nudged by 1e-5 in x and y (four ways): the smallest of those distances
  // must be small, no path may leak or stay inside, and at IOR 1 the field is the identity.
  for (const float n : {1.0f, 1.5f}) {
    ls::Scene scene;
    scene.add(ls::make_box({-1, -1, -1}, {1, 1, 1}), ls::Material::glass(n));
    const ls::Tracer tracer(scene);
    const ls::TwoPlane slab(ls::PlaneRect{4.0f, {-2.0f, -2.0f}, {2.0f, 2.0f}, {5, 5}},
                            ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {9, 9}});
    auto baked = ls::bake<ls::Covered<ls::Direction3<float>>>(tracer, slab);
    const auto& field = baked.slabs[0];
    EXPECT_EQ(baked.stats.leaks, 0u) << n;
    EXPECT_EQ(baked.stats.bounce_limit, 0u) << n;
    double worst = 0.0, worst_identity = 0.0;
    int on_edges = 0, on_vertices = 0, hits = 0;
    for (std::uint32_t l = 0; l < 5; ++l)
      for (std::uint32_t k = 0; k < 5; ++k)
        for (std::uint32_t j = 0; j < 9; ++j)
          for (std::uint32_t i = 0; i < 9; ++i) {
            const bool edge_x = i == 0 || i == 8, edge_y = j == 0 || j == 8, diagonal = i == j;
            if (!edge_x && !edge_y && !diagonal) continue;
            const ls::Extents<4> idx{i, j, k, l};
            const ls::Ray q = field.sample_query(idx);
            // The line meets the top face exactly at the sample (exactly representable values).
            const glm::vec3 at = q.origin + q.direction * ((1.0f - q.origin.z) / q.direction.z);
            ASSERT_NEAR(at.x, -1.0f + 0.25f * float(i), 1e-6f);
            ASSERT_NEAR(at.y, -1.0f + 0.25f * float(j), 1e-6f);
            ++on_edges;
            on_vertices += (edge_x && edge_y) || (diagonal && (i == 0 || i == 8));
            const auto s = field.nearest_sample(q).value;
            const bool hit = s.coverage > 0.0f;  // a miss is stored as a zeroed sample
            const glm::vec3 d = hit ? glm::vec3(s.value.x, s.value.y, s.value.z) : q.direction;
            ASSERT_TRUE(std::isfinite(d.x) && std::isfinite(d.y) && std::isfinite(d.z));
            ASSERT_NEAR(glm::length(d), 1.0f, 1e-5f);
            hits += hit;
            double nearest = 1e9;
            bool a_neighbour_agrees_on_coverage = false;
            for (const glm::vec2 nudge : {glm::vec2{1, 1}, glm::vec2{1, -1}, glm::vec2{-1, 1}, glm::vec2{-1, -1}}) {
              const auto r = tracer.trace(ls::Ray{q.origin + 1e-5f * glm::vec3(nudge, 0.0f), q.direction});
              ASSERT_NE(r.end, ls::PathEnd::leak);
              if (r.hit() != hit) continue;
              a_neighbour_agrees_on_coverage = true;
              nearest = std::min(nearest, angle_between(d, r.out.direction));
            }
            EXPECT_TRUE(a_neighbour_agrees_on_coverage) << "line " << i << " " << j << " " << k << " " << l;
            worst = std::max(worst, nearest);
            if (n == 1.0f) worst_identity = std::max(worst_identity, angle_between(d, q.direction));
          }
    std::printf("[ measure  ] baked lines through box edges and vertices, IOR %g: %d lines on edges (%d at vertices, "
                "%d hits): worst distance to a nudged neighbour's answer %.3g rad%s\n",
                n, on_edges, on_vertices, hits, worst,
                n == 1.0f ? (", worst distance from the identity " + std::to_string(worst_identity) + " rad").c_str() : "");
    EXPECT_GT(on_edges, 900);
    EXPECT_GT(hits, 500);
    const std::string ior = n == 1.0f ? "IOR 1" : "IOR 1.5";
    EXPECT_TRUE(within_bound("baked lines through box edges and vertices, " + ior +
                             ": distance to a nudged neighbour's answer (rad)", worst, 2e-6));
    if (n == 1.0f) {
      EXPECT_TRUE(within_bound("baked lines through box edges and vertices, IOR 1: distance from the identity (rad)",
                               worst_identity, 1e-6));
    }
  }
}

TEST(HardCases, RaysReflectedExactlyAtABoxsInnerEdgesNeitherLeakNorStray) {
  // Glass cubes, rays in the diagonal planes x = +-y through their four vertical edges: each
  // refracted ray meets the inside of an edge exactly (x = y = a face's coordinate), where it is
  // totally reflected by one face into the other. The rounded hit point may lie just beyond the
  // neighbouring face (outside the corner); the reflected ray then missed that face and leaked
  // (up to 4% of these rays did, in every build, before the tracer moved a hit point on an edge
  // or vertex into its own triangle). Each answer must also be one of its neighbours' on either
  // side of the edge (the same ray nudged by 1e-5 across the diagonal plane), as for lines through
  // edges on entry above. Cubes with corners off the origin's symmetry: their vertices' sums round.
  long rays = 0, edge_hits = 0;
  double worst = 0.0;
  for (const glm::vec2 box : {glm::vec2{-1.0f, 1.3f}, glm::vec2{-0.7f, 2.9f}, glm::vec2{-3.1f, 1.0f}, glm::vec2{0.3f, 1.3f}}) {
    const float lo = box.x, hi = box.y, w = hi - lo;
    ls::Scene scene;
    scene.add(ls::make_box({lo, lo, lo}, {hi, hi, hi}), ls::Material::glass(1.5f));
    const ls::Tracer tracer(scene);
    long leaks = 0;
    for (int i = 0; i < 48; ++i)
      for (int j = 0; j < 12; ++j) {
        const float a = lo + w * (0.05f + 0.9f * (float(i) + 0.5f) / 48.0f);
        const float s = 0.3f + 0.6f * (float(j) + 0.5f) / 12.0f;  // sine of the incidence on the top face
        const float h = s / std::sqrt(2.0f), z = -std::sqrt(1.0f - s * s);
        for (const float sx : {1.0f, -1.0f})
          for (const float sy : {1.0f, -1.0f}) {
            const glm::vec3 d(sx * h, sy * h, z);
            const glm::vec3 at(sx > 0.0f ? a : lo + hi - a, sy > 0.0f ? a : lo + hi - a, hi);
            const ls::Ray in{at - 3.0f * d, d};
            const auto r = tracer.trace(in);
            ++rays;
            if (r.end == ls::PathEnd::leak) {
              ++leaks;
              continue;
            }
            ASSERT_EQ(r.end, ls::PathEnd::exit);
            // Did the refracted ray reach the edge (above the bottom face)? Its drop to the edge.
            const float sin_t = s / 1.5f, tan_t = sin_t / std::sqrt(1.0f - sin_t * sin_t);
            const float run = (sx > 0.0f ? hi - at.x : at.x - lo) * std::sqrt(2.0f);
            if (run / tan_t >= w * 0.999f) continue;  // the bottom face first
            ++edge_hits;
            const glm::vec3 across = glm::vec3(sx, -sy, 0.0f) * (1e-5f / std::sqrt(2.0f));
            double nearest = 1e9;
            for (const float side : {1.0f, -1.0f}) {
              const auto nr = tracer.trace(ls::Ray{in.origin + side * across, in.direction});
              ASSERT_EQ(nr.end, ls::PathEnd::exit);
              nearest = std::min(nearest, angle_between(r.out.direction, nr.out.direction));
            }
            worst = std::max(worst, nearest);
          }
      }
    EXPECT_EQ(leaks, 0) << "box [" << lo << ", " << hi << "]^3";
  }
  std::printf("[ measure  ] rays reflected exactly at glass cubes' inner edges: %ld rays, %ld through an edge\n", rays,
              edge_hits);
  EXPECT_GT(edge_hits, rays / 4);
  EXPECT_TRUE(within_bound("rays reflected exactly at cubes' inner edges: distance to a nudged neighbour's answer (rad)",
                           worst, 1e-4));
}

TEST(HardCases, RaysAimedAtCubesEdgesAndVerticesFromEveryDirection) {
  // Glass and mirror cubes, rays from random directions aimed at random points of their twelve
  // edges and at their vertices: rounding puts the hit point on either face or just beyond, and
  // Embree may report the neighbouring face, from its back. None may leak, none may run to the
  // interaction limit unless a neighbour does too (a path along a face, totally reflected again
  // and again), and each answer must be one of its neighbours' (the ray nudged by 1e-5 twelve ways
  // across its direction). Before the tracer moved edge points into their
  // triangles, stepped passes through the face and passed a mirror's touches from behind, 0.02
  // to 0.4% of these rays leaked, 1 to 3% ran to the limit bouncing at a corner, and up to 3.7%
  // of the mirror's did.
  std::mt19937 g(3);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  for (const bool mirror : {false, true}) {
    long rays = 0, leaks = 0, lone_limits = 0, limits = 0, agree = 0;
    for (const glm::vec2 box : {glm::vec2{-1.0f, 1.3f}, glm::vec2{-0.7f, 1.0f}, glm::vec2{0.3f, 1.3f}}) {
      const float lo = box.x, hi = box.y, w = hi - lo;
      ls::Scene scene;
      scene.add(ls::make_box({lo, lo, lo}, {hi, hi, hi}), mirror ? ls::Material::mirror() : ls::Material::glass(1.5f));
      const ls::Tracer tracer(scene);
      for (int i = 0; i < 800; ++i) {
        const int e = i % 12, axis = e / 4, corner = e % 4;
        const float t = lo + w * U(g), c1 = (corner & 1) ? hi : lo, c2 = (corner & 2) ? hi : lo;
        glm::vec3 p = axis == 0 ? glm::vec3{t, c1, c2} : (axis == 1 ? glm::vec3{c1, t, c2} : glm::vec3{c1, c2, t});
        if (i % 7 == 0) p = {c1, c2, (e & 1) ? hi : lo};  // a vertex
        const glm::vec3 d = glm::normalize(glm::vec3(U(g) - 0.5f, U(g) - 0.5f, U(g) - 0.5f));
        const ls::Ray in{p - 4.0f * d, d};
        const auto r = tracer.trace(in);
        ++rays;
        leaks += r.end == ls::PathEnd::leak;
        limits += r.end == ls::PathEnd::bounce_limit;
        // two axes across the direction
        const glm::vec3 a = glm::normalize(glm::cross(d, std::abs(d.x) < 0.6f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0)));
        const glm::vec3 b = glm::cross(d, a);
        bool agrees = false;
        for (int k = 0; k < 12; ++k) {  // every 30 degrees: a vertex's faces may hold a narrow wedge each
          const float phi = float(k) * (std::numbers::pi_v<float> / 6.0f);
          const auto nr = tracer.trace(ls::Ray{in.origin + 1e-5f * (std::cos(phi) * a + std::sin(phi) * b), d});
          if (nr.end == ls::PathEnd::bounce_limit) agrees |= r.end == ls::PathEnd::bounce_limit;
          else if (r.hit() == nr.hit() && r.valid() && nr.valid())
            agrees |= angle_between(r.out.direction, nr.out.direction) < 1e-3;
        }
        agree += agrees;
        lone_limits += r.end == ls::PathEnd::bounce_limit && !agrees;
      }
    }
    const std::string what = mirror ? "mirror cubes" : "glass cubes";
    std::printf("[ measure  ] rays aimed at %s' edges and vertices: %ld rays, %ld leaked, %ld at the limit (%ld with no "
                "neighbour there), %ld equal to a nudged neighbour's answer (within 1e-3 rad)\n",
                what.c_str(), rays, leaks, limits, lone_limits, agree);
    EXPECT_EQ(leaks, 0) << what;
    EXPECT_EQ(lone_limits, 0) << what;
    EXPECT_TRUE(within_bound("rays aimed at " + what + "' edges and vertices: answers no nudged neighbour gives",
                             double(rays - agree), 0.002 * double(rays)));
  }
}

TEST(HardCases, RaysAimedAtIcospheresEdgesAndVerticesDoNotLeak) {
  // Flat and smooth glass icospheres (320 faces), rays from random directions aimed at random
  // points of their triangles' edges and at their vertices: a ray exactly through a shared edge
  // can slip between the two faces (Embree's float intersection is not watertight there) and
  // then meets the inside of another face while outside: the tracer traces it again with its
  // line moved by a few offsets. Before that retry, 25 of these 40000 rays leaked. An open mesh
  // still leaks (Tracer.OpenMeshesAndBounceLimitsAreFlagged).
  std::mt19937 g(5);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  for (const bool smooth : {false, true})
    for (const float ior : {1.5f, 2.4f}) {
      const auto mesh = ls::make_icosphere({{0.1f, -0.2f, 0.3f}, 1.0f}, 2, smooth);
      ls::Scene scene;
      scene.add(mesh, ls::Material::glass(ior));
      const ls::Tracer tracer(scene);
      long leaks = 0, hits = 0;
      for (int i = 0; i < 10000; ++i) {
        const auto& t = mesh.triangles[static_cast<std::size_t>(i) % mesh.triangles.size()];
        const std::size_t e = static_cast<std::size_t>(i / 7) % 3;
        const float s = U(g);
        const glm::vec3 p = i % 5 == 0 ? mesh.positions[t[e]] : mesh.positions[t[e]] * (1.0f - s) + mesh.positions[t[(e + 1) % 3]] * s;
        const glm::vec3 d = glm::normalize(glm::vec3(U(g) - 0.5f, U(g) - 0.5f, U(g) - 0.5f));
        const auto r = tracer.trace(ls::Ray{p - 4.0f * d, d});
        leaks += r.end == ls::PathEnd::leak;
        hits += r.hit();
      }
      std::printf("[ measure  ] rays aimed at a %s glass icosphere's (IOR %g) edges and vertices: 10000 rays, %ld hits, "
                  "%ld leaks\n", smooth ? "smooth" : "flat", double(ior), hits, leaks);
      EXPECT_EQ(leaks, 0) << (smooth ? "smooth" : "flat") << " " << ior;
      EXPECT_GT(hits, 9000);
    }
}

TEST(HardCases, FieldsFarFromTheOrigin) {
  // The same glass sphere and its fitted slab, at the origin and moved far away: the field's
  // frame carries the offset, so the slab's local coordinates stay small, but every world
  // position (the lines' points, the hits) is a float of that magnitude, its spacing 2^-23 of
  // it. The baked directions differ from the centred bake by about that spacing over the radius;
  // the lookup of a query ray made relative to the frame adds nothing beyond it. The measured
  // error is printed for each offset and bounded by a small multiple of the spacing.
  const ls::Sphere centred{{0, 0, 0}, 1.0f};
  ls::Scene near_scene;
  near_scene.add(centred, ls::Material::glass(1.5f));
  const ls::Tracer near_tracer(near_scene);
  const ls::TwoPlane near_slab = ls::fit_slab(centred, {0, 0, 1}, 20.0f, {4, 4}, {24, 24});
  const auto near_field = std::move(ls::bake<ls::Covered<ls::Direction3<float>>>(near_tracer, near_slab).slabs[0]);
  for (const float offset : {1e2f, 1e3f, 1e4f}) {
    const glm::vec3 shift{offset, -offset, 0.5f * offset};
    const ls::Sphere moved{shift, 1.0f};
    ls::Scene far_scene;
    far_scene.add(moved, ls::Material::glass(1.5f));
    const ls::Tracer far_tracer(far_scene);
    const ls::TwoPlane far_slab = ls::fit_slab(moved, {0, 0, 1}, 20.0f, {4, 4}, {24, 24});
    const auto baked = ls::bake<ls::Covered<ls::Direction3<float>>>(far_tracer, far_slab);
    const auto& far_field = baked.slabs[0];
    EXPECT_EQ(baked.stats.leaks, 0u);
    double worst_sample = 0.0, worst_lookup = 0.0;
    int covered_differently = 0;
    for (std::uint32_t i = 0; i < near_field.size(); ++i) {
      const ls::Extents<4> idx{i % 24, (i / 24) % 24, (i / 576) % 4, i / 2304};
      const ls::Ray q = near_field.sample_query(idx);
      const auto a = near_field.nearest_sample(q).value;
      const auto b = far_field.nearest_sample(far_field.sample_query(idx)).value;
      if ((a.coverage > 0.0f) != (b.coverage > 0.0f)) {
        ++covered_differently;  // a line grazing the sphere within the spacing
        continue;
      }
      worst_sample = std::max(worst_sample, angle_between({a.value.x, a.value.y, a.value.z}, {b.value.x, b.value.y, b.value.z}));
      // A query between the samples, moved by the shift.
      const ls::Ray between{q.origin + glm::vec3(0.013f, -0.021f, 0.0f), q.direction};
      const auto la = near_field.lookup(between);
      const auto lb = far_field.lookup(ls::Ray{between.origin + shift, between.direction});
      if (la.status != ls::QueryStatus::ok || lb.status != ls::QueryStatus::ok) continue;
      worst_lookup = std::max(worst_lookup, angle_between(la.value.value, lb.value.value));
    }
    const double spacing = std::ldexp(double(offset), -23);
    char what[96];
    std::snprintf(what, sizeof what, "sphere field %g from the origin (float spacing %.2g)", double(offset), spacing);
    EXPECT_TRUE(within_bound(std::string(what) + ": baked directions against the centred bake (rad)", worst_sample,
                             std::max(2e-6, 64.0 * spacing)));
    EXPECT_TRUE(within_bound(std::string(what) + ": lookups between samples against the centred field (rad)", worst_lookup,
                             std::max(2e-6, 64.0 * spacing)));
    EXPECT_TRUE(within_bound(std::string(what) + ": lines whose coverage differs (of " + std::to_string(near_field.size()) + ")",
                             covered_differently, 0.01 * double(near_field.size())));
  }
}
