// SPDX-License-Identifier: MIT
/// @file
/// Two-plane slabs for the tests, and an independent double-precision model of a slab: where a
/// ray meets its planes and the normalized coordinates there, computed from the slab's public
/// description (frame, rectangles) without calling TwoPlane::encode.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <lightslab/core/ray.hpp>
#include <lightslab/param/two_plane.hpp>

#include "random.hpp"

namespace lightslab::test {

/// A random proper rotation (from a uniformly random unit quaternion) as a frame with the given
/// origin; the axes are rounded to float, so they are orthonormal to about 1e-7.
inline Frame random_frame(Rng& rng, glm::dvec3 origin) {
  double q[4];
  for (;;) {
    double n2 = 0.0;
    for (double& c : q) {
      c = rng.uniform(-1.0, 1.0);
      n2 += c * c;
    }
    if (n2 > 0.01 && n2 <= 1.0) {
      for (double& c : q) c /= std::sqrt(n2);
      break;
    }
  }
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  Frame f;
  f.origin = glm::vec3(origin);
  f.x = glm::vec3(glm::dvec3{1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)});
  f.y = glm::vec3(glm::dvec3{2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)});
  f.z = glm::vec3(glm::dvec3{2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)});
  return f;
}

/// A named slab configuration.
struct NamedSlab {
  std::string name;
  TwoPlane param;
};

/// The slabs most two-plane tests run over: axis-aligned and symmetric; offset, unequal
/// rectangles; reversed orientation (rays travel towards -z); a rotated frame far from the origin.
inline std::vector<NamedSlab> test_slabs(Rng& rng) {
  std::vector<NamedSlab> s;
  s.push_back({"unit", TwoPlane(PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 5}},
                                PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {6, 7}})});
  s.push_back({"offset", TwoPlane(PlaneRect{-0.5f, {-2.0f, 0.0f}, {3.0f, 1.0f}, {3, 2}},
                                  PlaneRect{2.0f, {0.5f, -1.0f}, {1.0f, 4.0f}, {5, 9}})});
  s.push_back({"reversed", TwoPlane(PlaneRect{1.0f, {-1.0f, -2.0f}, {1.0f, 2.0f}, {2, 2}},
                                    PlaneRect{-2.0f, {-3.0f, -1.0f}, {3.0f, 1.0f}, {8, 3}})});
  const Frame far = random_frame(rng, glm::dvec3{1000.0, -700.0, 400.0});
  s.push_back({"rotated_far", TwoPlane(far, PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 4}},
                                       PlaneRect{1.5f, {-2.0f, -1.0f}, {2.0f, 1.0f}, {4, 4}})});
  return s;
}

// ---- the double-precision model ---------------------------------------------------------------

inline glm::dvec3 d3(const glm::vec3& v) { return glm::dvec3(v); }

/// Frame maps with the frame's float axes taken exactly, evaluated in double.
inline glm::dvec3 local_point(const Frame& f, const glm::dvec3& p) {
  const glm::dvec3 q = p - d3(f.origin);
  return {glm::dot(q, d3(f.x)), glm::dot(q, d3(f.y)), glm::dot(q, d3(f.z))};
}
inline glm::dvec3 local_vector(const Frame& f, const glm::dvec3& v) {
  return {glm::dot(v, d3(f.x)), glm::dot(v, d3(f.y)), glm::dot(v, d3(f.z))};
}
inline glm::dvec3 world_point(const Frame& f, const glm::dvec3& p) {
  return d3(f.origin) + p.x * d3(f.x) + p.y * d3(f.y) + p.z * d3(f.z);
}

/// A point of a plane given by normalized coordinates (a, b) of its rectangle, in local space.
inline glm::dvec3 plane_point(const PlaneRect& r, double a, double b) {
  return {r.min.x + a * (static_cast<double>(r.max.x) - r.min.x), r.min.y + b * (static_cast<double>(r.max.y) - r.min.y),
          r.z};
}

