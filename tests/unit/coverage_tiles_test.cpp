// SPDX-License-Identifier: MIT
// CoverageTiles: empty_at is true only where a linear lookup gives exactly the default value with
// coverage 0 (checked against the lookup itself at random positions, in and outside the grid,
// for blobs of coverage, scattered single samples, garbage coverage values and one-sample
// dimensions), it does skip most of a sparse field, empty_block agrees with empty_at lane by lane,
// and a fully covered field has no empty tile.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>

#include <lightslab/backend/cpu.hpp>
#include <lightslab/backend/vq.hpp>
#include <lightslab/field/light_field.hpp>
#include <lightslab/render/coverage_tiles.hpp>
#include <lightslab/sample/covered.hpp>
#include <lightslab/sample/direction3.hpp>

#include "random.hpp"

namespace ls = lightslab;

namespace {

using Code = ls::Covered<ls::Direction3<ls::Half>>;
using Field = ls::LightField<Code, ls::TwoPlane, ls::Cpu<>>;

ls::TwoPlane slab(ls::Extents<4> e) {
  return ls::TwoPlane(ls::Frame{}, {1.0f, glm::vec2(-1), glm::vec2(1), {e[2], e[3]}},
                      {0.0f, glm::vec2(-1), glm::vec2(1), {e[0], e[1]}});
}

/// Checks empty_at (and empty_block) against the lookup at random grid positions; `fraction`:
/// the share found empty.
void check_tiles(const Field& f, const ls::CoverageTiles& tiles, ls::test::Rng& rng, double& fraction) {
  constexpr std::size_t W = ls::detail::block_lanes;
  const ls::Extents<4> e = f.extents();
  const auto sampler = ls::make_sampler(f.storage(), ls::Linear{});
  std::size_t empty = 0, total = 0;
  for (int b = 0; b < 4000; ++b) {
    float g[4][W];
    for (std::size_t k = 0; k < W; ++k)
      for (std::size_t d = 0; d < 4; ++d) g[d][k] = rng.uniformf(-1.0f, static_cast<float>(e[d]));
    if (b == 0) g[0][0] = std::numeric_limits<float>::quiet_NaN();
    const unsigned mask = tiles.empty_block(g);
    for (std::size_t k = 0; k < W; ++k) {
      const glm::vec4 p(g[0][k], g[1][k], g[2][k], g[3][k]);
      const bool is_empty = tiles.empty_at(p.x, p.y, p.z, p.w);
      EXPECT_EQ(((mask >> k) & 1u) != 0, is_empty) << "lane " << k;
      if (is_empty) {
        const auto v = ls::sample_traits<Code>::decode(sampler(p));
        const ls::CoveredValue<glm::vec3> none{};
        ASSERT_EQ(std::memcmp(&v, &none, sizeof v), 0)
            << "empty tile at " << p.x << ", " << p.y << ", " << p.z << ", " << p.w << " but coverage " << v.coverage;
        ++empty;
      }
      ++total;
    }
  }
  fraction = static_cast<double>(empty) / static_cast<double>(total);
}

}  // namespace

