// SPDX-License-Identifier: MIT
// Environment-map resampling, mip chains and glossy prefiltering (render/env_resample.hpp,
// render/prefilter.hpp), on synthetic maps filled from closed-form functions, against references
// written here: texel solid angles by an independent midpoint rule of each map's jacobian, means
// of the closed forms, and a brute-force double-precision quadrature of the GGX convolution.
//  - conversions between the parameterizations preserve the solid-angle weighted mean radiance;
//  - a constant map stays constant through resampling, every mip level and every roughness;
//  - shrinking a 1-texel checker gives its mean (point sampling does not);
//  - a smooth function resampled matches the function at the texel centres;
//  - mip chains: layouts, solid angles, means, trilinear lookups, lod selection, seams;
//  - prefiltering preserves the mean, widens a spot with roughness as the GGX lobe does, equals
//    the reference convolution, gives the map back at roughness 0, is continuous across the
//    lat-long seam and the cube's edges, is deterministic, and checks its input.
// Each bound is a measured maximum with a margin; the measured values are in the comments.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <lightslab/backend/cpu.hpp>
#include <lightslab/core/error.hpp>
#include <lightslab/core/half.hpp>
#include <lightslab/core/parallel.hpp>
#include <lightslab/field/light_field.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/parabolic.hpp>
#include <lightslab/param/sphere_map.hpp>
#include <lightslab/render/env_resample.hpp>
#include <lightslab/render/prefilter.hpp>
#include <lightslab/sample/rgb.hpp>

namespace ls = lightslab;

namespace {

constexpr double pi = std::numbers::pi;

template <class P>
using Env = ls::LightField<ls::Rgb<ls::Half>, P, ls::Cpu<>>;

glm::dvec3 norm(const glm::dvec3& v) { return v / std::sqrt(glm::dot(v, v)); }

/// A test map: smooth background, a gradient and two lobes of different widths; mean
/// 0.25 + 0.5 + 3 / 34 + 2 / 10 per channel (scaled per channel).
const glm::dvec3 lobe_a = norm({0.3, 0.8, -0.5}), lobe_b = norm({-0.6, -0.2, 0.7});
glm::vec3 lobes(const glm::vec3& d) {
  const glm::dvec3 n = glm::dvec3(d);
  const double v = 0.25 + 0.5 * (1.0 + n.x) + 3.0 * std::pow(std::max(0.0, glm::dot(n, lobe_a)), 16.0) +
                   2.0 * std::pow(std::max(0.0, glm::dot(n, lobe_b)), 4.0);
  return glm::vec3(glm::dvec3(v, 0.5 * v, 2.0 * v));
}
constexpr double lobes_mean = 0.25 + 0.5 + 3.0 / 34.0 + 2.0 / 10.0;

/// A low-order polynomial in the direction.
glm::vec3 poly(const glm::vec3& d) {
  const float v = 1.0f + 0.3f * d.x - 0.2f * d.y + 0.4f * d.z + 0.25f * d.x * d.y + 0.3f * d.z * d.z;
  return {v, 2.0f - v, 0.5f * v};
}

/// Texel solid angles by a q x q midpoint rule of the jacobian, in double (independent of the
/// library's tables).
template <class P>
std::vector<double> solid_angles(const P& p, int q = 8) {
  const auto e = p.extents();
  std::vector<double> om(std::size_t{e[0]} * e[1]);
  for (std::uint32_t y = 0; y < e[1]; ++y)
    for (std::uint32_t x = 0; x < e[0]; ++x) {
      double s = 0.0;
      for (int j = 0; j < q; ++j)
        for (int i = 0; i < q; ++i)
          s += p.jacobian(glm::vec2(static_cast<float>((x + (i + 0.5) / q) / e[0]),
                                    static_cast<float>((y + (j + 0.5) / q) / e[1])));
      om[std::size_t{y} * e[0] + x] = s / (double(q) * q * e[0] * e[1]);
    }
  return om;
}

/// The solid-angle weighted mean of a map over the texels `keep` accepts, and their total solid
/// angle.
template <class F>
glm::dvec3 map_mean(const F& f, double* total = nullptr,
                    const std::function<bool(std::uint32_t, std::uint32_t)>& keep = {}) {
  const auto om = solid_angles(f.param());
  const auto e = f.extents();
  glm::dvec3 acc(0.0);
  double w = 0.0;
  for (std::uint32_t y = 0; y < e[1]; ++y)
    for (std::uint32_t x = 0; x < e[0]; ++x) {
      if (keep && !keep(x, y)) continue;
      const double o = om[std::size_t{y} * e[0] + x];
      const auto s = f.at({x, y});
      acc += o * glm::dvec3(float(s.r), float(s.g), float(s.b));
      w += o;
    }
  if (total) *total = w;
  return acc / w;
}

double rel(const glm::dvec3& a, const glm::dvec3& b) {
  return std::max({std::fabs(a.x - b.x) / std::fabs(b.x), std::fabs(a.y - b.y) / std::fabs(b.y),
                   std::fabs(a.z - b.z) / std::fabs(b.z)});
}

glm::vec3 value(const ls::Rgb<ls::Half>& s) { return {float(s.r), float(s.g), float(s.b)}; }

/// The full-sphere maps, each at a moderate resolution.
ls::LatLong lat_long() { return ls::LatLong(96, 48); }
ls::CubeMap cube() { return ls::CubeMap(6 * 16, 16); }
ls::Octahedral octahedral() { return ls::Octahedral(48, 48); }
ls::SphereMap sphere_map() { return ls::SphereMap(56, 56); }
ls::DualParaboloid dual() { return ls::DualParaboloid(80, 40); }

/// Calls fn(param, name) for each full-sphere parameterization.
template <class Fn>
void for_each_sphere_map(Fn&& fn) {
  fn(lat_long(), "LatLong");
  fn(cube(), "CubeMap");
  fn(octahedral(), "Octahedral");
  fn(sphere_map(), "SphereMap");
  fn(dual(), "DualParaboloid");
}

template <class P>
Env<P> filled(const P& p, glm::vec3 (*fn)(const glm::vec3&)) {
  Env<P> e(p);
  e.fill(fn);
  return e;
}

}  // namespace

