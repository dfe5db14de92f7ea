// SPDX-License-Identifier: MIT
/// @file
/// lightslab::TriangleMesh: an indexed triangle mesh in plain arrays (the form every loader in
/// io/ produces and every tracer in bake/ consumes), with its bounds, a validity check, a transform,
/// and generators for the closed test shapes (icosphere, box, prism).
///
/// Conventions: triangles are counter-clockwise seen from outside (their geometric normal,
/// (p1 - p0) x (p2 - p0), points out of a closed solid). `normals` is either empty (flat shading:
/// the geometric normal is used) or holds one unit normal per vertex (smooth shading).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>
#include <glm/vec3.hpp>

#include "error.hpp"

namespace lightslab {

/// Axis-aligned bounds; empty (min > max) by default.
struct Bounds3 {
  glm::vec3 min{std::numeric_limits<float>::infinity()};
  glm::vec3 max{-std::numeric_limits<float>::infinity()};

  bool empty() const noexcept { return !(min.x <= max.x && min.y <= max.y && min.z <= max.z); }
  void extend(const glm::vec3& p) noexcept {
    min = glm::min(min, p);
    max = glm::max(max, p);
  }
  void extend(const Bounds3& b) noexcept {
    if (b.empty()) return;
    extend(b.min);
    extend(b.max);
  }
  glm::vec3 center() const noexcept { return 0.5f * (min + max); }
  /// Radius of the sphere around center() that holds the box.
  float radius() const noexcept { return empty() ? 0.0f : 0.5f * glm::length(max - min); }
};

/// A sphere: centre and radius.
struct Sphere {
  glm::vec3 center{0.0f};
  float radius = 1.0f;
};

struct TriangleMesh {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;  ///< empty, or one unit normal per vertex
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::string name;

  std::size_t vertex_count() const noexcept { return positions.size(); }
  std::size_t triangle_count() const noexcept { return triangles.size(); }
  bool has_normals() const noexcept { return !normals.empty(); }

  Bounds3 bounds() const noexcept {
    Bounds3 b;
    for (const auto& p : positions) b.extend(p);
    return b;
  }

  /// @throws Error (naming the mesh) when an index is out of range, a position is not finite,
  ///         the normal count does not match the vertex count, or the mesh has no triangles.
  void validate() const {
    const std::string who = "mesh '" + (name.empty() ? std::string("(unnamed)") : name) + "': ";
    if (triangles.empty()) throw Error(who + "has no triangles");
    if (!normals.empty() && normals.size() != positions.size())
      throw Error(who + std::to_string(normals.size()) + " normals for " + std::to_string(positions.size()) +
                  " vertices");
    for (std::size_t i = 0; i < positions.size(); ++i) {
      const auto& p = positions[i];
      if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)))
        throw Error(who + "vertex " + std::to_string(i) + " is not finite");
    }
    for (std::size_t i = 0; i < normals.size(); ++i) {
      const auto& n = normals[i];
      if (!(std::isfinite(n.x) && std::isfinite(n.y) && std::isfinite(n.z)))
        throw Error(who + "normal " + std::to_string(i) + " is not finite");
    }
    for (std::size_t i = 0; i < triangles.size(); ++i)
      for (auto v : triangles[i])
        if (v >= positions.size())
          throw Error(who + "triangle " + std::to_string(i) + " refers to vertex " + std::to_string(v) + " of " +
                      std::to_string(positions.size()));
  }

  /// Applies an affine transform to positions and (by the inverse transpose) normals.
  void transform(const glm::mat4& m) {
    const glm::mat3 nm = glm::transpose(glm::inverse(glm::mat3(m)));
    for (auto& p : positions) p = glm::vec3(m * glm::vec4(p, 1.0f));
    for (auto& n : normals) {
      const glm::vec3 t = nm * n;
      const float len = glm::length(t);
      n = len > 0.0f ? t / len : n;
    }
    if (glm::determinant(glm::mat3(m)) < 0.0f)  // a mirroring transform turns triangles inside out
      for (auto& t : triangles) std::swap(t[1], t[2]);
  }

  /// Replaces the normals by area-weighted vertex normals (smooth shading).
  void compute_vertex_normals() {
    normals.assign(positions.size(), glm::vec3(0.0f));
    for (const auto& t : triangles) {
      const glm::vec3 n = glm::cross(positions[t[1]] - positions[t[0]], positions[t[2]] - positions[t[0]]);
      for (auto v : t) normals[v] += n;
    }
    for (auto& n : normals) {
      const float len = glm::length(n);
      n = len > 0.0f ? n / len : glm::vec3(0.0f, 0.0f, 1.0f);
    }
  }
};

