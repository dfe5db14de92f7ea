// SPDX-License-Identifier: MIT
/// @file
/// Shading models of a glass object, as policy types (the paper's sections 4 and 4.2):
///  - `shading::Refract`: the radiance along the refracted path, no Fresnel attenuation.
///  - `shading::Mirror`: the first-surface reflection, likewise unattenuated.
///  - `shading::Fresnel`: F * reflection + (1 - F) * refraction, F the exact unpolarized Fresnel
///    reflectance at the first surface.
/// `combine(model, F, reflected, refracted)` gives a covered pixel's radiance.
#pragma once

#include <concepts>
#include <string_view>

#include <glm/vec3.hpp>

namespace lightslab::shading {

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

template <Model M>
constexpr glm::vec3 combine(M, float fresnel, const glm::vec3& reflected, const glm::vec3& refracted) noexcept {
  if constexpr (std::same_as<M, Refract>) {
    return refracted;
  } else if constexpr (std::same_as<M, Mirror>) {
    return reflected;
  } else {
    return fresnel * reflected + (1.0f - fresnel) * refracted;
  }
}

}  // namespace lightslab::shading