// ============================================================================= resampling

TEST(EnvResample, PreservesTheMeanBetweenEveryPair) {
  double worst = 0.0;
  for_each_sphere_map([&](const auto& sp, const char* sname) {
    const auto src = filled(sp, lobes);
    double total = 0.0;
    const glm::dvec3 src_mean = map_mean(src, &total);
    EXPECT_NEAR(total, 4.0 * pi, 4e-3 * pi) << sname;
    // the map itself against the closed form (its texels are point samples)
    EXPECT_LT(rel(src_mean, glm::dvec3(lobes_mean, 0.5 * lobes_mean, 2.0 * lobes_mean)), 5e-3) << sname;
    const auto mips = ls::build_mips(src);
    for_each_sphere_map([&](const auto& dp, const char* dname) {
      const auto dst = ls::resample(mips, dp);
      const double r = rel(map_mean(dst), src_mean);
      worst = std::max(worst, r);
      EXPECT_LT(r, 5e-3) << sname << " -> " << dname;
    });
  });
  std::printf("  mean preserved between every pair of full-sphere maps to %.3g%%\n", 100.0 * worst);
}

TEST(EnvResample, ParabolicHemispherePreservesTheMean) {
  // Parabolic covers z >= 0: in a lat-long map of width divisible by 4 that is u <= 0.25 or
  // u >= 0.75 exactly; in a dual paraboloid the front half.
  const ls::LatLong ll = lat_long();
  auto front_ll = [&](std::uint32_t x, std::uint32_t) { return x < ll.width() / 4 || x >= 3 * ll.width() / 4; };
  const ls::DualParaboloid dp = dual();
  auto front_dp = [&](std::uint32_t x, std::uint32_t) { return x < dp.width() / 2; };
  const ls::Parabolic pp(48, 48);

  const auto src_ll = filled(ll, lobes);
  const glm::dvec3 ll_mean = map_mean(src_ll, nullptr, front_ll);
  double total = 0.0;
  const auto to_par = ls::resample(src_ll, pp);
  const double r1 = rel(map_mean(to_par, &total), ll_mean);
  EXPECT_NEAR(total, 2.0 * pi, 4e-3 * pi);
  EXPECT_LT(r1, 5e-3);

  const auto src_par = filled(pp, lobes);
  const glm::dvec3 par_mean = map_mean(src_par);
  const double r2 = rel(map_mean(ls::resample(src_par, ll), nullptr, front_ll), par_mean);
  const double r3 = rel(map_mean(ls::resample(src_par, dp), nullptr, front_dp), par_mean);
  EXPECT_LT(r2, 5e-3);
  EXPECT_LT(r3, 5e-3);
  std::printf("  hemisphere means: LatLong -> Parabolic %.3g%%, Parabolic -> LatLong %.3g%%, -> DualParaboloid %.3g%%\n",
              100 * r1, 100 * r2, 100 * r3);
}

