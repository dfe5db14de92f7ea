// SPDX-License-Identifier: MIT
// Nearest reconstruction is a fetch, bit for bit: for random stored samples of every sample type and
// scalar (any code, any finite bit pattern; for ObjectId any 32 bits, NaN patterns included), a ray
// through a grid point, or perturbed by up to 0.4 grid steps, returns exactly the stored sample
// (nearest_sample) and exactly decode(load(stored)) (lookup / at_coord with Nearest); past the
// edges it returns the border sample.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include <lightslab/lightslab.hpp>

#include "support/archetypes.hpp"
#include "support/random.hpp"
#include "support/types.hpp"

namespace ls = lightslab;
using lightslab::test::Rng;
using lightslab::test::same_bits;

namespace {

template <class S>
class NearestIsAFetch : public ::testing::Test {};

using Samples = ::testing::Types<
    ls::Rgb<float>, ls::Rgb<ls::Half>, ls::Rgb<ls::Unorm8>, ls::Rgb<ls::Unorm16>, ls::Ray4<ls::Half>,
    ls::Ray4<ls::Unorm8>, ls::TexCoord2<float>, ls::TexCoord2<ls::Unorm16>, ls::Direction3<float>,
    ls::Direction3<ls::Half>, ls::Direction3<ls::Unorm8>, ls::Direction3<ls::Unorm16>, ls::Covered<ls::Rgb<ls::Half>>,
    ls::Covered<ls::Rgb<ls::Unorm8>>, ls::Covered<ls::TexCoord2<float>>, ls::Covered<ls::Direction3<ls::Unorm16>>,
    ls::Covered<ls::Ray4<ls::Unorm16>>, lightslab::test::ObjectId>;

ls::TwoPlane slab() {
  return ls::TwoPlane(ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {7, 8}},
                      ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {5, 6}});
}

template <class F>
void for_each_index(const ls::Extents<4>& e, F&& f) {
  for (std::uint32_t l = 0; l < e[3]; ++l)
    for (std::uint32_t k = 0; k < e[2]; ++k)
      for (std::uint32_t j = 0; j < e[1]; ++j)
        for (std::uint32_t i = 0; i < e[0]; ++i) f(ls::Extents<4>{i, j, k, l});
}

glm::vec4 grid_of(const ls::Extents<4>& idx) {
  return {static_cast<float>(idx[0]), static_cast<float>(idx[1]), static_cast<float>(idx[2]), static_cast<float>(idx[3])};
}

}  // namespace

TYPED_TEST_SUITE(NearestIsAFetch, Samples, lightslab::test::TypeNames);

