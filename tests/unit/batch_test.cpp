// SPDX-License-Identifier: MIT
// Batch lookups (LightField::lookup over spans, lookup_coords) give, bit for bit, the per-query
// results whatever the execution policy (Serial, Parallel, Parallel{.threads = 2, .grain = 7}), for
// a frame of PinholeCamera rays plus random rays of every status; and the thread pool behind
// Parallel (core/parallel.hpp): every index exactly once, nested calls serial, exceptions rethrown.
#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <limits>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <lightslab/lightslab.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/parabolic.hpp>
#include <lightslab/param/sphere_map.hpp>

#include "support/random.hpp"
#include "support/types.hpp"

namespace ls = lightslab;
using lightslab::test::Rng;
using lightslab::test::same_bits;

namespace {

ls::TwoPlane slab() {
  return ls::TwoPlane(ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {7, 8}},
                      ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {5, 6}});
}

/// A frame of camera rays looking into the slab (some miss the rectangles), then random rays of
/// every status: ok, outside, backward, parallel, invalid.
std::vector<ls::Ray> test_rays(Rng& rng) {
  const ls::PinholeCamera cam({0.2f, -0.1f, -2.5f}, {0.0f, 0.0f, 1.0f}, {0.0f, 1.0f, 0.0f}, 70.0f, 80, 64);
  std::vector<ls::Ray> rays = cam.generate();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (int i = 0; i < 1500; ++i) {
    ls::Ray r{{rng.uniformf(-2, 2), rng.uniformf(-2, 2), rng.uniformf(-3, 3)},
              {rng.uniformf(-1, 1), rng.uniformf(-1, 1), rng.uniformf(-1, 1)}};
    switch (i % 10) {
      case 0: r.direction.z = 0.0f; break;                         // parallel
      case 1: r.origin[i % 3] = nan; break;                        // invalid
      case 2: r.direction[i % 3] = inf; break;                     // invalid
      case 3: r.direction = glm::vec3(0.0f); break;                // invalid
      case 4: r.direction.z = -std::abs(r.direction.z); break;     // backward
      default: r.direction.z = std::abs(r.direction.z) + 0.1f; break;
    }
    rays.push_back(r);
  }
  return rays;
}

template <class V>
bool same_bits_all(const std::vector<V>& a, const std::vector<V>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(V)) == 0;
}

template <class S>
class BatchLookup : public ::testing::Test {};
using BatchSamples = ::testing::Types<ls::Rgb<ls::Half>, ls::Covered<ls::TexCoord2<ls::Half>>,
                                      ls::Direction3<ls::Unorm8>, ls::Ray4<float>, ls::Covered<ls::Direction3<ls::Half>>,
                                      ls::Covered<ls::Direction3<float>>>;

}  // namespace

TYPED_TEST_SUITE(BatchLookup, BatchSamples, lightslab::test::TypeNames);

