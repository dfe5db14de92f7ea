// SPDX-License-Identifier: MIT
// Baking geometry fields: samples equal the traced lines, quadrilinear queries converge to the
// sphere's analytic refraction as the resolution grows, parts are bit-identical to one bake (also
// baked into held fields, bake_into), cancellation, progress, statistics, reflection codes and six-slab sets.
#include <gtest/gtest.h>

#include <bit>

#include <atomic>
#include <cmath>
#include <cstring>
#include <random>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include <lightslab/bake/bake.hpp>
#include <lightslab/field/slab_set.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/parabolic.hpp>
#include <lightslab/param/sphere_map.hpp>
#include <lightslab/param/slab_fit.hpp>

namespace ls = lightslab;

namespace {

using DirCode = ls::Covered<ls::Direction3<float>>;

double angle_between(const glm::vec3& a, const glm::vec3& b) {
  const glm::dvec3 x = glm::normalize(glm::dvec3(a)), y = glm::normalize(glm::dvec3(b));
  return std::atan2(glm::length(glm::cross(x, y)), glm::dot(x, y));
}

glm::dvec3 refract(const glm::dvec3& d, const glm::dvec3& n, double eta) {  // n faces against d
  const double ci = -glm::dot(d, n);
  const double s2 = eta * eta * (1.0 - ci * ci);
  return eta * d + (eta * ci - std::sqrt(1.0 - s2)) * n;
}

/// Independent analytic answer for a unit-direction ray through a glass sphere at the origin:
/// two refractions (no TIR is possible on a sphere). Returns false for a miss.
bool analytic_sphere(const ls::Ray& r, double R, double n, glm::dvec3& out_dir) {
  const glm::dvec3 o(r.origin), d = glm::normalize(glm::dvec3(r.direction));
  const double b = glm::dot(o, d), c = glm::dot(o, o) - R * R, disc = b * b - c;
  if (disc <= 0.0) return false;
  const double t = -b - std::sqrt(disc);
  const glm::dvec3 p1 = o + t * d, n1 = p1 / R;
  const glm::dvec3 d1 = glm::normalize(refract(d, n1, 1.0 / n));
  const double t2 = -2.0 * glm::dot(p1, d1);  // chord
  const glm::dvec3 p2 = p1 + t2 * d1, n2 = -p2 / R;
  out_dir = glm::normalize(refract(d1, n2, n));
  return true;
}

std::vector<std::byte> bytes_of(const auto& field) {
  std::vector<std::byte> b(field.size() * sizeof(typename std::decay_t<decltype(field)>::sample_type));
  for (std::size_t i = 0; i < field.size(); ++i) {
    const auto e = field.extents();
    ls::Extents<4> idx{static_cast<std::uint32_t>(i % e[0]), static_cast<std::uint32_t>(i / e[0] % e[1]),
                       static_cast<std::uint32_t>(i / e[0] / e[1] % e[2]), static_cast<std::uint32_t>(i / e[0] / e[1] / e[2])};
    const auto s = field.at(idx);
    std::memcpy(b.data() + i * sizeof(s), &s, sizeof(s));
  }
  return b;
}

}  // namespace

TEST(Bake, SamplesAreTheTracedLines) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0.5f, 0.0f, -0.25f}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const auto slab = ls::fit_slab({{0.5f, 0.0f, -0.25f}, 1.0f}, {0, 0, 1}, 35.0f, {5, 4}, {12, 9});
  const auto r = ls::bake<DirCode>(tracer, slab);
  const auto& f = r.slabs.at(0);
  EXPECT_EQ(r.stats.lines, f.size());
  EXPECT_EQ(r.stats.hits + r.stats.misses, f.size());
  EXPECT_EQ(r.stats.leaks, 0u);
  EXPECT_GT(r.stats.hits, 0u);
  EXPECT_GT(r.stats.misses, 0u);
  EXPECT_GE(r.stats.segments, 2 * r.stats.hits);
  const auto e = f.extents();
  for (std::uint32_t t = 0; t < e[3]; ++t)
    for (std::uint32_t s = 0; s < e[2]; ++s)
      for (std::uint32_t v = 0; v < e[1]; ++v)
        for (std::uint32_t u = 0; u < e[0]; ++u) {
          const ls::Extents<4> idx{u, v, s, t};
          const ls::Ray q = f.sample_query(idx);
          const auto want = tracer.trace({q.origin - 10.0f * q.direction, q.direction});  // the whole line
          const auto got = ls::sample_traits<DirCode>::decode(ls::sample_traits<DirCode>::load(f.at(idx)));
          ASSERT_EQ(got.coverage, want.hit() ? 1.0f : 0.0f);
          if (want.hit()) {
            EXPECT_LT(angle_between(got.value, want.out.direction), 1e-5);
          }
        }
}