TYPED_TEST(NearestIsAFetch, RaysThroughGridPointsReturnTheStoredSample) {
  using S = TypeParam;
  using Tr = ls::sample_traits<S>;
  Rng rng("NearestIsAFetch.RaysThroughGridPoints." + lightslab::test::TypeName<S>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  ls::LightField<S, ls::TwoPlane> field(slab());
  field.fill_index([&](const auto&) { return lightslab::test::random_sample<S>(rng); }, ls::Serial{});
  const auto& p = field.param();
  for_each_index(field.extents(), [&](const ls::Extents<4>& idx) {
    const S stored = field.at(idx);
    const auto want = Tr::decode(Tr::load(stored));
    const ls::Ray r = p.decode(p.from_grid(grid_of(idx)));
    const ls::Lookup<S> n = field.nearest_sample(r);
    ASSERT_EQ(n.status, ls::QueryStatus::ok);
    ASSERT_TRUE(n.value == stored) << "index " << idx[0] << " " << idx[1] << " " << idx[2] << " " << idx[3];
    ASSERT_TRUE(same_bits(n.value, stored));
    const auto l = field.lookup(r, ls::Nearest{});
    ASSERT_EQ(l.status, ls::QueryStatus::ok);
    ASSERT_TRUE(same_bits(l.value, want));
    ASSERT_TRUE(same_bits(field.at_coord(p.from_grid(grid_of(idx)), ls::Nearest{}), want));
    ASSERT_EQ(ls::nearest_grid_index<4>(field.extents(), p.to_grid(p.encode(r).coord)), idx);
  });
}

TYPED_TEST(NearestIsAFetch, PerturbedRaysReturnTheNearestStoredSample) {
  using S = TypeParam;
  using Tr = ls::sample_traits<S>;
  Rng rng("NearestIsAFetch.PerturbedRays." + lightslab::test::TypeName<S>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  ls::LightField<S, ls::TwoPlane> field(slab());
  field.fill_index([&](const auto&) { return lightslab::test::random_sample<S>(rng); }, ls::Serial{});
  const auto& p = field.param();
  int outside = 0;
  for_each_index(field.extents(), [&](const ls::Extents<4>& idx) {
    for (int rep = 0; rep < 2; ++rep) {
      glm::vec4 g = grid_of(idx);
      for (int d = 0; d < 4; ++d) g[d] += rng.uniformf(-0.4f, 0.4f);  // the nearest sample stays idx
      const ls::Ray r = p.decode(p.from_grid(g));
      const ls::Lookup<S> n = field.nearest_sample(r);
      ASSERT_TRUE(n.status == ls::QueryStatus::ok || n.status == ls::QueryStatus::outside);
      outside += n.status == ls::QueryStatus::outside;
      ASSERT_TRUE(same_bits(n.value, field.at(idx)))
          << "index " << idx[0] << " " << idx[1] << " " << idx[2] << " " << idx[3];
      const auto l = field.lookup(r, ls::Nearest{});
      ASSERT_EQ(l.status, n.status);
      ASSERT_TRUE(same_bits(l.value, Tr::decode(Tr::load(field.at(idx)))));
    }
  });
  EXPECT_GT(outside, 0) << "perturbations past the border were exercised";
}

TYPED_TEST(NearestIsAFetch, FarOutsideClampsToTheBorderSample) {
  using S = TypeParam;
  Rng rng("NearestIsAFetch.FarOutside." + lightslab::test::TypeName<S>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  ls::LightField<S, ls::TwoPlane> field(slab());
  field.fill_index([&](const auto&) { return lightslab::test::random_sample<S>(rng); }, ls::Serial{});
  const auto e = field.extents();
  for (int i = 0; i < 300; ++i) {
    glm::vec4 c;
    ls::Extents<4> want;
    for (int d = 0; d < 4; ++d) {
      switch (rng.integer(0, 2)) {
        case 0: c[d] = rng.uniformf(-5.0f, -0.2f); want[d] = 0; break;
        case 1: c[d] = rng.uniformf(1.2f, 5.0f); want[d] = e[d] - 1; break;
        default: {
          want[d] = rng.integer<std::uint32_t>(0, e[d] - 1);
          c[d] = static_cast<float>(want[d]) / static_cast<float>(e[d] - 1);
        }
      }
    }
    const auto got = field.at_coord(c, ls::Nearest{});
    ASSERT_TRUE(same_bits(got, ls::sample_traits<S>::decode(ls::sample_traits<S>::load(field.at(want)))));
  }
}

// Non-interpolable samples are Nearest-only; Nearest works on them, through the rank-2 archetype
// too, and carries all 32 bits of the id through the float accumulator.
TEST(NearestIsAFetch, ObjectIdsSurviveARank2Field) {
  Rng rng("NearestIsAFetch.ObjectIdsSurviveARank2Field");
  SCOPED_TRACE(lightslab::test::seed_trace());
  ls::LightField<lightslab::test::ObjectId, lightslab::test::PlanarArchetype> field(lightslab::test::PlanarArchetype(6, 5));
  field.fill_index([&](const ls::Extents<2>& idx) { return lightslab::test::ObjectId{0x7f800001u + idx[0] + 16 * idx[1]}; },
                   ls::Serial{});  // signalling-NaN bit patterns on purpose
  for (std::uint32_t j = 0; j < 5; ++j) {
    for (std::uint32_t i = 0; i < 6; ++i) {
      const glm::vec2 c{(i + rng.uniformf(-0.4f, 0.4f)) / 5.0f, (j + rng.uniformf(-0.4f, 0.4f)) / 4.0f};
      const auto r = field.lookup(c, ls::Nearest{});
      EXPECT_EQ(r.value, 0x7f800001u + i + 16 * j);
      EXPECT_EQ(field.nearest_sample(c).value.id, 0x7f800001u + i + 16 * j);
    }
  }
}

// "Nearest" is the closer neighbour: positions a little below and a little above each half-way
// point between two samples go to different samples (and outside the grid, to the border).
TEST(NearestIsAFetch, PicksTheCloserNeighbour) {
  Rng rng("NearestIsAFetch.PicksTheCloserNeighbour");
  SCOPED_TRACE(lightslab::test::seed_trace());
  constexpr std::uint32_t nx = 9, ny = 6;
  ls::LightField<lightslab::test::ObjectId, lightslab::test::PlanarArchetype> field(
      lightslab::test::PlanarArchetype(nx, ny));
  field.fill_index([](const ls::Extents<2>& idx) { return lightslab::test::ObjectId{idx[0] + 100 * idx[1]}; },
                   ls::Serial{});
  auto nearest = [](double g, std::uint32_t n) {
    return static_cast<std::uint32_t>(std::clamp(std::floor(g + 0.5), 0.0, n - 1.0));
  };
  int checked = 0;
  while (checked < 3000) {
    const double gx = rng.uniform(-1.5, nx + 0.5), gy = rng.uniform(-1.5, ny + 0.5);
    // stay clear of the exact half-way points, where either neighbour is nearest
    if (std::abs(gx - std::floor(gx) - 0.5) < 0.01 || std::abs(gy - std::floor(gy) - 0.5) < 0.01) continue;
    ++checked;
    const glm::vec2 c{static_cast<float>(gx / (nx - 1)), static_cast<float>(gy / (ny - 1))};
    const std::uint32_t want = nearest(gx, nx) + 100 * nearest(gy, ny);
    ASSERT_EQ(field.at_coord(c, ls::Nearest{}), want) << "grid position " << gx << ", " << gy;
    ASSERT_EQ(field.nearest_sample(c).value.id, want);
    const ls::Extents<2> idx = ls::nearest_grid_index<2>(field.extents(), field.param().to_grid(c));
    ASSERT_EQ(idx[0] + 100 * idx[1], want);
  }
}
