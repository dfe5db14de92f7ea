// SPDX-License-Identifier: MIT
// Environment-map resampling, mip chains and glossy prefiltering (render/env_resample.hpp,
// render/prefilter.hpp), on synthetic maps filled from closed-form functions, against references
// written here: texel solid angles by an independent midpoint rule of each map's jacobian, means
// of the closed forms, and brute-force double-precision quadratures of the GGX convolution.
//  - conversions between the parameterizations preserve the solid-angle weighted mean radiance;
//  - a constant map stays constant through resampling, every mip level and every roughness;
//  - shrinking a 1-texel checker gives its mean (point sampling does not);
//  - a smooth function resampled matches the function at the texel centres;
//  - mip chains: layouts, solid angles, means, trilinear lookups, lod selection, seams;
//  - prefiltering preserves the mean, equals the reference convolution, widens a spot with
//    roughness as the GGX lobe does, gives the map back at roughness 0, is continuous across the
//    lat-long seam and the cube's edges, is deterministic, and checks its input.
// Each bound is a measured maximum with a margin; the measured values are in the comments (and
// printed).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <numbers>
#include <string>
#include <type_traits>
#include <utility>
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

/// A test map: a background, a gradient and two lobes of different widths; its mean is
/// lobes_mean (times 1, 0.5, 2 per channel).
const glm::dvec3 lobe_a = norm({0.3, 0.8, -0.5}), lobe_b = norm({-0.6, -0.2, 0.7});
glm::vec3 lobes(const glm::vec3& d) {
  const glm::dvec3 n = glm::dvec3(d);
  const double v = 0.25 + 0.5 * (1.0 + n.x) + 3.0 * std::pow(std::max(0.0, glm::dot(n, lobe_a)), 16.0) +
                   2.0 * std::pow(std::max(0.0, glm::dot(n, lobe_b)), 4.0);
  return glm::vec3(glm::dvec3(v, 0.5 * v, 2.0 * v));
}
constexpr double lobes_mean = 0.25 + 0.5 + 3.0 / 34.0 + 2.0 / 10.0;  // mean of max(0, cos)^n: 1 / (2 (n + 1))

/// A low-order polynomial in the direction.
glm::vec3 poly(const glm::vec3& d) {
  const float v = 1.0f + 0.3f * d.x - 0.2f * d.y + 0.4f * d.z + 0.25f * d.x * d.y + 0.3f * d.z * d.z;
  return {v, 2.0f - v, 0.5f * v};
}

/// A bright disk of radius 0.06 rad.
const glm::dvec3 spot_dir = norm({0.4, 0.3, -0.8});
constexpr double spot_radius = 0.06, spot_radiance = 100.0;
glm::vec3 spot(const glm::vec3& d) {
  const float v = glm::dot(glm::dvec3(d), spot_dir) > std::cos(spot_radius) ? float(spot_radiance) : 0.0f;
  return {v, v, v};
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

glm::vec3 value(const ls::Rgb<ls::Half>& s) { return {float(s.r), float(s.g), float(s.b)}; }
glm::vec3 value(const ls::Rgb<float>& s) { return {s.r, s.g, s.b}; }

/// The solid-angle weighted mean of a map over the texels `keep` accepts (all by default), and
/// their total solid angle.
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
      acc += o * glm::dvec3(value(f.at({x, y})));
      w += o;
    }
  if (total) *total = w;
  return acc / w;
}

/// Largest relative difference of the channels.
double rel(const glm::dvec3& a, const glm::dvec3& b) {
  return std::max({std::fabs(a.x - b.x) / std::fabs(b.x), std::fabs(a.y - b.y) / std::fabs(b.y),
                   std::fabs(a.z - b.z) / std::fabs(b.z)});
}

/// Calls fn(param, name) for each full-sphere parameterization, at resolutions proportional to k
/// (k = 4: LatLong 64 x 32, CubeMap faces of 12, Octahedral 40, SphereMap 48, DualParaboloid
/// 64 x 32).
template <class Fn>
void for_each_sphere_map(Fn&& fn, std::uint32_t k = 4) {
  fn(ls::LatLong(16 * k, 8 * k), "LatLong");
  fn(ls::CubeMap(6 * 3 * k, 3 * k), "CubeMap");
  fn(ls::Octahedral(10 * k, 10 * k), "Octahedral");
  fn(ls::SphereMap(12 * k, 12 * k), "SphereMap");
  fn(ls::DualParaboloid(16 * k, 8 * k), "DualParaboloid");
}

template <class P>
Env<P> filled(const P& p, glm::vec3 (*fn)(const glm::vec3&)) {
  Env<P> e(p);
  e.fill(fn);
  return e;
}

/// The GGX split-sum kernel D(h) (r . l)+, h = normalize(r + l), alpha^2 = a2.
double ggx_kernel(const glm::dvec3& r, const glm::dvec3& l, double a2) {
  const double rl = glm::dot(r, l);
  if (rl <= 0.0) return 0.0;
  const double nh = glm::dot(r, norm(r + l));
  const double den = nh * nh * (a2 - 1.0) + 1.0;
  return a2 / (pi * den * den) * rl;
}

/// The GGX convolution of fn at r, normalized, by a quadrature over the sphere (a 192 x 96
/// lat-long grid of directions, in double).
double ggx_reference(const glm::dvec3& r, double roughness, glm::vec3 (*fn)(const glm::vec3&)) {
  const double a2 = std::pow(roughness, 4.0);
  const int nu = 192, nv = 96;
  double acc = 0.0, w = 0.0;
  for (int j = 0; j < nv; ++j) {
    const double th = (j + 0.5) * pi / nv, st = std::sin(th), ct = std::cos(th);
    for (int i = 0; i < nu; ++i) {
      const double ph = (i + 0.5) * 2.0 * pi / nu;
      const glm::dvec3 l(st * std::cos(ph), ct, st * std::sin(ph));
      const double k = ggx_kernel(r, l, a2) * st;
      if (k == 0.0) continue;
      acc += k * fn(glm::vec3(l)).x;
      w += k;
    }
  }
  return acc / w;
}