/// A geodesic sphere: the icosahedron subdivided `subdivisions` times (20 * 4^k triangles),
/// vertices on the sphere, with exact sphere normals when `smooth`.
inline TriangleMesh make_icosphere(const Sphere& s, unsigned subdivisions, bool smooth = true) {
  if (subdivisions > 9) throw Error("make_icosphere: " + std::to_string(subdivisions) + " subdivisions is too many (max 9)");
  TriangleMesh m;
  m.name = "icosphere";
  const float g = (1.0f + std::sqrt(5.0f)) / 2.0f;
  std::vector<glm::vec3> v = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0}, {0, -1, g}, {0, 1, g},
                              {0, -1, -g}, {0, 1, -g}, {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  for (auto& p : v) p = glm::normalize(p);
  std::vector<std::array<std::uint32_t, 3>> f = {
      {0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
      {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8}, {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (unsigned k = 0; k < subdivisions; ++k) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back(glm::normalize(v[a] + v[b]));
      const auto id = static_cast<std::uint32_t>(v.size() - 1);
      mid.emplace(key, id);
      return id;
    };
    std::vector<std::array<std::uint32_t, 3>> next;
    next.reserve(f.size() * 4);
    for (const auto& t : f) {
      const auto a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
      next.push_back({t[0], a, c});
      next.push_back({t[1], b, a});
      next.push_back({t[2], c, b});
      next.push_back({a, b, c});
    }
    f = std::move(next);
  }
  m.positions.reserve(v.size());
  for (const auto& p : v) m.positions.push_back(s.center + s.radius * p);
  if (smooth) m.normals = v;
  m.triangles = std::move(f);
  return m;
}

/// An axis-aligned box [lo, hi] with flat faces (12 triangles, 24 vertices so face normals stay flat).
inline TriangleMesh make_box(const glm::vec3& lo, const glm::vec3& hi) {
  TriangleMesh m;
  m.name = "box";
  auto quad = [&](glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d) {  // counter-clockwise from outside
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    m.positions.insert(m.positions.end(), {a, b, c, d});
    m.triangles.push_back({base, base + 1, base + 2});
    m.triangles.push_back({base, base + 2, base + 3});
  };
  const glm::vec3 l = lo, h = hi;
  quad({l.x, l.y, h.z}, {h.x, l.y, h.z}, {h.x, h.y, h.z}, {l.x, h.y, h.z});  // +z
  quad({h.x, l.y, l.z}, {l.x, l.y, l.z}, {l.x, h.y, l.z}, {h.x, h.y, l.z});  // -z
  quad({h.x, l.y, h.z}, {h.x, l.y, l.z}, {h.x, h.y, l.z}, {h.x, h.y, h.z});  // +x
  quad({l.x, l.y, l.z}, {l.x, l.y, h.z}, {l.x, h.y, h.z}, {l.x, h.y, l.z});  // -x
  quad({l.x, h.y, h.z}, {h.x, h.y, h.z}, {h.x, h.y, l.z}, {l.x, h.y, l.z});  // +y
  quad({l.x, l.y, l.z}, {h.x, l.y, l.z}, {h.x, l.y, h.z}, {l.x, l.y, h.z});  // -y
  return m;
}

/// A right prism along z from z0 to z1 over the triangle (a, b, c) in the xy plane (given
/// counter-clockwise), with flat faces.
inline TriangleMesh make_prism(glm::vec2 a, glm::vec2 b, glm::vec2 c, float z0, float z1) {
  TriangleMesh m;
  m.name = "prism";
  auto tri = [&](glm::vec3 p, glm::vec3 q, glm::vec3 r) {
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    m.positions.insert(m.positions.end(), {p, q, r});
    m.triangles.push_back({base, base + 1, base + 2});
  };
  auto quad = [&](glm::vec3 p, glm::vec3 q, glm::vec3 r, glm::vec3 s) {
    tri(p, q, r);
    tri(p, r, s);
  };
  const glm::vec3 a0{a, z0}, b0{b, z0}, c0{c, z0}, a1{a, z1}, b1{b, z1}, c1{c, z1};
  tri(a1, b1, c1);  // top, seen from +z
  tri(a0, c0, b0);  // bottom, seen from -z
  quad(a0, b0, b1, a1);
  quad(b0, c0, c1, b1);
  quad(c0, a0, a1, c1);
  return m;
}

}  // namespace lightslab
