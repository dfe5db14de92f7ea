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
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec4.hpp>

#include "../concepts/parameterization.hpp"
#include "../core/error.hpp"
#include "../core/ray.hpp"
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
    for (std::size_t k = 0; k < slabs_.size(); ++k) dots[k] = glm::dot(axes_[k], ray.direction);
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

  /// The fallback band's coordinates of a direction (status `invalid` for a zero or non-finite one).
  Encoded<4> encode_fallback(const glm::vec3& direction) const noexcept {
    Encoded<4> out;
    const Encoded<2> o = oct_.encode(direction);
    if (o.status != QueryStatus::ok) return out;
    out.status = QueryStatus::ok;
    out.coord = {o.coord.x, o.coord.y, (static_cast<float>(fallback_band()) + 0.5f) / bands_, 0.5f};
    return out;
  }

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

 private:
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