TEST(EnvResample, ConstantStaysConstant) {
  const glm::vec3 c(0.7f, 1.3f, 2.5f);
  const glm::vec3 ch(float(ls::Half(c.x)), float(ls::Half(c.y)), float(ls::Half(c.z)));
  auto constant = [&](const auto& p) {
    Env<std::decay_t<decltype(p)>> e(p);
    e.fill([&](const glm::vec3&) { return c; });
    return e;
  };
  auto expect_constant = [&](const auto& f, const std::string& what) {
    const auto e = f.extents();
    int bad = 0;
    for (std::uint32_t y = 0; y < e[1]; ++y)
      for (std::uint32_t x = 0; x < e[0]; ++x)
        if (value(f.at({x, y})) != ch) ++bad;
    EXPECT_EQ(bad, 0) << what;
  };
  auto all = [&](const auto& p, const char* name) {
    const auto src = constant(p);
    const auto mips = ls::build_mips(src);
    for (std::size_t l = 0; l < mips.levels(); ++l) expect_constant(mips.level(l), std::string(name) + " level " + std::to_string(l));
    for_each_sphere_map([&](const auto& dp, const char* dname) {
      expect_constant(ls::resample(mips, dp), std::string(name) + " -> " + dname);
    });
    expect_constant(ls::resample(mips, ls::Parabolic(24, 24)), std::string(name) + " -> Parabolic");
  };
  for_each_sphere_map(all);
  all(ls::Parabolic(32, 32), "Parabolic");

  // prefiltering, small maps
  const auto mips = ls::build_mips(constant(ls::LatLong(32, 16)));
  ls::PrefilterOptions opt;
  opt.samples = 16;
  const auto glossy = ls::prefilter_glossy(mips, ls::CubeMap(6 * 6, 6), ls::default_glossy_roughness(), opt);
  for (std::size_t i = 0; i < glossy.size(); ++i)
    expect_constant(glossy.map(i), "GGX roughness " + std::to_string(glossy.roughness()[i]));
  expect_constant(ls::prefilter_ggx(mips, ls::SphereMap(12, 12), 0.6f, opt), "GGX to SphereMap");
  expect_constant(ls::prefilter_ggx(mips, ls::Parabolic(12, 12), 0.3f, opt), "GGX to Parabolic");
  expect_constant(ls::prefilter_phong(mips, ls::Octahedral(12, 12), 8.0f, opt), "Phong 8");
  expect_constant(ls::prefilter_phong(mips, ls::Octahedral(12, 12), 0.0f, opt), "Phong 0");
}

TEST(EnvResample, ShrinkingACheckerGivesItsMean) {
  // 1-texel checker cells of 0 and 2 in a 256 x 128 lat-long, into 8 x 8 cube faces (a cube
  // texel covers about 10 x 10 lat-long texels at the equator).
  Env<ls::LatLong> src(ls::LatLong(256, 128));
  src.fill_index([](const ls::Extents<2>& i) {
    const float v = (i[0] + i[1]) % 2 ? 2.0f : 0.0f;
    return ls::Rgb<ls::Half>{ls::Half(v), ls::Half(v), ls::Half(v)};
  });
  const double mean = map_mean(src).x;
  const ls::CubeMap cm(6 * 8, 8);
  auto deviation = [&](const ls::ResampleOptions& opt) {
    const auto dst = ls::resample(src, cm, opt);
    double dev = 0.0;
    for (std::uint32_t y = 0; y < 8; ++y)
      for (std::uint32_t x = 0; x < 48; ++x) dev = std::max(dev, std::fabs(value(dst.at({x, y})).x - mean));
    return dev;
  };
  const double filtered = deviation({});
  ls::ResampleOptions point;
  point.samples = 1;
  point.mips = false;
  const double pointwise = deviation(point);
  ls::ResampleOptions super;
  super.mips = false;  // 4 x 4 sub-samples, but no mip levels: still aliases
  const double supersampled = deviation(super);
  EXPECT_LT(filtered, 0.02);
  EXPECT_GT(pointwise, 0.5);
  EXPECT_GT(supersampled, 0.1);
  std::printf("  checker mean %.4f: max deviation filtered %.4f, 4x4 without mips %.4f, point sampled %.4f\n", mean,
              filtered, supersampled, pointwise);
}

TEST(EnvResample, SmoothFunctionMatchesAtTexelCentres) {
  // From a 128 x 64 lat-long map of poly into each map, and from each map into a lat-long map.
  const auto src = filled(ls::LatLong(128, 64), poly);
  const auto mips = ls::build_mips(src);
  auto max_error = [](const auto& f) {
    const auto e = f.extents();
    double err = 0.0;
    for (std::uint32_t y = 0; y < e[1]; ++y)
      for (std::uint32_t x = 0; x < e[0]; ++x) {
        const glm::vec2 c = f.param().from_grid({float(x), float(y)});
        if (!(f.param().jacobian(c) > 0.0f)) continue;  // off a disk
        const glm::vec3 want = poly(f.sample_query({x, y}));
        err = std::max(err, double(glm::length(value(f.at({x, y})) - want)) / glm::length(want));
      }
    return err;
  };
  double worst_to = 0.0, worst_from = 0.0;
  for_each_sphere_map([&](const auto& p, const char* name) {
    const double to = max_error(ls::resample(mips, p));
    const double from = max_error(ls::resample(filled(p, poly), ls::LatLong(64, 32)));
    EXPECT_LT(to, 5e-3) << "LatLong -> " << name;
    EXPECT_LT(from, 5e-3) << name << " -> LatLong";
    worst_to = std::max(worst_to, to);
    worst_from = std::max(worst_from, from);
  });
  std::printf("  smooth function at texel centres: LatLong -> each %.3g, each -> LatLong %.3g (relative)\n", worst_to,
              worst_from);
}

