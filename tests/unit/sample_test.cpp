// SPDX-License-Identifier: MIT
// Sample types (sample/*.hpp) under interpolation:
//  - Covered<S> is premultiplied: the filtered value is the weighted average of the *covered*
//    neighbours only, the filtered coverage the covered share of the weights (weights computed here
//    from the grid position, independently of the library); no covered neighbour gives coverage 0
//    and S's default value.
//  - Direction3 decode renormalizes an interpolated direction to unit length, and gives the zero
//    vector, never NaN, where the interpolated vector vanishes (antipodal samples, equal weights).
//  - the vector samples' encode/load round trip stays within sample_traits::max_error.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <string>

#include <lightslab/lightslab.hpp>

#include "support/archetypes.hpp"
#include "support/random.hpp"
#include "support/types.hpp"

namespace ls = lightslab;
using lightslab::test::PlanarArchetype;
using lightslab::test::Rng;

namespace {

template <class T>
class CoveredSample : public ::testing::Test {
 protected:
  using SampleT = ls::Covered<ls::Rgb<T>>;
  using TraitsT = ls::sample_traits<SampleT>;

  static constexpr double u = 1.0 / (1 << 24);

  /// A value range every scalar holds: [0, 1] for normalized ones, wider for float and half.
  static float random_value(Rng& rng) {
    return ls::scalar_traits<T>::normalized ? rng.uniformf(0.0f, 1.0f) : rng.uniformf(-3.0f, 8.0f);
  }
  static float garbage() { return ls::scalar_traits<T>::normalized ? 1.0f : 1000.0f; }
  /// Quantization of the stored values, float rounding, and (with `coverage` < 1) the rounding of
  /// the weights: the grid position c * (n - 1) and 1 - f carry absolute errors of about
  /// (n + 1) u, which the division by the filtered coverage amplifies into (n + 1) u |v| / coverage.
  static double value_tolerance(double coverage = 1.0, double n = 0.0) {
    const double m = ls::scalar_traits<T>::normalized ? 1.0 : 8.0;
    return lightslab::test::scalar_error<T>(m) + 64.0 * u * m + 4.0 * (n + 1.0) * u * m / coverage;
  }
  static SampleT make(glm::vec3 v, float coverage) {
    SampleT s;
    s.value = ls::sample_traits<ls::Rgb<T>>::encode(v);
    s.coverage = ls::scalar_traits<T>::from_float(coverage);
    return s;
  }
};

TYPED_TEST_SUITE(CoveredSample, lightslab::test::Scalars, lightslab::test::TypeNames);

/// Bilinear weights of the 4 taps of grid position (gx, gy) in an nx x ny grid, clamped to the edge:
/// returns the taps' indices and weights.
struct Tap {
  std::uint32_t i, j;
  double w;
};
std::array<Tap, 4> bilinear_taps(double gx, double gy, std::uint32_t nx, std::uint32_t ny) {
  auto axis = [](double g, std::uint32_t n, std::uint32_t& i0, double& f) {
    g = std::clamp(g, 0.0, n - 1.0);
    i0 = std::min(static_cast<std::uint32_t>(g), n - 2);
    f = g - i0;
  };
  std::uint32_t i0, j0;
  double fx, fy;
  axis(gx, nx, i0, fx);
  axis(gy, ny, j0, fy);
  return {Tap{i0, j0, (1 - fx) * (1 - fy)}, Tap{i0 + 1, j0, fx * (1 - fy)}, Tap{i0, j0 + 1, (1 - fx) * fy},
          Tap{i0 + 1, j0 + 1, fx * fy}};
}

}  // namespace