/// The angle (radians) about direction s within which half of a map's energy lies (solid-angle
/// weighted): a width that the lobe's long tail does not dominate.
template <class F>
double lobe_width(const F& f, const glm::dvec3& s) {
  const auto om = solid_angles(f.param(), 4);
  const auto e = f.extents();
  std::vector<std::pair<double, double>> a;  // angle, energy
  double total = 0.0;
  for (std::uint32_t y = 0; y < e[1]; ++y)
    for (std::uint32_t x = 0; x < e[0]; ++x) {
      const glm::dvec3 d(f.sample_query({x, y}));
      const double v = value(f.at({x, y})).x * om[std::size_t{y} * e[0] + x];
      a.emplace_back(std::atan2(glm::length(glm::cross(d, s)), glm::dot(d, s)), v);
      total += v;
    }
  std::sort(a.begin(), a.end());
  double acc = 0.0;
  for (const auto& [angle, v] : a)
    if ((acc += v) >= 0.5 * total) return angle;
  return pi;
}

}  // namespace

// ============================================================================= resampling

TEST(EnvResample, PreservesTheMeanBetweenEveryPair) {
  // Measured: every pair of the five full-sphere maps within 0.11%; each map's own mean (its
  // texels are point samples) within 0.02% of the closed form's.
  double worst = 0.0;
  for_each_sphere_map([&](const auto& sp, const char* sname) {
    const auto src = filled(sp, lobes);
    double total = 0.0;
    const glm::dvec3 src_mean = map_mean(src, &total);
    EXPECT_NEAR(total, 4.0 * pi, 4e-3 * pi) << sname;
    EXPECT_LT(rel(src_mean, glm::dvec3(lobes_mean, 0.5 * lobes_mean, 2.0 * lobes_mean)), 5e-3) << sname;
    const auto mips = ls::build_mips(src);
    for_each_sphere_map(
        [&](const auto& dp, const char* dname) {
          const double r = rel(map_mean(ls::resample(mips, dp)), src_mean);
          worst = std::max(worst, r);
          EXPECT_LT(r, 5e-3) << sname << " -> " << dname;
        },
        3);
  });
  std::printf("  means preserved between every pair of full-sphere maps to %.3g%%\n", 100.0 * worst);
}

TEST(EnvResample, ParabolicHemispherePreservesTheMean) {
  // Parabolic covers z >= 0: in a lat-long map of width divisible by 4 that is u <= 0.25 or
  // u >= 0.75 exactly, in a dual paraboloid the front half. Measured: within 0.04%.
  const ls::LatLong ll(64, 32);
  auto front_ll = [&](std::uint32_t x, std::uint32_t) { return x < ll.width() / 4 || x >= 3 * ll.width() / 4; };
  const ls::DualParaboloid dp(64, 32);
  auto front_dp = [&](std::uint32_t x, std::uint32_t) { return x < dp.width() / 2; };
  const ls::Parabolic pp(40, 40);

  const auto src_ll = filled(ll, lobes);
  double total = 0.0;
  const double r1 = rel(map_mean(ls::resample(src_ll, pp), &total), map_mean(src_ll, nullptr, front_ll));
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
  // Bit-exact in half precision: every texel of every conversion, mip level and prefiltered map.
  const glm::vec3 c(0.7f, 1.3f, 2.5f);
  const glm::vec3 ch = value(ls::Rgb<ls::Half>{ls::Half(c.x), ls::Half(c.y), ls::Half(c.z)});
  auto constant = [&](const auto& p) {
    Env<std::decay_t<decltype(p)>> e(p);
    e.fill([&](const glm::vec3&) { return c; });
    return e;
  };
  auto expect_constant = [&](const auto& f, const std::string& what) {
    const auto e = f.extents();
    int bad = 0;
    for (std::uint32_t y = 0; y < e[1]; ++y)
      for (std::uint32_t x = 0; x < e[0]; ++x) bad += value(f.at({x, y})) != ch;
    EXPECT_EQ(bad, 0) << what;
  };
  auto all = [&](const auto& p, const char* name) {
    const auto mips = ls::build_mips(constant(p));
    for (std::size_t l = 0; l < mips.levels(); ++l)
      expect_constant(mips.level(l), std::string(name) + " level " + std::to_string(l));
    for_each_sphere_map(
        [&](const auto& dp, const char* dname) { expect_constant(ls::resample(mips, dp), std::string(name) + " -> " + dname); },
        1);
    expect_constant(ls::resample(mips, ls::Parabolic(12, 12)), std::string(name) + " -> Parabolic");
  };
  for_each_sphere_map(all, 1);
  all(ls::Parabolic(16, 16), "Parabolic");

  const auto mips = ls::build_mips(constant(ls::LatLong(32, 16)));
  ls::PrefilterOptions opt;
  opt.samples = 16;
  const auto glossy = ls::prefilter_glossy(mips, ls::CubeMap(6 * 4, 4), ls::default_glossy_roughness(), opt);
  for (std::size_t i = 0; i < glossy.size(); ++i)
    expect_constant(glossy.map(i), "GGX roughness " + std::to_string(glossy.roughness()[i]));
  expect_constant(ls::prefilter_ggx(mips, ls::SphereMap(10, 10), 0.6f, opt), "GGX to SphereMap");
  expect_constant(ls::prefilter_ggx(mips, ls::Parabolic(10, 10), 0.3f, opt), "GGX to Parabolic");
  expect_constant(ls::prefilter_phong(mips, ls::Octahedral(10, 10), 8.0f, opt), "Phong 8");
  expect_constant(ls::prefilter_phong(mips, ls::Octahedral(10, 10), 0.0f, opt), "Phong 0");
}

