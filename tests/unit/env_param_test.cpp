// SPDX-License-Identifier: MIT
// The environment-map parameterizations (param/lat_long.hpp, sphere_map.hpp, parabolic.hpp,
// dual_paraboloid.hpp, cube_map.hpp, octahedral.hpp), typed over all six where the property is
// common, against references written here independently of the headers (double-precision
// formulas, the OpenGL face table, numerical integration and differentiation):
//  - the concept, and a LightField<Rgb<Half>, P, Cpu<>> filled and looked up;
//  - texel-centred grids; encode(decode(c)) = c at every texel centre of the valid domain;
//    decode(encode(d)) = d for random and special directions (axes, seams, poles, singular
//    points, grazing the equator, tiny and huge lengths);
//  - the Jacobian: a Riemann sum over the texture gives 4 pi (2 pi for Parabolic), and it
//    matches |dd/du x dd/dv| by central differences;
//  - remap_texel: the texel across a seam is where the map's geometry continues;
//  - invalid queries, constructor errors, each map's own conventions.
// Each bound asserted below is a measured maximum with a margin; the measured values are in the
// comments.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>
#include <type_traits>
#include <vector>

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include <lightslab/backend/cpu.hpp>
#include <lightslab/core/error.hpp>
#include <lightslab/core/half.hpp>
#include <lightslab/field/light_field.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/parabolic.hpp>
#include <lightslab/param/sphere_map.hpp>
#include <lightslab/sample/rgb.hpp>

#include "support/measure.hpp"

#include "support/random.hpp"

namespace ls = lightslab;
using ls::QueryStatus;
using lightslab::test::Rng;