TEST(CoverageTiles, EmptyOnlyWhereTheLookupGivesNoCoverage) {
  ls::test::Rng rng("CoverageTiles.Empty");
  SCOPED_TRACE(ls::test::seed_trace());
  for (const ls::Extents<4> e : {ls::Extents<4>{64, 48, 5, 4}, ls::Extents<4>{600, 9, 3, 1}, ls::Extents<4>{1, 1, 1, 1},
                                 ls::Extents<4>{17, 1, 1, 6}}) {
    SCOPED_TRACE(testing::Message() << e[0] << " x " << e[1] << " x " << e[2] << " x " << e[3]);
    Field f(slab(e));
    // A blob of coverage that moves with (s,t), a few scattered covered samples, and garbage:
    // NaN, negative and zero coverage under non-zero directions (none of them counts).
    f.fill_index([&](const ls::Extents<4>& i) {
      const float du = float(i[0]) - (0.3f + 0.05f * float(i[2])) * float(e[0]);
      const float dv = float(i[1]) - (0.5f - 0.04f * float(i[3])) * float(e[1]);
      const bool blob = du * du + dv * dv < 0.02f * float(e[0] * e[0] + e[1] * e[1]);
      const bool speck = (i[0] * 31 + i[1] * 17 + i[2] * 7 + i[3] * 3) % 3001 == 0;
      const std::size_t garbage = (i[0] * 13 + i[1] * 5 + i[2]) % 5;
      Code c{};
      c.value = ls::Direction3<ls::Half>{ls::Half(0.6f), ls::Half(-0.8f), ls::Half(0.0f)};
      c.coverage = ls::Half(blob || speck ? 1.0f : garbage == 0 ? std::numeric_limits<float>::quiet_NaN()
                                                  : garbage == 1 ? -1.0f : 0.0f);
      return c;
    });
    const ls::CoverageTiles tiles(f);
    ASSERT_TRUE(tiles.enabled());
    double skipped = 0.0;
    check_tiles(f, tiles, rng, skipped);
    std::printf("[ measured ] %u x %u x %u x %u: %.1f%% of random lookups in empty tiles\n", e[0], e[1], e[2], e[3],
                100.0 * skipped);
    if (e[0] == 64) {
      EXPECT_GT(skipped, 0.3) << "a sparse field should mostly be skipped";
    }
  }
}

TEST(CoverageTiles, AFullyCoveredFieldHasNoEmptyTile) {
  ls::test::Rng rng("CoverageTiles.Full");
  Field f(slab({20, 20, 3, 3}));
  f.fill_index([](const ls::Extents<4>&) {
    Code c{};
    c.coverage = ls::Half(0.25f);
    return c;
  });
  const ls::CoverageTiles tiles(f);
  double skipped = 1.0;
  check_tiles(f, tiles, rng, skipped);
  EXPECT_EQ(skipped, 0.0);
  const ls::CoverageTiles none;
  EXPECT_FALSE(none.enabled());
  EXPECT_FALSE(none.empty_at(0, 0, 0, 0));
}

// Every footprint that reads an isolated covered sample (16 per sample: it is the lower or the
// upper tap in each dimension), with the other taps uncovered, tiles at their edges included.
TEST(CoverageTiles, EveryFootprintOfACoveredSampleIsKept) {
  ls::test::Rng rng("CoverageTiles.Footprints");
  SCOPED_TRACE(ls::test::seed_trace());
  const ls::Extents<4> e{40, 33, 4, 3};
  const std::vector<ls::Extents<4>> covered = {{8, 8, 1, 1}, {7, 16, 2, 0}, {0, 0, 0, 0}, {39, 32, 3, 2}, {16, 15, 3, 1}, {24, 1, 0, 2}};
  Field f(slab(e));
  for (const auto& x : covered) {
    Code c{};
    c.coverage = ls::Half(1.0f);
    f.set(x, c);
  }
  const ls::CoverageTiles tiles(f);
  const auto sampler = ls::make_sampler(f.storage(), ls::Linear{});
  int probes = 0;
  for (const auto& x : covered)
    for (unsigned o = 0; o < 16; ++o) {
      glm::vec4 g;
      bool valid = true;
      for (int d = 0; d < 4; ++d) {
        const int lower = int(x[d]) - int((o >> d) & 1u);
        if (lower < 0 || lower > int(e[d]) - 2) valid = false;
        g[d] = float(lower) + rng.uniformf(0.05f, 0.95f);
      }
      if (!valid) continue;
      ASSERT_GT(ls::sample_traits<Code>::decode(sampler(g)).coverage, 0.0f);
      EXPECT_FALSE(tiles.empty_at(g.x, g.y, g.z, g.w)) << "sample " << x[0] << "," << x[1] << "," << x[2] << "," << x[3]
                                                       << " as tap " << o;
      ++probes;
    }
  EXPECT_GT(probes, 30);
}
