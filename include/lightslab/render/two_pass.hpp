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
/// `CoveredValue<ReflectionValue>` (reflection: `Covered<Reflection<T>>`; or a SurfaceReflection
/// of a `Covered<Surface<T>>` field, below): a LightField over a TwoPlane or a SlabSet.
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
/// Reflection: the Fresnel and mirror models read the first-surface reflection from a
/// `ReflectionField`, either a field of `Covered<Reflection<T>>` (the mirror direction and F,
/// looked up by direction in an environment map) or a `SurfaceReflection`
/// (render/surface_reflection.hpp: a surface field's normal and distance and the IOR give each
/// pixel's reflected ray from its first hit, and F at the camera ray's angle). With an
/// illumination light field only the latter can be looked up (a ray, not a direction): the near
/// field's reflections (tests/embree/illumination_test.cpp: Fresnel 31.6 dB against 16.9 dB by
/// direction in the map seen from the centre; mirror 21.7 against 15.9 dB).
///
/// Silhouettes: the `Silhouette` policy blends the object over the background by coverage
/// (`silhouette::Blend`, the default) or cuts at a coverage threshold (`silhouette::Hard`).
///
/// Dispersion: `PerChannel<Field>` holds three refraction fields, one per colour channel (each
/// baked with that channel's index of refraction); pass 1 and pass 2 run once per channel and
/// each channel of the pixel is taken from its own field. Coverage comes from the green field.
///
/// Speed: the passes run interleaved over chunks of rows on the threads of the execution policy
/// (a chunk's camera rays, codes and values stay in cache from one step to the next; the
/// frame's `pass1_ms` and `pass2_ms` split its time in proportion to the threads' time in each).
/// Pass 1 skips the lookups it knows the result of: rays outside the slab (pass 2 shows the
/// background along them) and rays whose 16 taps all missed the object, found through a
/// CoverageTiles of each one-slab field (render/coverage_tiles.hpp, built from the fields'
/// samples when the renderer is constructed: a field changed afterwards needs a new renderer).
/// The image is the same, bit for bit, as without the skipping. Pass 2 looks up the background
/// only where coverage < 1 and the codes only where it is > 0.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <concepts>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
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
#include "../detail/env_map.hpp"
#include "../detail/simd.hpp"
#include "../param/slab_atlas.hpp"
#include "../sample/covered.hpp"
#include "../field/taps.hpp"
#include "../sample/reflection.hpp"
#include "../sample/surface.hpp"
#include "coverage_tiles.hpp"
#include "seam_mask.hpp"
#include "shading.hpp"
#include "surface_reflection.hpp"