namespace {

constexpr double pi = std::numbers::pi;

/// Angle between two vectors (atan2 of |cross| and dot: accurate for small and large angles).
double angle(const glm::dvec3& a, const glm::dvec3& b) {
  return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

std::string str(const glm::dvec3& d) {
  char b[128];
  std::snprintf(b, sizeof b, "(%.9g, %.9g, %.9g)", d.x, d.y, d.z);
  return b;
}
std::string str(const glm::dvec2& c) {
  char b[96];
  std::snprintf(b, sizeof b, "(%.9g, %.9g)", c.x, c.y);
  return b;
}

glm::dvec3 uniform_direction(Rng& rng) {
  const double z = rng.uniform(-1.0, 1.0), phi = rng.uniform(0.0, 2.0 * pi);
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

/// Directions that sit on something: axes, cube edges and corners, seams, poles, singular
/// points, the equator and just off it (as floats, unnormalized where that is the point).
std::vector<glm::vec3> special_directions() {
  std::vector<glm::vec3> v;
  for (int a = 0; a < 3; ++a)
    for (float s : {1.0f, -1.0f}) {
      glm::vec3 d(0.0f);
      d[a] = s;
      v.push_back(d);
    }
  for (float x : {-1.0f, 0.0f, 1.0f})
    for (float y : {-1.0f, 0.0f, 1.0f})
      for (float z : {-1.0f, 0.0f, 1.0f})
        if (x != 0.0f || y != 0.0f || z != 0.0f) v.push_back({x, y, z});
  // the equator and grazing it, at several azimuths
  for (int k = 0; k < 16; ++k) {
    const float a = static_cast<float>(k) * 0.3927f + 0.1f;
    for (float z : {1e-7f, 0.0f, -0.0f, -1e-7f, 1e-4f, -1e-4f}) v.push_back({std::cos(a), std::sin(a), z});
  }
  // near +-Z (the sphere map's singular point, the paraboloids' centres)
  for (float e : {1e-30f, 1e-20f, 1e-7f, 1e-4f, 1e-3f, 1e-2f}) {
    v.push_back({e, 0.0f, -1.0f});
    v.push_back({0.0f, -e, -1.0f});
    v.push_back({e, e, -1.0f});
    v.push_back({e, -e, 1.0f});
  }
  // lat-long poles and its seam (the half-plane x = 0, z > 0), with signed zeros
  for (float e : {0.0f, -0.0f, 1e-7f, -1e-7f}) {
    v.push_back({e, 1.0f, 0.0f});
    v.push_back({0.0f, -1.0f, e});
    for (float y : {-0.9f, -0.3f, 0.0f, 0.5f}) v.push_back({e, y, 1.0f});
  }
  // octahedral seams (x = 0 or y = 0 with z < 0) and cube edges off the diagonal
  for (float t : {0.2f, 0.7f, 1.0f, 3.0f}) {
    v.push_back({0.0f, t, -1.0f});
    v.push_back({-0.0f, -t, -1.0f});
    v.push_back({t, 0.0f, -1.0f});
    v.push_back({-t, -0.0f, -1.0f});
    v.push_back({1.0f, 1.0f, t - 1.0f});
    v.push_back({t - 1.0f, -1.0f, 1.0f});
  }
  return v;
}

// ============================================================================= per-map traits

/// What the typed tests need to know of each map, written from its documented conventions.
template <class P>
struct Env;

template <>
struct Env<ls::LatLong> {
  static std::vector<ls::LatLong> params() { return {ls::LatLong(96, 48), ls::LatLong(33, 17), ls::LatLong(4, 3)}; }
  static bool in_domain(const glm::dvec3&) { return true; }
  static bool in_map(const glm::dvec2&) { return true; }
  static double total() { return 4.0 * pi; }
  /// Away from kinks and degenerate points (by margin m): the poles, where J -> 0.
  static bool smooth(const glm::dvec2& c, double m) { return c.y > 0.02 + m && c.y < 0.98 - m && c.x > m && c.x < 1 - m; }
  static bool same_patch(const ls::LatLong&, glm::ivec2, glm::ivec2) { return true; }
  /// The map's formula continued past the grid (theta < 0 or > pi crosses a pole, u is periodic).
  static glm::dvec3 beyond(const ls::LatLong& p, glm::ivec2 t) {
    const double u = (t.x + 0.5) / p.width(), v = (t.y + 0.5) / p.height();
    const double th = pi * v, ph = 2.0 * pi * (u - 0.5);
    return {std::sin(th) * std::sin(ph), std::cos(th), -std::sin(th) * std::cos(ph)};
  }
};

template <>
struct Env<ls::SphereMap> {
  static std::vector<ls::SphereMap> params() { return {ls::SphereMap(64, 64), ls::SphereMap(37, 37), ls::SphereMap(8, 6)}; }
  static bool in_domain(const glm::dvec3&) { return true; }
  static bool in_map(const glm::dvec2& c) { return std::hypot(2 * c.x - 1, 1 - 2 * c.y) < 1.0; }
  static double total() { return 4.0 * pi; }
  static bool smooth(const glm::dvec2& c, double m) { return std::hypot(2 * c.x - 1, 1 - 2 * c.y) < 0.95 - 2 * m; }
  static bool same_patch(const ls::SphereMap&, glm::ivec2, glm::ivec2) { return true; }
};

template <>
struct Env<ls::Parabolic> {
  static std::vector<ls::Parabolic> params() { return {ls::Parabolic(64, 64), ls::Parabolic(37, 37), ls::Parabolic(8, 6)}; }
  static bool in_domain(const glm::dvec3& d) { return d.z >= 0.0; }
  static bool in_map(const glm::dvec2& c) { return std::hypot(2 * c.x - 1, 1 - 2 * c.y) < 1.0; }
  static double total() { return 2.0 * pi; }
  static bool smooth(const glm::dvec2& c, double m) { return std::hypot(2 * c.x - 1, 1 - 2 * c.y) < 1.0 - 2 * m; }
  static bool same_patch(const ls::Parabolic&, glm::ivec2, glm::ivec2) { return true; }
};

template <>
struct Env<ls::DualParaboloid> {
  static std::vector<ls::DualParaboloid> params() {
    return {ls::DualParaboloid(128, 64), ls::DualParaboloid(74, 37), ls::DualParaboloid(2, 1)};
  }
  static bool in_domain(const glm::dvec3&) { return true; }
  static double disk_radius(const glm::dvec2& c) { return std::hypot(4 * (c.x - (c.x < 0.5 ? 0.25 : 0.75)), 1 - 2 * c.y); }
  static bool in_map(const glm::dvec2& c) { return disk_radius(c) < 1.0; }
  static double total() { return 4.0 * pi; }
  static bool smooth(const glm::dvec2& c, double m) { return disk_radius(c) < 1.0 - 4 * m; }
  static bool same_patch(const ls::DualParaboloid&, glm::ivec2, glm::ivec2) { return true; }
};

/// OpenGL's face table (major axis, sc, tc), written out again here: the point (sc, tc) of face
/// f is a + sc s + tc t.
struct TestFace {
  glm::dvec3 a, s, t;
};
const std::array<TestFace, 6> gl_faces{{
    {{1, 0, 0}, {0, 0, -1}, {0, -1, 0}},
    {{-1, 0, 0}, {0, 0, 1}, {0, -1, 0}},
    {{0, 1, 0}, {1, 0, 0}, {0, 0, 1}},
    {{0, -1, 0}, {1, 0, 0}, {0, 0, -1}},
    {{0, 0, 1}, {1, 0, 0}, {0, -1, 0}},
    {{0, 0, -1}, {-1, 0, 0}, {0, -1, 0}},
}};

/// The face plane continued past its edges: face-local texel (i, j) of face f, i and j possibly
/// -1 or n.
glm::dvec3 cube_face_point(int f, glm::ivec2 local, int n) {
  const double sc = 2.0 * (local.x + 0.5) / n - 1.0, tc = 2.0 * (local.y + 0.5) / n - 1.0;
  const TestFace& F = gl_faces[static_cast<std::size_t>(f)];
  return glm::normalize(F.a + sc * F.s + tc * F.t);
}

template <>
struct Env<ls::CubeMap> {
  static std::vector<ls::CubeMap> params() { return {ls::CubeMap(192, 32), ls::CubeMap(6 * 13, 13), ls::CubeMap(18, 3)}; }
  static bool in_domain(const glm::dvec3&) { return true; }
  static bool in_map(const glm::dvec2&) { return true; }
  static double total() { return 4.0 * pi; }
  static bool smooth(const glm::dvec2& c, double m) {
    const double s = c.x * 6.0 - std::floor(c.x * 6.0);
    return s > 6 * m && s < 1 - 6 * m && c.y > m && c.y < 1 - m;
  }
  static bool same_patch(const ls::CubeMap& p, glm::ivec2 a, glm::ivec2 b) {
    const int n = static_cast<int>(p.face_size());
    return a.x / n == b.x / n;
  }
  /// An out-of-strip texel: on the face of its column (x = -1: +X, x = 6n: -Z), continued.
  static glm::dvec3 beyond(const ls::CubeMap& p, glm::ivec2 t) {
    const int n = static_cast<int>(p.face_size());
    if (t.x < 0) return cube_face_point(0, t, n);
    if (t.x >= 6 * n) return cube_face_point(5, {t.x - 5 * n, t.y}, n);
    return cube_face_point(t.x / n, {t.x % n, t.y}, n);
  }
};

template <>
struct Env<ls::Octahedral> {
  static std::vector<ls::Octahedral> params() { return {ls::Octahedral(64, 64), ls::Octahedral(37, 37), ls::Octahedral(6, 4)}; }
  static bool in_domain(const glm::dvec3&) { return true; }
  static bool in_map(const glm::dvec2&) { return true; }
  static double total() { return 4.0 * pi; }
  /// Away from the kinks: the axes and the diamond (the equator).
  static bool smooth(const glm::dvec2& c, double m) {
    const double px = 2 * c.x - 1, py = 1 - 2 * c.y;
    return std::abs(px) > 2 * m && std::abs(py) > 2 * m && std::abs(std::abs(px) + std::abs(py) - 1) > 4 * m &&
           std::abs(px) < 1 - 2 * m && std::abs(py) < 1 - 2 * m;
  }
  static bool same_patch(const ls::Octahedral&, glm::ivec2, glm::ivec2) { return true; }
  /// The map extended to the plane by reflection across its edges ((p.x, p.y) beyond p.y = 1 is
  /// (-p.x, 2 - p.y), and so on; EdgesMeetThemselvesMirrored checks that this extension is
  /// continuous), decoded in double.
  static glm::dvec3 beyond(const ls::Octahedral& p, glm::ivec2, glm::ivec2 t) {
    double px = 2.0 * (t.x + 0.5) / p.width() - 1.0, py = 1.0 - 2.0 * (t.y + 0.5) / p.height();
    if (px > 1) px = 2 - px, py = -py;
    else if (px < -1) px = -2 - px, py = -py;
    if (py > 1) py = 2 - py, px = -px;
    else if (py < -1) py = -2 - py, px = -px;
    const double pz = 1 - std::abs(px) - std::abs(py);
    if (pz < 0) {
      const double fx = (1 - std::abs(py)) * (px >= 0 ? 1 : -1);
      py = (1 - std::abs(px)) * (py >= 0 ? 1 : -1);
      px = fx;
    }
    return glm::normalize(glm::dvec3(px, py, pz));
  }
  /// A map-independent reference where the map is smooth: the great circle through the inward
  /// neighbour and the border texel, one more step on (the inward neighbour reflected about the
  /// border texel). It applies where both texels lie on one face of the octahedron (the same
  /// octant, away from the equator's kinks), so that the step stays on one affine piece.
  static bool geodesic(const ls::Octahedral& p, glm::ivec2 border, glm::ivec2 outside, glm::dvec3& out) {
    const glm::ivec2 inward = 2 * border - outside;
    const glm::dvec3 b(p.decode(p.from_grid(glm::vec2(border)))), i(p.decode(p.from_grid(glm::vec2(inward))));
    const double margin = 2.0 / std::min(p.width(), p.height());
    if (!(b.z < -margin && i.z < -margin) || (b.x > 0) != (i.x > 0) || (b.y > 0) != (i.y > 0))
      return false;
    out = 2.0 * glm::dot(b, i) * b - i;
    return true;
  }
};

template <class P>
glm::dvec3 beyond_of(const P& p, glm::ivec2 border, glm::ivec2 outside) {
  if constexpr (requires { Env<P>::beyond(p, border, outside); }) return Env<P>::beyond(p, border, outside);
  else return Env<P>::beyond(p, outside);
}

template <class P>
struct Named;
template <> struct Named<ls::LatLong> { static constexpr const char* name = "LatLong"; };
template <> struct Named<ls::SphereMap> { static constexpr const char* name = "SphereMap"; };
template <> struct Named<ls::Parabolic> { static constexpr const char* name = "Parabolic"; };
template <> struct Named<ls::DualParaboloid> { static constexpr const char* name = "DualParaboloid"; };
template <> struct Named<ls::CubeMap> { static constexpr const char* name = "CubeMap"; };
template <> struct Named<ls::Octahedral> { static constexpr const char* name = "Octahedral"; };

struct EnvNames {
  template <class P>
  static std::string GetName(int) {
    return Named<P>::name;
  }
};

template <class P>
glm::dvec3 decode_d(const P& p, const glm::dvec2& c) {
  return glm::dvec3(p.decode(glm::vec2(c)));
}

template <class P>
std::string res(const P& p) {
  return std::to_string(p.extents()[0]) + " x " + std::to_string(p.extents()[1]);
}

}  // namespace

// ============================================================================= typed over all six

template <class P>
class EnvParam : public ::testing::Test {};
using EnvMaps = ::testing::Types<ls::LatLong, ls::SphereMap, ls::Parabolic, ls::DualParaboloid, ls::CubeMap, ls::Octahedral>;
TYPED_TEST_SUITE(EnvParam, EnvMaps, EnvNames);

TYPED_TEST(EnvParam, ModelsTheConceptAndBacksALightField) {
  using P = TypeParam;
  static_assert(ls::Parameterization<P>);
  static_assert(P::rank == 2);
  static_assert(std::same_as<typename P::query_type, glm::vec3> && std::same_as<typename P::coord_type, glm::vec2>);
  static_assert(std::is_nothrow_copy_constructible_v<P>);
  constexpr bool wrapping = std::same_as<P, ls::LatLong> || std::same_as<P, ls::Octahedral> || std::same_as<P, ls::CubeMap>;
  static_assert(P::wraps == wrapping);

  const P p = Env<P>::params().front();
  const P copy = p;
  EXPECT_TRUE(copy == p);
  ls::LightField<ls::Rgb<ls::Half>, P, ls::Cpu<>> field(p);
  using traits = ls::sample_traits<ls::Rgb<ls::Half>>;
  EXPECT_EQ(field.extents(), p.extents());
  auto colour = [](const glm::vec3& d) { return 0.5f * d + 0.5f; };
  field.fill(colour);
  // at texel-centre directions, nearest and linear lookups return the texel (Half error <= 2^-11)
  const auto e = p.extents();
  double worst = 0.0;
  for (std::uint32_t y = 0; y < e[1]; ++y)
    for (std::uint32_t x = 0; x < e[0]; ++x) {
      const glm::vec2 c = p.from_grid(glm::vec2(static_cast<float>(x), static_cast<float>(y)));
      if (!Env<P>::in_map(glm::dvec2(c))) continue;
      const glm::vec3 d = p.decode(c);
      const auto lin = field.lookup(d);
      ASSERT_EQ(lin.status, QueryStatus::ok);
      const auto nn = field.nearest_sample(d);
      ASSERT_EQ(nn.status, QueryStatus::ok);
      const glm::vec3 want = colour(d);
      const glm::vec3 stored = traits::decode(traits::load(nn.value));
      for (int k = 0; k < 3; ++k) {
        worst = std::max(worst, std::abs(static_cast<double>(lin.value[k]) - want[k]));
        ASSERT_NEAR(stored[k], want[k], 1e-3) << x << ", " << y;
      }
    }
  EXPECT_LT(worst, 1e-3);
  const auto bad = field.lookup(glm::vec3(std::numeric_limits<float>::quiet_NaN()));
  EXPECT_EQ(bad.status, QueryStatus::invalid);
}

TYPED_TEST(EnvParam, GridIsTexelCentred) {
  for (const TypeParam& p : Env<TypeParam>::params()) {
    SCOPED_TRACE(res(p));
    const auto e = p.extents();
    const glm::vec2 n(static_cast<float>(e[0]), static_cast<float>(e[1]));
    EXPECT_EQ(p.to_grid(glm::vec2(0.0f)), glm::vec2(-0.5f));
    EXPECT_EQ(p.to_grid(glm::vec2(1.0f)), n - 0.5f);
    for (std::uint32_t k = 0; k < std::max(e[0], e[1]); ++k) {
      const glm::vec2 g(static_cast<float>(std::min(k, e[0] - 1)), static_cast<float>(std::min(k, e[1] - 1)));
      const glm::vec2 c = p.from_grid(g);
      ASSERT_NEAR(c.x, (g.x + 0.5) / n.x, 1e-7);
      ASSERT_NEAR(c.y, (g.y + 0.5) / n.y, 1e-7);
      ASSERT_NEAR(p.to_grid(c).x, g.x, 2e-5);
      ASSERT_NEAR(p.to_grid(c).y, g.y, 2e-5);
    }
  }
}

// encode(decode(c)) = c at every texel centre of the valid domain (inside the disks for the
// sphere and paraboloid maps). Measured maximum error over the resolutions of Env<P>::params():
// 7.5e-8 (all six maps). Asserted: 3e-7.
TYPED_TEST(EnvParam, EncodeDecodeIsTheIdentityAtTexelCentres) {
  double worst = 0.0;
  for (const TypeParam& p : Env<TypeParam>::params()) {
    SCOPED_TRACE(res(p));
    const auto e = p.extents();
    int tested = 0;
    for (std::uint32_t y = 0; y < e[1]; ++y)
      for (std::uint32_t x = 0; x < e[0]; ++x) {
        const glm::vec2 c = p.from_grid(glm::vec2(static_cast<float>(x), static_cast<float>(y)));
        if (!Env<TypeParam>::in_map(glm::dvec2(c))) continue;
        ++tested;
        const glm::vec3 d = p.decode(c);
        ASSERT_NEAR(glm::length(glm::dvec3(d)), 1.0, 3e-7);
        const ls::Encoded<2> enc = p.encode(d);
        ASSERT_EQ(enc.status, QueryStatus::ok) << "texel " << x << ", " << y;
        const double err = std::max(std::abs(double(enc.coord.x) - c.x), std::abs(double(enc.coord.y) - c.y));
        worst = std::max(worst, err);
        ASSERT_LT(err, 3e-7) << "texel " << x << ", " << y << " c " << str(glm::dvec2(c));
      }
    EXPECT_GT(tested, 0);
  }
  std::printf("[ measured ] %s texel-centre coordinate round trip: max %.3g\n", Named<TypeParam>::name, worst);
}

// decode(encode(d)) = d for 100000 uniform random directions and the special ones (axes, cube
// edges and corners, seams, poles, singular points, grazing the equator). Measured: 6.8e-7 rad
// (CubeMap; 2.4e-7 to 4.8e-7 for the others), asserted 1e-6, except SphereMap within 1 rad of its
// singular point -Z, where float coordinates resolve a direction at angle a from -Z to about
// 2.4e-7 / a rad: measured max of error * a 3.5e-7, asserted error <= max(6e-7, 5e-7 / a) (at -Z
// itself exactly -Z comes back). Parabolic: directions with z < 0 are `outside` (checked in
// Parabolic.GrazingTheEquator).
TYPED_TEST(EnvParam, DecodeEncodeIsTheIdentityOnDirections) {
  using P = TypeParam;
  Rng rng(std::string("EnvParam.DecodeEncode.") + Named<P>::name);
  SCOPED_TRACE(lightslab::test::seed_trace());
  const P p = Env<P>::params().front();
  std::vector<glm::vec3> dirs = special_directions();
  for (int i = 0; i < 100000; ++i) dirs.push_back(glm::vec3(uniform_direction(rng)));
  double worst = 0.0, worst_scaled = 0.0;
  for (const glm::vec3& df : dirs) {
    const glm::dvec3 d = glm::normalize(glm::dvec3(df));
    const ls::Encoded<2> e = p.encode(df);
    ASSERT_TRUE(e.coord.x >= 0.0f && e.coord.x <= 1.0f && e.coord.y >= 0.0f && e.coord.y <= 1.0f) << str(d);
    if (!Env<P>::in_domain(glm::dvec3(df))) {
      ASSERT_EQ(e.status, QueryStatus::outside) << str(d);
      continue;
    }
    ASSERT_EQ(e.status, QueryStatus::ok) << str(d);
    const glm::dvec3 back(p.decode(e.coord));
    const double err = angle(back, d);
    if constexpr (std::same_as<P, ls::SphereMap>) {
      const double a = angle(d, {0, 0, -1});  // from the singular point
      if (a < 1.0) {
        worst_scaled = std::max(worst_scaled, err * a);
        ASSERT_LE(err, std::max(6e-7, 5e-7 / a)) << str(d) << " at " << a << " rad from -Z";
        continue;
      }
    }
    worst = std::max(worst, err);
    ASSERT_LE(err, 1e-6) << str(d);
  }
  std::printf("[ measured ] %s direction round trip: max %.3g rad", Named<P>::name, worst);
  if (worst_scaled > 0.0) std::printf(" (near -Z: max error * angle from -Z %.3g)", worst_scaled);
  std::printf("\n");
}

TYPED_TEST(EnvParam, EncodeIgnoresLength) {
  using P = TypeParam;
  Rng rng(std::string("EnvParam.EncodeIgnoresLength.") + Named<P>::name);
  SCOPED_TRACE(lightslab::test::seed_trace());
  const P p = Env<P>::params().front();
  for (int i = 0; i < 500; ++i) {
    const glm::vec3 d(uniform_direction(rng));
    const ls::Encoded<2> ref = p.encode(d);
    for (float s : {1e-30f, 0x1p-100f, 3.0f, 1e20f, 1e38f}) {
      const ls::Encoded<2> e = p.encode(d * s);
      ASSERT_EQ(e.status, ref.status) << s;
      ASSERT_NEAR(e.coord.x, ref.coord.x, 2e-6) << s;
      ASSERT_NEAR(e.coord.y, ref.coord.y, 2e-6) << s;
    }
  }
  // denormal and largest finite components
  const float tiny = std::numeric_limits<float>::denorm_min(), big = std::numeric_limits<float>::max();
  EXPECT_EQ(p.encode({tiny, 0.0f, 0.0f}).coord, p.encode({1.0f, 0.0f, 0.0f}).coord);
  EXPECT_EQ(p.encode({0.0f, -tiny, 0.0f}).coord, p.encode({0.0f, -1.0f, 0.0f}).coord);
  const ls::Encoded<2> huge = p.encode({big, big, big});
  const ls::Encoded<2> diag = p.encode({1.0f, 1.0f, 1.0f});
  EXPECT_EQ(huge.status, diag.status);
  EXPECT_NEAR(huge.coord.x, diag.coord.x, 1e-6);
  EXPECT_NEAR(huge.coord.y, diag.coord.y, 1e-6);
}

TYPED_TEST(EnvParam, InvalidDirectionsHaveNoCoordinates) {
  const TypeParam p = Env<TypeParam>::params().front();
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  for (const glm::vec3& d : {glm::vec3(0.0f), glm::vec3(-0.0f, 0.0f, -0.0f), glm::vec3(nan, 0.0f, 1.0f),
                             glm::vec3(0.0f, nan, 0.0f), glm::vec3(1.0f, 1.0f, nan), glm::vec3(nan),
                             glm::vec3(inf, 0.0f, 0.0f), glm::vec3(0.0f, -inf, 1.0f), glm::vec3(1.0f, 0.0f, -inf),
                             glm::vec3(inf, inf, inf), glm::vec3(inf, nan, 0.0f)}) {
    const ls::Encoded<2> e = p.encode(d);
    EXPECT_EQ(e.status, QueryStatus::invalid) << str(glm::dvec3(d));
    EXPECT_EQ(e.coord, glm::vec2(0.0f)) << str(glm::dvec3(d));
  }
  // decode and jacobian stay finite for any coordinates
  for (const glm::vec2& c : {glm::vec2(nan), glm::vec2(inf, -inf), glm::vec2(-3.0f, 7.0f), glm::vec2(1e30f, 0.5f)}) {
    const glm::vec3 d = p.decode(c);
    EXPECT_TRUE(std::isfinite(d.x) && std::isfinite(d.y) && std::isfinite(d.z));
    EXPECT_NEAR(glm::length(glm::dvec3(d)), 1.0, 1e-6);
    EXPECT_TRUE(std::isfinite(p.jacobian(c)));
  }
}

// Midpoint Riemann sum of jacobian over [0, 1]^2 on a grid of 1024 rows (and as many columns as
// the texture's aspect asks; cube cells never straddle faces). Measured relative errors: LatLong
// 4.4e-7, CubeMap 2.3e-7, Octahedral 1e-10 (smooth integrands); SphereMap 5.1e-5, Parabolic and
// DualParaboloid 2.6e-5 (cells cut by the disks' rims). Asserted: 2e-6 and 1e-4.
TYPED_TEST(EnvParam, JacobianIntegratesToTheSphere) {
  using P = TypeParam;
  const P p = Env<P>::params().front();
  const int rows = 1024;
  const int cols = rows * static_cast<int>(p.extents()[0] / p.extents()[1]);
  double sum = 0.0;
  for (int j = 0; j < rows; ++j) {
    double row = 0.0;
    for (int i = 0; i < cols; ++i)
      row += p.jacobian({static_cast<float>((i + 0.5) / cols), static_cast<float>((j + 0.5) / rows)});
    sum += row;
  }
  sum /= static_cast<double>(rows) * cols;
  const double rel = std::abs(sum / Env<P>::total() - 1.0);
  std::printf("[ measured ] %s jacobian integral %.9g, want %.9g: relative error %.3g\n", Named<P>::name, sum,
              Env<P>::total(), rel);
  const bool disk = std::same_as<P, ls::SphereMap> || std::same_as<P, ls::Parabolic> || std::same_as<P, ls::DualParaboloid>;
  EXPECT_LT(rel, disk ? 1e-4 : 2e-6);
}

// |dd/du x dd/dv| by central differences of decode (step 1e-3 in u and v) at 2000 random smooth
// interior points (away from poles, rims, face edges and the octahedral kinks). Measured worst
// relative difference: 1.2e-4 (CubeMap; 5e-5 to 9e-5 for the others: truncation, O(h^2), and the
// float rounding of decode / h). Asserted: 1e-3.
TYPED_TEST(EnvParam, JacobianMatchesFiniteDifferences) {
  using P = TypeParam;
  Rng rng(std::string("EnvParam.JacobianFD.") + Named<P>::name);
  SCOPED_TRACE(lightslab::test::seed_trace());
  const P p = Env<P>::params().front();
  const double h = 1e-3;
  double worst = 0.0;
  int tested = 0;
  while (tested < 2000) {
    const glm::dvec2 c(rng.uniform(), rng.uniform());
    if (!Env<P>::smooth(c, 2 * h)) continue;
    const glm::vec2 cf(c);  // differences around the float point itself
    const glm::dvec2 cc(cf);
    const glm::dvec3 du = (decode_d(p, cc + glm::dvec2(h, 0)) - decode_d(p, cc - glm::dvec2(h, 0))) / (2 * h);
    const glm::dvec3 dv = (decode_d(p, cc + glm::dvec2(0, h)) - decode_d(p, cc - glm::dvec2(0, h))) / (2 * h);
    const double fd = glm::length(glm::cross(du, dv));
    const double j = p.jacobian(cf);
    const double rel = std::abs(j / fd - 1.0);
    worst = std::max(worst, rel);
    ASSERT_LT(rel, 1e-3) << "at " << str(cc) << ": jacobian " << j << ", finite differences " << fd;
    ++tested;
  }
  std::printf("[ measured ] %s jacobian vs finite differences: max relative %.3g\n", Named<P>::name, worst);
}

// remap_texel: for every border texel and each of its out-of-grid neighbours (8-neighbourhood),
// the remapped texel's centre is where the map's geometry puts the neighbour (Env<P>::beyond),
// within 1.5 texel widths (the largest angle from the border texel to its in-grid 4-neighbours on
// the same face). Measured worst (angle / texel width): LatLong 3e-6 for even widths (exact up to
// float), 0.048 for the odd width 33 (half a texel of longitude at the pole rows); Octahedral
// 1.4e-6 against the reflected extension (exact) and 0.72 against the map-independent geodesic
// step where it applies; CubeMap 0.48 (out-of-strip texels; every face's border in
// CubeMap.RemapFaceTexelContinuesAcrossEdges). The clamping maps clamp.
TYPED_TEST(EnvParam, RemapTexelContinuesAcrossSeams) {
  using P = TypeParam;
  for (const P& p : Env<P>::params()) {
    SCOPED_TRACE(res(p));
    const int w = static_cast<int>(p.extents()[0]), h = static_cast<int>(p.extents()[1]);
    auto centre = [&](glm::ivec2 t) { return glm::dvec3(p.decode(p.from_grid(glm::vec2(t)))); };
    // in-grid texels come back unchanged
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) ASSERT_EQ(p.remap_texel({x, y}), glm::ivec2(x, y));
    double worst = 0.0, worst_geodesic = 0.0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (x != 0 && y != 0 && x != w - 1 && y != h - 1) continue;
        const glm::ivec2 b(x, y);
        for (int oy = -1; oy <= 1; ++oy)
          for (int ox = -1; ox <= 1; ++ox) {
            const glm::ivec2 o = b + glm::ivec2(ox, oy);
            if (o.x >= 0 && o.x < w && o.y >= 0 && o.y < h) continue;
            const glm::ivec2 r = p.remap_texel(o);
            ASSERT_TRUE(r.x >= 0 && r.x < w && r.y >= 0 && r.y < h) << o.x << ", " << o.y;
            if constexpr (!P::wraps) {
              ASSERT_EQ(r, glm::clamp(o, glm::ivec2(0), glm::ivec2(w - 1, h - 1)));
            } else {
              if (w < 3 || h < 3) continue;  // the references need an inward neighbour
              double step = 0.0;
              for (const glm::ivec2 n : {b + glm::ivec2(1, 0), b - glm::ivec2(1, 0), b + glm::ivec2(0, 1), b - glm::ivec2(0, 1)})
                if (n.x >= 0 && n.x < w && n.y >= 0 && n.y < h && Env<P>::same_patch(p, b, n))
                  step = std::max(step, angle(centre(b), centre(n)));
              const double err = angle(centre(r), beyond_of(p, b, o));
              worst = std::max(worst, err / step);
              if constexpr (requires(glm::dvec3 g) { Env<P>::geodesic(p, b, o, g); }) {
                glm::dvec3 g;
                if (Env<P>::geodesic(p, b, o, g)) {
                  const double eg = angle(centre(r), g);
                  worst_geodesic = std::max(worst_geodesic, eg / step);
                  ASSERT_LE(eg, 1.5 * step) << "geodesic: border texel " << x << ", " << y << " neighbour " << o.x
                                            << ", " << o.y << " remapped to " << r.x << ", " << r.y;
                }
              }
              ASSERT_LE(err, 1.5 * step) << "border texel " << x << ", " << y << " neighbour " << o.x << ", " << o.y
                                         << " remapped to " << r.x << ", " << r.y;
            }
          }
      }
    if constexpr (P::wraps) {
      std::printf("[ measured ] %s %s remap: max %.3g texel widths", Named<P>::name, res(p).c_str(), worst);
      if (worst_geodesic > 0.0) std::printf(" (geodesic reference: %.3g)", worst_geodesic);
      std::printf("\n");
    }
  }
}