TEST(Bake, LineSetupIsSampleQueryThenLineFromOutsideBitForBit) {
  // detail::sample_lines (the bakers' setup, several lines at a time) against the per-line
  // definition, on a slab that is not axis-aligned, for fans that cross the lane width.
  const auto slab = ls::fit_slab({{0.5f, 0.3f, -0.25f}, 1.3f}, glm::normalize(glm::vec3(0.3f, -0.2f, 1.0f)), 35.0f,
                                 {5, 4}, {37, 9});
  const ls::LightField<DirCode, ls::TwoPlane> f(slab);
  const glm::dvec3 center(0.5, 0.3, -0.25);
  const auto e = f.extents();
  auto bits = [](float x) { return std::bit_cast<std::uint32_t>(x); };
  for (std::uint32_t t = 0; t < e[3]; ++t)
    for (std::uint32_t s = 0; s < e[2]; ++s) {
      std::vector<std::uint32_t> u, v;
      for (std::uint32_t j = 0; j < e[1]; ++j)
        for (std::uint32_t i = 0; i < e[0]; ++i) u.push_back(i), v.push_back(j);
      std::vector<ls::Ray> queries(u.size()), lines(u.size());
      ls::detail::sample_lines(f.param(), s, t, u.data(), v.data(), u.size(), center, 1.3, queries.data(), lines.data());
      for (std::size_t k = 0; k < u.size(); ++k) {
        const ls::Ray q = f.sample_query({u[k], v[k], s, t});
        const ls::Ray l = ls::detail::line_from_outside(q, center, 1.3);
        for (int c = 0; c < 3; ++c) {
          ASSERT_EQ(bits(queries[k].origin[c]), bits(q.origin[c])) << k;
          ASSERT_EQ(bits(queries[k].direction[c]), bits(q.direction[c])) << k;
          ASSERT_EQ(bits(lines[k].origin[c]), bits(l.origin[c])) << k;
          ASSERT_EQ(bits(lines[k].direction[c]), bits(l.direction[c])) << k;
        }
        // the line starts outside the sphere (radius 1.3 * 1.01), on the query's line
        const glm::dvec3 o(lines[k].origin);
        ASSERT_GT(glm::length(o - center), 1.3 * 1.01 - 1e-5);
        ASSERT_LT(glm::length(glm::cross(glm::dvec3(l.origin - q.origin), glm::dvec3(q.direction))), 1e-5);
      }
    }
}

