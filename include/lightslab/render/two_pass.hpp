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
///
/// Coordinate codes: a refraction field of `Covered<TexCoord2<T>>` (baked with
/// `EnvCoordCode<T, P>`, bake/bake.hpp) holds coordinates in the environment's own
/// parameterization P, and pass 2 is then a bilinear texture read at those coordinates, with no
/// direction encoding (the paper's pass 2). The field must have been baked in the coordinates of
/// the environment's parameterization type (any resolution): the renderer cannot check it.
/// Interpolating coordinates is wrong where the 16 taps of a pixel point to far-apart places of
/// the map (a seam: lat-long's u = 0 | 1, a cube map's faces; or a silhouette of the refracted
/// image): the `CodeBlend` policy says what pass 1 does about it:
///   - `blend::Codes`: interpolate the coordinates (the field's batch lookup; fastest, and wrong
///     at seams: a pixel straddling lat-long's seam reads the middle of the map);
///   - `blend::Directions`: decode every tap to its direction, blend the directions, normalize,
///     encode (continuous everywhere; 16 decodes and one encode per pixel);
///   - `blend::Detect{max_spread}` (the default): blend coordinates, unless the covered taps'
///     coordinates spread over more than `max_spread` in u or v, then blend directions. The
///     renderer finds those pixels through a SeamMask of each field (render/seam_mask.hpp, built
///     when the renderer is constructed), so the others keep the fast batch lookup.
/// Their cost and error are measured in examples/ and bench/ (README).
///
/// Ray4 codes: a refraction field of `Covered<Ray4<T>>` holds each outgoing ray as 4D
/// coordinates in an illumination light field, and pass 2 is a quadrilinear lookup there (the
/// paper's section 4.1). The environment is then a rank-4 field: one `LightField<Rgb<...>,
/// TwoPlane, B>` (codes in its own (u,v,s,t)), or an `Illumination` (field/illumination.hpp:
/// several slabs and a fallback map, codes baked with `AtlasRay4Code` in its SlabAtlas). With an
/// Illumination the `CodeBlend` policy applies as for coordinate codes: the seams are the
/// borders between the atlas's bands, and `blend::Directions` / `blend::Detect` blend the taps of
/// a pixel as rays (each its point nearest the atlas's centre and its direction) and encode the
/// blend anew, where codes interpolated across two slabs would address neither (measured in
/// tests/embree/illumination_test.cpp: 31.0 dB against 21.9 dB with `blend::Codes`). The
/// background is the illumination along the camera ray.
///
/// Silhouettes: the `Silhouette` policy blends the object over the background by coverage
/// (`silhouette::Blend`, the default) or cuts at a coverage threshold (`silhouette::Hard`).
///
/// Dispersion: `PerChannel<Field>` holds three refraction fields, one per colour channel (each
/// baked with that channel's index of refraction); pass 1 and pass 2 run once per channel and
/// each channel of the pixel is taken from its own field. Coverage comes from the green field.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "../backend/filter.hpp"
#include "../concepts/parameterization.hpp"
#include "../core/camera.hpp"
#include "../core/error.hpp"
#include "../core/parallel.hpp"
#include "../param/slab_atlas.hpp"
#include "../sample/covered.hpp"
#include "../field/taps.hpp"
#include "../sample/reflection.hpp"
#include "seam_mask.hpp"
#include "shading.hpp"