// ============================================================================= LatLong

TEST(LatLong, Axes) {
  const ls::LatLong p(64, 32);
  auto expect = [&](glm::vec3 d, float u, float v) {
    const auto e = p.encode(d);
    EXPECT_EQ(e.status, QueryStatus::ok);
    EXPECT_NEAR(e.coord.x, u, 1e-7) << str(glm::dvec3(d));
    EXPECT_NEAR(e.coord.y, v, 1e-7) << str(glm::dvec3(d));
  };
  expect({0, 0, -1}, 0.5f, 0.5f);   // the centre looks along -Z
  expect({1, 0, 0}, 0.75f, 0.5f);   // +X to the right
  expect({-1, 0, 0}, 0.25f, 0.5f);
  expect({0, 0, 1}, 1.0f, 0.5f);    // the seam (x = +0)
  expect({-0.0f, 0, 1}, 0.0f, 0.5f);  // the seam (x = -0)
  EXPECT_NEAR(p.encode({0, 1, 0}).coord.y, 0.0f, 1e-7);  // row 0 is +Y
  EXPECT_NEAR(p.encode({0, -1, 0}).coord.y, 1.0f, 1e-7);
  EXPECT_NEAR(p.encode({1, 1, 0}).coord.y, 0.25f, 1e-7);
}

