// SPDX-License-Identifier: MIT
// Linear reconstruction (backend/reconstruct.hpp through LightField) reproduces multilinear
// functions: a field filled with samples of a random multilinear polynomial of the normalized grid
// position (support/multilinear.hpp, all 2^R monomials) returns that polynomial, evaluated in double
// at the continuous position, at grid points and between them, through at_coord(coord) and through
// lookup(query) — for every storage scalar within its quantization step, for rank 4 (TwoPlane,
// quadrilinear) and rank 2 (the test-only PlanarArchetype, bilinear). Outside [0, n - 1] the value
// is the polynomial at the clamped position; a NaN position is position 0.
//
// Tolerance per channel, with M = max |f| and u = 2^-24:
//   scalar_traits<T>::max_error(M)      each stored sample is off by at most this, and the filter
//                                       weights are non-negative and sum to 1;
// + 32 u M                              float rounding of the 2^R - 1 nested lerps;
// + lipschitz_sum(f) * dx               dx = how far the position the library evaluates can be from
//                                       the one the test asks for: 4u from c * (n - 1) and 1 - w,
//                                       plus, through a ray, the encode round-trip bound of
//                                       support/slab.hpp.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>

#include <lightslab/lightslab.hpp>

#include "support/archetypes.hpp"
#include "support/multilinear.hpp"
#include "support/random.hpp"
#include "support/slab.hpp"
#include "support/types.hpp"

namespace ls = lightslab;
using lightslab::test::Multilinear;
using lightslab::test::Rng;

namespace {

template <class S, class P>
struct Case {
  using sample = S;
  using param = P;
};

/// Two configurations per rank: one with every extent >= 2, one with an extent of 1.
template <class P>
P make_param(int config);

template <>
ls::TwoPlane make_param<ls::TwoPlane>(int config) {
  if (config == 0)  // extents {5, 6, 7, 8}
    return ls::TwoPlane(ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {7, 8}},
                        ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {5, 6}});
  // extents {4, 2, 1, 3}, offset rectangles
  return ls::TwoPlane(ls::PlaneRect{-0.5f, {0.0f, -1.0f}, {2.0f, 0.5f}, {1, 3}},
                      ls::PlaneRect{1.5f, {-1.0f, 0.0f}, {1.0f, 3.0f}, {4, 2}});
}

template <>
lightslab::test::PlanarArchetype make_param<lightslab::test::PlanarArchetype>(int config) {
  return config == 0 ? lightslab::test::PlanarArchetype(9, 6) : lightslab::test::PlanarArchetype(1, 4);
}

/// Normalized position along one dimension of the continuous grid position g (n samples), after
/// the clamp-to-edge rule: NaN -> 0, below 0 -> 0, above n - 1 -> n - 1. With one sample it is 0.
double clamped_normalized(double g, std::uint32_t n) {
  if (n <= 1) return 0.0;
  const double top = n - 1.0;
  if (!(g > 0.0)) g = 0.0;
  if (g > top) g = top;
  return g / top;
}

template <class C>
class Multilinearity : public ::testing::Test {
 protected:
  using S = typename C::sample;
  using P = typename C::param;
  using T = lightslab::test::scalar_of<S>;
  using Field = ls::LightField<S, P>;
  static constexpr std::size_t R = P::rank;
  static constexpr std::size_t N = ls::sample_traits<S>::channels;
  using Coord = typename P::coord_type;

  /// Field over config `config`, filled with samples of one random polynomial per channel.
  struct Setup {
    Field field;
    std::array<Multilinear<R>, N> f;
    double max_abs = 0.0, lipschitz = 0.0;
  };

  static Setup make(int config, Rng& rng) {
    Setup s{Field(make_param<P>(config)), {}, 0.0, 0.0};
    const double lo = ls::scalar_traits<T>::normalized ? 0.05 : -4.0;
    const double hi = ls::scalar_traits<T>::normalized ? 0.95 : 6.0;
    for (auto& p : s.f) {
      p = Multilinear<R>::random(rng, lo, hi);
      s.max_abs = std::max(s.max_abs, p.max_abs());
      s.lipschitz = std::max(s.lipschitz, p.lipschitz_sum());
    }
    const ls::Extents<R> e = s.field.extents();
    s.field.fill_index([&](const ls::Extents<R>& idx) {
      typename Multilinear<R>::Point x{};
      for (std::size_t d = 0; d < R; ++d) x[d] = clamped_normalized(idx[d], e[d]);
      ls::Accum<N> a{};
      for (std::size_t k = 0; k < N; ++k) a[k] = static_cast<float>(s.f[k](x));
      return ls::sample_traits<S>::store(a);
    });
    return s;
  }

