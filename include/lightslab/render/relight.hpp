// SPDX-License-Identifier: MIT
/// @file
/// Relighting (the paper's closing idea): local illumination on top of the refraction. A geometry
/// field of `Covered<Surface<T>>` (sample/surface.hpp: the first surface's normal and distance,
/// baked with `bake_code<Covered<Surface<T>>>`) tells, per camera ray, where the ray meets the
/// object and how the surface faces there; `relight` adds the specular highlight of point and
/// directional lights at that point to a rendered frame. The lights are run-time arguments: the
/// object is relit without a re-bake.
///
/// The highlight of one light with irradiance E at the surface (E = intensity / r^2 for a point
/// light, `irradiance` for a directional one), n the normal, v towards the viewer, l towards the
/// light, h = normalize(v + l), F the Schlick Fresnel term with F0 = ((ior - 1) / (ior + 1))^2 at
/// v . h:
///  - `lobe::Phong{k}`: L = F (k + 2) / (2 pi) max(0, r . v)^k E (n . l), r the mirror of l about n
///    (the normalized Phong lobe);
///  - `lobe::Ggx{alpha}`: L = D G F / (4 (n . v) (n . l)) E (n . l), with the GGX (Trowbridge-Reitz)
///    distribution D and the separable Smith masking G, alpha the roughness (alpha = r^2 of
///    the perceptual roughness r).
/// Zero where n . l <= 0 or n . v <= 0. No shadows: the light is assumed to reach the first
/// surface (the object itself does not occlude it). At a silhouette the highlight is weighted by
/// the interpolated coverage, as the object's radiance is. `local_highlight` is the same formula
/// for one point, which the direct reference uses with traced normals and points.
///
/// Bad input: `relight` and the reference's `add_highlights` throw Error for a light whose
/// position, direction or power is not finite, a directional light of zero direction, an IOR not
/// finite and positive, a Phong exponent not finite and non-negative, or a GGX alpha not finite
/// or below `lobe::Ggx::min_alpha` (there the peak D = alpha^2 / (pi dd^2) is not resolved in
/// float: dd rounds to 0 at n . h = 1, and D is infinite). `LocalLight::directional` normalizes
/// a direction of any finite non-zero length and throws for others. `local_highlight` is zero for
/// a non-finite normal or view, and skips lights that a NaN point leaves without a direction.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "../core/camera.hpp"
#include "../core/error.hpp"
#include "../core/parallel.hpp"
#include "../sample/covered.hpp"
#include "../detail/env_map.hpp"
#include "../param/two_plane.hpp"
#include "coverage_tiles.hpp"
#include "../sample/surface.hpp"
#include "surface_reflection.hpp"
#include "two_pass.hpp"