TEST(LatLong, SeamAndPolesAreContinuous) {
  const ls::LatLong p(64, 32);
  double seam = 0.0, poles = 0.0;
  for (float v = 0.0f; v <= 1.0f; v += 1.0f / 64.0f) seam = std::max(seam, angle(glm::dvec3(p.decode({0.0f, v})), glm::dvec3(p.decode({1.0f, v}))));
  for (float u = 0.0f; u <= 1.0f; u += 1.0f / 64.0f) {
    poles = std::max(poles, angle(glm::dvec3(p.decode({u, 0.0f})), {0, 1, 0}));
    poles = std::max(poles, angle(glm::dvec3(p.decode({u, 1.0f})), {0, -1, 0}));
  }
  EXPECT_TRUE(lightslab::test::within_bound("lat-long wrap seam: u = 0 against u = 1 (rad)", seam, 1e-6));
  EXPECT_TRUE(lightslab::test::within_bound("lat-long poles: every u of v = 0 and 1 against +-Y (rad)", poles, 1e-7));
  // u is periodic in decode, v clamped
  EXPECT_LT(angle(glm::dvec3(p.decode({1.25f, 0.5f})), glm::dvec3(p.decode({0.25f, 0.5f}))), 1e-6);
  EXPECT_LT(angle(glm::dvec3(p.decode({0.3f, -0.5f})), {0, 1, 0}), 1e-7);
}