namespace lightslab {

struct RenderedFrame {
  std::uint32_t width = 0, height = 0;
  std::vector<glm::vec3> pixels;  ///< linear radiance, row-major, row 0 at the top
  std::vector<float> coverage;    ///< interpolated coverage of the object per pixel (0 or 1 for silhouette::Hard)
  /// The frame's time in the two passes: the passes run interleaved, chunk by chunk of rows,
  /// so the frame's wall time is split in the proportion of the threads' time in each.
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
  /// Whether the first-surface reflection is computed from a surface field and the IOR
  /// (SurfaceReflection, render/surface_reflection.hpp) rather than read from a Reflection
  /// field: the only reflection of an illumination light field, which is looked up along rays.
  static constexpr bool surface_reflection = detail::reflection_field<ReflectionField>::from_surface;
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
    for (std::size_t c = 0; c < nch; ++c)
      if constexpr (culls_tiles<refr_field>) refr_tiles_[c] = CoverageTiles(*fields_[c]);
    if constexpr (culls_tiles<refl_field>)
      if (reflection_) refl_tiles_ = CoverageTiles(reflected_field());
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
    static_assert(!(M::needs_reflection && ray_codes) || surface_reflection,
                  "TwoPassRenderer: with an illumination light field the reflection must be a SurfaceReflection (a "
                  "Reflection field's codes are directions, and a light field is looked up along rays)");
    if constexpr (M::needs_reflection) {
      if constexpr (surface_reflection)
        static_assert(std::same_as<refl_value, CoveredValue<SurfaceValue>>,
                      "TwoPassRenderer: a SurfaceReflection's field must hold Covered<Surface<T>> samples");
      else
        static_assert(std::same_as<refl_value, CoveredValue<ReflectionValue>>,
                      "TwoPassRenderer: the reflection field must hold Covered<Reflection<T>> samples (or use a "
                      "SurfaceReflection)");
    }
    if constexpr (M::needs_reflection)
      if (!reflection_) throw Error("TwoPassRenderer: the " + std::string(M::name) + " model needs a reflection field");
    const std::size_t n = camera.pixel_count();
    frame_.width = camera.width();
    frame_.height = camera.height();
    resize(n);
    // The refraction field also gives the coverage: a model without refraction still looks up
    // the channel whose coverage counts.
    const std::size_t cc = nch == 3 ? 1 : 0;
    // Both passes in one parallel loop over chunks of whole rows, so that a chunk's rays, codes
    // and values are still in cache from one step to the next: its camera rays; pass 1, the
    // codes (quadrilinear lookups in the geometry fields); pass 2, the directions (or
    // coordinates) they point at, looked up in the environment, each only where it is needed
    // (the background where coverage < 1, the object's codes where > 0), and the composite.
    const std::uint32_t w = camera.width();
    const std::size_t rows_per_chunk = w >= pass2_chunk ? 1 : pass2_chunk / w;
    std::atomic<std::size_t> blended{0};
    std::atomic<std::int64_t> pass1_ns{0}, pass2_ns{0};
    const auto t0 = std::chrono::steady_clock::now();
    parallel_for(exec, camera.height(), rows_per_chunk, [&](std::size_t rb, std::size_t re) {
      Chunk& ch = chunk_buffers();
      std::size_t local_blended = 0;
      std::int64_t ns1 = 0, ns2 = 0;
      for (std::size_t r0 = rb; r0 < re; r0 += rows_per_chunk) {
        const std::size_t r1 = re - r0 < rows_per_chunk ? re : r0 + rows_per_chunk;
        const std::size_t p0 = r0 * w, p1 = r1 * w;
        const auto c0 = std::chrono::steady_clock::now();
        ch.resize(p0, p1 - p0, M::needs_reflection);
        camera.generate_rows(static_cast<std::uint32_t>(r0), static_cast<std::uint32_t>(r1), std::span(ch.rays),
                             std::span(ch.directions));
        for (std::size_t c = 0; c < nch; ++c)
          if (M::needs_refraction || c == cc) local_blended += pass1_refraction(ch, c);
        if constexpr (M::needs_reflection)
          culled_lookup(reflected_field(), refl_tiles_, std::span<const Ray>(ch.rays), std::span(ch.refl),
                        std::span(ch.refl_status));
        const auto c1 = std::chrono::steady_clock::now();
        for (std::size_t q0 = p0; q0 < p1; q0 += pass2_chunk)
          pass2_chunk_range(model, ch, q0, p1 - q0 < pass2_chunk ? p1 : q0 + pass2_chunk, cc);
        const auto c2 = std::chrono::steady_clock::now();
        ns1 += std::chrono::duration_cast<std::chrono::nanoseconds>(c1 - c0).count();
        ns2 += std::chrono::duration_cast<std::chrono::nanoseconds>(c2 - c1).count();
      }
      blended.fetch_add(local_blended, std::memory_order_relaxed);
      pass1_ns.fetch_add(ns1, std::memory_order_relaxed);
      pass2_ns.fetch_add(ns2, std::memory_order_relaxed);
    });
    const auto t1 = std::chrono::steady_clock::now();
    frame_.direction_blended = blended.load();
    // The frame's time, split between the passes in the proportion of the threads' time in each.
    const double frame_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    const double busy = static_cast<double>(pass1_ns.load() + pass2_ns.load());
    frame_.pass1_ms = busy > 0.0 ? frame_ms * static_cast<double>(pass1_ns.load()) / busy : 0.0;
    frame_.pass2_ms = frame_ms - frame_.pass1_ms;
    return frame_;
  }

  const RenderedFrame& frame() const noexcept { return frame_; }

 private:
  using refl_field = typename detail::reflection_field<ReflectionField>::type;
  using refl_value = typename refl_field::value_type;
  using env_value = typename Environment::value_type;
  struct Chunk;

  /// Pixels per pass-2 chunk (its queries and values stay in the cache between the steps).
  static constexpr std::size_t pass2_chunk = 512;

