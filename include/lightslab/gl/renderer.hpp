// SPDX-License-Identifier: MIT
/// @file
/// lightslab::gl::TwoPassRenderer: the two-pass renderer of render/two_pass.hpp on the GPU, with
/// the same fields, models, policies and output (a RenderedFrame), tested image against image
/// against the CPU renderer (tests/gl).
///
///  - Pass 1 (one fragment-shader pass over the frame): each pixel's camera ray is encoded in
///    the geometry field's slab (the slab it selects in a SlabSet: the one whose travel axis is
///    closest to the ray, as SlabSet::select) and reconstructed with exact quadrilinear
///    interpolation, 16 texelFetch taps with the CPU's clamp-to-edge taps and premultiplied
///    coverage; the first-surface reflection field likewise. Output: two RGBA32F images, the
///    code with its coverage and the reflection direction with its Fresnel weight.
///  - Pass 2 (the modern form of the paper's pixel textures): a second pass reads the coded-ray
///    images as texture coordinates into the environment map (a dependent texture read):
///    coordinate codes directly, direction codes through the environment parameterization's
///    encode ported to GLSL (gl/glsl.hpp), each with the CPU's seam-aware bilinear filter on the
///    map's padded tiles (gl/texture.hpp). Then the shading model (refract, mirror, Fresnel:
///    F * reflection + (1 - F) * refraction), glossy reflection from a second (prefiltered) map,
///    and the silhouette policy, as on the CPU.
///  - A SurfaceReflection (render/surface_reflection.hpp) as the reflection: pass 2 reads its
///    surface field per pixel (the relighting's lookup), reflects the camera ray at that first
///    surface, and looks the reflected ray up in the illumination light field (Ray4 codes) or its
///    direction in the map, with the exact Fresnel reflectance from the IOR, as on the CPU.
///  - Relighting (set_highlights, render/relight.hpp): a third full-screen pass looks each
///    pixel's ray up in a surface field, and adds the highlights of point and directional lights
///    at its first surface, weighted by that field's coverage, by additive blending.
///  - Coordinate codes are blended as `CodeBlend` says: `blend::Codes` (interpolate the
///    coordinates), `blend::Directions` (decode each covered tap to its direction in the
///    environment's parameterization, blend, encode) or `blend::Detect` (the default: blend
///    directions where the covered taps' coordinates spread over more than max_spread in u or
///    v, the criterion of render/seam_mask.hpp, evaluated per pixel on its 16 taps).
///
/// Fields: a LightField over a TwoPlane or a SlabSet of up to `max_slabs` slabs, of any backend
/// (a `Gl` field keeps its upload, other fields are uploaded when the renderer is made; a `Vq`
/// field is uploaded compressed and decoded per tap, or by the paper's parity passes with
/// pass1::TriangleFan); the environment any SeamAware map, or for Covered<Ray4> codes an
/// illumination light field (mirror and Fresnel with a SurfaceReflection): one TwoPlane slab (pass 2 a quadrilinear
/// 4D lookup in it), or an `Illumination` of up to `max_slabs` slabs and a fallback map, its
/// codes in the SlabAtlas (pass 2 finds each code's band: a quadrilinear lookup in that slab, or
/// the map along the fallback band's direction; the background is encoded in the atlas, with the
/// free volume's test; the CodeBlend policy blends the taps of pixels at the bands' seams as rays,
/// as the CPU's blend_pixel, in pass 1). Dispersion: a PerChannel of three refraction fields (render/two_pass.hpp)
/// runs pass 1 once per field into its own code image (the reflection with the green one,
/// whose coverage counts), and pass 2 takes each channel of a pixel from its own field's code,
/// as on the CPU. RenderedFrame's direction_blended is not counted (0).
///
/// The context must be current on the calling thread for every call (ContextError otherwise,
/// and when the context was lost).
#pragma once

#include <array>
#include <chrono>
#include <concepts>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "../core/camera.hpp"
#include "../field/illumination.hpp"
#include "../field/slab_set.hpp"
#include "../render/relight.hpp"
#include "../render/shading.hpp"
#include "../render/two_pass.hpp"
#include "context.hpp"
#include "glsl.hpp"
#include "program.hpp"
#include "texture.hpp"