TEST(LatLong, JacobianClosedForm) {
  const ls::LatLong p(8, 4);
  for (float v : {0.0f, 0.1f, 0.5f, 0.9f, 1.0f})
    EXPECT_NEAR(p.jacobian({0.3f, v}), 2 * pi * pi * std::sin(pi * v), 1e-5);
}

TEST(LatLong, RemapTexel) {
  const ls::LatLong p(8, 4);
  EXPECT_EQ(p.remap_texel({-1, 2}), glm::ivec2(7, 2));
  EXPECT_EQ(p.remap_texel({8, 2}), glm::ivec2(0, 2));
  EXPECT_EQ(p.remap_texel({1, -1}), glm::ivec2(5, 0));
  EXPECT_EQ(p.remap_texel({6, 4}), glm::ivec2(2, 3));
  EXPECT_EQ(p.remap_texel({-1, -1}), glm::ivec2(3, 0));
  EXPECT_EQ(p.remap_texel({8, 4}), glm::ivec2(4, 3));
}

TEST(LatLong, ConstructorChecksResolution) {
  // the four maps whose sides are free share the check; each names itself and the extents
  const auto check = [](auto make, const char* name) {
    SCOPED_TRACE(name);
    EXPECT_THROW(make(0, 4), ls::Error);
    EXPECT_THROW(make(4, 0), ls::Error);
    EXPECT_THROW(make((1u << 24) + 1, 4), ls::Error);
    EXPECT_THROW(make(4, (1u << 24) + 1), ls::Error);
    EXPECT_NO_THROW(make(1, 1));
    EXPECT_NO_THROW(make(5, 7));  // any ratio
    EXPECT_NO_THROW(make(1u << 24, 1));
    try {
      make(0, 4);
      ADD_FAILURE() << "no exception";
    } catch (const ls::Error& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("lightslab::") + name + ":"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("0 x 4"), std::string::npos) << e.what();
    }
  };
  check([](std::uint32_t w, std::uint32_t h) { return ls::LatLong(w, h); }, "LatLong");
  check([](std::uint32_t w, std::uint32_t h) { return ls::Octahedral(w, h); }, "Octahedral");
  check([](std::uint32_t w, std::uint32_t h) { return ls::Parabolic(w, h); }, "Parabolic");
  check([](std::uint32_t w, std::uint32_t h) { return ls::SphereMap(w, h); }, "SphereMap");
}

