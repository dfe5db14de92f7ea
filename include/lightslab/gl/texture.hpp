// SPDX-License-Identifier: MIT
/// @file
/// GL objects owned by RAII handles, and the uploads of fields into textures.
///
/// A 4D two-plane field (u, v, s, t) becomes a 2D array texture: each (s,t) sample's (u,v)
/// image is one layer, layer = s + ns * t (the paper's "4D texture", emulated). That is the
/// field's own memory order (u fastest, then v, s, t), so a dense field uploads in one call. A
/// sample of N scalars (N <= 4) is one texel of N channels in the scalar's own format: float ->
/// R..RGBA32F, Half -> 16F, Unorm8 -> R..RGBA8, Unorm16 -> 16 (normalized); the shaders apply
/// the sample's load and decode (signed channels, premultiplied coverage) as the CPU does.
///
/// An environment map (rank 2) becomes a 2D array of *padded tiles*: the whole map (one layer;
/// a cube map: six layers, one per face) with a one-texel border holding the texels that the
/// CPU's seam-aware bilinear sampler (backend/seam.hpp) reads there: the neighbour across the
/// lat-long wrap and poles, the octahedral fold, the adjacent cube face. The shader then takes
/// the four taps of every bilinear lookup straight from the tile, with no seam logic, and gets
/// the CPU's values exactly.
///
/// Limits are checked before allocating: the (u,v) resolution against GL_MAX_TEXTURE_SIZE, the
/// number of (s,t) samples against GL_MAX_ARRAY_TEXTURE_LAYERS; a field that does not fit is
/// refused with an Error naming the field's extents, the limit and the renderer. A driver that
/// runs out of memory while allocating (GL_OUT_OF_MEMORY) is reported the same way.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "../backend/seam.hpp"
#include "../concepts/sample.hpp"
#include "../core/half.hpp"
#include "../core/unorm.hpp"
#include "context.hpp"
#include "state.hpp"

namespace lightslab::gl {

/// A GL object name with its deleter: Texture, Buffer, Framebuffer, Program, Shader, VertexArray.
template <void (*Delete)(GLuint)>
class Handle {
 public:
  Handle() = default;
  explicit Handle(GLuint id) noexcept : id_(id) {}
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, 0)) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, 0);
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }
  GLuint get() const noexcept { return id_; }
  explicit operator bool() const noexcept { return id_ != 0; }
  void reset() noexcept {
    if (id_) Delete(id_);
    id_ = 0;
  }

 private:
  GLuint id_ = 0;
};

namespace detail {
inline void delete_texture(GLuint id) { glDeleteTextures(1, &id); }
inline void delete_buffer(GLuint id) { glDeleteBuffers(1, &id); }
inline void delete_framebuffer(GLuint id) { glDeleteFramebuffers(1, &id); }
inline void delete_vertex_array(GLuint id) { glDeleteVertexArrays(1, &id); }
inline void delete_program(GLuint id) { glDeleteProgram(id); }
inline void delete_shader(GLuint id) { glDeleteShader(id); }
}  // namespace detail

using Texture = Handle<detail::delete_texture>;
using Buffer = Handle<detail::delete_buffer>;
using Framebuffer = Handle<detail::delete_framebuffer>;
using VertexArray = Handle<detail::delete_vertex_array>;
using Program = Handle<detail::delete_program>;
using Shader = Handle<detail::delete_shader>;

/// The texel format of a sample of N scalars T.
struct TexelFormat {
  GLenum internal = 0, format = 0, type = 0;
  std::size_t bytes = 0;  ///< per texel
  const char* name = "";
};