TEST(EnvResample, ChecksItsOptions) {
  const auto src = filled(ls::LatLong(16, 8), poly);
  ls::ResampleOptions opt;
  opt.samples = 0;
  EXPECT_THROW(ls::resample(src, ls::CubeMap(6 * 4, 4), opt), ls::Error);
  opt.samples = 2;
  opt.lod_bias = std::nanf("");
  EXPECT_THROW(ls::resample(src, ls::CubeMap(6 * 4, 4), opt), ls::Error);
  ls::MipOptions mo;
  mo.quadrature = 0;
  EXPECT_THROW(ls::build_mips(src, mo), ls::Error);
}

// ============================================================================= mip chains

TEST(EnvMips, LevelsKeepEachLayout) {
  auto sizes = [](const auto& mips) {
    std::string s;
    for (std::size_t l = 0; l < mips.levels(); ++l)
      s += (l ? " " : "") + std::to_string(mips.param(l).width()) + "x" + std::to_string(mips.param(l).height());
    return s;
  };
  EXPECT_EQ(sizes(ls::build_mips(Env<ls::LatLong>(ls::LatLong(20, 10)))), "20x10 10x5 5x2 2x1 1x1");
  EXPECT_EQ(sizes(ls::build_mips(Env<ls::CubeMap>(ls::CubeMap(6 * 5, 5)))), "30x5 12x2 6x1");
  EXPECT_EQ(sizes(ls::build_mips(Env<ls::DualParaboloid>(ls::DualParaboloid(14, 7)))), "14x7 6x3 2x1");
  EXPECT_EQ(sizes(ls::build_mips(Env<ls::Octahedral>(ls::Octahedral(9, 9)))), "9x9 4x4 2x2 1x1");
  ls::MipOptions mo;
  mo.max_levels = 2;
  EXPECT_EQ(sizes(ls::build_mips(Env<ls::SphereMap>(ls::SphereMap(8, 8)), mo)), "8x8 4x4");
}

TEST(EnvMips, EveryLevelHasTheSolidAngleAndTheMean) {
  double worst_mean = 0.0, worst_total = 0.0;
  auto check = [&](const auto& p, const char* name, double sphere) {
    const auto mips = ls::build_mips(filled(p, lobes));
    double total0 = 0.0;
    const glm::dvec3 mean0 = map_mean(mips.level(0), &total0);
    for (std::size_t l = 0; l < mips.levels(); ++l) {
      const auto& f = mips.level(l);
      const auto om = solid_angles(f.param());
      double tab = 0.0, ref = 0.0;
      for (std::uint32_t y = 0; y < f.extents()[1]; ++y)
        for (std::uint32_t x = 0; x < f.extents()[0]; ++x) {
          tab += mips.texel_solid_angle(l, x, y);
          ref += om[std::size_t{y} * f.extents()[0] + x];
        }
      // the tables sum to the sphere (hemisphere): the coarse levels are sums of the level-0 table
      EXPECT_NEAR(tab, sphere, 3e-3 * sphere) << name << " level " << l;
      worst_total = std::max(worst_total, std::fabs(tab - sphere) / sphere);
      if (f.extents()[1] < 4) continue;  // at a few texels the test's midpoint rule is the coarse one
      const double r = rel(map_mean(f), mean0);
      worst_mean = std::max(worst_mean, r);
      EXPECT_LT(r, 5e-3) << name << " level " << l << " (" << ref << " sr)";
    }
  };
  check(ls::LatLong(128, 64), "LatLong", 4 * pi);
  check(ls::CubeMap(6 * 24, 24), "CubeMap", 4 * pi);
  check(ls::Octahedral(63, 63), "Octahedral", 4 * pi);
  check(ls::SphereMap(64, 64), "SphereMap", 4 * pi);
  check(ls::DualParaboloid(96, 48), "DualParaboloid", 4 * pi);
  check(ls::Parabolic(64, 64), "Parabolic", 2 * pi);
  std::printf("  mip levels: solid angle within %.3g%%, mean within %.3g%% of level 0\n", 100 * worst_total,
              100 * worst_mean);
}