// ============================================================================= SphereMap

TEST(SphereMap, Axes) {
  const ls::SphereMap p(64, 64);
  const float r = 0.5f / std::sqrt(2.0f);  // the equator's radius
  auto expect = [&](glm::vec3 d, float u, float v) {
    const auto e = p.encode(d);
    EXPECT_EQ(e.status, QueryStatus::ok);
    EXPECT_NEAR(e.coord.x, u, 1e-7) << str(glm::dvec3(d));
    EXPECT_NEAR(e.coord.y, v, 1e-7) << str(glm::dvec3(d));
  };
  expect({0, 0, 1}, 0.5f, 0.5f);       // towards the viewer: the centre
  expect({1, 0, 0}, 0.5f + r, 0.5f);   // +X to the right
  expect({0, 1, 0}, 0.5f, 0.5f - r);   // +Y up (row 0 is the top)
  expect({0, -1, 0}, 0.5f, 0.5f + r);
  expect({0, 0, -1}, 1.0f, 0.5f);      // the singular point: the rim point h = +X
}

TEST(SphereMap, SingularPoint) {
  const ls::SphereMap p(64, 64);
  // -Z itself: a rim point that decodes to -Z exactly
  const auto e = p.encode({0, 0, -1});
  EXPECT_EQ(glm::dvec3(p.decode(e.coord)), glm::dvec3(0, 0, -1));
  // every rim point and every point outside the disk decodes to -Z
  double rim_worst = 0.0;
  for (int k = 0; k < 64; ++k) {
    const double a = 2 * pi * k / 64;
    const glm::vec2 rim(0.5 + 0.5 * std::cos(a), 0.5 + 0.5 * std::sin(a));
    rim_worst = std::max(rim_worst, angle(glm::dvec3(p.decode(rim)), {0, 0, -1}));
    EXPECT_EQ(glm::dvec3(p.decode(glm::vec2(0.5 + 0.6 * std::cos(a), 0.5 + 0.6 * std::sin(a)))), glm::dvec3(0, 0, -1));
  }
  EXPECT_EQ(glm::dvec3(p.decode({0.0f, 0.0f})), glm::dvec3(0, 0, -1));
  EXPECT_EQ(p.jacobian({0.0f, 0.0f}), 0.0f);
  EXPECT_EQ(p.jacobian({0.5f, 0.5f}), 16.0f);
  // near -Z the azimuth survives however small (x, y) is
  for (float e2 : {1e-30f, 1e-12f, 1e-6f}) {
    const auto c = p.encode({e2, -e2, -1.0f}).coord;
    EXPECT_NEAR(c.x, 0.5 + 0.5 / std::sqrt(2.0), 1e-6) << e2;
    EXPECT_NEAR(c.y, 0.5 + 0.5 / std::sqrt(2.0), 1e-6) << e2;
  }
  // decode(encode(d)) near -Z: within 3e-7 / a of d at angle a (see the typed test), and within
  // 2e-3 rad at 1e-7 rad from -Z
  double near_singular = 0.0;
  for (float e2 : {1e-7f, 1e-5f}) {
    const glm::dvec3 d = glm::normalize(glm::dvec3(e2, 0, -1));
    near_singular = std::max(near_singular, angle(glm::dvec3(p.decode(p.encode(glm::vec3(d)).coord)), d));
  }
  // float rim points lie within 1e-7 of the circle
  EXPECT_TRUE(lightslab::test::within_bound("sphere map, the singular direction -Z: rim points decoded (rad)", rim_worst, 1e-3));
  EXPECT_TRUE(lightslab::test::within_bound("sphere map, 1e-7 and 1e-5 rad from -Z: round trip (rad)", near_singular, 2e-3));
}

TEST(SphereMap, ConstructorChecksResolution) {
  EXPECT_THROW(ls::SphereMap(0, 4), ls::Error);
  EXPECT_THROW(ls::SphereMap(4, 0), ls::Error);
  EXPECT_THROW(ls::SphereMap(4, (1u << 24) + 1), ls::Error);
  EXPECT_NO_THROW(ls::SphereMap(1, 1));
}

// ============================================================================= Parabolic

TEST(Parabolic, Axes) {
  const ls::Parabolic p(64, 64);
  auto expect = [&](glm::vec3 d, float u, float v, QueryStatus s = QueryStatus::ok) {
    const auto e = p.encode(d);
    EXPECT_EQ(e.status, s) << str(glm::dvec3(d));
    EXPECT_NEAR(e.coord.x, u, 1e-7) << str(glm::dvec3(d));
    EXPECT_NEAR(e.coord.y, v, 1e-7) << str(glm::dvec3(d));
  };
  expect({0, 0, 1}, 0.5f, 0.5f);
  expect({1, 0, 0}, 1.0f, 0.5f);  // +X to the right, on the rim
  expect({0, 1, 0}, 0.5f, 0.0f);  // +Y at the top
  expect({-1, 0, 0}, 0.0f, 0.5f);
  expect({1, 0, 1}, 0.5f + 0.5f * (std::sqrt(2.0f) - 1.0f), 0.5f);  // 45 degrees: |p| = tan(22.5)
  expect({0, 0, -1}, 1.0f, 0.5f, QueryStatus::outside);               // no azimuth: rim point (1, 0.5)
  expect({0, 2, -1}, 0.5f, 0.0f, QueryStatus::outside);               // the equator point of its azimuth
}

TEST(Parabolic, GrazingTheEquator) {
  const ls::Parabolic p(64, 64);
  double worst = 0.0;
  for (int k = 0; k < 32; ++k) {
    const float a = static_cast<float>(2 * pi * k / 32);
    const glm::dvec3 eq(std::cos(a), std::sin(a), 0.0);
    for (float z : {1e-7f, 0.0f, -0.0f, -1e-7f, -0.5f, -1.0f + 1e-3f}) {
      const glm::vec3 d(std::cos(a), std::sin(a), z);
      const auto e = p.encode(d);
      EXPECT_EQ(e.status, z < 0.0f ? QueryStatus::outside : QueryStatus::ok) << z;
      EXPECT_TRUE(std::isfinite(e.coord.x) && std::isfinite(e.coord.y));
      const glm::dvec3 back(p.decode(e.coord));
      // outside: the nearest direction of the domain
      worst = std::max(worst, z >= 0.0f ? angle(back, glm::normalize(glm::dvec3(d))) : angle(back, eq));
    }
  }
  EXPECT_TRUE(lightslab::test::within_bound(
      "parabolic map at its equator (z = +-1e-7, +-0): round trip, or the nearest rim direction (rad)", worst, 3e-7));
  // outside the disk: the nearest rim point's direction, on the equator
  EXPECT_LT(angle(glm::dvec3(p.decode({0.0f, 0.0f})), glm::normalize(glm::dvec3(-1, 1, 0))), 1e-6);
  EXPECT_EQ(p.jacobian({0.0f, 0.0f}), 0.0f);
  EXPECT_EQ(p.jacobian({0.5f, 0.5f}), 16.0f);
  EXPECT_EQ(p.jacobian({1.0f, 0.5f}), 4.0f);
}

