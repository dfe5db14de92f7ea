// SPDX-License-Identifier: MIT
/// @file
/// Prefiltered environment maps for glossy reflection: `prefilter_ggx` (a GGX / Trowbridge-Reitz
/// lobe), `prefilter_phong` (a normalized Phong lobe), and `GlossyEnvironment`, a set of maps
/// prefiltered at several roughnesses with lookups between them.
///
/// The lobe. With the split-sum assumption n = v = r (Karis, "Real Shading in Unreal Engine 4",
/// 2013), the prefiltered radiance along a reflection direction r is
///     P(r) = integral L(l) D(h) (r . l)+ dl / integral D(h) (r . l)+ dl,   h = normalize(r + l),
/// D the GGX distribution with alpha = roughness^2 (the usual perceptual remap). The kernel
/// depends on the angle between r and l only, and is normalized for every r, so a constant map
/// stays constant and the solid-angle weighted mean radiance of the map is preserved. The Phong
/// kernel is ((e + 1) / 2 pi) (r . l)^e over the hemisphere around r.
///
/// The estimator: filtered importance sampling (Colbert and Krivanek, GPU Gems 3, ch. 20). Each
/// output texel takes PrefilterOptions::samples samples: a 4D low-discrepancy set (Hammersley in
/// the lobe, Halton bases 3 and 5 over the texel's square), rotated per texel by a hash of the seed
/// and the texel (Cranley-Patterson), so results are deterministic and independent of threads.
/// Sample k sits at a point c of the texel (weight jacobian(c): the texel's mean over its solid
/// angle, as in resample), takes r = decode(c), draws h from D(h)(n . h) and l = reflect(-r, h)
/// (pdf(l) = D(h) / 4), weighs by (r . l), and reads the source's mip chain over the sample's
/// footprint, max(1 / (N pdf(l)), texel solid angle / N) steradians, scaled by
/// 4^PrefilterOptions::lod_bias (default 0.5; Colbert and Krivanek use 1): a wide lobe reads
/// coarse levels, so few samples give a smooth result, and a lobe narrower than a texel
/// integrates the texel's area instead. Roughness 0 (Phong exponent +infinity) is the map itself:
/// resample with PrefilterOptions::resample.
///
/// Accuracy. The mean radiance is preserved to 0.5%. Against a quadrature of the convolution the
/// error falls about as samples^-0.8: on a smooth map with bright lobes (tests/unit/
/// env_resample_test.cpp) within 5% per texel at the default 128 samples, 3% at 256, 0.7% at
/// 4096 (noise, plus the blur of large footprints, which brightens dark texels next to bright
/// regions). A small bright source (a sun) is seen by only a few samples' footprints, so its
/// glossy image is noisy: a disk of 0.01 sr differs from the reference by 15% to 20% (L1) at 128
/// samples, though its width matches to 2%. Raise samples (or lod_bias) for maps with a sun.
///
/// @code
///   auto mips = lightslab::build_mips(pano);                            // EnvironmentMap<LatLong>
///   auto glossy = lightslab::prefilter_glossy(mips, lightslab::CubeMap(6 * 32, 32));
///   glm::vec3 c = glossy.lookup(reflect(-view, normal), 0.3f).value;   // between 0.25 and 0.5
/// @endcode
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "../backend/cpu.hpp"
#include "../core/error.hpp"
#include "../core/parallel.hpp"
#include "../field/light_field.hpp"
#include "env_resample.hpp"

