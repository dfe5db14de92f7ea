// SPDX-License-Identifier: MIT
/// @file
/// Glossy reflection along rays: `prefilter_ggx(illumination, roughness)` prefilters an
/// illumination light field (field/illumination.hpp) with the GGX lobe, as render/prefilter.hpp
/// prefilters a map, so that a glossy object's reflected rays read it as a mirror's read the
/// original: `renderer.set_reflection_environment(&glossy)` with a SurfaceReflection
/// (render/surface_reflection.hpp).
///
/// The kernel is the map's (render/prefilter.hpp, split sum n = v = r, alpha = roughness^2):
///     P(x, r) = integral L(x, l) D(h) (r . l)+ dl / integral D(h) (r . l)+ dl,
/// now over rays (x, l) from a point x, not directions: each slab sample's line (the sample's
/// (s,t) point and its unit direction r) is pivoted at x, the line's point closest to the free
/// volume's centre (the (s,t) point when the illumination has no free volume), and the lobe's
/// rays from x are looked up in the whole source illumination (`Illumination::lookup` along
/// rays: any slab, or the fallback map where a ray leaves through none or its line misses the
/// volume). Rendering then looks the prefiltered field up at the reflected ray's line: the
/// lobe's rays fan out from the pivot rather than from the reflection point, which lies on the
/// same line (a parallax error that grows with the lobe's width and the point's distance from
/// the pivot; a map prefiltered at one point has it for every ray).
///
/// The estimator: PrefilterOptions::samples rays per slab sample (GGX importance sampling, a
/// Hammersley set rotated per sample by a hash of the seed, the slab and the sample: the result
/// is deterministic and independent of threads), each weighted by (r . l), normalized by the sum
/// of the weights. A slab's lines that miss the free volume (which lookups along rays never
/// read: they go to the map) keep their samples. The fallback map is prefiltered with the map's
/// own prefilter_ggx in its own parameterization. Cost: samples x (slab samples) lookups along
/// rays, and the map's prefilter: a 6 x 16^2 x 24^2 field with a 1024 x 512 lat-long map at 32
/// samples took about 1 s on 2 threads here, half of it the map's. The overload with a fallback
/// parameterization prefilters the map into a smaller one: glossy_param sizes it to the lobe.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "../core/error.hpp"
#include "../core/parallel.hpp"
#include "../field/illumination.hpp"
#include "prefilter.hpp"