TEST(Bake, QuadrilinearQueriesConvergeToTheAnalyticSphere) {
  // Rays from cameras on the +Z side through the sphere, looked up in fields of growing
  // resolution. Only rays whose whole footprint hit (coverage 1) are scored.
  const float n = 1.5f;
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(n));
  ls::Tracer tracer(scene);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  std::vector<ls::Ray> rays;
  while (rays.size() < 3000) {
    const glm::vec3 eye{2.0f * U(rng), 2.0f * U(rng), 6.0f};
    const glm::vec3 target{0.6f * U(rng), 0.6f * U(rng), 0.6f * U(rng)};
    const glm::vec3 d = glm::normalize(target - eye);
    if (std::acos(-d.z) < glm::radians(30.0f)) rays.push_back({eye, d});
  }
  double previous = 1e9;
  std::vector<double> errors;
  for (unsigned k : {0u, 1u, 2u}) {
    const unsigned st = 4u << k, uv = 16u << k;
    const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {st, st}, {uv, uv});
    const auto f = std::move(ls::bake<DirCode>(tracer, slab).slabs.at(0));
    double sum = 0.0;
    int count = 0;
    for (const auto& r : rays) {
      glm::dvec3 want;
      if (!analytic_sphere(r, 1.0, n, want)) continue;
      const auto l = f.lookup(r);
      ASSERT_EQ(l.status, ls::QueryStatus::ok);
      if (l.value.coverage < 1.0f) continue;
      sum += angle_between(l.value.value, glm::vec3(want));
      ++count;
    }
    ASSERT_GT(count, 1000);
    const double mean = sum / count;
    errors.push_back(mean);
    std::printf("st %u uv %u: mean direction error %.4g rad over %d rays\n", st, uv, mean, count);
    EXPECT_LT(mean, 0.8 * previous) << "resolution step " << k;
    previous = mean;
  }
  EXPECT_LT(errors.back(), 0.02);
}

TEST(Bake, PartsAreBitIdenticalToOneBake) {
  ls::Scene scene;
  scene.add(ls::make_icosphere({{0, 0, 0}, 1.0f}, 3, true), ls::Material::glass(1.45f));
  ls::Tracer tracer(scene);
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {4, 7}, {10, 8});
  const auto whole = ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slab);
  for (unsigned n : {1u, 3u, 7u, 9u}) {
    ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane, ls::Cpu<>> merged(slab);
    std::uint64_t lines = 0;
    for (unsigned i = 0; i < n; ++i) {
      ls::BakeOptions o;
      o.part = {i, n};
      const auto part = ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slab, o);
      lines += part.stats.lines;
      const auto [t0, t1] = o.part.t_rows(7);
      const auto e = merged.extents();
      for (std::uint32_t t = t0; t < t1; ++t)
        for (std::uint32_t s = 0; s < e[2]; ++s)
          for (std::uint32_t v = 0; v < e[1]; ++v)
            for (std::uint32_t u = 0; u < e[0]; ++u) merged.set({u, v, s, t}, part.slabs[0].at({u, v, s, t}));
    }
    EXPECT_EQ(lines, whole.stats.lines) << n;
    EXPECT_EQ(bytes_of(merged), bytes_of(whole.slabs[0])) << n << " parts";
  }
  ls::BakeOptions bad;
  bad.part = {3, 3};
  EXPECT_THROW(ls::bake<DirCode>(tracer, slab, bad), ls::Error);
}