/// Where the line of a float ray meets both planes, in double.
struct Hit {
  glm::dvec4 coord;   ///< (u, v, s, t), unclamped
  glm::dvec3 st_world, uv_world;
  double t_st, t_uv;  ///< ray parameters of the hits, for the unit direction
  double cos_theta;   ///< |cos| of the angle between the ray and the planes' normal
};

inline Hit reference_hit(const TwoPlane& p, const Ray& r) {
  const Frame& f = p.frame();
  const glm::dvec3 o = local_point(f, d3(r.origin));
  const glm::dvec3 d = glm::normalize(local_vector(f, d3(r.direction)));
  const PlaneRect& st = p.st_plane();
  const PlaneRect& uv = p.uv_plane();
  Hit h;
  h.t_st = (st.z - o.z) / d.z;
  h.t_uv = (uv.z - o.z) / d.z;
  const glm::dvec3 ps = o + h.t_st * d, pu = o + h.t_uv * d;
  h.coord = {(pu.x - uv.min.x) / (static_cast<double>(uv.max.x) - uv.min.x),
             (pu.y - uv.min.y) / (static_cast<double>(uv.max.y) - uv.min.y),
             (ps.x - st.min.x) / (static_cast<double>(st.max.x) - st.min.x),
             (ps.y - st.min.y) / (static_cast<double>(st.max.y) - st.min.y)};
  h.st_world = world_point(f, {ps.x, ps.y, st.z});
  h.uv_world = world_point(f, {pu.x, pu.y, uv.z});
  h.cos_theta = std::abs(d.z);
  return h;
}

/// Error bounds for encode and decode of one ray, from the magnitudes the float computation
/// combines. Each float operation adds at most u = 2^-24 times the magnitude of its operands; the
/// encode chain (frame transform, ray parameter, hit point, normalization) has a handful of them,
/// on quantities no larger than L = |frame origin| + |ray origin| + |t_st| + |t_uv| + the
/// rectangles' extent, so a coordinate is within K u L / (rectangle size). For a ray whose origin
/// is at height h off the planes, t = h / cos(theta): the bound grows like 1 / cos(theta) towards
/// grazing incidence, which is the conditioning of intersecting a line with a plane (a relative
/// error u of the direction moves the hit point by u t). The decoded direction is the difference
/// of the two decoded points divided by their distance |uv - st| = dz / cos(theta), so its error is
/// 2 * (point error) / |uv - st|.
struct Tolerance {
  double coord, point, direction;
};

inline Tolerance tolerance(const TwoPlane& p, const Ray& r, const Hit& h, double K = 16.0) {
  const double u = std::ldexp(1.0, -24);
  const PlaneRect& st = p.st_plane();
  const PlaneRect& uv = p.uv_plane();
  const double extent = std::max({std::abs(st.min.x), std::abs(st.min.y), std::abs(st.max.x), std::abs(st.max.y),
                                  std::abs(uv.min.x), std::abs(uv.min.y), std::abs(uv.max.x), std::abs(uv.max.y),
                                  std::abs(st.z), std::abs(uv.z)});
  const double min_size = std::min({st.max.x - st.min.x, st.max.y - st.min.y, uv.max.x - uv.min.x, uv.max.y - uv.min.y});
  const double max_size = std::max({st.max.x - st.min.x, st.max.y - st.min.y, uv.max.x - uv.min.x, uv.max.y - uv.min.y});
  const double frame_origin = glm::length(d3(p.frame().origin));
  const double L = frame_origin + glm::length(d3(r.origin)) + std::abs(h.t_st) + std::abs(h.t_uv) + extent;
  Tolerance t;
  t.coord = K * u * L / min_size;
  t.point = t.coord * max_size + K * u * (frame_origin + extent);
  t.direction = 2.0 * 2.0 * t.point / glm::length(h.uv_world - h.st_world) + K * u;
  return t;
}

}  // namespace lightslab::test