TEST(EnvResample, ShrinkingACheckerGivesItsMean) {
  // 1-texel checker cells of 0 and 2 in a 256 x 128 lat-long map, into 8 x 8 cube faces (a cube
  // texel covers about 10 x 10 lat-long texels). Measured deviation from the mean: 0 (default
  // lod bias 1: every sub-sample reads level 1 or above, where 2 x 2 blocks average the cells
  // exactly), 0.058 at lod bias 0; without mip levels 0.21 (4 x 4 sub-samples) and 0.65 (one
  // point sample, bilinear, per texel).
  Env<ls::LatLong> src(ls::LatLong(256, 128));
  src.fill_index([](const ls::Extents<2>& i) {
    const ls::Half v((i[0] + i[1]) % 2 ? 2.0f : 0.0f);
    return ls::Rgb<ls::Half>{v, v, v};
  });
  const double mean = map_mean(src).x;
  EXPECT_NEAR(mean, 1.0, 1e-3);
  const auto mips = ls::build_mips(src);
  const ls::CubeMap cm(6 * 8, 8);
  auto deviation = [&](const ls::ResampleOptions& opt) {
    const auto dst = opt.mips ? ls::resample(mips, cm, opt) : ls::resample(src, cm, opt);
    double dev = 0.0;
    for (std::uint32_t y = 0; y < 8; ++y)
      for (std::uint32_t x = 0; x < 48; ++x) dev = std::max(dev, std::fabs(value(dst.at({x, y})).x - mean));
    return dev;
  };
  ls::ResampleOptions sharp;
  sharp.lod_bias = 0.0f;
  ls::ResampleOptions super;
  super.mips = false;
  ls::ResampleOptions point = super;
  point.samples = 1;
  const double filtered = deviation({}), unbiased = deviation(sharp), supersampled = deviation(super),
               pointwise = deviation(point);
  EXPECT_LT(filtered, 0.01);
  EXPECT_LT(unbiased, 0.1);
  EXPECT_GT(supersampled, 0.15);
  EXPECT_GT(pointwise, 0.5);
  std::printf("  checker mean %.4f: max deviation %.4f (lod bias 0: %.4f); without mips %.4f (4 x 4), %.4f (point)\n",
              mean, filtered, unbiased, supersampled, pointwise);
}

TEST(EnvResample, SmoothFunctionMatchesAtTexelCentres) {
  // From a 128 x 64 lat-long map of poly into each map, and from each map into a 64 x 32
  // lat-long map: every texel against the solid-angle mean of poly over it (a 6 x 6 midpoint
  // rule), and against poly at its centre. Isotropic footprints over-blur where a map's texels
  // are long and thin: near a lat-long source's poles (20:1 in the first rows) and a sphere
  // map's rim; so the tight bounds hold away from the poles (|y| < 0.9) and, for a sphere map,
  // from -Z (z > -0.5). From a map into lat-long, the source's own bilinear error (at the cube's
  // edges, across the octahedral folds, on the dual paraboloid's rims) comes first: the bound is
  // that error plus what resampling adds.
  // Measured, LatLong -> each: within 1.9% of the texel mean anywhere (at the poles), 0.17% away
  // from the poles, 0.56% of the centre value; each -> LatLong: at most 0.42% above the source's
  // own error (0.2% to 0.5%) at the centres.
  const auto mips = ls::build_mips(filled(ls::LatLong(128, 64), poly));
  struct Err {
    double all = 0.0, mean = 0.0, centre = 0.0, source = 0.0;
  };
  // src: the map the texels were resampled from (for its own bilinear error), or nullptr
  auto errors = [](const auto& f, const auto* src) {
    const auto& p = f.param();
    const auto e = f.extents();
    constexpr bool sphere_source = std::is_same_v<std::decay_t<decltype(*src)>, Env<ls::SphereMap>>;
    constexpr bool sphere_dest = std::is_same_v<std::decay_t<decltype(p)>, ls::SphereMap>;
    Err err;
    for (std::uint32_t y = 0; y < e[1]; ++y)
      for (std::uint32_t x = 0; x < e[0]; ++x) {
        if (!(p.jacobian(p.from_grid({float(x), float(y)})) > 0.0f)) continue;  // off a disk
        glm::dvec3 acc(0.0);
        double w = 0.0;
        for (int j = 0; j < 6; ++j)
          for (int i = 0; i < 6; ++i) {
            const glm::vec2 s{(x + (i + 0.5f) / 6) / e[0], (y + (j + 0.5f) / 6) / e[1]};
            const double jac = p.jacobian(s);
            acc += jac * glm::dvec3(poly(p.decode(s)));
            w += jac;
          }
        const glm::dvec3 v(value(f.at({x, y})));
        const double em = glm::length(v - acc / w) / glm::length(acc / w);
        const glm::vec3 d = f.sample_query({x, y});
        const bool rim = (sphere_source || sphere_dest) && d.z < -0.5f;
        if (!rim) err.all = std::max(err.all, em);
        if (rim || std::fabs(d.y) > 0.9f) continue;
        const double pd = glm::length(poly(d));
        err.mean = std::max(err.mean, em);
        err.centre = std::max(err.centre, double(glm::length(value(f.at({x, y})) - poly(d))) / pd);
        if (src) err.source = std::max(err.source, double(glm::length(src->lookup(d).value - poly(d))) / pd);
      }
    return err;
  };
  Err to_worst;
  for_each_sphere_map([&](const auto& p, const char* name) {
    const auto src = filled(p, poly);
    const Err to = errors(ls::resample(mips, p), static_cast<const decltype(src)*>(nullptr));
    const Err from = errors(ls::resample(src, ls::LatLong(32, 16)), &src);
    EXPECT_LT(to.all, 2.5e-2) << "LatLong -> " << name;
    EXPECT_LT(to.mean, 5e-3) << "LatLong -> " << name;
    EXPECT_LT(to.centre, 1e-2) << "LatLong -> " << name;
    EXPECT_LT(from.all, from.source + 1.5e-2) << name << " -> LatLong";
    EXPECT_LT(from.centre, from.source + 8e-3) << name << " -> LatLong";
    to_worst.all = std::max(to_worst.all, to.all);
    to_worst.mean = std::max(to_worst.mean, to.mean);
    to_worst.centre = std::max(to_worst.centre, to.centre);
    std::printf("  %s -> LatLong: %.3g%% at centres, the source's own bilinear error %.3g%%\n", name, 100 * from.centre,
                100 * from.source);
  });
  std::printf("  LatLong -> each: %.3g%% of the texel mean (%.3g%% away from the poles), %.3g%% at centres\n",
              100 * to_worst.all, 100 * to_worst.mean, 100 * to_worst.centre);
}