TEST(EnvMips, TrilinearLookups) {
  const auto src = filled(ls::LatLong(64, 32), lobes);
  const auto mips = ls::build_mips(src);
  ASSERT_EQ(mips.levels(), 7u);
  const glm::vec3 d = glm::normalize(glm::vec3(0.3f, 0.4f, -0.8f));
  // lod 0 is the map's own bilinear lookup; integer lods each level's; halfway their mean
  EXPECT_EQ(mips.lookup(d, 0.0f).value, src.lookup(d).value);
  EXPECT_EQ(mips.lookup(d, -3.0f).value, src.lookup(d).value);
  for (std::size_t l = 0; l + 1 < mips.levels(); ++l) {
    const glm::vec3 a = mips.level(l).lookup(d).value, b = mips.level(l + 1).lookup(d).value;
    EXPECT_EQ(mips.lookup(d, float(l)).value, a);
    EXPECT_LT(glm::length(mips.lookup(d, float(l) + 0.5f).value - 0.5f * (a + b)), 1e-5f);
  }
  EXPECT_EQ(mips.lookup(d, 100.0f).value, mips.level(6).lookup(d).value);
  EXPECT_EQ(mips.lookup(glm::vec3(0.0f), 1.0f).status, ls::QueryStatus::invalid);
  EXPECT_EQ(mips.lookup(glm::vec3(0.0f), 1.0f).value, glm::vec3(0.0f));

  // lod: the level whose texel at d covers the solid angle (equator: texels of 2 pi^2 / N sr)
  const glm::vec3 eq(1.0f, 0.0f, 0.0f);
  const float texel0 = mips.texel_solid_angle(0, 48, 15);
  EXPECT_EQ(mips.lod(eq, texel0 * 0.5f), 0.0f);
  for (int l = 0; l < 5; ++l) EXPECT_NEAR(mips.lod(eq, texel0 * float(1 << (2 * l))), float(l), 0.05f) << l;
  EXPECT_NEAR(mips.lod(eq, texel0 * 8.0f), 1.5f, 0.05f);
  EXPECT_EQ(mips.lod(eq, 100.0f), 6.0f);
  // at the pole the texels are small: the same footprint takes a coarser level
  EXPECT_GT(mips.lod(glm::vec3(0.02f, 1.0f, 0.0f), texel0 * 4.0f), 2.0f);
}

TEST(EnvMips, LookupsAreContinuousAcrossSeams) {
  // Across the lat-long seam (u = 0 ~ 1, the half-plane towards +Z), the poles and the cube's
  // edges, at fractional lods: directions a hair apart give values a hair apart.
  const auto ll = ls::build_mips(filled(ls::LatLong(64, 32), lobes));
  const auto cm = ls::build_mips(filled(ls::CubeMap(6 * 16, 16), lobes));
  const auto oc = ls::build_mips(filled(ls::Octahedral(32, 32), lobes));
  double worst = 0.0;
  const float e = 1e-4f;
  const std::vector<std::pair<glm::vec3, glm::vec3>> pairs = {
      {{-e, 0.2f, 1.0f}, {e, 0.2f, 1.0f}},                  // lat-long seam
      {{-e, 1.0f, 0.1f}, {e, 1.0f, -0.1f}},                 // near the north pole
      {{1.0f, 1.0f - e, 0.3f}, {1.0f - e, 1.0f, 0.3f}},     // cube edge +X | +Y
      {{1.0f, 0.4f, 1.0f - e}, {1.0f - e, 0.4f, 1.0f}},     // cube edge +X | +Z
      {{1.0f, 1.0f, 1.0f - e}, {1.0f - e, 1.0f, 1.0f}},     // cube corner
      {{0.1f, e, -1.0f}, {0.1f, -e, -1.0f}},                // octahedral fold
  };
  for (const auto& [a, b] : pairs)
    for (float lod : {0.0f, 0.5f, 1.7f, 3.2f}) {
      for (const auto* m : {&ll.level(0)}) (void)m;
      const double d1 = glm::length(ll.lookup(a, lod).value - ll.lookup(b, lod).value);
      const double d2 = glm::length(cm.lookup(a, lod).value - cm.lookup(b, lod).value);
      const double d3 = glm::length(oc.lookup(a, lod).value - oc.lookup(b, lod).value);
      EXPECT_LT(d1, 2e-2) << "LatLong lod " << lod;
      EXPECT_LT(d2, 2e-2) << "CubeMap lod " << lod;
      EXPECT_LT(d3, 2e-2) << "Octahedral lod " << lod;
      worst = std::max({worst, d1, d2, d3});
    }
  std::printf("  mip lookups across seams: largest jump %.3g\n", worst);
}

// ============================================================================= prefiltering