namespace lightslab {

namespace detail {

/// Both prefilter_ggx of an illumination: the fallback into *fallback_dst, or its own
/// parameterization where that is null.
template <SampleType S, class EnvMap, ExecutionPolicy E>
Illumination<S, EnvMap> prefilter_illumination(const Illumination<S, EnvMap>& src, float roughness,
                                               const typename EnvMap::parameterization_type* fallback_dst,
                                               const PrefilterOptions& opt, const E& exec) {
  if (!(roughness >= 0.0f && roughness <= 1.0f))
    throw Error("lightslab::prefilter_ggx: the roughness of an illumination must be in [0, 1], got " +
                std::to_string(roughness));
  detail::check(opt, "lightslab::prefilter_ggx");
  using Field = typename Illumination<S, EnvMap>::slab_field;
  using value_type = typename Illumination<S, EnvMap>::value_type;
  using tr = sample_traits<S>;
  if (roughness == 0.0f && !fallback_dst) return src;
  const std::optional<Sphere>& volume = src.free_volume();
  if (roughness == 0.0f) {
    std::optional<EnvMap> fallback;
    if (src.fallback()) fallback.emplace(prefilter_ggx(*src.fallback(), *fallback_dst, 0.0f, opt, exec));
    Illumination<S, EnvMap> out(std::vector<Field>(src.slabs().begin(), src.slabs().end()), std::move(fallback));
    out.set_free_volume(volume);
    return out;
  }
  const float alpha = roughness * roughness;
  const detail::GgxLobe lobe{alpha * alpha};
  const unsigned n = opt.samples;
  const float inv_n = 1.0f / static_cast<float>(n);
  // the unrotated lobe set (Hammersley), structure of arrays padded to whole blocks
  constexpr std::size_t W = detail::block_lanes;
  const std::size_t padded = (n + W - 1) / W * W;
  std::vector<float> base_u(padded, 0.0f), base_v(padded, 0.0f);
  for (unsigned k = 0; k < n; ++k) {
    base_u[k] = (static_cast<float>(k) + 0.5f) * inv_n;
    base_v[k] = detail::radical_inverse(k, 2);
  }
  std::vector<Field> slabs;
  slabs.reserve(src.slabs().size());
  for (std::size_t k = 0; k < src.slabs().size(); ++k) {
    const Field& f = src[k];
    Field& g = slabs.emplace_back(f.param());
    const std::uint64_t seed = detail::hash64(opt.seed ^ 0x696c6c756d696e61u, k, 0);
    const Extents<4> e = f.extents();
    // a line of samples along u at a time: its lobe rays looked up as one batch
    parallel_for(exec, std::size_t{e[1]} * e[2] * e[3], 1, [&](std::size_t r0, std::size_t r1) {
      std::vector<Ray> rays;
      std::vector<float> weight;
      std::vector<value_type> v;
      std::vector<QueryStatus> status;
      std::vector<std::size_t> first(e[0] + 1);  // sample u's rays: [first[u], first[u + 1])
      std::vector<char> kept(e[0]);              // the sample keeps its value (a line that misses the volume)
      for (std::size_t row = r0; row < r1; ++row) {
        Extents<4> idx{0, static_cast<std::uint32_t>(row % e[1]), static_cast<std::uint32_t>(row / e[1] % e[2]),
                       static_cast<std::uint32_t>(row / (std::size_t{e[1]} * e[2]))};
        rays.clear();
        weight.clear();
        for (std::uint32_t u = 0; u < e[0]; ++u) {
          idx[0] = u;
          first[u] = rays.size();
          const Ray line = f.sample_query(idx);  // the (s,t) point, a unit direction
          glm::vec3 pivot = line.origin;
          kept[u] = 0;
          if (volume) {
            pivot = line.origin + glm::dot(volume->center - line.origin, line.direction) * line.direction;
            const glm::vec3 off = pivot - volume->center;
            if (!(glm::dot(off, off) <= volume->radius * volume->radius)) {
              kept[u] = 1;  // never read
              continue;
            }
          }
          const std::uint64_t h = detail::hash64(seed, std::uint64_t{idx[0]} | (std::uint64_t{idx[1]} << 32),
                                                 std::uint64_t{idx[2]} | (std::uint64_t{idx[3]} << 32));
          const float s0 = detail::unit_float(h), s1 = detail::unit_float(detail::hash64(h ^ 1u));
          // the lobe's rays block_lanes at a time (the same bits as one at a time), in j's order
          for (std::size_t j0 = 0; j0 < n; j0 += W) {
            alignas(64) float a[W], b[W], lx[W], ly[W], lz[W], w[W], pdf[W];
            for (std::size_t i = 0; i < W; ++i) {
              a[i] = detail::rotate01(base_u[j0 + i], s0);
              b[i] = detail::rotate01(base_v[j0 + i], s1);
            }
            unsigned ok = lobe.sample_block(a, b, lx, ly, lz, w, pdf);
            if (n - j0 < W) ok &= (1u << (n - j0)) - 1u;
            for (std::size_t i = 0; i < W; ++i)
              detail::to_world_v(line.direction.x, line.direction.y, line.direction.z, lx[i], ly[i], lz[i], lx[i], ly[i],
                                 lz[i]);
            for (; ok != 0; ok &= ok - 1) {
              const unsigned i = static_cast<unsigned>(std::countr_zero(ok));
              rays.push_back(Ray{pivot, glm::vec3(lx[i], ly[i], lz[i])});
              weight.push_back(w[i]);
            }
          }
        }
        first[e[0]] = rays.size();
        v.resize(rays.size());
        status.resize(rays.size());
        src.lookup(std::span<const Ray>(rays), std::span<value_type>(v), std::span<QueryStatus>(status), Linear{},
                   Serial{});
        for (std::uint32_t u = 0; u < e[0]; ++u) {
          idx[0] = u;
          glm::dvec3 acc(0.0);
          double wsum = 0.0;
          for (std::size_t j = first[u]; j < first[u + 1]; ++j) {
            if (status[j] != QueryStatus::ok) continue;
            acc += static_cast<double>(weight[j]) * glm::dvec3(v[j]);
            wsum += weight[j];
          }
          g.set(idx, kept[u] || !(wsum > 0.0) ? f.at(idx) : tr::encode(glm::vec3(acc / wsum)));
        }
      }
    });
  }
  std::optional<EnvMap> fallback;
  if (src.fallback())
    fallback.emplace(prefilter_ggx(*src.fallback(), fallback_dst ? *fallback_dst : src.fallback()->param(), roughness,
                                   opt, exec));
  Illumination<S, EnvMap> out(std::move(slabs), std::move(fallback));
  out.set_free_volume(volume);
  return out;
}

}  // namespace detail

/// The illumination prefiltered with the GGX lobe of `roughness` (alpha = roughness^2) about
/// each slab sample's line (see the file comment), its fallback map with prefilter_ggx, its free
/// volume kept. Roughness 0 gives a copy. Parallel over each slab's rows by default;
/// deterministic for a given opt.seed.
/// @throws Error when roughness is not in [0, 1], or on bad options
template <SampleType S, class EnvMap, ExecutionPolicy E = Parallel>
Illumination<S, EnvMap> prefilter_ggx(const Illumination<S, EnvMap>& src, float roughness,
                                      const PrefilterOptions& opt = {}, const E& exec = {}) {
  return detail::prefilter_illumination(src, roughness, nullptr, opt, exec);
}

/// prefilter_ggx of the illumination above, its fallback map prefiltered into `fallback_dst`,
/// which may be coarser than the source's (glossy_param(src.fallback()->param(), roughness)
/// sizes one to the lobe). The slabs do not depend on it: their lobe rays read the source's
/// own fallback. At roughness 0 the slabs are copied and the fallback is resampled into
/// fallback_dst (prefilter_ggx of the map at 0). Without a fallback map, fallback_dst is unused.
/// @throws Error as prefilter_ggx above
template <SampleType S, class EnvMap, ExecutionPolicy E = Parallel>
Illumination<S, EnvMap> prefilter_ggx(const Illumination<S, EnvMap>& src, float roughness,
                                      const typename EnvMap::parameterization_type& fallback_dst,
                                      const PrefilterOptions& opt = {}, const E& exec = {}) {
  return detail::prefilter_illumination(src, roughness, &fallback_dst, opt, exec);
}

}  // namespace lightslab
