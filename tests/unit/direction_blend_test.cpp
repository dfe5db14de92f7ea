// SPDX-License-Identifier: MIT
// The direction blend of coordinate codes where the taps' directions cancel out: the blended
// direction is zero, has no coordinates, and the pixel takes the coordinates of its heaviest
// covered tap, the first of the largest weights in visit_taps' order. Checked for the
// per-pixel blend (blend::Directions) and the blend in lanes (blend::Detect), on a field built
// by hand so that the weights tie exactly: a ray along -z through the middle of a (u, s) cell,
// u and s positions 1.5, v and t at samples; the samples of u index 1 hold +Z's octahedral
// coordinates (0.5, 0.5), those of u index 2 hold -Z's (0, 0).
#include <gtest/gtest.h>

#include <span>
#include <vector>

#include <lightslab/field/illumination.hpp>
#include <lightslab/field/light_field.hpp>
#include <lightslab/field/taps.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/slab_atlas.hpp>
#include <lightslab/render/two_pass.hpp>

#include "support/tied_taps.hpp"

namespace ls = lightslab;

namespace {

using Code = ls::Covered<ls::TexCoord2<float>>;
using Field = ls::test::TiedCoordField;
using Refl = ls::LightField<ls::Covered<ls::Reflection<float>>, ls::TwoPlane, ls::Cpu<>>;
using Env = ls::EnvironmentMap<ls::Octahedral>;

}  // namespace

TEST(DirectionBlend, CancellingDirectionsTakeTheFirstOfTheHeaviestTaps) {
  const Field field = ls::test::tied_coordinate_field();
  const ls::Octahedral param(32, 32);
  ASSERT_EQ(param.decode({0.5f, 0.5f}), glm::vec3(0.0f, 0.0f, 1.0f));
  ASSERT_EQ(param.decode({0.0f, 0.0f}), glm::vec3(0.0f, 0.0f, -1.0f));
  const Env env = ls::test::tied_environment();
  ASSERT_EQ(env.param(), param);

  // One pixel: its ray is the camera's forward direction, (0, 0, -1), from x = 0.5.
  const ls::PinholeCamera cam = ls::test::tied_camera();
  const ls::Ray ray = cam.ray(0, 0);
  ASSERT_EQ(ray.direction, glm::vec3(0.0f, 0.0f, -1.0f));
  const ls::Encoded<4> e = field.param().encode(ray);
  ASSERT_EQ(e.status, ls::QueryStatus::ok);
  ASSERT_EQ(field.param().to_grid(e.coord), glm::vec4(1.5f, 1.0f, 1.5f, 1.0f));

  // The independent expectation: the tap weights from visit_taps, the blended direction zero,
  // the first of the largest weights +Z's sample and the last -Z's, so a tie broken the other
  // way shows.
  float best = -1.0f, last_best_u = -1.0f, first_best_u = -1.0f;
  glm::vec3 sum(0.0f);
  ls::visit_taps(field, ray, [&](const Code& s, float w) {
    sum += w * param.decode({s.value.u, s.value.v});
    if (w > best) best = w, first_best_u = s.value.u;
    if (w >= best) last_best_u = s.value.u;
  });
  ASSERT_EQ(sum, glm::vec3(0.0f));
  ASSERT_EQ(param.encode(sum).status, ls::QueryStatus::invalid);
  ASSERT_EQ(best, 0.25f);
  ASSERT_EQ(first_best_u, 0.5f);
  ASSERT_EQ(last_best_u, 0.0f);
  auto at = [&](glm::vec2 c) {  // the map's colour at coordinates c
    glm::vec3 out(0.0f);
    env.lookup_coords(std::span<const glm::vec2>(&c, 1), std::span<glm::vec3>(&out, 1));
    return out;
  };
  const glm::vec3 want = at({0.5f, 0.5f});  // +Z's colour
  ASSERT_GT(want.x, 0.9f);
  ASSERT_LT(want.y, 0.1f);

  ls::TwoPassRenderer<Field, Refl, Env, ls::blend::Directions> one_by_one(field, nullptr, env);
  ls::TwoPassRenderer<Field, Refl, Env, ls::blend::Detect> lanes(field, nullptr, env, ls::blend::Detect{.max_spread = 1e-30f});
  ls::TwoPassRenderer<Field, Refl, Env, ls::blend::Codes> codes(field, nullptr, env);
  const ls::RenderedFrame a = one_by_one.render(cam), b = lanes.render(cam), c = codes.render(cam);
  EXPECT_EQ(a.direction_blended, 1u);
  EXPECT_EQ(b.direction_blended, 1u);
  EXPECT_EQ(c.direction_blended, 0u);
  EXPECT_EQ(a.coverage[0], 1.0f);
  EXPECT_EQ(a.pixels[0], want);
  EXPECT_EQ(b.pixels[0], want);
  // Blending the codes instead reads the map at (0.25, 0.25), a direction on the equator.
  EXPECT_EQ(c.pixels[0], at({0.25f, 0.25f}));
}

TEST(DirectionBlend, CancellingRaysOfAnAtlasTakeTheFirstOfTheHeaviestTaps) {
  // The same for Ray4 codes in a SlabAtlas, whose blend is in ray space: codes in the fallback
  // band (K = 1 slab: s' = 0.75, t = 0.5) hold octahedral directions, +Z at u index 1 and -Z at
  // u index 2; the four tied taps' directions sum to zero, so the pixel takes the first
  // heaviest tap's code, and pass 2 reads the fallback map along +Z.
  using RayField = ls::test::TiedRayField;
  using Illum = ls::test::TiedIllumination;
  const RayField field = ls::test::tied_ray_field();
  const glm::vec4 up = ls::test::tied_up, down = ls::test::tied_down;
  const Illum illum = ls::test::tied_illumination();
  const ls::SlabAtlas& atlas = illum.atlas();
  ASSERT_EQ(atlas.decode(up).direction, glm::vec3(0.0f, 0.0f, 1.0f));
  ASSERT_EQ(atlas.decode(down).direction, glm::vec3(0.0f, 0.0f, -1.0f));
  const glm::vec3 want = illum.at_coord(up);  // the map along +Z
  ASSERT_GT(want.x, 0.9f);
  ASSERT_LT(want.y, 0.1f);

  const ls::PinholeCamera cam = ls::test::tied_camera();
  ASSERT_EQ(field.param().to_grid(field.param().encode(cam.ray(0, 0)).coord), glm::vec4(1.5f, 1.0f, 1.5f, 1.0f));
  ls::TwoPassRenderer<RayField, Refl, Illum, ls::blend::Directions> blended(field, nullptr, illum);
  const ls::RenderedFrame a = blended.render(cam);
  EXPECT_EQ(a.direction_blended, 1u);
  EXPECT_EQ(a.coverage[0], 1.0f);
  EXPECT_EQ(a.pixels[0], want);
}
