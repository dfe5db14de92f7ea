// SPDX-License-Identifier: MIT
/// @file
/// lightslab::SlabAtlas: the parameterization of rays that a `Ray4` geometry field is coded in
/// when its illumination is a light field of several two-plane slabs (the paper's section 4.1,
/// with as many slabs as it takes to cover every direction in which rays leave the object), plus
/// an environment map for the rays that leave through none of them.
///
/// The four normalized coordinates (u, v, s', t) of a `Ray4` code address one of B = K + 1
/// *bands* of the s' axis: band k < K is slab k, whose own (u, v, s, t) sit at
///     s' = (k + m + s (1 - 2m)) / B,   m = band_margin,
/// and band K is the *fallback* band, which holds the ray's direction as octahedral coordinates
/// (u, v) (param/octahedral.hpp; s' at the band's centre, t = 1/2): the ray is then looked up by
/// direction in an environment map. The margin keeps the bands apart after interpolation and
/// quantization (2 codes of an 8-bit channel for B = 2). The fallback band is always present,
/// so a code does not depend on whether a map is given at render time.
///
/// Slab choice: a ray is coded in the slab whose travel axis is closest to its direction among
/// the slabs that hold it (`encode` status ok in that slab: it crosses both rectangles, forwards);
/// a ray no slab holds goes to the fallback band. Decoding gives the slab's ray (from its (s,t)
/// point, towards its (u,v) point) or, in the fallback band, the ray from `center()` along the
/// stored direction.
///
/// Precision: s' spends log2(B) bits of the channel on the band, so a half-float code resolves
/// s within about B / 2^11 of a slab's extent, an 8-bit one within B / 255 (the paper's 8-bit
/// codes are for one slab: B = 2 here).
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec4.hpp>

#include "../concepts/parameterization.hpp"
#include "../core/error.hpp"
#include "../core/ray.hpp"
#include "../detail/env_map.hpp"
#include "../detail/simd.hpp"
#include "octahedral.hpp"
#include "two_plane.hpp"

namespace lightslab {

class SlabAtlas {
 public:
  static constexpr std::size_t rank = 4;
  using query_type = Ray;
  using coord_type = glm::vec4;  ///< (u, v, s', t)
  /// The empty part of each band at either end, as a fraction of the band.
  static constexpr float band_margin = 1.0f / 32.0f;
  /// The most slabs an atlas holds.
  static constexpr std::size_t max_slabs = 64;

  /// @throws Error when there are no slabs or more than max_slabs.
  explicit SlabAtlas(std::vector<TwoPlane> slabs) : slabs_(std::move(slabs)), oct_(1, 1) {
    if (slabs_.empty()) throw Error("SlabAtlas: needs at least one slab");
    if (slabs_.size() > max_slabs)
      throw Error("SlabAtlas: " + std::to_string(slabs_.size()) + " slabs, at most " + std::to_string(max_slabs));
    axes_.reserve(slabs_.size());
    glm::vec3 c(0.0f);
    for (const auto& p : slabs_) {
      axes_.push_back(p.uv_plane().z > p.st_plane().z ? p.frame().z : -p.frame().z);
      c += p.frame().origin;
    }
    center_ = c / static_cast<float>(slabs_.size());
    bands_ = static_cast<float>(slabs_.size() + 1);
  }

  std::size_t slab_count() const noexcept { return slabs_.size(); }
  /// K + 1: the slabs and the fallback band.
  std::size_t band_count() const noexcept { return slabs_.size() + 1; }
  std::size_t fallback_band() const noexcept { return slabs_.size(); }
  const TwoPlane& slab(std::size_t k) const noexcept { return slabs_[k]; }
  const std::vector<TwoPlane>& slabs() const noexcept { return slabs_; }
  /// The mean of the slabs' frame origins: where fallback rays start when decoded.
  const glm::vec3& center() const noexcept { return center_; }