TEST(Parabolic, ConstructorChecksResolution) {
  EXPECT_THROW(ls::Parabolic(0, 0), ls::Error);
  EXPECT_THROW(ls::Parabolic(3, 0), ls::Error);
  EXPECT_NO_THROW(ls::Parabolic(1, 1));
}

// ============================================================================= DualParaboloid

TEST(DualParaboloid, LayoutAndMirroredRims) {
  const ls::DualParaboloid p(128, 64);
  EXPECT_NEAR(p.encode({0, 0, 1}).coord.x, 0.25f, 1e-7);
  EXPECT_NEAR(p.encode({0, 0, -1}).coord.x, 0.75f, 1e-7);
  EXPECT_NEAR(p.encode({0, 0, -1}).coord.y, 0.5f, 1e-7);
  EXPECT_NEAR(p.encode({0, 1, 0}).coord.y, 0.0f, 1e-7);  // +Y at the top of the front disk
  EXPECT_NEAR(p.encode({0, 1, -1e-7f}).coord.y, 0.0f, 1e-6);  // and of the back disk
  // the equator: (u, v) on the front rim, (1 - u, v) on the back rim
  double rims = 0.0;
  for (int k = 0; k < 64; ++k) {
    const float a = static_cast<float>(2 * pi * (k + 0.5) / 64);
    const glm::vec3 front(std::cos(a), std::sin(a), 0.0f), back(std::cos(a), std::sin(a), -1e-7f);
    const auto ef = p.encode(front), eb = p.encode(back);
    EXPECT_LT(ef.coord.x, 0.5f);
    EXPECT_GE(eb.coord.x, 0.5f);
    EXPECT_NEAR(ef.coord.x, 1.0f - eb.coord.x, 1e-6) << a;
    EXPECT_NEAR(ef.coord.y, eb.coord.y, 1e-6) << a;
    // the two rim points decode to the same direction
    rims = std::max(rims, angle(glm::dvec3(p.decode(ef.coord)), glm::dvec3(p.decode({1.0f - ef.coord.x, ef.coord.y}))));
  }
  EXPECT_TRUE(lightslab::test::within_bound("dual paraboloid equator: the two rims' points decoded (rad)", rims, 1e-6));
  // the disks touch at (0.5, 0.5): +X in both
  EXPECT_LT(angle(glm::dvec3(p.decode({0.5f, 0.5f})), {1, 0, 0}), 1e-7);
  EXPECT_LT(angle(glm::dvec3(p.decode({0.4999999f, 0.5f})), {1, 0, 0}), 1e-6);
  const auto px = p.encode({1, 0, 0});
  EXPECT_LT(px.coord.x, 0.5f);  // z = 0: the front disk, its u kept in the front half
  EXPECT_LT(angle(glm::dvec3(p.decode(px.coord)), {1, 0, 0}), 1e-6);
  // outside the disks: the nearest rim direction of that half
  EXPECT_LT(angle(glm::dvec3(p.decode({0.0f, 0.0f})), glm::normalize(glm::dvec3(-1, 1, 0))), 1e-6);
  EXPECT_LT(angle(glm::dvec3(p.decode({1.0f, 1.0f})), glm::normalize(glm::dvec3(-1, -1, 0))), 1e-6);
  EXPECT_EQ(p.jacobian({0.25f, 0.5f}), 32.0f);
  EXPECT_EQ(p.jacobian({0.75f, 0.5f}), 32.0f);
  EXPECT_EQ(p.jacobian({0.5f, 0.0f}), 0.0f);
}

TEST(DualParaboloid, ConstructorChecksLayout) {
  EXPECT_THROW(ls::DualParaboloid(0, 0), ls::Error);
  EXPECT_THROW(ls::DualParaboloid(64, 64), ls::Error);
  EXPECT_THROW(ls::DualParaboloid(129, 64), ls::Error);
  EXPECT_THROW(ls::DualParaboloid(2u << 23, 1u << 23 << 1), ls::Error);
  EXPECT_NO_THROW(ls::DualParaboloid(2, 1));
  try {
    ls::DualParaboloid(64, 64);
  } catch (const ls::Error& e) {
    EXPECT_NE(std::string(e.what()).find("2 * height"), std::string::npos) << e.what();
  }
}

// ============================================================================= CubeMap

TEST(CubeMap, FacesFollowTheOpenGLTable) {
  const ls::CubeMap p(6 * 32, 32);
  Rng rng("CubeMap.FacesFollowTheOpenGLTable");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int f = 0; f < 6; ++f) {
    // face centres
    const auto c = p.encode(glm::vec3(gl_faces[static_cast<std::size_t>(f)].a));
    EXPECT_NEAR(c.coord.x, (f + 0.5) / 6, 1e-7) << f;
    EXPECT_NEAR(c.coord.y, 0.5, 1e-7) << f;
    // random points of the face: s = (sc + 1) / 2 along the strip, t = (tc + 1) / 2 downwards
    for (int i = 0; i < 200; ++i) {
      const double sc = rng.uniform(-0.999, 0.999), tc = rng.uniform(-0.999, 0.999);
      const TestFace& F = gl_faces[static_cast<std::size_t>(f)];
      const glm::dvec3 d = F.a + sc * F.s + tc * F.t;
      const auto e = p.encode(glm::vec3(d));
      ASSERT_EQ(e.status, QueryStatus::ok);
      ASSERT_NEAR(e.coord.x, (f + (sc + 1) / 2) / 6, 3e-7);
      ASSERT_NEAR(e.coord.y, (tc + 1) / 2, 3e-7);
      ASSERT_EQ(ls::CubeMap::face_of(e.coord.x), f);
    }
  }
  // a face's u never lands on the next face: d with s = 1 exactly
  for (int f = 0; f < 6; ++f) {
    const TestFace& F = gl_faces[static_cast<std::size_t>(f)];
    for (double tc : {-1.0, 0.0, 0.5, 1.0}) {
      const glm::dvec3 d = F.a + F.s + tc * F.t;
      const auto e = p.encode(glm::vec3(d));
      EXPECT_LT(angle(glm::dvec3(p.decode(e.coord)), glm::normalize(d)), 1e-6) << f << " " << tc;
    }
  }
}