namespace {

/// The reference: the GGX split-sum convolution at r, by a double-precision quadrature over the
/// sphere (a 1024 x 512 lat-long grid of directions).
glm::dvec3 ggx_reference(const glm::dvec3& r, double roughness, glm::vec3 (*fn)(const glm::vec3&)) {
  const double a2 = std::pow(roughness, 4.0);
  const int nu = 1024, nv = 512;
  glm::dvec3 acc(0.0);
  double w = 0.0;
  for (int j = 0; j < nv; ++j) {
    const double th = (j + 0.5) * pi / nv, st = std::sin(th), ct = std::cos(th);
    for (int i = 0; i < nu; ++i) {
      const double ph = (i + 0.5) * 2.0 * pi / nu;
      const glm::dvec3 l(st * std::cos(ph), ct, st * std::sin(ph));
      const double rl = glm::dot(r, l);
      if (rl <= 0.0) continue;
      const glm::dvec3 h = norm(r + l);
      const double nh = glm::dot(r, h);
      const double den = nh * nh * (a2 - 1.0) + 1.0;
      const double k = a2 / (pi * den * den) * rl * st;
      acc += k * glm::dvec3(fn(glm::vec3(l)));
      w += k;
    }
  }
  return acc / w;
}

/// RMS angle (radians) of a map's radiance about direction s, solid-angle weighted.
template <class F>
double lobe_width(const F& f, const glm::dvec3& s) {
  const auto om = solid_angles(f.param(), 4);
  const auto e = f.extents();
  double m2 = 0.0, w = 0.0;
  for (std::uint32_t y = 0; y < e[1]; ++y)
    for (std::uint32_t x = 0; x < e[0]; ++x) {
      const glm::dvec3 d(f.sample_query({x, y}));
      const double a = std::atan2(glm::length(glm::cross(d, s)), glm::dot(d, s));
      const double v = value(f.at({x, y})).x * om[std::size_t{y} * e[0] + x];
      m2 += v * a * a;
      w += v;
    }
  return std::sqrt(m2 / w);
}

/// The RMS angle of the GGX kernel D(h) (r . l)+ itself, by quadrature about +Y.
double ggx_kernel_width(double roughness) {
  const double a2 = std::pow(roughness, 4.0);
  const int n = 20000;
  double m2 = 0.0, w = 0.0;
  for (int j = 0; j < n; ++j) {
    const double th = (j + 0.5) * 0.5 * pi / n;  // l's angle from r
    const double nh = std::cos(0.5 * th);
    const double den = nh * nh * (a2 - 1.0) + 1.0;
    const double k = a2 / (pi * den * den) * std::cos(th) * std::sin(th);
    m2 += k * th * th;
    w += k;
  }
  return std::sqrt(m2 / w);
}

const glm::dvec3 spot_dir = norm({0.4, 0.3, -0.8});
glm::vec3 spot(const glm::vec3& d) {
  const double c = glm::dot(glm::dvec3(d), spot_dir);
  const float v = c > std::cos(0.06) ? 100.0f : 0.0f;
  return {v, v, v};
}

}  // namespace

TEST(Prefilter, PreservesTheMean) {
  const auto src = filled(ls::LatLong(64, 32), lobes);
  const auto mips = ls::build_mips(src);
  const glm::dvec3 mean = map_mean(src);
  double worst = 0.0;
  for (float r : {0.1f, 0.25f, 0.5f, 0.75f, 1.0f}) {
    const double e1 = rel(map_mean(ls::prefilter_ggx(mips, ls::LatLong(48, 24), r)), mean);
    const double e2 = rel(map_mean(ls::prefilter_ggx(mips, ls::CubeMap(6 * 10, 10), r)), mean);
    EXPECT_LT(e1, 1e-2) << "LatLong, roughness " << r;
    EXPECT_LT(e2, 1e-2) << "CubeMap, roughness " << r;
    worst = std::max({worst, e1, e2});
  }
  for (float e : {0.0f, 4.0f, 64.0f}) {
    const double e3 = rel(map_mean(ls::prefilter_phong(mips, ls::Octahedral(24, 24), e)), mean);
    EXPECT_LT(e3, 1e-2) << "Phong " << e;
    worst = std::max(worst, e3);
  }
  std::printf("  prefiltered means within %.3g%%\n", 100 * worst);
}

TEST(Prefilter, MatchesTheReferenceConvolution) {
  const auto mips = ls::build_mips(filled(ls::LatLong(64, 32), lobes));
  const ls::LatLong out(32, 16);
  double worst = 0.0;
  for (float r : {0.25f, 0.5f, 1.0f}) {
    const auto f = ls::prefilter_ggx(mips, out, r);
    for (const glm::uvec2 t : {glm::uvec2(3, 4), glm::uvec2(10, 7), glm::uvec2(20, 11), glm::uvec2(27, 2), glm::uvec2(16, 14)}) {
      const glm::dvec3 want = ggx_reference(glm::dvec3(f.sample_query({t.x, t.y})), r, lobes);
      const double e = rel(glm::dvec3(value(f.at({t.x, t.y}))), want);
      EXPECT_LT(e, 2e-2) << "roughness " << r << " texel " << t.x << ", " << t.y;
      worst = std::max(worst, e);
    }
  }
  std::printf("  GGX against the reference convolution: within %.3g%%\n", 100 * worst);
}