  /// The slab that holds a ray (see the file comment), or band_count() - 1 (the fallback band)
  /// when none does; `local` receives the ray's coordinates in that slab.
  std::size_t select(const Ray& ray, Encoded<4>* local = nullptr) const noexcept {
    // The slab of the largest axis . direction (above -2; the first of equal ones) among those
    // that hold the ray. The slabs are tried in that order, so the first that holds it is the
    // one: usually the first tried (the slab the ray points through), one encode instead of one
    // per slab whose axis is closer than the best found so far.
    float dots[max_slabs];
    for (std::size_t k = 0; k < slabs_.size(); ++k) dots[k] = axis_dot(k, ray.direction);
    std::uint64_t tried = 0;
    for (;;) {
      std::size_t k = slabs_.size();
      float best_dot = -2.0f;
      for (std::size_t j = 0; j < slabs_.size(); ++j)
        if (!((tried >> j) & 1u) && dots[j] > best_dot) {
          best_dot = dots[j];
          k = j;
        }
      if (k == slabs_.size()) break;  // none left (or NaN directions)
      tried |= std::uint64_t{1} << k;
      const Encoded<4> e = slabs_[k].encode(ray);
      if (e.status != QueryStatus::ok) continue;
      if (local) *local = e;
      return k;
    }
    if (local) *local = Encoded<4>{};
    return fallback_band();
  }

  /// Atlas coordinates of a ray. Status: `invalid` for a ray with NaN, infinity or a zero
  /// direction (coordinates 0); `ok` otherwise (in a slab or in the fallback band).
  Encoded<4> encode(const Ray& ray) const noexcept {
    Encoded<4> out;
    glm::vec3 d;
    if (!all_finite(ray.origin) || !detail::unit_direction(ray.direction, d)) return out;  // invalid
    Encoded<4> local;
    const std::size_t k = select(Ray{ray.origin, d}, &local);
    if (k < slabs_.size()) {
      out.status = QueryStatus::ok;
      out.coord = to_atlas(k, local.coord);
      return out;
    }
    return encode_fallback(d);
  }

  /// encode of detail::block_lanes rays at once, bit for bit: out[i] = encode(q[i]). The lanes
  /// normalize the directions and find each ray's first slab to try together; the rays are
  /// encoded each in its first slab in one pass (TwoPlane::encode_lanes, each lane with its
  /// slab's constants), and the few that it does not hold (or that are not valid) take encode's
  /// own path. @pre q points at detail::block_lanes rays
  void encode_block(const Ray* q, Encoded<4>* out) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
#if defined(LIGHTSLAB_VECTOR_EXT)
    using detail::f32xN;
    static_assert(sizeof(Ray) == 6 * sizeof(float) && std::is_trivially_copyable_v<Ray>);
    f32xN in[6];
    detail::load_soa<6>(q, in);
    f32xN dx, dy, dz;
    const detail::i32xN unit = detail::unit_direction(in[3], in[4], in[5], dx, dy, dz);
    auto finite = [](f32xN x) { return (x <= 3.402823466e+38f) & (x >= -3.402823466e+38f); };
    const auto valid = unit & finite(in[0]) & finite(in[1]) & finite(in[2]);
    // each lane's first slab: the largest axis . direction, the first of equal ones (as select)
    f32xN best = detail::splat(-2.0f);
    detail::i32xN first = detail::i32xN{} + static_cast<std::int32_t>(slabs_.size());
    for (std::size_t k = 0; k < slabs_.size(); ++k) {
      const glm::vec3& a = axes_[k];
      const f32xN d = detail::madd(dz, detail::splat(a.z), detail::madd(dy, detail::splat(a.y), dx * a.x));
      const auto better = d > best;
      best = better ? d : best;
      first = better ? detail::i32xN{} + static_cast<std::int32_t>(k) : first;
    }
    Ray unit_rays[W];
    int slab_of[W];
    for (std::size_t i = 0; i < W; ++i) {
      unit_rays[i] = Ray{q[i].origin, {dx[i], dy[i], dz[i]}};
      slab_of[i] = valid[i] ? first[i] : -1;
    }
    const unsigned todo = detail::mask_bits(valid);
    for (std::size_t i = 0; i < W; ++i)
      if (!valid[i]) out[i] = encode(q[i]);  // invalid: encode's own answer
    if (todo == 0) return;
    // every valid ray in its first slab in one pass, each lane with its slab's constants; the
    // other lanes hold the first valid ray and its slab's (a valid ray's dots are finite, so
    // every one has a first slab)
    const int lead = slab_of[std::countr_zero(todo)];
    TwoPlane::Lanes lanes;
    slabs_[static_cast<std::size_t>(lead)].set_lanes(lanes);
    for_each_group(slab_of, todo, [&](int k, unsigned) {
      if (k != lead) slabs_[static_cast<std::size_t>(k)].set_lanes(lanes, valid & (first == k));
    });
    const TwoPlane* lane_slab[W];
    for (std::size_t i = 0; i < W; ++i) {
      const bool mine = (todo >> i) & 1u;
      if (!mine) unit_rays[i] = unit_rays[std::countr_zero(todo)];
      lane_slab[i] = &slabs_[static_cast<std::size_t>(mine ? slab_of[i] : lead)];
    }
    float c[4][W];
    QueryStatus st[W];
    TwoPlane::encode_lanes(unit_rays, lanes, lane_slab, c, st);
    for (std::size_t i = 0; i < W; ++i) {
      if (!((todo >> i) & 1u)) continue;
      if (st[i] != QueryStatus::ok) {
        out[i] = encode(q[i]);  // its first slab does not hold it: the others in order, or the fallback
        continue;
      }
      out[i].status = QueryStatus::ok;
      out[i].coord = to_atlas(static_cast<std::size_t>(slab_of[i]), {c[0][i], c[1][i], c[2][i], c[3][i]});
    }
#else
    for (std::size_t i = 0; i < W; ++i) out[i] = encode(q[i]);
#endif
  }

