// SPDX-License-Identifier: MIT
/// @file
/// The direct reference: a camera view of the scene's objects in an environment, ray traced
/// pixel by pixel with the same tracer the bakers use. It is the ground truth every light-field
/// image is measured against, and the baseline a user would otherwise pay for.
///
/// `env` is any callable `glm::vec3(const glm::vec3& unit_direction)` giving the radiance arriving
/// from a direction (an environment map lookup), or `glm::vec3(const Ray&)` giving the radiance
/// along a ray (the near-field surroundings of the object: `SurroundingsRadiance`,
/// bake/surroundings.hpp); the ray of a pixel that misses is the camera's, that of a refracted
/// path its outgoing ray from the last surface point, that of the reflection from the first hit. Pixels whose ray missed every object see the
/// environment directly; covered pixels are shaded with a shading model (render/shading.hpp).
/// Paths that end `leak` or `bounce_limit` get no refracted light (black refraction part).
/// With a dispersive material (per-channel IOR) each colour channel is traced with its own index.
#pragma once

#include <algorithm>
#include <chrono>
#include <concepts>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <span>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "../core/camera.hpp"
#include "../core/parallel.hpp"
#include "../detail/env_map.hpp"
#include "../render/relight.hpp"
#include "../render/shading.hpp"
#include "bake.hpp"
#include "tracer.hpp"