TEST(Prefilter, ASpotSpreadsWithRoughness) {
  const auto mips = ls::build_mips(filled(ls::LatLong(256, 128), spot));
  const ls::CubeMap out(6 * 16, 16);
  double prev = 0.0;
  for (float r : {0.25f, 0.5f, 0.75f, 1.0f}) {
    const double w = lobe_width(ls::prefilter_ggx(mips, out, r), spot_dir);
    const double k = ggx_kernel_width(r);
    EXPECT_GT(w, prev * 1.15) << "roughness " << r;
    EXPECT_NEAR(w, k, 0.15 * k) << "roughness " << r;
    std::printf("  roughness %.2f: spot width %.4f rad (the GGX kernel's own %.4f)\n", r, w, k);
    prev = w;
  }
}

TEST(Prefilter, RoughnessZeroIsTheMap) {
  const auto src = filled(ls::LatLong(64, 32), poly);
  const auto mips = ls::build_mips(src);
  const ls::CubeMap out(6 * 12, 12);
  const auto r0 = ls::prefilter_ggx(mips, out, 0.0f);
  const auto rs = ls::resample(mips, out);
  const auto glossy = ls::prefilter_glossy(mips, out);
  double err = 0.0, near0 = 0.0;
  const auto small = ls::prefilter_ggx(mips, out, 0.05f);
  for (std::uint32_t y = 0; y < 12; ++y)
    for (std::uint32_t x = 0; x < 72; ++x) {
      EXPECT_EQ(r0.at({x, y}), rs.at({x, y}));
      EXPECT_EQ(glossy.map(0).at({x, y}), rs.at({x, y}));
      const glm::vec3 d = out.decode(out.from_grid({float(x), float(y)}));
      err = std::max(err, double(glm::length(glossy.lookup(d, 0.0f).value - poly(d)) / glm::length(poly(d))));
      near0 = std::max(near0, double(glm::length(value(small.at({x, y})) - value(rs.at({x, y}))) / glm::length(poly(d))));
    }
  EXPECT_LT(err, 5e-3);
  EXPECT_LT(near0, 5e-3);
  std::printf("  roughness 0 against the function: %.3g; roughness 0.05 against roughness 0: %.3g\n", err, near0);
}

TEST(Prefilter, ContinuousAcrossSeams) {
  // Spots on the lat-long seam (+Z), on a cube edge (+X | +Y) and on a cube corner: neighbours
  // across a seam differ no more than neighbours inside a face.
  glm::vec3 (*fn)(const glm::vec3&) = [](const glm::vec3& d) {
    const glm::dvec3 n(d);
    double v = 0.1;
    for (const glm::dvec3 s : {glm::dvec3(0, 0.2, 1), glm::dvec3(1, 1, 0.3), glm::dvec3(1, 1, 1)})
      v += 10.0 * std::pow(std::max(0.0, glm::dot(n, norm(s))), 200.0);
    return glm::vec3(float(v));
  };
  const auto mips = ls::build_mips(filled(ls::LatLong(128, 64), fn));
  for (float r : {0.25f, 0.5f}) {
    const ls::LatLong ll(64, 32);
    const auto a = ls::prefilter_ggx(mips, ll, r);
    double inside = 0.0, across = 0.0;
    for (std::uint32_t y = 0; y < 32; ++y) {
      for (std::uint32_t x = 0; x + 1 < 64; ++x)
        inside = std::max(inside, double(std::fabs(value(a.at({x + 1, y})).x - value(a.at({x, y})).x)));
      across = std::max(across, double(std::fabs(value(a.at({0, y})).x - value(a.at({63, y})).x)));
    }
    EXPECT_LT(across, 1.2 * inside) << "lat-long seam, roughness " << r;
    EXPECT_GT(across, 0.05 * inside) << "the spot must reach the seam";

    const ls::CubeMap cm(6 * 16, 16);
    const auto c = ls::prefilter_ggx(mips, cm, r);
    double cin = 0.0, cacross = 0.0;
    for (int f = 0; f < 6; ++f)
      for (int j = 0; j < 16; ++j)
        for (int i = 0; i < 16; ++i) {
          const float v = value(c.at({std::uint32_t(f * 16 + i), std::uint32_t(j)})).x;
          for (const glm::ivec2 step : {glm::ivec2(1, 0), glm::ivec2(0, 1), glm::ivec2(-1, 0), glm::ivec2(0, -1)}) {
            const glm::ivec2 nb = cm.remap_face_texel(f, {i + step.x, j + step.y});
            const float w = value(c.at({std::uint32_t(nb.x), std::uint32_t(nb.y)})).x;
            const bool off = i + step.x < 0 || i + step.x >= 16 || j + step.y < 0 || j + step.y >= 16;
            (off ? cacross : cin) = std::max(off ? cacross : cin, double(std::fabs(v - w)));
          }
        }
    EXPECT_LT(cacross, 1.2 * cin) << "cube edges, roughness " << r;
    std::printf("  roughness %.2f: largest step across the lat-long seam %.4f (inside %.4f), across cube edges %.4f (inside %.4f)\n",
                r, across, inside, cacross, cin);
  }
}