namespace lightslab::gl {

/// Slabs a SlabSet may have on the GPU.
inline constexpr std::size_t max_slabs = 8;
/// The most lights TwoPassRenderer::set_highlights takes.
inline constexpr std::size_t max_highlight_lights = 16;

/// How pass 1 reconstructs the geometry field (the issue's two ways).
namespace pass1 {
/// One fragment-shader pass with exact quadrilinear interpolation (16 taps): the CPU's values.
struct Quadrilinear {
  static constexpr std::string_view name = "quadrilinear";
};
/// The paper's and the Lumigraph's hardware algorithm: for each (s,t) eye point, the fan of the
/// six triangles around it on the (s,t) plane (the cells split by their (i,j)-(i+1,j+1)
/// diagonal), drawn in 3D with alpha 1 at the eye point and 0 at its neighbours, textured with
/// that eye point's (u,v) image (bilinear; the (u,v) of each vertex is where the eye's ray
/// through it meets the (u,v) plane, exact under perspective-correct interpolation), summed by
/// additive blending. The alphas are the hat functions of the triangulation: a partition of
/// unity that is linear, not bilinear, over each (s,t) cell, hence an approximation of
/// quadrilinear interpolation (tests/gl and bench/gl_bench measure how far). Coordinate codes
/// are interpolated as codes (blend::Codes): a fan never sees all 16 taps of a pixel.
struct TriangleFan {
  static constexpr std::string_view name = "triangle_fan";
};
}  // namespace pass1

template <class P>
concept Pass1Method = std::same_as<P, pass1::Quadrilinear> || std::same_as<P, pass1::TriangleFan>;

namespace detail {

template <class F>
struct slab_view {  // a single two-plane LightField
  static constexpr bool is_set = false;
  using field_type = F;
  static std::size_t count(const F&) { return 1; }
  static const F& slab(const F& f, std::size_t) { return f; }
};
template <SampleType S, class B>
struct slab_view<SlabSet<S, B>> {
  static constexpr bool is_set = true;
  using field_type = typename SlabSet<S, B>::field_type;
  static std::size_t count(const SlabSet<S, B>& f) { return f.size(); }
  static const field_type& slab(const SlabSet<S, B>& f, std::size_t i) { return f[i]; }
};
/// The parameterization an environment's lookups are coded in (an Illumination's: its atlas).
template <class E>
struct env_param_of {
  using type = typename E::parameterization_type;
};
template <SampleType S, class EnvMap, class B>
struct env_param_of<Illumination<S, EnvMap, B>> {
  using type = SlabAtlas;
};
template <SampleType S, class EnvMap, class B>
struct slab_view<Illumination<S, EnvMap, B>> {  // an illumination's slabs, in its atlas's order
  static constexpr bool is_set = true;
  using field_type = typename Illumination<S, EnvMap, B>::slab_field;
  static std::size_t count(const Illumination<S, EnvMap, B>& f) { return f.slabs().size(); }
  static const field_type& slab(const Illumination<S, EnvMap, B>& f, std::size_t i) { return f[i]; }
};

/// The slabs of a geometry field in one 2D array texture: slab k's (u,v) images are layers
/// layer0[k] ... in a texture as large as the largest slab's images.
struct SlabTexture {
  std::shared_ptr<const FieldTexture> tex;  // samples: a Gl field's own device copy, or the renderer's
                                            // upload; a VQ field's parity tables
  std::vector<TwoPlane> params;
  std::vector<std::uint32_t> layer0;
  // VQ fields: the index arrays (unsigned integer texture), and per slab its block shape, block
  // counts and first layers
  std::shared_ptr<const Texture> index;
  std::size_t index_bytes = 0;
  struct VqSlab {
    glm::ivec4 block{1}, blocks{1};
    int index0 = 0, table0 = 0;
  };
  std::vector<VqSlab> vq;
};

/// A Vq storage (backend/vq.hpp): index array plus parity tables.
template <class St>
concept VqStorage = requires(const St& st) {
  st.block_extents();
  st.table(std::size_t{0});
  st.indices();
  st.codebook_size();
};

/// Parity tables are laid out as rows of this many entries (a codebook of 2^16 entries: 16 rows).
inline constexpr std::uint32_t vq_table_width = 4096;

template <class Index>
constexpr GLenum index_format() {
  if constexpr (sizeof(Index) == 1) return GL_R8UI;
  else if constexpr (sizeof(Index) == 2) return GL_R16UI;
  else return GL_R32UI;
}
template <class Index>
constexpr GLenum index_type() {
  if constexpr (sizeof(Index) == 1) return GL_UNSIGNED_BYTE;
  else if constexpr (sizeof(Index) == 2) return GL_UNSIGNED_SHORT;
  else return GL_UNSIGNED_INT;
}

/// Uploads the slabs of a VQ field: the index arrays into one unsigned 2D array texture, every
/// slab's parity tables into one 2D array of the sample's format (no decompressed copy).
template <class Field>
SlabTexture upload_vq_slabs(const Context& ctx, const Field& field, const std::string& name) {
  using view = slab_view<Field>;
  using F = typename view::field_type;
  using S = typename F::sample_type;
  using St = typename F::storage_type;
  using Index = typename St::index_type;
  constexpr std::size_t P = St::block_volume;
  const std::size_t n = view::count(field);
  SlabTexture out;
  std::uint32_t bw = 0, bh = 0, k_max = 1;
  std::uint64_t index_layers = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const auto& f = view::slab(field, k);
    const auto& st = f.storage();
    const auto b = st.block_extents();
    bw = std::max(bw, b[0]);
    bh = std::max(bh, b[1]);
    SlabTexture::VqSlab v;
    v.block = glm::ivec4(St::block[0], St::block[1], St::block[2], St::block[3]);
    v.blocks = glm::ivec4(b[0], b[1], b[2], b[3]);
    v.index0 = static_cast<int>(index_layers);
    v.table0 = static_cast<int>(k * P);
    out.vq.push_back(v);
    out.params.push_back(f.param());
    out.layer0.push_back(0);
    index_layers += std::uint64_t{b[2]} * b[3];
    k_max = std::max<std::uint32_t>(k_max, static_cast<std::uint32_t>(st.codebook_size()));
  }
  const std::uint32_t tw = std::min(k_max, vq_table_width), th = (k_max + tw - 1) / tw;
  // the index arrays
  FieldTexture idx = allocate_array(ctx, (name + " (VQ indices)").c_str(), bw, bh, index_layers,
                                    TexelFormat{index_format<Index>(), GL_RED_INTEGER, index_type<Index>(), sizeof(Index),
                                                sizeof(Index) == 1 ? "R8UI" : sizeof(Index) == 2 ? "R16UI" : "R32UI"});
  for (std::size_t k = 0; k < n; ++k) {
    const auto& st = view::slab(field, k).storage();
    const auto b = st.block_extents();
    const auto ind = st.indices();
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTextureSubImage3D(idx.texture.get(), 0, 0, 0, out.vq[k].index0, static_cast<GLsizei>(b[0]),
                        static_cast<GLsizei>(b[1]), static_cast<GLsizei>(b[2] * b[3]), GL_RED_INTEGER,
                        index_type<Index>(), ind.data());
  }
  ctx.check_errors("uploading the VQ indices of " + name);
  out.index_bytes = idx.bytes;
  out.index = std::make_shared<Texture>(std::move(idx.texture));
  // the parity tables
  auto tables = std::make_shared<FieldTexture>(
      allocate_samples<S>(ctx, (name + " (VQ codebook)").c_str(), tw, th, std::uint64_t{P} * n));
  std::vector<S> row(std::size_t{tw} * th);
  for (std::size_t k = 0; k < n; ++k) {
    const auto& st = view::slab(field, k).storage();
    for (std::size_t p = 0; p < P; ++p) {
      const auto t = st.table(p);
      std::fill(row.begin(), row.end(), S{});
      std::copy(t.begin(), t.end(), row.begin());
      upload_samples(ctx, *tables, static_cast<std::uint32_t>(k * P + p), tw, th, row.data(), name.c_str());
    }
  }
  out.tex = std::move(tables);
  return out;
}

template <class Field>
SlabTexture upload_slabs(const Context& ctx, const Field& field, const char* what) {
  using view = slab_view<Field>;
  using F = typename view::field_type;
  using S = typename F::sample_type;
  static_assert(std::same_as<typename F::parameterization_type, TwoPlane>, "gl: geometry fields are two-plane fields");
  const std::size_t n = view::count(field);
  if (n == 0 || n > max_slabs)
    throw Error(std::string("lightslab::gl: ") + what + " has " + std::to_string(n) + " slabs; the GL renderer takes 1 to " +
                std::to_string(max_slabs));
  std::uint32_t w = 0, h = 0;
  std::uint64_t layers = 0;
  SlabTexture out;
  for (std::size_t k = 0; k < n; ++k) {
    const auto e = view::slab(field, k).extents();
    w = std::max(w, e[0]);
    h = std::max(h, e[1]);
    out.layer0.push_back(static_cast<std::uint32_t>(layers));
    layers += std::uint64_t{e[2]} * e[3];
    out.params.push_back(view::slab(field, k).param());
  }
  std::string name = what;
  if (n > 1) name += " (" + std::to_string(n) + " slabs)";
  if constexpr (VqStorage<typename F::storage_type>) {
    return upload_vq_slabs(ctx, field, name);
  } else if constexpr (!view::is_set && requires { field.storage().texture(ctx, field.param()); }) {
    out.tex = field.storage().texture(ctx, field.param());  // a Gl field: its own device copy
  } else {
    auto t = std::make_shared<FieldTexture>(allocate_samples<S>(ctx, name.c_str(), w, h, layers));
    for (std::size_t k = 0; k < n; ++k) upload_slab_layers(ctx, *t, out.layer0[k], view::slab(field, k), name.c_str());
    out.tex = std::move(t);
  }
  return out;
}

/// An environment map's device copy: a Gl map's own, or a new upload.
template <class Env>
std::shared_ptr<const FieldTexture> environment_texture(const Context& ctx, const Env& env) {
  if constexpr (requires { env.storage().texture(ctx, env.param()); })
    return env.storage().texture(ctx, env.param());
  else
    return std::make_shared<FieldTexture>(upload_environment(ctx, env));
}

/// The uniforms of one Slab struct (prefix "name." or "name[k].").
inline void set_slab(GLuint prog, const std::string& b, const TwoPlane& p, std::uint32_t layer0,
                     const SlabTexture::VqSlab& vq = {}) {
  uniform(prog, b + "vq_block", vq.block);
  uniform(prog, b + "vq_blocks", vq.blocks);
  uniform(prog, b + "vq_index0", vq.index0);
  uniform(prog, b + "vq_table0", vq.table0);
  const auto& fr = p.frame();
  uniform(prog, b + "origin", fr.origin);
  uniform(prog, b + "x", fr.x);
  uniform(prog, b + "y", fr.y);
  uniform(prog, b + "z", fr.z);
  uniform(prog, b + "st_z", p.st_plane().z);
  uniform(prog, b + "uv_z", p.uv_plane().z);
  uniform(prog, b + "dir_sign", p.uv_plane().z > p.st_plane().z ? 1.0f : -1.0f);
  uniform(prog, b + "st_min", p.st_plane().min);
  uniform(prog, b + "uv_min", p.uv_plane().min);
  uniform(prog, b + "inv_st_size", 1.0f / (p.st_plane().max - p.st_plane().min));
  uniform(prog, b + "inv_uv_size", 1.0f / (p.uv_plane().max - p.uv_plane().min));
  uniform(prog, b + "st_size", p.st_plane().max - p.st_plane().min);
  uniform(prog, b + "uv_size", p.uv_plane().max - p.uv_plane().min);
  const auto e = p.extents();
  auto sc = [](std::uint32_t n) { return n > 1 ? static_cast<float>(n - 1) : 0.0f; };
  uniform(prog, b + "grid_scale", glm::vec4(sc(e[0]), sc(e[1]), sc(e[2]), sc(e[3])));
  uniform(prog, b + "ext", glm::ivec4(e[0], e[1], e[2], e[3]));
  uniform(prog, b + "layer0", static_cast<int>(layer0));
}

inline void set_slab_uniforms(GLuint prog, const std::string& prefix, const SlabTexture& st) {
  for (std::size_t k = 0; k < st.params.size(); ++k) {
    set_slab(prog, prefix + "[" + std::to_string(k) + "].", st.params[k], st.layer0[k],
             st.vq.empty() ? SlabTexture::VqSlab{} : st.vq[k]);
    uniform(prog, prefix + "_axis[" + std::to_string(k) + "]", travel_axis(st.params[k]));
  }
  uniform(prog, prefix + "_count", static_cast<int>(st.params.size()));
}

inline std::string camera_glsl() {
  return R"(
uniform vec3 cam_eye, cam_forward, cam_right, cam_up;
uniform vec2 cam_half;   // (half width, half height) of the image plane at distance 1
uniform ivec2 frame_size;
vec3 camera_dir(ivec2 px) {
  float x = (float(px.x) + 0.5) / float(frame_size.x), y = (float(px.y) + 0.5) / float(frame_size.y);
  return normalize(cam_forward + ((2.0 * x - 1.0) * cam_half.x) * cam_right + ((1.0 - 2.0 * y) * cam_half.y) * cam_up);
}
)";
}

}  // namespace detail

template <class RefractionField, class ReflectionField, class Environment, CodeBlend Blend = blend::Detect,
          SilhouettePolicy Silhouette = silhouette::Blend, Pass1Method Pass1 = pass1::Quadrilinear>
class TwoPassRenderer {
  using channels = lightslab::detail::channel_fields<RefractionField>;
  using refr_set = typename channels::field_type;
  /// Refraction fields: 1, or 3 for PerChannel (dispersion).
  static constexpr std::size_t nch = channels::count;
  /// The channel whose coverage counts (and whose pass 1 also looks up the reflection): green.
  static constexpr std::size_t cc = nch == 3 ? 1 : 0;
  using refr_view = detail::slab_view<refr_set>;
  /// Whether the reflection is a SurfaceReflection (render/surface_reflection.hpp): computed in
  /// pass 2 from its surface field and IOR, not read from a Reflection field in pass 1.
  static constexpr bool surface_reflection = lightslab::detail::reflection_field<ReflectionField>::from_surface;
  using refl_field = typename lightslab::detail::reflection_field<ReflectionField>::type;
  using refl_view = detail::slab_view<refl_field>;
  using refr_sample = typename refr_view::field_type::sample_type;
  using refl_sample = typename refl_view::field_type::sample_type;
  using refr_value = typename refr_view::field_type::value_type;
  using env_param = typename detail::env_param_of<Environment>::type;