// The face-local remap, for every face's border: each out-of-face neighbour goes to a texel of
// the face the table says, at the place the face plane continued puts it (measured: 0.48 texel
// widths at face size 32, 0.35 to 0.38 at 2 and 5; asserted 1.5).
TEST(CubeMap, RemapFaceTexelContinuesAcrossEdges) {
  for (int n : {1, 2, 5, 32}) {
    const ls::CubeMap p(6 * static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(n));
    double worst = 0.0;
    for (int f = 0; f < 6; ++f)
      for (int j = -1; j <= n; ++j)
        for (int i = -1; i <= n; ++i) {
          const glm::ivec2 r = p.remap_face_texel(f, {i, j});
          ASSERT_TRUE(r.x >= 0 && r.x < 6 * n && r.y >= 0 && r.y < n);
          const bool inside = i >= 0 && i < n && j >= 0 && j < n;
          if (inside) {
            ASSERT_EQ(r, glm::ivec2(f * n + i, j));
            continue;
          }
          ASSERT_NE(r.x / n, f) << "face " << f << " texel " << i << ", " << j;
          const glm::dvec3 want = cube_face_point(f, {i, j}, n);
          const glm::dvec3 got(p.decode(p.from_grid(glm::vec2(r))));
          const double step = angle(cube_face_point(f, {0, 0}, n), cube_face_point(f, {n > 1 ? 1 : 0, 0}, n));
          const double err = angle(got, want);
          if (n > 1) worst = std::max(worst, err / step);
          // n = 1: the whole face is one texel, the neighbour is the adjacent face's centre
          ASSERT_LE(err, n > 1 ? 1.5 * step : pi / 2 + 1e-6) << "face " << f << " texel " << i << ", " << j;
        }
    if (n > 1) std::printf("[ measured ] CubeMap face size %d face remap: max %.3g texel widths\n", n, worst);
  }
  // the table's corners of the file comment, spot-checked: +X's right edge is -Z's left edge
  const ls::CubeMap p(6 * 4, 4);
  EXPECT_EQ(p.remap_face_texel(0, {4, 1}), glm::ivec2(5 * 4 + 0, 1));
  EXPECT_EQ(p.remap_face_texel(2, {-1, 1}), glm::ivec2(1 * 4 + 1, 0));  // +Y left -> -X (j, 0)
  EXPECT_EQ(p.remap_face_texel(0, {4, 4}), glm::ivec2(5 * 4 + 0, 3));   // a corner: across the i edge
  // strip-level: out-of-strip texels go through their column's face
  EXPECT_EQ(p.remap_texel({-1, 2}), p.remap_face_texel(0, {-1, 2}));
  EXPECT_EQ(p.remap_texel({24, 2}), p.remap_face_texel(5, {4, 2}));
  EXPECT_EQ(p.remap_texel({9, -1}), p.remap_face_texel(2, {1, -1}));
}

TEST(CubeMap, EdgesAreContinuous) {
  // each face edge, decoded, is the neighbour face's edge where the remap table says
  const int n = 16;
  const ls::CubeMap p(6 * n, n);
  double worst = 0.0;
  for (int f = 0; f < 6; ++f)
    for (int k = 0; k < n; ++k)
      for (const glm::ivec2 out : {glm::ivec2(-1, k), glm::ivec2(n, k), glm::ivec2(k, -1), glm::ivec2(k, n)}) {
        const glm::ivec2 in = glm::clamp(out, glm::ivec2(0), glm::ivec2(n - 1));
        // the point of the edge between the border texel and its out-of-face neighbour
        const glm::vec2 a = p.from_grid(glm::vec2(in + glm::ivec2(f * n, 0)));
        const glm::vec2 b = p.from_grid(glm::vec2(p.remap_face_texel(f, out)));
        const glm::dvec3 da(p.decode(a)), db(p.decode(b));
        // adjacent texel centres across an edge: about one texel apart (2 / n at the face centre,
        // less at the edges)
        EXPECT_LT(angle(da, db), 2.0 / n) << f << " " << out.x << ", " << out.y;
        worst = std::max(worst, angle(da, db) * n / 2.0);
      }
  EXPECT_TRUE(lightslab::test::within_bound(
      "cube map edges: texel centres across each face edge, apart in texel widths at the face centre", worst, 1.0));
}

TEST(CubeMap, ConstructorChecksLayout) {
  EXPECT_THROW(ls::CubeMap(0, 0), ls::Error);
  EXPECT_THROW(ls::CubeMap(7, 1), ls::Error);
  EXPECT_THROW(ls::CubeMap(64, 64), ls::Error);
  EXPECT_THROW(ls::CubeMap(6u * 3000000u, 3000000u), ls::Error);
  EXPECT_NO_THROW(ls::CubeMap(6, 1));
  try {
    ls::CubeMap(7, 1);
  } catch (const ls::Error& e) {
    EXPECT_NE(std::string(e.what()).find("6 * height"), std::string::npos) << e.what();
  }
}

// ============================================================================= Octahedral

TEST(Octahedral, Axes) {
  const ls::Octahedral p(64, 64);
  auto expect = [&](glm::vec3 d, float u, float v) {
    const auto e = p.encode(d);
    EXPECT_EQ(e.status, QueryStatus::ok);
    EXPECT_NEAR(e.coord.x, u, 1e-7) << str(glm::dvec3(d));
    EXPECT_NEAR(e.coord.y, v, 1e-7) << str(glm::dvec3(d));
  };
  expect({0, 0, 1}, 0.5f, 0.5f);
  expect({1, 0, 0}, 1.0f, 0.5f);
  expect({-1, 0, 0}, 0.0f, 0.5f);
  expect({0, 1, 0}, 0.5f, 0.0f);  // +Y at the top
  expect({0, -1, 0}, 0.5f, 1.0f);
  expect({1, 1, 0}, 0.75f, 0.25f);  // on the diamond (the equator)
  expect({0, 0, -1}, 1.0f, 0.0f);   // a corner (sgn 0 = +1)
  for (const glm::vec2 corner : {glm::vec2(0, 0), glm::vec2(1, 0), glm::vec2(0, 1), glm::vec2(1, 1)})
    EXPECT_LT(angle(glm::dvec3(p.decode(corner)), {0, 0, -1}), 1e-7);
}

TEST(Octahedral, EdgesMeetThemselvesMirrored) {
  const ls::Octahedral p(64, 64);
  double mirrored_edges = 0.0;
  for (int k = 0; k <= 64; ++k) {
    const float t = static_cast<float>(k) / 64.0f;
    mirrored_edges = std::max({mirrored_edges, angle(glm::dvec3(p.decode({t, 0.0f})), glm::dvec3(p.decode({1.0f - t, 0.0f}))),
                               angle(glm::dvec3(p.decode({t, 1.0f})), glm::dvec3(p.decode({1.0f - t, 1.0f}))),
                               angle(glm::dvec3(p.decode({0.0f, t})), glm::dvec3(p.decode({0.0f, 1.0f - t}))),
                               angle(glm::dvec3(p.decode({1.0f, t})), glm::dvec3(p.decode({1.0f, 1.0f - t})))});
  }
  EXPECT_TRUE(lightslab::test::within_bound("octahedral map edges: each edge point against its mirror (rad)", mirrored_edges, 1e-7));
  // the remap is the exact mirror: texel centres onto texel centres
  EXPECT_EQ(p.remap_texel({-1, 5}), glm::ivec2(0, 58));
  EXPECT_EQ(p.remap_texel({64, 5}), glm::ivec2(63, 58));
  EXPECT_EQ(p.remap_texel({5, -1}), glm::ivec2(58, 0));
  EXPECT_EQ(p.remap_texel({5, 64}), glm::ivec2(58, 63));
  EXPECT_EQ(p.remap_texel({-1, -1}), glm::ivec2(63, 63));
  EXPECT_EQ(p.remap_texel({64, -1}), glm::ivec2(0, 63));
  // the point half a texel across an edge (continued by the mirror) is the mirrored texel's centre
  for (int y = 0; y < 64; ++y) {
    const glm::vec2 edge_point = p.from_grid({-0.5f, static_cast<float>(y)});  // on the edge u = 0
    const glm::dvec3 on_edge(p.decode(edge_point));
    const glm::dvec3 inner(p.decode(p.from_grid({0.0f, static_cast<float>(y)})));
    const glm::dvec3 mirrored(p.decode(p.from_grid(glm::vec2(p.remap_texel({-1, y})))));
    // both centres are at the same distance from the edge point
    EXPECT_NEAR(angle(on_edge, inner), angle(on_edge, mirrored), 1e-6) << y;
  }
}

TEST(Octahedral, ConstructorChecksResolution) {
  EXPECT_THROW(ls::Octahedral(0, 1), ls::Error);
  EXPECT_THROW(ls::Octahedral(1, 0), ls::Error);
  EXPECT_NO_THROW(ls::Octahedral(1, 1));
}