namespace lightslab {

/// How the prefilters sample a lobe (see the file comment).
struct PrefilterOptions {
  /// Lobe samples per output texel (1 to 65536). The error falls about as samples^-0.8: see
  /// the file comment.
  unsigned samples = 128;
  /// Each sample's footprint is scaled by 4^lod_bias (about lod_bias levels coarser): more
  /// blur (bias), less noise.
  float lod_bias = 0.5f;
  std::uint64_t seed = 0x676c6f73'73790001u;
  /// What roughness 0 (exponent +infinity) resamples with.
  ResampleOptions resample{};
};

/// The roughnesses a GlossyEnvironment is prefiltered at by default: 0, 0.1, 0.25, 0.5, 0.75, 1.
inline std::vector<float> default_glossy_roughness() { return {0.0f, 0.1f, 0.25f, 0.5f, 0.75f, 1.0f}; }

namespace detail {

/// The GGX lobe about +Z with n = v = +Z: l = reflect(-z, h), h drawn from D(h) (n . h).
struct GgxLobe {
  float a2;  ///< alpha^2 = roughness^4
  bool sample(float u1, float u2, glm::vec3& l, float& weight, float& pdf) const noexcept {
    const float den = 1.0f + (a2 - 1.0f) * u1;
    const float c2 = (1.0f - u1) / den;  // cos^2 of h's polar angle
    const float s2 = a2 * u1 / den;      // its sin^2, without cancellation for small alpha
    const float nol = c2 - s2;           // cos of l's polar angle: 2 cos^2 - 1
    if (!(nol > 0.0f)) return false;
    const float c = std::sqrt(c2), s = std::sqrt(s2);
    const float phi = 2.0f * std::numbers::pi_v<float> * u2;
    l = {2.0f * c * s * std::cos(phi), 2.0f * c * s * std::sin(phi), nol};
    const float d = s2 + c2 * a2;  // c2 (a2 - 1) + 1
    pdf = a2 / (4.0f * std::numbers::pi_v<float> * d * d);  // D(h) / 4
    weight = nol;
    return true;
  }
};

/// The normalized Phong lobe ((e + 1) / 2 pi) cos^e about +Z.
struct PhongLobe {
  float e;
  bool sample(float u1, float u2, glm::vec3& l, float& weight, float& pdf) const noexcept {
    const float t = 1.0f - u1;  // in (0, 1]
    const float c = std::pow(t, 1.0f / (e + 1.0f));
    const float s = std::sqrt(std::max(0.0f, 1.0f - c * c));
    const float phi = 2.0f * std::numbers::pi_v<float> * u2;
    l = {s * std::cos(phi), s * std::sin(phi), c};
    pdf = (e + 1.0f) / (2.0f * std::numbers::pi_v<float>) * std::pow(t, e / (e + 1.0f));
    weight = 1.0f;
    return c > 0.0f;
  }
};

/// local (about +Z) to world about the unit vector n (Duff et al., JCGT 2017).
inline glm::vec3 to_world(const glm::vec3& n, const glm::vec3& local) noexcept {
  const float sign = std::copysign(1.0f, n.z);
  const float a = -1.0f / (sign + n.z);
  const float b = n.x * n.y * a;
  const glm::vec3 t{1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x};
  const glm::vec3 u{b, sign + n.y * n.y * a, -n.y};
  return local.x * t + local.y * u + local.z * n;
}

inline void check(const PrefilterOptions& opt, const char* who) {
  if (opt.samples < 1 || opt.samples > 65536)
    throw Error(std::string(who) + ": PrefilterOptions::samples must be between 1 and 65536, got " +
                std::to_string(opt.samples));
  if (!std::isfinite(opt.lod_bias)) throw Error(std::string(who) + ": PrefilterOptions::lod_bias must be finite");
  check(opt.resample, who);
}

/// The convolution of the source's radiance with `lobe` about every texel's direction.
template <class Out, class S, class PSrc, class PDst, class Lobe, class E>
LightField<Out, PDst, Cpu<>> prefilter_lobe(const EnvMipChain<S, PSrc>& src, const PDst& dst, const Lobe& lobe,
                                            const PrefilterOptions& opt, std::uint64_t salt, const E& exec) {
  using OT = sample_traits<Out>;
  LightField<Out, PDst, Cpu<>> out(dst);
  const auto e = dst.extents();
  const unsigned n = opt.samples;
  const float fw = static_cast<float>(e[0]), fh = static_cast<float>(e[1]);
  const float inv_n = 1.0f / static_cast<float>(n);
  const float texel_share = 1.0f / (fw * fh * static_cast<float>(n));  // times jacobian: texel solid angle / N
  // the unrotated 4D point set: lobe (Hammersley), position in the texel (Halton 3, 5)
  std::vector<glm::vec4> base(n);
  for (unsigned k = 0; k < n; ++k)
    base[k] = {(static_cast<float>(k) + 0.5f) * inv_n, radical_inverse(k, 2), radical_inverse(k, 3),
               radical_inverse(k, 5)};
  const std::uint64_t seed = hash64(opt.seed ^ salt);
  parallel_for(exec, e[1], std::max<std::size_t>(1, 4096 / (std::size_t{e[0]} * n)), [&](std::size_t y0, std::size_t y1) {
    for (std::size_t y = y0; y < y1; ++y)
      for (std::uint32_t x = 0; x < e[0]; ++x) {
        const std::uint64_t h = hash64(seed, x, y);
        const float s[4] = {unit_float(h), unit_float(hash64(h ^ 1u)), unit_float(hash64(h ^ 2u)),
                            unit_float(hash64(h ^ 3u))};
        const glm::vec2 centre = dst.from_grid({static_cast<float>(x), static_cast<float>(y)});
        // at_centre: every sample at the texel's centre direction, weight 1 (texels off a disk)
        auto integrate = [&](bool at_centre, double& wsum) {
          glm::dvec3 acc(0.0);
          wsum = 0.0;
          for (unsigned k = 0; k < n; ++k) {
            glm::vec2 c = centre;
            float jac = 1.0f;
            if (!at_centre) {
              c = {(static_cast<float>(x) + rotate01(base[k].z, s[2])) / fw,
                   (static_cast<float>(y) + rotate01(base[k].w, s[3])) / fh};
              jac = static_cast<float>(dst.jacobian(c));
              if (!(jac > 0.0f)) continue;
            }
            glm::vec3 local;
            float w, pdf;
            if (!lobe.sample(rotate01(base[k].x, s[0]), rotate01(base[k].y, s[1]), local, w, pdf)) continue;
            const glm::vec3 l = to_world(dst.decode(c), local);
            const float om = std::max(inv_n / pdf, (at_centre ? 4.0f * std::numbers::pi_v<float> : jac) * texel_share);
            const glm::vec3 v = src.lookup_solid_angle(l, om, opt.lod_bias).value;
            const double wt = static_cast<double>(jac) * w;
            acc += wt * glm::dvec3(v);
            wsum += wt;
          }
          return acc;
        };
        double wsum;
        glm::dvec3 acc = integrate(false, wsum);
        if (!(wsum > 0.0)) acc = integrate(true, wsum);
        const glm::vec3 v = wsum > 0.0 ? glm::vec3(acc / wsum) : glm::vec3(0.0f);
        out.set({x, static_cast<std::uint32_t>(y)}, OT::encode(v));
      }
  });
  return out;
}

template <class SOut, class S>
concept PrefilterOutput = RadianceSample<resample_out_t<SOut, S>>;

}  // namespace detail

/// The map prefiltered with the GGX lobe of `roughness` (alpha = roughness^2) in the
/// parameterization `dst` (see the file comment). Roughness 0 gives resample(src, dst,
/// opt.resample). Parallel over rows by default; deterministic for a given opt.seed.
/// @tparam SOut the output's sample type (void: the source's)
/// @throws Error when roughness is not in [0, 1], or on bad options
template <class SOut = void, RadianceSample S, EnvParameterization PSrc, detail::EnvDestination PDst,
          ExecutionPolicy E = Parallel>
  requires detail::PrefilterOutput<SOut, S>
LightField<detail::resample_out_t<SOut, S>, PDst, Cpu<>> prefilter_ggx(const EnvMipChain<S, PSrc>& src, const PDst& dst,
                                                                       float roughness, const PrefilterOptions& opt = {},
                                                                       const E& exec = {}) {
  if (!(roughness >= 0.0f && roughness <= 1.0f)) {
    std::ostringstream s;
    s << "lightslab::prefilter_ggx: roughness must be in [0, 1], got " << roughness;
    throw Error(s.str());
  }
  detail::check(opt, "lightslab::prefilter_ggx");
  if (roughness == 0.0f) return resample<SOut>(src, dst, opt.resample, exec);
  const float alpha = roughness * roughness;
  return detail::prefilter_lobe<detail::resample_out_t<SOut, S>>(src, dst, detail::GgxLobe{alpha * alpha}, opt, 0x6767u,
                                                                  exec);
}

/// prefilter_ggx of a map: builds its mip chain first (opt.resample.mip).
template <class SOut = void, RadianceSample S, EnvParameterization PSrc, detail::EnvDestination PDst,
          ExecutionPolicy E = Parallel>
  requires detail::PrefilterOutput<SOut, S>
LightField<detail::resample_out_t<SOut, S>, PDst, Cpu<>> prefilter_ggx(const LightField<S, PSrc, Cpu<>>& src,
                                                                       const PDst& dst, float roughness,
                                                                       const PrefilterOptions& opt = {},
                                                                       const E& exec = {}) {
  return prefilter_ggx<SOut>(EnvMipChain<S, PSrc>(src, opt.resample.mip, exec), dst, roughness, opt, exec);
}

/// The map prefiltered with the normalized Phong lobe ((e + 1) / 2 pi) cos^e of `exponent` e
/// about each direction, in the parameterization `dst`. Exponent +infinity gives resample(src,
/// dst, opt.resample); 0 the mean over the hemisphere about each direction.
/// @throws Error when exponent is negative or NaN, or on bad options
template <class SOut = void, RadianceSample S, EnvParameterization PSrc, detail::EnvDestination PDst,
          ExecutionPolicy E = Parallel>
  requires detail::PrefilterOutput<SOut, S>
LightField<detail::resample_out_t<SOut, S>, PDst, Cpu<>> prefilter_phong(const EnvMipChain<S, PSrc>& src, const PDst& dst,
                                                                         float exponent, const PrefilterOptions& opt = {},
                                                                         const E& exec = {}) {
  if (!(exponent >= 0.0f)) {
    std::ostringstream s;
    s << "lightslab::prefilter_phong: exponent must be >= 0 (or +infinity), got " << exponent;
    throw Error(s.str());
  }
  detail::check(opt, "lightslab::prefilter_phong");
  if (std::isinf(exponent)) return resample<SOut>(src, dst, opt.resample, exec);
  return detail::prefilter_lobe<detail::resample_out_t<SOut, S>>(src, dst, detail::PhongLobe{exponent}, opt, 0x7068u,
                                                                  exec);
}

/// prefilter_phong of a map: builds its mip chain first (opt.resample.mip).
template <class SOut = void, RadianceSample S, EnvParameterization PSrc, detail::EnvDestination PDst,
          ExecutionPolicy E = Parallel>
  requires detail::PrefilterOutput<SOut, S>
LightField<detail::resample_out_t<SOut, S>, PDst, Cpu<>> prefilter_phong(const LightField<S, PSrc, Cpu<>>& src,
                                                                         const PDst& dst, float exponent,
                                                                         const PrefilterOptions& opt = {},
                                                                         const E& exec = {}) {
  return prefilter_phong<SOut>(EnvMipChain<S, PSrc>(src, opt.resample.mip, exec), dst, exponent, opt, exec);
}

/// Maps prefiltered at increasing roughnesses, all in one parameterization, looked up between
/// the two nearest roughnesses.
template <RadianceSample S, detail::EnvDestination P>
class GlossyEnvironment {
 public:
  using sample_type = S;
  using parameterization_type = P;
  using level_type = LightField<S, P, Cpu<>>;