 public:
  static constexpr bool coordinate_codes = std::same_as<refr_value, CoveredValue<glm::vec2>>;
  /// Ray4 codes into an illumination light field (a rank-4 Environment), as on the CPU.
  static constexpr bool ray_codes = std::same_as<refr_value, CoveredValue<glm::vec4>>;
  static_assert(coordinate_codes || ray_codes || std::same_as<refr_value, CoveredValue<glm::vec3>>,
                "gl::TwoPassRenderer: the refraction field's value must be CoveredValue<vec3> (a direction code), "
                "CoveredValue<vec2> (environment-map coordinates) or CoveredValue<vec4> (Ray4 codes)");
  /// Ray4 codes in the SlabAtlas of an Illumination (field/illumination.hpp): several slabs and a
  /// fallback map, the CodeBlend policy applied at the bands' seams (as on the CPU).
  static constexpr bool atlas_codes = ray_codes && requires(const Environment& e) { e.atlas(); };
  static_assert(ray_codes == (Environment::rank == 4),
                "gl::TwoPassRenderer: Ray4 codes are looked up in an illumination light field (rank 4), the other "
                "codes in an environment map (rank 2)");
  static_assert(GlslSample<refr_sample> && TexelSample<refr_sample>, "gl::TwoPassRenderer: unsupported refraction sample");
  static_assert(GlslSample<refl_sample> && TexelSample<refl_sample>, "gl::TwoPassRenderer: unsupported reflection sample");
  static constexpr bool fan = std::same_as<Pass1, pass1::TriangleFan>;
  static constexpr bool refr_vq = detail::VqStorage<typename refr_view::field_type::storage_type>;
  static constexpr bool refl_vq = detail::VqStorage<typename refl_view::field_type::storage_type>;
  static_assert(!surface_reflection || (!refl_vq && std::same_as<typename refl_view::field_type::value_type,
                                                                    CoveredValue<SurfaceValue>>),
                "gl::TwoPassRenderer: a SurfaceReflection's field is a dense Covered<Surface<T>> field");
  static_assert(!fan || !(coordinate_codes || atlas_codes) || std::same_as<Blend, blend::Codes>,
                "gl::TwoPassRenderer: pass1::TriangleFan interpolates coordinate (and atlas Ray4) codes as codes: use "
                "blend::Codes");

  /// Uploads the fields and the environment. `reflection` may be null for shading::Refract.
  /// @throws Error when a field does not fit the context; ContextError when the context is not
  ///         current or lost.
  TwoPassRenderer(const Context& ctx, const RefractionField& refraction, const ReflectionField* reflection,
                  const Environment& env, Blend blend = {}, Silhouette silhouette = {})
      : ctx_(&ctx), blend_(blend), silhouette_(silhouette) {
    ctx.check("lightslab::gl::TwoPassRenderer");
    const StateGuard guard;
    if constexpr (nch == 3) {
      static constexpr std::array<const char*, 3> names = {"the red channel's refraction field",
                                                           "the green channel's refraction field",
                                                           "the blue channel's refraction field"};
      for (std::size_t c = 0; c < 3; ++c)
        if (!refraction.fields[c]) throw Error("gl::TwoPassRenderer: PerChannel needs three refraction fields");
      for (std::size_t c = 0; c < 3; ++c) refr_[c] = detail::upload_slabs(ctx, *refraction.fields[c], names[c]);
    } else {
      refr_[0] = detail::upload_slabs(ctx, refraction, "the refraction field");
    }
    if (reflection) {
      refl_ = detail::upload_slabs(ctx, lightslab::detail::reflection_field<ReflectionField>::of(*reflection),
                                   surface_reflection ? "the reflection's surface field" : "the reflection field");
      if constexpr (surface_reflection) refl_ior_ = reflection->ior();
    }
    has_reflection_ = reflection != nullptr;
    set_environment(env);
    GLuint vao = 0;
    glCreateVertexArrays(1, &vao);
    vao_ = VertexArray(vao);
    ctx.check_errors("creating the renderer");
  }

  /// Exchanges the environment (uploads it; no re-bake, no new fields).
  void set_environment(const Environment& env) {
    ctx_->check("lightslab::gl::TwoPassRenderer::set_environment");
    const StateGuard guard;
    if constexpr (ray_codes) {
      illum_ = detail::upload_slabs(*ctx_, env, "the illumination light field");
      env_ = illum_.tex;
      if constexpr (atlas_codes) {
        fallback_.reset();
        fallback_size_ = glm::ivec2(0);
        if (env.fallback()) {
          fallback_ = detail::environment_texture(*ctx_, *env.fallback());
          fallback_size_ = {static_cast<int>(env.fallback()->extents()[0]), static_cast<int>(env.fallback()->extents()[1])};
        }
        atlas_center_ = env.atlas().center();
        free_volume_ = env.free_volume() ? glm::vec4(env.free_volume()->center, env.free_volume()->radius) : glm::vec4(0, 0, 0, -1);
        for (auto& p : pass2_)
          if (p) set_atlas_uniforms(p.get());
        for (auto& per : pass1_)
          for (auto& p : per)
            if (p) set_atlas_uniforms(p.get());
      } else {
        if (pass2_[0]) detail::set_slab(pass2_[0].get(), "illum_slab.", illum_.params[0], 0);
      }
    } else {
      env_ = detail::environment_texture(*ctx_, env);
      env_size_ = {static_cast<int>(env.extents()[0]), static_cast<int>(env.extents()[1])};
    }
  }
  /// The map the first-surface reflection is looked up in (mirror and Fresnel models), e.g. a
  /// prefiltered one for glossy reflection; null: the environment itself.
  ///
  /// With an Illumination (Ray4 codes in its atlas) it is the illumination a SurfaceReflection's
  /// reflected rays read, e.g. one prefiltered for glossy reflection along rays
  /// (render/prefilter_illumination.hpp): it must have the same slabs (its own free volume and
  /// fallback map).
  /// @throws Error when an Illumination's slabs differ from the environment's
  void set_reflection_environment(const Environment* env) {
    static_assert(!ray_codes || atlas_codes,
                  "gl::TwoPassRenderer: a reflection light field of its own needs an Illumination (one slab of Ray4 "
                  "codes reads its own field only)");
    ctx_->check("lightslab::gl::TwoPassRenderer::set_reflection_environment");
    const StateGuard guard;
    if constexpr (atlas_codes) {
      refl_illum_ = {};
      refl_fallback_.reset();
      refl_fallback_size_ = glm::ivec2(0);
      if (!env) return;  // the reflected rays read the environment
      bool same = env->slabs().size() == illum_.params.size();
      for (std::size_t k = 0; same && k < illum_.params.size(); ++k) same = env->slabs()[k].param() == illum_.params[k];
      if (!same)
        throw Error("lightslab::gl::TwoPassRenderer::set_reflection_environment: the reflection's illumination must "
                    "have the environment's slabs (prefilter_ggx keeps them): they differ");
      refl_free_volume_ = env->free_volume() ? glm::vec4(env->free_volume()->center, env->free_volume()->radius)
                                             : glm::vec4(0, 0, 0, -1);
      refl_illum_ = detail::upload_slabs(*ctx_, *env, "the reflection's illumination light field");
      if (env->fallback()) {
        refl_fallback_ = detail::environment_texture(*ctx_, *env->fallback());
        refl_fallback_size_ = {static_cast<int>(env->fallback()->extents()[0]),
                               static_cast<int>(env->fallback()->extents()[1])};
      }
    } else if (env) {
      refl_env_ = detail::environment_texture(*ctx_, *env);
      refl_env_size_ = {static_cast<int>(env->extents()[0]), static_cast<int>(env->extents()[1])};
    } else {
      refl_env_.reset();
    }
  }