  /// The fallback band's coordinates of a direction (status `invalid` for a zero or non-finite one).
  Encoded<4> encode_fallback(const glm::vec3& direction) const noexcept {
    Encoded<4> out;
    const Encoded<2> o = oct_.encode(direction);
    if (o.status != QueryStatus::ok) return out;
    out.status = QueryStatus::ok;
    out.coord = {o.coord.x, o.coord.y, (static_cast<float>(fallback_band()) + 0.5f) / bands_, 0.5f};
    return out;
  }

#if defined(LIGHTSLAB_VECTOR_EXT)
  /// encode_fallback of detail::block_lanes directions (dx, dy, dz) at once, lane for lane the
  /// same bits, written to out[i] for the lanes i set in `lanes` (the others are left alone).
  void encode_fallback_lanes(detail::f32xN dx, detail::f32xN dy, detail::f32xN dz, Encoded<4>* out,
                             unsigned lanes) const noexcept {
    detail::f32xN u, v;
    const detail::i32xN st = oct_.encode_lanes(dx, dy, dz, u, v);
    const float s = (static_cast<float>(fallback_band()) + 0.5f) / bands_;
    for (std::size_t i = 0; i < detail::block_lanes; ++i) {
      if (!((lanes >> i) & 1u)) continue;
      out[i] = Encoded<4>{};
      if (static_cast<QueryStatus>(st[i]) != QueryStatus::ok) continue;
      out[i].status = QueryStatus::ok;
      out[i].coord = {u[i], v[i], s, 0.5f};
    }
  }
#endif

  /// The band that atlas coordinates address (clamped to the valid bands; NaN to band 0).
  std::size_t band_of(const glm::vec4& c) const noexcept {
    const float b = std::floor(c.z * bands_);
    if (!(b > 0.0f)) return 0;
    // compared as floats first: converting a huge or infinite b to an integer is undefined
    if (b >= static_cast<float>(fallback_band())) return fallback_band();
    return static_cast<std::size_t>(b);
  }

