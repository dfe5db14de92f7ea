// SPDX-License-Identifier: MIT
/// @file
/// The two-pass renderer (the paper's section 4): pass 1 looks every camera ray up in the
/// geometry field(s) and gets a code (here: the outgoing direction) with its coverage, and for the
/// Fresnel and mirror models the first-surface reflection direction with its Fresnel weight; pass 2
/// looks those directions up in the illumination, an environment map of any parameterization
/// (`LightField<Rgb<...>, EnvParam, B>` with a direction as its query). The environment is a
/// run-time argument: exchanging it needs no re-bake.
///
/// Pixels: where the camera ray misses the object (coverage 0, or the ray outside the field) the
/// pixel sees the environment along the ray itself; at a silhouette the shaded value and the
/// background are blended by the interpolated coverage. A zero code direction (a path that never
/// got out of the object) looks up nothing and contributes black.
///
/// Geometry fields are anything with a batch `lookup(span<const Ray>, span<value>, span<QueryStatus>)`
/// whose value is `CoveredValue<glm::vec3>` (refraction: `Covered<Direction3<T>>`) or
/// `CoveredValue<ReflectionValue>` (reflection: `Covered<Reflection<T>>`): a LightField over a
/// TwoPlane or a SlabSet.
#pragma once

#include <chrono>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "../backend/filter.hpp"
#include "../concepts/parameterization.hpp"
#include "../core/camera.hpp"
#include "../core/error.hpp"
#include "../core/parallel.hpp"
#include "../sample/covered.hpp"
#include "../sample/reflection.hpp"
#include "shading.hpp"

namespace lightslab {

struct RenderedFrame {
  std::uint32_t width = 0, height = 0;
  std::vector<glm::vec3> pixels;  ///< linear radiance, row-major, row 0 at the top
  std::vector<float> coverage;    ///< interpolated coverage of the object per pixel
  double pass1_ms = 0.0, pass2_ms = 0.0;
};

/// Pass 1 and pass 2 of one frame, into reusable buffers (allocate once, render many frames).
template <class RefractionField, class ReflectionField, class Environment>
class TwoPassRenderer {
 public:
  /// `reflection` may be null for shading::Refract.
  TwoPassRenderer(const RefractionField& refraction, const ReflectionField* reflection, const Environment& env)
      : refraction_(&refraction), reflection_(reflection), env_(&env) {}

  void set_environment(const Environment& env) noexcept { env_ = &env; }

  template <shading::Model M = shading::Refract, ExecutionPolicy E = Parallel>
  const RenderedFrame& render(const PinholeCamera& camera, M model = {}, const E& exec = {}) {
    if constexpr (M::needs_reflection)
      if (!reflection_) throw Error("TwoPassRenderer: the " + std::string(M::name) + " model needs a reflection field");
    const std::size_t n = camera.pixel_count();
    frame_.width = camera.width();
    frame_.height = camera.height();
    resize(n);
    const auto t0 = std::chrono::steady_clock::now();
    parallel_for(exec, camera.height(), 16, [&](std::size_t b, std::size_t e) {
      const std::size_t w = camera.width();
      camera.generate_rows(static_cast<std::uint32_t>(b), static_cast<std::uint32_t>(e),
                           std::span(rays_).subspan(b * w, (e - b) * w));
    });
    // Pass 1: the codes.
    refraction_->lookup(std::span<const Ray>(rays_), std::span(refr_), std::span(refr_status_), Linear{}, exec);
    if constexpr (M::needs_reflection)
      reflection_->lookup(std::span<const Ray>(rays_), std::span(refl_), std::span(refl_status_), Linear{}, exec);
    const auto t1 = std::chrono::steady_clock::now();
    // Pass 2: the directions they point in, looked up in the environment.
    parallel_for(exec, n, 4096, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        const bool ok = refr_status_[i] == QueryStatus::ok;
        cov_[i] = ok ? refr_[i].coverage : 0.0f;
        // A fully covered pixel needs no background: a zero direction looks up nothing.
        bg_dir_[i] = cov_[i] < 1.0f ? rays_[i].direction : glm::vec3(0.0f);
        refr_dir_[i] = cov_[i] > 0.0f ? refr_[i].value : glm::vec3(0.0f);
        if constexpr (M::needs_reflection)
          refl_dir_[i] = cov_[i] > 0.0f && refl_status_[i] == QueryStatus::ok ? refl_[i].value.direction : glm::vec3(0.0f);
      }
    });
    env_->lookup(std::span<const glm::vec3>(bg_dir_), std::span(bg_), {}, Linear{}, exec);
    if constexpr (M::needs_refraction)
      env_->lookup(std::span<const glm::vec3>(refr_dir_), std::span(refr_rgb_), {}, Linear{}, exec);
    if constexpr (M::needs_reflection)
      env_->lookup(std::span<const glm::vec3>(refl_dir_), std::span(refl_rgb_), {}, Linear{}, exec);
    parallel_for(exec, n, 4096, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        const float c = cov_[i];
        if (!(c > 0.0f)) {
          frame_.pixels[i] = bg_[i];
          continue;
        }
        glm::vec3 refl(0.0f), refr(0.0f);
        float F = 0.0f;
        if constexpr (M::needs_refraction) refr = refr_rgb_[i];
        if constexpr (M::needs_reflection) {
          refl = refl_rgb_[i];
          F = refl_[i].value.fresnel;
        }
        const glm::vec3 L = shading::combine(model, F, refl, refr);
        frame_.pixels[i] = c < 1.0f ? c * L + (1.0f - c) * bg_[i] : L;
      }
    });
    frame_.coverage = cov_;
    const auto t2 = std::chrono::steady_clock::now();
    frame_.pass1_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    frame_.pass2_ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
    return frame_;
  }

  const RenderedFrame& frame() const noexcept { return frame_; }

 private:
  using refr_value = typename RefractionField::value_type;
  using refl_value = typename ReflectionField::value_type;
  using env_value = typename Environment::value_type;

  void resize(std::size_t n) {
    rays_.resize(n);
    refr_.resize(n);
    refr_status_.resize(n);
    refl_.resize(n);
    refl_status_.resize(n);
    cov_.resize(n);
    bg_dir_.resize(n);
    refr_dir_.resize(n);
    refl_dir_.resize(n);
    bg_.resize(n);
    refr_rgb_.resize(n);
    refl_rgb_.resize(n);
    frame_.pixels.resize(n);
  }

  const RefractionField* refraction_;
  const ReflectionField* reflection_;
  const Environment* env_;
  RenderedFrame frame_;
  std::vector<Ray> rays_;
  std::vector<refr_value> refr_;
  std::vector<refl_value> refl_;
  std::vector<QueryStatus> refr_status_, refl_status_;
  std::vector<float> cov_;
  std::vector<glm::vec3> bg_dir_, refr_dir_, refl_dir_;
  std::vector<env_value> bg_, refr_rgb_, refl_rgb_;
};

}  // namespace lightslab