namespace lightslab {

struct RenderedFrame {
  std::uint32_t width = 0, height = 0;
  std::vector<glm::vec3> pixels;  ///< linear radiance, row-major, row 0 at the top
  std::vector<float> coverage;    ///< interpolated coverage of the object per pixel (0 or 1 for silhouette::Hard)
  double pass1_ms = 0.0, pass2_ms = 0.0;
  /// Pixels whose coordinate code was blended in direction space (blend::Detect found a seam;
  /// every covered pixel for blend::Directions; 0 for direction codes).
  std::size_t direction_blended = 0;
};

/// How pass 1 blends the taps of a coordinate code (see the file comment).
namespace blend {
struct Codes {
  static constexpr std::string_view name = "codes";
};
struct Directions {
  static constexpr std::string_view name = "directions";
};
struct Detect {
  static constexpr std::string_view name = "detect";
  float max_spread = 0.25f;  ///< in normalized map coordinates, per axis
};
}  // namespace blend

/// How a pixel at the object's silhouette (interpolated coverage strictly between 0 and 1) is
/// composited over the background.
namespace silhouette {
/// Blend by coverage: c * object + (1 - c) * background, an antialiased edge (the default).
struct Blend {
  static constexpr std::string_view name = "blend";
};
/// All object where coverage >= threshold, else all background: the hard edge of one ray per
/// pixel, as the direct reference traces it (render_reference), so the error against it is not
/// dominated by the edge's antialiasing (the glass sphere at 32 x 32 x 512 x 512 on a view slab:
/// 30.2 dB blended, 34.4 dB hard; bench/results/slab_accuracy.txt).
struct Hard {
  static constexpr std::string_view name = "hard";
  float threshold = 0.5f;
};
}  // namespace silhouette

template <class S>
concept SilhouettePolicy = std::same_as<S, silhouette::Blend> || std::same_as<S, silhouette::Hard>;

template <class B>
concept CodeBlend = std::same_as<B, blend::Codes> || std::same_as<B, blend::Directions> || std::same_as<B, blend::Detect>;

/// Three refraction fields of one type, one per colour channel (R, G, B), for a dispersive object.
template <class Field>
struct PerChannel {
  std::array<const Field*, 3> fields{};
};

namespace detail {
template <class F>
struct channel_fields {
  using field_type = F;
  static constexpr std::size_t count = 1;
};
template <class F>
struct channel_fields<PerChannel<F>> {
  using field_type = F;
  static constexpr std::size_t count = 3;
};
}  // namespace detail

/// Pass 1 and pass 2 of one frame, into reusable buffers (allocate once, render many frames).
template <class RefractionField, class ReflectionField, class Environment, CodeBlend Blend = blend::Detect,
          SilhouettePolicy Silhouette = silhouette::Blend>
class TwoPassRenderer {
  using channels = detail::channel_fields<RefractionField>;
  using refr_field = typename channels::field_type;
  using refr_value = typename refr_field::value_type;
  static constexpr std::size_t nch = channels::count;

 public:
  /// Whether the refraction codes are environment-map coordinates (else directions).
  static constexpr bool coordinate_codes = std::same_as<refr_value, CoveredValue<glm::vec2>>;
  /// Whether the codes are 4D ray coordinates (Covered<Ray4>) into an illumination light field
  /// (a rank-4 Environment: LightField<Rgb<...>, TwoPlane, B>): pass 2 is then a quadrilinear
  /// lookup at the decoded (u,v,s,t), and the background the illumination field along the
  /// camera ray itself.
  static constexpr bool ray_codes = std::same_as<refr_value, CoveredValue<glm::vec4>>;
  /// Whether the Ray4 codes address the slabs of an Illumination (field/illumination.hpp) through
  /// its SlabAtlas: then the `CodeBlend` policy applies to them as to coordinate codes, with the
  /// atlas's bands as the seams and rays (not directions) blended at them.
  static constexpr bool atlas_codes = ray_codes && requires(const Environment& e) { e.atlas(); };
  static_assert(coordinate_codes || ray_codes || std::same_as<refr_value, CoveredValue<glm::vec3>>,
                "TwoPassRenderer: the refraction field's value must be CoveredValue<vec3> (a direction code), "
                "CoveredValue<vec2> (environment-map coordinates) or CoveredValue<vec4> (Ray4: coordinates in an "
                "illumination light field)");
  static_assert(ray_codes == (Environment::rank == 4),
                "TwoPassRenderer: Ray4 codes are looked up in an illumination light field (a rank-4 LightField over "
                "TwoPlane), direction and coordinate codes in an environment map (rank 2)");