TEST(Bake, IntoHeldFieldsPartByPartEqualsOneBake) {
  // Two slabs with different t rows, and a glass cube open at -z traced with few interactions, so
  // that every statistic counts something (hits, misses, leaks, bounce limits). Parts baked in
  // reverse order into fields that start out holding another bake (as a resumed bake's fields hold
  // stale rows) overwrite exactly their rows.
  auto cube = ls::make_box({-1, -1, -1}, {1, 1, 1});
  cube.triangles.erase(cube.triangles.begin() + 2, cube.triangles.begin() + 4);  // open at -z
  ls::Scene scene;
  scene.add(cube, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene, {.max_interactions = 3});
  using Code = ls::Covered<ls::Direction3<ls::Half>>;
  using Field = ls::LightField<Code, ls::TwoPlane, ls::Cpu<>>;
  const std::vector<ls::TwoPlane> slabs{ls::fit_slab({{0, 0, 0}, 1.8f}, {0, 0, 1}, 35.0f, {4, 7}, {10, 8}),
                                        ls::fit_slab({{0, 0, 0}, 1.8f}, {1, 0.3f, 0.2f}, 35.0f, {3, 5}, {8, 12})};
  const auto whole = ls::bake<Code>(tracer, slabs);
  EXPECT_GT(whole.stats.hits, 0u);
  EXPECT_GT(whole.stats.misses, 0u);
  EXPECT_GT(whole.stats.leaks, 0u);
  EXPECT_GT(whole.stats.bounce_limit, 0u);
  ls::Scene other_scene;  // another object: stale samples
  other_scene.add(ls::Sphere{{0.2f, 0, 0}, 0.5f}, ls::Material::mirror());
  const ls::Tracer other(other_scene);
  for (unsigned n : {1u, 2u, 5u, 7u}) {
    auto fields = ls::bake<Code>(other, slabs).slabs;
    ASSERT_NE(bytes_of(fields[0]), bytes_of(whole.slabs[0]));
    ls::BakeStats sum;
    for (unsigned i = n; i-- > 0;) {
      ls::BakeOptions o;
      o.part = {i, n};
      sum += ls::bake_into(tracer, std::span<Field>(fields), o);
    }
    for (std::size_t k = 0; k < slabs.size(); ++k) {
      EXPECT_EQ(fields[k].param(), slabs[k]);
      EXPECT_EQ(bytes_of(fields[k]), bytes_of(whole.slabs[k])) << n << " parts, slab " << k;
    }
    EXPECT_EQ(sum.lines, whole.stats.lines) << n;
    EXPECT_EQ(sum.segments, whole.stats.segments) << n;
    EXPECT_EQ(sum.hits, whole.stats.hits) << n;
    EXPECT_EQ(sum.misses, whole.stats.misses) << n;
    EXPECT_EQ(sum.bounce_limit, whole.stats.bounce_limit) << n;
    EXPECT_EQ(sum.leaks, whole.stats.leaks) << n;
  }
}

TEST(Bake, IntoHeldFieldsWithACodeMaker) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {4, 4}, {16, 16});
  const ls::EnvCoordCode<float, ls::LatLong> maker{ls::LatLong(64, 32)};
  const auto whole = ls::bake(tracer, slab, {}, maker);
  std::vector<ls::LightField<ls::Covered<ls::TexCoord2<float>>, ls::TwoPlane, ls::Cpu<>>> fields;
  fields.emplace_back(slab);
  std::uint64_t lines = 0;
  for (unsigned i = 0; i < 3; ++i) {
    ls::BakeOptions o;
    o.part = {i, 3};
    lines += ls::bake_into(tracer, std::span(fields), o, maker).lines;
  }
  EXPECT_EQ(lines, whole.stats.lines);
  EXPECT_EQ(bytes_of(fields[0]), bytes_of(whole.slabs[0]));
}

namespace {
/// A code maker's operator() alone (no make_block): the bakers call it one sample at a time.
template <class M>
struct OneAtATime {
  M m;
  auto operator()(const ls::TraceResult& r, const ls::Ray& l) const noexcept { return m(r, l); }
};

template <class P, class T>
void expect_coord_blocks_match(const ls::Tracer& tracer, const ls::TwoPlane& slab, const P& param, const char* name) {
  SCOPED_TRACE(name);
  const ls::EnvCoordCode<T, P> maker{param};
  static_assert(ls::BlockCodeMaker<ls::EnvCoordCode<T, P>> && !ls::BlockCodeMaker<OneAtATime<ls::EnvCoordCode<T, P>>>);
  for (const ls::BakePart part : {ls::BakePart{0, 1}, ls::BakePart{2, 3}}) {
    ls::BakeOptions o;
    o.part = part;
    const auto blocks = ls::bake(tracer, slab, o, maker);
    EXPECT_EQ(bytes_of(blocks.slabs[0]), bytes_of(ls::bake(tracer, slab, o, OneAtATime<ls::EnvCoordCode<T, P>>{maker}).slabs[0]))
        << "part " << part.index << " of " << part.count;
    EXPECT_GT(blocks.stats.hits, blocks.stats.lines / 4);
    EXPECT_GT(blocks.stats.misses, blocks.stats.lines / 20);
  }
}
}  // namespace