namespace lightslab {

struct ReferenceImage {
  std::uint32_t width = 0, height = 0;
  std::vector<glm::vec3> pixels;  ///< linear radiance, row-major, row 0 at the top
  std::vector<float> coverage;    ///< 1 where the pixel's ray hit an object
  BakeStats stats;                ///< lines = pixels traced (per channel), segments, hits, leaks...
  double seconds = 0.0;           ///< wall time of the render
};

namespace detail {
/// An environment callable of a ray (near-field surroundings: SurroundingsRadiance) gets the
/// ray; one of a direction (a map) gets its direction.
template <class Env>
glm::vec3 radiance_along(const Env& env, const Ray& r) {
  if constexpr (std::invocable<const Env&, const Ray&>)
    return glm::vec3(env(r));
  else
    return glm::vec3(env(r.direction));
}
/// out[i] = radiance_along(env, rays[i]): in one call where env takes a batch of rays
/// (SurroundingsRadiance: in packets), else ray by ray.
template <class Env>
void radiance_along(const Env& env, std::span<const Ray> rays, std::span<glm::vec3> out) {
  if constexpr (requires { env(rays, out); }) {
    env(rays, out);
  } else {
    for (std::size_t i = 0; i < rays.size(); ++i) out[i] = radiance_along(env, rays[i]);
  }
}

inline bool scene_is_dispersive(const Scene& s) {
  for (std::uint32_t i = 0; i < s.object_count(); ++i)
    if (s.material(i).is_dispersive()) return true;
  return false;
}
}  // namespace detail

/// The reference for glossy reflection along rays: the radiance of `radiance` (a callable of a
/// ray, e.g. SurroundingsRadiance) averaged over the GGX lobe of `roughness` about a ray, with
/// the kernel of render/prefilter.hpp (split sum n = v = r, alpha = roughness^2):
///     P(o, r) = integral L(o, l) D(h) (r . l)+ dl / integral D(h) (r . l)+ dl,  h = normalize(r + l),
/// every lobe ray from the ray's own origin o (the reflection point: no pivot). Integrated by a
/// product quadrature over the hemisphere about r, not by sampling the lobe (so it shares no
/// estimator with the prefilters): polar angle theta = (pi / 2) x^2 at `polar` midpoints x (dense
/// where the lobe is), `azimuth` angles per ring, each ring turned by the golden angle. Roughness
/// 0 is `radiance` itself. The cost is polar x azimuth rays per call, traced as one batch where
/// `radiance` also takes a span of rays and one of radiances (SurroundingsRadiance: in packets),
/// with the same sums as ray by ray.
template <class Radiance>
struct GlossyRadiance {
  Radiance radiance;
  float roughness = 0.3f;
  unsigned polar = 32, azimuth = 24;
  glm::vec3 operator()(const Ray& ray) const {
    glm::vec3 r(0.0f);
    if (roughness == 0.0f || !detail::unit_direction(ray.direction, r)) return glm::vec3(radiance(ray));
    const double a2 = std::pow(double(roughness), 4.0), pi = 3.14159265358979323846;
    // an orthonormal basis about r
    const glm::vec3 helper = std::abs(r.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
    const glm::vec3 tx = glm::normalize(glm::cross(helper, r)), ty = glm::cross(r, tx);
    // the lobe's rays and weights, then their radiance: in one batch where the callable takes
    // one (SurroundingsRadiance: packets), else ray by ray; summed in the same order either way
    std::vector<Ray> rays;
    std::vector<double> weights;
    rays.reserve(std::size_t{polar} * azimuth);
    weights.reserve(rays.capacity());
    for (unsigned i = 0; i < polar; ++i) {
      const double x = (i + 0.5) / polar, theta = 0.5 * pi * x * x;
      const double ch = std::cos(0.5 * theta), dd = ch * ch * (a2 - 1.0) + 1.0;
      const double D = a2 / (pi * dd * dd);
      const double w = D * std::cos(theta) * std::sin(theta) * pi * x;  // dtheta/dx = pi x; dphi constant
      if (!(w > 0.0)) continue;
      for (unsigned j = 0; j < azimuth; ++j) {
        const double phi = 2.0 * pi * (j + 0.5) / azimuth + 2.399963229728653 * i;
        const glm::vec3 l = glm::vec3(std::sin(theta) * std::cos(phi)) * tx +
                            glm::vec3(std::sin(theta) * std::sin(phi)) * ty + glm::vec3(std::cos(theta)) * r;
        rays.push_back(Ray{ray.origin, l});
        weights.push_back(w);
      }
    }
    std::vector<glm::vec3> seen(rays.size());
    detail::radiance_along(radiance, std::span<const Ray>(rays), std::span<glm::vec3>(seen));
    glm::dvec3 acc(0.0);
    double wsum = 0.0;
    for (std::size_t k = 0; k < rays.size(); ++k) {
      acc += weights[k] * glm::dvec3(seen[k]);
      wsum += weights[k];
    }
    return glm::vec3(acc / wsum);
  }
};
template <class Radiance>
GlossyRadiance(Radiance, float) -> GlossyRadiance<Radiance>;
template <class Radiance>
GlossyRadiance(Radiance, float, unsigned, unsigned) -> GlossyRadiance<Radiance>;

/// The reference with the first-surface reflection looked up in its own environment
/// `reflection_env` (a map prefiltered for glossy reflection, render/prefilter.hpp), and
/// everything else (misses, refracted paths) in `env`.
///
/// `spp` rays per pixel (default 1: one ray through the pixel's centre, as the light-field
/// render looks up) at the points ((k + 1/2) / spp, frac(phi2(k) + 1/(2 spp))) of the pixel,
/// k < spp, phi2 the base-2 radical inverse (a shifted Hammersley set, deterministic), averaged
/// with equal weights; coverage is then the fraction of them that hit.
///
/// render_reference_into renders into `img`, reusing its buffers: for repeated frames, as the
/// light-field renderer keeps its frame. (A fresh 512x512 image's first touch costs about 8 ms of
/// page faults on the 2-core build machine, a third of a frame's trace.)
/// @throws Error when spp is 0 or above 4096.
template <shading::Model M, class Env, class ReflEnv>
void render_reference_into(ReferenceImage& img, Scene& scene, const PinholeCamera& camera, const Env& env,
                           const ReflEnv& reflection_env, M model, const TraceOptions& trace = {},
                           const Parallel& exec = {}, unsigned spp = 1) {
  if (spp < 1 || spp > 4096) throw Error("render_reference: " + std::to_string(spp) + " samples per pixel is not in [1, 4096]");
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<glm::vec2> offsets(spp);
  for (unsigned k = 0; k < spp; ++k) {
    unsigned bits = k, rev = 0;
    for (int b = 0; b < 32; ++b, bits >>= 1) rev = (rev << 1) | (bits & 1u);
    const double y = std::fmod(double(rev) / 4294967296.0 + 0.5 / spp, 1.0);
    offsets[k] = {static_cast<float>((k + 0.5) / spp), static_cast<float>(y)};
  }
  const float inv_spp = 1.0f / static_cast<float>(spp);
  scene.commit();
  const bool dispersive = detail::scene_is_dispersive(scene);
  std::vector<Tracer> tracers;
  for (unsigned c = 0; c < (dispersive ? 3u : 1u); ++c) {
    TraceOptions o = trace;
    if (dispersive) o.channel = c;
    tracers.emplace_back(scene, o);
  }
  img.stats = {};
  img.width = camera.width();
  img.height = camera.height();
  img.pixels.assign(camera.pixel_count(), glm::vec3(0.0f));
  img.coverage.assign(camera.pixel_count(), 0.0f);
  std::mutex m;
  // Work: bands of 4 rows, traced in 4x4 pixel tiles (coherent packets of 16).
  constexpr std::uint32_t band = 4;
  const std::uint32_t bands = (img.height + band - 1) / band;
  parallel_for(exec, bands, 1, [&](std::size_t bb, std::size_t be) {
    BakeStats local;
    std::vector<Ray> rays;
    std::vector<std::uint32_t> where;
    std::vector<TraceResult> res;
    // the rays whose radiance the paths need, in env (misses, refracted rays) and reflection_env
    // (reflections), each looked up as one batch; at[i] / refl_at[i]: ray i's entry
    std::vector<Ray> env_rays, refl_rays;
    std::vector<glm::vec3> env_L, refl_L;
    std::vector<std::uint32_t> at, refl_at;
    for (std::size_t b = bb; b < be; ++b) {
      const std::uint32_t y0 = static_cast<std::uint32_t>(b) * band, ny = std::min(band, img.height - y0);
      rays.clear();
      where.clear();
      for (std::uint32_t x0 = 0; x0 < img.width; x0 += 4)
        for (std::uint32_t y = y0; y < y0 + ny; ++y)
          for (std::uint32_t x = x0; x < std::min(x0 + 4, img.width); ++x)
            for (const glm::vec2& o : offsets) {
              rays.push_back(spp == 1 ? camera.ray(x, y)
                                      : camera.ray_at((static_cast<float>(x) + o.x) / static_cast<float>(img.width),
                                                      (static_cast<float>(y) + o.y) / static_cast<float>(img.height)));
              where.push_back(y * img.width + x);
            }
      res.resize(rays.size());
      for (std::size_t c = 0; c < tracers.size(); ++c) {
        tracers[c].trace(rays, res, Packets::whole_paths);
        env_rays.clear();
        refl_rays.clear();
        at.assign(rays.size(), 0);
        refl_at.assign(rays.size(), 0);
        for (std::size_t i = 0; i < rays.size(); ++i) {
          const TraceResult& r = res[i];
          const auto add = [](std::vector<Ray>& list, const Ray& q) {
            list.push_back(q);
            return static_cast<std::uint32_t>(list.size() - 1);
          };
          if (!r.hit()) {
            at[i] = add(env_rays, rays[i]);
          } else {
            if constexpr (M::needs_reflection) refl_at[i] = add(refl_rays, Ray{r.first_point, r.reflected});
            if constexpr (M::needs_refraction)
              if (r.valid()) at[i] = add(env_rays, r.out);
          }
        }
        env_L.resize(env_rays.size());
        refl_L.resize(refl_rays.size());
        detail::radiance_along(env, std::span<const Ray>(env_rays), std::span<glm::vec3>(env_L));
        detail::radiance_along(reflection_env, std::span<const Ray>(refl_rays), std::span<glm::vec3>(refl_L));
        for (std::size_t i = 0; i < rays.size(); ++i) {
          const TraceResult& r = res[i];
          const std::size_t k = where[i];
          local.lines += 1;
          local.segments += r.segments;
          local.hits += r.hit();
          local.misses += !r.hit();
          local.leaks += r.end == PathEnd::leak;
          local.bounce_limit += r.end == PathEnd::bounce_limit;
          glm::vec3 L;
          if (!r.hit()) {
            L = env_L[at[i]];
          } else {
            glm::vec3 refl(0.0f), refr(0.0f);
            if constexpr (M::needs_reflection) refl = refl_L[refl_at[i]];
            if constexpr (M::needs_refraction)
              if (r.valid()) refr = env_L[at[i]];
            L = shading::combine(model, r.fresnel, refl, refr);
            if (c == 0) img.coverage[k] += inv_spp;
          }
          if (spp == 1) {
            if (tracers.size() == 1)
              img.pixels[k] = L;
            else
              img.pixels[k][static_cast<int>(c)] = L[static_cast<int>(c)];
          } else if (tracers.size() == 1) {
            img.pixels[k] += inv_spp * L;
          } else {
            img.pixels[k][static_cast<int>(c)] += inv_spp * L[static_cast<int>(c)];
          }
        }
      }
    }
    std::lock_guard lk(m);
    img.stats += local;
  });
  img.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  img.stats.seconds = img.seconds;
}

/// The reference in a new image (render_reference_into).
template <shading::Model M, class Env, class ReflEnv>
ReferenceImage render_reference(Scene& scene, const PinholeCamera& camera, const Env& env, const ReflEnv& reflection_env,
                                M model, const TraceOptions& trace = {}, const Parallel& exec = {}, unsigned spp = 1) {
  ReferenceImage img;
  render_reference_into(img, scene, camera, env, reflection_env, model, trace, exec, spp);
  return img;
}

/// The reference's relighting (render/relight.hpp): adds to each pixel the highlight of `lights`
/// at the first surface its camera ray meets (traced at the pixel's centre, whatever the image's
/// samples per pixel), with the traced shading normal and point; the counterpart of `relight`.
/// @throws Error when the image's size is not the camera's, or for bad lights, IOR or lobe
///         (render/relight.hpp).
template <HighlightLobe Lobe>
void add_highlights(ReferenceImage& img, Scene& scene, const PinholeCamera& camera, std::span<const LocalLight> lights,
                    Lobe lobe_, float ior, const Parallel& exec = {}) {
  if (img.width != camera.width() || img.height != camera.height() || img.pixels.size() != camera.pixel_count())
    throw Error("add_highlights: the image's size is not the camera's");
  detail::check_highlight_inputs("add_highlights", lights, lobe_, ior);
  scene.commit();
  const Tracer first(scene, {.max_interactions = 1});
  parallel_for(exec, camera.height(), 8, [&](std::size_t b, std::size_t e) {
    std::vector<Ray> rays(camera.width());
    std::vector<TraceResult> res(camera.width());
    for (std::size_t y = b; y < e; ++y) {
      for (std::uint32_t x = 0; x < camera.width(); ++x) rays[x] = camera.ray(x, static_cast<std::uint32_t>(y));
      first.trace(rays, res);
      for (std::uint32_t x = 0; x < camera.width(); ++x)
        if (res[x].hit())
          img.pixels[y * camera.width() + x] +=
              local_highlight(lobe_, res[x].first_point, res[x].first_normal, -glm::normalize(rays[x].direction), lights, ior);
    }
  });
}

template <shading::Model M = shading::Refract, class Env>
ReferenceImage render_reference(Scene& scene, const PinholeCamera& camera, const Env& env, M model = {},
                                const TraceOptions& trace = {}, const Parallel& exec = {}, unsigned spp = 1) {
  return render_reference(scene, camera, env, env, model, trace, exec, spp);
}
template <shading::Model M = shading::Refract, class Env>
void render_reference_into(ReferenceImage& img, Scene& scene, const PinholeCamera& camera, const Env& env, M model = {},
                           const TraceOptions& trace = {}, const Parallel& exec = {}, unsigned spp = 1) {
  render_reference_into(img, scene, camera, env, env, model, trace, exec, spp);
}

}  // namespace lightslab
