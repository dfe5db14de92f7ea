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
///  - `fit_view_slab(bound, eye_center, eye_half_size, st_res, uv_res, uv_height)`: the paper's
///    and the Lumigraph's placement, for viewers in a known region: the (s,t) plane is the plane
///    of eye points. It passes through `eye_center`, perpendicular to the direction from the
///    sphere's centre to it, and its rectangle is the square of eye positions the field serves
///    (half-size `eye_half_size`, sides along the frame's x and y axes, frame_for_axis(eye_center -
///    centre)); the (u,v) plane is at height `uv_height` * r above the centre towards the eyes
///    (0: through the centre, the default). Every ray from an eye in that square through the
///    bounding sphere is inside both rectangles; see fit_view_slab for the (u,v) size. A camera
///    whose eye is on the (s,t) plane then looks up only the 2x2 (s,t) samples around its eye, so
///    all of the (u,v) resolution goes to its view and the (s,t) resolution to the density of
///    eye points: 32 x 32 (s,t) samples over a half-size of 0.05 r at 3.6 r are 0.9 mrad apart.
///    Measured (bench/slab_accuracy_bench.cpp: the demo's glass bunny, 512 x 512 at 3.6 r, camera
///    between (s,t) samples, against the direct reference): 32 x 32 x 256 x 256 gives 24.2 dB
///    (PSNR of the 8-bit images) against fit_slab's 21.2 dB, the analytic sphere 28.0 dB against
///    21.1 dB. The region's size (0.02 r to 0.5 r) and the eye on or between (s,t) samples move it
///    by less than 0.5 dB, the (u,v) plane through the centre or 0.5 r either side by 0.1 dB, at the
///    sphere's front it is up to 0.4 dB worse; at a fixed budget (u,v) samples pay more than (s,t)
///    ones (16 x 16 x 362^2: 24.7 dB, 64 x 64 x 181^2: 23.5 dB). What remains is (u,v)
///    interpolation: about 1 dB per doubling of the (u,v) resolution for the bunny, whose paths
///    with internal reflections are chaotic (its reference itself moves to 37 dB when the camera
///    moves by 1e-5 r), and the silhouettes for the sphere.
///  - `fit_box_slabs(bound, ...)`: the six slabs of a box (axes +-X, +-Y, +-Z) at
///    atan(sqrt 2) = 54.74 degrees, which together cover every direction: each direction is within
///    that angle of its dominant axis. A SlabSet picks the slab for each ray.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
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
  const float m = std::max({std::abs(axis.x), std::abs(axis.y), std::abs(axis.z)});
  if (!(m > 0.0f) || !all_finite(axis)) throw Error("frame_for_axis: the axis must be a finite non-zero vector");
  // scaled by a power of two first (exactly), so that any finite length, denormal to FLT_MAX, works
  const glm::vec3 a0 = pow2_scaled(axis);
  const glm::vec3 z = a0 / glm::length(a0);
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
  if (!all_finite(bound.center)) throw Error("fit_slab: the bounding sphere's centre is not finite");
  const float a = glm::radians(half_angle_deg), r = bound.radius;
  const float half = (r / std::cos(a) + r * std::tan(a)) * (1.0f + 1e-3f);
  if (!std::isfinite(2.0f * half))
    throw Error("fit_slab: the slab's rectangles overflow float (radius " + std::to_string(bound.radius) + ")");
  const Frame frame = frame_for_axis(axis, bound.center);
  const PlaneRect st{r, glm::vec2(-half), glm::vec2(half), st_res};
  const float half_uv = r / std::cos(a) * (1.0f + 1e-3f);
  const PlaneRect uv{0.0f, glm::vec2(-half_uv), glm::vec2(half_uv), uv_res};
  return TwoPlane(frame, st, uv);
}