TEST(EnvResample, JitterIsDeterministic) {
  // Jittered strata: the same for any execution policy, another seed gives other values, and the
  // mean stays (measured within 0.05%).
  const auto src = filled(ls::LatLong(64, 32), lobes);
  const auto mips = ls::build_mips(src);
  const ls::Octahedral out(24, 24);
  ls::ResampleOptions opt;
  opt.jitter = true;
  const auto a = ls::resample(mips, out, opt);
  const auto b = ls::resample(mips, out, opt, ls::Serial{});
  const auto c = ls::resample(mips, out, opt, ls::Parallel{.threads = 2, .grain = 1});
  opt.seed = 7;
  const auto d = ls::resample(mips, out, opt);
  int diff_b = 0, diff_c = 0, diff_d = 0;
  for (std::uint32_t y = 0; y < 24; ++y)
    for (std::uint32_t x = 0; x < 24; ++x) {
      diff_b += !(a.at({x, y}) == b.at({x, y}));
      diff_c += !(a.at({x, y}) == c.at({x, y}));
      diff_d += !(a.at({x, y}) == d.at({x, y}));
    }
  EXPECT_EQ(diff_b, 0);
  EXPECT_EQ(diff_c, 0);
  EXPECT_GT(diff_d, 0);
  EXPECT_LT(rel(map_mean(a), map_mean(src)), 5e-3);
}

TEST(EnvResample, ChecksItsOptions) {
  const auto src = filled(ls::LatLong(16, 8), poly);
  ls::ResampleOptions opt;
  opt.samples = 0;
  EXPECT_THROW(ls::resample(src, ls::CubeMap(6 * 4, 4), opt), ls::Error);
  opt.samples = 65;
  EXPECT_THROW(ls::resample(src, ls::CubeMap(6 * 4, 4), opt), ls::Error);
  opt.samples = 2;
  opt.lod_bias = std::nanf("");
  EXPECT_THROW(ls::resample(src, ls::CubeMap(6 * 4, 4), opt), ls::Error);
  ls::MipOptions mo;
  mo.quadrature = 0;
  EXPECT_THROW(ls::build_mips(src, mo), ls::Error);
  // a Rgb<float> destination
  const auto f = ls::resample<ls::Rgb<float>>(src, ls::Octahedral(8, 8));
  static_assert(std::is_same_v<std::decay_t<decltype(f)>, ls::LightField<ls::Rgb<float>, ls::Octahedral, ls::Cpu<>>>);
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
  EXPECT_EQ(sizes(ls::build_mips(Env<ls::Parabolic>(ls::Parabolic(1, 1)))), "1x1");
  ls::MipOptions mo;
  mo.max_levels = 2;
  EXPECT_EQ(sizes(ls::build_mips(Env<ls::SphereMap>(ls::SphereMap(8, 8)), mo)), "8x8 4x4");
}

TEST(EnvMips, EveryLevelHasTheSolidAngleAndTheMean) {
  // The tables sum to the sphere (hemisphere) at every level: measured within 0.03%. Every level
  // keeps level 0's mean (by the test's own quadrature): measured within 0.12%.
  double worst_mean = 0.0, worst_total = 0.0;
  auto check = [&](const auto& p, const char* name, double sphere) {
    const auto mips = ls::build_mips(filled(p, lobes));
    const glm::dvec3 mean0 = map_mean(mips.level(0));
    for (std::size_t l = 0; l < mips.levels(); ++l) {
      const auto& f = mips.level(l);
      double tab = 0.0;
      for (std::uint32_t y = 0; y < f.extents()[1]; ++y)
        for (std::uint32_t x = 0; x < f.extents()[0]; ++x) tab += mips.texel_solid_angle(l, x, y);
      EXPECT_NEAR(tab, sphere, 3e-3 * sphere) << name << " level " << l;
      worst_total = std::max(worst_total, std::fabs(tab - sphere) / sphere);
      if (f.extents()[1] < 4) continue;  // at a few texels the test's own quadrature is the coarse one
      const double r = rel(map_mean(f), mean0);
      worst_mean = std::max(worst_mean, r);
      EXPECT_LT(r, 5e-3) << name << " level " << l;
    }
  };
  check(ls::LatLong(128, 64), "LatLong", 4 * pi);
  check(ls::CubeMap(6 * 24, 24), "CubeMap", 4 * pi);
  check(ls::Octahedral(63, 63), "Octahedral", 4 * pi);
  check(ls::SphereMap(64, 64), "SphereMap", 4 * pi);
  check(ls::DualParaboloid(96, 48), "DualParaboloid", 4 * pi);
  check(ls::Parabolic(64, 64), "Parabolic", 2 * pi);
  std::printf("  mip levels: solid angles within %.3g%%, means within %.3g%% of level 0\n", 100 * worst_total,
              100 * worst_mean);
}

TEST(EnvMips, TrilinearLookups) {
  const auto src = filled(ls::LatLong(64, 32), lobes);
  const auto mips = ls::build_mips(src);
  ASSERT_EQ(mips.levels(), 7u);
  const glm::vec3 d = glm::normalize(glm::vec3(0.3f, 0.4f, -0.8f));
  // lod 0 (and below) is the map's own bilinear lookup, integer lods each level's, halfway between
  // two levels their mean
  EXPECT_EQ(mips.lookup(d, 0.0f).value, src.lookup(d).value);
  EXPECT_EQ(mips.lookup(d, -3.0f).value, src.lookup(d).value);
  EXPECT_EQ(mips.lookup(d, std::nanf("")).value, src.lookup(d).value);
  for (std::size_t l = 0; l + 1 < mips.levels(); ++l) {
    const glm::vec3 a = mips.level(l).lookup(d).value, b = mips.level(l + 1).lookup(d).value;
    EXPECT_EQ(mips.lookup(d, float(l)).value, a);
    EXPECT_LT(glm::length(mips.lookup(d, float(l) + 0.5f).value - 0.5f * (a + b)), 1e-5f);
  }
  EXPECT_EQ(mips.lookup(d, 100.0f).value, mips.level(6).lookup(d).value);
  EXPECT_EQ(mips.lookup(glm::vec3(0.0f), 1.0f).status, ls::QueryStatus::invalid);
  EXPECT_EQ(mips.lookup(glm::vec3(0.0f), 1.0f).value, glm::vec3(0.0f));

  // lod: the level whose texel at d covers the solid angle; on the equator each level's texels
  // are 4 times the last's
  const glm::vec3 eq(1.0f, 0.0f, 0.0f);
  const float texel0 = mips.texel_solid_angle(0, 48, 15);
  EXPECT_EQ(mips.lod(eq, texel0 * 0.5f), 0.0f);
  for (int l = 0; l < 5; ++l) EXPECT_NEAR(mips.lod(eq, texel0 * float(1 << (2 * l))), float(l), 0.05f) << l;
  EXPECT_NEAR(mips.lod(eq, texel0 * 8.0f), 1.5f, 0.05f);
  EXPECT_EQ(mips.lod(eq, 100.0f), 6.0f);
  EXPECT_EQ(mips.lod(eq, 0.0f), 0.0f);
  // at the pole the texels are small: the same footprint takes a coarser level
  EXPECT_GT(mips.lod(glm::vec3(0.02f, 1.0f, 0.0f), texel0 * 4.0f), 2.0f);
  // lookup_solid_angle is lookup at lod
  EXPECT_EQ(mips.lookup_solid_angle(d, texel0 * 8.0f).value, mips.lookup(d, mips.lod(d, texel0 * 8.0f)).value);
}

