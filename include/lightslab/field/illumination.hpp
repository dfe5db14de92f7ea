// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Illumination<S, EnvMap, B>: the near-field illumination of the paper's section
/// 4.1: radiance light fields of the surroundings over the slabs of a SlabAtlas
/// (param/slab_atlas.hpp), one `LightField<S, TwoPlane, B>` per slab (captured with
/// bake/capture.hpp), and an optional environment map (any rank-2 field with an RGB value,
/// looked up by direction) for the rays that leave through none of the slabs.
///
/// It is what the two-pass renderer's pass 2 reads for `Ray4` codes baked in the atlas
/// (`AtlasRay4Code`, bake/bake.hpp): `lookup_coords` at the decoded atlas coordinates is a
/// quadrilinear lookup in the band's slab, or a lookup of the fallback band's direction in the
/// map; `lookup` of a ray (the background of a frame) encodes the ray in the atlas first. A band
/// with nothing to look up (the fallback band with no map) gives black.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "../core/error.hpp"
#include "../core/mesh.hpp"
#include "../core/parallel.hpp"
#include "../detail/env_map.hpp"
#include "../detail/simd.hpp"
#include "../param/slab_atlas.hpp"
#include "light_field.hpp"

namespace lightslab {

template <SampleType S, class EnvMap, class B = Cpu<>>
class Illumination {
 public:
  using slab_field = LightField<S, TwoPlane, B>;
  using fallback_type = EnvMap;  ///< the map the fallback band is looked up in
  using value_type = typename slab_field::value_type;
  using query_type = Ray;
  using coord_type = glm::vec4;
  static constexpr std::size_t rank = 4;
  static_assert(EnvMap::rank == 2, "Illumination: the fallback must be an environment map (a rank-2 field)");
  static_assert(std::same_as<typename EnvMap::value_type, value_type>,
                "Illumination: the fallback map and the slabs must decode to the same value type");

  /// The slab fields in the atlas's order; the atlas is made of their parameterizations.
  /// @throws Error when there are no slabs or too many (SlabAtlas).
  explicit Illumination(std::vector<slab_field> slabs, std::optional<EnvMap> fallback = std::nullopt)
      : atlas_(params_of(slabs)), slabs_(std::move(slabs)), fallback_(std::move(fallback)) {}

  const SlabAtlas& atlas() const noexcept { return atlas_; }
  std::span<const slab_field> slabs() const noexcept { return slabs_; }
  const slab_field& operator[](std::size_t k) const noexcept { return slabs_[k]; }
  const std::optional<EnvMap>& fallback() const noexcept { return fallback_; }
  /// Exchanges the fallback map (no re-bake: the codes do not depend on it).
  void set_fallback(std::optional<EnvMap> map) { fallback_ = std::move(map); }
  /// The free volume the slabs were captured from (bake/capture.hpp). When set, a ray looked up
  /// along (`lookup`: the background of a frame) whose line misses it reads the fallback map: the
  /// captured lines that pass by the volume start outside it, where the surroundings may be, and
  /// hold what is seen from there. Codes (`lookup_coords`) are not affected: the rays that leave
  /// an object inside the volume always pass through it.
  void set_free_volume(std::optional<Sphere> volume) noexcept { volume_ = volume; }
  const std::optional<Sphere>& free_volume() const noexcept { return volume_; }

  /// Bytes of the slabs' samples and of the map's.
  std::size_t size_bytes() const noexcept {
    std::size_t n = fallback_ ? fallback_->size_bytes() : 0;
    for (const auto& f : slabs_) n += f.size_bytes();
    return n;
  }

  /// Radiance at atlas coordinates.
  value_type at_coord(const glm::vec4& c) const noexcept {
    const std::size_t b = atlas_.band_of(c);
    if (b < slabs_.size()) return slabs_[b].at_coord(atlas_.local(c, b), Linear{});
    if (!fallback_) return value_type{};
    return fallback_->lookup(atlas_.fallback_direction(c), Linear{}).value;
  }

  /// Radiance along a ray (encoded in the atlas), with the atlas's status.
  Lookup<value_type> lookup(const Ray& r) const noexcept {
    const Encoded<4> e = encode(r);
    if (e.status != QueryStatus::ok) return {value_type{}, e.status};
    return {at_coord(e.coord), e.status};
  }