  /// Pass 2 of the pixels [c0, c1) (at most pass2_chunk), on the calling thread; cc is the
  /// refraction channel whose coverage counts.
  template <shading::Model M>
  void pass2_chunk_range(M model, const Chunk& ch, std::size_t c0, std::size_t c1, std::size_t cc) {
    const std::size_t b = ch.base;  // pixel i's codes are at i - b in the chunk's buffers
    float* cov = frame_.coverage.data();
    for (std::size_t i = c0; i < c1; ++i) {
      const bool ok = ch.refr_status[cc][i - b] == QueryStatus::ok;
      const float looked_up = ch.refr[cc][i - b].coverage;  // read either way: a select, not a branch
      float c = ok ? looked_up : 0.0f;
      if constexpr (std::same_as<Silhouette, silhouette::Hard>) c = c >= silhouette_.threshold && c > 0.0f ? 1.0f : 0.0f;
      cov[i] = c;
    }
    // the pixels that show background (coverage < 1) and the object (> 0)
    std::uint32_t bg_idx[pass2_chunk + detail::split_slack], obj_idx[pass2_chunk + detail::split_slack];
    std::size_t nbg = 0, nobj = 0;
    detail::split_by_unit(cov + c0, c1 - c0, static_cast<std::uint32_t>(c0), bg_idx, nbg, obj_idx, nobj);
    // Gathers query(i) for the listed pixels and looks them up: lookup(queries, values).
    auto listed = [&](const std::uint32_t* idx, std::size_t m, auto&& query, auto&& lookup, env_value* values) {
      if (m == 0) return;
      using Q = std::remove_cvref_t<decltype(query(std::size_t{0}))>;
      Q q[pass2_chunk];
      for (std::size_t k = 0; k < m; ++k) q[k] = query(idx[k]);
      lookup(std::span<const Q>(q, m), std::span<env_value>(values, m));
    };
    auto by_query = [](const Environment* env) {  // by the query: a direction (a map) or a ray (a light field)
      return [env]<class Q>(std::span<const Q> q, std::span<env_value> v) { env->lookup(q, v, {}, Linear{}, Serial{}); };
    };
    auto by_coords = [this]<class Q>(std::span<const Q> q, std::span<env_value> v) {
      env_->lookup_coords(q, v, Linear{}, Serial{});
    };
    // The background, straight into the frame (the object's pixels are composited over it below).
    glm::vec3* pixels = frame_.pixels.data();
    {
      env_value bg[pass2_chunk];
      if constexpr (ray_codes) {
        listed(bg_idx, nbg, [&](std::size_t i) { return ch.rays[i - b]; }, by_query(env_), bg);
        for (std::size_t k = 0; k < nbg; ++k) pixels[bg_idx[k]] = bg[k];
      } else {
        // The leading and trailing runs of background pixels (a whole chunk that misses the
        // object, else the parts left and right of it) straight from the directions into the
        // frame; the pixels between through the lists.
        const std::size_t lead = run_length(bg_idx, nbg, static_cast<std::uint32_t>(c0));
        const std::size_t trail = lead == nbg ? 0 : tail_length(bg_idx, nbg, static_cast<std::uint32_t>(c1));
        auto direct = [&](std::size_t first, std::size_t m) {
          if (m == 0) return;
          if constexpr (std::same_as<env_value, glm::vec3>) {
            env_->lookup(std::span<const glm::vec3>(ch.directions.data() + (first - b), m),
                         std::span<env_value>(pixels + first, m), {}, Linear{}, Serial{});
          } else {
            env_->lookup(std::span<const glm::vec3>(ch.directions.data() + (first - b), m), std::span<env_value>(bg, m),
                         {}, Linear{}, Serial{});
            for (std::size_t k = 0; k < m; ++k) pixels[first + k] = bg[k];
          }
        };
        direct(c0, lead);
        direct(c1 - trail, trail);
        const std::size_t mid = nbg - lead - trail;
        listed(bg_idx + lead, mid, [&](std::size_t i) { return ch.directions[i - b]; }, by_query(env_), bg);
        for (std::size_t k = 0; k < mid; ++k) pixels[bg_idx[lead + k]] = bg[k];
      }
    }
    if (nobj == 0) return;
    // The object's values, k-th for the k-th pixel of obj_idx.
    env_value refr_rgb[nch][M::needs_refraction ? pass2_chunk : 1];
    env_value refl_rgb[M::needs_reflection ? pass2_chunk : 1];
    if constexpr (M::needs_refraction)
      for (std::size_t c = 0; c < nch; ++c) {
        auto code = [&](std::size_t i) { return ch.refr[c][i - b].value; };
        if constexpr (ray_codes || coordinate_codes)
          listed(obj_idx, nobj, code, by_coords, refr_rgb[c]);
        else  // a zero direction (a path that never got out) looks up nothing: black
          listed(obj_idx, nobj, code, by_query(env_), refr_rgb[c]);
      }
    glm::vec3 refl_F[M::needs_reflection && surface_reflection ? pass2_chunk : 1];  // per channel
    if constexpr (M::needs_reflection) {
      if constexpr (surface_reflection) {
        // The reflected ray (or direction) and its Fresnel reflectance from the surface's normal
        // and distance (render/surface_reflection.hpp); none where no surface tap was covered.
        using Q = std::conditional_t<ray_codes, Ray, glm::vec3>;
        Q q[pass2_chunk];
        for (std::size_t k = 0; k < nobj; ++k) {
          const std::size_t j = obj_idx[k] - b;
          const SurfaceValue& sv = ch.refl[j].value;
          glm::vec3 r(0.0f);
          glm::vec3 p = ch.rays[j].origin;
          refl_F[k] = glm::vec3(0.0f);
          if (ch.refl_status[j] == QueryStatus::ok && ch.refl[j].coverage > 0.0f && sv.normal != glm::vec3(0.0f)) {
            const glm::vec3 d = glm::normalize(ch.rays[j].direction);
            r = reflect_direction(d, sv.normal);
            refl_F[k] = reflection_->fresnel(-glm::dot(d, sv.normal));
            if constexpr (ray_codes) p = detail::surface_point(reflected_field(), ch.rays[j], sv.distance);
          }
          if constexpr (ray_codes)
            q[k] = Ray{p, r};
          else
            q[k] = r;
        }
        by_query(refl_env_ ? refl_env_ : env_)(std::span<const Q>(q, nobj), std::span<env_value>(refl_rgb, nobj));
      } else {
        listed(
            obj_idx, nobj,
            [&](std::size_t i) {
              return ch.refl_status[i - b] == QueryStatus::ok ? ch.refl[i - b].value.direction : glm::vec3(0.0f);
            },
            by_query(refl_env_ ? refl_env_ : env_), refl_rgb);
      }
    }
    for (std::size_t k = 0; k < nobj; ++k) {
      const std::size_t i = obj_idx[k];
      const float c = cov[i];
      glm::vec3 refl(0.0f), refr(0.0f);
      glm::vec3 F(0.0f);
      if constexpr (M::needs_refraction) {
        if constexpr (nch == 3)
          refr = glm::vec3(refr_rgb[0][k].r, refr_rgb[1][k].g, refr_rgb[2][k].b);
        else
          refr = refr_rgb[0][k];
        if constexpr (coordinate_codes || ray_codes)  // a pixel no channel's taps covered looks up nothing
          for (std::size_t k2 = 0; k2 < nch; ++k2)
            if (!(ch.refr[k2][i - b].coverage > 0.0f)) refr[static_cast<int>(nch == 3 ? k2 : 0)] = 0.0f;
      }
      if constexpr (M::needs_reflection) {
        refl = refl_rgb[k];
        if constexpr (surface_reflection)
          F = refl_F[k];
        else
          F = glm::vec3(ch.refl[i - b].value.fresnel);
      }
      const glm::vec3 L = shading::combine(model, F, refl, refr);
      pixels[i] = c < 1.0f ? c * L + (1.0f - c) * pixels[i] : L;
    }
  }

