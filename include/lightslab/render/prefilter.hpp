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
/// integrates the texel's area instead. A texel whose samples all fall below the horizon (one or
/// two samples of a wide lobe) reads the lobe's peak, l = r, over one sample's footprint there,
/// rather than nothing. Roughness 0 (Phong exponent +infinity) is the map itself:
/// resample with PrefilterOptions::resample. A texel's samples run detail::block_lanes at a time
/// (the GGX lobe, the texel's directions, the source's encode in lanes, each lane the same bits
/// as its scalar twin), summed in the samples' order: the result does not depend on the lanes
/// or threads a build has.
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
#include <bit>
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
#include "../detail/env_map.hpp"
#include "../detail/simd.hpp"
#include "../detail/sincos.hpp"
#include "../field/light_field.hpp"
#include "../param/env_params.hpp"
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

/// A parameterization of the map type of `src` sized for its GGX prefilter at `roughness`: a
/// glossy map needs far fewer texels than its source. About four texels across the lobe's
/// width alpha = roughness^2 radians: n = ceil(4 pi / alpha) texels over pi radians, clamped to
/// [16, 256] and never above the source's own size n (env_param_size: the texels across one
/// disk, face or square, the height of a lat-long map), in the natural layout of P
/// (make_env_param). Roughness 0 gives the clamp's top, 256 (or the source's).
/// @throws Error when roughness is not in [0, 1]
template <class P>
P glossy_param(const P& src, float roughness) {
  if (!(roughness >= 0.0f && roughness <= 1.0f))
    throw Error("lightslab::glossy_param: roughness must be in [0, 1], got " + std::to_string(roughness));
  const std::uint32_t src_n = env_param_size(src);
  const double alpha = std::max(1e-4, double(roughness) * double(roughness));
  const double want = std::clamp(std::ceil(4.0 * std::numbers::pi / alpha), 16.0, 256.0);
  return make_env_param<P>(std::max<std::uint32_t>(1, std::min(src_n, static_cast<std::uint32_t>(want))));
}