  /// Relighting in the shaders (render/relight.hpp on the GPU): from the next frame on, a third
  /// pass adds the highlights of `lights` (at most max_highlight_lights) with `lobe` and
  /// Schlick's F0 from `ior` at the first surfaces of `surface` (a dense one-slab
  /// `Covered<Surface<T>>` field or a SlabSet of them, uploaded here) to each pixel, weighted by
  /// the surface field's coverage, as relight does on the CPU. Its GPU time counts in pass 2's.
  /// Null: no highlights.
  /// @throws Error for bad lights, lobe or IOR (as relight), too many lights, or a field that
  ///         does not fit the context; ContextError when the context is not current or lost.
  template <class SurfaceField, HighlightLobe Lobe = lobe::Ggx>
  void set_highlights(const SurfaceField* surface, std::span<const LocalLight> lights = {}, Lobe lobe_ = {},
                      float ior = 1.5f) {
    ctx_->check("lightslab::gl::TwoPassRenderer::set_highlights");
    if (!surface) {
      relight_ = Program();
      surf_ = {};
      return;
    }
    using view = detail::slab_view<SurfaceField>;
    using S = typename view::field_type::sample_type;
    static_assert(std::same_as<typename view::field_type::value_type, CoveredValue<SurfaceValue>>,
                  "gl::TwoPassRenderer::set_highlights: the surface field holds Covered<Surface<T>> samples");
    static_assert(!detail::VqStorage<typename view::field_type::storage_type>,
                  "gl::TwoPassRenderer::set_highlights: a dense surface field");
    lightslab::detail::check_highlight_inputs("gl::TwoPassRenderer::set_highlights", lights, lobe_, ior);
    if (lights.size() > max_highlight_lights)
      throw Error("gl::TwoPassRenderer::set_highlights: " + std::to_string(lights.size()) + " lights, at most " +
                  std::to_string(max_highlight_lights));
    const StateGuard guard;
    detail::SlabTexture surf = detail::upload_slabs(*ctx_, *surface, "the surface field");
    std::string fs = "#version 450 core\n#define MAX_SLABS " + std::to_string(max_slabs) + "\n#define MAX_LIGHTS " +
                     std::to_string(max_highlight_lights) + "\n" + common_glsl() + detail::camera_glsl() + slab_glsl() +
                     sample_glsl<S>("surf") + fetch_glsl<S>("surf") + quad_glsl("surf") + surface_glsl(0, 4) +
                     highlight_glsl();
    fs += R"(
layout(location = 0) out vec4 o;
void main() {
  vec3 d = camera_dir(ivec2(gl_FragCoord.xy));
  vec3 p, n;
  float cov;
  if (!surface_at(d, p, n, cov)) discard;
  o = vec4(cov * highlight(p, n, -d), 0.0);  // added: the coverage kept
}
)";
    Program p = link_program(*ctx_, "relight", fullscreen_vertex_glsl(), fs);
    detail::set_slab_uniforms(p.get(), "surf_slabs", surf);
    uniform(p.get(), "hl_count", static_cast<int>(lights.size()));
    for (std::size_t i = 0; i < lights.size(); ++i) {
      const std::string k = "[" + std::to_string(i) + "]";
      uniform(p.get(), "hl_kind" + k, lights[i].kind == LocalLight::Kind::point ? 1 : 0);
      uniform(p.get(), "hl_vector" + k, lights[i].vector);
      uniform(p.get(), "hl_power" + k, lights[i].power);
    }
    if constexpr (std::same_as<Lobe, lobe::Phong>) {
      uniform(p.get(), "hl_lobe", 0);
      uniform(p.get(), "hl_param", lobe_.exponent);
    } else {
      uniform(p.get(), "hl_lobe", 1);
      uniform(p.get(), "hl_param", lobe_.alpha);
    }
    uniform(p.get(), "hl_f0", schlick_f0(ior));
    ctx_->check_errors("setting up the highlights");
    surf_ = std::move(surf);
    relight_ = std::move(p);
  }

  /// Bytes the fields and maps take on the GPU.
  std::size_t gpu_bytes() const noexcept {
    auto b = [](const std::shared_ptr<const FieldTexture>& t) { return t ? t->bytes : std::size_t{0}; };
    std::size_t n = b(refl_.tex) + refl_.index_bytes + b(env_) + b(refl_env_) + b(fallback_) + b(surf_.tex);
    for (std::size_t c = 0; c < nch; ++c) n += b(refr_[c].tex) + refr_[c].index_bytes;
    return n;
  }

  /// Renders a frame and reads it back into frame() (pixels, coverage, pass times: GPU time of
  /// each pass from timer queries).
  template <shading::Model M = shading::Refract>
  const RenderedFrame& render(const PinholeCamera& camera, M model = {}) {
    ctx_->check("lightslab::gl::TwoPassRenderer::render");
    const StateGuard guard;  // the read framebuffer and pack alignment too
    draw_passes(camera, model);
    const std::size_t n = camera.pixel_count();
    readback_.resize(n);
    glNamedFramebufferReadBuffer(fbo2_.get(), GL_COLOR_ATTACHMENT0);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo2_.get());
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    glReadPixels(0, 0, static_cast<GLsizei>(camera.width()), static_cast<GLsizei>(camera.height()), GL_RGBA, GL_FLOAT,
                 readback_.data());
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    ctx_->check_errors("reading the frame back");
    frame_.width = camera.width();
    frame_.height = camera.height();
    frame_.pixels.resize(n);
    frame_.coverage.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      frame_.pixels[i] = glm::vec3(readback_[i]);
      frame_.coverage[i] = readback_[i].w;
    }
    read_times();
    ctx_->check("lightslab::gl::TwoPassRenderer::render");
    return frame_;
  }

  /// Renders a frame into the renderer's own RGBA32F image (radiance, coverage), without
  /// reading it back: `image()` is the texture, for a viewer to display.
  template <shading::Model M = shading::Refract>
  void draw(const PinholeCamera& camera, M model = {}) {
    ctx_->check("lightslab::gl::TwoPassRenderer::draw");
    const StateGuard guard;
    draw_passes(camera, model);
  }

 private:
  /// Both passes into image() (draw and render check the context and guard its state).
  template <class M>
  void draw_passes(const PinholeCamera& camera, M) {
    static_assert(!(M::needs_reflection && ray_codes) || surface_reflection,
                  "gl::TwoPassRenderer: with an illumination light field the reflection must be a SurfaceReflection "
                  "(a Reflection field's codes are directions, and a light field is looked up along rays)");
    if constexpr (M::needs_reflection)
      if (!has_reflection_) throw Error("gl::TwoPassRenderer: the " + std::string(M::name) + " model needs a reflection field");
    const Limits& lim = ctx_->limits();
    if (camera.width() > static_cast<std::uint32_t>(lim.max_renderbuffer_size) ||
        camera.height() > static_cast<std::uint32_t>(lim.max_renderbuffer_size))
      throw Error("lightslab::gl: a " + std::to_string(camera.width()) + " x " + std::to_string(camera.height()) +
                  " frame exceeds GL_MAX_RENDERBUFFER_SIZE " + std::to_string(lim.max_renderbuffer_size) + " on " +
                  ctx_->renderer());
    ensure_targets(camera.width(), camera.height());
    Program& p2 = pass2_program<M>();
    set_camera(p2.get(), camera);
    glBindVertexArray(vao_.get());
    glViewport(0, 0, static_cast<GLsizei>(camera.width()), static_cast<GLsizei>(camera.height()));
    // the callers' StateGuard set the baseline: no blending (the fans turn it on for their
    // passes), tests, scissor or culling, every channel written, filled polygons
    if (!queries_[0]) {
      GLuint q[3];
      glCreateQueries(GL_TIMESTAMP, 3, q);
      for (int k = 0; k < 3; ++k) queries_[static_cast<std::size_t>(k)] = q[k];
    }
    glQueryCounter(queries_[0], GL_TIMESTAMP);
    auto second = [](const detail::SlabTexture& t) { return t.tex->texture2 ? t.tex->texture2.get() : t.tex->texture.get(); };
    // Pass 1, once per refraction field (dispersion: per channel; a model without refraction
    // still looks up the channel whose coverage counts), the reflection with that channel.
    for (std::size_t ch = 0; ch < nch; ++ch) {
      if (!(M::needs_refraction || ch == cc)) continue;
      const bool with_refl = M::needs_reflection && !surface_reflection && ch == cc;  // a SurfaceReflection: pass 2
      Program& p1 = pass1_program(with_refl, ch);
      set_camera(p1.get(), camera);
      const detail::SlabTexture& rt = refr_[ch];
      if constexpr (fan) {
        // The fans of every (s,t) point of every slab, summed into the accumulators; then a
        // full-screen pass decodes them into the code images.
        fan_pass(camera, rt, fan_program(false), acc_fbo_[0], second);
        if (with_refl) fan_pass(camera, refl_, fan_program(true), acc_fbo_[1], second);
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo1_[ch].get());
        glUseProgram(p1.get());
        glBindTextureUnit(0, acc_[0].get());
        glBindTextureUnit(4, acc_[1].get());
        glBindTextureUnit(1, acc_[2].get());
        glBindTextureUnit(5, acc_[3].get());
      } else {
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo1_[ch].get());
        glUseProgram(p1.get());
        glBindTextureUnit(0, rt.tex->texture.get());
        glBindTextureUnit(4, second(rt));
        if (rt.index) glBindTextureUnit(6, rt.index->get());
        if (with_refl) {
          glBindTextureUnit(1, refl_.tex->texture.get());
          glBindTextureUnit(5, second(refl_));
          if (refl_.index) glBindTextureUnit(7, refl_.index->get());
        }
      }
      glDrawArrays(GL_TRIANGLES, 0, 3);
    }
    glQueryCounter(queries_[1], GL_TIMESTAMP);
    // Pass 2: the coded-ray images are texture coordinates into the environment.
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo2_.get());
    glUseProgram(p2.get());
    glBindTextureUnit(0, code_[cc].get());
    glBindTextureUnit(1, side_[cc].get());
    if constexpr (nch == 3) {  // the red and blue channels' codes (and Ray4 coverages)
      glBindTextureUnit(10, code_[0].get());
      glBindTextureUnit(11, code_[2].get());
      glBindTextureUnit(12, side_[0].get());
      glBindTextureUnit(13, side_[2].get());
    }
    glBindTextureUnit(2, env_->texture.get());
    if constexpr (atlas_codes)  // the fallback map (the slabs' texture when there is none: not read)
      glBindTextureUnit(3, fallback_ ? fallback_->texture.get() : env_->texture.get());
    else
      glBindTextureUnit(3, refl_env_ ? refl_env_->texture.get() : env_->texture.get());
    glBindTextureUnit(9, env_->texture2 ? env_->texture2.get() : env_->texture.get());
    if constexpr (surface_reflection && M::needs_reflection) {  // the surface field, read in pass 2
      glBindTextureUnit(4, refl_.tex->texture.get());
      glBindTextureUnit(5, second(refl_));
    }
    if constexpr (atlas_codes && surface_reflection && M::needs_reflection) {  // the reflection's illumination
      const detail::SlabTexture& ri = refl_illum_.tex ? refl_illum_ : illum_;
      glBindTextureUnit(6, ri.tex->texture.get());
      glBindTextureUnit(7, second(ri));
      const auto& rfb = refl_illum_.tex ? refl_fallback_ : fallback_;
      glBindTextureUnit(14, rfb ? rfb->texture.get() : ri.tex->texture.get());
      uniform(p2.get(), "rfb_size", refl_illum_.tex ? refl_fallback_size_ : fallback_size_);
      uniform(p2.get(), "rhas_fallback", rfb ? 1 : 0);
      uniform(p2.get(), "rfree_volume", refl_illum_.tex ? refl_free_volume_ : free_volume_);
    }
    uniform(p2.get(), "env_size", env_size_);
    uniform(p2.get(), "refl_env_size", refl_env_ ? refl_env_size_ : env_size_);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    if (relight_) {  // set_highlights: the highlights added to the frame (its alpha, the coverage, kept)
      glUseProgram(relight_.get());
      set_camera(relight_.get(), camera);
      glBindTextureUnit(0, surf_.tex->texture.get());
      glBindTextureUnit(4, second(surf_));
      glEnable(GL_BLEND);
      glBlendEquation(GL_FUNC_ADD);
      glBlendFunc(GL_ONE, GL_ONE);
      glDrawArrays(GL_TRIANGLES, 0, 3);
      glDisable(GL_BLEND);
    }
    glQueryCounter(queries_[2], GL_TIMESTAMP);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
    glUseProgram(0);
    glBindVertexArray(0);
    ctx_->check_errors("rendering a frame");
  }

 public:
  /// The last frame drawn: RGBA32F, radiance and coverage, row 0 at the top of the image.
  GLuint image() const noexcept { return image_.get(); }
  const RenderedFrame& frame() const noexcept { return frame_; }
  const Context& context() const noexcept { return *ctx_; }

  ~TwoPassRenderer() {
    if (queries_[0]) glDeleteQueries(3, queries_.data());
  }
  TwoPassRenderer(const TwoPassRenderer&) = delete;
  TwoPassRenderer& operator=(const TwoPassRenderer&) = delete;

 private:
  void ensure_targets(std::uint32_t w, std::uint32_t h) {
    if (w == target_w_ && h == target_h_ && fbo2_) return;
    auto make = [&](Texture& t) {
      GLuint id = 0;
      glCreateTextures(GL_TEXTURE_2D, 1, &id);
      t = Texture(id);
      glTextureStorage2D(id, 1, GL_RGBA32F, static_cast<GLsizei>(w), static_cast<GLsizei>(h));
      glTextureParameteri(id, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTextureParameteri(id, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    };
    for (std::size_t ch = 0; ch < nch; ++ch) {
      make(code_[ch]);
      make(side_[ch]);
    }
    make(image_);
    if constexpr (fan) {
      for (auto& t : acc_) make(t);
      GLuint a[2];
      glCreateFramebuffers(2, a);
      for (int k = 0; k < 2; ++k) {
        acc_fbo_[static_cast<std::size_t>(k)] = Framebuffer(a[k]);
        glNamedFramebufferTexture(a[k], GL_COLOR_ATTACHMENT0, acc_[static_cast<std::size_t>(2 * k)].get(), 0);
        glNamedFramebufferTexture(a[k], GL_COLOR_ATTACHMENT1, acc_[static_cast<std::size_t>(2 * k + 1)].get(), 0);
        const GLenum b[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
        glNamedFramebufferDrawBuffers(a[k], 2, b);
        if (glCheckNamedFramebufferStatus(a[k], GL_DRAW_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
          throw Error("lightslab::gl: the RGBA32F accumulation targets are incomplete on " + ctx_->renderer());
      }
    }
    GLuint f[nch + 1];
    glCreateFramebuffers(static_cast<GLsizei>(nch + 1), f);
    for (std::size_t ch = 0; ch < nch; ++ch) {
      fbo1_[ch] = Framebuffer(f[ch]);
      glNamedFramebufferTexture(f[ch], GL_COLOR_ATTACHMENT0, code_[ch].get(), 0);
      glNamedFramebufferTexture(f[ch], GL_COLOR_ATTACHMENT1, side_[ch].get(), 0);
      const GLenum bufs[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
      glNamedFramebufferDrawBuffers(f[ch], 2, bufs);
    }
    fbo2_ = Framebuffer(f[nch]);
    glNamedFramebufferTexture(f[nch], GL_COLOR_ATTACHMENT0, image_.get(), 0);
    glNamedFramebufferDrawBuffer(f[nch], GL_COLOR_ATTACHMENT0);
    for (GLuint id : f)
      if (glCheckNamedFramebufferStatus(id, GL_DRAW_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        throw Error("lightslab::gl: the RGBA32F render targets are incomplete on " + ctx_->renderer());
    ctx_->check_errors("allocating the " + std::to_string(w) + " x " + std::to_string(h) + " render targets");
    target_w_ = w;
    target_h_ = h;
  }

  void set_camera(GLuint prog, const PinholeCamera& c) {
    uniform(prog, "cam_eye", c.eye());
    uniform(prog, "cam_forward", c.forward());
    uniform(prog, "cam_right", c.right());
    uniform(prog, "cam_up", c.true_up());
    const float h = std::tan(0.5f * c.fov_y_degrees() * 0.017453292519943295f);
    uniform(prog, "cam_half", glm::vec2(h * static_cast<float>(c.width()) / static_cast<float>(c.height()), h));
    uniform(prog, "frame_size", glm::ivec2(c.width(), c.height()));
  }

  /// Pass 1 of refraction field `ch` (its slabs' uniforms set once), with the reflection or not.
  Program& pass1_program(bool with_reflection, std::size_t ch) {
    Program& p = pass1_[ch][with_reflection ? 1 : 0];
    if (p) return p;
    std::string fs = "#version 450 core\n";
    fs += "#define MAX_SLABS " + std::to_string(max_slabs) + "\n";
    fs += with_reflection ? "#define WITH_REFLECTION 1\n" : "";
    fs += common_glsl() + detail::camera_glsl() + slab_glsl();
    if constexpr (fan) fs += "#define FAN_RESOLVE 1\n";
    if constexpr (ray_codes) fs += "#define RAY_CODES 1\n";
    fs += sample_glsl<refr_sample>("refr") + fetch_source<refr_sample, refr_vq>("refr", 6) + quad_glsl("refr");
    if (with_reflection)
      fs += sample_glsl<refl_sample>("refl") + fetch_source<refl_sample, refl_vq>("refl", 7) + quad_glsl("refl");
    constexpr bool blend_dirs = (coordinate_codes || atlas_codes) && !std::same_as<Blend, blend::Codes>;
    if constexpr (blend_dirs) {
      fs += std::same_as<Blend, blend::Detect> ? "#define BLEND_DETECT 1\n" : "#define BLEND_DIRECTIONS 1\n";
      if constexpr (atlas_codes)
        fs += atlas_glsl() + ray_blend_glsl("refr");  // taps blended as rays in the atlas
      else
        fs += env_encode_glsl<env_param>("env") + env_decode_glsl<env_param>("env") + direction_blend_glsl("refr");
    }
    fs += R"(
layout(location = 0) out vec4 o_code;
layout(location = 1) out vec4 o_refl;
#ifdef FAN_RESOLVE
layout(binding = 0) uniform sampler2D acc_refr0;
layout(binding = 4) uniform sampler2D acc_refr1;
layout(binding = 1) uniform sampler2D acc_refl0;
layout(binding = 5) uniform sampler2D acc_refl1;
#else
layout(binding = 0) uniform sampler2DArray refr_tex;
layout(binding = 4) uniform sampler2DArray refr_tex2;
#endif
uniform Slab refr_slabs[MAX_SLABS];
uniform vec3 refr_slabs_axis[MAX_SLABS];
uniform int refr_slabs_count;
#if defined(WITH_REFLECTION) && !defined(FAN_RESOLVE)
layout(binding = 1) uniform sampler2DArray refl_tex;
layout(binding = 5) uniform sampler2DArray refl_tex2;
uniform Slab refl_slabs[MAX_SLABS];
uniform vec3 refl_slabs_axis[MAX_SLABS];
uniform int refl_slabs_count;
#endif
int select_slab(vec3 axis[MAX_SLABS], int count, vec3 d) {
  int best = 0; float best_dot = -2.0;
  for (int i = 0; i < count; ++i) { float x = dot(axis[i], d); if (x > best_dot) { best_dot = x; best = i; } }
  return best;
}
void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec4 value; float cov;
#ifdef FAN_RESOLVE
  // the fans' sums: premultiplied accumulators, decoded as a quadrilinear lookup's
  refr_decode(mat2x4(texelFetch(acc_refr0, px, 0), texelFetch(acc_refr1, px, 0)), value, cov);
  o_code = vec4(value.xyz, cov);
  o_refl = vec4(0.0);
#ifdef RAY_CODES
  o_code = value;
  o_refl.x = cov;
#endif
#ifdef WITH_REFLECTION
  refl_decode(mat2x4(texelFetch(acc_refl0, px, 0), texelFetch(acc_refl1, px, 0)), value, cov);
  o_refl = value;
#endif
#else
  vec3 d = camera_dir(px);
  vec4 g;
  float ray_cov = 0.0;
  o_code = vec4(0.0);
  int k = select_slab(refr_slabs_axis, refr_slabs_count, d);
  if (slab_encode(refr_slabs[k], cam_eye, d, g)) {
#if defined(BLEND_DETECT) || defined(BLEND_DIRECTIONS)
    refr_blend(refr_tex, refr_tex2, refr_slabs[k], g, value, cov);
#else
    refr_decode(refr_quad(refr_tex, refr_tex2, refr_slabs[k], g), value, cov);
#endif
    o_code = vec4(value.xyz, cov);
#ifdef RAY_CODES
    o_code = value;   // (u, v, s, t) in the illumination field; the coverage goes to o_refl.x
    ray_cov = cov;
#endif
  }
  o_refl = vec4(0.0);
#ifdef RAY_CODES
  o_refl.x = ray_cov;
#endif
#ifdef WITH_REFLECTION
  k = select_slab(refl_slabs_axis, refl_slabs_count, d);
  if (slab_encode(refl_slabs[k], cam_eye, d, g)) {
    refl_decode(refl_quad(refl_tex, refl_tex2, refl_slabs[k], g), value, cov);
    o_refl = value;
  }
#endif
#endif
}
)";
    p = link_program(*ctx_, "pass 1", fullscreen_vertex_glsl(), fs);
    detail::set_slab_uniforms(p.get(), "refr_slabs", refr_[ch]);
    if (with_reflection) detail::set_slab_uniforms(p.get(), "refl_slabs", refl_);
    if constexpr (std::same_as<Blend, blend::Detect>) uniform(p.get(), "max_spread", blend_.max_spread);
    if constexpr (atlas_codes) set_atlas_uniforms(p.get());
    return p;
  }

  template <class S, bool Vq>
  static std::string fetch_source(const std::string& name, int index_binding) {
    if constexpr (Vq) return fetch_vq_glsl<S>(name, index_binding, static_cast<int>(detail::vq_table_width));
    else return fetch_glsl<S>(name);
  }

  /// The fan program of the refraction (false) or reflection (true) field.
  Program& fan_program(bool reflection) {
    Program& p = fan_[reflection ? 1 : 0];
    if (p) return p;
    const std::string vs = "#version 450 core\n" + detail::camera_glsl() + slab_glsl() + R"(
uniform Slab sl;
flat out ivec2 v_st;
out vec2 v_uv;
out float v_alpha;
void main() {
  int ns = sl.ext.z, nt = sl.ext.w;
  ivec2 c = ivec2(gl_InstanceID % ns, gl_InstanceID / ns);
  // the six neighbours of (s,t) point c, around it: cells split by their (i,j)-(i+1,j+1) diagonal
  const ivec2 ring[6] = ivec2[6](ivec2(1, 0), ivec2(1, 1), ivec2(0, 1), ivec2(-1, 0), ivec2(-1, -1), ivec2(0, -1));
  int tri = gl_VertexID / 3, corner = gl_VertexID - 3 * tri;
  ivec2 a = c + ring[tri], b = c + ring[(tri + 1) % 6];
  bool inside = all(greaterThanEqual(min(a, b), ivec2(0))) && all(lessThan(max(a, b), ivec2(ns, nt)));
  ivec2 g = corner == 0 ? c : (corner == 1 ? a : b);
  v_alpha = corner == 0 ? 1.0 : 0.0;
  v_st = c;
  vec2 st01 = vec2(g) / vec2(max(ns - 1, 1), max(nt - 1, 1));
  vec3 local = vec3(sl.st_min + st01 / sl.inv_st_size, sl.st_z);
  // (u,v) of this vertex: where the eye's ray through it meets the (u,v) plane (affine in the
  // point on the (s,t) plane, so perspective-correct interpolation is exact)
  vec3 eo = cam_eye - sl.origin;
  vec3 e = vec3(dot(eo, sl.x), dot(eo, sl.y), dot(eo, sl.z));
  float t = (sl.uv_z - e.z) / (local.z - e.z);
  v_uv = (e.xy + t * (local.xy - e.xy) - sl.uv_min) * sl.inv_uv_size * sl.grid_scale.xy;
  vec3 q = sl.origin + local.x * sl.x + local.y * sl.y + local.z * sl.z - cam_eye;
  // the camera of camera_dir: row 0 at the top (fragment y = image row)
  gl_Position = inside ? vec4(dot(q, cam_right) / cam_half.x, -dot(q, cam_up) / cam_half.y, 0.0, dot(q, cam_forward))
                       : vec4(0.0, 0.0, 0.0, 1.0);
}
)";
    std::string fs = "#version 450 core\n#define MAX_SLABS " + std::to_string(max_slabs) + "\n" + common_glsl() +
                     detail::camera_glsl() + slab_glsl();
    const bool vq = reflection ? refl_vq : refr_vq;
    if (vq) fs += "#define VQ_PARITY_PASSES 1\n";
    fs += reflection ? sample_glsl<refl_sample>("f") + fetch_source<refl_sample, refl_vq>("f", 6)
                     : sample_glsl<refr_sample>("f") + fetch_source<refr_sample, refr_vq>("f", 6);
    fs += R"(
uniform Slab sl;
uniform vec3 slabs_axis[MAX_SLABS];
uniform int slabs_count, slab_index;
layout(binding = 0) uniform sampler2DArray t0;
layout(binding = 4) uniform sampler2DArray t1;
flat in ivec2 v_st;
in vec2 v_uv;
in float v_alpha;
layout(location = 0) out vec4 o0;
layout(location = 1) out vec4 o1;
#ifdef VQ_PARITY_PASSES
// The paper's VQ method: one pass per (u,v) parity; the bilinear weight of the nearest sample of
// that parity drawn from a replicated 2 x 2 texture with one texel set (GL_LINEAR, GL_REPEAT);
// the sample decoded by a nearest index lookup and the parity's table.
uniform ivec2 uv_parity;
layout(binding = 8) uniform sampler2D basis;
#endif
void main() {
  vec3 d = camera_dir(ivec2(gl_FragCoord.xy));
  int best = 0; float best_dot = -2.0;
  for (int i = 0; i < slabs_count; ++i) { float x = dot(slabs_axis[i], d); if (x > best_dot) { best_dot = x; best = i; } }
  if (best != slab_index) discard;                         // the pixel's ray belongs to another slab
  if (!(dot(d, sl.z) * sl.dir_sign > 0.0)) discard;         // backward
  vec2 top = sl.grid_scale.xy;
  vec2 tol = 1e-5 * max(top, vec2(1.0));
  if (any(lessThan(v_uv, -tol)) || any(greaterThan(v_uv, top + tol))) discard;  // outside the (u,v) rectangle
  vec2 x = clamp(v_uv, vec2(0.0), top);
#ifdef VQ_PARITY_PASSES
  // level 0 explicitly: implicit derivatives are undefined after the discards above
  float w = textureLod(basis, (x - vec2(uv_parity) + 0.5) * 0.5, 0.0).r;
  ivec2 i = uv_parity + 2 * ivec2(floor((x - vec2(uv_parity) + 1.0) * 0.5));
  i = clamp(i, ivec2(0), sl.ext.xy - 1);
  mat2x4 r = (v_alpha * w) * f_load(f_fetch(t0, t1, sl, ivec4(i, v_st)));
#else
  ivec2 nx = ivec2(greaterThan(sl.ext.xy, ivec2(1)));
  ivec2 i0 = min(ivec2(x), max(sl.ext.xy - 2, ivec2(0)));
  vec2 f = x - vec2(i0);
  mat2x4 a = f_load(f_fetch(t0, t1, sl, ivec4(i0, v_st)));
  mat2x4 b = f_load(f_fetch(t0, t1, sl, ivec4(i0 + ivec2(nx.x, 0), v_st)));
  mat2x4 c = f_load(f_fetch(t0, t1, sl, ivec4(i0 + ivec2(0, nx.y), v_st)));
  mat2x4 e = f_load(f_fetch(t0, t1, sl, ivec4(i0 + nx, v_st)));
  mat2x4 r = v_alpha * (f.y * (f.x * e + (1.0 - f.x) * c) + (1.0 - f.y) * (f.x * b + (1.0 - f.x) * a));
#endif
  o0 = r[0];
  o1 = r[1];
}
)";
    p = link_program(*ctx_, reflection ? "triangle-fan (reflection)" : "triangle-fan (refraction)", vs, fs);
    return p;
  }

  /// Draws the fans of every (s,t) point of every slab of t, summed into fbo's accumulators.
  template <class Second>
  void fan_pass(const PinholeCamera& camera, const detail::SlabTexture& t, Program& p, const Framebuffer& fbo,
                Second&& second) {
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo.get());
    const GLfloat zero[4] = {0, 0, 0, 0};
    glClearBufferfv(GL_COLOR, 0, zero);
    glClearBufferfv(GL_COLOR, 1, zero);
    glUseProgram(p.get());
    set_camera(p.get(), camera);
    for (std::size_t k = 0; k < t.params.size(); ++k)  // the fields' slabs (one program serves every channel)
      uniform(p.get(), "slabs_axis[" + std::to_string(k) + "]", travel_axis(t.params[k]));
    uniform(p.get(), "slabs_count", static_cast<int>(t.params.size()));
    glBindTextureUnit(0, t.tex->texture.get());
    glBindTextureUnit(4, second(t));
    if (t.index) glBindTextureUnit(6, t.index->get());
    const bool vq = static_cast<bool>(t.index);
    if (vq) {
      if (!basis_) {  // the paper's replicated 2 x 2 texture with one texel set
        GLuint id = 0;
        glCreateTextures(GL_TEXTURE_2D, 1, &id);
        basis_ = Texture(id);
        glTextureStorage2D(id, 1, GL_R32F, 2, 2);
        const float texels[4] = {1.0f, 0.0f, 0.0f, 0.0f};
        glTextureSubImage2D(id, 0, 0, 0, 2, 2, GL_RED, GL_FLOAT, texels);
        glTextureParameteri(id, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
        glTextureParameteri(id, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
        glTextureParameteri(id, GL_TEXTURE_WRAP_S, GL_REPEAT);
        glTextureParameteri(id, GL_TEXTURE_WRAP_T, GL_REPEAT);
      }
      glBindTextureUnit(8, basis_.get());
      for (const auto& v : t.vq)
        if (v.block.x != 2 || v.block.y != 2)
          throw Error("lightslab::gl: pass1::TriangleFan on a VQ field needs 2 x 2 blocks in (u,v) (the paper's parity "
                      "passes), this one has " + std::to_string(v.block.x) + " x " + std::to_string(v.block.y));
    }
    glEnable(GL_BLEND);
    glBlendEquation(GL_FUNC_ADD);
    glBlendFunc(GL_ONE, GL_ONE);
    for (std::size_t k = 0; k < t.params.size(); ++k) {
      const auto e = t.params[k].extents();
      {  // the fans are drawn as seen from the eye: it must lie before the (s,t) plane
        const TwoPlane& sp = t.params[k];
        const float ez = glm::dot(camera.eye() - sp.frame().origin, sp.frame().z);
        const float gap = sp.uv_plane().z - sp.st_plane().z;
        if (!((sp.st_plane().z - ez) * (gap > 0 ? 1.0f : -1.0f) > 1e-3f * std::abs(gap)))
          throw Error("lightslab::gl: pass1::TriangleFan needs the eye before the (s,t) plane, on the side the rays come "
                      "from; this eye lies on it (a view slab) or past it, where the fans do not project to the image: "
                      "use pass1::Quadrilinear");
      }
      if (e[2] < 2 || e[3] < 2)
        throw Error("lightslab::gl: pass1::TriangleFan needs at least 2 x 2 (s,t) samples, a slab has " +
                    std::to_string(e[2]) + " x " + std::to_string(e[3]));
      detail::set_slab(p.get(), "sl.", t.params[k], t.layer0[k], t.vq.empty() ? detail::SlabTexture::VqSlab{} : t.vq[k]);
      uniform(p.get(), "slab_index", static_cast<int>(k));
      for (int parity = 0; parity < (vq ? 4 : 1); ++parity) {  // VQ: four passes summed
        if (vq) uniform(p.get(), "uv_parity", glm::ivec2(parity & 1, parity >> 1));
        glDrawArraysInstanced(GL_TRIANGLES, 0, 18, static_cast<GLsizei>(e[2] * e[3]));
      }
    }
    glDisable(GL_BLEND);
  }

  template <class M>
  Program& pass2_program() {
    constexpr int mi = std::same_as<M, shading::Refract> ? 0 : std::same_as<M, shading::Mirror> ? 1 : 2;
    Program& p = pass2_[mi];
    if (p) return p;
    std::string fs = "#version 450 core\n";
    fs += "#define MODEL " + std::to_string(mi) + "\n";
    if (coordinate_codes) fs += "#define COORDINATE_CODES 1\n";
    if (std::same_as<Silhouette, silhouette::Hard>) fs += "#define HARD_SILHOUETTE 1\n";
    if (nch == 3) fs += "#define DISPERSION 1\n";
    fs += common_glsl() + detail::camera_glsl();
    if constexpr (atlas_codes) {
      using illum_sample = typename detail::slab_view<Environment>::field_type::sample_type;
      using fallback_param = typename Environment::fallback_type::parameterization_type;
      if constexpr (surface_reflection && M::needs_reflection) fs += "#define REFLECTION_ILLUMINATION 1\n";
      fs += "#define RAY_CODES 1\n#define MAX_SLABS " + std::to_string(max_slabs) + "\n" + slab_glsl() + atlas_glsl() +
            sample_glsl<illum_sample>("illum") + fetch_glsl<illum_sample>("illum") + quad_glsl("illum") +
            env_encode_glsl<fallback_param>("fb") + env_lookup_glsl<fallback_param>("fb") + R"(
layout(binding = 2) uniform sampler2DArray illum_tex;
layout(binding = 9) uniform sampler2DArray illum_tex2;
layout(binding = 3) uniform sampler2DArray fb_tex;
uniform ivec2 fb_size;
uniform int has_fallback;
uniform vec4 free_volume;   // centre, radius; radius < 0: none
// Illumination::at_coord: the band's slab (textures t, t2), or the fallback map fb along the
// band's direction
vec3 illum_at_in(sampler2DArray t, sampler2DArray t2, sampler2DArray fb, ivec2 fbs, int has_fb, vec4 c) {
  int b = atlas_band(c);
  if (b < atlas_slabs_count) {
    vec4 v; float cov;
    illum_decode(illum_quad(t, t2, atlas_slabs[b], atlas_local(c, b) * atlas_slabs[b].grid_scale), v, cov);
    return v.xyz;
  }
  if (has_fb == 0) return vec3(0.0);
  vec2 fc;
  if (fb_encode(oct_decode(c.xy), fc) == 0) return vec3(0.0);
  return fb_at(fb, fbs, fc);
}
vec3 illum_at(vec4 c) { return illum_at_in(illum_tex, illum_tex2, fb_tex, fb_size, has_fallback, c); }
// Illumination::lookup along a ray: encoded in the atlas; a line that misses the free volume
// reads the fallback band; false where the atlas has no coordinates for it
bool illum_ray_coords(vec4 volume, vec3 o, vec3 d, out vec4 c) {
  if (!atlas_encode(o, d, c)) return false;
  if (volume.w >= 0.0 && atlas_band(c) < atlas_slabs_count) {
    vec3 n;
    unit_direction(d, n);
    vec3 f = o - volume.xyz;
    vec3 closest = f - dot(f, n) * n;
    if (dot(closest, closest) > volume.w * volume.w) atlas_fallback(n, c);
  }
  return true;
}
vec3 illum_ray(vec3 o, vec3 d) {
  vec4 c;
  if (!illum_ray_coords(free_volume, o, d, c)) return vec3(0.0);
  return illum_at(c);
}
#ifdef REFLECTION_ILLUMINATION
// the reflection's own illumination (set_reflection_environment: the same slabs, e.g. prefiltered
// for glossy reflection; else the illumination's textures again)
layout(binding = 6) uniform sampler2DArray rillum_tex;
layout(binding = 7) uniform sampler2DArray rillum_tex2;
layout(binding = 14) uniform sampler2DArray rfb_tex;
uniform ivec2 rfb_size;
uniform int rhas_fallback;
uniform vec4 rfree_volume;
vec3 refl_illum_ray(vec3 o, vec3 d) {
  vec4 c;
  if (!illum_ray_coords(rfree_volume, o, d, c)) return vec3(0.0);
  return illum_at_in(rillum_tex, rillum_tex2, rfb_tex, rfb_size, rhas_fallback, c);
}
#endif
)";
    } else if constexpr (ray_codes) {
      using illum_sample = typename Environment::sample_type;
      fs += "#define RAY_CODES 1\n" + slab_glsl() + sample_glsl<illum_sample>("illum") +
            fetch_glsl<illum_sample>("illum") + quad_glsl("illum") + R"(
uniform Slab illum_slab;
layout(binding = 2) uniform sampler2DArray illum_tex;
layout(binding = 9) uniform sampler2DArray illum_tex2;
// the illumination light field at normalized (u,v,s,t) (LightField::lookup_coords)
vec3 illum_at(vec4 c) {
  vec4 v; float cov;
  illum_decode(illum_quad(illum_tex, illum_tex2, illum_slab, c * illum_slab.grid_scale), v, cov);
  return v.xyz;
}
// along a ray (LightField::lookup): no coordinates -> black, outside -> clamped to the edge
vec3 illum_ray(vec3 o, vec3 d) {
  vec4 g;
  if (slab_encode_status(illum_slab, o, d, g) == 0) return vec3(0.0);
  vec4 v; float cov;
  illum_decode(illum_quad(illum_tex, illum_tex2, illum_slab, g), v, cov);
  return v.xyz;
}
)";
    } else {
      fs += env_encode_glsl<env_param>("env") + env_lookup_glsl<env_param>("env");
    }
    if constexpr (surface_reflection && M::needs_reflection) {
      fs += "#define SURFACE_REFLECTION 1\n";
      if constexpr (!atlas_codes) fs += "#define MAX_SLABS " + std::to_string(max_slabs) + "\n";
      if constexpr (!ray_codes) fs += slab_glsl();
      fs += sample_glsl<refl_sample>("surf") + fetch_glsl<refl_sample>("surf") + quad_glsl("surf") + surface_glsl(4, 5) +
            fresnel_glsl();
    }
    fs += R"(
layout(location = 0) out vec4 o_color;
layout(binding = 0) uniform sampler2D code_img;
layout(binding = 1) uniform sampler2D refl_img;
uniform float hard_threshold;
#ifndef RAY_CODES
layout(binding = 2) uniform sampler2DArray env_tex;
layout(binding = 3) uniform sampler2DArray refl_env_tex;
uniform ivec2 env_size, refl_env_size;
vec3 env_dir(sampler2DArray tex, ivec2 size, vec3 d) {
  vec2 c;
  if (env_encode(d, c) == 0) return vec3(0.0);   // a zero direction looks up nothing: black
  return env_at(tex, size, c);
}
#endif
#ifdef SURFACE_REFLECTION
uniform vec3 surf_ior;
// SurfaceReflection (render/surface_reflection.hpp): the camera ray d reflected at its first
// surface, what it sees (along the ray in the illumination light field; by direction in the map)
// and its Fresnel reflectance F at the ray's angle, per channel (one IOR each); nothing (F = 0)
// where no surface tap was covered
vec3 surface_reflection(vec3 d, out vec3 F) {
  F = vec3(0.0);
  vec3 p, n;
  float cov;
  if (!surface_at(d, p, n, cov)) return vec3(0.0);
  vec3 r = d - 2.0 * dot(d, n) * n;
  float c = -dot(d, n);
  F.g = fresnel_dielectric(c, 1.0, surf_ior.g);
  F.r = surf_ior.r == surf_ior.g ? F.g : fresnel_dielectric(c, 1.0, surf_ior.r);
  F.b = surf_ior.b == surf_ior.g ? F.g : fresnel_dielectric(c, 1.0, surf_ior.b);
#if defined(REFLECTION_ILLUMINATION)
  return refl_illum_ray(p, r);
#elif defined(RAY_CODES)
  return illum_ray(p, r);
#else
  return env_dir(refl_env_tex, refl_env_size, r);
#endif
}
#endif
// the radiance a pixel's refraction code points at
vec3 refr_of(vec4 code) {
#if defined(RAY_CODES)
  return illum_at(code);
#elif defined(COORDINATE_CODES)
  return env_at(env_tex, env_size, code.xy);
#else
  return env_dir(env_tex, env_size, code.xyz);
#endif
}
// a refraction code's coverage: in the code's w, for Ray4 codes in the side image's x
float cov_of(vec4 code, vec4 side) {
#ifdef RAY_CODES
  return side.x;
#else
  return code.w;
#endif
}
#ifdef DISPERSION
layout(binding = 10) uniform sampler2D code_img_r;
layout(binding = 11) uniform sampler2D code_img_b;
layout(binding = 12) uniform sampler2D side_img_r;
layout(binding = 13) uniform sampler2D side_img_b;
#endif
void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec4 code = texelFetch(code_img, px, 0);
  float c = cov_of(code, texelFetch(refl_img, px, 0));
#ifdef HARD_SILHOUETTE
  c = (c >= hard_threshold && c > 0.0) ? 1.0 : 0.0;
#endif
  vec3 bg = vec3(0.0);
#ifdef RAY_CODES
  if (c < 1.0) bg = illum_ray(cam_eye, camera_dir(px));
#else
  if (c < 1.0) bg = env_dir(env_tex, env_size, camera_dir(px));
#endif
  if (!(c > 0.0)) { o_color = vec4(bg, 0.0); return; }
  vec3 refr = vec3(0.0), refl = vec3(0.0);
  vec3 F = vec3(0.0);
#if MODEL != 1
#ifdef DISPERSION
  // each channel from its own field; a channel whose taps covered nothing looks up nothing
  vec4 code_r = texelFetch(code_img_r, px, 0), code_b = texelFetch(code_img_b, px, 0);
  refr.r = cov_of(code_r, texelFetch(side_img_r, px, 0)) > 0.0 ? refr_of(code_r).r : 0.0;
  refr.g = cov_of(code, texelFetch(refl_img, px, 0)) > 0.0 ? refr_of(code).g : 0.0;
  refr.b = cov_of(code_b, texelFetch(side_img_b, px, 0)) > 0.0 ? refr_of(code_b).b : 0.0;
#else
  refr = refr_of(code);
#endif
#endif
#if MODEL != 0
#ifdef SURFACE_REFLECTION
  refl = surface_reflection(camera_dir(px), F);
#else
  vec4 r = texelFetch(refl_img, px, 0);
  refl = env_dir(refl_env_tex, refl_env_size, r.xyz);
  F = vec3(r.w);
#endif
#endif
#if MODEL == 0
  vec3 L = refr;
#elif MODEL == 1
  vec3 L = refl;
#else
  vec3 L = F * refl + (1.0 - F) * refr;
#endif
  o_color = vec4(c < 1.0 ? c * L + (1.0 - c) * bg : L, c);
}
)";
    p = link_program(*ctx_, "pass 2", fullscreen_vertex_glsl(), fs);
    if constexpr (std::same_as<Silhouette, silhouette::Hard>) uniform(p.get(), "hard_threshold", silhouette_.threshold);
    if constexpr (surface_reflection && M::needs_reflection) {
      detail::set_slab_uniforms(p.get(), "surf_slabs", refl_);
      uniform(p.get(), "surf_ior", refl_ior_);
    }
    if constexpr (atlas_codes)
      set_atlas_uniforms(p.get());
    else if constexpr (ray_codes)
      detail::set_slab(p.get(), "illum_slab.", illum_.params[0], 0);
    return p;
  }

  /// The atlas of an Illumination's slabs, its fallback map and free volume, in program p.
  void set_atlas_uniforms(GLuint p) {
    detail::set_slab_uniforms(p, "atlas_slabs", illum_);
    uniform(p, "atlas_center", atlas_center_);
    uniform(p, "fb_size", fallback_size_);
    uniform(p, "has_fallback", fallback_ ? 1 : 0);
    uniform(p, "free_volume", free_volume_);
  }

  void read_times() {
    GLuint64 t[3] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) glGetQueryObjectui64v(queries_[static_cast<std::size_t>(k)], GL_QUERY_RESULT, &t[k]);
    frame_.pass1_ms = static_cast<double>(t[1] - t[0]) * 1e-6;
    frame_.pass2_ms = static_cast<double>(t[2] - t[1]) * 1e-6;
  }

  const Context* ctx_;
  Blend blend_;
  Silhouette silhouette_;
  std::array<detail::SlabTexture, nch> refr_;  // per channel (dispersion) or one
  detail::SlabTexture refl_;  // the reflection field (a SurfaceReflection's surface field)
  glm::vec3 refl_ior_{1.5f};   // a SurfaceReflection's indices of refraction (R, G, B)
  bool has_reflection_ = false;
  std::shared_ptr<const FieldTexture> env_, refl_env_;
  detail::SlabTexture illum_;  // Ray4 codes: the illumination light field (an Illumination's slabs)
  std::shared_ptr<const FieldTexture> fallback_;  // an Illumination's fallback map
  detail::SlabTexture refl_illum_;  // set_reflection_environment with an Illumination (none: illum_)
  std::shared_ptr<const FieldTexture> refl_fallback_;
  glm::ivec2 refl_fallback_size_{0};
  glm::vec4 refl_free_volume_{0, 0, 0, -1};
  glm::ivec2 fallback_size_{0};
  glm::vec3 atlas_center_{0.0f};
  glm::vec4 free_volume_{0, 0, 0, -1};
  glm::ivec2 env_size_{0}, refl_env_size_{0};
  VertexArray vao_;
  // pass 1's targets per refraction field: the code image and the side image (the reflection
  // with its Fresnel weight in channel cc's, a Ray4 code's coverage in x)
  std::array<Texture, nch> code_, side_;
  Texture image_;
  std::array<Framebuffer, nch> fbo1_;
  Framebuffer fbo2_;
  std::uint32_t target_w_ = 0, target_h_ = 0;
  std::array<std::array<Program, 2>, nch> pass1_;
  std::array<Program, 2> fan_;
  std::array<Texture, 4> acc_;        // triangle fans: refraction planes 0, 1, reflection planes 0, 1
  std::array<Framebuffer, 2> acc_fbo_;
  Texture basis_;                     // VQ triangle fans: the 2 x 2 basis texture
  std::array<Program, 3> pass2_;
  detail::SlabTexture surf_;  // set_highlights: the surface field
  Program relight_;           // set_highlights: the highlights' pass (none: not set)
  std::array<GLuint, 3> queries_{};
  std::vector<glm::vec4> readback_;
  RenderedFrame frame_;
};

}  // namespace lightslab::gl