  /// The polynomial's point for normalized coordinates c (what at_coord is asked for).
  static typename Multilinear<R>::Point point_of(const Setup& s, const Coord& c) {
    const ls::Extents<R> e = s.field.extents();
    typename Multilinear<R>::Point x{};
    for (std::size_t d = 0; d < R; ++d) {
      const double cd = c[static_cast<int>(d)];
      // to_grid(c) = c * (n - 1) for both parameterizations; +-inf stay infinite, NaN stays NaN
      x[d] = clamped_normalized(e[d] > 1 ? cd * (e[d] - 1.0) : 0.0 * cd, e[d]);
    }
    return x;
  }

  static double tolerance(const Setup& s, double dx) {
    const double u = std::ldexp(1.0, -24);
    return lightslab::test::scalar_error<T>(s.max_abs) + 32.0 * u * s.max_abs + s.lipschitz * (dx + 4.0 * u);
  }

  /// Expects value == f(point) channel by channel within tol.
  template <class V>
  static void expect_value(const Setup& s, const V& value, const typename Multilinear<R>::Point& x, double tol) {
    for (std::size_t k = 0; k < N; ++k) {
      const double want = s.f[k](x);
      ASSERT_NEAR(lightslab::test::channel(value, k), want, tol) << "channel " << k;
    }
  }

  static Coord random_coord(Rng& rng, double lo, double hi) {
    Coord c;
    for (std::size_t d = 0; d < R; ++d) c[static_cast<int>(d)] = rng.uniformf(static_cast<float>(lo), static_cast<float>(hi));
    return c;
  }

  /// The query at coordinates c and the bound on how far encode(query) lands from c.
  static std::pair<typename P::query_type, double> query_at(const Setup& s, const Coord& c) {
    const auto q = s.field.param().decode(c);
    if constexpr (std::is_same_v<P, ls::TwoPlane>) {
      const auto& p = s.field.param();
      const auto h = lightslab::test::reference_hit(p, q);
      return {q, lightslab::test::tolerance(p, q, h).coord};
    } else {
      return {q, 0.0};
    }
  }
};

}  // namespace

namespace lightslab::test {
template <class S, class P>
struct TypeName<Case<S, P>> {
  static std::string get() { return TypeName<S>::get() + "_rank" + std::to_string(P::rank); }
};
}  // namespace lightslab::test

namespace {
using Planar = lightslab::test::PlanarArchetype;
using Cases = ::testing::Types<
    // rank 4: quadrilinear over TwoPlane
    Case<ls::Rgb<float>, ls::TwoPlane>, Case<ls::Rgb<ls::Half>, ls::TwoPlane>, Case<ls::Rgb<ls::Unorm8>, ls::TwoPlane>,
    Case<ls::Rgb<ls::Unorm16>, ls::TwoPlane>, Case<ls::Ray4<float>, ls::TwoPlane>, Case<ls::Ray4<ls::Half>, ls::TwoPlane>,
    Case<ls::Ray4<ls::Unorm8>, ls::TwoPlane>, Case<ls::Ray4<ls::Unorm16>, ls::TwoPlane>,
    Case<ls::TexCoord2<float>, ls::TwoPlane>, Case<ls::TexCoord2<ls::Half>, ls::TwoPlane>,
    Case<ls::TexCoord2<ls::Unorm8>, ls::TwoPlane>, Case<ls::TexCoord2<ls::Unorm16>, ls::TwoPlane>,
    Case<lightslab::test::MinimalSample, ls::TwoPlane>,
    // rank 2: bilinear over the archetype
    Case<ls::Rgb<float>, Planar>, Case<ls::Rgb<ls::Half>, Planar>, Case<ls::Rgb<ls::Unorm8>, Planar>,
    Case<ls::Rgb<ls::Unorm16>, Planar>, Case<ls::TexCoord2<ls::Unorm16>, Planar>, Case<ls::Ray4<ls::Half>, Planar>,
    Case<lightslab::test::MinimalSample, Planar>>;
}  // namespace

