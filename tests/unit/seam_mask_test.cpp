// SPDX-License-Identifier: MIT
// SeamMask: a cell is flagged exactly when its covered taps' coordinates spread over more than
// max_spread in u or v, checked against visit_taps for random rays, including clamped edges,
// uncovered samples (ignored) and a grid of one sample in a dimension; flagged_lanes (the mask
// read a block of lanes at once) against flagged_at.
#include <gtest/gtest.h>

#include <iterator>
#include <limits>
#include <random>
#include <vector>

#include <lightslab/field/taps.hpp>
#include <lightslab/render/seam_mask.hpp>

namespace ls = lightslab;

namespace {

using Code = ls::Covered<ls::TexCoord2<float>>;
using Field = ls::LightField<Code, ls::TwoPlane, ls::Cpu<>>;

/// SeamMask::flagged_lanes (the taps in vector lanes) against flagged_at lane by lane, for the
/// grid positions `grids` and positions off the grid (negative, past the end, NaN, infinite, on
/// integers), in blocks of block_lanes with random subsets of lanes asked for.
void expect_lanes_match(const ls::SeamMask& mask, std::vector<glm::vec4> grids, std::mt19937& rng) {
  constexpr std::size_t W = ls::detail::block_lanes;
  const float odd[] = {-0.5f, -7.0f, 0.0f, 1.0f, 2.0f, 2.5f, 5.0f, 8.0f, 9.0f, 1e9f, -1e9f,
                       std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                       -std::numeric_limits<float>::infinity()};
  std::uniform_int_distribution<std::size_t> pick(0, std::size(odd) - 1), dim(0, 3);
  for (std::size_t k = 0; k < 400; ++k) {
    glm::vec4 g = grids[k];
    g[static_cast<int>(dim(rng))] = odd[pick(rng)];
    grids.push_back(g);
  }
  while (grids.size() % W) grids.push_back(grids[grids.size() % 5]);
  std::size_t set = 0;
  for (std::size_t i = 0; i < grids.size(); i += W) {
    float g[4][W];
    for (std::size_t d = 0; d < 4; ++d)
      for (std::size_t k = 0; k < W; ++k) g[d][k] = grids[i + k][static_cast<int>(d)];
    const unsigned lanes = static_cast<unsigned>(rng()) & ((1u << W) - 1u);
    const unsigned bits = mask.flagged_lanes(g, lanes);
    for (std::size_t k = 0; k < W; ++k) {
      const bool want = (lanes >> k & 1u) && mask.flagged_at(grids[i + k]);
      ASSERT_EQ((bits >> k & 1u) != 0, want) << "position " << i + k;
      set += want;
    }
  }
  EXPECT_GT(set, 0u);
}

void expect_mask_matches_taps(const Field& f, float spread) {
  const ls::SeamMask mask(f, spread);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> U(-1.3f, 1.3f);
  std::vector<glm::vec4> grids;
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
    const glm::vec4 g = f.param().to_grid(e.coord);
    ASSERT_EQ(mask.flagged_at(g), want) << k;
    grids.push_back(g);
    flagged += want;
  }
  EXPECT_GT(flagged, 0);
  EXPECT_LT(flagged, 2000);
  EXPECT_GT(mask.count(), 0u);
  EXPECT_LT(mask.count(), mask.cells());
  expect_lanes_match(mask, grids, rng);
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