  /// Adopts prefiltered maps, maps[i] at roughness[i].
  /// @throws Error when the lists are empty or of different sizes, a roughness is outside [0, 1]
  ///         or they do not increase strictly, or the maps' resolutions differ
  GlossyEnvironment(std::vector<float> roughness, std::vector<level_type> maps)
      : roughness_(std::move(roughness)), maps_(std::move(maps)) {
    check_roughness(roughness_, "lightslab::GlossyEnvironment");
    if (maps_.size() != roughness_.size())
      throw Error("lightslab::GlossyEnvironment: " + std::to_string(maps_.size()) + " maps for " +
                  std::to_string(roughness_.size()) + " roughnesses");
    for (const auto& m : maps_) {
      bool same = m.extents() == maps_.front().extents();
      if constexpr (std::equality_comparable<P>) same = same && m.param() == maps_.front().param();
      if (!same)
        throw Error("lightslab::GlossyEnvironment: every map needs the same parameterization, got " +
                    detail::extents_string(m.param()) + " and " + detail::extents_string(maps_.front().param()));
    }
  }

  /// @throws Error (see the constructor) when the list is empty, not strictly increasing or
  ///         outside [0, 1]
  static void check_roughness(const std::vector<float>& r, const char* who) {
    if (r.empty()) throw Error(std::string(who) + ": the roughness list is empty");
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (!(r[i] >= 0.0f && r[i] <= 1.0f)) {
        std::ostringstream s;
        s << who << ": roughness must be in [0, 1], got " << r[i] << " (entry " << i << ")";
        throw Error(s.str());
      }
      if (i > 0 && !(r[i] > r[i - 1])) {
        std::ostringstream s;
        s << who << ": roughnesses must increase strictly, got " << r[i - 1] << " then " << r[i];
        throw Error(s.str());
      }
    }
  }