  /// The field the reflection is looked up in (a SurfaceReflection's surface field).
  const refl_field& reflected_field() const noexcept {
    return detail::reflection_field<ReflectionField>::of(*reflection_);
  }

  /// The length of the run idx[0, r) = first, first + 1, ... (idx: increasing, n entries).
  static std::size_t run_length(const std::uint32_t* idx, std::size_t n, std::uint32_t first) noexcept {
    // idx[k] >= first + k, with equality exactly on the run: bisect for its end
    std::size_t lo = 0, hi = n;
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (idx[mid] == first + mid) lo = mid + 1;
      else hi = mid;
    }
    return lo;
  }
  /// The length of the run ending the list at end - 1, end - 2, ... (idx: increasing, below end).
  static std::size_t tail_length(const std::uint32_t* idx, std::size_t n, std::uint32_t end) noexcept {
    // idx[n - 1 - k] <= end - 1 - k, with equality exactly on the run
    std::size_t lo = 0, hi = n;
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (idx[n - 1 - mid] == end - 1 - mid) lo = mid + 1;
      else hi = mid;
    }
    return lo;
  }

  /// Pass 1 of one refraction field (channel c) for the chunk's rays into its codes and
  /// statuses, on the calling thread. Returns how many pixels were blended in direction space.
  std::size_t pass1_refraction(Chunk& ch, std::size_t c) {
    const refr_field& field = *fields_[c];
    const std::span<const Ray> rays(ch.rays);
    const std::span<refr_value> out(ch.refr[c]);
    const std::span<QueryStatus> status(ch.refr_status[c]);
    const std::size_t n = rays.size();
    if constexpr (!(coordinate_codes || atlas_codes) || std::same_as<Blend, blend::Codes>) {
      culled_lookup(field, refr_tiles_[c], rays, out, status);
      return 0;
    } else if constexpr (std::same_as<Blend, blend::Detect>) {
      // The batch lookup, then direction blending where the pixel's cell is flagged. A culled
      // lookup of a one-slab field also hands back each ray's grid position, where the mask is read.
      bool have_grid = false;
      float* grid[4] = {};
      if constexpr (culls_tiles<refr_field>) {
        if (refr_tiles_[c].enabled()) {
          for (std::size_t d = 0; d < 4; ++d) {
            ch.grid[d].resize(n);
            grid[d] = ch.grid[d].data();
          }
          culled_lookup_tiled(field, refr_tiles_[c], rays, out, status, grid);
          have_grid = true;
        }
      }
      if (!have_grid) culled_lookup(field, refr_tiles_[c], rays, out, status);
      std::size_t blended = 0;
      const auto& env_param = blend_space();
      const auto& masks = masks_[c];
      if constexpr (blends_in_lanes<std::decay_t<decltype(env_param)>>) {
        if (have_grid) {
          // The flagged pixels, a block of lanes at a time from the grid positions the lookup
          // encoded (the mask read in lanes), then blended a block at a time.
          constexpr std::size_t W = detail::block_lanes;
          for (std::size_t i = 0; i < n; i += W) {
            const std::size_t m = std::min(W, n - i);
            unsigned lanes = 0;
            for (std::size_t k = 0; k < m; ++k)
              lanes |= static_cast<unsigned>(has_coordinates(status[i + k]) && out[i + k].coverage > 0.0f) << k;
            if (!lanes) continue;
            float g[4][W];
            for (std::size_t d = 0; d < 4; ++d)
              for (std::size_t k = 0; k < W; ++k) g[d][k] = grid[d][i + std::min(k, m - 1)];
            for (unsigned f = masks[0].flagged_lanes(g, lanes); f; f &= f - 1)
              ch.flagged.push_back(static_cast<std::uint32_t>(i + static_cast<std::size_t>(std::countr_zero(f))));
          }
          for (std::size_t j = 0; j < ch.flagged.size(); j += W) {
            const std::size_t m = std::min(W, ch.flagged.size() - j);
            blended += blend_lanes(field, env_param, ch.flagged.data() + j, m, grid, out.data());
          }
          ch.flagged.clear();
          return blended;
        }
      }
      for (std::size_t i = 0; i < n; ++i) {
        if (!has_coordinates(status[i]) || !(out[i].coverage > 0.0f)) continue;
        const Ray& ray = rays[i];
        auto flagged = [&] {
          if (have_grid) return masks[0].flagged_at(glm::vec4(grid[0][i], grid[1][i], grid[2][i], grid[3][i]));
          std::size_t k = 0;
          const TwoPlane* param;
          if constexpr (requires { field.slabs(); }) {
            k = field.select(ray);
            param = &field[k].param();
          } else {
            param = &field.param();
          }
          return masks[k].flagged_at(param->to_grid(param->encode(ray).coord));
        };
        if (!flagged()) continue;
        Blended r;
        if constexpr (!std::same_as<std::decay_t<decltype(env_param)>, SlabAtlas>) {
          r = have_grid ? blend_pixel(field, env_param, ray, glm::vec4(grid[0][i], grid[1][i], grid[2][i], grid[3][i]))
                        : blend_pixel(field, env_param, ray);
        } else {
          r = blend_pixel(field, env_param, ray);
        }
        out[i] = r.value;
        blended += r.by_direction;
      }
      return blended;
    } else {
      std::size_t blended = 0;
      const auto& env_param = blend_space();
      for (std::size_t i = 0; i < n; ++i) {
        const auto r = blend_pixel(field, env_param, rays[i]);
        out[i] = r.value;
        status[i] = r.status;
        blended += r.by_direction;
      }
      return blended;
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
  /// the pixels its SeamMask flags). The ray's grid position in a one-slab field, where the
  /// caller has it (what to_grid(encode(ray).coord) gives), saves encoding the ray again. One tap
  /// at a time: the reference that blend_lanes (the Detect policy's fast path) matches bit for bit.
  template <class EnvParam>
  Blended blend_pixel(const refr_field& field, const EnvParam& env_param, const Ray& ray,
                      std::optional<glm::vec4> grid = std::nullopt) const {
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
    const auto tap = [&](const code& s, float w) {
      const auto a = tr::load(s);  // premultiplied: (u c, v c, c)
      const float cw = a[2] * w;
      cov += cw;
      if (!(a[2] > 0.0f)) return;
      if (k < taps.size()) taps[k++] = {glm::vec2(a[0] / a[2], a[1] / a[2]), cw};
    };
    if constexpr (requires { field.param().to_grid(glm::vec4{}); field.storage(); }) {
      if (grid) {
        visit_taps_at(field, *grid, tap);
        r.status = QueryStatus::ok;
      } else {
        r.status = visit_taps(field, ray, tap);
      }
    } else {
      r.status = visit_taps(field, ray, tap);
    }
    if (!has_coordinates(r.status) || !(cov > 0.0f)) {
      r.value = {glm::vec2(0.0f), has_coordinates(r.status) ? cov : 0.0f};
      return r;
    }
    glm::vec3 d(0.0f);
    for (std::size_t j = 0; j < k; ++j) d = madd3(taps[j].w, env_param.decode(taps[j].uv), d);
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

  /// w * a + d per component, through madd (blend_pixel and blend_lanes round alike).
  static glm::vec3 madd3(float w, const glm::vec3& a, const glm::vec3& d) noexcept {
    return {detail::madd(w, a.x, d.x), detail::madd(w, a.y, d.y), detail::madd(w, a.z, d.z)};
  }

  /// Whether flagged pixels blend in blend_lanes (a one-slab dense field, a map's directions).
  template <class EnvParam>
  static constexpr bool blends_in_lanes =
      !std::same_as<EnvParam, SlabAtlas> && culls_tiles<refr_field> &&
      requires(const refr_field& f) { f.storage().data(); f.storage().strides(); };

  /// blend_pixel's running sums over covered taps, for lanes (F f32xN, M i32xN) or for one
  /// pixel (F float, M bool): the weighted direction and the heaviest covered tap, the first
  /// of the largest weights. blend_lanes' two loops (gathered in vectors, lane by lane) share it.
  template <class F, class M>
  struct TapSums {
    F dx{}, dy{}, dz{}, bw{}, bu{}, bv{};
    M any{};
    /// One tap of weight cw at coordinates (u, v), direction (x, y, z); counted where covered.
    void add(M covered, F cw, F u, F v, F x, F y, F z) noexcept {
      const M better = covered && (!any || cw > bw);
      bw = better ? cw : bw, bu = better ? u : bu, bv = better ? v : bv;
      any = any || covered;
      dx = covered ? detail::madd(cw, x, dx) : dx;
      dy = covered ? detail::madd(cw, y, dy) : dy;
      dz = covered ? detail::madd(cw, z, dz) : dz;
    }
  };

#if defined(LIGHTSLAB_VECTOR_EXT) && defined(__AVX512F__)
  /// Codes whose 16 lanes of taps blend_corners_gathered reads with AVX-512 gathers: coordinate
  /// pairs with coverage in Half, float, Unorm8 (the paper's 8-bit codes) or Unorm16, in a
  /// storage that keeps a readable sample after its last (a dword gather reads past a sample of
  /// 3 or 6 bytes: an Unorm8 sample is one dword's low three bytes; a Half or Unorm16 sample's
  /// coverage is read as the dword at byte 4, two bytes past the sample).
  template <class C, class St>
  static constexpr bool gathers_coord_taps =
      detail::PadsOneSample<St> &&
      (std::same_as<C, Covered<TexCoord2<Half>>> || std::same_as<C, Covered<TexCoord2<float>>> ||
       std::same_as<C, Covered<TexCoord2<Unorm8>>> || std::same_as<C, Covered<TexCoord2<Unorm16>>>) &&
      detail::block_lanes == 16;

  /// blend_lanes' loop over the 16 corners of every lane, in vectors: each corner's samples
  /// gathered (one, two or three dword gathers by the sample's size, converted in registers), premultiplied as sample_traits<Covered>::load does,
  /// weighted, divided by their coverage, decoded (decode_block) and summed with the same
  /// element-wise operations as the loop lane by lane, so the same bits. False (nothing written)
  /// where the byte offsets do not fit the gathers' int32 indices.
  template <class C, class St, class EnvParam>
  static bool blend_corners_gathered(const St& st, const EnvParam& env_param, const std::size_t (&base)[16],
                                     const std::size_t (&step)[4], const float (&f)[4][16], float* cov_out,
                                     float* dx_out, float* dy_out, float* dz_out, float* bu_out, float* bv_out) noexcept {
    using detail::f32xN, detail::i32xN;
    constexpr std::size_t W = 16;
    if ((st.size() + 1) * sizeof(C) > std::size_t{0x7fffffff}) return false;
    std::size_t max_off = 0;
    for (std::size_t d = 0; d < 4; ++d) max_off += step[d];
    alignas(64) std::int32_t boff[W];
    for (std::size_t k = 0; k < W; ++k) {
      if (base[k] + max_off >= st.size()) return false;
      boff[k] = static_cast<std::int32_t>(base[k] * sizeof(C));
    }
    const i32xN lane_off = detail::load(boff);
    f32xN fd[4], gd[4];
    for (std::size_t d = 0; d < 4; ++d) {
      fd[d] = detail::load(f[d]);
      gd[d] = 1.0f - fd[d];
    }
    const char* const bytes = reinterpret_cast<const char*>(st.data());
    const f32xN one = detail::splat(1.0f);
    f32xN cov{};
    TapSums<f32xN, i32xN> sums;
    for (std::uint32_t corner = 0; corner < 16; ++corner) {
      std::size_t off = 0;
      for (std::size_t d = 0; d < 4; ++d) off += (corner >> d & 1u) ? step[d] : 0;
      f32xN wk = one;  // visit_taps_at's product, in its order
      for (std::size_t d = 0; d < 4; ++d) wk *= (corner >> d & 1u) ? fd[d] : gd[d];
      const __m512i at = reinterpret_cast<__m512i>(lane_off + static_cast<std::int32_t>(off * sizeof(C)));
      f32xN us, vs, c;
      // (the zero-masked and merge-masked forms throughout: GCC 12's unmasked forms read an
      // undefined source and warn, -Wmaybe-uninitialized, wherever they inline)
      constexpr __mmask16 all = 0xFFFF;
      using T = typename C::scalar_type;
      const auto dword_at = [&](std::int32_t byte) {  // each lane's dword at its sample's byte `byte`
        return reinterpret_cast<detail::u32xN>(
            _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), all, _mm512_add_epi32(at, _mm512_set1_epi32(byte)), bytes, 1));
      };
      // a code in the low bits of each lane to float, as the scalar's conversion: a half's bits
      // through F16C; a Unorm's code / max_code (the codes convert exactly and the division
      // rounds as the scalar one does)
      const auto to_float = [&](detail::u32xN code) {
        if constexpr (std::same_as<T, Half>) {
          return reinterpret_cast<f32xN>(_mm512_maskz_cvtph_ps(all, _mm512_maskz_cvtepi32_epi16(all, reinterpret_cast<__m512i>(code))));
        } else if constexpr (requires { T::max_code; }) {
          return reinterpret_cast<f32xN>(_mm512_maskz_cvtepi32_ps(all, reinterpret_cast<__m512i>(code))) /
                 detail::splat(static_cast<float>(T::max_code));
        } else {
          return reinterpret_cast<f32xN>(code);  // a float's bits
        }
      };
      if constexpr (sizeof(T) == 2) {  // Half, Unorm16: (u, v) in the first dword, coverage at byte 4
        const detail::u32xN uv = dword_at(0), cw = dword_at(4);
        us = to_float(uv & 0xFFFFu), vs = to_float(uv >> 16u), c = to_float(cw & 0xFFFFu);
      } else if constexpr (sizeof(T) == 1) {  // Unorm8: the dword's low three bytes
        const detail::u32xN w = dword_at(0);
        us = to_float(w & 0xFFu), vs = to_float(w >> 8u & 0xFFu), c = to_float(w >> 16u & 0xFFu);
      } else {  // float: three dwords
        us = to_float(dword_at(0)), vs = to_float(dword_at(4)), c = to_float(dword_at(8));
      }
      const f32xN a0 = us * c, a1 = vs * c;  // sample_traits<Covered>::load: premultiplied
      const f32xN cw = c * wk;
      cov += cw;
      const i32xN covered = c > 0.0f;
      const f32xN cc = covered ? c : one;
      alignas(64) float u[W], v[W], x[W], y[W], z[W];
      const f32xN uu = a0 / cc, vv = a1 / cc;
      detail::store(u, uu), detail::store(v, vv);
      detail::decode_any_block(env_param, u, v, x, y, z);
      sums.add(covered, cw, uu, vv, detail::load(x), detail::load(y), detail::load(z));
    }
    detail::store(cov_out, cov), detail::store(dx_out, sums.dx), detail::store(dy_out, sums.dy);
    detail::store(dz_out, sums.dz), detail::store(bu_out, sums.bu), detail::store(bv_out, sums.bv);
    return true;
  }
#endif

  /// blend_pixel of the m (<= block_lanes) pixels pix[k] at once, a lane each, from the grid
  /// positions grid[d][pix[k]] the lookup encoded; the results go to out[pix[k]]. The same
  /// operations as blend_pixel lane by lane (the taps in the same order, the covered ones summed
  /// through madd, the encode per pixel), so the same bits; returns the pixels blended.
  template <class EnvParam>
  std::size_t blend_lanes(const refr_field& field, const EnvParam& env_param, const std::uint32_t* pix, std::size_t m,
                          float* const* grid, refr_value* out) const {
    using code = typename refr_field::sample_type;
    using tr = sample_traits<code>;
    using St = std::decay_t<decltype(field.storage())>;
    constexpr std::size_t W = detail::block_lanes;
    float g[4][W];
    for (std::size_t d = 0; d < 4; ++d)
      for (std::size_t k = 0; k < W; ++k) g[d][k] = grid[d][pix[k < m ? k : m - 1]];
    const LinearSampler<St> sampler(field.storage());
    typename LinearSampler<St>::TapBlock t;
    sampler.taps(g, t);  // i0 and f of every lane: axis_tap's, bit for bit
    const auto& st = field.storage();
    const Extents<4> ext = field.extents();
    std::size_t base[W];
    for (std::size_t k = 0; k < W; ++k) {
      base[k] = 0;
      for (std::size_t d = 0; d < 4; ++d) base[k] += static_cast<std::size_t>(t.i0[d][k]) * st.strides()[d];
    }
    std::size_t step[4];
    for (std::size_t d = 0; d < 4; ++d) step[d] = detail::make_axis(ext[d]).has_next ? st.strides()[d] : 0;
    alignas(64) float cov[W] = {}, dx[W] = {}, dy[W] = {}, dz[W] = {}, best_u[W] = {}, best_v[W] = {};
    bool gathered = false;
#if defined(LIGHTSLAB_VECTOR_EXT) && defined(__AVX512F__)
    if constexpr (gathers_coord_taps<code, St>)
      gathered = blend_corners_gathered<code>(st, env_param, base, step, t.f, cov, dx, dy, dz, best_u, best_v);
#endif
    TapSums<float, bool> sums[W];
    for (std::uint32_t corner = 0; corner < (gathered ? 0u : 16u); ++corner) {
      std::size_t off = 0;
      for (std::size_t d = 0; d < 4; ++d) off += (corner >> d & 1u) ? step[d] : 0;
      // lane by lane in scalar code (a vector load of fresh scalar stores would stall)
      alignas(64) float cw[W], u[W], v[W], x[W], y[W], z[W];
      bool covered[W];
      for (std::size_t k = 0; k < W; ++k) {
        float wk = 1.0f;  // visit_taps_at's product, in its order
        for (std::size_t d = 0; d < 4; ++d) wk *= (corner >> d & 1u) ? t.f[d][k] : 1.0f - t.f[d][k];
        const auto a = tr::load(st.data()[base[k] + off]);
        cw[k] = a[2] * wk;
        cov[k] += cw[k];
        covered[k] = a[2] > 0.0f;
        const float c = covered[k] ? a[2] : 1.0f;
        u[k] = a[0] / c;
        v[k] = a[1] / c;
      }
      detail::decode_any_block(env_param, u, v, x, y, z);
      for (std::size_t k = 0; k < W; ++k) sums[k].add(covered[k], cw[k], u[k], v[k], x[k], y[k], z[k]);
    }
    if (!gathered)
      for (std::size_t k = 0; k < W; ++k)
        dx[k] = sums[k].dx, dy[k] = sums[k].dy, dz[k] = sums[k].dz, best_u[k] = sums[k].bu, best_v[k] = sums[k].bv;
    // the blended directions encoded back, a block at once (encode's bits, detail::encode_block)
    alignas(64) float eu[W], ev[W];
    QueryStatus est[W];
    detail::encode_block(env_param, dx, dy, dz, eu, ev, est);
    std::size_t blended = 0;
    for (std::size_t k = 0; k < m; ++k) {
      refr_value& o = out[pix[k]];
      if (!(cov[k] > 0.0f)) {
        o = {glm::vec2(0.0f), cov[k]};
        continue;
      }
      o = est[k] != QueryStatus::ok ? refr_value{glm::vec2(best_u[k], best_v[k]), cov[k]}
                                    : refr_value{glm::vec2(eu[k], ev[k]), cov[k]};
      ++blended;
    }
    return blended;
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
    // the covered taps' codes (16 at most), decoded to rays block_lanes at a time, then blended
    // in the taps' order
    std::array<glm::vec4, 16> cs;
    std::array<float, 16> ws;
    std::size_t n = 0;
    r.status = visit_taps(field, ray, [&](const code& s, float w) {
      const auto a = tr::load(s);  // premultiplied: (u c, v c, s c, t c, c)
      const float cw = a[4] * w;
      cov += cw;
      if (!(a[4] > 0.0f) || n == cs.size()) return;
      cs[n] = glm::vec4(a[0] / a[4], a[1] / a[4], a[2] / a[4], a[3] / a[4]);
      ws[n++] = cw;
    });
    std::array<Ray, 16> qs;
    for (std::size_t j = 0; j < n; j += detail::block_lanes)
      atlas.decode_block(cs.data() + j, std::min(detail::block_lanes, n - j), qs.data() + j);
    for (std::size_t j = 0; j < n; ++j) {
      const Ray& q = qs[j];
      const float cw = ws[j];
      P += cw * (q.origin + glm::dot(centre - q.origin, q.direction) * q.direction);
      D += cw * q.direction;
      if (cw > best_w) {
        best_w = cw;
        heaviest = cs[j];
      }
    }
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

  /// One thread's buffers for a chunk of pixels (their rays, codes and statuses), reused from
  /// chunk to chunk and frame to frame: they stay in the thread's cache.
  struct Chunk {
    std::size_t base = 0;  ///< the chunk's first pixel
    std::vector<std::uint32_t> flagged;  ///< pass 1's pixels to blend in direction space (blend_lanes)
    std::vector<Ray> rays;
    std::vector<glm::vec3> directions;  ///< the rays' directions, contiguous (pass 2's background)
    std::array<std::vector<refr_value>, nch> refr;
    std::array<std::vector<QueryStatus>, nch> refr_status;
    std::vector<refl_value> refl;
    std::vector<QueryStatus> refl_status;
    std::array<std::vector<float>, 4> grid;  ///< blend::Detect: the rays' grid positions (pass1_refraction)
    void resize(std::size_t first, std::size_t n, bool reflection) {
      base = first;
      rays.resize(n);
      directions.resize(n);
      for (std::size_t c = 0; c < nch; ++c) {
        refr[c].resize(n);
        refr_status[c].resize(n);
      }
      if (reflection) {
        refl.resize(n);
        refl_status.resize(n);
      }
    }
  };
  /// The calling thread's chunk buffers (one set per thread and renderer type).
  static Chunk& chunk_buffers() {
    static thread_local Chunk chunk;
    return chunk;
  }

  /// The frame's per-pixel arrays for n pixels.
  void resize(std::size_t n) {
    frame_.pixels.resize(n);
    frame_.coverage.resize(n);
  }

  std::array<const refr_field*, nch> fields_{};
  std::array<std::vector<SeamMask>, nch> masks_;  // blend::Detect: per field (per slab of a SlabSet)
  std::array<CoverageTiles, nch> refr_tiles_;  // pass 1's empty tiles, per refraction field (where culls_tiles: culled_lookup, render/coverage_tiles.hpp)
  CoverageTiles refl_tiles_;  // the reflection field's empty tiles
  const ReflectionField* reflection_;
  const Environment* env_;
  const Environment* refl_env_ = nullptr;
  Blend blend_;
  Silhouette silhouette_;
  RenderedFrame frame_;
};

}  // namespace lightslab