TEST(EnvMips, LookupsAreContinuousAcrossSeams) {
  // Directions 2e-4 rad apart across the lat-long seam and pole, the cube's edges and the
  // octahedral fold give values within 2e-2 of each other (measured 0.0076, on the lobes map,
  // values about 1 to 4) at lods 0 to 3.2. At a cube corner the seam-aware bilinear footprint has
  // no true fourth texel (backend/seam.hpp takes one of the three corner texels), so lookups
  // there are continuous to 0.1 only (measured 0.06 at lod 3.2, where corner texels span a
  // third of a face).
  const auto ll = ls::build_mips(filled(ls::LatLong(64, 32), lobes));
  const auto cm = ls::build_mips(filled(ls::CubeMap(6 * 16, 16), lobes));
  const auto oc = ls::build_mips(filled(ls::Octahedral(32, 32), lobes));
  const float e = 1e-4f;
  struct Pair {
    glm::vec3 a, b;
    bool corner;
  };
  const std::vector<Pair> pairs = {
      {{-e, 0.2f, 1.0f}, {e, 0.2f, 1.0f}, false},               // lat-long seam
      {{e, 1.0f, e}, {-e, 1.0f, -e}, false},                    // over the north pole
      {{1.0f, 1.0f - e, 0.3f}, {1.0f - e, 1.0f, 0.3f}, false},  // cube edge +X | +Y
      {{1.0f, 0.4f, 1.0f - e}, {1.0f - e, 0.4f, 1.0f}, false},  // cube edge +X | +Z
      {{1.0f, 1.0f, 1.0f - e}, {1.0f - e, 1.0f, 1.0f}, true},   // cube corner
      {{0.1f, e, -1.0f}, {0.1f, -e, -1.0f}, false},             // octahedral fold
  };
  double worst = 0.0, worst_corner = 0.0;
  for (const auto& [a, b, corner] : pairs)
    for (float lod : {0.0f, 0.5f, 1.7f, 3.2f}) {
      const double d1 = glm::length(ll.lookup(a, lod).value - ll.lookup(b, lod).value);
      const double d2 = glm::length(cm.lookup(a, lod).value - cm.lookup(b, lod).value);
      const double d3 = glm::length(oc.lookup(a, lod).value - oc.lookup(b, lod).value);
      EXPECT_LT(d1, 2e-2) << "LatLong lod " << lod;
      EXPECT_LT(d2, corner ? 0.1 : 2e-2) << "CubeMap lod " << lod << (corner ? " (corner)" : "");
      EXPECT_LT(d3, 2e-2) << "Octahedral lod " << lod;
      worst = std::max({worst, d1, d3, corner ? 0.0 : d2});
      worst_corner = std::max(worst_corner, corner ? d2 : 0.0);
    }
  std::printf("  mip lookups across seams: largest jump %.3g (cube corner %.3g)\n", worst, worst_corner);
}

// ============================================================================= prefiltering

TEST(Prefilter, PreservesTheMean) {
  // GGX at 0.1 ... 1 into lat-long and cube maps, Phong 0, 4, 64: the kernels are zonal and
  // normalized, so the mean stays (measured within 0.45%, with 32 samples per texel).
  const auto src = filled(ls::LatLong(64, 32), lobes);
  const auto mips = ls::build_mips(src);
  const glm::dvec3 mean = map_mean(src);
  ls::PrefilterOptions opt;
  opt.samples = 32;
  double worst = 0.0;
  for (float r : {0.1f, 0.25f, 0.5f, 0.75f, 1.0f}) {
    const double e1 = rel(map_mean(ls::prefilter_ggx(mips, ls::LatLong(32, 16), r, opt)), mean);
    const double e2 = rel(map_mean(ls::prefilter_ggx(mips, ls::CubeMap(6 * 8, 8), r, opt)), mean);
    EXPECT_LT(e1, 1e-2) << "LatLong, roughness " << r;
    EXPECT_LT(e2, 1e-2) << "CubeMap, roughness " << r;
    worst = std::max({worst, e1, e2});
  }
  for (float e : {0.0f, 4.0f, 64.0f}) {
    const double e3 = rel(map_mean(ls::prefilter_phong(mips, ls::Octahedral(16, 16), e, opt)), mean);
    EXPECT_LT(e3, 1e-2) << "Phong " << e;
    worst = std::max(worst, e3);
  }
  std::printf("  prefiltered means within %.3g%%\n", 100 * worst);
}

TEST(Prefilter, MatchesTheReferenceConvolution) {
  // GGX of the lobes map (64 x 32 lat-long) into a 32 x 16 lat-long map against the quadrature,
  // texel means over 2 x 2 points, at texels over the whole sphere, with 256 samples per texel.
  // The estimate's error falls about as samples^-0.8 (noise, and the blur of large footprints
  // reading coarse levels, which brightens dark texels near bright lobes): measured within 2.3%
  // here, within 3.1% over 8 seeds; with the default 128 samples within 5.2%, with 4096 within
  // 0.7%.
  const auto mips = ls::build_mips(filled(ls::LatLong(64, 32), lobes));
  const ls::LatLong out(32, 16);
  ls::PrefilterOptions opt;
  opt.samples = 256;
  double worst = 0.0;
  for (float r : {0.25f, 0.5f, 1.0f}) {
    const auto f = ls::prefilter_ggx(mips, out, r, opt);
    for (const glm::uvec2 t : {glm::uvec2(3, 4), glm::uvec2(10, 7), glm::uvec2(20, 11), glm::uvec2(27, 2), glm::uvec2(16, 14)}) {
      double want = 0.0, w = 0.0;
      for (int q = 0; q < 4; ++q) {
        const glm::vec2 c{(t.x + 0.25f + 0.5f * (q % 2)) / 32.0f, (t.y + 0.25f + 0.5f * (q / 2)) / 16.0f};
        want += out.jacobian(c) * ggx_reference(glm::dvec3(out.decode(c)), r, lobes);
        w += out.jacobian(c);
      }
      want /= w;
      const double e = std::fabs(value(f.at({t.x, t.y})).x / want - 1.0);
      EXPECT_LT(e, 4.5e-2) << "roughness " << r << " texel " << t.x << ", " << t.y;
      worst = std::max(worst, e);
    }
  }
  std::printf("  GGX against the reference convolution: within %.3g%%\n", 100 * worst);
}

