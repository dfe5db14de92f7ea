// SPDX-License-Identifier: MIT
// Fields built by hand whose taps tie exactly (tests/unit/direction_blend_test.cpp and the GL
// suite): three samples a dimension over [-1, 1]^2 on both planes (positions -1, 0, 1), and a
// one-pixel camera whose ray, along -z from x = 0.5, meets the grid at (1.5, 1, 1.5, 1), so the
// taps of u index 1 and 2 weigh 0.25 each in both (s) columns. The samples of u index 1 hold +Z,
// those of u index 2 hold -Z: their directions cancel out in a direction blend. Both see
// tied_colour, in an environment map or in an illumination's fallback map.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include <lightslab/core/camera.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/field/illumination.hpp>
#include <lightslab/field/light_field.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/sample/rgb.hpp>
#include <lightslab/param/two_plane.hpp>
#include <lightslab/sample/covered.hpp>
#include <lightslab/sample/ray4.hpp>
#include <lightslab/sample/texcoord2.hpp>

namespace lightslab::test {

using TiedCoordField = LightField<Covered<TexCoord2<float>>, TwoPlane, Cpu<>>;
using TiedRayField = LightField<Covered<Ray4<float>>, TwoPlane, Cpu<>>;

inline TwoPlane tied_slab() {
  const PlaneRect st{.z = 1.0f, .min = glm::vec2(-1.0f), .max = glm::vec2(1.0f), .resolution = glm::uvec2(3u)};
  const PlaneRect uv{.z = -1.0f, .min = glm::vec2(-1.0f), .max = glm::vec2(1.0f), .resolution = glm::uvec2(3u)};
  return TwoPlane(st, uv);
}

/// The one-pixel camera whose ray is (0, 0, -1) from (0.5, 0, 5).
inline PinholeCamera tied_camera() { return PinholeCamera({0.5f, 0.0f, 5.0f}, {0.5f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, 30.0f, 1, 1); }

/// The field whose samples of u index 2 hold `down` and all others `up`, fully covered.
template <class Field, class Value>
Field tied_field(const Value& up, const Value& down) {
  Field f(tied_slab());
  for (std::uint32_t l = 0; l < 3; ++l)
    for (std::uint32_t k = 0; k < 3; ++k)
      for (std::uint32_t j = 0; j < 3; ++j)
        for (std::uint32_t i = 0; i < 3; ++i) {
          typename Field::sample_type c;
          c.value = i == 2 ? down : up;
          c.coverage = 1.0f;
          f.set({i, j, k, l}, c);
        }
  return f;
}

/// Octahedral coordinates: (0.5, 0.5) is +Z, (0, 0) is -Z.
inline TiedCoordField tied_coordinate_field() {
  return tied_field<TiedCoordField>(TexCoord2<float>{0.5f, 0.5f}, TexCoord2<float>{0.0f, 0.0f});
}

/// Ray4 codes in the fallback band of a one-slab SlabAtlas (s' = 0.75, t = 0.5), whose (u, v)
/// are octahedral directions: tied_up (+Z) and tied_down (-Z).
inline constexpr glm::vec4 tied_up{0.5f, 0.5f, 0.75f, 0.5f}, tied_down{0.0f, 0.0f, 0.75f, 0.5f};
inline TiedRayField tied_ray_field() {
  return tied_field<TiedRayField>(Ray4<float>{tied_up.x, tied_up.y, tied_up.z, tied_up.w},
                                  Ray4<float>{tied_down.x, tied_down.y, tied_down.z, tied_down.w});
}

/// What the tied pixel sees: red-ish along +Z, green-ish along -Z.
inline glm::vec3 tied_colour(const glm::vec3& d) { return {0.5f + 0.5f * d.z, 0.5f - 0.5f * d.z, 0.25f}; }

/// An octahedral environment map of tied_colour.
inline EnvironmentMap<Octahedral> tied_environment() {
  EnvironmentMap<Octahedral> env(Octahedral(32, 32));
  env.fill(tied_colour);
  return env;
}

/// The illumination of tied_ray_field's codes: one slab (a constant, never read by them) and an
/// octahedral fallback map of tied_colour.
using TiedIllumination = ::lightslab::Illumination<Rgb<float>, LightField<Rgb<float>, Octahedral>>;  // (test::Illumination: ray4_scene.hpp)
inline TiedIllumination tied_illumination() {
  std::vector<LightField<Rgb<float>, TwoPlane>> slabs;
  slabs.emplace_back(TwoPlane(PlaneRect{.z = 3.0f}, PlaneRect{.z = 4.0f}));
  slabs.back().fill([](const Ray&) { return glm::vec3(0.0f, 0.0f, 1.0f); });
  LightField<Rgb<float>, Octahedral> map(Octahedral(32, 32));
  map.fill(tied_colour);
  return TiedIllumination(std::move(slabs), std::move(map));
}

}  // namespace lightslab::test
