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
///    ray's own angle (v towards the viewer; 1 past grazing, where the interpolated n . v <= 0).
/// What the reflection sees is then looked up along the ray (p, r) in an illumination light field
/// (Ray4 codes: the near field's reflections, which a direction cannot address), or along r in
/// an environment map. A pixel whose surface taps were all uncovered reflects nothing (F = 0).
///
/// The renderer holds a pointer to the SurfaceReflection, which holds one to the field: both must
/// outlive it. For a mirror object render `shading::Mirror` (F is not used); one IOR serves all
/// three channels (a dispersive object's reflection is the same in each, as at its first surface).
#pragma once

#include <cmath>
#include <string>
#include <type_traits>

#include <glm/vec3.hpp>

#include "../core/error.hpp"
#include "../core/ray.hpp"
#include "../param/two_plane.hpp"

namespace lightslab {

template <class SurfaceField>
class SurfaceReflection {
 public:
  using field_type = SurfaceField;
  /// @throws Error when `ior` is not finite and positive.
  SurfaceReflection(const SurfaceField& surface, float ior) : field_(&surface), ior_(ior) {
    if (!(ior > 0.0f) || !std::isfinite(ior))
      throw Error("SurfaceReflection: the index of refraction " + std::to_string(ior) + " must be finite and positive");
  }
  const SurfaceField& field() const noexcept { return *field_; }
  float ior() const noexcept { return ior_; }

 private:
  const SurfaceField* field_;
  float ior_;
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

/// The point at distance d along ray r's line in its slab of `surface` (a lookup's distance).
template <class SurfaceField>
glm::vec3 surface_point(const SurfaceField& surface, const Ray& r, float d) noexcept {
  const TwoPlane& param = surface_slab(surface, r);
  const Ray line = param.decode(param.encode(r).coord);
  return line.origin + d * line.direction;
}
}  // namespace detail

}  // namespace lightslab