  /// Batch lookup at atlas coordinates (pass 2 of a frame of Ray4 codes). Within each chunk the
  /// coordinates are grouped by band and each slab's own batch lookup runs on its group.
  template <class F = Linear, ExecutionPolicy E = Parallel>
  void lookup_coords(std::span<const glm::vec4> coords, std::span<value_type> out, F = {}, const E& exec = {}) const {
    if (out.size() != coords.size()) throw Error("Illumination::lookup_coords: output size differs from input size");
    for_chunks(exec, coords.size(), [&](std::size_t b, std::size_t n) {
      lookup_chunk(coords.subspan(b, n), out.subspan(b, n), scratch());
    });
  }

  /// Batch lookup along rays (the background of a frame); status may be empty. Each chunk of
  /// rays is encoded and looked up in the calling thread's buffers, which hold one chunk (not
  /// the whole batch: they are kept from call to call).
  template <class F = Linear, ExecutionPolicy E = Parallel>
  void lookup(std::span<const Ray> rays, std::span<value_type> out, std::span<QueryStatus> status = {}, F = {},
              const E& exec = {}) const {
    if (out.size() != rays.size() || (!status.empty() && status.size() != rays.size()))
      throw Error("Illumination::lookup: output size differs from input size");
    for_chunks(exec, rays.size(), [&](std::size_t b, std::size_t n) {
      Scratch& s = scratch();
      std::vector<glm::vec4>& c = s.coords;
      std::vector<QueryStatus>& st = s.status;
      c.resize(n);
      st.resize(n);
      constexpr std::size_t W = detail::block_lanes;
      const Ray* q = rays.data() + b;
      std::size_t i = 0;
      Encoded<4> en[W];
      for (; i + W <= n; i += W) {  // whole blocks, then the chunk's tail ray by ray
        encode_block(q + i, en);
        for (std::size_t j = 0; j < W; ++j) c[i + j] = en[j].coord, st[i + j] = en[j].status;
      }
      for (; i < n; ++i) {
        const Encoded<4> one = encode(q[i]);
        c[i] = one.coord;
        st[i] = one.status;
      }
      const std::span<value_type> o = out.subspan(b, n);
      lookup_chunk(std::span<const glm::vec4>(c), o, s);
      for (i = 0; i < n; ++i) {
        if (st[i] != QueryStatus::ok) o[i] = value_type{};
        if (!status.empty()) status[b + i] = st[i];
      }
    });
  }

 private:
  /// The atlas's coordinates of a ray, in the fallback band when its line misses the free volume.
  Encoded<4> encode(const Ray& r) const noexcept {
    if (volume_) {
      // A valid ray whose line misses the volume gets its direction's fallback coordinates
      // whatever slab would hold it (atlas_.encode gives those for one no slab holds): tested
      // first, it saves the slabs' encodes of most background rays.
      glm::vec3 d(0.0f);  // of any finite non-zero length: denormal to FLT_MAX
      if (all_finite(r.origin) && detail::unit_direction(r.direction, d)) {
        const glm::vec3 f = r.origin - volume_->center;
        // through detail::madd: as encode_block's lanes
        using detail::madd;
        const float t = madd(f.z, d.z, madd(f.y, d.y, f.x * d.x));
        const float cx = madd(-t, d.x, f.x), cy = madd(-t, d.y, f.y), cz = madd(-t, d.z, f.z);
        if (madd(cz, cz, madd(cy, cy, cx * cx)) > volume_->radius * volume_->radius) return atlas_.encode_fallback(d);
      }
    }
    return atlas_.encode(r);
  }

  /// encode of detail::block_lanes rays at once, bit for bit (the volume's test in lanes, then
  /// SlabAtlas::encode_block and encode_fallback_lanes). @pre q points at detail::block_lanes rays
  void encode_block(const Ray* q, Encoded<4>* out) const noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
    if (!volume_) return atlas_.encode_block(q, out);
    using detail::f32xN;
    using detail::madd;
    f32xN in[6];
    detail::load_soa<6>(q, in);
    f32xN dx, dy, dz;
    const detail::i32xN unit = detail::unit_direction(in[3], in[4], in[5], dx, dy, dz);
    auto finite = [](f32xN x) { return (x <= 3.402823466e+38f) & (x >= -3.402823466e+38f); };
    const f32xN fx = in[0] - volume_->center.x, fy = in[1] - volume_->center.y, fz = in[2] - volume_->center.z;
    const f32xN t = madd(fz, dz, madd(fy, dy, fx * dx));
    const f32xN cx = madd(-t, dx, fx), cy = madd(-t, dy, fy), cz = madd(-t, dz, fz);
    const auto miss = unit & finite(in[0]) & finite(in[1]) & finite(in[2]) &
                      (madd(cz, cz, madd(cy, cy, cx * cx)) > volume_->radius * volume_->radius);
    const unsigned fallback = detail::mask_bits(miss);
    if (fallback != (1u << detail::block_lanes) - 1u) atlas_.encode_block(q, out);  // (some lanes' work is discarded)
    if (fallback) atlas_.encode_fallback_lanes(dx, dy, dz, out, fallback);
#else
    for (std::size_t i = 0; i < detail::block_lanes; ++i) out[i] = encode(q[i]);
#endif
  }