  /// Slab-local coordinates (u, v, s, t) of atlas coordinates in a slab band (s clamped to [0, 1],
  /// NaN to 0).
  glm::vec4 local(const glm::vec4& c, std::size_t band) const noexcept {
    // through detail::madd: one rounding or two, the same in every caller (a compiler contracting
    // c.z * bands_ - band into a fused multiply-add in one and not another broke the batch
    // lookups' bit identity with at_coord)
    const float s = (detail::madd(c.z, bands_, -static_cast<float>(band)) - band_margin) / (1.0f - 2.0f * band_margin);
    return {c.x, c.y, detail::clamp01(s), c.w};
  }

  /// The atlas coordinates of slab-local coordinates in slab k (s clamped to [0, 1], NaN to 0).
  glm::vec4 to_atlas(std::size_t k, const glm::vec4& c) const noexcept {
    const float s = detail::clamp01(c.z);
    return {c.x, c.y, detail::madd(s, 1.0f - 2.0f * band_margin, static_cast<float>(k) + band_margin) / bands_, c.w};
  }

  /// The direction stored in the fallback band's (u, v).
  glm::vec3 fallback_direction(const glm::vec4& c) const noexcept { return oct_.decode(glm::vec2(c.x, c.y)); }

  /// The ray that atlas coordinates stand for (see the file comment).
  Ray decode(const glm::vec4& c) const noexcept {
    const std::size_t b = band_of(c);
    if (b < slabs_.size()) return slabs_[b].decode(local(c, b));
    return Ray{center_, fallback_direction(c)};
  }

  /// decode of n <= detail::block_lanes coordinates, bit for bit: out[i] = decode(c[i]). The
  /// coordinates of each slab band present are decoded as one block (TwoPlane::decode_block),
  /// the fallback band's one by one.
  void decode_block(const glm::vec4* c, std::size_t n, Ray* out) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
    std::size_t band[W];
    unsigned todo = 0;
    for (std::size_t i = 0; i < n; ++i) {
      band[i] = band_of(c[i]);
      if (band[i] < slabs_.size()) todo |= 1u << i;
      else out[i] = Ray{center_, fallback_direction(c[i])};
    }
    for_each_group(band, todo, [&](std::size_t k, unsigned group) {
      float l[4][W];
      const glm::vec4 lead = local(c[std::countr_zero(group)], k);
      for (std::size_t i = 0; i < W; ++i) {
        const glm::vec4 q = ((group >> i) & 1u) ? local(c[i], k) : lead;
        for (int j = 0; j < 4; ++j) l[j][i] = q[j];
      }
      Ray r[W];
      slabs_[k].decode_block(l, r);
      for (std::size_t i = 0; i < n; ++i)
        if ((group >> i) & 1u) out[i] = r[i];
    });
  }

 private:
  /// Calls fn(key, group) once for each distinct key[i] among the lanes i set in `lanes`, group
  /// the mask of those lanes with that key (the lowest lane's key first). Lanes not set in
  /// `lanes` are not read.
  template <class Key, class Fn>
  static void for_each_group(const Key* key, unsigned lanes, Fn&& fn) {
    while (lanes) {
      const Key k = key[std::countr_zero(lanes)];
      unsigned group = 0;
      for (std::size_t i = 0; i < detail::block_lanes; ++i)
        group |= static_cast<unsigned>(((lanes >> i) & 1u) && key[i] == k) << i;
      lanes &= ~group;
      fn(k, group);
    }
  }

  /// axes_[k] . d through detail::madd (select and encode_block round it alike).
  float axis_dot(std::size_t k, const glm::vec3& d) const noexcept {
    const glm::vec3& a = axes_[k];
    return detail::madd(d.z, a.z, detail::madd(d.y, a.y, d.x * a.x));
  }

  static bool all_finite(const glm::vec3& v) noexcept {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
  }

  std::vector<TwoPlane> slabs_;
  std::vector<glm::vec3> axes_;
  Octahedral oct_;
  glm::vec3 center_{0.0f};
  float bands_ = 1.0f;
};

}  // namespace lightslab