TYPED_TEST(BatchLookup, EqualsPerRayLookupBitForBitUnderEveryPolicy) {
  using S = TypeParam;
  using Field = ls::LightField<S, ls::TwoPlane>;
  using V = typename Field::value_type;
  Rng rng("BatchLookup.EqualsPerRayLookup." + lightslab::test::TypeName<S>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  Field field(slab());
  field.fill_index([&](const auto&) { return lightslab::test::random_sample<S>(rng); }, ls::Serial{});
  const std::vector<ls::Ray> rays = test_rays(rng);
  ASSERT_GT(rays.size(), Field::default_grain) << "the default policy splits the batch";

  // the reference: one lookup per ray
  std::vector<V> want(rays.size());
  std::vector<ls::QueryStatus> want_status(rays.size());
  std::array<int, 5> seen{};
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const auto r = field.lookup(rays[i]);
    want[i] = r.value;
    want_status[i] = r.status;
    ++seen[static_cast<int>(r.status)];
    // and what a per-ray lookup means: the filtered value at the encoded coordinates, or V{}
    const ls::Encoded<4> e = field.param().encode(rays[i]);
    ASSERT_EQ(e.status, r.status);
    if (ls::has_coordinates(e.status)) {
      ASSERT_TRUE(same_bits(r.value, field.at_coord(e.coord))) << "ray " << i;
    } else {
      ASSERT_TRUE(same_bits(r.value, V{})) << "ray " << i << " (" << ls::to_string(e.status) << ")";
    }
  }
  for (int s = 0; s < 5; ++s) EXPECT_GT(seen[s], 0) << "status " << ls::to_string(static_cast<ls::QueryStatus>(s));

  auto check = [&](const char* name, auto policy) {
    SCOPED_TRACE(name);
    std::vector<V> got(rays.size(), V{});
    std::vector<ls::QueryStatus> status(rays.size(), ls::QueryStatus::ok);
    field.lookup(std::span<const ls::Ray>(rays), std::span<V>(got), std::span<ls::QueryStatus>(status), ls::Linear{},
                 policy);
    EXPECT_TRUE(same_bits_all(got, want));
    EXPECT_EQ(status, want_status);
    // without a status span
    std::vector<V> got2(rays.size(), V{});
    field.lookup(std::span<const ls::Ray>(rays), std::span<V>(got2), {}, ls::Linear{}, policy);
    EXPECT_TRUE(same_bits_all(got2, want));
  };
  check("Serial", ls::Serial{});
  check("Parallel", ls::Parallel{});
  check("Parallel{2, 7}", ls::Parallel{.threads = 2, .grain = 7});
  check("Parallel{8, 1000}", ls::Parallel{.threads = 8, .grain = 1000});

  // the default policy and filter
  std::vector<V> got(rays.size(), V{});
  field.lookup(rays, got);
  EXPECT_TRUE(same_bits_all(got, want));
}

