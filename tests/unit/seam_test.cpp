// SPDX-License-Identifier: MIT
// Reconstruction across a parameterization's seams (backend/seam.hpp), with a torus: a
// texel-centred [0,1]^2 whose both dimensions wrap around. Bilinear lookups near and across the
// seams must blend the texels that are neighbours on the torus, equal the plain bilinear
// interpolation of the periodic extension, and agree with LinearSampler away from the seams.
#include <gtest/gtest.h>

#include <cmath>

#include <glm/geometric.hpp>

#include <lightslab/field/light_field.hpp>
#include <lightslab/sample/rgb.hpp>

#include "random.hpp"

namespace ls = lightslab;

namespace {

class Torus {
 public:
  static constexpr std::size_t rank = 2;
  using query_type = glm::vec2;
  using coord_type = glm::vec2;
  Torus(std::uint32_t w, std::uint32_t h) : n_{w, h} {}
  ls::Extents<2> extents() const noexcept { return n_; }
  ls::Encoded<2> encode(const glm::vec2& q) const noexcept {
    ls::Encoded<2> e;
    if (!std::isfinite(q.x) || !std::isfinite(q.y)) return e;
    e.coord = {q.x - std::floor(q.x), q.y - std::floor(q.y)};
    e.status = ls::QueryStatus::ok;
    return e;
  }
  glm::vec2 decode(const glm::vec2& c) const noexcept { return c; }
  glm::vec2 to_grid(const glm::vec2& c) const noexcept {
    return {c.x * static_cast<float>(n_[0]) - 0.5f, c.y * static_cast<float>(n_[1]) - 0.5f};
  }
  glm::vec2 from_grid(const glm::vec2& g) const noexcept {
    return {(g.x + 0.5f) / static_cast<float>(n_[0]), (g.y + 0.5f) / static_cast<float>(n_[1])};
  }
  float jacobian(const glm::vec2&) const noexcept { return 1.0f; }
  glm::ivec2 remap_texel(glm::ivec2 t) const noexcept {
    const int w = static_cast<int>(n_[0]), h = static_cast<int>(n_[1]);
    return {(t.x % w + w) % w, (t.y % h + h) % h};
  }

 private:
  ls::Extents<2> n_;
};

using Field = ls::LightField<ls::Rgb<float>, Torus, ls::Cpu<>>;

float value(int x, int y) { return static_cast<float>(x * 7 + y * 131 % 97) + 0.25f * static_cast<float>(y); }

}  // namespace

static_assert(ls::SeamAware<Torus>);
static_assert(ls::Parameterization<Torus>);

TEST(Seams, BilinearAcrossTheSeamsBlendsTheWrappedNeighbours) {
  const std::uint32_t w = 9, h = 5;
  Field f(Torus(w, h));
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x) {
      const float v = value(static_cast<int>(x), static_cast<int>(y));
      f.set({x, y}, ls::Rgb<float>{v, -v, 1.0f});
    }
  auto periodic = [&](int x, int y) {
    return value(((x % int(w)) + int(w)) % int(w), ((y % int(h)) + int(h)) % int(h));
  };
  ls::test::Rng rng("seams");
  SCOPED_TRACE(ls::test::seed_trace());
  for (int i = 0; i < 2000; ++i) {
    // Grid positions in [-1, n]: every footprint, across both seams included.
    const float gx = static_cast<float>(rng.uniform(-1.0, w)), gy = static_cast<float>(rng.uniform(-1.0, h));
    const glm::vec2 c = f.param().from_grid({gx, gy});
    const float x0 = std::floor(gx), y0 = std::floor(gy), fx = gx - x0, fy = gy - y0;
    const int ix = static_cast<int>(x0), iy = static_cast<int>(y0);
    const float want = (1 - fy) * ((1 - fx) * periodic(ix, iy) + fx * periodic(ix + 1, iy)) +
                       fy * ((1 - fx) * periodic(ix, iy + 1) + fx * periodic(ix + 1, iy + 1));
    const glm::vec3 got = f.at_coord(c);
    EXPECT_NEAR(got.x, want, 1e-3f * (1.0f + std::abs(want))) << gx << " " << gy;
    EXPECT_NEAR(got.y, -want, 1e-3f * (1.0f + std::abs(want)));
  }
  // Exactly half-way across the u seam: the mean of the last and the first texel of the row.
  const glm::vec3 mid = f.at_coord({0.0f, f.param().from_grid({0.0f, 2.0f}).y});
  EXPECT_FLOAT_EQ(mid.x, 0.5f * (value(int(w) - 1, 2) + value(0, 2)));
}