TEST(Prefilter, ASpotSpreadsWithRoughness) {
  // A disk of radius 0.06 rad in a 256 x 128 lat-long map, prefiltered into a cube map, against
  // the reference: the disk convolved with the normalized kernel by quadrature (a polar grid over
  // the disk, its energy scaled to the map's), texel means over 2 x 2 points. Width: the angle
  // about the spot that holds half the energy. Measured widths 0.127, 0.406, 0.808 rad at
  // roughness 0.25, 0.5, 1 against the reference's 0.127, 0.401, 0.797; the maps differ by 14% to
  // 18% (L1, solid-angle weighted; 13% to 22% over other seeds): the noise of few samples seeing
  // a small bright source.
  const auto src = filled(ls::LatLong(256, 128), spot);
  const auto mips = ls::build_mips(src);
  const int n = 12;
  const ls::CubeMap out(6 * n, n);
  const double energy = map_mean(src).x * 4 * pi / (spot_radiance * 2 * pi * (1 - std::cos(spot_radius)));
  EXPECT_NEAR(energy, 1.0, 0.03);  // the map's texels quantize the disk
  const glm::dvec3 t1 = norm(glm::cross(spot_dir, glm::dvec3(0, 0, 1))), t2 = glm::cross(spot_dir, t1);
  std::vector<glm::dvec3> disk;
  std::vector<double> area;
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 16; ++b) {
      const double th = (a + 0.5) * spot_radius / 6, ph = (b + 0.5) * 2 * pi / 16;
      disk.push_back(std::cos(th) * spot_dir + std::sin(th) * (std::cos(ph) * t1 + std::sin(ph) * t2));
      area.push_back(std::sin(th) * (spot_radius / 6) * (2 * pi / 16));
    }
  const auto om = solid_angles(out, 4);
  double prev = 0.0;
  for (float r : {0.25f, 0.5f, 1.0f}) {
    const double a2 = std::pow(double(r), 4.0);
    double norm_k = 0.0;  // the kernel's integral over the sphere
    for (int j = 0; j < 4000; ++j) {
      const double th = (j + 0.5) * pi / 4000;
      norm_k += ggx_kernel({0, 0, 1}, {std::sin(th), 0, std::cos(th)}, a2) * 2 * pi * std::sin(th) * pi / 4000;
    }
    ls::LightField<ls::Rgb<float>, ls::CubeMap, ls::Cpu<>> want(out);
    want.fill_index([&](const ls::Extents<2>& i) {
      double acc = 0.0;
      for (int q = 0; q < 4; ++q) {
        const glm::dvec3 d(out.decode({(i[0] + 0.25f + 0.5f * (q % 2)) / (6.0f * n), (i[1] + 0.25f + 0.5f * (q / 2)) / float(n)}));
        for (std::size_t k = 0; k < disk.size(); ++k) acc += ggx_kernel(d, disk[k], a2) * area[k];
      }
      const float v = float(0.25 * acc * spot_radiance * energy / norm_k);
      return ls::Rgb<float>{v, v, v};
    });
    const auto got = ls::prefilter_ggx(mips, out, r);
    const double w = lobe_width(got, spot_dir), k = lobe_width(want, spot_dir);
    double diff = 0.0, total = 0.0;
    for (std::uint32_t y = 0; y < std::uint32_t(n); ++y)
      for (std::uint32_t x = 0; x < std::uint32_t(6 * n); ++x) {
        diff += om[y * 6 * n + x] * std::fabs(value(got.at({x, y})).x - want.at({x, y}).r);
        total += om[y * 6 * n + x] * want.at({x, y}).r;
      }
    EXPECT_GT(w, prev * 1.5) << "roughness " << r;
    EXPECT_NEAR(w, k, 0.1 * k) << "roughness " << r;
    EXPECT_LT(diff / total, 0.3) << "roughness " << r;
    std::printf("  roughness %.2f: spot width %.3f rad (reference %.3f), L1 difference %.3g\n", r, w, k, diff / total);
    prev = w;
  }
}

TEST(Prefilter, RoughnessZeroIsTheMap) {
  // Roughness 0 is resample, exactly; roughness 0.05 (a lobe far narrower than a texel) differs
  // from it by the two estimators' quadrature of the texel (4 x 4 strata against 32 Halton
  // points) and blur only: measured 1.5% (1.4% to 1.9% over other seeds).
  const auto mips = ls::build_mips(filled(ls::LatLong(64, 32), poly));
  const ls::CubeMap out(6 * 8, 8);
  ls::PrefilterOptions opt;
  opt.samples = 32;
  const auto rs = ls::resample(mips, out);
  const auto glossy = ls::prefilter_glossy(mips, out, {0.0f, 0.05f, 0.5f}, opt);
  const auto small = ls::prefilter_ggx(mips, out, 0.05f, opt);
  const auto zero = ls::prefilter_ggx(mips, out, 0.0f, opt);
  double near0_all = 0.0;
  int bad = 0;
  for (std::uint32_t y = 0; y < 8; ++y)
    for (std::uint32_t x = 0; x < 48; ++x) {
      bad += !(zero.at({x, y}) == rs.at({x, y})) + !(glossy.map(0).at({x, y}) == rs.at({x, y}));
      EXPECT_EQ(glossy.map(1).at({x, y}), small.at({x, y}));
      const glm::vec3 d = out.decode(out.from_grid({float(x), float(y)}));
      EXPECT_EQ(glossy.lookup(d, 0.0f).value, rs.lookup(d).value);
      const double e = glm::length(value(small.at({x, y})) - value(rs.at({x, y}))) / glm::length(poly(d));
      near0_all = std::max(near0_all, e);
    }
  EXPECT_EQ(bad, 0);
  EXPECT_LT(near0_all, 2.5e-2);
  std::printf("  roughness 0.05 against roughness 0: %.3g%%\n", 100 * near0_all);
}