TEST(Bake, CoordinateCodesMadeInBlocksAreThePerSampleCodesBitForBit) {
  // EnvCoordCode::make_block (the hits' directions encoded in lanes) against the same maker one
  // sample at a time, in every map, on a slab whose lines hit and miss a glass sphere (blocks of
  // hits with misses between them, short last blocks), whole and in a part.
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  const ls::Tracer tracer(scene);
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.2f}, {0.2f, 0.1f, 1}, 30.0f, {5, 5}, {23, 21});
  expect_coord_blocks_match<ls::LatLong, float>(tracer, slab, ls::LatLong(64, 32), "lat-long");
  expect_coord_blocks_match<ls::SphereMap, ls::Half>(tracer, slab, ls::SphereMap(32, 32), "sphere map");
  expect_coord_blocks_match<ls::Parabolic, ls::Unorm8>(tracer, slab, ls::Parabolic(32, 32), "parabolic");
  expect_coord_blocks_match<ls::DualParaboloid, float>(tracer, slab, ls::DualParaboloid(64, 32), "dual paraboloid");
  expect_coord_blocks_match<ls::CubeMap, float>(tracer, slab, ls::CubeMap(6 * 16, 16), "cube map");
  expect_coord_blocks_match<ls::Octahedral, ls::Half>(tracer, slab, ls::Octahedral(32, 32), "octahedral");
}

TEST(Bake, IntoHeldFieldsRefusesAndCancels) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  using Field = ls::LightField<DirCode, ls::TwoPlane, ls::Cpu<>>;
  std::vector<Field> fields;
  EXPECT_THROW(ls::bake_into(tracer, std::span<Field>(fields)), ls::Error);  // nothing to bake into
  fields.emplace_back(ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {4, 4}, {16, 16}));
  ls::BakeOptions bad;
  bad.part = {2, 2};
  EXPECT_THROW(ls::bake_into(tracer, std::span<Field>(fields), bad), ls::Error);
  bad.part = {0, 0};
  EXPECT_THROW(ls::bake_into(tracer, std::span<Field>(fields), bad), ls::Error);
  std::atomic<bool> cancel{true};
  ls::BakeOptions c;
  c.cancel = &cancel;
  c.part = {1, 2};
  EXPECT_THROW(ls::bake_into(tracer, std::span<Field>(fields), c), ls::Cancelled);
  cancel = false;
  const ls::BakeStats st = ls::bake_into(tracer, std::span<Field>(fields), c);  // the same fields, afterwards
  EXPECT_EQ(st.lines, fields[0].size() / 2);
}

TEST(Bake, ProgressAndCancellation) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {8, 8}, {32, 32});
  ls::BakeOptions o;
  std::uint64_t last_done = 0, total = 0;
  int calls = 0;
  o.progress = [&](const ls::BakeProgress& p) {
    EXPECT_GE(p.done, last_done);
    last_done = p.done;
    total = p.total;
    ++calls;
  };
  const auto r = ls::bake<DirCode>(tracer, slab, o);
  EXPECT_GE(calls, 1);
  EXPECT_EQ(last_done, total);
  EXPECT_EQ(total, r.slabs[0].size());

  std::atomic<bool> cancel{true};
  ls::BakeOptions c;
  c.cancel = &cancel;
  EXPECT_THROW(ls::bake<DirCode>(tracer, slab, c), ls::Cancelled);
}

TEST(Bake, LeaksAreCountedAndStoredDark) {
  auto cube = ls::make_box({-1, -1, -1}, {1, 1, 1});
  cube.triangles.erase(cube.triangles.begin() + 2, cube.triangles.begin() + 4);  // open at -z
  ls::Scene scene;
  scene.add(cube, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.8f}, {0, 0, 1}, 35.0f, {3, 3}, {16, 16});
  const auto r = ls::bake<DirCode>(tracer, slab);
  EXPECT_GT(r.stats.leaks, 0u);
  // Every leaked sample is covered with a zero direction.
  std::uint64_t dark = 0;
  const auto& f = r.slabs[0];
  for (std::uint32_t i = 0; i < f.size(); ++i) {
    const auto e = f.extents();
    const ls::Extents<4> idx{i % e[0], i / e[0] % e[1], i / e[0] / e[1] % e[2], i / e[0] / e[1] / e[2]};
    const auto s = f.at(idx);
    if (s.coverage == 1.0f && s.value.x == 0.0f && s.value.y == 0.0f && s.value.z == 0.0f) ++dark;
  }
  EXPECT_EQ(dark, r.stats.leaks + r.stats.bounce_limit);
}