  /// `reflection` may be null for shading::Refract.
  TwoPassRenderer(const RefractionField& refraction, const ReflectionField* reflection, const Environment& env,
                  Blend blend = {}, Silhouette silhouette = {})
      : reflection_(reflection), env_(&env), blend_(blend), silhouette_(silhouette) {
    if constexpr (nch == 3) {
      for (std::size_t c = 0; c < 3; ++c)
        if (!refraction.fields[c]) throw Error("TwoPassRenderer: PerChannel needs three refraction fields");
      fields_ = refraction.fields;
    } else {
      fields_[0] = &refraction;
    }
    if constexpr ((coordinate_codes || atlas_codes) && std::same_as<Blend, blend::Detect>)
      for (std::size_t c = 0; c < nch; ++c) {
        const refr_field& f = *fields_[c];
        auto mask = [&](const auto& slab) {
          if constexpr (atlas_codes)
            return SeamMask(slab, env.atlas(), blend_.max_spread);
          else
            return SeamMask(slab, blend_.max_spread);
        };
        if constexpr (requires { f.slabs(); })
          for (const auto& slab : f.slabs()) masks_[c].push_back(mask(slab));
        else
          masks_[c].push_back(mask(f));
      }
  }

  void set_environment(const Environment& env) noexcept { env_ = &env; }
  /// The map the first-surface reflection is looked up in (mirror and Fresnel models), e.g. one
  /// prefiltered for glossy reflection (render/prefilter.hpp: prefilter_ggx); null (the
  /// default): the environment itself.
  void set_reflection_environment(const Environment* env) noexcept { refl_env_ = env; }