TEST(Prefilter, ContinuousAcrossSeams) {
  // Narrow lobes (cos^200) on the lat-long seam (+Z side), on a cube edge (+X | +Y) and on a cube
  // corner: neighbouring texels across the seam differ no more than neighbours elsewhere
  // (measured: at most 0.65 times as much, at roughness 0.25 and 0.5).
  glm::vec3 (*fn)(const glm::vec3&) = [](const glm::vec3& d) {
    const glm::dvec3 n(d);
    double v = 0.1;
    for (const glm::dvec3 s : {glm::dvec3(0, 0.2, 1), glm::dvec3(1, 1, 0.3), glm::dvec3(1, 1, 1)})
      v += 10.0 * std::pow(std::max(0.0, glm::dot(n, norm(s))), 200.0);
    return glm::vec3(float(v));
  };
  const auto mips = ls::build_mips(filled(ls::LatLong(128, 64), fn));
  ls::PrefilterOptions opt;
  opt.samples = 64;
  for (float r : {0.25f, 0.5f}) {
    const ls::LatLong ll(40, 20);
    const auto a = ls::prefilter_ggx(mips, ll, r, opt);
    double inside = 0.0, across = 0.0;
    for (std::uint32_t y = 0; y < 20; ++y) {
      for (std::uint32_t x = 0; x + 1 < 40; ++x)
        inside = std::max(inside, double(std::fabs(value(a.at({x + 1, y})).x - value(a.at({x, y})).x)));
      across = std::max(across, double(std::fabs(value(a.at({0, y})).x - value(a.at({39, y})).x)));
    }
    EXPECT_LT(across, inside) << "lat-long seam, roughness " << r;

    const int n = 10;
    const ls::CubeMap cm(6 * n, n);
    const auto c = ls::prefilter_ggx(mips, cm, r, opt);
    double cin = 0.0, cacross = 0.0;
    for (int f = 0; f < 6; ++f)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const float v = value(c.at({std::uint32_t(f * n + i), std::uint32_t(j)})).x;
          for (const glm::ivec2 step : {glm::ivec2(1, 0), glm::ivec2(0, 1), glm::ivec2(-1, 0), glm::ivec2(0, -1)}) {
            const glm::ivec2 nb = cm.remap_face_texel(f, {i + step.x, j + step.y});
            const double diff = std::fabs(v - value(c.at({std::uint32_t(nb.x), std::uint32_t(nb.y)})).x);
            const bool off = i + step.x < 0 || i + step.x >= n || j + step.y < 0 || j + step.y >= n;
            (off ? cacross : cin) = std::max(off ? cacross : cin, diff);
          }
        }
    EXPECT_LT(cacross, cin) << "cube edges, roughness " << r;
    std::printf("  roughness %.2f: largest step across the lat-long seam %.3g (elsewhere %.3g), across cube edges %.3g (%.3g)\n",
                r, across, inside, cacross, cin);
  }
}

TEST(Prefilter, IsDeterministic) {
  const auto mips = ls::build_mips(filled(ls::LatLong(32, 16), lobes));
  const ls::Octahedral out(12, 12);
  ls::PrefilterOptions opt;
  opt.samples = 32;
  const auto a = ls::prefilter_ggx(mips, out, 0.4f, opt);
  const auto b = ls::prefilter_ggx(mips, out, 0.4f, opt, ls::Serial{});
  const auto c = ls::prefilter_ggx(mips, out, 0.4f, opt, ls::Parallel{.threads = 2, .grain = 1});
  ls::PrefilterOptions other = opt;
  other.seed = 12345;
  const auto d = ls::prefilter_ggx(mips, out, 0.4f, other);
  int diff_b = 0, diff_c = 0, diff_d = 0;
  for (std::uint32_t y = 0; y < 12; ++y)
    for (std::uint32_t x = 0; x < 12; ++x) {
      diff_b += !(a.at({x, y}) == b.at({x, y}));
      diff_c += !(a.at({x, y}) == c.at({x, y}));
      diff_d += !(a.at({x, y}) == d.at({x, y}));
    }
  EXPECT_EQ(diff_b, 0);
  EXPECT_EQ(diff_c, 0);
  EXPECT_GT(diff_d, 0);  // another seed, other samples
}

// Sample counts that leave a partial block of lanes (1, 3, 5, 17, 33: every count below and
// above a block of 4, 8 and 16 lanes) and sub-sample grids of 3 x 3 and 5 x 5: a constant map
// stays exactly constant in GGX and Phong prefilters and resamples, into a cube map and a sphere
// map (whose corners, off the disk, take every sample at the texel's centre). The lanes a lobe
// sample fills past the last one would pull the mean off the constant.
TEST(Prefilter, PartialBlocksOfSamplesKeepAConstantMapConstant) {
  const auto mips = ls::build_mips(filled(ls::LatLong(32, 16), [](const glm::vec3&) { return glm::vec3(0.75f, 2.0f, 0.125f); }));
  auto expect_constant = [](const auto& out, const char* what, unsigned samples) {
    const auto e = out.param().extents();
    int off = 0;
    const auto want = ls::sample_traits<ls::Rgb<ls::Half>>::encode(glm::vec3(0.75f, 2.0f, 0.125f));
    for (std::uint32_t y = 0; y < e[1]; ++y)
      for (std::uint32_t x = 0; x < e[0]; ++x) off += !(out.at({x, y}) == want);
    EXPECT_EQ(off, 0) << what << ", " << samples << " samples";
  };
  for (const unsigned n : {1u, 3u, 5u, 17u, 33u}) {
    ls::PrefilterOptions opt;
    opt.samples = n;
    expect_constant(ls::prefilter_ggx(mips, ls::CubeMap(6 * 6, 6), 0.5f, opt), "GGX 0.5 into a cube map", n);
    expect_constant(ls::prefilter_ggx(mips, ls::SphereMap(10, 10), 0.2f, opt), "GGX 0.2 into a sphere map", n);
    expect_constant(ls::prefilter_phong(mips, ls::CubeMap(6 * 6, 6), 40.0f, opt), "Phong 40 into a cube map", n);
  }
  for (const unsigned n : {3u, 5u}) {
    ls::ResampleOptions opt;
    opt.samples = n;
    expect_constant(ls::resample(mips, ls::CubeMap(6 * 6, 6), opt), "resampled into a cube map", n * n);
    expect_constant(ls::resample(mips, ls::SphereMap(10, 10), opt), "resampled into a sphere map", n * n);
    opt.mips = false;
    expect_constant(ls::resample(mips, ls::SphereMap(10, 10), opt), "resampled into a sphere map, no mips", n * n);
  }
}