namespace detail {

template <class T>
constexpr TexelFormat texel_format(std::size_t n) {
  constexpr std::array<GLenum, 4> formats{GL_RED, GL_RG, GL_RGB, GL_RGBA};
  TexelFormat f;
  f.format = formats[n - 1];
  f.bytes = n * sizeof(T);
  if constexpr (std::is_same_v<T, float>) {
    constexpr std::array<GLenum, 4> in{GL_R32F, GL_RG32F, GL_RGB32F, GL_RGBA32F};
    constexpr std::array<const char*, 4> names{"R32F", "RG32F", "RGB32F", "RGBA32F"};
    f.internal = in[n - 1];
    f.name = names[n - 1];
    f.type = GL_FLOAT;
  } else if constexpr (std::is_same_v<T, Half>) {
    constexpr std::array<GLenum, 4> in{GL_R16F, GL_RG16F, GL_RGB16F, GL_RGBA16F};
    constexpr std::array<const char*, 4> names{"R16F", "RG16F", "RGB16F", "RGBA16F"};
    f.internal = in[n - 1];
    f.name = names[n - 1];
    f.type = GL_HALF_FLOAT;
  } else if constexpr (std::is_same_v<T, Unorm8>) {
    constexpr std::array<GLenum, 4> in{GL_R8, GL_RG8, GL_RGB8, GL_RGBA8};
    constexpr std::array<const char*, 4> names{"R8", "RG8", "RGB8", "RGBA8"};
    f.internal = in[n - 1];
    f.name = names[n - 1];
    f.type = GL_UNSIGNED_BYTE;
  } else {
    static_assert(std::is_same_v<T, Unorm16>, "gl: no texel format for this storage scalar");
    constexpr std::array<GLenum, 4> in{GL_R16, GL_RG16, GL_RGB16, GL_RGBA16};
    constexpr std::array<const char*, 4> names{"R16", "RG16", "RGB16", "RGBA16"};
    f.internal = in[n - 1];
    f.name = names[n - 1];
    f.type = GL_UNSIGNED_SHORT;
  }
  return f;
}

}  // namespace detail

/// A sample type the GL backend can hold: up to 8 packed scalars, in one texel of up to four
/// channels per texture plane (a 5-channel Covered<Reflection> takes two planes).
template <class S>
concept TexelSample = SampleType<S> && sample_traits<S>::channels <= 8 &&
                      sizeof(S) == sample_traits<S>::channels * sizeof(typename sample_traits<S>::scalar_type);

/// Texture planes of a sample type.
template <TexelSample S>
inline constexpr std::size_t planes_of = sample_traits<S>::channels > 4 ? 2 : 1;

/// The texel format of plane k of a sample type.
template <TexelSample S>
constexpr TexelFormat texel_format_of(std::size_t plane = 0) {
  constexpr std::size_t n = sample_traits<S>::channels;
  return detail::texel_format<typename sample_traits<S>::scalar_type>(plane == 0 ? (n < 4 ? n : 4) : n - 4);
}

/// A texture holding a field, with what the shaders need to address it.
struct FieldTexture {
  Texture texture;
  Texture texture2;  ///< channels 4.. of samples of more than four channels (else empty)
  GLenum target = GL_TEXTURE_2D_ARRAY;
  std::array<std::uint32_t, 4> extents{};  ///< (nu, nv, ns, nt); a map: (width, height, 1, 1)
  std::uint32_t layers = 0;                ///< array layers (ns * nt; a map: tiles)
  std::uint32_t width = 0, height = 0;     ///< of one layer (a map: including its border)
  std::size_t bytes = 0;                   ///< the texture's size on the GPU
  TexelFormat format;
};