TEST(Bake, ReflectionCodeHoldsTheFirstSurfaceMirrorAndFresnel) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {3, 3}, {9, 9});
  using RC = ls::Covered<ls::Reflection<float>>;
  const auto r = ls::bake<RC>(tracer, slab);
  const auto& f = r.slabs[0];
  int checked = 0;
  for (std::uint32_t u = 0; u < 9; ++u)
    for (std::uint32_t v = 0; v < 9; ++v) {
      const ls::Extents<4> idx{u, v, 1, 1};
      const ls::Ray q = f.sample_query(idx);
      const auto want = tracer.trace({q.origin - 10.0f * q.direction, q.direction});  // the whole line
      const auto got = ls::sample_traits<RC>::decode(ls::sample_traits<RC>::load(f.at(idx)));
      if (!want.hit()) continue;
      ++checked;
      EXPECT_LT(angle_between(got.value.direction, want.reflected), 1e-5);
      EXPECT_NEAR(got.value.fresnel, want.fresnel, 1e-6);
      EXPECT_GT(got.value.fresnel, 0.03f);
    }
  EXPECT_GT(checked, 10);
}

TEST(Bake, SixSlabsSeeTheObjectFromEverySide) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  ls::Tracer tracer(scene);
  const auto planes = ls::fit_box_slabs({{0, 0, 0}, 1.0f}, {8, 8}, {32, 32});
  auto r = ls::bake<DirCode>(tracer, std::span<const ls::TwoPlane>(planes));
  ASSERT_EQ(r.slabs.size(), 6u);
  const ls::SlabSet<DirCode> set(std::move(r.slabs));
  std::mt19937 rng(3);
  std::normal_distribution<float> N;
  std::array<int, 6> used{};
  double sum = 0.0;
  int covered = 0;
  for (int i = 0; i < 2000; ++i) {
    const glm::vec3 d = glm::normalize(glm::vec3(N(rng), N(rng), N(rng)));
    const ls::Ray ray{-4.0f * d + 0.3f * glm::normalize(glm::cross(d, glm::vec3(0.3f, 0.5f, 0.7f))), d};
    ++used[set.select(ray)];
    const auto l = set.lookup(ray);
    ASSERT_EQ(l.status, ls::QueryStatus::ok) << i;  // every ray through the bounding sphere is inside a slab
    ASSERT_GT(l.value.coverage, 0.0f);
    glm::dvec3 want;
    ASSERT_TRUE(analytic_sphere(ray, 1.0, 1.5, want));
    if (l.value.coverage == 1.0f) {
      sum += angle_between(l.value.value, glm::vec3(want));
      ++covered;
    }
  }
  for (int u : used) EXPECT_GT(u, 200);
  ASSERT_GT(covered, 1800);
  std::printf("six slabs 8x8 x 32x32: mean direction error %.4g rad\n", sum / covered);
  EXPECT_LT(sum / covered, 0.04);  // measured 0.033 (uv plane through the centre)
}

#include <lightslab/bake/reference.hpp>