// The paper's silhouette case in 4D: a 2x2x2x2 slab whose samples with u index 0 hit the object
// (coverage 1, values v) and whose others missed it (coverage 0, garbage values). At the centre of
// the cell every one of the 16 weights is 1/16: coverage 1/2, value the mean of the 8 hits.
TYPED_TEST(CoveredSample, SilhouetteAveragesTheCoveredSamplesOnly) {
  using Fx = TestFixture;
  using S = typename Fx::SampleT;
  Rng rng("CoveredSample.SilhouetteAveragesTheCoveredSamplesOnly." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  const ls::TwoPlane slab(ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {2, 2}},
                          ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {2, 2}});
  for (int trial = 0; trial < 20; ++trial) {
    ls::LightField<S, ls::TwoPlane> field(slab);
    glm::dvec3 sum{0.0};
    field.fill_index([&](const ls::Extents<4>& idx) {
      if (idx[0] != 0) return Fx::make(glm::vec3(Fx::garbage()), 0.0f);
      const glm::vec3 v{Fx::random_value(rng), Fx::random_value(rng), Fx::random_value(rng)};
      sum += glm::dvec3(v);
      return Fx::make(v, 1.0f);
    }, ls::Serial{});
    const auto r = field.at_coord(glm::vec4(0.5f));
    EXPECT_NEAR(r.coverage, 0.5, 16 * Fx::u);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.value[k], sum[k] / 8.0, Fx::value_tolerance()) << "channel " << k;
    // and through a ray: the one through both rectangles' centres
    const auto l = field.lookup(ls::Ray{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 1.0f}});
    ASSERT_EQ(l.status, ls::QueryStatus::ok);
    EXPECT_NEAR(l.value.coverage, 0.5, 16 * Fx::u);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(l.value.value[k], sum[k] / 8.0, Fx::value_tolerance());
  }
}