  std::size_t size() const noexcept { return maps_.size(); }
  const std::vector<float>& roughness() const noexcept { return roughness_; }
  /// The map at roughness()[i]. @pre i < size()
  const level_type& map(std::size_t i) const noexcept {
    LIGHTSLAB_ASSERT(i < maps_.size(), "roughness level out of range");
    return maps_[i];
  }
  const P& param() const noexcept { return maps_.front().param(); }

  /// The prefiltered radiance along d at `roughness`: bilinear (seam-aware) in the maps of the
  /// two nearest roughnesses, linear between them. Roughness is clamped to
  /// [roughness().front(), roughness().back()] (NaN reads as the front).
  Lookup<glm::vec3> lookup(const glm::vec3& d, float roughness) const noexcept {
    Lookup<glm::vec3> r;
    const Encoded<2> e = param().encode(d);
    r.status = e.status;
    if (!has_coordinates(e.status)) return r;
    const float lo = roughness_.front(), hi = roughness_.back();
    roughness = roughness > lo ? (roughness < hi ? roughness : hi) : lo;
    const std::size_t i1 = static_cast<std::size_t>(
        std::upper_bound(roughness_.begin(), roughness_.end(), roughness) - roughness_.begin());
    if (i1 == 0 || i1 >= roughness_.size()) {
      r.value = maps_[i1 == 0 ? 0 : roughness_.size() - 1].at_coord(e.coord, Linear{});
      return r;
    }
    const std::size_t i0 = i1 - 1;
    const float t = (roughness - roughness_[i0]) / (roughness_[i1] - roughness_[i0]);
    const glm::vec3 a = maps_[i0].at_coord(e.coord, Linear{});
    r.value = t > 0.0f ? a + t * (maps_[i1].at_coord(e.coord, Linear{}) - a) : a;
    return r;
  }