TEST(Prefilter, IsDeterministic) {
  const auto mips = ls::build_mips(filled(ls::LatLong(32, 16), lobes));
  const ls::Octahedral out(16, 16);
  const auto a = ls::prefilter_ggx(mips, out, 0.4f);
  const auto b = ls::prefilter_ggx(mips, out, 0.4f, {}, ls::Serial{});
  const auto c = ls::prefilter_ggx(mips, out, 0.4f, {}, ls::Parallel{.threads = 2, .grain = 1});
  ls::PrefilterOptions other;
  other.seed = 12345;
  const auto d = ls::prefilter_ggx(mips, out, 0.4f, other);
  int diff_b = 0, diff_c = 0, diff_d = 0;
  for (std::uint32_t y = 0; y < 16; ++y)
    for (std::uint32_t x = 0; x < 16; ++x) {
      diff_b += !(a.at({x, y}) == b.at({x, y}));
      diff_c += !(a.at({x, y}) == c.at({x, y}));
      diff_d += !(a.at({x, y}) == d.at({x, y}));
    }
  EXPECT_EQ(diff_b, 0);
  EXPECT_EQ(diff_c, 0);
  EXPECT_GT(diff_d, 0);  // another seed, other samples
}

TEST(Prefilter, GlossyLookupsInterpolateRoughness) {
  const auto mips = ls::build_mips(filled(ls::LatLong(32, 16), lobes));
  ls::PrefilterOptions opt;
  opt.samples = 16;
  const auto g = ls::prefilter_glossy(mips, ls::Octahedral(16, 16), {0.0f, 0.25f, 0.5f, 1.0f}, opt);
  ASSERT_EQ(g.size(), 4u);
  const glm::vec3 d = glm::normalize(glm::vec3(-0.2f, 0.5f, 0.7f));
  const glm::vec3 a = g.map(1).lookup(d).value, b = g.map(2).lookup(d).value;
  EXPECT_EQ(g.lookup(d, 0.25f).value, a);
  EXPECT_LT(glm::length(g.lookup(d, 0.3f).value - (0.8f * a + 0.2f * b)), 1e-5f);
  EXPECT_EQ(g.lookup(d, 2.0f).value, g.map(3).lookup(d).value);
  EXPECT_EQ(g.lookup(d, -1.0f).value, g.map(0).lookup(d).value);
  EXPECT_EQ(g.lookup(d, std::nanf("")).value, g.map(0).lookup(d).value);
  EXPECT_EQ(g.lookup(glm::vec3(NAN), 0.5f).status, ls::QueryStatus::invalid);
}

TEST(Prefilter, ChecksItsInput) {
  const auto src = filled(ls::LatLong(16, 8), poly);
  const auto mips = ls::build_mips(src);
  const ls::CubeMap out(6 * 2, 2);
  for (float r : {-0.1f, 1.5f, std::nanf("")}) EXPECT_THROW(ls::prefilter_ggx(mips, out, r), ls::Error) << r;
  EXPECT_THROW(ls::prefilter_phong(mips, out, -1.0f), ls::Error);
  EXPECT_THROW(ls::prefilter_phong(mips, out, std::nanf("")), ls::Error);
  ls::PrefilterOptions opt;
  opt.samples = 0;
  EXPECT_THROW(ls::prefilter_ggx(mips, out, 0.5f, opt), ls::Error);
  EXPECT_THROW(ls::prefilter_glossy(mips, out, {}), ls::Error);
  EXPECT_THROW(ls::prefilter_glossy(mips, out, {0.0f, 0.5f, 0.5f}), ls::Error);
  EXPECT_THROW(ls::prefilter_glossy(mips, out, {0.5f, 0.2f}), ls::Error);
  EXPECT_THROW(ls::prefilter_glossy(mips, out, {0.0f, 1.2f}), ls::Error);
  using Cube = ls::LightField<ls::Rgb<ls::Half>, ls::CubeMap, ls::Cpu<>>;
  std::vector<Cube> maps;
  maps.emplace_back(ls::CubeMap(6 * 2, 2));
  maps.emplace_back(ls::CubeMap(6 * 3, 3));
  using Glossy = ls::GlossyEnvironment<ls::Rgb<ls::Half>, ls::CubeMap>;
  EXPECT_THROW(Glossy({0.0f, 1.0f}, maps), ls::Error);  // different resolutions
  EXPECT_THROW(Glossy({0.0f}, maps), ls::Error);        // two maps, one roughness
  try {
    (void)ls::prefilter_ggx(mips, out, 1.5f);
  } catch (const ls::Error& e) {
    EXPECT_NE(std::string(e.what()).find("roughness must be in [0, 1]"), std::string::npos) << e.what();
  }
}
