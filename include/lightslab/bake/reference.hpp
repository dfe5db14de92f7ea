// SPDX-License-Identifier: MIT
/// @file
/// The direct reference: a camera view of the scene's objects in an environment, ray traced
/// pixel by pixel with the same tracer the bakers use. It is the ground truth every light-field
/// image is measured against, and the baseline a user would otherwise pay for.
///
/// `env` is any callable `glm::vec3(const glm::vec3& unit_direction)` giving the radiance arriving
/// from a direction (an environment map lookup). Pixels whose ray missed every object see the
/// environment directly; covered pixels are shaded with a shading model (render/shading.hpp).
/// Paths that end `leak` or `bounce_limit` get no refracted light (black refraction part).
/// With a dispersive material (per-channel IOR) each colour channel is traced with its own index.
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <vector>

#include <glm/vec3.hpp>

#include "../core/camera.hpp"
#include "../core/parallel.hpp"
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
inline bool scene_is_dispersive(const Scene& s) {
  for (std::uint32_t i = 0; i < s.object_count(); ++i)
    if (s.material(i).is_dispersive()) return true;
  return false;
}
}  // namespace detail

template <shading::Model M = shading::Refract, class Env>
ReferenceImage render_reference(Scene& scene, const PinholeCamera& camera, const Env& env, M model = {},
                                const TraceOptions& trace = {}, const Parallel& exec = {}) {
  const auto t0 = std::chrono::steady_clock::now();
  scene.commit();
  const bool dispersive = detail::scene_is_dispersive(scene);
  std::vector<Tracer> tracers;
  for (unsigned c = 0; c < (dispersive ? 3u : 1u); ++c) {
    TraceOptions o = trace;
    if (dispersive) o.channel = c;
    tracers.emplace_back(scene, o);
  }
  ReferenceImage img;
  img.width = camera.width();
  img.height = camera.height();
  img.pixels.assign(camera.pixel_count(), glm::vec3(0.0f));
  img.coverage.assign(camera.pixel_count(), 0.0f);
  std::mutex m;
  parallel_for(exec, img.height, 4, [&](std::size_t rb, std::size_t re) {
    BakeStats local;
    std::vector<Ray> rays(img.width);
    std::vector<TraceResult> res(img.width);
    for (std::size_t row = rb; row < re; ++row) {
      camera.generate_rows(static_cast<std::uint32_t>(row), static_cast<std::uint32_t>(row + 1), rays);
      glm::vec3* out = img.pixels.data() + row * img.width;
      float* cov = img.coverage.data() + row * img.width;
      for (std::size_t c = 0; c < tracers.size(); ++c) {
        tracers[c].trace(rays, res);
        for (std::uint32_t x = 0; x < img.width; ++x) {
          const TraceResult& r = res[x];
          local.lines += 1;
          local.segments += r.segments;
          local.hits += r.hit();
          local.misses += !r.hit();
          local.leaks += r.end == PathEnd::leak;
          local.bounce_limit += r.end == PathEnd::bounce_limit;
          glm::vec3 L;
          if (!r.hit()) {
            L = env(rays[x].direction);
          } else {
            glm::vec3 refl(0.0f), refr(0.0f);
            if constexpr (M::needs_reflection) refl = env(r.reflected);
            if constexpr (M::needs_refraction)
              if (r.valid()) refr = env(r.out.direction);
            L = shading::combine(model, r.fresnel, refl, refr);
            cov[x] = 1.0f;
          }
          if (tracers.size() == 1)
            out[x] = L;
          else
            out[x][static_cast<int>(c)] = L[static_cast<int>(c)];
        }
      }
    }
    std::lock_guard lk(m);
    img.stats += local;
  });
  img.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  img.stats.seconds = img.seconds;
  return img;
}

}  // namespace lightslab