namespace detail {

[[noreturn]] inline void refuse(const Context& ctx, const std::string& what) {
  throw Error("lightslab::gl: " + what + " on " + ctx.renderer());
}

/// Allocates an immutable 2D array texture, checking the context's limits and memory.
inline FieldTexture allocate_array(const Context& ctx, const char* what, std::uint32_t w, std::uint32_t h,
                                   std::uint64_t layers, const TexelFormat& f) {
  ctx.check("lightslab::gl::upload");
  const Limits& lim = ctx.limits();
  std::ostringstream s;
  if (w > static_cast<std::uint32_t>(lim.max_texture_size) || h > static_cast<std::uint32_t>(lim.max_texture_size)) {
    s << what << " does not fit: its images are " << w << " x " << h << " texels, GL_MAX_TEXTURE_SIZE is "
      << lim.max_texture_size;
    refuse(ctx, s.str());
  }
  if (layers > static_cast<std::uint64_t>(lim.max_array_texture_layers)) {
    s << what << " does not fit: it needs " << layers << " array layers, GL_MAX_ARRAY_TEXTURE_LAYERS is "
      << lim.max_array_texture_layers;
    refuse(ctx, s.str());
  }
  ctx.check_errors("before allocating a texture");
  FieldTexture t;
  GLuint id = 0;
  glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &id);
  t.texture = Texture(id);
  t.width = w;
  t.height = h;
  t.layers = static_cast<std::uint32_t>(layers);
  t.format = f;
  t.bytes = std::size_t{w} * h * layers * f.bytes;
  glTextureStorage3D(id, 1, f.internal, static_cast<GLsizei>(w), static_cast<GLsizei>(h), static_cast<GLsizei>(layers));
  if (const GLenum e = glGetError(); e != GL_NO_ERROR) {
    s << what << ": allocating a " << w << " x " << h << " x " << layers << " " << f.name << " texture ("
      << t.bytes << " bytes) failed with " << gl_error_name(e);
    refuse(ctx, s.str());
  }
  // texelFetch only: no filtering state is used, but set it so the texture is complete.
  glTextureParameteri(id, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(id, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTextureParameteri(id, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(id, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return t;
}

/// Allocates the plane(s) of a 2D array texture of samples S.
template <TexelSample S>
FieldTexture allocate_samples(const Context& ctx, const char* what, std::uint32_t w, std::uint32_t h, std::uint64_t layers) {
  FieldTexture t = allocate_array(ctx, what, w, h, layers, texel_format_of<S>(0));
  if constexpr (planes_of<S> == 2) {
    FieldTexture t2 = allocate_array(ctx, what, w, h, layers, texel_format_of<S>(1));
    t.texture2 = std::move(t2.texture);
    t.bytes += t2.bytes;
  }
  return t;
}

/// Uploads a w x h image of samples into one layer of t (both planes).
template <TexelSample S>
void upload_samples(const Context& ctx, const FieldTexture& t, std::uint32_t layer, std::uint32_t w, std::uint32_t h,
                    const S* src, const char* what) {
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  auto put = [&](GLuint tex, const TexelFormat& f, const void* data) {
    glTextureSubImage3D(tex, 0, 0, 0, static_cast<GLint>(layer), static_cast<GLsizei>(w), static_cast<GLsizei>(h), 1,
                        f.format, f.type, data);
  };
  if constexpr (planes_of<S> == 1) {
    put(t.texture.get(), texel_format_of<S>(0), src);
  } else {
    using T = typename sample_traits<S>::scalar_type;
    constexpr std::size_t n = sample_traits<S>::channels;
    const std::size_t texels = std::size_t{w} * h;
    std::vector<T> a(texels * 4), b(texels * (n - 4));
    const T* p = reinterpret_cast<const T*>(src);
    for (std::size_t i = 0; i < texels; ++i) {
      for (std::size_t c = 0; c < 4; ++c) a[i * 4 + c] = p[i * n + c];
      for (std::size_t c = 4; c < n; ++c) b[i * (n - 4) + c - 4] = p[i * n + c];
    }
    put(t.texture.get(), texel_format_of<S>(0), a.data());
    put(t.texture2.get(), texel_format_of<S>(1), b.data());
  }
  ctx.check_errors(std::string("uploading ") + what);
}

/// Uploads the (u,v) images of a 4D field into layers first, first + 1, ... of t.
template <class Field>
void upload_slab_layers(const Context& ctx, const FieldTexture& t, std::uint32_t first, const Field& field,
                        const char* what) {
  using S = typename Field::sample_type;
  const auto e = field.extents();
  const auto& st = field.storage();
  std::vector<S> layer;
  for (std::uint32_t tt = 0; tt < e[3]; ++tt)
    for (std::uint32_t ss = 0; ss < e[2]; ++ss) {
      const S* src = nullptr;
      if constexpr (requires { st.data(); st.strides(); st.offset(Extents<4>{}); }) {
        const auto s = st.strides();
        if (s[0] == 1 && s[1] == e[0]) src = st.data() + st.offset({0, 0, ss, tt});
      }
      if (!src) {
        layer.resize(std::size_t{e[0]} * e[1]);
        std::size_t i = 0;
        for (std::uint32_t v = 0; v < e[1]; ++v)
          for (std::uint32_t u = 0; u < e[0]; ++u) layer[i++] = st.fetch({u, v, ss, tt});
        src = layer.data();
      }
      upload_samples(ctx, t, first + ss + e[2] * tt, e[0], e[1], src, what);
    }
}

}  // namespace detail

/// Uploads a 4D field (any parameterization of rank 4 and any backend storage: dense storage
/// is read in place, other storage, e.g. VQ, is decoded layer by layer on the way).
/// @throws Error when the field exceeds the context's limits or memory; ContextError when the
///         context is not current or lost.
template <class Field>
  requires(Field::rank == 4 && TexelSample<typename Field::sample_type>)
FieldTexture upload_field(const Context& ctx, const Field& field) {
  const StateGuard guard;
  using S = typename Field::sample_type;
  const auto e = field.extents();
  std::ostringstream name;
  name << "a " << e[0] << " x " << e[1] << " x " << e[2] << " x " << e[3] << " field";
  const std::uint64_t layers = std::uint64_t{e[2]} * e[3];
  FieldTexture t = detail::allocate_samples<S>(ctx, name.str().c_str(), e[0], e[1], layers);
  t.extents = {e[0], e[1], e[2], e[3]};
  detail::upload_slab_layers(ctx, t, 0, field, name.str().c_str());
  return t;
}

/// Uploads an environment map (a rank-2 field over a SeamAware parameterization) as padded
/// tiles (see the file comment): one tile, or one per cube face for a parameterization whose
/// seams are anchored (CubeMap).
template <class Env>
  requires(Env::rank == 2 && TexelSample<typename Env::sample_type> && SeamAware<typename Env::parameterization_type>)
FieldTexture upload_environment(const Context& ctx, const Env& env) {
  const StateGuard guard;
  using S = typename Env::sample_type;
  using P = typename Env::parameterization_type;
  const auto e = env.extents();
  const auto& st = env.storage();
  const P& p = env.param();
  constexpr bool faces = lightslab::detail::AnchoredSeams<P>;
  const std::uint32_t n = e[1];                      // a cube face's size
  const std::uint32_t tw = faces ? n : e[0], th = e[1];
  const std::uint32_t tiles = faces ? e[0] / n : 1;
  std::ostringstream name;
  name << "a " << e[0] << " x " << e[1] << " environment map";
  FieldTexture t = detail::allocate_samples<S>(ctx, name.str().c_str(), tw + 2, th + 2, tiles);
  t.extents = {e[0], e[1], 1, 1};
  std::vector<S> tile(std::size_t{tw + 2} * (th + 2));
  for (std::uint32_t f = 0; f < tiles; ++f) {
    // The anchor of every lookup whose taps land in this tile: a texel of the tile's face.
    const glm::ivec2 anchor{static_cast<int>(f * n), 0};
    std::size_t k = 0;
    for (int y = -1; y <= static_cast<int>(th); ++y)
      for (int x = -1; x <= static_cast<int>(tw); ++x)
        tile[k++] = lightslab::detail::seam_fetch(st, p, static_cast<int>(f * (faces ? n : 0)) + x, y, anchor);
    detail::upload_samples(ctx, t, f, tw + 2, th + 2, tile.data(), name.str().c_str());
  }
  return t;
}

}  // namespace lightslab::gl