TEST(Prefilter, GlossyLookupsInterpolateRoughness) {
  const auto mips = ls::build_mips(filled(ls::LatLong(32, 16), lobes));
  ls::PrefilterOptions opt;
  opt.samples = 16;
  const auto g = ls::prefilter_glossy(mips, ls::Octahedral(12, 12), {0.0f, 0.25f, 0.5f, 1.0f}, opt);
  ASSERT_EQ(g.size(), 4u);
  const glm::vec3 d = glm::normalize(glm::vec3(-0.2f, 0.5f, 0.7f));
  const glm::vec3 a = g.map(1).lookup(d).value, b = g.map(2).lookup(d).value;
  EXPECT_EQ(g.lookup(d, 0.25f).value, a);
  EXPECT_LT(glm::length(g.lookup(d, 0.3f).value - (0.8f * a + 0.2f * b)), 1e-5f);
  EXPECT_EQ(g.lookup(d, 2.0f).value, g.map(3).lookup(d).value);
  EXPECT_EQ(g.lookup(d, -1.0f).value, g.map(0).lookup(d).value);
  EXPECT_EQ(g.lookup(d, std::nanf("")).value, g.map(0).lookup(d).value);
  EXPECT_EQ(g.lookup(glm::vec3(NAN), 0.5f).status, ls::QueryStatus::invalid);
  // a single roughness
  const auto one = ls::prefilter_glossy(mips, ls::Octahedral(12, 12), {0.5f}, opt);
  EXPECT_EQ(one.lookup(d, 0.9f).value, one.map(0).lookup(d).value);
}

TEST(Prefilter, ChecksItsInput) {
  const auto mips = ls::build_mips(filled(ls::LatLong(16, 8), poly));
  const ls::CubeMap out(6 * 2, 2);
  for (float r : {-0.1f, 1.5f, std::nanf("")}) EXPECT_THROW(ls::prefilter_ggx(mips, out, r), ls::Error) << r;
  EXPECT_THROW(ls::prefilter_phong(mips, out, -1.0f), ls::Error);
  EXPECT_THROW(ls::prefilter_phong(mips, out, std::nanf("")), ls::Error);
  ls::PrefilterOptions opt;
  opt.samples = 0;
  EXPECT_THROW(ls::prefilter_ggx(mips, out, 0.5f, opt), ls::Error);
  opt.samples = 4;
  opt.lod_bias = INFINITY;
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
    ADD_FAILURE() << "no exception";
  } catch (const ls::Error& e) {
    EXPECT_NE(std::string(e.what()).find("roughness must be in [0, 1], got 1.5"), std::string::npos) << e.what();
  }
}

TEST(Prefilter, GlossyParamSizesTheMapToTheLobe) {
  // n = ceil(4 pi / roughness^2) texels over pi radians, in [16, 256], never above the source's
  // size; each map in its natural layout.
  auto want = [](float r, std::uint32_t src) {
    const double alpha = std::max(1e-4, double(r) * double(r));
    return std::min<std::uint32_t>(src, std::uint32_t(std::clamp(std::ceil(4.0 * std::numbers::pi / alpha), 16.0, 256.0)));
  };
  for (const float r : {0.0f, 0.1f, 0.25f, 0.3f, 0.5f, 0.7f, 1.0f})
    for (const std::uint32_t src : {12u, 40u, 512u}) {
      SCOPED_TRACE(std::to_string(r) + " " + std::to_string(src));
      const std::uint32_t n = want(r, src);
      EXPECT_EQ(ls::glossy_param(ls::LatLong(2 * src, src), r), ls::LatLong(2 * n, n));
      EXPECT_EQ(ls::glossy_param(ls::CubeMap(6 * src, src), r).extents(), ls::CubeMap(6 * n, n).extents());
      EXPECT_EQ(ls::glossy_param(ls::DualParaboloid(2 * src, src), r).extents(), ls::DualParaboloid(2 * n, n).extents());
      EXPECT_EQ(ls::glossy_param(ls::Octahedral(src, src), r).extents(), ls::Octahedral(n, n).extents());
      EXPECT_EQ(ls::glossy_param(ls::SphereMap(src, src), r).extents(), ls::SphereMap(n, n).extents());
      EXPECT_EQ(ls::glossy_param(ls::Parabolic(src, src), r).extents(), ls::Parabolic(n, n).extents());
    }
  // env_param_size is make_env_param's n, for every map
  EXPECT_EQ(ls::env_param_size(ls::make_env_param<ls::LatLong>(37)), 37u);
  EXPECT_EQ(ls::env_param_size(ls::make_env_param<ls::CubeMap>(37)), 37u);
  EXPECT_EQ(ls::env_param_size(ls::make_env_param<ls::DualParaboloid>(37)), 37u);
  EXPECT_EQ(ls::env_param_size(ls::make_env_param<ls::Octahedral>(37)), 37u);
  EXPECT_EQ(ls::env_param_size(ls::make_env_param<ls::SphereMap>(37)), 37u);
  EXPECT_EQ(ls::env_param_size(ls::make_env_param<ls::Parabolic>(37)), 37u);
  EXPECT_EQ(ls::glossy_param(ls::LatLong(1024, 512), 0.5f), ls::LatLong(102, 51));
  EXPECT_EQ(ls::glossy_param(ls::LatLong(1024, 512), 1.0f), ls::LatLong(32, 16));
  for (const float bad : {-0.1f, 1.5f, std::nanf("")}) EXPECT_THROW(ls::glossy_param(ls::LatLong(64, 32), bad), ls::Error);
}