  template <shading::Model M = shading::Refract, ExecutionPolicy E = Parallel>
  const RenderedFrame& render(const PinholeCamera& camera, M model = {}, const E& exec = {}) {
    static_assert(!(M::needs_reflection && ray_codes),
                  "TwoPassRenderer: with an illumination light field only shading::Refract is rendered so far (the "
                  "reflection codes are directions, and a light field needs rays)");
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
    // The refraction field also gives the coverage: a model without refraction still looks up
    // the channel whose coverage counts.
    const std::size_t cc = nch == 3 ? 1 : 0;
    std::size_t blended = 0;
    for (std::size_t c = 0; c < nch; ++c)
      if (M::needs_refraction || c == cc) blended += pass1_refraction(c, exec);
    if constexpr (M::needs_reflection)
      reflection_->lookup(std::span<const Ray>(rays_), std::span(refl_), std::span(refl_status_), Linear{}, exec);
    const auto t1 = std::chrono::steady_clock::now();
    // Pass 2: the directions (or coordinates) they point at, looked up in the environment, each
    // only where it is needed: the background where coverage < 1, the object's codes where > 0.
    parallel_for(exec, n, 4096, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        const bool ok = refr_status_[cc][i] == QueryStatus::ok;
        cov_[i] = ok ? refr_[cc][i].coverage : 0.0f;
        if constexpr (std::same_as<Silhouette, silhouette::Hard>)
          cov_[i] = cov_[i] >= silhouette_.threshold && cov_[i] > 0.0f ? 1.0f : 0.0f;
      }
    });
    bg_idx_.clear();
    obj_idx_.clear();
    for (std::size_t i = 0; i < n; ++i) {
      if (cov_[i] < 1.0f) bg_idx_.push_back(static_cast<std::uint32_t>(i));
      if (cov_[i] > 0.0f) obj_idx_.push_back(static_cast<std::uint32_t>(i));
    }
    // Gathers query(i) for the listed pixels, looks them up, scatters the values into out.
    auto compact = [&](const std::vector<std::uint32_t>& idx, auto&& query, auto&& lookup, std::vector<env_value>& out) {
      using Q = std::remove_cvref_t<decltype(query(std::size_t{0}))>;
      auto& q = [&]() -> std::vector<Q>& {
        if constexpr (std::same_as<Q, glm::vec2>) return q2_;
        else if constexpr (std::same_as<Q, glm::vec4>) return q4_;
        else if constexpr (std::same_as<Q, Ray>) return qr_;
        else return q3_;
      }();
      q.resize(idx.size());
      vals_.resize(idx.size());
      parallel_for(exec, idx.size(), 4096, [&](std::size_t b, std::size_t e) {
        for (std::size_t k = b; k < e; ++k) q[k] = query(idx[k]);
      });
      lookup(std::span<const Q>(q), std::span(vals_));
      parallel_for(exec, idx.size(), 4096, [&](std::size_t b, std::size_t e) {
        for (std::size_t k = b; k < e; ++k) out[idx[k]] = vals_[k];
      });
    };
    auto by_direction = [&](const Environment* env) {  // by the query: a direction (a map) or a ray (a light field)
      return [&, env]<class Q>(std::span<const Q> q, std::span<env_value> v) { env->lookup(q, v, {}, Linear{}, exec); };
    };
    if constexpr (ray_codes)
      compact(bg_idx_, [&](std::size_t i) { return rays_[i]; }, by_direction(env_), bg_);
    else
      compact(bg_idx_, [&](std::size_t i) { return rays_[i].direction; }, by_direction(env_), bg_);
    if constexpr (M::needs_refraction)
      for (std::size_t c = 0; c < nch; ++c) {
        if constexpr (ray_codes)
          compact(obj_idx_, [&](std::size_t i) { return refr_[c][i].value; },
                  [&](std::span<const glm::vec4> q, std::span<env_value> v) { env_->lookup_coords(q, v, Linear{}, exec); },
                  refr_rgb_[c]);
        else if constexpr (coordinate_codes)
          compact(obj_idx_, [&](std::size_t i) { return refr_[c][i].value; },
                  [&](std::span<const glm::vec2> q, std::span<env_value> v) { env_->lookup_coords(q, v, Linear{}, exec); },
                  refr_rgb_[c]);
        else  // a zero direction (a path that never got out) looks up nothing: black
          compact(obj_idx_, [&](std::size_t i) { return refr_[c][i].value; }, by_direction(env_), refr_rgb_[c]);
      }
    if constexpr (M::needs_reflection)
      compact(obj_idx_,
              [&](std::size_t i) { return refl_status_[i] == QueryStatus::ok ? refl_[i].value.direction : glm::vec3(0.0f); },
              by_direction(refl_env_ ? refl_env_ : env_), refl_rgb_);
    parallel_for(exec, n, 4096, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        const float c = cov_[i];
        if (!(c > 0.0f)) {
          frame_.pixels[i] = bg_[i];
          continue;
        }
        glm::vec3 refl(0.0f), refr(0.0f);
        float F = 0.0f;
        if constexpr (M::needs_refraction) {
          if constexpr (nch == 3)
            refr = glm::vec3(refr_rgb_[0][i].r, refr_rgb_[1][i].g, refr_rgb_[2][i].b);
          else
            refr = refr_rgb_[0][i];
          if constexpr (coordinate_codes || ray_codes)  // a pixel no channel's taps covered looks up nothing
            for (std::size_t k = 0; k < nch; ++k)
              if (!(refr_[k][i].coverage > 0.0f)) refr[static_cast<int>(nch == 3 ? k : 0)] = 0.0f;
        }
        if constexpr (M::needs_reflection) {
          refl = refl_rgb_[i];
          F = refl_[i].value.fresnel;
        }
        const glm::vec3 L = shading::combine(model, F, refl, refr);
        frame_.pixels[i] = c < 1.0f ? c * L + (1.0f - c) * bg_[i] : L;
      }
    });
    frame_.coverage = cov_;
    frame_.direction_blended = blended;
    const auto t2 = std::chrono::steady_clock::now();
    frame_.pass1_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    frame_.pass2_ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
    return frame_;
  }

  const RenderedFrame& frame() const noexcept { return frame_; }

 private:
  using refl_value = typename ReflectionField::value_type;
  using env_value = typename Environment::value_type;

  /// Pass 1 of one refraction field into refr_[c] and refr_status_[c] (channel c).
  /// Returns how many pixels were blended in direction space.
  template <ExecutionPolicy E>
  std::size_t pass1_refraction(std::size_t c, const E& exec) {
    const refr_field& field = *fields_[c];
    auto& out = refr_[c];
    auto& status = refr_status_[c];
    const std::size_t n = rays_.size();
    if constexpr (!(coordinate_codes || atlas_codes) || std::same_as<Blend, blend::Codes>) {
      field.lookup(std::span<const Ray>(rays_), std::span(out), std::span(status), Linear{}, exec);
      return 0;
    } else if constexpr (std::same_as<Blend, blend::Detect>) {
      // The batch lookup, then direction blending where the pixel's cell is flagged.
      field.lookup(std::span<const Ray>(rays_), std::span(out), std::span(status), Linear{}, exec);
      std::atomic<std::size_t> blended{0};
      const auto& env_param = blend_space();
      const auto& masks = masks_[c];
      parallel_for(exec, n, 4096, [&](std::size_t b, std::size_t e) {
        std::size_t local = 0;
        for (std::size_t i = b; i < e; ++i) {
          if (!has_coordinates(status[i]) || !(out[i].coverage > 0.0f)) continue;
          const Ray& ray = rays_[i];
          std::size_t k = 0;
          const TwoPlane* param;
          if constexpr (requires { field.slabs(); }) {
            k = field.select(ray);
            param = &field[k].param();
          } else {
            param = &field.param();
          }
          const Encoded<4> en = param->encode(ray);
          if (!masks[k].flagged_at(param->to_grid(en.coord))) continue;
          const auto r = blend_pixel(field, env_param, ray);
          out[i] = r.value;
          local += r.by_direction;
        }
        blended.fetch_add(local, std::memory_order_relaxed);
      });
      return blended.load();
    } else {
      std::atomic<std::size_t> blended{0};
      const auto& env_param = blend_space();
      parallel_for(exec, n, 1024, [&](std::size_t b, std::size_t e) {
        std::size_t local = 0;
        for (std::size_t i = b; i < e; ++i) {
          const auto r = blend_pixel(field, env_param, rays_[i]);
          out[i] = r.value;
          status[i] = r.status;
          local += r.by_direction;
        }
        blended.fetch_add(local, std::memory_order_relaxed);
      });
      return blended.load();
    }
  }

  /// Where taps are blended: the environment map's directions, or the atlas's rays.
  const auto& blend_space() const noexcept {
    if constexpr (atlas_codes)
      return env_->atlas();
    else
      return env_->param();
  }

  struct Blended {
    refr_value value{};
    QueryStatus status = QueryStatus::invalid;
    bool by_direction = false;
  };

  /// The direction-space blend of one pixel: every covered tap decoded to its direction, the
  /// directions blended with the taps' weights, encoded back (blend::Directions; blend::Detect for
  /// the pixels its SeamMask flags).
  template <class EnvParam>
  Blended blend_pixel(const refr_field& field, const EnvParam& env_param, const Ray& ray) const {
    using code = typename refr_field::sample_type;
    using tr = sample_traits<code>;
    struct TapValue {
      glm::vec2 uv;
      float w;  // weight * coverage
    };
    std::array<TapValue, 16> taps;
    std::size_t k = 0;
    float cov = 0.0f;
    Blended r;
    r.status = visit_taps(field, ray, [&](const code& s, float w) {
      const auto a = tr::load(s);  // premultiplied: (u c, v c, c)
      const float cw = a[2] * w;
      cov += cw;
      if (!(a[2] > 0.0f)) return;
      if (k < taps.size()) taps[k++] = {glm::vec2(a[0] / a[2], a[1] / a[2]), cw};
    });
    if (!has_coordinates(r.status) || !(cov > 0.0f)) {
      r.value = {glm::vec2(0.0f), has_coordinates(r.status) ? cov : 0.0f};
      return r;
    }
    glm::vec3 d(0.0f);
    for (std::size_t j = 0; j < k; ++j) d += taps[j].w * env_param.decode(taps[j].uv);
    const Encoded<2> e = env_param.encode(d);
    // Directions that cancel out (taps pointing in opposite ways) have no blend: take the
    // heaviest tap's coordinates.
    if (e.status != QueryStatus::ok) {
      std::size_t best = 0;
      for (std::size_t j = 1; j < k; ++j)
        if (taps[j].w > taps[best].w) best = j;
      r.value = {taps[best].uv, cov};
    } else {
      r.value = {e.coord, cov};
    }
    r.by_direction = true;
    return r;
  }

  /// The ray-space blend of one pixel of atlas Ray4 codes: every covered tap decoded to its ray,
  /// each ray taken as its point nearest the atlas's centre and its direction, those blended with
  /// the taps' weights (the direction normalized) and the blended ray encoded back in the atlas
  /// (which picks its slab anew).
  Blended blend_pixel(const refr_field& field, const SlabAtlas& atlas, const Ray& ray) const {
    using code = typename refr_field::sample_type;
    using tr = sample_traits<code>;
    glm::vec3 P(0.0f), D(0.0f);
    glm::vec4 heaviest(0.0f);
    float best_w = -1.0f, cov = 0.0f;
    Blended r;
    const glm::vec3 centre = atlas.center();
    r.status = visit_taps(field, ray, [&](const code& s, float w) {
      const auto a = tr::load(s);  // premultiplied: (u c, v c, s c, t c, c)
      const float cw = a[4] * w;
      cov += cw;
      if (!(a[4] > 0.0f)) return;
      const glm::vec4 c(a[0] / a[4], a[1] / a[4], a[2] / a[4], a[3] / a[4]);
      const Ray q = atlas.decode(c);
      P += cw * (q.origin + glm::dot(centre - q.origin, q.direction) * q.direction);
      D += cw * q.direction;
      if (cw > best_w) {
        best_w = cw;
        heaviest = c;
      }
    });
    if (!has_coordinates(r.status) || !(cov > 0.0f)) {
      r.value = {glm::vec4(0.0f), has_coordinates(r.status) ? cov : 0.0f};
      return r;
    }
    const float wsum = best_w >= 0.0f ? glm::length(D) : 0.0f;
    const Encoded<4> e = wsum > 1e-6f ? atlas.encode(Ray{P / cov, D}) : Encoded<4>{};
    // Rays that cancel out (taps pointing in opposite ways) have no blend: take the heaviest tap.
    r.value = {e.status == QueryStatus::ok ? e.coord : heaviest, cov};
    r.by_direction = true;
    return r;
  }

  void resize(std::size_t n) {
    rays_.resize(n);
    for (std::size_t c = 0; c < nch; ++c) {
      refr_[c].resize(n);
      refr_status_[c].resize(n);
      refr_rgb_[c].resize(n);
    }
    refl_.resize(n);
    refl_status_.resize(n);
    cov_.resize(n);
    bg_.resize(n);
    refl_rgb_.resize(n);
    frame_.pixels.resize(n);
  }

  std::array<const refr_field*, nch> fields_{};
  std::array<std::vector<SeamMask>, nch> masks_;  // blend::Detect: per field (per slab of a SlabSet)
  const ReflectionField* reflection_;
  const Environment* env_;
  const Environment* refl_env_ = nullptr;
  Blend blend_;
  Silhouette silhouette_;
  RenderedFrame frame_;
  std::vector<Ray> rays_;
  std::array<std::vector<refr_value>, nch> refr_;
  std::array<std::vector<QueryStatus>, nch> refr_status_;
  std::array<std::vector<env_value>, nch> refr_rgb_;
  std::vector<refl_value> refl_;
  std::vector<QueryStatus> refl_status_;
  std::vector<float> cov_;
  std::vector<std::uint32_t> bg_idx_, obj_idx_;  // pixels that need the background / the object's codes
  std::vector<glm::vec2> q2_;                     // compact queries and values of one pass-2 lookup
  std::vector<glm::vec3> q3_;
  std::vector<glm::vec4> q4_;
  std::vector<Ray> qr_;
  std::vector<env_value> vals_;
  std::vector<env_value> bg_, refl_rgb_;
};

}  // namespace lightslab