namespace detail {

/// The GGX lobe about +Z with n = v = +Z: l = reflect(-z, h), h drawn from D(h) (n . h).
struct GgxLobe {
  float a2;  ///< alpha^2 = roughness^4
  /// The sample at (u1, u2) for a float or for lanes of floats (detail::f32xN), the same
  /// operations either way (multiply-adds through madd, sines by sincos_poly), so that
  /// sample_block's lanes give sample's bits: the direction l, its weight (n . l) and pdf(l) =
  /// D(h) / 4; the result is where l lies above the horizon (elsewhere the outputs are unspecified).
  template <class V>
  auto sample_v(V u1, V u2, V& lx, V& ly, V& lz, V& weight, V& pdf) const noexcept {
    const V one = V{} + 1.0f;
    const V t = one - u1;
    // 1 + (a2 - 1) u1, without the rounding of a2 - 1 (which breaks c2 + s2 = 1 where a2 is
    // tiny and u1 near 1)
    const V den = madd(V{} + a2, u1, t);
    const V c2 = t / den;           // cos^2 of h's polar angle
    const V s2 = a2 * u1 / den;     // its sin^2, without cancellation for small alpha
    const V nol = c2 - s2;          // cos of l's polar angle: 2 cos^2 - 1
    const V cs = 2.0f * sqrt_of(c2) * sqrt_of(s2);
    V sp, cp;
    sincos_poly(u2 * (2.0f * std::numbers::pi_v<float>), sp, cp);
    lx = cs * cp;
    ly = cs * sp;
    lz = nol;
    const V d = madd(c2, V{} + a2, s2);  // c2 (a2 - 1) + 1
    pdf = a2 / ((4.0f * std::numbers::pi_v<float>) * d * d);
    weight = nol;
    return nol > 0.0f;
  }
  bool sample(float u1, float u2, glm::vec3& l, float& weight, float& pdf) const noexcept {
    return sample_v(u1, u2, l.x, l.y, l.z, weight, pdf);
  }
  /// sample of block_lanes points (u1, u2)[i] at once, lane for lane the same bits; returns the
  /// bit mask of the lanes where sample returns true.
  unsigned sample_block(const float* u1, const float* u2, float* lx, float* ly, float* lz, float* weight,
                        float* pdf) const noexcept {
#if defined(LIGHTSLAB_VECTOR_EXT)
    f32xN x, y, z, w, p;
    const i32xN ok = sample_v(load(u1), load(u2), x, y, z, w, p);
    store(lx, x);
    store(ly, y);
    store(lz, z);
    store(weight, w);
    store(pdf, p);
    return mask_bits(ok);
#else
    unsigned ok = 0;
    for (std::size_t i = 0; i < block_lanes; ++i)
      ok |= (sample_v(u1[i], u2[i], lx[i], ly[i], lz[i], weight[i], pdf[i]) ? 1u : 0u) << i;
    return ok;
#endif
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
  /// sample of block_lanes points at once, one lane at a time (std::pow has no lanes here).
  unsigned sample_block(const float* u1, const float* u2, float* lx, float* ly, float* lz, float* weight,
                        float* pdf) const noexcept {
    unsigned ok = 0;
    for (std::size_t i = 0; i < block_lanes; ++i) {
      glm::vec3 l;
      ok |= (sample(u1[i], u2[i], l, weight[i], pdf[i]) ? 1u : 0u) << i;
      lx[i] = l.x;
      ly[i] = l.y;
      lz[i] = l.z;
    }
    return ok;
  }
};

/// local (about +Z) to world about the unit vector n (Duff et al., JCGT 2017), for a float or
/// for lanes of floats, the same operations either way (multiply-adds through madd).
template <class V>
inline void to_world_v(V nx, V ny, V nz, V lx, V ly, V lz, V& wx, V& wy, V& wz) noexcept {
  const V one = V{} + 1.0f;
  const V sign = with_sign(one, nz);
  const V a = (V{} - 1.0f) / (sign + nz);
  const V b = nx * ny * a;
  const V tx = madd(sign * nx, nx * a, one), ty = sign * b, tz = V{} - sign * nx;
  const V uy = madd(ny, ny * a, sign);
  wx = madd(lz, nx, madd(ly, b, lx * tx));
  wy = madd(lz, ny, madd(ly, uy, lx * ty));
  wz = madd(lz, nz, madd(ly, V{} - ny, lx * tz));
}
inline glm::vec3 to_world(const glm::vec3& n, const glm::vec3& local) noexcept {
  glm::vec3 w;
  to_world_v(n.x, n.y, n.z, local.x, local.y, local.z, w.x, w.y, w.z);
  return w;
}

#if defined(LIGHTSLAB_VECTOR_EXT)
/// rotate01, lane-wise (the same bits).
inline f32xN rotate01(f32xN x, f32xN s) noexcept {
  f32xN r = x + s;
  r = r >= 1.0f ? r - 1.0f : r;
  return r < 1.0f ? r : splat(0x1.fffffep-1f);
}
#endif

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
  // the unrotated 4D point set, structure of arrays padded to whole blocks: lobe (Hammersley),
  // position in the texel (Halton 3, 5)
  constexpr std::size_t W = block_lanes;
  const std::size_t padded = (n + W - 1) / W * W;
  std::vector<float> base[4];
  for (auto& b : base) b.assign(padded, 0.0f);
  for (unsigned k = 0; k < n; ++k) {
    base[0][k] = (static_cast<float>(k) + 0.5f) * inv_n;
    base[1][k] = radical_inverse(k, 2);
    base[2][k] = radical_inverse(k, 3);
    base[3][k] = radical_inverse(k, 5);
  }
  const std::uint64_t seed = hash64(opt.seed ^ salt);
  parallel_for(exec, e[1], std::max<std::size_t>(1, 4096 / (std::size_t{e[0]} * n)), [&](std::size_t y0, std::size_t y1) {
    for (std::size_t y = y0; y < y1; ++y)
      for (std::uint32_t x = 0; x < e[0]; ++x) {
        const std::uint64_t h = hash64(seed, x, y);
        const float s[4] = {unit_float(h), unit_float(hash64(h ^ 1u)), unit_float(hash64(h ^ 2u)),
                            unit_float(hash64(h ^ 3u))};
        // every sample at the texel's centre direction, weight 1 (texels off a disk)
        // (also where every sample lies below the horizon: then the lobe's peak, l = r, read over
        // one sample's footprint there, so that a few samples of a wide lobe give no black texel)
        auto integrate_at_centre = [&](double& wsum) {
          const glm::vec2 c = dst.from_grid({static_cast<float>(x), static_cast<float>(y)});
          const glm::vec3 r = dst.decode(c);
          glm::dvec3 acc(0.0);
          wsum = 0.0;
          const auto add = [&](float u1, float u2) {
            glm::vec3 local;
            float w, pdf;
            if (!lobe.sample(u1, u2, local, w, pdf)) return;
            const float om = std::max(inv_n / pdf, 4.0f * std::numbers::pi_v<float> * texel_share);
            const glm::vec3 v = src.lookup_solid_angle(to_world(r, local), om, opt.lod_bias).value;
            acc += static_cast<double>(w) * glm::dvec3(v);
            wsum += w;
          };
          for (unsigned k = 0; k < n; ++k) add(rotate01(base[0][k], s[0]), rotate01(base[1][k], s[1]));
          if (!(wsum > 0.0)) add(0.0f, 0.0f);  // every sample below the horizon: the lobe's peak, l = r
          return acc;
        };
        // sample k at a point c of the texel, weight jacobian(c) (n . l); block_lanes samples at
        // a time, summed in k's order
        auto integrate = [&](double& wsum) {
          glm::dvec3 acc(0.0);
          wsum = 0.0;
          alignas(64) float b[4][W], r[3][W], l[3][W], w[W], pdf[W], jac[W], om[W];
          glm::vec3 v[W];
          QueryStatus st[W];
          for (std::size_t k0 = 0; k0 < n; k0 += W) {
            const std::size_t m = std::min<std::size_t>(W, n - k0);
#if defined(LIGHTSLAB_VECTOR_EXT)
            store(b[0], rotate01(load(base[0].data() + k0), splat(s[0])));
            store(b[1], rotate01(load(base[1].data() + k0), splat(s[1])));
            store(b[2], (rotate01(load(base[2].data() + k0), splat(s[2])) + static_cast<float>(x)) / fw);
            store(b[3], (rotate01(load(base[3].data() + k0), splat(s[3])) + static_cast<float>(y)) / fh);
#else
            for (std::size_t i = 0; i < W; ++i) {
              b[0][i] = rotate01(base[0][k0 + i], s[0]);
              b[1][i] = rotate01(base[1][k0 + i], s[1]);
              b[2][i] = (static_cast<float>(x) + rotate01(base[2][k0 + i], s[2])) / fw;
              b[3][i] = (static_cast<float>(y) + rotate01(base[3][k0 + i], s[3])) / fh;
            }
#endif
            unsigned lanes = lobe.sample_block(b[0], b[1], l[0], l[1], l[2], w, pdf);
            lanes &= m == W ? ~0u : (1u << m) - 1u;
            jacobian_block(dst, b[2], b[3], jac);
            for (std::size_t i = 0; i < W; ++i)
              if (!(jac[i] > 0.0f)) lanes &= ~(1u << i);
            if (lanes == 0) continue;
            decode_any_block(dst, b[2], b[3], r[0], r[1], r[2]);
#if defined(LIGHTSLAB_VECTOR_EXT)
            {
              f32xN wx, wy, wz;
              to_world_v(load(r[0]), load(r[1]), load(r[2]), load(l[0]), load(l[1]), load(l[2]), wx, wy, wz);
              store(l[0], wx);
              store(l[1], wy);
              store(l[2], wz);
              const f32xN o1 = splat(inv_n) / load(pdf), o2 = load(jac) * texel_share;
              store(om, o1 < o2 ? o2 : o1);  // std::max(o1, o2)
            }
#else
            for (std::size_t i = 0; i < W; ++i) {
              to_world_v(r[0][i], r[1][i], r[2][i], l[0][i], l[1][i], l[2][i], l[0][i], l[1][i], l[2][i]);
              om[i] = std::max(inv_n / pdf[i], jac[i] * texel_share);
            }
#endif
            src.lookup_solid_angle_block(l[0], l[1], l[2], om, opt.lod_bias, lanes, v, st);
            for (; lanes != 0; lanes &= lanes - 1) {
              const unsigned i = static_cast<unsigned>(std::countr_zero(lanes));
              const double wt = static_cast<double>(jac[i]) * w[i];
              acc += wt * glm::dvec3(v[i]);
              wsum += wt;
            }
          }
          return acc;
        };
        double wsum;
        glm::dvec3 acc = integrate(wsum);
        if (!(wsum > 0.0)) acc = integrate_at_centre(wsum);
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
