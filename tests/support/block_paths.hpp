// SPDX-License-Identifier: MIT
// Checks that a block (vector) path gives its per-element twin's results bit for bit, shared by
// tests/unit (whatever lanes the build has: 4 without AVX) and tests/simd (8 with AVX2, 16 with
// AVX-512): the environment maps' block encoders, the camera's row generator, the seam-aware
// bilinear sampler's fast paths and the Vq storage's block corner addressing.
#pragma once

#include <cmath>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <lightslab/backend/cpu.hpp>
#include <lightslab/backend/reconstruct.hpp>
#include <lightslab/backend/seam.hpp>
#include <lightslab/backend/vq.hpp>
#include <lightslab/core/camera.hpp>
#include <lightslab/detail/env_map.hpp>
#include <lightslab/detail/simd.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/parabolic.hpp>
#include <lightslab/param/sphere_map.hpp>
#include <lightslab/param/two_plane.hpp>
#include <lightslab/concepts/sample.hpp>

#include "archetypes.hpp"
#include "random.hpp"

namespace lightslab::test {

template <class T>
inline bool same_bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

/// Directions that exercise every branch of an encoder: random ones of every length, the axes
/// with both signs of zero in the other components, the seams and poles, zero, NaN, infinities,
/// the largest and smallest floats.
inline std::vector<glm::vec3> hard_directions(Rng& rng, std::size_t random_count) {
  constexpr float inf = std::numeric_limits<float>::infinity();
  constexpr float nan = std::numeric_limits<float>::quiet_NaN();
  constexpr float big = std::numeric_limits<float>::max();
  constexpr float tiny = std::numeric_limits<float>::denorm_min();
  std::vector<glm::vec3> d;
  const float zeros[2] = {0.0f, -0.0f};
  for (float a : zeros)
    for (float b : zeros)
      for (float one : {1.0f, -1.0f}) {
        d.push_back({one, a, b});
        d.push_back({a, one, b});
        d.push_back({a, b, one});
        d.push_back({a, b, 0.0f});
      }
  const float specials[] = {0.0f, -0.0f, 1.0f, -1.0f, tiny, -tiny, big, -big, inf, -inf, nan, 1e-30f, -3e30f};
  for (float x : specials)
    for (float y : specials)
      for (float z : specials) d.push_back({x, y, z});
  for (std::size_t i = 0; i < random_count; ++i) {
    glm::vec3 v(rng.uniformf(-1.0f, 1.0f), rng.uniformf(-1.0f, 1.0f), rng.uniformf(-1.0f, 1.0f));
    const int e = rng.integer(-120, 120);
    v *= std::ldexp(1.0f, e);
    if (rng.coin(0.1)) v[rng.integer(0, 2)] = 0.0f;  // on a seam or a meridian plane
    d.push_back(v);
  }
  return d;
}

/// Directions on and next to the cube's edges and corners, where two or three components tie
/// or differ by an ulp (a cube map's face choice and its u kept on its face; the octahedron's
/// fold; the paraboloids' equator).
inline std::vector<glm::vec3> edge_directions(Rng& rng, std::size_t count) {
  std::vector<glm::vec3> d;
  for (std::size_t i = 0; i < count; ++i) {
    const float a = rng.uniformf(0.25f, 1.0f) * (rng.coin(0.5) ? 1.0f : -1.0f);
    float b = rng.coin(0.5) ? a : -a;
    if (rng.coin(0.5)) b = std::nextafter(b, rng.coin(0.5) ? 2.0f : -2.0f);
    float c = rng.coin(0.3) ? (rng.coin(0.5) ? a : -a) : rng.uniformf(-1.0f, 1.0f) * std::abs(a);
    if (rng.coin(0.2)) c = 0.0f;
    glm::vec3 v;
    switch (rng.integer(0, 2)) {
      case 0: v = {a, b, c}; break;
      case 1: v = {c, a, b}; break;
      default: v = {b, c, a}; break;
    }
    d.push_back(v * std::ldexp(1.0f, rng.integer(-60, 60)));
  }
  return d;
}

/// P::encode_grid_block against to_grid(encode(d)) and detail::encode_block against encode(d)
/// per direction, for each map in `maps`: coordinates and status, bit for bit, in blocks of
/// lightslab::detail::block_lanes.
template <class P>
inline void expect_env_block_matches_encode(std::initializer_list<P> maps, std::size_t random_count, const char* seed) {
  Rng rng(seed);
  SCOPED_TRACE(seed_trace());
  constexpr std::size_t W = lightslab::detail::block_lanes;
  std::vector<glm::vec3> dirs = hard_directions(rng, random_count);
  for (const glm::vec3& v : edge_directions(rng, random_count / 4 + 64)) dirs.push_back(v);
  while (dirs.size() % W) dirs.push_back(dirs[dirs.size() % 7]);
  std::size_t compared = 0;
  for (const P& p : maps) {
    for (std::size_t i = 0; i < dirs.size(); i += W) {
      float g[2][W];
      QueryStatus st[W];
      p.encode_grid_block(dirs.data() + i, g, st);
      // and detail::encode_block, the same lanes without to_grid (the direction blend's encode)
      float x[W], y[W], z[W], u[W], v[W];
      QueryStatus cst[W];
      for (std::size_t k = 0; k < W; ++k) x[k] = dirs[i + k].x, y[k] = dirs[i + k].y, z[k] = dirs[i + k].z;
      lightslab::detail::encode_block(p, x, y, z, u, v, cst);
      for (std::size_t k = 0; k < W; ++k) {
        const glm::vec3& d = dirs[i + k];
        const Encoded<2> e = p.encode(d);
        const glm::vec2 want = p.to_grid(e.coord);
        ASSERT_EQ(st[k], e.status) << "direction " << d.x << ", " << d.y << ", " << d.z;
        ASSERT_TRUE(same_bits(g[0][k], want.x) && same_bits(g[1][k], want.y))
            << "direction " << d.x << ", " << d.y << ", " << d.z << ": block " << g[0][k] << ", " << g[1][k]
            << ", encode " << want.x << ", " << want.y;
        ASSERT_EQ(cst[k], e.status) << "encode_block, direction " << d.x << ", " << d.y << ", " << d.z;
        ASSERT_TRUE(same_bits(u[k], e.coord.x) && same_bits(v[k], e.coord.y))
            << "direction " << d.x << ", " << d.y << ", " << d.z << ": encode_block " << u[k] << ", " << v[k]
            << ", encode " << e.coord.x << ", " << e.coord.y;
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, maps.size() * dirs.size());
}

/// LatLong::encode_grid_block against to_grid(encode(d)) per direction (see above).
inline void expect_latlong_block_matches_encode(std::size_t random_count) {
  expect_env_block_matches_encode({LatLong(512, 256), LatLong(7, 3), LatLong(1, 1)}, random_count, "block_paths.latlong");
}

/// P::decode_block against decode per coordinate pair, for each map in `maps`, bit for bit:
/// random coordinates in and around [0, 1]^2, the edges, the centre, the cube's face
/// boundaries k / 6 and their neighbouring floats, NaN and infinities.
template <class P>
inline void expect_env_decode_block_matches_decode(std::initializer_list<P> maps, std::size_t random_count,
                                                   const char* seed) {
  Rng rng(seed);
  SCOPED_TRACE(seed_trace());
  constexpr std::size_t W = lightslab::detail::block_lanes;
  constexpr float inf = std::numeric_limits<float>::infinity();
  constexpr float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> special = {0.0f, -0.0f, 1.0f, 0.5f, 0.25f, 0.75f, -1e-30f, 1.5f, -0.5f, inf, -inf, nan,
                                // far outside (a periodic u's floor: integral from 2^23 on)
                                -3.0f, 7.25f, -8388607.5f, 8388609.0f, 1e30f, -1e30f};
  for (int k = 1; k < 6; ++k) {
    const float b = static_cast<float>(k) / 6.0f;
    special.insert(special.end(), {b, std::nextafter(b, 0.0f), std::nextafter(b, 1.0f)});
  }
  special.insert(special.end(), {std::nextafter(1.0f, 0.0f), std::nextafter(0.5f, 0.0f), std::nextafter(0.5f, 1.0f)});
  std::vector<glm::vec2> c;
  for (float a : special)
    for (float b : special) c.push_back({a, b});
  for (std::size_t i = 0; i < random_count; ++i) c.push_back({rng.uniformf(-0.1f, 1.1f), rng.uniformf(-0.1f, 1.1f)});
  while (c.size() % W) c.push_back(c[c.size() % 5]);
  std::size_t compared = 0;
  for (const P& p : maps) {
    for (std::size_t i = 0; i < c.size(); i += W) {
      float u[W], v[W], x[W], y[W], z[W];
      for (std::size_t k = 0; k < W; ++k) u[k] = c[i + k].x, v[k] = c[i + k].y;
      p.decode_block(u, v, x, y, z);
      for (std::size_t k = 0; k < W; ++k) {
        const glm::vec3 want = p.decode(c[i + k]);
        ASSERT_TRUE(same_bits(x[k], want.x) && same_bits(y[k], want.y) && same_bits(z[k], want.z))
            << "coordinates " << c[i + k].x << ", " << c[i + k].y << ": block " << x[k] << ", " << y[k] << ", " << z[k]
            << ", decode " << want.x << ", " << want.y << ", " << want.z;
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, maps.size() * c.size());
}

/// The maps' decode_block against their decode (see above).
inline void expect_env_maps_decode_block_match_decode(std::size_t random_count) {
  {
    SCOPED_TRACE("LatLong");
    expect_env_decode_block_matches_decode({LatLong(512, 256), LatLong(2, 1)}, random_count, "block_paths.latlong_decode");
  }
  {
    SCOPED_TRACE("Octahedral");
    expect_env_decode_block_matches_decode({Octahedral(256, 256), Octahedral(7, 3)}, random_count, "block_paths.oct_decode");
  }
  {
    SCOPED_TRACE("CubeMap");
    expect_env_decode_block_matches_decode({CubeMap(6 * 128, 128), CubeMap(6, 1)}, random_count, "block_paths.cube_decode");
  }
  {
    SCOPED_TRACE("DualParaboloid");
    expect_env_decode_block_matches_decode({DualParaboloid(512, 256)}, random_count, "block_paths.dual_decode");
  }
  {
    SCOPED_TRACE("Parabolic");
    expect_env_decode_block_matches_decode({Parabolic(256, 256)}, random_count, "block_paths.parabolic_decode");
  }
  {
    SCOPED_TRACE("SphereMap");
    expect_env_decode_block_matches_decode({SphereMap(256, 256), SphereMap(5, 3)}, random_count, "block_paths.sphere_decode");
  }
}

/// The other maps' block encoders against their encode (see above): octahedral, cube, dual
/// paraboloid, parabolic and sphere maps, of a usual size, an odd one and one texel.
inline void expect_env_maps_block_match_encode(std::size_t random_count) {
  {
    SCOPED_TRACE("Octahedral");
    expect_env_block_matches_encode({Octahedral(256, 256), Octahedral(7, 3), Octahedral(1, 1)}, random_count,
                                    "block_paths.octahedral");
  }
  {
    SCOPED_TRACE("CubeMap");
    expect_env_block_matches_encode({CubeMap(6 * 128, 128), CubeMap(6 * 7, 7), CubeMap(6, 1)}, random_count,
                                    "block_paths.cube");
  }
  {
    SCOPED_TRACE("DualParaboloid");
    expect_env_block_matches_encode({DualParaboloid(512, 256), DualParaboloid(14, 7), DualParaboloid(2, 1)},
                                    random_count, "block_paths.dual_paraboloid");
  }
  {
    SCOPED_TRACE("Parabolic");
    expect_env_block_matches_encode({Parabolic(256, 256), Parabolic(7, 3), Parabolic(1, 1)}, random_count,
                                    "block_paths.parabolic");
  }
  {
    SCOPED_TRACE("SphereMap");
    expect_env_block_matches_encode({SphereMap(256, 256), SphereMap(7, 3), SphereMap(1, 1)}, random_count,
                                    "block_paths.sphere_map");
  }
}

/// TwoPlane::encode_grid_block against to_grid(encode(r)) per ray, bit for bit: rays inside the
/// slab, outside it, within edge_tolerance of its edges (clamped), backward, parallel to the
/// planes, with tiny (denormal) and huge directions, and with NaN or infinite components, mixed
/// in every block.
inline void expect_two_plane_block_matches_encode(std::size_t random_count) {
  Rng rng("block_paths.two_plane");
  SCOPED_TRACE(seed_trace());
  constexpr std::size_t W = lightslab::detail::block_lanes;
  constexpr float inf = std::numeric_limits<float>::infinity();
  constexpr float nan = std::numeric_limits<float>::quiet_NaN();
  const TwoPlane p(Frame{}, {1.0f, glm::vec2(-1), glm::vec2(1), {8, 6}}, {0.0f, glm::vec2(-1), glm::vec2(1), {32, 16}});
  // a frame turned about two axes and moved off the origin
  Frame f;
  f.origin = {0.3f, -0.2f, 1.0f};
  f.z = glm::normalize(glm::vec3(0.2f, 0.1f, 1.0f));
  f.x = glm::normalize(glm::cross(glm::vec3(0.0f, 1.0f, 0.0f), f.z));
  f.y = glm::cross(f.z, f.x);
  const TwoPlane tilted(f, {2.0f, glm::vec2(-0.5f), glm::vec2(0.7f), {5, 4}}, {0.0f, glm::vec2(-1), glm::vec2(1), {16, 16}});
  std::vector<Ray> rays;
  for (std::size_t i = 0; i < random_count; ++i) {
    // through the (s,t) square (or up to twice as far out) towards the (u,v) square (or out)
    const float reach = rng.coin(0.6) ? 1.0f : 2.0f;
    glm::vec3 o(rng.uniformf(-reach, reach), rng.uniformf(-reach, reach), 1.0f + rng.uniformf(-0.5f, 0.5f));
    glm::vec3 t(rng.uniformf(-reach, reach), rng.uniformf(-reach, reach), 0.0f);
    if (rng.coin(0.1)) t.x = rng.coin() ? 1.0f + rng.uniformf(-6e-5f, 6e-5f) : -1.0f + rng.uniformf(-6e-5f, 6e-5f);
    if (rng.coin(0.1)) o.y = rng.coin() ? 1.0f + rng.uniformf(-6e-5f, 6e-5f) : -1.0f + rng.uniformf(-6e-5f, 6e-5f);
    glm::vec3 d = t - o;
    if (rng.coin(0.1)) d = -d;  // backward
    if (rng.coin(0.03)) d.z = 0.0f;  // parallel
    if (rng.coin(0.03)) d *= 1e-42f;  // denormal
    if (rng.coin(0.03)) d *= 1e30f;
    if (rng.coin(0.02)) o[rng.integer(0, 2)] = rng.coin() ? nan : inf;
    if (rng.coin(0.02)) d[rng.integer(0, 2)] = rng.coin() ? nan : -inf;
    if (rng.coin(0.01)) d = glm::vec3(0.0f);
    rays.push_back({o, d});
  }
  while (rays.size() % W) rays.push_back(rays[rays.size() % 5]);
  std::size_t compared = 0, statuses[5] = {};
  for (const TwoPlane* slab : {&p, &tilted})
    for (std::size_t i = 0; i < rays.size(); i += W) {
      float g[4][W];
      QueryStatus st[W];
      slab->encode_grid_block(rays.data() + i, g, st);
      for (std::size_t k = 0; k < W; ++k) {
        const Ray& r = rays[i + k];
        const Encoded<4> e = slab->encode(r);
        const glm::vec4 want = slab->to_grid(e.coord);
        ASSERT_EQ(st[k], e.status) << "ray " << r.origin.x << "," << r.origin.y << "," << r.origin.z << " -> "
                                   << r.direction.x << "," << r.direction.y << "," << r.direction.z;
        for (int d = 0; d < 4; ++d)
          ASSERT_TRUE(same_bits(g[d][k], want[d])) << "dimension " << d << ": block " << g[d][k] << ", encode " << want[d];
        ++statuses[static_cast<int>(e.status)];
        ++compared;
      }
    }
  EXPECT_EQ(compared, 2 * rays.size());
  for (std::size_t s = 0; s < 5; ++s)  // every status occurs
    EXPECT_GT(statuses[s], 0u) << to_string(static_cast<QueryStatus>(s));
}

/// PinholeCamera::generate_rows against ray(i, j), bit for bit, for widths that fill whole blocks
/// and leave remainders, and for cameras with extreme fields of view.
inline void expect_generate_rows_matches_ray() {
  std::size_t compared = 0;
  for (std::uint32_t w : {1u, 3u, 16u, 37u, 64u, 130u})
    for (float fov : {36.0f, 0.001f, 179.9f}) {
      const PinholeCamera cam({0.15f, 0.2f, 3.6f}, {0.0f, 0.01f, 0.0f}, {0.1f, 1.0f, 0.0f}, fov, w, 5);
      const std::vector<Ray> rays = cam.generate();
      // rows 1 to 3 with their directions (the renderer's form): the same rays, and the
      // directions the rays' own
      std::vector<Ray> part(3 * std::size_t{w});
      std::vector<glm::vec3> dirs(part.size());
      cam.generate_rows(1, 4, part, dirs);
      for (std::uint32_t j = 0; j < 5; ++j)
        for (std::uint32_t i = 0; i < w; ++i) {
          ASSERT_TRUE(same_bits(rays[j * w + i], cam.ray(i, j))) << "width " << w << ", fov " << fov << ", pixel " << i << ", " << j;
          if (j >= 1 && j < 4) {
            const std::size_t k = (j - 1) * std::size_t{w} + i;
            ASSERT_TRUE(same_bits(part[k], cam.ray(i, j))) << "width " << w << ", fov " << fov << ", pixel " << i << ", " << j;
            ASSERT_EQ(std::memcmp(&dirs[k], &part[k].direction, sizeof(glm::vec3)), 0)
                << "width " << w << ", fov " << fov << ", pixel " << i << ", " << j;
          }
          ++compared;
        }
    }
  EXPECT_GT(compared, 0u);
}

/// SeamLinearSampler over dense Cpu storage (fast interior paths, AVX kernel where it applies)
/// against the same samples in fetch-only storage (every tap through seam_fetch), through the
/// per-position and the block entry points, at random positions in and around the grid and at
/// its edges, NaN included.
template <class S, class P>
void expect_seam_sampler_paths_agree(const P& p) {
  using T = sample_traits<S>;
  constexpr std::size_t N = T::channels;
  constexpr std::size_t W = lightslab::detail::block_lanes;
  Rng rng("block_paths.seam");
  SCOPED_TRACE(seed_trace());
  const Extents<2> e = p.extents();
  Cpu<ImageMajor>::storage<S, 2> dense(e);
  std::vector<S> samples(dense.size());
  for (auto& s : samples) {
    Accum<N> a;
    for (auto& c : a) c = rng.uniformf(0.0f, 4.0f);
    s = T::store(a);
  }
  std::memcpy(static_cast<void*>(dense.data()), samples.data(), samples.size() * sizeof(S));
  const test::detail::NamedFetchOnlyStorage<S, 2> fetch(e, samples);
  const SeamLinearSampler<decltype(dense), P> fast(dense, p);
  const SeamLinearSampler<test::detail::NamedFetchOnlyStorage<S, 2>, P> generic(fetch, p);
  const float wx = static_cast<float>(e[0]), wy = static_cast<float>(e[1]);
  const float edges[] = {-2.0f, -1.0f, -0.5f, -0.0f, 0.0f, 0.25f, wx - 1.0f, wx - 0.5f, wx, wx + 1.0f,
                         std::numeric_limits<float>::quiet_NaN()};
  std::size_t compared = 0;
  for (int block = 0; block < 300; ++block) {
    float g[2][W];
    for (std::size_t k = 0; k < W; ++k) {
      g[0][k] = rng.coin(0.2) ? edges[rng.integer(0, 10)] : rng.uniformf(-1.5f, wx + 0.5f);
      g[1][k] = rng.coin(0.2) ? edges[rng.integer(0, 10)] * (wy / wx) : rng.uniformf(-1.5f, wy + 0.5f);
    }
    typename SeamLinearSampler<decltype(dense), P>::TapBlock taps;
    fast.taps(g, taps);
    for (std::size_t k = 0; k < W; ++k) {
      const glm::vec2 q(g[0][k], g[1][k]);
      const auto want = generic(q);
      const auto direct = fast(q);
      const auto blocked = fast(taps, k);
      ASSERT_TRUE(same_bits(want, direct)) << "at grid position " << q.x << ", " << q.y;
      ASSERT_TRUE(same_bits(want, blocked)) << "block lane " << k << " at grid position " << q.x << ", " << q.y;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 300 * W);
}

/// Vq's corner_block (the corner offsets of a block of lanes at once: gathers of index pairs
/// where the target has them) against corners() lane by lane, and LinearSampler's block path
/// (taps, then lane k) against its per-position path, bit for bit: random codewords and
/// indices (index type I), positions over the whole grid and past its edges (clamped taps,
/// the last block of odd extents, extents of one and two, where the paired index read meets
/// the padding index).
template <class S, std::unsigned_integral I>
void expect_vq_corner_block_matches_corners(const Extents<4>& e, std::size_t k, const std::string& salt) {
  using St = typename Vq<I, CubicBlock<2>>::template storage<S, 4>;
  using T = sample_traits<S>;
  constexpr std::size_t W = lightslab::detail::block_lanes;
  Rng rng(salt);
  St st(e, k);
  std::vector<S> block(St::block_volume);
  for (std::size_t c = 0; c < k; ++c) {
    for (auto& smp : block) {
      Accum<T::channels> a;
      for (auto& x : a) x = rng.uniformf(0.0f, 1.0f);
      smp = T::store(a);
    }
    st.set_codeword(c, block);
  }
  for (auto& i : st.indices()) i = static_cast<I>(rng.integer<std::size_t>(0, k - 1));
  ASSERT_TRUE(st.has_corner_block());
  const LinearSampler<St> sampler(st);
  static_assert(LinearSampler<St>::block_corners);
  std::array<std::uint32_t, 4> next{};
  for (std::size_t d = 0; d < 4; ++d) next[d] = e[d] > 1 ? 1u : 0u;
  std::size_t lanes = 0;
  // every lane of block n: corner_block's offsets are corners()' addresses, and the block path's
  // interpolation is the per-position one, bit for bit
  const auto check = [&](const float (&g)[4][W], int n) {
    typename LinearSampler<St>::TapBlock t;
    sampler.taps(g, t);
    const auto* origin = reinterpret_cast<const std::byte*>(st.corner_origin());  // offsets in bytes
    for (std::size_t j = 0; j < W; ++j) {
      Extents<4> i0;
      for (std::size_t d = 0; d < 4; ++d) i0[d] = static_cast<std::uint32_t>(t.i0[d][j]);
      const S* want[16];
      st.corners(i0, next, want);
      for (std::size_t c = 0; c < 16; ++c)
        ASSERT_EQ(reinterpret_cast<const S*>(origin + t.corner.at[c][j]), want[c]) << "block " << n << " lane " << j << " corner " << c;
      const glm::vec4 p(g[0][j], g[1][j], g[2][j], g[3][j]);
      const auto a = sampler(t, j), b = sampler(p);
      ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << "block " << n << " lane " << j;
      ++lanes;
    }
  };
  for (int n = 0; n < 400; ++n) {
    float g[4][W];
    for (std::size_t d = 0; d < 4; ++d)
      for (std::size_t j = 0; j < W; ++j) {
        const float top = static_cast<float>(e[d]) - 1.0f;
        const int kind = rng.integer<int>(0, 5);  // 0: below 0, 1: 0, 2: the top, 3: past it, else inside
        g[d][j] = kind == 0 ? -0.7f : kind == 1 ? 0.0f : kind == 2 ? top : kind == 3 ? top + 0.6f : rng.uniformf(0.0f, top);
      }
    check(g, n);
    if (::testing::Test::HasFatalFailure()) return;
  }
  EXPECT_EQ(lanes, 400 * W);
  // Rows: the lanes of a block share their positions in dimensions 1 to 3 and step along
  // dimension 0, as a frame's neighbouring pixels do (where corner_block reads each pair of
  // index rows from one window of the index array with AVX-512), with spreads up to past the
  // window's reach, now and then one lane off the row, rows at the array's end (a window past
  // it), and lanes clamped at both ends of dimension 0.
  std::size_t rows = 0;
  for (int n = 0; n < 400; ++n) {
    float g[4][W];
    const float top0 = static_cast<float>(e[0]) - 1.0f;
    const float step = std::array<float, 6>{0.0f, 0.3f, 1.0f, 2.0f, 4.2f, 5.0f}[rng.integer<std::size_t>(0, 5)];
    const float start = rng.uniformf(-2.0f, top0);
    for (std::size_t j = 0; j < W; ++j) g[0][j] = start + step * static_cast<float>(j);
    for (std::size_t d = 1; d < 4; ++d) {
      const float top = static_cast<float>(e[d]) - 1.0f;
      const float v = rng.integer<int>(0, 3) == 0 ? top : rng.uniformf(0.0f, top);  // the top: the array's end
      for (std::size_t j = 0; j < W; ++j) g[d][j] = v;
    }
    if (rng.integer<int>(0, 4) == 0) g[1][rng.integer<std::size_t>(0, W - 1)] = rng.uniformf(0.0f, static_cast<float>(e[1]) - 1.0f);
    check(g, 400 + n);
    if (::testing::Test::HasFatalFailure()) return;
    typename LinearSampler<St>::TapBlock t;
    sampler.taps(g, t);
    bool one_row = true;  // what the window needs: one row of blocks, spread at most 30 blocks
    int lo = t.i0[0][0] / 2, hi = lo;
    for (std::size_t j = 0; j < W; ++j) {
      for (std::size_t d = 1; d < 4; ++d) one_row = one_row && t.i0[d][j] == t.i0[d][0];
      lo = std::min(lo, t.i0[0][j] / 2);
      hi = std::max(hi, t.i0[0][j] / 2);
    }
    rows += one_row && hi - lo <= 30;
  }
  EXPECT_GT(rows, 100u) << "too few blocks of lanes in one row of blocks";
  EXPECT_EQ(lanes, 800 * W);
}

}  // namespace lightslab::test