TEST(Reference, ShadingModelsAndMisses) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  const ls::PinholeCamera cam({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 40.0f, 48, 32);
  // An environment that encodes the direction, so the shading can be checked exactly.
  const auto env = [](const glm::vec3& d) { return 0.5f * d + 0.5f; };
  const auto refr = ls::render_reference(scene, cam, env, ls::shading::Refract{});
  const auto refl = ls::render_reference(scene, cam, env, ls::shading::Mirror{});
  const auto fres = ls::render_reference(scene, cam, env, ls::shading::Fresnel{});
  ASSERT_EQ(refr.pixels.size(), 48u * 32u);
  ls::Tracer tracer(scene);
  int covered = 0;
  for (std::uint32_t j = 0; j < 32; ++j)
    for (std::uint32_t i = 0; i < 48; ++i) {
      const std::size_t k = j * 48 + i;
      const auto t = tracer.trace(cam.ray(i, j));
      EXPECT_EQ(refr.coverage[k], t.hit() ? 1.0f : 0.0f);
      if (!t.hit()) {
        EXPECT_LT(glm::length(refr.pixels[k] - env(cam.ray(i, j).direction)), 1e-6f);
        continue;
      }
      ++covered;
      EXPECT_LT(glm::length(refr.pixels[k] - env(t.out.direction)), 1e-5f);
      EXPECT_LT(glm::length(refl.pixels[k] - env(t.reflected)), 1e-5f);
      EXPECT_LT(glm::length(fres.pixels[k] - (t.fresnel * env(t.reflected) + (1 - t.fresnel) * env(t.out.direction))), 1e-5f);
    }
  EXPECT_GT(covered, 100);
  EXPECT_EQ(refr.stats.hits, static_cast<std::uint64_t>(covered));
}

TEST(Reference, DispersionTracesEachChannelWithItsIndex) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::dispersive({1.45f, 1.5f, 1.55f}));
  const ls::PinholeCamera cam({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 30.0f, 16, 16);
  const auto env = [](const glm::vec3& d) { return glm::vec3(d.x, d.x, d.x); };
  const auto img = ls::render_reference(scene, cam, env);
  for (unsigned c = 0; c < 3; ++c) {
    ls::Tracer t(scene, {.channel = c});
    for (std::uint32_t k = 0; k < 256; ++k) {
      const auto r = t.trace(cam.ray(k % 16, k / 16));
      const float want = r.hit() ? r.out.direction.x : cam.ray(k % 16, k / 16).direction.x;
      EXPECT_NEAR(img.pixels[k][static_cast<int>(c)], want, 1e-6f);
    }
  }
  EXPECT_EQ(img.stats.lines, 3u * 256u);
}

TEST(Reference, IntoAnImageReusesItsBuffersWithTheSameResult) {
  ls::Scene scene;
  scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  const ls::PinholeCamera cam({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 40.0f, 48, 32);
  const ls::PinholeCamera small({0.3f, 0, 5}, {0, 0, 0}, {0, 1, 0}, 40.0f, 24, 16);
  const auto env = [](const glm::vec3& d) { return 0.5f * d + 0.5f; };
  const auto want = ls::render_reference(scene, cam, env, ls::shading::Fresnel{}, {}, {}, 4);
  // an image holding another frame (another size, other statistics) is overwritten entirely
  ls::ReferenceImage img = ls::render_reference(scene, small, env, ls::shading::Refract{});
  img.pixels.reserve(48 * 32);
  const glm::vec3* buffer = img.pixels.data();
  ls::render_reference_into(img, scene, cam, env, ls::shading::Fresnel{}, {}, {}, 4);
  EXPECT_EQ(img.pixels.data(), buffer) << "the image's buffer was not reused";
  EXPECT_EQ(img.width, 48u);
  EXPECT_EQ(img.height, 32u);
  ASSERT_EQ(img.pixels.size(), want.pixels.size());
  EXPECT_EQ(0, std::memcmp(img.pixels.data(), want.pixels.data(), want.pixels.size() * sizeof(glm::vec3)));
  EXPECT_EQ(img.coverage, want.coverage);
  EXPECT_EQ(img.stats.lines, want.stats.lines);
  EXPECT_EQ(img.stats.segments, want.stats.segments);
  EXPECT_EQ(img.stats.hits, want.stats.hits);
  EXPECT_EQ(img.stats.misses, want.stats.misses);
}