TYPED_TEST(BatchLookup, NearestBatchEqualsPerRayNearest) {
  using S = TypeParam;
  using Field = ls::LightField<S, ls::TwoPlane>;
  using V = typename Field::value_type;
  Rng rng("BatchLookup.NearestBatch." + lightslab::test::TypeName<S>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  Field field(slab());
  field.fill_index([&](const auto&) { return lightslab::test::random_sample<S>(rng); }, ls::Serial{});
  const std::vector<ls::Ray> rays = test_rays(rng);
  std::vector<V> want(rays.size());
  std::vector<ls::QueryStatus> want_status(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const auto r = field.lookup(rays[i], ls::Nearest{});
    want[i] = r.value;
    want_status[i] = r.status;
  }
  for (const ls::Parallel policy : {ls::Parallel{}, ls::Parallel{.threads = 2, .grain = 7}}) {
    std::vector<V> got(rays.size(), V{});
    std::vector<ls::QueryStatus> status(rays.size());
    field.lookup(std::span<const ls::Ray>(rays), std::span<V>(got), std::span<ls::QueryStatus>(status), ls::Nearest{},
                 policy);
    EXPECT_TRUE(same_bits_all(got, want));
    EXPECT_EQ(status, want_status);
  }
}

TYPED_TEST(BatchLookup, LookupCoordsEqualsAtCoord) {
  using S = TypeParam;
  using Field = ls::LightField<S, ls::TwoPlane>;
  using V = typename Field::value_type;
  Rng rng("BatchLookup.LookupCoords." + lightslab::test::TypeName<S>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  Field field(slab());
  field.fill_index([&](const auto&) { return lightslab::test::random_sample<S>(rng); }, ls::Serial{});
  std::vector<glm::vec4> coords(9000);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < coords.size(); ++i) {
    for (int d = 0; d < 4; ++d) coords[i][d] = rng.uniformf(-0.3f, 1.3f);
    if (i % 17 == 0) coords[i][static_cast<int>(i % 4)] = nan;
  }
  std::vector<V> want(coords.size());
  std::vector<V> want_nearest(coords.size());
  for (std::size_t i = 0; i < coords.size(); ++i) {
    want[i] = field.at_coord(coords[i]);
    want_nearest[i] = field.at_coord(coords[i], ls::Nearest{});
  }
  auto check = [&](const char* name, auto policy) {
    SCOPED_TRACE(name);
    std::vector<V> got(coords.size(), V{});
    field.lookup_coords(std::span<const glm::vec4>(coords), std::span<V>(got), ls::Linear{}, policy);
    EXPECT_TRUE(same_bits_all(got, want));
    field.lookup_coords(std::span<const glm::vec4>(coords), std::span<V>(got), ls::Nearest{}, policy);
    EXPECT_TRUE(same_bits_all(got, want_nearest));
  };
  check("Serial", ls::Serial{});
  check("Parallel", ls::Parallel{});
  check("Parallel{2, 7}", ls::Parallel{.threads = 2, .grain = 7});
}

TYPED_TEST(BatchLookup, LookupGridOfEncodedRaysEqualsLookup) {
  // lookup_grid at the grid positions the parameterization's block encoder gives (the renderer's
  // culled pass 1 encodes once and looks up only what it keeps): lookup's values bit for bit,
  // for every ray with coordinates, in any subset and order, Linear and Nearest
  using S = TypeParam;
  using Field = ls::LightField<S, ls::TwoPlane>;
  using V = typename Field::value_type;
  constexpr std::size_t W = ls::detail::block_lanes;
  Rng rng("BatchLookup.LookupGrid." + lightslab::test::TypeName<S>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  Field field(slab());
  field.fill_index([&](const auto&) { return lightslab::test::random_sample<S>(rng); }, ls::Serial{});
  std::vector<ls::Ray> rays = test_rays(rng);
  while (rays.size() % W) rays.push_back(rays.back());
  std::vector<float> g[4];
  std::vector<std::size_t> which;
  for (std::size_t i = 0; i < rays.size(); i += W) {
    float gb[4][W];
    ls::QueryStatus st[W];
    field.param().encode_grid_block(rays.data() + i, gb, st);
    for (std::size_t k = 0; k < W; ++k)
      if (ls::has_coordinates(st[k]) && rng.coin(0.8)) {  // a subset, as the culling keeps
        for (std::size_t d = 0; d < 4; ++d) g[d].push_back(gb[d][k]);
        which.push_back(i + k);
      }
  }
  ASSERT_GT(which.size(), 1000u);
  for (const bool nearest : {false, true}) {
    std::vector<V> got(which.size());
    if (nearest)
      field.lookup_grid({g[0].data(), g[1].data(), g[2].data(), g[3].data()}, which.size(), got.data(), ls::Nearest{});
    else
      field.lookup_grid({g[0].data(), g[1].data(), g[2].data(), g[3].data()}, which.size(), got.data());
    for (std::size_t j = 0; j < which.size(); ++j) {
      const auto want = nearest ? field.lookup(rays[which[j]], ls::Nearest{}) : field.lookup(rays[which[j]]);
      ASSERT_TRUE(same_bits(got[j], want.value)) << "ray " << which[j] << (nearest ? " (nearest)" : "");
    }
  }
}

TEST(BatchLookup, EmptyBatchIsFine) {
  ls::LightField<ls::Rgb<float>, ls::TwoPlane> field(slab());
  std::vector<ls::Ray> rays;
  std::vector<glm::vec3> out;
  field.lookup(rays, out);
  field.lookup(std::span<const ls::Ray>(rays), std::span<glm::vec3>(out), {}, ls::Linear{}, ls::Serial{});
  SUCCEED();
}

// ============================================================================= thread pool

namespace {
/// Runs parallel_for and checks: every index of [0, n) visited exactly once, every chunk non-empty
/// and inside [0, n).
template <class E>
void expect_exact_cover(const E& policy, std::size_t n, std::size_t default_grain) {
  std::vector<std::atomic<int>> hits(n);
  std::atomic<int> bad_chunks{0};
  ls::parallel_for(policy, n, default_grain, [&](std::size_t b, std::size_t e) {
    if (!(b < e && e <= n)) ++bad_chunks;
    for (std::size_t i = b; i < e && i < n; ++i) hits[i].fetch_add(1, std::memory_order_relaxed);
  });
  EXPECT_EQ(bad_chunks.load(), 0);
  std::size_t wrong = 0;
  for (std::size_t i = 0; i < n; ++i) wrong += hits[i].load() != 1;
  EXPECT_EQ(wrong, 0u) << "indices not visited exactly once, of " << n;
}
}  // namespace

TEST(ThreadPool, ParallelForCoversTheRangeExactlyOnce) {
  EXPECT_GE(ls::hardware_threads(), 1u);
  EXPECT_EQ(ls::default_thread_pool().workers(), ls::hardware_threads() - 1);
  for (const std::size_t n : {0u, 1u, 2u, 3u, 7u, 64u, 100u, 1000u, 4097u, 10007u}) {
    for (const std::size_t grain : {0u, 1u, 3u, 64u, 5000u}) {
      SCOPED_TRACE("n " + std::to_string(n) + " grain " + std::to_string(grain));
      expect_exact_cover(ls::Serial{}, n, 16);
      expect_exact_cover(ls::Parallel{.threads = 0, .grain = grain}, n, 16);
      expect_exact_cover(ls::Parallel{.threads = 2, .grain = grain}, n, 16);
      expect_exact_cover(ls::Parallel{.threads = 8, .grain = grain}, n, 16);
      expect_exact_cover(ls::Parallel{.threads = 1, .grain = grain}, n, 16);
    }
  }
  // a default grain of 0 is treated as 1, not a division by zero
  expect_exact_cover(ls::Parallel{}, 50, 0);
}

TEST(ThreadPool, ChunksHaveTheRequestedGrain) {
  std::mutex m;
  std::vector<std::pair<std::size_t, std::size_t>> chunks;
  ls::parallel_for(ls::Parallel{.threads = 2, .grain = 7}, 100, 16, [&](std::size_t b, std::size_t e) {
    std::lock_guard lk(m);
    chunks.emplace_back(b, e);
  });
  std::sort(chunks.begin(), chunks.end());
  ASSERT_EQ(chunks.size(), 15u);  // ceil(100 / 7)
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    EXPECT_EQ(chunks[c].first, 7 * c);
    EXPECT_EQ(chunks[c].second, std::min<std::size_t>(100, 7 * c + 7));
  }
  // Serial: one call with the whole range
  int calls = 0;
  ls::parallel_for(ls::Serial{}, 100, 7, [&](std::size_t b, std::size_t e) {
    ++calls;
    EXPECT_EQ(b, 0u);
    EXPECT_EQ(e, 100u);
  });
  EXPECT_EQ(calls, 1);
}

TEST(ThreadPool, NestedParallelForRunsSeriallyWithoutDeadlock) {
  constexpr std::size_t outer = 64, inner = 200;
  std::vector<std::atomic<int>> hits(outer * inner);
  std::atomic<int> foreign_thread{0};
  ls::parallel_for(ls::Parallel{.threads = 0, .grain = 1}, outer, 1, [&](std::size_t b, std::size_t e) {
    for (std::size_t o = b; o < e; ++o) {
      const std::thread::id me = std::this_thread::get_id();
      ls::parallel_for(ls::Parallel{.threads = 0, .grain = 3}, inner, 1, [&](std::size_t ib, std::size_t ie) {
        if (std::this_thread::get_id() != me) ++foreign_thread;  // nested: stays on this thread
        for (std::size_t i = ib; i < ie; ++i) hits[o * inner + i].fetch_add(1);
      });
    }
  });
  EXPECT_EQ(foreign_thread.load(), 0);
  std::size_t wrong = 0;
  for (auto& h : hits) wrong += h.load() != 1;
  EXPECT_EQ(wrong, 0u);
}

TEST(ThreadPool, ExceptionInAChunkIsRethrownToTheCaller) {
  for (const std::size_t grain : {1u, 5u, 1000u}) {
    SCOPED_TRACE("grain " + std::to_string(grain));
    std::atomic<int> ran{0};
    try {
      ls::parallel_for(ls::Parallel{.threads = 0, .grain = grain}, 1000, 16, [&](std::size_t b, std::size_t e) {
        ++ran;
        if (b <= 500 && 500 < e) throw std::runtime_error("chunk " + std::to_string(b));
      });
      ADD_FAILURE() << "no exception reached the caller";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()).rfind("chunk ", 0), 0u) << e.what();
    }
    EXPECT_GE(ran.load(), 1);
  }
  // Several chunks throwing: one exception arrives, the others are dropped without terminate().
  EXPECT_THROW(ls::parallel_for(ls::Parallel{.threads = 2, .grain = 1}, 200, 1,
                                [](std::size_t, std::size_t) { throw std::logic_error("every chunk"); }),
               std::logic_error);
  EXPECT_THROW(ls::parallel_for(ls::Serial{}, 10, 1, [](std::size_t, std::size_t) { throw std::logic_error("serial"); }),
               std::logic_error);
  // The pool is still usable afterwards.
  expect_exact_cover(ls::Parallel{.threads = 2, .grain = 3}, 1000, 16);
}