/// One slab for eyes in a square region (see the file comment).
///
/// In the slab's frame (origin at the centre c of `bound`, z towards `eye_center`, at distance
/// D = |eye_center - c|), the (s,t) rectangle is [-e, e]^2 at z = D with e = eye_half_size, and
/// the (u,v) rectangle [-w, w]^2 at z = h = uv_height * r. The size w is exact: project onto the
/// (x, z) plane (the sphere becomes the disk of radius r, a line through the sphere a line
/// through the disk); a line from the eye point (a, D) that meets the disk crosses z = 0 at
/// x0 <= X(a) = (r D sqrt(a^2 + D^2 - r^2) - r^2 a) / (D^2 - r^2) (the tangent), so it crosses
/// z = h at x = (1 - h / D) x0 + (h / D) a <= (1 - h / D) X(a) + (h / D) a. That bound is convex
/// in a, so its maximum over |a| <= e is at a = +-e: w = max over a = +-e, and by symmetry the
/// same in y. Each rectangle gets a margin (e, then w, scaled by 1.001, plus 8 float epsilons of
/// D + the largest coordinate of the centres), so eyes on the square's edges and tangent rays
/// encode `ok` after rounding.
///
/// With an even (s,t) resolution `eye_center` itself lies midway between samples (its
/// coordinates are 0.5); the sample nearest to a world point p of the plane is at
/// to_grid(encode(...)). A camera on the (s,t) plane (its eye in the square) sees the object
/// through the field wherever it looks; eyes off the plane are served where their rays cross
/// both rectangles.
/// @param uv_height the (u,v) plane's height above the centre towards the eyes, in radii, in
///        [-1, 1] (-1: the back of the sphere, 1: its front).
/// @throws Error for a non-positive or non-finite radius, a non-finite centre or eye centre, an
///         eye centre not outside the sphere (D <= r), a non-positive or non-finite half-size, a
///         uv_height outside [-1, 1], or a zero resolution.
inline TwoPlane fit_view_slab(const Sphere& bound, const glm::vec3& eye_center, float eye_half_size,
                              glm::uvec2 st_res = {32, 32}, glm::uvec2 uv_res = {256, 256},
                              float uv_height = 0.0f) {
  auto fail = [](const std::string& what) { throw Error("fit_view_slab: " + what); };
  if (!(bound.radius > 0.0f) || !std::isfinite(bound.radius))
    fail("the bounding sphere's radius " + std::to_string(bound.radius) + " must be positive");
  if (!all_finite(bound.center)) fail("the bounding sphere's centre is not finite");
  if (!all_finite(eye_center)) fail("the eye centre is not finite");
  if (!(eye_half_size > 0.0f) || !std::isfinite(eye_half_size))
    fail("the eye region's half-size " + std::to_string(eye_half_size) + " must be positive");
  if (!(uv_height >= -1.0f && uv_height <= 1.0f))
    fail("uv_height " + std::to_string(uv_height) + " is not in [-1, 1] (radii above the centre)");
  if (st_res.x == 0 || st_res.y == 0 || uv_res.x == 0 || uv_res.y == 0) fail("resolutions must be at least 1x1");
  const glm::dvec3 to_eye = glm::dvec3(eye_center) - glm::dvec3(bound.center);
  const double D = glm::length(to_eye), r = bound.radius;
  if (!(D > r))
    fail("the eye centre must be outside the bounding sphere (distance " + std::to_string(D) + ", radius " +
         std::to_string(r) + ")");
  // The margin: relative 1e-3, plus a few float roundings of the coordinates involved (so that a
  // tiny region far from the origin still holds its own eyes once encode has rounded them).
  const double magnitude = D + double(std::max({std::abs(bound.center.x), std::abs(bound.center.y),
                                                std::abs(bound.center.z), std::abs(eye_center.x),
                                                std::abs(eye_center.y), std::abs(eye_center.z)}));
  const double slack = 8.0 * 1.1920929e-7 * magnitude;
  const double e = double(eye_half_size) * (1.0 + 1e-3) + slack, h = double(uv_height) * r;
  const double k = (D - r) * (D + r);  // D^2 - r^2, without cancellation
  // Where the tangent from eye point a meets z = h, through its crossing of z = 0 (file comment).
  auto reach = [&](double a) {
    const double x0 = (r * D * std::sqrt(a * a + k) - r * r * a) / k;
    return (1.0 - h / D) * x0 + (h / D) * a;
  };
  const double w = std::max(reach(e), reach(-e)) * (1.0 + 1e-3) + slack;
  const float ef = static_cast<float>(e), wf = static_cast<float>(w);
  if (!std::isfinite(ef) || !std::isfinite(wf) || !std::isfinite(static_cast<float>(D)))
    fail("the slab's rectangles overflow float (an eye centre too close to the sphere, or too far)");
  const Frame frame = frame_for_axis(glm::vec3(to_eye), bound.center);
  const PlaneRect st{static_cast<float>(D), glm::vec2(-ef), glm::vec2(ef), st_res};
  const PlaneRect uv{static_cast<float>(h), glm::vec2(-wf), glm::vec2(wf), uv_res};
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