namespace lightslab {

/// A light for relighting.
struct LocalLight {
  enum class Kind : std::uint8_t { directional, point };
  Kind kind = Kind::directional;
  glm::vec3 vector{0.0f, 1.0f, 0.0f};  ///< directional: towards the light (unit); point: its position
  glm::vec3 power{1.0f};               ///< directional: irradiance; point: intensity (irradiance at distance 1)
  /// @throws Error when `towards` is zero or not finite.
  static LocalLight directional(const glm::vec3& towards, const glm::vec3& irradiance) {
    const float l2 = glm::dot(towards, towards);
    if (l2 >= 0x1p-100f && l2 <= 0x1p100f) return {Kind::directional, glm::normalize(towards), irradiance};
    glm::vec3 n;  // a denormal or huge direction, scaled before normalizing
    if (!detail::unit_direction(towards, n))
      throw Error("LocalLight::directional: the direction towards the light must be finite and non-zero");
    return {Kind::directional, n, irradiance};
  }
  static LocalLight point(const glm::vec3& position, const glm::vec3& intensity) {
    return {Kind::point, position, intensity};
  }
};

namespace lobe {
struct Phong {
  static constexpr std::string_view name = "phong";
  float exponent = 64.0f;
};
struct Ggx {
  static constexpr std::string_view name = "ggx";
  /// The smallest alpha relight accepts (see the file comment).
  static constexpr float min_alpha = 1e-3f;
  float alpha = 0.1f;
};
}  // namespace lobe

template <class L>
concept HighlightLobe = std::same_as<L, lobe::Phong> || std::same_as<L, lobe::Ggx>;

/// Schlick's F0 = ((ior - 1) / (ior + 1))^2, the reflectance at normal incidence (local_highlight's,
/// and the GL backend's highlights').
inline float schlick_f0(float ior) noexcept {
  const float r = (ior - 1.0f) / (ior + 1.0f);
  return r * r;
}

/// The highlight at point p with unit normal n seen from direction v (unit, towards the viewer).
template <HighlightLobe Lobe>
glm::vec3 local_highlight(const Lobe& lobe_, const glm::vec3& p, const glm::vec3& n, const glm::vec3& v,
                          std::span<const LocalLight> lights, float ior) noexcept {
  constexpr float pi = 3.14159265358979f;
  const float nv = glm::dot(n, v);
  if (!(nv > 0.0f) || !all_finite(n) || !all_finite(v)) return glm::vec3(0.0f);
  const float f0 = schlick_f0(ior);
  glm::vec3 sum(0.0f);
  for (const LocalLight& light : lights) {
    glm::vec3 l, E;
    if (light.kind == LocalLight::Kind::directional) {
      l = light.vector;
      E = light.power;
    } else {
      const glm::vec3 to = light.vector - p;
      const float r2 = glm::dot(to, to);
      if (!(r2 > 0.0f)) continue;
      l = to / std::sqrt(r2);
      E = light.power / r2;
    }
    const float nl = glm::dot(n, l);
    if (!(nl > 0.0f)) continue;
    const glm::vec3 hv = v + l;
    const float hl = glm::length(hv);
    if (!(hl > 0.0f)) continue;
    const glm::vec3 h = hv / hl;
    const float vh = std::clamp(glm::dot(v, h), 0.0f, 1.0f);
    const float F = f0 + (1.0f - f0) * std::pow(1.0f - vh, 5.0f);
    // f_nl: the lobe times n . l, in forms without a division by the (possibly denormal) cosines
    float f_nl;
    if constexpr (std::same_as<Lobe, lobe::Phong>) {
      const glm::vec3 r = 2.0f * nl * n - l;
      const float rv = std::max(0.0f, glm::dot(r, v));
      f_nl = F * (lobe_.exponent + 2.0f) / (2.0f * pi) * std::pow(rv, lobe_.exponent) * nl;
    } else {
      const float a2 = lobe_.alpha * lobe_.alpha, nh = std::max(0.0f, glm::dot(n, h));
      const float dd = nh * nh * (a2 - 1.0f) + 1.0f;
      const float D = a2 / (pi * dd * dd);
      // G1(c) / (2 c) with G1(c) = 2 c / (c + sqrt(a2 + (1 - a2) c^2)): D G F / (4 nv nl) * nl
      auto g1_over = [a2](float c) { return 1.0f / (c + std::sqrt(a2 + (1.0f - a2) * c * c)); };
      f_nl = D * F * g1_over(nv) * g1_over(nl) * nl;
    }
    sum += f_nl * E;
  }
  return sum;
}

namespace detail {
/// The checks of relight and add_highlights (see the file comment).
/// @throws Error naming `who`.
template <HighlightLobe Lobe>
void check_highlight_inputs(const char* who, std::span<const LocalLight> lights, const Lobe& lobe_, float ior) {
  auto fail = [who](const std::string& what) { throw Error(std::string(who) + ": " + what); };
  for (std::size_t i = 0; i < lights.size(); ++i) {
    const LocalLight& l = lights[i];
    const bool directional = l.kind == LocalLight::Kind::directional;
    if (!all_finite(l.vector) || !all_finite(l.power))
      fail("light " + std::to_string(i) + ": its " + (directional ? "direction" : "position") +
           " and power must be finite");
    if (directional && l.vector == glm::vec3(0.0f)) fail("light " + std::to_string(i) + ": a directional light needs a non-zero direction");
  }
  if (!(ior > 0.0f) || !std::isfinite(ior)) fail("the index of refraction " + std::to_string(ior) + " must be finite and positive");
  if constexpr (std::same_as<Lobe, lobe::Phong>) {
    if (!(lobe_.exponent >= 0.0f) || !std::isfinite(lobe_.exponent))
      fail("the Phong exponent " + std::to_string(lobe_.exponent) + " must be finite and non-negative");
  } else {
    if (!(lobe_.alpha >= lobe::Ggx::min_alpha) || !std::isfinite(lobe_.alpha))
      fail("the GGX alpha " + std::to_string(lobe_.alpha) + " must be finite and at least " +
           std::to_string(lobe::Ggx::min_alpha));
  }
}
}  // namespace detail

/// Adds the highlight of `lights` at the first surface the field gives for each pixel's camera
/// ray to `frame` (rendered by a TwoPassRenderer with the same camera), weighted by the
/// surface field's coverage. `surface` is a `LightField<Covered<Surface<T>>, TwoPlane, B>`, or a
/// SlabSet of them (each ray measured in the slab that serves it).
/// @throws Error when the frame's size is not the camera's, or for bad lights, IOR or lobe (see the
///         file comment).
template <class SurfaceField, HighlightLobe Lobe, ExecutionPolicy E = Parallel>
void relight(RenderedFrame& frame, const PinholeCamera& camera, const SurfaceField& surface,
             std::span<const LocalLight> lights, Lobe lobe_, float ior, const E& exec = {}) {
  relight(frame, camera, surface, CoverageTiles{}, lights, lobe_, ior, exec);
}

/// relight, the same bits, skipping the lookups of the rays that miss the surface field's slab
/// or fall in its empty tiles: `tiles` is CoverageTiles(surface), built once for many frames
/// (a one-slab field; for a SlabSet, or CoverageTiles{}, every ray is looked up).
template <class SurfaceField, HighlightLobe Lobe, ExecutionPolicy E = Parallel>
void relight(RenderedFrame& frame, const PinholeCamera& camera, const SurfaceField& surface, const CoverageTiles& tiles,
             std::span<const LocalLight> lights, Lobe lobe_, float ior, const E& exec = {}) {
  if (frame.width != camera.width() || frame.height != camera.height() || frame.pixels.size() != camera.pixel_count())
    throw Error("relight: the frame is " + std::to_string(frame.width) + " x " + std::to_string(frame.height) +
                ", the camera " + std::to_string(camera.width()) + " x " + std::to_string(camera.height()));
  detail::check_highlight_inputs("relight", lights, lobe_, ior);
  using Value = typename SurfaceField::value_type;
  const std::uint32_t w = camera.width();
  // Each thread's rows a few at a time: their camera rays generated, looked up as a batch (the
  // per-ray lookup's bits, a block of lanes at a time; the empty tiles skipped), then the covered
  // pixels shaded.
  constexpr std::size_t rows_per_batch = 4;
  parallel_for(exec, camera.height(), 8, [&](std::size_t b, std::size_t e) {
    std::vector<Ray> rays;
    std::vector<Value> values;
    std::vector<QueryStatus> status;
    for (std::size_t y0 = b; y0 < e; y0 += rows_per_batch) {
      const std::size_t y1 = std::min(e, y0 + rows_per_batch), n = (y1 - y0) * w;
      rays.resize(n);
      values.resize(n);
      status.resize(n);
      camera.generate_rows(static_cast<std::uint32_t>(y0), static_cast<std::uint32_t>(y1), std::span<Ray>(rays));
      culled_lookup(surface, tiles, std::span<const Ray>(rays), std::span<Value>(values),
                    std::span<QueryStatus>(status));
      for (std::size_t i = 0; i < n; ++i) {
        if (status[i] != QueryStatus::ok || !(values[i].coverage > 0.0f)) continue;
        const SurfaceValue& sv = values[i].value;
        if (sv.normal == glm::vec3(0.0f)) continue;
        const Ray& ray = rays[i];
        const glm::vec3 p = detail::surface_point(surface, ray, sv.distance);
        const glm::vec3 h = local_highlight(lobe_, p, sv.normal, -glm::normalize(ray.direction), lights, ior);
        frame.pixels[y0 * w + i] += values[i].coverage * h;
      }
    }
  });
}

}  // namespace lightslab