TEST(ThreadPool, ConcurrentCallersEachGetTheirWholeRange) {
  constexpr int callers = 3, rounds = 30;
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int c = 0; c < callers; ++c) {
    threads.emplace_back([&, c] {
      for (int r = 0; r < rounds; ++r) {
        const std::size_t n = 500 + 37 * c + r;
        std::vector<std::atomic<int>> hits(n);
        ls::parallel_for(ls::Parallel{.threads = 0, .grain = 11}, n, 16, [&](std::size_t b, std::size_t e) {
          for (std::size_t i = b; i < e; ++i) hits[i].fetch_add(1);
        });
        for (auto& h : hits)
          if (h.load() != 1) ++failures;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
}

namespace {
template <class P, class S = ls::Rgb<ls::Half>>
void expect_map_single_lookups_are_the_batch(const P& param, const char* name) {
  SCOPED_TRACE(name);
  using Map = ls::LightField<S, P>;
  Rng rng(std::string("BatchLookup.MapSingle.") + name);
  SCOPED_TRACE(lightslab::test::seed_trace());
  Map map(param);
  map.fill_index([&](const auto&) { return lightslab::test::random_sample<S>(rng); }, ls::Serial{});
  // directions everywhere, the axes (poles, seams, cube edges), zero and non-finite ones
  std::vector<glm::vec3> q;
  for (const ls::Ray& r : test_rays(rng)) q.push_back(r.direction);
  for (int i = 0; i < 2000; ++i)
    q.push_back({rng.uniformf(-1.0f, 1.0f), rng.uniformf(-1.0f, 1.0f), rng.uniformf(-1.0f, 1.0f)});
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  for (const glm::vec3 d : {glm::vec3(0, 1, 0), glm::vec3(0, -1, 0), glm::vec3(1, 0, 0), glm::vec3(0, 0, -1),
                            glm::vec3(0, 0, 1), glm::vec3(-0.0f, 0, -1), glm::vec3(1, 1, 1), glm::vec3(0),
                            glm::vec3(inf, 0, 0), glm::vec3(nan, 1, 0), glm::vec3(1e-40f, 0, 1e-40f)})
    q.push_back(d);
  // every block length: the whole list, then ones ending inside a block (a short last block)
  for (const std::size_t n : {q.size(), q.size() - 1, std::size_t{15}, std::size_t{9}, std::size_t{1}}) {
    SCOPED_TRACE(n);
    std::vector<glm::vec3> batch(n);
    std::vector<ls::QueryStatus> status(n);
    const std::size_t first = q.size() - n;  // the last n: the zero and non-finite directions included
    map.lookup(std::span<const glm::vec3>(q.data() + first, n), std::span(batch), std::span(status), ls::Linear{}, ls::Serial{});
    for (std::size_t i = 0; i < n; ++i) {
      const glm::vec3& d = q[first + i];
      const auto one = map.lookup(d);
      ASSERT_TRUE(same_bits(one.value, batch[i])) << "query " << first + i << " (" << d.x << ", " << d.y << ", " << d.z << ")";
      ASSERT_EQ(one.status, status[i]) << "query " << first + i;
    }
  }
}
}  // namespace

namespace {
template <class P, class S = ls::Rgb<ls::Half>>
void expect_map_lookup_coords_is_at_coord(const P& param, const char* name) {
  SCOPED_TRACE(name);
  using Map = ls::LightField<S, P>;
  using V = typename Map::value_type;
  Rng rng(std::string("BatchLookup.MapCoords.") + name);
  Map map(param);
  map.fill_index([&](const auto&) { return lightslab::test::random_sample<S>(rng); }, ls::Serial{});
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  std::vector<glm::vec2> coords(5000);
  for (std::size_t i = 0; i < coords.size(); ++i) {
    coords[i] = {rng.uniformf(-0.3f, 1.3f), rng.uniformf(-0.3f, 1.3f)};
    if (i % 13 == 0) coords[i][static_cast<int>(i % 2)] = nan;
    if (i % 29 == 0) coords[i][static_cast<int>((i / 29) % 2)] = (i / 29) % 4 < 2 ? inf : -inf;
    if (i % 7 == 0) coords[i] = glm::vec2(std::round(coords[i].x * 8.0f) / 8.0f, coords[i].y);  // on texel lines
  }
  std::vector<V> want(coords.size()), got(coords.size());
  for (std::size_t i = 0; i < coords.size(); ++i) want[i] = map.at_coord(coords[i]);
  map.lookup_coords(std::span<const glm::vec2>(coords), std::span<V>(got), ls::Linear{}, ls::Serial{});
  EXPECT_TRUE(same_bits_all(got, want));
  std::vector<V> some(37);  // a short batch: the last block padded
  map.lookup_coords(std::span<const glm::vec2>(coords.data() + 3, 37), std::span<V>(some), ls::Linear{}, ls::Parallel{});
  EXPECT_EQ(std::memcmp(some.data(), want.data() + 3, sizeof(V) * some.size()), 0);
}
}  // namespace

TEST(BatchLookup, AMapsLookupCoordsIsAtCoordBitForBit) {
  // lookup_coords runs blocks of lanes (lookup_grid's taps and kernel), at_coord one position:
  // the same bits, off the map, on its seams and at NaN and infinite coordinates too
  expect_map_lookup_coords_is_at_coord(ls::LatLong(64, 32), "LatLong");
  expect_map_lookup_coords_is_at_coord(ls::CubeMap(96, 16), "CubeMap");
  expect_map_lookup_coords_is_at_coord(ls::Octahedral(33, 33), "Octahedral");
  expect_map_lookup_coords_is_at_coord(ls::DualParaboloid(64, 32), "DualParaboloid");
  expect_map_lookup_coords_is_at_coord(ls::Parabolic(32, 32), "Parabolic");
  expect_map_lookup_coords_is_at_coord(ls::SphereMap(32, 32), "SphereMap");
  expect_map_lookup_coords_is_at_coord<ls::LatLong, ls::Rgb<float>>(ls::LatLong(64, 32), "LatLong, float");
}

TEST(BatchLookup, AMapsSingleLookupIsItsBatchLookupBitForBit) {
  // a single lookup runs the per-query path (encode, to_grid, the sampler at one position);
  // the batch runs the block setup: the same bits
  expect_map_single_lookups_are_the_batch(ls::LatLong(64, 32), "LatLong");
  expect_map_single_lookups_are_the_batch(ls::CubeMap(96, 16), "CubeMap");
  expect_map_single_lookups_are_the_batch(ls::Octahedral(33, 33), "Octahedral");
  expect_map_single_lookups_are_the_batch(ls::DualParaboloid(64, 32), "DualParaboloid");
  expect_map_single_lookups_are_the_batch(ls::Parabolic(32, 32), "Parabolic");
  expect_map_single_lookups_are_the_batch(ls::SphereMap(32, 32), "SphereMap");
  // float radiance (the block interpolation's other sample type), in a wrapping and an anchored map
  expect_map_single_lookups_are_the_batch<ls::LatLong, ls::Rgb<float>>(ls::LatLong(64, 32), "LatLong, float");
  expect_map_single_lookups_are_the_batch<ls::CubeMap, ls::Rgb<float>>(ls::CubeMap(96, 16), "CubeMap, float");
}
