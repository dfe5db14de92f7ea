// SPDX-License-Identifier: MIT
/// @file
/// Baking geometry light fields: every sample of a two-plane field is the line through its (s,t)
/// and (u,v) points, traced through the scene (bake/tracer.hpp) and stored as a Code.
///
/// The Code is a compile-time choice; `bake_code<Code>` says how a trace becomes one:
///  - `Covered<Direction3<T>>`: the outgoing direction, coverage 1 where the line hit an object
///    and 0 (a zeroed sample) where it missed. Paths that end `leak` or `bounce_limit` are stored
///    with coverage 1 and a zero direction (which decodes to the zero vector: light that never got
///    out), and counted in BakeStats: never stored as if they were valid.
///  - `Direction3<T>`: the outgoing direction everywhere (the incoming one for misses).
///  - `Covered<Reflection<T>>` / `Reflection<T>`: the reflection part (first-surface mirror
///    direction and its Fresnel reflectance), for the paper's section 4.2 combination.
///  - `Covered<TexCoord2<T>>` in an environment map's coordinates: made by the code maker
///    `EnvCoordCode<T, P>{param}`, passed to `bake(tracer, slabs, options, maker)`.
///  - `Covered<Ray4<T>>` in an illumination light field's SlabAtlas: `AtlasRay4Code<T>{atlas}`.
///  - `Covered<Surface<T>>`: the first surface's normal and distance, for relighting.
/// A user adds a code by specializing `bake_code` (a static `Code make(const TraceResult&, const
/// Ray& line)`), or with a code maker (any callable object of (TraceResult, Ray) -> code). A
/// maker may also make a batch at once (`make_block`, BlockCodeMaker: the map and atlas codes
/// encode their rays in SIMD lanes that way, the same bits as one at a time).
///
/// Each line is traced from outside the scene's bounding sphere (its origin moved back along the
/// line), so the whole line is followed whatever the slab's placement. Baking runs in parallel
/// over blocks of (u,v) rows, their lines traced in coherent packets of 4x4, reports progress with
/// an estimate of the time left, can be cancelled (throws `Cancelled`), and can bake one part of
/// the (s,t) grid (`BakePart`): part i of n holds the t rows [floor(i nt / n), floor((i+1) nt / n))
/// of every slab. Each sample depends only on its own line, so parts merge bit-identically into
/// the single bake, and `bake_into` bakes parts into fields the caller already holds (a bake in
/// chunks, saved between them, resumed later).
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <concepts>
#include <cstdint>
#include <functional>
#include <mutex>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>

#include "../core/error.hpp"
#include "../core/parallel.hpp"
#include "../detail/env_map.hpp"
#include "../detail/simd.hpp"
#include "../field/light_field.hpp"
#include "../field/part.hpp"
#include "../field/slab_set.hpp"
#include "../param/slab_atlas.hpp"
#include "../param/two_plane.hpp"
#include "../sample/covered.hpp"
#include "../sample/direction3.hpp"
#include "../sample/ray4.hpp"
#include "../sample/reflection.hpp"
#include "../sample/surface.hpp"
#include "../sample/texcoord2.hpp"
#include "tracer.hpp"