 private:
  std::vector<float> roughness_;
  std::vector<level_type> maps_;
};

/// The map prefiltered with prefilter_ggx at each roughness (default 0, 0.1, 0.25, 0.5, 0.75, 1),
/// all in the parameterization `dst`.
/// @throws Error on a bad roughness list (see GlossyEnvironment) or bad options
template <class SOut = void, RadianceSample S, EnvParameterization PSrc, detail::EnvDestination PDst,
          ExecutionPolicy E = Parallel>
  requires detail::PrefilterOutput<SOut, S>
GlossyEnvironment<detail::resample_out_t<SOut, S>, PDst> prefilter_glossy(
    const EnvMipChain<S, PSrc>& src, const PDst& dst, std::vector<float> roughness = default_glossy_roughness(),
    const PrefilterOptions& opt = {}, const E& exec = {}) {
  using Out = detail::resample_out_t<SOut, S>;
  GlossyEnvironment<Out, PDst>::check_roughness(roughness, "lightslab::prefilter_glossy");
  std::vector<LightField<Out, PDst, Cpu<>>> maps;
  maps.reserve(roughness.size());
  for (const float r : roughness) maps.push_back(prefilter_ggx<SOut>(src, dst, r, opt, exec));
  return GlossyEnvironment<Out, PDst>(std::move(roughness), std::move(maps));
}

/// prefilter_glossy of a map: builds its mip chain first (opt.resample.mip).
template <class SOut = void, RadianceSample S, EnvParameterization PSrc, detail::EnvDestination PDst,
          ExecutionPolicy E = Parallel>
  requires detail::PrefilterOutput<SOut, S>
GlossyEnvironment<detail::resample_out_t<SOut, S>, PDst> prefilter_glossy(
    const LightField<S, PSrc, Cpu<>>& src, const PDst& dst, std::vector<float> roughness = default_glossy_roughness(),
    const PrefilterOptions& opt = {}, const E& exec = {}) {
  return prefilter_glossy<SOut>(EnvMipChain<S, PSrc>(src, opt.resample.mip, exec), dst, std::move(roughness), opt, exec);
}

}  // namespace lightslab
