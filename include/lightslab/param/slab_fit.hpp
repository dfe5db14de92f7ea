// SPDX-License-Identifier: MIT
/// @file
/// Placing two-plane slabs around an object.
///
///  - `fit_slab(bound, axis, half_angle_deg, st_res, uv_res)`: one slab for viewers on the `axis`
///    side of the object looking back along -axis. It covers every ray through the bounding
///    sphere `bound` whose direction is within `half_angle_deg` of -axis: the (s,t) plane touches
///    the sphere on the viewer's side (a square of half-size r / cos(a) + r tan(a)), the (u,v)
///    plane passes through the centre (half-size r / cos(a)): the cylinder of rays at angle a
///    tangent to the sphere meets a plane at height h above the centre inside a square of
///    half-size r / cos(a) + |h| tan(a). Both get a margin of 1e-3. The (u,v) plane through the
///    object, rather than behind it, is where interpolation between (s,t) samples errs least: it
///    pivots rays about points inside the object (in the demo's glass sphere, 17.7 dB against
///    14.7 dB with the plane behind, at equal resolution).
///    The library's default (the command line's `--slab auto`) is axis +Z, 35 degrees.
///  - `fit_box_slabs(bound, ...)`: the six slabs of a box (axes +-X, +-Y, +-Z) at
///    atan(sqrt 2) = 54.74 degrees, which together cover every direction: each direction is within
///    that angle of its dominant axis. A SlabSet picks the slab for each ray.
#pragma once

#include <array>
#include <cmath>
#include <string>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <glm/vec3.hpp>

#include "../core/error.hpp"
#include "../core/mesh.hpp"
#include "../core/ray.hpp"
#include "two_plane.hpp"

namespace lightslab {

/// Default angle of `fit_slab`, degrees.
inline constexpr float default_slab_half_angle = 35.0f;
/// The angle at which six box slabs cover every direction: atan(sqrt(2)), degrees.
inline constexpr float box_slab_half_angle = 54.7356103f;

/// A right-handed orthonormal frame at `origin` whose z axis is `axis` (normalized).
inline Frame frame_for_axis(const glm::vec3& axis, const glm::vec3& origin = glm::vec3(0.0f)) {
  const float len = glm::length(axis);
  if (!(len > 0.0f) || !std::isfinite(len)) throw Error("frame_for_axis: the axis must be a finite non-zero vector");
  const glm::vec3 z = axis / len;
  // x: the world axis least aligned with z, made orthogonal; y = z cross x.
  const glm::vec3 a = std::abs(z.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  const glm::vec3 x = glm::normalize(a - glm::dot(a, z) * z);
  const glm::vec3 y = glm::cross(z, x);
  return Frame{origin, x, y, z};
}

/// One slab for viewers on the `axis` side (see the file comment).
/// @throws Error for a non-positive or non-finite radius, an angle outside (0, 89] degrees, or a
///         zero resolution.
inline TwoPlane fit_slab(const Sphere& bound, const glm::vec3& axis = {0, 0, 1},
                         float half_angle_deg = default_slab_half_angle, glm::uvec2 st_res = {16, 16},
                         glm::uvec2 uv_res = {64, 64}) {
  if (!(bound.radius > 0.0f) || !std::isfinite(bound.radius))
    throw Error("fit_slab: the bounding sphere's radius " + std::to_string(bound.radius) + " must be positive");
  if (!(half_angle_deg > 0.0f && half_angle_deg <= 89.0f))
    throw Error("fit_slab: half angle " + std::to_string(half_angle_deg) + " degrees is not in (0, 89]");
  const float a = glm::radians(half_angle_deg), r = bound.radius;
  const float half = (r / std::cos(a) + r * std::tan(a)) * (1.0f + 1e-3f);
  const Frame frame = frame_for_axis(axis, bound.center);
  const PlaneRect st{r, glm::vec2(-half), glm::vec2(half), st_res};
  const float half_uv = r / std::cos(a) * (1.0f + 1e-3f);
  const PlaneRect uv{0.0f, glm::vec2(-half_uv), glm::vec2(half_uv), uv_res};
  return TwoPlane(frame, st, uv);
}

/// The six slabs of a box around the sphere, in the order +X, -X, +Y, -Y, +Z, -Z.
inline std::array<TwoPlane, 6> fit_box_slabs(const Sphere& bound, glm::uvec2 st_res = {16, 16},
                                             glm::uvec2 uv_res = {64, 64}) {
  const glm::vec3 axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  auto make = [&](int i) { return fit_slab(bound, axes[i], box_slab_half_angle, st_res, uv_res); };
  return {make(0), make(1), make(2), make(3), make(4), make(5)};
}

}  // namespace lightslab