namespace lightslab {

/// How a trace becomes a stored code. Specialize for new codes.
template <class Code>
struct bake_code;

template <StorageScalar T>
struct bake_code<Covered<Direction3<T>>> {
  static Covered<Direction3<T>> make(const TraceResult& r, const Ray&) noexcept {
    using tr = sample_traits<Covered<Direction3<T>>>;
    if (!r.hit()) return tr::encode({glm::vec3(0.0f), 0.0f});
    if (!r.valid()) return tr::encode({glm::vec3(0.0f), 1.0f});
    return tr::encode({r.out.direction, 1.0f});
  }
};

template <StorageScalar T>
struct bake_code<Direction3<T>> {
  static Direction3<T> make(const TraceResult& r, const Ray& line) noexcept {
    using tr = sample_traits<Direction3<T>>;
    if (!r.hit()) return tr::encode(glm::normalize(line.direction));
    if (!r.valid()) return tr::encode(glm::vec3(0.0f));
    return tr::encode(r.out.direction);
  }
};

template <StorageScalar T>
struct bake_code<Covered<Reflection<T>>> {
  static Covered<Reflection<T>> make(const TraceResult& r, const Ray&) noexcept {
    using tr = sample_traits<Covered<Reflection<T>>>;
    if (!r.hit()) return tr::encode({ReflectionValue{}, 0.0f});
    return tr::encode({ReflectionValue{r.reflected, r.fresnel}, 1.0f});
  }
};

template <StorageScalar T>
struct bake_code<Reflection<T>> {
  static Reflection<T> make(const TraceResult& r, const Ray&) noexcept {
    using tr = sample_traits<Reflection<T>>;
    if (!r.hit()) return tr::encode(ReflectionValue{});
    return tr::encode(ReflectionValue{r.reflected, r.fresnel});
  }
};

/// The first surface, for relighting (render/relight.hpp): its shading normal facing the line and
/// the distance from the line's (s,t) point to it; coverage 1 where the line hit. A tracer that
/// stops at the first surface (max_interactions = 1) bakes it fastest.
template <StorageScalar T>
struct bake_code<Covered<Surface<T>>> {
  static Covered<Surface<T>> make(const TraceResult& r, const Ray& line) noexcept {
    using tr = sample_traits<Covered<Surface<T>>>;
    if (!r.hit()) return tr::encode({SurfaceValue{}, 0.0f});
    const glm::vec3 d = glm::normalize(line.direction);
    return tr::encode({SurfaceValue{r.first_normal, glm::dot(r.first_point - line.origin, d)}, 1.0f});
  }
};

/// A code the bakers can produce.
template <class Code>
concept BakeableCode = SampleType<Code> && requires(const TraceResult& r, const Ray& l) {
  { bake_code<Code>::make(r, l) } -> std::same_as<Code>;
};

/// A code maker: an object (it may hold state, e.g. the environment map parameterization the code
/// is written in) that turns a trace and its line into a stored code. `code_maker_result_t<M>` is
/// the code. Makers are called concurrently and must be safe to call from several threads.
template <class M>
concept CodeMaker = std::copy_constructible<M> && requires(const M& m, const TraceResult& r, const Ray& l) {
  { m(r, l) } -> SampleType;
};

template <class M>
using code_maker_result_t = std::remove_cvref_t<decltype(std::declval<const M&>()(std::declval<const TraceResult&>(),
                                                                                   std::declval<const Ray&>()))>;

/// A code maker that also makes a batch at once: `m.make_block(r, l, n, out)` sets out[i] to
/// m(r[i], l[i]) bit for bit for i < n (AtlasRay4Code: the rays encoded in lanes). The bakers
/// use it where a maker has it.
template <class M>
concept BlockCodeMaker = CodeMaker<M> && requires(const M& m, const TraceResult* r, const Ray* l, std::size_t n,
                                                  code_maker_result_t<M>* out) { m.make_block(r, l, n, out); };

/// The maker of a BakeableCode: `bake_code<Code>::make`.
template <BakeableCode Code>
struct DefaultCode {
  Code operator()(const TraceResult& r, const Ray& line) const noexcept { return bake_code<Code>::make(r, line); }
};

/// `Covered<TexCoord2<T>>` in the coordinates of the environment-map parameterization P: the
/// outgoing direction, encoded by P (param/), so pass 2 is a plain 2D texture lookup in a map of
/// the same parameterization, with no per-pixel trigonometry (the paper's codes). Coverage is 1
/// where the line hit and 0 where it missed. A coordinate code cannot say "dark": paths that end
/// `leak` or `bounce_limit` are stored at the coordinates of the direction the path last
/// travelled in (counted in BakeStats, as always); bake a `Covered<Direction3<T>>` code where
/// they matter. The coordinates are P's normalized ones, so they do not depend on P's resolution:
/// any map of parameterization P may be used with the field.
template <StorageScalar T, Parameterization P>
  requires(P::rank == 2 && std::same_as<typename P::query_type, glm::vec3>)
struct EnvCoordCode {
  P param;
  using code_type = Covered<TexCoord2<T>>;
  code_type operator()(const TraceResult& r, const Ray&) const noexcept {
    using tr = sample_traits<code_type>;
    if (!r.hit()) return tr::encode({glm::vec2(0.0f), 0.0f});
    const Encoded<2> e = param.encode(r.out.direction);
    return tr::encode({e.coord, 1.0f});
  }
  /// operator() of n traces at once, bit for bit: the hits' directions encoded
  /// detail::block_lanes at a time (detail::encode_block: in lanes where P has them).
  void make_block(const TraceResult* r, const Ray*, std::size_t n, code_type* out) const noexcept {
    using tr = sample_traits<code_type>;
    constexpr std::size_t W = detail::block_lanes;
    alignas(64) float x[W], y[W], z[W], u[W], v[W];
    QueryStatus st[W];
    std::size_t at[W];
    std::size_t m = 0;
    const auto flush = [&] {
      for (std::size_t j = m; j < W; ++j) x[j] = x[0], y[j] = y[0], z[j] = z[0];  // padded with a hit's
      detail::encode_block(param, x, y, z, u, v, st);
      for (std::size_t j = 0; j < m; ++j) out[at[j]] = tr::encode({glm::vec2(u[j], v[j]), 1.0f});
      m = 0;
    };
    for (std::size_t i = 0; i < n; ++i) {
      if (!r[i].hit()) {
        out[i] = tr::encode({glm::vec2(0.0f), 0.0f});
        continue;
      }
      const glm::vec3& d = r[i].out.direction;
      x[m] = d.x, y[m] = d.y, z[m] = d.z;
      at[m++] = i;
      if (m == W) flush();
    }
    if (m > 0) flush();
  }
};

/// `Covered<Ray4<T>>` in the coordinates of a SlabAtlas (param/slab_atlas.hpp): the outgoing ray
/// (its origin the last surface point, its direction the way it leaves) as (u, v, s', t) in the
/// slab of the illumination light field that holds it, or, where no slab does, its direction in
/// the atlas's fallback band: the per-sample flag that pass 2 looks the ray up in an environment
/// map instead (field/illumination.hpp). Coverage is 1 where the line hit and 0 where it missed.
/// As for EnvCoordCode, paths that end `leak` or `bounce_limit` are stored as the ray they last
/// travelled along (and counted in BakeStats).
template <StorageScalar T>
struct AtlasRay4Code {
  SlabAtlas atlas;
  using code_type = Covered<Ray4<T>>;
  code_type operator()(const TraceResult& r, const Ray&) const noexcept {
    using tr = sample_traits<code_type>;
    if (!r.hit()) return tr::encode({glm::vec4(0.0f), 0.0f});
    const Encoded<4> e = atlas.encode(r.out);
    return tr::encode({e.coord, 1.0f});
  }
  /// operator() of n traces at once, bit for bit: the hits' outgoing rays encoded
  /// detail::block_lanes at a time (SlabAtlas::encode_block, encode's bits).
  void make_block(const TraceResult* r, const Ray*, std::size_t n, code_type* out) const noexcept {
    using tr = sample_traits<code_type>;
    constexpr std::size_t W = detail::block_lanes;
    Ray rays[W];
    std::size_t at[W];
    std::size_t m = 0;
    const auto flush = [&] {
      for (std::size_t j = m; j < W; ++j) rays[j] = rays[0];  // a short block padded with a hit's ray
      Encoded<4> e[W];
      atlas.encode_block(rays, e);
      for (std::size_t j = 0; j < m; ++j) out[at[j]] = tr::encode({e[j].coord, 1.0f});
      m = 0;
    };
    for (std::size_t i = 0; i < n; ++i) {
      if (!r[i].hit()) {
        out[i] = tr::encode({glm::vec4(0.0f), 0.0f});
        continue;
      }
      rays[m] = r[i].out;
      at[m++] = i;
      if (m == W) flush();
    }
    if (m > 0) flush();
  }
};

/// Part `index` of `count` of a bake over the (s,t) grid (field/part.hpp).
using BakePart = PartRange;

/// Thrown when a bake is cancelled; the field is then partly written and must not be used.
class Cancelled : public Error {
 public:
  Cancelled() : Error("bake cancelled") {}
};

struct BakeStats {
  std::uint64_t lines = 0;         ///< samples baked (lines traced)
  std::uint64_t segments = 0;      ///< intersection queries traced (every segment counts)
  std::uint64_t hits = 0;          ///< lines that met an object
  std::uint64_t misses = 0;
  std::uint64_t bounce_limit = 0;  ///< paths still inside after the allowed interactions
  std::uint64_t leaks = 0;         ///< paths that found the geometry open
  double seconds = 0.0;
  double segments_per_second() const noexcept { return seconds > 0.0 ? double(segments) / seconds : 0.0; }
  BakeStats& operator+=(const BakeStats& o) noexcept {
    lines += o.lines;
    segments += o.segments;
    hits += o.hits;
    misses += o.misses;
    bounce_limit += o.bounce_limit;
    leaks += o.leaks;
    seconds += o.seconds;
    return *this;
  }
};

struct BakeProgress {
  std::uint64_t done = 0, total = 0;  ///< samples
  double elapsed_seconds = 0.0;
  double remaining_seconds = 0.0;     ///< estimate from the rate so far
};

struct BakeOptions {
  Parallel exec{};
  /// Called now and then (at most about 10 times a second, and once at the end), from one thread
  /// at a time.
  std::function<void(const BakeProgress&)> progress;
  /// When set and it becomes true, the bake stops early and throws Cancelled.
  const std::atomic<bool>* cancel = nullptr;
  BakePart part{};
};

template <SampleType Code>
struct BakeResult {
  std::vector<LightField<Code, TwoPlane, Cpu<>>> slabs;
  BakeStats stats;
};

namespace detail {

/// The lines through n samples' rays q[i], each with its origin moved back (in double) to just
/// outside the scene's bounding sphere, and its direction normalized in double: out[i]. Plain
/// loops over lanes (through madd and sqrt_lanes, detail/simd.hpp), which compilers vectorize.
inline void lines_from_outside(const Ray* q, std::size_t n, const glm::dvec3& center, double radius, Ray* out) noexcept {
  constexpr std::size_t B = 64;
  const double reach = radius * 1.01;
  double ox[B], oy[B], oz[B], dx[B], dy[B], dz[B], len[B];
  for (std::size_t b = 0; b < n; b += B) {
    const std::size_t m = std::min(B, n - b);
    for (std::size_t i = 0; i < m; ++i) {
      const Ray& r = q[b + i];
      ox[i] = r.origin.x, oy[i] = r.origin.y, oz[i] = r.origin.z;
      dx[i] = r.direction.x, dy[i] = r.direction.y, dz[i] = r.direction.z;
    }
    for (std::size_t i = 0; i < m; ++i) len[i] = madd(dz[i], dz[i], madd(dy[i], dy[i], dx[i] * dx[i]));
    sqrt_lanes(len, m);
    for (std::size_t i = 0; i < m; ++i) {
      const double inv = 1.0 / len[i];
      dx[i] *= inv, dy[i] *= inv, dz[i] *= inv;
      const double along = madd(center.z - oz[i], dz[i], madd(center.y - oy[i], dy[i], (center.x - ox[i]) * dx[i]));
      const double back = (along - reach) - 1e-6;
      const double s = back < 0.0 ? back : 0.0;  // never forward
      ox[i] = madd(s, dx[i], ox[i]), oy[i] = madd(s, dy[i], oy[i]), oz[i] = madd(s, dz[i], oz[i]);
    }
    for (std::size_t i = 0; i < m; ++i)
      out[b + i] = Ray{{static_cast<float>(ox[i]), static_cast<float>(oy[i]), static_cast<float>(oz[i])},
                       {static_cast<float>(dx[i]), static_cast<float>(dy[i]), static_cast<float>(dz[i])}};
  }
}

/// The line through a sample, with its origin moved back outside the scene's bounding sphere.
inline Ray line_from_outside(const Ray& q, const glm::dvec3& center, double radius) noexcept {
  Ray out;
  lines_from_outside(&q, 1, center, radius, &out);
  return out;
}

/// The rays of the samples (u[i], v[i], s, t) of a two-plane slab (LightField::sample_query's,
/// into queries) and their lines moved back outside the sphere (center, radius) (into lines):
/// what the bakers trace, bit for bit as line_from_outside(field.sample_query(...)).
inline void sample_lines(const TwoPlane& slab, std::uint32_t s, std::uint32_t t, const std::uint32_t* u,
                         const std::uint32_t* v, std::size_t n, const glm::dvec3& center, double radius, Ray* queries,
                         Ray* lines) noexcept {
  slab.decode_grid_fan(s, t, u, v, n, queries);
  lines_from_outside(queries, n, center, radius, lines);
}

class ProgressReporter {
 public:
  ProgressReporter(const BakeOptions& o, std::uint64_t total) : opt_(o), total_(total) {}
  void add(std::uint64_t n) {
    const std::uint64_t done = done_.fetch_add(n, std::memory_order_relaxed) + n;
    if (!opt_.progress) return;
    const auto now = clock::now();
    std::unique_lock lk(m_, std::try_to_lock);
    if (!lk.owns_lock() || now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    opt_.progress(make(done, now));
  }
  void finish() {
    if (opt_.progress) opt_.progress(make(done_.load(), clock::now()));
  }
  double elapsed() const { return std::chrono::duration<double>(clock::now() - start_).count(); }

 private:
  using clock = std::chrono::steady_clock;
  BakeProgress make(std::uint64_t done, clock::time_point now) const {
    BakeProgress p;
    p.done = done;
    p.total = total_;
    p.elapsed_seconds = std::chrono::duration<double>(now - start_).count();
    p.remaining_seconds = done > 0 ? p.elapsed_seconds * double(total_ - std::min(done, total_)) / double(done) : 0.0;
    return p;
  }
  const BakeOptions& opt_;
  std::uint64_t total_;
  std::atomic<std::uint64_t> done_{0};
  std::mutex m_;
  clock::time_point start_ = clock::now(), last_ = start_;
};

}  // namespace detail

namespace detail {

/// The checks the bakers share: a part that is a part, and something to bake.
inline void check_bake_request(const char* who, const BakePart& part, std::size_t slabs, const char* none) {
  if (part.count == 0 || part.index >= part.count)
    throw Error(std::string(who) + ": part " + std::to_string(part.index) + "/" + std::to_string(part.count) +
                " is not a part (want 0 <= i < n)");
  if (slabs == 0) throw Error(std::string(who) + ": " + none);
}

}  // namespace detail

/// Bakes into fields the caller already holds: the t rows of the part `options.part` of each
/// field (each with its own slab, `field.param()`), every sample made by `make`; samples outside
/// the part are left as they are. This is the one loop of the bakers: `bake` creates zeroed
/// fields and calls it. Baking the parts 0/n .. n-1/n into the same fields, in any order and
/// with any n, gives exactly the samples of one whole bake (each sample depends only on its
/// line), and the parts' statistics add up to the whole bake's (seconds aside), so a long bake
/// can be done in chunks, saved between them and resumed (lightslab bake --checkpoint).
/// @returns the statistics of the rows baked by this call only.
/// @throws Error for a bad part or an empty span of fields; Cancelled when cancelled (the part's
///         rows are then partly written: bake the part again).
template <CodeMaker Maker, SampleType Code>
  requires std::same_as<Code, code_maker_result_t<Maker>>
BakeStats bake_into(const Tracer& tracer, std::span<LightField<Code, TwoPlane, Cpu<>>> fields,
                    const BakeOptions& options, const Maker& make) {
  detail::check_bake_request("bake_into", options.part, fields.size(), "no fields to bake into (an empty span)");

  // Work items: blocks of `block` rows of u (consecutive v) at one (s,t), over every slab's part
  // of the t range. A block's lines are traced in 4x4 (u,v) tiles, so each packet of 16 holds
  // lines from one eye point through a compact patch of the (u,v) plane: coherent first segments.
  constexpr std::uint32_t block = 4;
  struct Span {
    std::size_t slab;
    std::uint32_t t0, t1;
    std::uint64_t first_item;
  };
  std::vector<Span> spans;
  std::uint64_t items = 0, samples = 0;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    const auto e = fields[k].extents();
    const auto [t0, t1] = options.part.t_rows(e[3]);
    const std::uint64_t vblocks = (e[1] + block - 1) / block;
    spans.push_back({k, t0, t1, items});
    items += std::uint64_t{t1 - t0} * vblocks * e[2];
    samples += std::uint64_t{t1 - t0} * e[1] * e[2] * e[0];
  }

