// SPDX-License-Identifier: MIT
// Reconstruction across a parameterization's seams (backend/seam.hpp), with a torus: a
// texel-centred [0,1]^2 whose both dimensions wrap around. Bilinear lookups near and across the
// seams must blend the texels that are neighbours on the torus, equal the plain bilinear
// interpolation of the periodic extension, and agree with LinearSampler away from the seams.
#include <gtest/gtest.h>

#include <cmath>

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