// Anywhere in a rank-2 field with random binary coverage: coverage = sum of the covered taps'
// weights, value = their weighted average; where no tap is covered, exactly {S{}, 0}.
TYPED_TEST(CoveredSample, BinaryCoverageAnywhere) {
  using Fx = TestFixture;
  using S = typename Fx::SampleT;
  Rng rng("CoveredSample.BinaryCoverageAnywhere." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  constexpr std::uint32_t nx = 7, ny = 5;
  ls::LightField<S, PlanarArchetype> field(PlanarArchetype(nx, ny));
  std::array<std::array<glm::vec3, ny>, nx> value{};
  std::array<std::array<bool, ny>, nx> hit{};
  field.fill_index([&](const ls::Extents<2>& idx) {
    const bool h = rng.coin(0.6);
    hit[idx[0]][idx[1]] = h;
    if (!h) return Fx::make(glm::vec3(Fx::garbage()), 0.0f);
    value[idx[0]][idx[1]] = {Fx::random_value(rng), Fx::random_value(rng), Fx::random_value(rng)};
    return Fx::make(value[idx[0]][idx[1]], 1.0f);
  }, ls::Serial{});
  int empty = 0, partial = 0;
  for (int i = 0; i < 3000; ++i) {
    const glm::vec2 c{rng.uniformf(-0.1f, 1.1f), rng.uniformf(-0.1f, 1.1f)};
    double cov = 0.0;
    glm::dvec3 num{0.0};
    for (const Tap& t : bilinear_taps(c.x * (nx - 1.0), c.y * (ny - 1.0), nx, ny)) {
      if (!hit[t.i][t.j]) continue;
      cov += t.w;
      num += t.w * glm::dvec3(value[t.i][t.j]);
    }
    const auto r = field.at_coord(c);
    if (cov == 0.0) {
      ++empty;
      ASSERT_EQ(r.coverage, 0.0f);
      ASSERT_EQ(r.value, glm::vec3(0.0f)) << "S's default value, exactly";
      continue;
    }
    partial += cov < 1.0;
    ASSERT_NEAR(r.coverage, cov, 16 * Fx::u);
    for (int k = 0; k < 3; ++k)
      ASSERT_NEAR(r.value[k], num[k] / cov, Fx::value_tolerance(cov, nx)) << "channel " << k << " coverage " << cov;
  }
  EXPECT_GT(partial, 100);
}

// Fractional coverage: the weights are w * c, c the stored coverage as the scalar decodes it.
TYPED_TEST(CoveredSample, FractionalCoverageIsPremultiplied) {
  using Fx = TestFixture;
  using S = typename Fx::SampleT;
  Rng rng("CoveredSample.FractionalCoverageIsPremultiplied." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  constexpr std::uint32_t nx = 4, ny = 6;
  ls::LightField<S, PlanarArchetype> field(PlanarArchetype(nx, ny));
  std::array<std::array<glm::vec3, ny>, nx> value{};
  std::array<std::array<double, ny>, nx> coverage{};
  field.fill_index([&](const ls::Extents<2>& idx) {
    const glm::vec3 v{Fx::random_value(rng), Fx::random_value(rng), Fx::random_value(rng)};
    const S s = Fx::make(v, rng.uniformf(0.0f, 1.0f));
    value[idx[0]][idx[1]] = v;
    coverage[idx[0]][idx[1]] = ls::scalar_traits<TypeParam>::to_float(s.coverage);
    return s;
  }, ls::Serial{});
  for (int i = 0; i < 2000; ++i) {
    const glm::vec2 c{rng.uniformf(0.0f, 1.0f), rng.uniformf(0.0f, 1.0f)};
    double cov = 0.0;
    glm::dvec3 num{0.0};
    for (const Tap& t : bilinear_taps(c.x * (nx - 1.0), c.y * (ny - 1.0), nx, ny)) {
      cov += t.w * coverage[t.i][t.j];
      num += t.w * coverage[t.i][t.j] * glm::dvec3(value[t.i][t.j]);
    }
    const auto r = field.at_coord(c);
    ASSERT_NEAR(r.coverage, cov, 16 * Fx::u);
    if (cov < 1e-3) continue;  // a vanishing denominator says little about the value
    for (int k = 0; k < 3; ++k) ASSERT_NEAR(r.value[k], num[k] / cov, Fx::value_tolerance(cov, ny)) << "channel " << k;
  }
}

TYPED_TEST(CoveredSample, NothingCoveredGivesZeroCoverageAndTheDefaultValue) {
  using Fx = TestFixture;
  using S = typename Fx::SampleT;
  Rng rng("CoveredSample.NothingCovered." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  ls::LightField<S, PlanarArchetype> field(PlanarArchetype(3, 3));
  field.fill_index([&](const auto&) { return Fx::make(glm::vec3(Fx::random_value(rng)), 0.0f); }, ls::Serial{});
  for (int i = 0; i < 200; ++i) {
    const auto r = field.at_coord(glm::vec2{rng.uniformf(-1.0f, 2.0f), rng.uniformf(-1.0f, 2.0f)});
    ASSERT_EQ(r.coverage, 0.0f);
    ASSERT_EQ(r.value, glm::vec3(0.0f));
    ASSERT_TRUE((r == ls::CoveredValue<glm::vec3>{}));
  }
  // the traits alone
  ls::Accum<4> zero{};
  EXPECT_TRUE((ls::sample_traits<S>::decode(zero) == ls::CoveredValue<glm::vec3>{}));
}

TYPED_TEST(CoveredSample, StoreInvertsLoadAndEncodeInvertsDecode) {
  using Fx = TestFixture;
  using S = typename Fx::SampleT;
  using Tr = typename Fx::TraitsT;
  Rng rng("CoveredSample.StoreInvertsLoad." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int i = 0; i < 1000; ++i) {
    const glm::vec3 v{Fx::random_value(rng), Fx::random_value(rng), Fx::random_value(rng)};
    const S full = Fx::make(v, 1.0f);
    EXPECT_TRUE(Tr::store(Tr::load(full)) == full) << "coverage 1: store(load(s)) == s";
    const S none = Fx::make(v, 0.0f);
    EXPECT_TRUE(Tr::store(Tr::load(none)) == S{}) << "coverage 0: no value survives";
    const float c = rng.uniformf(0.25f, 1.0f);
    const auto back = Tr::decode(Tr::load(Tr::encode({v, c})));
    EXPECT_NEAR(back.coverage, c, lightslab::test::scalar_error<TypeParam>(1.0) + 1e-7);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(back.value[k], v[k], 2.0 * Fx::value_tolerance());
  }
}

// ============================================================================= Direction3

template <class T>
class Direction3Sample : public ::testing::Test {
 protected:
  using SampleT = ls::Direction3<T>;
  using TraitsT = ls::sample_traits<SampleT>;
  static glm::dvec3 random_unit(Rng& rng) {
    for (;;) {
      const glm::dvec3 v{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
      const double l = glm::length(v);
      if (l > 0.1 && l <= 1.0) return v / l;
    }
  }
  /// A two-sample rank-2 field holding a and b.
  static ls::LightField<SampleT, PlanarArchetype> pair_field(glm::vec3 a, glm::vec3 b) {
    ls::LightField<SampleT, PlanarArchetype> f(PlanarArchetype(2, 1));
    f.set({0, 0}, TraitsT::encode(a));
    f.set({1, 0}, TraitsT::encode(b));
    return f;
  }
};

TYPED_TEST_SUITE(Direction3Sample, lightslab::test::Scalars, lightslab::test::TypeNames);

// Interpolating between two directions gives a unit vector along their weighted sum: with each
// loaded component within e = max_error of the true one, the weighted sum w is within sqrt(3) e
// of the exact one, and normalizing moves it by at most 2 sqrt(3) e / |w|.
TYPED_TEST(Direction3Sample, InterpolationIsRenormalized) {
  using Fx = TestFixture;
  Rng rng("Direction3Sample.InterpolationIsRenormalized." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int i = 0; i < 300; ++i) {
    const glm::dvec3 a = Fx::random_unit(rng), b = Fx::random_unit(rng);
    if (glm::dot(a, b) < -0.9) continue;  // far from antipodal: the sum is not tiny
    const auto field = Fx::pair_field(glm::vec3(a), glm::vec3(b));
    for (int j = 0; j < 10; ++j) {
      const double f = rng.uniform();
      const glm::dvec3 w = (1 - f) * a + f * b;
      const glm::vec3 got = field.at_coord(glm::vec2(static_cast<float>(f), 0.5f));
      ASSERT_NEAR(glm::length(glm::dvec3(got)), 1.0, 1e-6) << "unit length";
      const double bound = 2.0 * std::sqrt(3.0) * (Fx::TraitsT::max_error(1.0f) + 1e-7) / glm::length(w) + 1e-6;
      ASSERT_LT(glm::length(glm::dvec3(got) - glm::normalize(w)), bound) << "f = " << f;
      ASSERT_GT(glm::dot(glm::dvec3(got), glm::normalize(w)), 0.99);
    }
  }
}

// The documented degenerate case: antipodal samples with equal weights have no mean direction;
// decode must give the zero vector, not NaN and not an arbitrary unit vector.
TYPED_TEST(Direction3Sample, AntipodalEqualWeightsGiveTheZeroVector) {
  using Fx = TestFixture;
  Rng rng("Direction3Sample.AntipodalEqualWeights." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  std::vector<glm::vec3> dirs = {{1, 0, 0}, {0, 1, 0}, {0, 0, -1}, glm::normalize(glm::vec3{1, 2, 3})};
  for (int i = 0; i < 20; ++i) dirs.push_back(glm::vec3(Fx::random_unit(rng)));
  int wrong = 0;
  std::string examples;
  for (const glm::vec3& d : dirs) {
    const auto field = Fx::pair_field(d, -d);
    const glm::vec3 got = field.at_coord(glm::vec2(0.5f, 0.5f));
    EXPECT_FALSE(std::isnan(got.x) || std::isnan(got.y) || std::isnan(got.z));
    if (got != glm::vec3(0.0f)) {
      if (++wrong <= 3)
        examples += "\n  d = (" + std::to_string(d.x) + ", " + std::to_string(d.y) + ", " + std::to_string(d.z) +
                    ") gave (" + std::to_string(got.x) + ", " + std::to_string(got.y) + ", " + std::to_string(got.z) + ")";
    }
  }
  EXPECT_EQ(wrong, 0) << "of " << dirs.size() << " antipodal pairs, " << wrong
                      << " decoded to a non-zero vector, e.g." << examples;
}

TYPED_TEST(Direction3Sample, DecodeNeverReturnsNaN) {
  using Tr = typename TestFixture::TraitsT;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_EQ(Tr::decode({0.0f, 0.0f, 0.0f}), glm::vec3(0.0f));
  EXPECT_EQ(Tr::decode({nan, 0.0f, 1.0f}), glm::vec3(0.0f));
  EXPECT_EQ(Tr::decode({inf, 0.0f, 0.0f}), glm::vec3(0.0f));
  EXPECT_EQ(Tr::decode({1e-30f, 0.0f, 0.0f}), glm::vec3(0.0f));
  const glm::vec3 big = Tr::decode({3e30f, 4e30f, 0.0f});  // len^2 overflows float
  EXPECT_FALSE(std::isnan(big.x) || std::isnan(big.y) || std::isnan(big.z));
  const glm::vec3 d = Tr::decode({0.0f, 3.0f, 4.0f});
  EXPECT_NEAR(d.y, 0.6f, 1e-7f);
  EXPECT_NEAR(d.z, 0.8f, 1e-7f);
}

// ============================================================================= vector samples

template <class S>
class VectorSample : public ::testing::Test {};
using VectorSamples =
    ::testing::Types<ls::Rgb<float>, ls::Rgb<ls::Half>, ls::Rgb<ls::Unorm8>, ls::Rgb<ls::Unorm16>, ls::TexCoord2<float>,
                     ls::TexCoord2<ls::Half>, ls::TexCoord2<ls::Unorm8>, ls::TexCoord2<ls::Unorm16>, ls::Ray4<float>,
                     ls::Ray4<ls::Half>, ls::Ray4<ls::Unorm8>, ls::Ray4<ls::Unorm16>>;
TYPED_TEST_SUITE(VectorSample, VectorSamples, lightslab::test::TypeNames);

TYPED_TEST(VectorSample, EncodeLoadRoundTripWithinMaxError) {
  using S = TypeParam;
  using Tr = ls::sample_traits<S>;
  using T = lightslab::test::scalar_of<S>;
  constexpr std::size_t N = Tr::channels;
  Rng rng("VectorSample.EncodeLoadRoundTrip." + lightslab::test::TypeName<S>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  static_assert(sizeof(S) == N * sizeof(T), "packed channels");
  for (int i = 0; i < 5000; ++i) {
    typename Tr::value_type v;
    for (std::size_t k = 0; k < N; ++k) v[static_cast<int>(k)] = rng.uniformf(0.0f, 1.0f);
    const auto a = Tr::load(Tr::encode(v));
    for (std::size_t k = 0; k < N; ++k) {
      ASSERT_LE(std::abs(a[k] - v[static_cast<int>(k)]), Tr::max_error(v[static_cast<int>(k)])) << "channel " << k;
    }
    const auto d = Tr::decode(a);
    for (std::size_t k = 0; k < N; ++k) ASSERT_EQ(d[static_cast<int>(k)], a[k]) << "decode is the accumulator itself";
    ASSERT_TRUE(Tr::store(a) == Tr::encode(v)) << "store(load(s)) == s";
  }
  // normalized scalars clamp to [0, 1]
  if constexpr (ls::scalar_traits<T>::normalized) {
    typename Tr::value_type v(-0.5f);
    v[0] = 7.0f;
    const auto a = Tr::load(Tr::encode(v));
    EXPECT_EQ(a[0], 1.0f);
    for (std::size_t k = 1; k < N; ++k) EXPECT_EQ(a[k], 0.0f);
  }
}