  const glm::dvec3 center = tracer.scene().origin();
  const double radius = tracer.scene().radius();
  detail::ProgressReporter progress(options, samples);
  std::mutex stats_m;
  BakeStats total;
  std::atomic<bool> stopped{false};

  parallel_for(options.exec, items, 2, [&](std::size_t begin, std::size_t end) {
    if (stopped.load(std::memory_order_relaxed) ||
        (options.cancel && options.cancel->load(std::memory_order_relaxed))) {
      stopped.store(true, std::memory_order_relaxed);
      return;
    }
    BakeStats local;
    // Scratch kept by each thread across chunks and bakes (a chunk is two work items: allocating
    // and zeroing its buffers anew cost about 2% of a sphere's bake).
    thread_local std::vector<Ray> lines, queries;
    thread_local std::vector<std::uint32_t> us, vs;  // the (u,v) indices of a work item's lines, in tracing order
    thread_local std::vector<TraceResult> traced;
    std::size_t si = 0;
    for (std::size_t item = begin; item < end; ++item) {
      if (options.cancel && options.cancel->load(std::memory_order_relaxed)) {  // also within a chunk
        stopped.store(true, std::memory_order_relaxed);
        return;
      }
      while (si + 1 < spans.size() && spans[si + 1].first_item <= item) ++si;
      const Span& sp = spans[si];
      auto& field = fields[sp.slab];
      const auto e = field.extents();
      const std::uint64_t vblocks = (e[1] + block - 1) / block;
      std::uint64_t r = item - sp.first_item;
      const auto v0 = static_cast<std::uint32_t>(r % vblocks * block);
      r /= vblocks;
      const auto s_index = static_cast<std::uint32_t>(r % e[2]);
      const auto t_index = static_cast<std::uint32_t>(sp.t0 + r / e[2]);
      const std::uint32_t nv = std::min(block, e[1] - v0);
      us.clear();
      vs.clear();
      for (std::uint32_t u0 = 0; u0 < e[0]; u0 += 4)
        for (std::uint32_t v = v0; v < v0 + nv; ++v)
          for (std::uint32_t u = u0; u < std::min(u0 + 4, e[0]); ++u) {
            us.push_back(u);
            vs.push_back(v);
          }
      const std::size_t n = us.size();
      lines.resize(n);
      queries.resize(n);
      traced.resize(n);
      detail::sample_lines(field.param(), s_index, t_index, us.data(), vs.data(), n, center, radius, queries.data(),
                           lines.data());
      tracer.trace(lines, traced);
      for (std::size_t i = 0; i < n; ++i) {
        const TraceResult& t = traced[i];
        local.segments += t.segments;
        local.hits += t.hit();
        local.misses += !t.hit();
        local.bounce_limit += t.end == PathEnd::bounce_limit;
        local.leaks += t.end == PathEnd::leak;
      }
      if constexpr (BlockCodeMaker<Maker>) {
        thread_local std::vector<Code> codes;
        codes.resize(n);
        make.make_block(traced.data(), queries.data(), n, codes.data());
        for (std::size_t i = 0; i < n; ++i) field.set({us[i], vs[i], s_index, t_index}, codes[i]);
      } else {
        for (std::size_t i = 0; i < n; ++i) field.set({us[i], vs[i], s_index, t_index}, make(traced[i], queries[i]));
      }
      local.lines += n;
    }
    progress.add(local.lines);
    std::lock_guard lk(stats_m);
    total += local;
  });
  if (stopped.load() || (options.cancel && options.cancel->load())) throw Cancelled();
  progress.finish();
  total.seconds = progress.elapsed();
  return total;
}

/// Bakes into fields the caller holds with the code's own maker (`bake_code<Code>`).
template <BakeableCode Code>
BakeStats bake_into(const Tracer& tracer, std::span<LightField<Code, TwoPlane, Cpu<>>> fields,
                    const BakeOptions& options = {}) {
  return bake_into(tracer, fields, options, DefaultCode<Code>{});
}

/// Bakes every slab (the part `options.part` of each) with one tracer, each sample made by `make`,
/// into new zeroed fields (rows outside the part stay zero): `bake_into` on fresh fields.
/// @throws Error for a bad part or no slabs, Cancelled when cancelled.
template <CodeMaker Maker, class Code = code_maker_result_t<Maker>>
BakeResult<Code> bake(const Tracer& tracer, std::span<const TwoPlane> slabs, const BakeOptions& options,
                      const Maker& make) {
  detail::check_bake_request("bake", options.part, slabs.size(), "no slabs to bake");
  BakeResult<Code> result;
  result.slabs.reserve(slabs.size());
  for (const auto& p : slabs) result.slabs.emplace_back(p);
  result.stats = bake_into(tracer, std::span<LightField<Code, TwoPlane, Cpu<>>>(result.slabs), options, make);
  return result;
}

/// Bakes every slab with the code's own maker (`bake_code<Code>`).
template <BakeableCode Code>
BakeResult<Code> bake(const Tracer& tracer, std::span<const TwoPlane> slabs, const BakeOptions& options = {}) {
  return bake(tracer, slabs, options, DefaultCode<Code>{});
}

/// Bakes one slab.
template <BakeableCode Code>
BakeResult<Code> bake(const Tracer& tracer, const TwoPlane& slab, const BakeOptions& options = {}) {
  return bake<Code>(tracer, std::span<const TwoPlane>(&slab, 1), options);
}

/// Bakes one slab with a code maker.
template <CodeMaker Maker>
BakeResult<code_maker_result_t<Maker>> bake(const Tracer& tracer, const TwoPlane& slab, const BakeOptions& options,
                                            const Maker& make) {
  return bake(tracer, std::span<const TwoPlane>(&slab, 1), options, make);
}

}  // namespace lightslab
