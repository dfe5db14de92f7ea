// SPDX-License-Identifier: MIT
/// @file
/// lightslab::SurfaceReflection<SurfaceField>: a glass object's first-surface reflection computed
/// from its surface field (`Covered<Surface<T>>`, sample/surface.hpp: the first surface's normal
/// and distance, the field relighting reads) and its index of refraction, instead of looked up in
/// a Reflection field. For each camera ray the renderer (render/two_pass.hpp) takes the
/// interpolated normal n and distance d, and reflects the ray there:
///  - the point p = line.origin + d * line.direction on the ray's line in the slab that serves it
///    (`detail::surface_point`, relight's point),
///  - the mirror direction r = reflect_direction(ray, n),
///  - the exact unpolarized Fresnel reflectance F = fresnel_dielectric(n . v, 1, ior) at the
///    ray's own angle (v towards the viewer; 1 past grazing, where the interpolated n . v <= 0),
///    per colour channel for a dispersive object (an IOR per channel, as `Material::dispersive`
///    and the direct reference: one reflected ray, three reflectances).
/// What the reflection sees is then looked up along the ray (p, r) in an illumination light field
/// (Ray4 codes: the near field's reflections, which a direction cannot address), or along r in
/// an environment map. A pixel whose surface taps were all uncovered reflects nothing (F = 0).
///
/// The renderer holds a pointer to the SurfaceReflection, which holds one to the field: both must
/// outlive it. For a mirror object render `shading::Mirror` (F is not used).
#pragma once

#include <cmath>
#include <string>
#include <type_traits>

#include <glm/vec3.hpp>

#include "../core/error.hpp"
#include "../core/ray.hpp"
#include "../param/two_plane.hpp"
#include "shading.hpp"

namespace lightslab {

template <class SurfaceField>
class SurfaceReflection {
 public:
  using field_type = SurfaceField;
  /// One index of refraction for all three channels.
  /// @throws Error when `ior` is not finite and positive.
  SurfaceReflection(const SurfaceField& surface, float ior) : SurfaceReflection(surface, glm::vec3(ior)) {}
  /// An index of refraction per colour channel (R, G, B): a dispersive object.
  /// @throws Error when one is not finite and positive (naming the channel).
  SurfaceReflection(const SurfaceField& surface, const glm::vec3& ior) : field_(&surface), ior_(ior) {
    for (int c = 0; c < 3; ++c)
      if (!(ior[c] > 0.0f) || !std::isfinite(ior[c]))
        throw Error("SurfaceReflection: the index of refraction " + std::to_string(ior[c]) + " of channel " +
                    "RGB"[c] + " must be finite and positive");
  }
  const SurfaceField& field() const noexcept { return *field_; }
  /// The indices of refraction of the R, G and B channels.
  const glm::vec3& ior() const noexcept { return ior_; }
  /// Whether the channels' indices differ (and so their reflectances).
  bool dispersive() const noexcept { return ior_.x != ior_.y || ior_.y != ior_.z; }

  /// The Fresnel reflectance of each channel for a ray arriving at cos_i (fresnel_dielectric
  /// from air; one evaluation when the indices are equal).
  glm::vec3 fresnel(float cos_i) const noexcept {
    const float g = fresnel_dielectric(cos_i, 1.0f, ior_.y);
    if (!dispersive()) return glm::vec3(g);
    return {fresnel_dielectric(cos_i, 1.0f, ior_.x), g, fresnel_dielectric(cos_i, 1.0f, ior_.z)};
  }

 private:
  const SurfaceField* field_;
  glm::vec3 ior_;
};

namespace detail {
/// The field a renderer's reflection looks up: a Reflection field itself, a SurfaceReflection's
/// surface field (`from_surface`).
template <class R>
struct reflection_field {
  using type = R;
  static constexpr bool from_surface = false;
  static const R& of(const R& r) noexcept { return r; }
};
template <class F>
struct reflection_field<SurfaceReflection<F>> {
  using type = F;
  static constexpr bool from_surface = true;
  static const F& of(const SurfaceReflection<F>& r) noexcept { return r.field(); }
};

/// The slab whose line a surface lookup of ray r measured its distance along: the field's own,
/// or in a SlabSet the one that serves r (its select).
template <class SurfaceField>
const TwoPlane& surface_slab(const SurfaceField& surface, const Ray& r) noexcept {
  if constexpr (requires { surface.select(r); }) {
    return surface[surface.select(r)].param();
  } else {
    return surface.param();
  }
}

/// The point at distance d along ray r's line in its slab of `surface` (a lookup's distance: from
/// the line's (s,t) point along its unit direction, decode(encode(r))), computed from the ray
/// directly: its crossing of the (s,t) plane plus d times its unit direction (a ray the slab holds
/// runs from the (s,t) plane to the (u,v) plane). The same point to rounding, without the encode
/// and decode; a ray parallel to the planes (no crossing) goes through them.
template <class SurfaceField>
glm::vec3 surface_point(const SurfaceField& surface, const Ray& r, float d) noexcept {
  const TwoPlane& param = surface_slab(surface, r);
  const Frame& f = param.frame();
  const float dz = glm::dot(r.direction, f.z), len2 = glm::dot(r.direction, r.direction);
  if (dz != 0.0f && len2 > 0x1p-100f && len2 < 0x1p100f) {
    const float t = (param.st_plane().z - glm::dot(r.origin - f.origin, f.z)) / dz;
    const glm::vec3 p = r.origin + t * r.direction + (d / std::sqrt(len2)) * r.direction;
    if (all_finite(p)) return p;
  }
  const Ray line = param.decode(param.encode(r).coord);
  return line.origin + d * line.direction;
}
}  // namespace detail

}  // namespace lightslab
