// SPDX-License-Identifier: MIT
// A near-field scene for the illumination tests and benchmark: a glass sphere (radius 0.5 at the
// origin, IOR 1.5) in front of a textured back wall (z = -0.8 s) above a textured floor
// (y = -0.6 s), with a side wall (x = -1.1 s), lit by a directional light and ambient light,
// under a smooth sky. `scale` s moves the surroundings away (the textures' repeats scale with
// them, so their angular size seen from the sphere stays the same): at s = 1 the walls are close,
// at s = 100 they are effectively an environment at infinity.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <lightslab/bake/scene.hpp>
#include <lightslab/bake/surroundings.hpp>
#include <lightslab/core/mesh.hpp>
#include <lightslab/param/slab_fit.hpp>

namespace lightslab::test {

struct Sky {
  glm::vec3 operator()(const glm::vec3& d) const noexcept {
    return glm::vec3(0.35f, 0.45f, 0.7f) + glm::vec3(0.25f) * glm::max(d.y, 0.0f);
  }
};

inline std::shared_ptr<const Texture> stripes_texture() {
  return std::make_shared<Texture>(Texture::from_function(128, 128, [](const glm::vec2& uv) {
    const float a = 0.5f + 0.5f * std::sin(6.2831853f * 2.0f * uv.x);
    const float b = 0.5f + 0.5f * std::cos(6.2831853f * 3.0f * uv.y + 1.0f);
    return glm::vec3(0.15f + 0.7f * a, 0.2f + 0.4f * b, 0.25f + 0.5f * a * b);
  }));
}

inline std::shared_ptr<const Texture> checker_texture() {
  return std::make_shared<Texture>(Texture::from_function(64, 64, [](const glm::vec2& uv) {
    const float s = 0.5f + 0.5f * std::sin(6.2831853f * uv.x) * std::sin(6.2831853f * uv.y);
    return glm::vec3(0.2f + 0.6f * s, 0.25f + 0.5f * s, 0.2f + 0.3f * (1.0f - s));
  }));
}

inline void add_near_field_room(Surroundings& s, float scale) {
  const float S = scale;
  Diffuse wall{stripes_texture(), glm::vec3(1.0f), glm::vec2(1.0f)};
  Diffuse floor{checker_texture(), glm::vec3(1.0f), glm::vec2(3.0f)};
  Diffuse side{checker_texture(), glm::vec3(0.9f, 0.6f, 0.5f), glm::vec2(2.0f)};
  s.add_quad(glm::vec3(-2.0f, -0.6f, -0.8f) * S, glm::vec3(4.0f, 0.0f, 0.0f) * S, glm::vec3(0.0f, 2.5f, 0.0f) * S, wall,
             "back wall");
  s.add_quad(glm::vec3(-2.0f, -0.6f, 3.0f) * S, glm::vec3(4.0f, 0.0f, 0.0f) * S, glm::vec3(0.0f, 0.0f, -3.8f) * S,
             floor, "floor");
  s.add_quad(glm::vec3(-1.1f, -0.6f, 2.0f) * S, glm::vec3(0.0f, 0.0f, -2.8f) * S, glm::vec3(0.0f, 2.0f, 0.0f) * S, side,
             "side wall");
  s.add_light(Light::directional({0.4f, 1.0f, 0.7f}, glm::vec3(0.9f)));
  s.set_ambient(glm::vec3(0.35f));
}

inline constexpr Sphere near_field_sphere{{0.0f, 0.0f, 0.0f}, 0.5f};
/// The free volume around it (the illumination slabs' bound).
inline constexpr Sphere near_field_volume{{0.0f, 0.0f, 0.0f}, 0.55f};

inline void add_near_field_object(Scene& scene) { scene.add(near_field_sphere, Material::glass(1.5f)); }

/// The eye the near-field tests and benchmarks look at the sphere from (26 degrees frame it).
inline constexpr glm::vec3 near_field_eye{0.15f, 0.25f, 2.6f};
/// The view slab through that eye around the sphere: (s,t) st x st, (u,v) uv x uv.
inline TwoPlane near_field_view(std::uint32_t st, std::uint32_t uv) {
  return fit_view_slab(near_field_sphere, near_field_eye, 0.2f, {st, st}, {uv, uv});
}

}  // namespace lightslab::test
