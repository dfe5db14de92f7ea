// SPDX-License-Identifier: MIT
// A synthetic near-field scene for Ray4 codes: an illumination light field (RGB radiance of rays
// travelling along -z, between planes at z = -1.5 and -3.5, a smooth function of the ray) and a
// geometry field of Covered<Ray4<float>> over a slab around the origin, whose samples send each
// ray that hits a sphere of radius 0.8 on a bent path and store the outgoing ray as (u,v,s,t) in
// the illumination field's slab (coverage 0 where it misses the sphere or leaves that slab).
#pragma once

#include <cmath>

#include <glm/geometric.hpp>

#include <lightslab/field/light_field.hpp>
#include <lightslab/param/two_plane.hpp>
#include <lightslab/sample/covered.hpp>
#include <lightslab/sample/ray4.hpp>
#include <lightslab/sample/rgb.hpp>

namespace lightslab::test {

using Ray4Geometry = LightField<Covered<Ray4<float>>, TwoPlane>;
using Illumination = LightField<Rgb<Half>, TwoPlane>;

inline Illumination make_illumination() {
  Illumination f(TwoPlane(PlaneRect{-1.5f, {-2.5f, -2.5f}, {2.5f, 2.5f}, {12, 12}},
                          PlaneRect{-3.5f, {-4.0f, -4.0f}, {4.0f, 4.0f}, {40, 40}}));
  f.fill([](const Ray& r) {
    const glm::vec3 p = r.origin, d = r.direction;
    return glm::vec3(0.5f + 0.4f * std::sin(2.0f * p.x + 3.0f * d.x), 0.5f + 0.3f * std::cos(1.5f * p.y - 2.0f * d.y),
                     0.4f + 0.3f * d.z * d.z);
  });
  return f;
}

inline Ray4Geometry make_ray4_geometry(const TwoPlane& illum) {
  Ray4Geometry g(TwoPlane(PlaneRect{2.0f, {-1.6f, -1.6f}, {1.6f, 1.6f}, {10, 10}},
                          PlaneRect{0.0f, {-1.2f, -1.2f}, {1.2f, 1.2f}, {40, 40}}));
  g.fill([&](const Ray& r) {
    CoveredValue<glm::vec4> out;
    const glm::vec3 o = r.origin, d = glm::normalize(r.direction);
    const float b = glm::dot(o, d), c = glm::dot(o, o) - 0.64f, disc = b * b - c;
    if (disc <= 0.0f) return out;  // misses the sphere
    const glm::vec3 hit = o + (-b - std::sqrt(disc)) * d;
    const glm::vec3 bent = glm::normalize(d - 0.35f * hit);
    const Encoded<4> e = illum.encode(Ray{hit, bent});
    if (e.status != QueryStatus::ok) return out;  // leaves the illumination field's slab
    out.value = e.coord;
    out.coverage = 1.0f;
    return out;
  });
  return g;
}

}  // namespace lightslab::test
