// SPDX-License-Identifier: MIT
// visit_taps: the taps and weights of linear reconstruction, checked against the field's own
// Linear lookup (the weighted sum of the loaded taps is the lookup), in rank 4 and rank 2,
// inside the grid, clamped at its edges, on a grid of one sample in a dimension, and for queries
// without coordinates.
#include <gtest/gtest.h>

#include <random>

#include <lightslab/field/aliases.hpp>
#include <lightslab/field/taps.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/two_plane.hpp>
#include <lightslab/sample/covered.hpp>
#include <lightslab/sample/direction3.hpp>

namespace ls = lightslab;

namespace {

template <class Field>
void expect_taps_reconstruct(const Field& f, const typename Field::query_type& q) {
  using tr = typename Field::traits_type;
  typename Field::accum_type sum{};
  float wsum = 0.0f;
  int count = 0;
  const ls::QueryStatus s = ls::visit_taps(f, q, [&](const typename Field::sample_type& t, float w) {
    const auto a = tr::load(t);
    for (std::size_t c = 0; c < a.size(); ++c) sum[c] += w * a[c];
    wsum += w;
    ++count;
    EXPECT_GE(w, 0.0f);
  });
  const auto ref = f.lookup(q);
  ASSERT_EQ(s, ref.status);
  if (!ls::has_coordinates(s)) {
    EXPECT_EQ(count, 0);
    return;
  }
  EXPECT_EQ(count, 1 << Field::rank);
  EXPECT_NEAR(wsum, 1.0f, 1e-5f);
  const auto got = tr::decode(sum);
  if constexpr (requires { got.coverage; }) {
    EXPECT_NEAR(got.coverage, ref.value.coverage, 1e-5f);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(got.value[c], ref.value.value[c], 1e-4f);
  } else {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], ref.value[c], 1e-4f);
  }
}

}  // namespace

TEST(VisitTaps, WeightedTapsAreTheLinearLookupInRankFour) {
  using Field = ls::LightField<ls::Covered<ls::Direction3<float>>, ls::TwoPlane, ls::Cpu<>>;
  const ls::TwoPlane slab(ls::Frame{}, {1.0f, glm::vec2(-1), glm::vec2(1), {5, 4}}, {0.0f, glm::vec2(-1), glm::vec2(1), {7, 1}});
  Field f(slab);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  f.fill_index([&](const ls::Extents<4>& i) {
    const glm::vec3 d = glm::normalize(glm::vec3(0.3f * float(i[0]) - 1.0f, 0.2f * float(i[2]), -1.0f - 0.1f * float(i[3])));
    return ls::sample_traits<ls::Covered<ls::Direction3<float>>>::encode({d, (i[0] + i[3]) % 3 ? 1.0f : 0.0f});
  });
  for (int k = 0; k < 200; ++k) {
    // Origins on the (s,t) plane, some beyond it (clamped to the edge), towards the (u,v) plane.
    const glm::vec3 o(1.4f * U(rng), 1.4f * U(rng), 1.0f), t(1.3f * U(rng), 1.3f * U(rng), 0.0f);
    expect_taps_reconstruct(f, ls::Ray{o, t - o});
  }
  expect_taps_reconstruct(f, ls::Ray{{0, 0, 1}, {1, 0, 0}});  // parallel to the planes: no taps
}

TEST(VisitTaps, WeightedTapsAreTheLinearLookupInRankTwo) {
  ls::EnvironmentMap<ls::LatLong> env(ls::LatLong(16, 8));
  env.fill([](const glm::vec3& d) { return glm::vec3(0.5f + 0.5f * d.x, d.y * d.y, 0.25f); });
  std::mt19937 rng(3);
  std::normal_distribution<float> N;
  for (int k = 0; k < 200; ++k) {
    // Away from the seam and the poles, where the seam-aware sampler and clamped taps agree.
    glm::vec3 d(N(rng), 0.6f * N(rng), -std::abs(N(rng)) - 0.5f);
    expect_taps_reconstruct(env, d);
  }
  expect_taps_reconstruct(env, glm::vec3(0.0f));  // invalid: no taps
}