TYPED_TEST_SUITE(Multilinearity, Cases, lightslab::test::TypeNames);

TYPED_TEST(Multilinearity, ExactAtEveryGridPoint) {
  using Fx = TestFixture;
  Rng rng("Multilinearity.ExactAtEveryGridPoint." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int config = 0; config < 2; ++config) {
    SCOPED_TRACE("config " + std::to_string(config));
    const auto s = Fx::make(config, rng);
    const double tol = Fx::tolerance(s, 0.0);
    const auto e = s.field.extents();
    std::size_t visited = 0;
    for (std::size_t flat = 0; flat < s.field.size(); ++flat) {
      typename Fx::Coord c;
      std::size_t rest = flat;
      for (std::size_t d = 0; d < Fx::R; ++d) {
        const auto k = static_cast<std::uint32_t>(rest % e[d]);
        rest /= e[d];
        c[static_cast<int>(d)] = e[d] > 1 ? static_cast<float>(k) / static_cast<float>(e[d] - 1) : 0.5f;
      }
      ASSERT_NO_FATAL_FAILURE(Fx::expect_value(s, s.field.at_coord(c), Fx::point_of(s, c), tol)) << "grid point " << flat;
      ++visited;
    }
    EXPECT_EQ(visited, s.field.size());
  }
}

TYPED_TEST(Multilinearity, ExactBetweenGridPoints) {
  using Fx = TestFixture;
  Rng rng("Multilinearity.ExactBetweenGridPoints." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int config = 0; config < 2; ++config) {
    SCOPED_TRACE("config " + std::to_string(config));
    const auto s = Fx::make(config, rng);
    const double tol = Fx::tolerance(s, 0.0);
    for (int i = 0; i < 1500; ++i) {
      const auto c = Fx::random_coord(rng, 0.0, 1.0);
      ASSERT_NO_FATAL_FAILURE(Fx::expect_value(s, s.field.at_coord(c), Fx::point_of(s, c), tol)) << "sample " << i;
      ASSERT_NO_FATAL_FAILURE(
          Fx::expect_value(s, s.field.at_coord(c, ls::Linear{}), Fx::point_of(s, c), tol));  // Linear is the default
    }
  }
}

TYPED_TEST(Multilinearity, ExactAlongQueries) {
  using Fx = TestFixture;
  Rng rng("Multilinearity.ExactAlongQueries." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int config = 0; config < 2; ++config) {
    SCOPED_TRACE("config " + std::to_string(config));
    const auto s = Fx::make(config, rng);
    for (int i = 0; i < 500; ++i) {
      const auto c = Fx::random_coord(rng, 0.0, 1.0);
      const auto [q, dc] = Fx::query_at(s, c);
      const auto r = s.field.lookup(q);
      ASSERT_EQ(r.status, ls::QueryStatus::ok);
      ASSERT_NO_FATAL_FAILURE(Fx::expect_value(s, r.value, Fx::point_of(s, c), Fx::tolerance(s, dc))) << "sample " << i;
    }
  }
}

TYPED_TEST(Multilinearity, ClampsToTheEdgeOutsideTheGrid) {
  using Fx = TestFixture;
  Rng rng("Multilinearity.ClampsToTheEdgeOutsideTheGrid." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int config = 0; config < 2; ++config) {
    SCOPED_TRACE("config " + std::to_string(config));
    const auto s = Fx::make(config, rng);
    const double tol = Fx::tolerance(s, 0.0);
    int outside = 0;
    for (int i = 0; i < 1000; ++i) {
      const auto c = Fx::random_coord(rng, -0.75, 1.75);
      ASSERT_NO_FATAL_FAILURE(Fx::expect_value(s, s.field.at_coord(c), Fx::point_of(s, c), tol)) << "sample " << i;
      // the same through a query: status outside (when it is), value clamped
      const auto [q, dc] = Fx::query_at(s, c);
      const auto r = s.field.lookup(q);
      // strictly outside: beyond the edge tolerance (within it, encode clamps and says ok)
      bool out = false, near_edge = false;
      for (std::size_t d = 0; d < Fx::R; ++d) {
        const float cd = c[static_cast<int>(d)];
        out = out || cd < -2e-5f || cd > 1.0f + 2e-5f;
        near_edge = near_edge || (cd < 0.0f && cd >= -2e-5f) || (cd > 1.0f && cd <= 1.0f + 2e-5f);
      }
      if (!out || near_edge) continue;
      ++outside;
      ASSERT_EQ(r.status, ls::QueryStatus::outside);
      ASSERT_NO_FATAL_FAILURE(Fx::expect_value(s, r.value, Fx::point_of(s, c), Fx::tolerance(s, dc))) << "sample " << i;
    }
    EXPECT_GT(outside, 500);
  }
}

