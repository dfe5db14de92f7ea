// SPDX-License-Identifier: MIT
/// @file
/// Shading models of a glass object, as policy types (the paper's sections 4 and 4.2):
///  - `shading::Refract`: the radiance along the refracted path, no Fresnel attenuation.
///  - `shading::Mirror`: the first-surface reflection, likewise unattenuated.
///  - `shading::Fresnel`: F * reflection + (1 - F) * refraction, F the exact unpolarized Fresnel
///    reflectance at the first surface.
/// `combine(model, F, reflected, refracted)` gives a covered pixel's radiance.
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <string_view>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "../detail/simd.hpp"

namespace lightslab {

namespace detail {
/// sin^2 of the refracted angle, (n1 / n2)^2 (1 - c^2), for c = cos_i in [0, 1] and eta = n1 / n2;
/// 1 or more past the critical angle. Shared by fresnel_dielectric and the tracer's lanes.
inline float sin2_refracted(float c, float eta) noexcept {
  const float k = madd(-c, c, 1.0f);
  return eta * eta * (k > 0.0f ? k : 0.0f);
}
/// The unpolarized reflectance (rs^2 + rp^2) / 2 from cos_i (in [0, 1]) and cos_t (>= 0).
inline float fresnel_from_cosines(float cos_i, float cos_t, float n1, float n2) noexcept {
  const float rs = madd(n1, cos_i, -(n2 * cos_t)) / madd(n1, cos_i, n2 * cos_t);
  const float rp = madd(n2, cos_i, -(n1 * cos_t)) / madd(n2, cos_i, n1 * cos_t);
  return 0.5f * madd(rs, rs, rp * rp);
}
}  // namespace detail

/// Unpolarized Fresnel reflectance of a dielectric interface for a ray arriving at cos_i (> 0)
/// from index n1 into index n2; 1 past the critical angle. Also gives cos of the refracted angle.
inline float fresnel_dielectric(float cos_i, float n1, float n2, float* cos_t_out = nullptr) noexcept {
  cos_i = std::clamp(cos_i, 0.0f, 1.0f);
  const float sin2_t = detail::sin2_refracted(cos_i, n1 / n2);
  if (sin2_t >= 1.0f) {
    if (cos_t_out) *cos_t_out = 0.0f;
    return 1.0f;
  }
  const float cos_t = std::sqrt(1.0f - sin2_t);
  if (cos_t_out) *cos_t_out = cos_t;
  return detail::fresnel_from_cosines(cos_i, cos_t, n1, n2);
}

/// Mirror direction of d about the unit normal n.
inline glm::vec3 reflect_direction(const glm::vec3& d, const glm::vec3& n) noexcept {
  return d - 2.0f * glm::dot(d, n) * n;
}

namespace shading {

struct Refract {
  static constexpr std::string_view name = "refract";
  static constexpr bool needs_reflection = false, needs_refraction = true;
};
struct Mirror {
  static constexpr std::string_view name = "mirror";
  static constexpr bool needs_reflection = true, needs_refraction = false;
};
struct Fresnel {
  static constexpr std::string_view name = "fresnel";
  static constexpr bool needs_reflection = true, needs_refraction = true;
};

template <class M>
concept Model = std::same_as<M, Refract> || std::same_as<M, Mirror> || std::same_as<M, Fresnel>;

/// A covered pixel's radiance from its reflectance per colour channel (a dispersive object's: one
/// per channel), what it reflects and what it refracts.
template <Model M>
constexpr glm::vec3 combine(M, const glm::vec3& fresnel, const glm::vec3& reflected, const glm::vec3& refracted) noexcept {
  if constexpr (std::same_as<M, Refract>) {
    return refracted;
  } else if constexpr (std::same_as<M, Mirror>) {
    return reflected;
  } else {
    return fresnel * reflected + (1.0f - fresnel) * refracted;
  }
}
/// One reflectance for all channels (the same bits as the vector's).
template <Model M>
constexpr glm::vec3 combine(M m, float fresnel, const glm::vec3& reflected, const glm::vec3& refracted) noexcept {
  return combine(m, glm::vec3(fresnel), reflected, refracted);
}

}  // namespace shading
}  // namespace lightslab