TEST(Seams, NearestAcrossTheSeamReturnsTheWrappedTexel) {
  const std::uint32_t w = 6, h = 4;
  Field f(Torus(w, h));
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x) f.set({x, y}, ls::Rgb<float>{float(x), float(y), 0.0f});
  // Just left of u = 0 the nearest texel centre is the last one of the row (x = w - 1).
  const auto l = f.nearest_sample(glm::vec2(-0.01f / float(w), 0.6f));
  EXPECT_EQ(l.status, ls::QueryStatus::ok);  // encode wrapped it to u = 0.998
  EXPECT_EQ(l.value.r, float(w - 1));
  const glm::vec3 edge = f.at_coord({0.0f, 0.6f}, ls::Nearest{});
  EXPECT_TRUE(edge.x == 0.0f || edge.x == float(w - 1));  // the seam itself: either neighbour
  const glm::vec3 across = f.at_coord({-0.4f / float(w), 0.6f}, ls::Nearest{});
  EXPECT_EQ(across.x, float(w - 1));
}

TEST(Seams, NaNAndFarPositionsStayInTheGrid) {
  Field f(Torus(3, 3));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const glm::vec3 a = f.at_coord({nan, nan});
  EXPECT_TRUE(std::isfinite(a.x));
  const glm::vec3 b = f.at_coord({-100.0f, 100.0f});
  EXPECT_TRUE(std::isfinite(b.x));
}

#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>

#include "support/measure.hpp"

namespace {

/// A smooth function of direction: looked up through a map, it must stay smooth across every
/// seam, so the error of bilinear filtering is bounded by the texel size everywhere.
glm::vec3 smooth(const glm::vec3& d) { return {0.5f + 0.5f * d.x, 0.5f + 0.5f * d.y * d.z, 0.5f + 0.3f * d.z}; }

/// The same map with its seams hidden from the sampler: clamp-to-edge filtering.
template <class P>
struct NoSeams {
  static constexpr std::size_t rank = 2;
  using query_type = typename P::query_type;
  using coord_type = typename P::coord_type;
  P p;
  ls::Extents<2> extents() const noexcept { return p.extents(); }
  ls::Encoded<2> encode(const query_type& q) const noexcept { return p.encode(q); }
  query_type decode(const coord_type& c) const noexcept { return p.decode(c); }
  coord_type to_grid(const coord_type& c) const noexcept { return p.to_grid(c); }
  coord_type from_grid(const coord_type& g) const noexcept { return p.from_grid(g); }
  float jacobian(const coord_type& c) const noexcept { return p.jacobian(c); }
};

template <class P>
double worst_filtered_error(const P& param) {
  ls::LightField<ls::Rgb<float>, P, ls::Cpu<>> f(param);
  f.fill(smooth, ls::Serial{});
  ls::test::Rng rng("seam-maps");
  double worst = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const glm::vec3 d = glm::normalize(glm::vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)));
    const auto l = f.lookup(d);
    worst = std::max(worst, double(glm::length(l.value - smooth(d))));
  }
  return worst;
}

}  // namespace

TEST(Seams, SmoothFunctionsStaySmoothAcrossEveryMapsSeams) {
  // Without seam handling a lookup near a seam clamps to the edge or, in the cube strip, blends
  // texels of unrelated faces; with it the error is that of bilinear interpolation everywhere.
  const double ll = worst_filtered_error(ls::LatLong(64, 32));
  const double oct = worst_filtered_error(ls::Octahedral(48, 48));
  const double cube = worst_filtered_error(ls::CubeMap(6 * 24, 24));
  const double ll0 = worst_filtered_error(NoSeams<ls::LatLong>{ls::LatLong(64, 32)});
  const double oct0 = worst_filtered_error(NoSeams<ls::Octahedral>{ls::Octahedral(48, 48)});
  const double cube0 = worst_filtered_error(NoSeams<ls::CubeMap>{ls::CubeMap(6 * 24, 24)});
  std::printf("worst filtered error with seams / clamped: lat-long %.4f / %.4f, octahedral %.4f / %.4f, cube %.4f / %.4f\n",
              ll, ll0, oct, oct0, cube, cube0);
  EXPECT_TRUE(lightslab::test::within_bound("bilinear lookups across the lat-long seam and poles: worst error", ll, 0.02));
  EXPECT_TRUE(lightslab::test::within_bound("bilinear lookups across the octahedral edges: worst error", oct, 0.02));
  EXPECT_TRUE(lightslab::test::within_bound("bilinear lookups across the cube map's face edges: worst error", cube, 0.02));
  static_assert(!ls::SeamAware<NoSeams<ls::LatLong>>);
  EXPECT_GT(ll0, 3.0 * ll);
  EXPECT_GT(cube0, 3.0 * cube);
}