TYPED_TEST(Multilinearity, NonFinitePositionsGoToTheEdges) {
  using Fx = TestFixture;
  Rng rng("Multilinearity.NonFinitePositionsGoToTheEdges." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const auto s = Fx::make(0, rng);
  const double tol = Fx::tolerance(s, 0.0);
  for (int i = 0; i < 200; ++i) {
    auto c = Fx::random_coord(rng, 0.0, 1.0);
    typename Multilinear<Fx::R>::Point want = Fx::point_of(s, c);
    for (std::size_t d = 0; d < Fx::R; ++d) {
      switch (rng.integer(0, 4)) {
        case 0: c[static_cast<int>(d)] = nan; want[d] = 0.0; break;   // NaN: sample 0
        case 1: c[static_cast<int>(d)] = -nan; want[d] = 0.0; break;
        case 2: c[static_cast<int>(d)] = inf; want[d] = 1.0; break;   // above the top: the top
        case 3: c[static_cast<int>(d)] = -inf; want[d] = 0.0; break;
        default: break;                                               // finite
      }
    }
    const auto v = s.field.at_coord(c);
    for (std::size_t k = 0; k < Fx::N; ++k) ASSERT_FALSE(std::isnan(lightslab::test::channel(v, k)));
    ASSERT_NO_FATAL_FAILURE(Fx::expect_value(s, v, want, tol)) << "sample " << i;
  }
  // all NaN: exactly the first stored sample's decoded value
  typename Fx::Coord all_nan;
  for (std::size_t d = 0; d < Fx::R; ++d) all_nan[static_cast<int>(d)] = nan;
  const auto v = s.field.at_coord(all_nan);
  const auto first = ls::sample_traits<typename Fx::S>::decode(ls::sample_traits<typename Fx::S>::load(s.field.at({})));
  for (std::size_t k = 0; k < Fx::N; ++k) EXPECT_EQ(lightslab::test::channel(v, k), lightslab::test::channel(first, k));
}

// Linear weights are exact at grid points: the value there is the stored sample's value itself,
// bit for bit, whatever the neighbours hold (a weight of exactly 0 or 1 on every axis).
TYPED_TEST(Multilinearity, GridPointsReturnTheStoredSampleExactly) {
  using Fx = TestFixture;
  using Sample = typename Fx::S;
  Rng rng("Multilinearity.GridPointsReturnTheStoredSampleExactly." + lightslab::test::TypeName<TypeParam>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  typename Fx::Field field(make_param<typename Fx::P>(0));
  field.fill_index([&](const auto&) {
    if constexpr (std::is_same_v<Sample, lightslab::test::MinimalSample>) return Sample{rng.uniformf(-10.0f, 10.0f)};
    else return lightslab::test::random_sample<Sample>(rng);
  }, ls::Serial{});
  const auto e = field.extents();
  for (int i = 0; i < 300; ++i) {
    ls::Extents<Fx::R> idx;
    typename Fx::Coord g;
    for (std::size_t d = 0; d < Fx::R; ++d) {
      idx[d] = rng.integer<std::uint32_t>(0, e[d] - 1);
      g[static_cast<int>(d)] = static_cast<float>(idx[d]);
    }
    // a grid position that is exactly an integer: at_coord(from_grid(g)) may round, so go through
    // the storage's reconstruct directly
    const auto acc = ls::reconstruct(field.storage(), g, ls::Linear{});
    const auto want = ls::sample_traits<Sample>::load(field.at(idx));
    for (std::size_t k = 0; k < Fx::N; ++k) {
      ASSERT_EQ(acc[k], want[k]) << "channel " << k;
    }
  }
}
