// SPDX-License-Identifier: MIT
// SeamMask: a cell is flagged exactly when its covered taps' coordinates spread over more than
// max_spread in u or v, checked against visit_taps for random rays, including clamped edges,
// uncovered samples (ignored) and a grid of one sample in a dimension.
#include <gtest/gtest.h>

#include <random>

#include <lightslab/field/taps.hpp>
#include <lightslab/render/seam_mask.hpp>

namespace ls = lightslab;

namespace {

using Code = ls::Covered<ls::TexCoord2<float>>;
using Field = ls::LightField<Code, ls::TwoPlane, ls::Cpu<>>;

void expect_mask_matches_taps(const Field& f, float spread) {
  const ls::SeamMask mask(f, spread);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> U(-1.3f, 1.3f);
  int flagged = 0;
  for (int k = 0; k < 2000; ++k) {
    const glm::vec3 o(U(rng), U(rng), 1.0f), t(U(rng), U(rng), 0.0f);
    const ls::Ray ray{o, t - o};
    glm::vec2 lo(10.0f), hi(-10.0f);
    const auto st = ls::visit_taps(f, ray, [&](const Code& s, float) {
      if (!(s.coverage > 0.0f)) return;
      lo = glm::min(lo, glm::vec2(s.value.u, s.value.v));
      hi = glm::max(hi, glm::vec2(s.value.u, s.value.v));
    });
    ASSERT_TRUE(ls::has_coordinates(st));
    const bool want = hi.x - lo.x > spread || hi.y - lo.y > spread;
    const auto e = f.param().encode(ray);
    ASSERT_EQ(mask.flagged_at(f.param().to_grid(e.coord)), want) << k;
    flagged += want;
  }
  EXPECT_GT(flagged, 0);
  EXPECT_LT(flagged, 2000);
  EXPECT_GT(mask.count(), 0u);
  EXPECT_LT(mask.count(), mask.cells());
}

}  // namespace

TEST(SeamMask, FlagsExactlyTheCellsWhoseCoveredTapsSpreadTooFar) {
  const ls::TwoPlane slab(ls::Frame{}, {1.0f, glm::vec2(-1), glm::vec2(1), {6, 5}}, {0.0f, glm::vec2(-1), glm::vec2(1), {9, 7}});
  Field f(slab);
  // u wraps around (a lat-long seam every few samples along u and s); a few samples uncovered.
  f.fill_index([](const ls::Extents<4>& i) {
    const float u = std::fmod(0.7f + 0.04f * float(i[0]) + 0.06f * float(i[2]) + 0.03f * float(i[3]), 1.0f);
    const float v = 0.1f + 0.02f * float(i[1]);
    const float c = (i[0] * 7 + i[1] * 3 + i[2]) % 11 == 0 ? 0.0f : 1.0f;
    return Code{{u, v}, c};
  });
  expect_mask_matches_taps(f, 0.25f);
  expect_mask_matches_taps(f, 0.6f);
  EXPECT_THROW(ls::SeamMask(f, 0.0f), ls::Error);
}

TEST(SeamMask, HandlesAGridOfOneSampleInADimension) {
  const ls::TwoPlane slab(ls::Frame{}, {1.0f, glm::vec2(-1), glm::vec2(1), {1, 4}}, {0.0f, glm::vec2(-1), glm::vec2(1), {8, 1}});
  Field f(slab);
  f.fill_index([](const ls::Extents<4>& i) { return Code{{std::fmod(0.6f + 0.06f * float(i[0] + i[3]), 1.0f), 0.5f}, 1.0f}; });
  expect_mask_matches_taps(f, 0.25f);
}