  /// The rays of one chunk of the batch lookups: the most a thread's buffers hold.
  static constexpr std::size_t chunk_rays = 4096;

  /// A thread's buffers for the batch lookups (kept, so that a frame's chunks allocate nothing;
  /// each holds one chunk).
  struct Scratch {
    std::vector<std::vector<std::uint32_t>> idx;  ///< lookup_coords: each band's coordinates
    std::vector<glm::vec4> q;
    std::vector<value_type> v;
    std::vector<glm::vec3> dirs;
    std::vector<glm::vec4> coords;  ///< lookup: the rays' atlas coordinates
    std::vector<QueryStatus> status;
  };
  /// fn(begin, count) over [0, n) in chunks of at most chunk_rays, on exec's threads (a Serial
  /// call, or one pool chunk of a grain above chunk_rays, is cut into such chunks too).
  template <ExecutionPolicy E, class Fn>
  static void for_chunks(const E& exec, std::size_t n, Fn&& fn) {
    parallel_for(exec, n, chunk_rays, [&](std::size_t b, std::size_t e) {
      for (std::size_t c = b; c < e; c += chunk_rays) fn(c, std::min(chunk_rays, e - c));
    });
  }

  /// One chunk of lookup_coords, in `s` (its coords and status are the caller's: not used here).
  void lookup_chunk(std::span<const glm::vec4> coords, std::span<value_type> out, Scratch& s) const {
    s.idx.resize(atlas_.band_count());
    for (auto& list : s.idx) list.clear();
    for (std::size_t i = 0; i < coords.size(); ++i) s.idx[atlas_.band_of(coords[i])].push_back(static_cast<std::uint32_t>(i));
    for (std::size_t k = 0; k < slabs_.size(); ++k) {
      const std::vector<std::uint32_t>& idx = s.idx[k];
      if (idx.empty()) continue;
      s.q.resize(idx.size());
      s.v.resize(idx.size());
      for (std::size_t j = 0; j < idx.size(); ++j) s.q[j] = atlas_.local(coords[idx[j]], k);
      slabs_[k].lookup_coords(std::span<const glm::vec4>(s.q), std::span(s.v), Linear{}, Serial{});
      for (std::size_t j = 0; j < idx.size(); ++j) out[idx[j]] = s.v[j];
    }
    // the fallback band's directions, looked up in the map as one batch (its per-direction
    // lookup's bits)
    const std::vector<std::uint32_t>& fb = s.idx.back();
    if (fb.empty()) return;
    if (!fallback_) {
      for (const std::uint32_t i : fb) out[i] = value_type{};
      return;
    }
    s.dirs.resize(fb.size());
    s.v.resize(fb.size());
    for (std::size_t j = 0; j < fb.size(); ++j) s.dirs[j] = atlas_.fallback_direction(coords[fb[j]]);
    fallback_->lookup(std::span<const glm::vec3>(s.dirs), std::span(s.v), {}, Linear{}, Serial{});
    for (std::size_t j = 0; j < fb.size(); ++j) out[fb[j]] = s.v[j];
  }

  static Scratch& scratch() {
    static thread_local Scratch s;
    return s;
  }

  static std::vector<TwoPlane> params_of(const std::vector<slab_field>& slabs) {
    std::vector<TwoPlane> p;
    p.reserve(slabs.size());
    for (const auto& f : slabs) p.push_back(f.param());
    return p;
  }

  SlabAtlas atlas_;
  std::vector<slab_field> slabs_;
  std::optional<EnvMap> fallback_;
  std::optional<Sphere> volume_;
};

}  // namespace lightslab
