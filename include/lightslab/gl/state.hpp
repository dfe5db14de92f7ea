// SPDX-License-Identifier: MIT
/// @file
/// lightslab::gl::StateGuard: the GL state the library depends on or changes, saved and set to
/// the library's baseline on the way into every entry point that draws, clears, uploads or reads
/// back (TwoPassRenderer, Presenter, the uploads), and restored on the way out, so a context of
/// the user's own keeps its state and whatever state it has does not change what the library draws.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>

#include <epoxy/gl.h>

namespace lightslab::gl {

/// Saves, when made, the state that the library's GL calls change or that would change their
/// results, puts it to the library's baseline, and restores the saved state when destroyed.
///
/// Saved and restored: the draw and read framebuffers, the program, the vertex array, the
/// viewport, blending per draw buffer (enable, equations, factors), the colour write masks per
/// draw buffer, depth, stencil, scissor and face-culling tests, GL_FRAMEBUFFER_SRGB, GL_DITHER,
/// GL_COLOR_LOGIC_OP, GL_RASTERIZER_DISCARD, the user clip distances, the polygon mode, the
/// provoking vertex, GL_CLAMP_READ_COLOR, every pixel-store parameter, the pixel pack and unpack
/// buffer bindings, on the texture units the library uses (0 to 14) the sampler objects and the
/// 2D and 2D-array textures bound (the only targets the library binds), and the active unit.
///
/// The baseline the library draws in: all of those tests, blending, sRGB conversion, dithering,
/// logic ops, rasterizer discard and clip distances off; every colour channel written; filled
/// polygons; the last vertex provoking; read colours clamped only for fixed-point targets; pixel
/// rows packed (lengths, image heights and skips 0, no byte swapping) with no pack or unpack
/// buffer bound, so pointers are client memory; no sampler objects on units 0 to 14, so the
/// textures filter as the library set them up. The entry points then set what they need
/// (blending for the triangle fans, alignments for uploads and read-back). So a window's scissor,
/// culling, colour mask or bound pixel buffer neither clips nor corrupts a frame, an upload or a
/// presented image.
class StateGuard {
 public:
  StateGuard() noexcept {
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &draw_fbo_);
    glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &read_fbo_);
    glGetIntegerv(GL_CURRENT_PROGRAM, &program_);
    glGetIntegerv(GL_VERTEX_ARRAY_BINDING, &vao_);
    glGetIntegerv(GL_VIEWPORT, viewport_);
    glGetIntegerv(GL_PIXEL_PACK_BUFFER_BINDING, &pack_buffer_);
    glGetIntegerv(GL_PIXEL_UNPACK_BUFFER_BINDING, &unpack_buffer_);
    glGetIntegerv(GL_POLYGON_MODE, polygon_mode_);
    glGetIntegerv(GL_PROVOKING_VERTEX, &provoking_);
    glGetIntegerv(GL_CLAMP_READ_COLOR, &clamp_read_);
    GLint n = 0;
    glGetIntegerv(GL_MAX_DRAW_BUFFERS, &n);
    buffers_ = static_cast<GLuint>(std::clamp(n, 1, static_cast<GLint>(max_buffers)));
    for (GLuint i = 0; i < buffers_; ++i) {
      Buffer& b = buffer_[i];
      b.blend = glIsEnabledi(GL_BLEND, i);
      glGetIntegeri_v(GL_BLEND_EQUATION_RGB, i, &b.eq_rgb);
      glGetIntegeri_v(GL_BLEND_EQUATION_ALPHA, i, &b.eq_alpha);
      glGetIntegeri_v(GL_BLEND_SRC_RGB, i, &b.src_rgb);
      glGetIntegeri_v(GL_BLEND_DST_RGB, i, &b.dst_rgb);
      glGetIntegeri_v(GL_BLEND_SRC_ALPHA, i, &b.src_alpha);
      glGetIntegeri_v(GL_BLEND_DST_ALPHA, i, &b.dst_alpha);
      glGetBooleani_v(GL_COLOR_WRITEMASK, i, b.mask);
    }
    GLint clips = 0;
    glGetIntegerv(GL_MAX_CLIP_DISTANCES, &clips);
    clips_ = static_cast<GLuint>(std::clamp(clips, 0, static_cast<GLint>(max_clips)));
    for (GLuint i = 0; i < clips_; ++i) clip_[i] = glIsEnabled(GL_CLIP_DISTANCE0 + i);
    for (std::size_t i = 0; i < caps.size(); ++i) cap_[i] = glIsEnabled(caps[i]);
    for (std::size_t i = 0; i < store_names.size(); ++i) glGetIntegerv(store_names[i], &store_[i]);
    glGetIntegerv(GL_ACTIVE_TEXTURE, &active_texture_);
    for (GLuint i = 0; i < units; ++i) {  // (sampler objects override the textures' own filtering)
      glActiveTexture(GL_TEXTURE0 + i);
      GLint v[3] = {0, 0, 0};
      glGetIntegerv(GL_SAMPLER_BINDING, &v[0]);
      glGetIntegerv(GL_TEXTURE_BINDING_2D, &v[1]);
      glGetIntegerv(GL_TEXTURE_BINDING_2D_ARRAY, &v[2]);
      sampler_[i] = static_cast<GLuint>(v[0]);
      texture_2d_[i] = static_cast<GLuint>(v[1]);
      texture_array_[i] = static_cast<GLuint>(v[2]);
    }
    glActiveTexture(static_cast<GLenum>(active_texture_));

    // the baseline
    glBindSamplers(0, units, nullptr);
    for (const GLenum c : caps) glDisable(c);
    for (GLuint i = 0; i < clips_; ++i) glDisable(GL_CLIP_DISTANCE0 + i);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
    glProvokingVertex(GL_LAST_VERTEX_CONVENTION);
    glClampColor(GL_CLAMP_READ_COLOR, GL_FIXED_ONLY);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0);
    for (std::size_t i = 0; i < store_names.size(); ++i)
      if (store_names[i] != GL_UNPACK_ALIGNMENT && store_names[i] != GL_PACK_ALIGNMENT) glPixelStorei(store_names[i], 0);
  }
  ~StateGuard() {
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(draw_fbo_));
    glBindFramebuffer(GL_READ_FRAMEBUFFER, static_cast<GLuint>(read_fbo_));
    glUseProgram(static_cast<GLuint>(program_));
    glBindVertexArray(static_cast<GLuint>(vao_));
    glViewport(viewport_[0], viewport_[1], viewport_[2], viewport_[3]);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, static_cast<GLuint>(pack_buffer_));
    glBindBuffer(GL_PIXEL_UNPACK_BUFFER, static_cast<GLuint>(unpack_buffer_));
    glPolygonMode(GL_FRONT_AND_BACK, static_cast<GLenum>(polygon_mode_[0]));
    glProvokingVertex(static_cast<GLenum>(provoking_));
    glClampColor(GL_CLAMP_READ_COLOR, static_cast<GLenum>(clamp_read_));
    for (std::size_t i = 0; i < caps.size(); ++i) cap_[i] ? glEnable(caps[i]) : glDisable(caps[i]);
    for (GLuint i = 0; i < buffers_; ++i) {  // after the capabilities: blending per buffer
      const Buffer& b = buffer_[i];
      b.blend ? glEnablei(GL_BLEND, i) : glDisablei(GL_BLEND, i);
      glBlendEquationSeparatei(i, static_cast<GLenum>(b.eq_rgb), static_cast<GLenum>(b.eq_alpha));
      glBlendFuncSeparatei(i, static_cast<GLenum>(b.src_rgb), static_cast<GLenum>(b.dst_rgb),
                           static_cast<GLenum>(b.src_alpha), static_cast<GLenum>(b.dst_alpha));
      glColorMaski(i, b.mask[0], b.mask[1], b.mask[2], b.mask[3]);
    }
    for (GLuint i = 0; i < clips_; ++i) clip_[i] ? glEnable(GL_CLIP_DISTANCE0 + i) : glDisable(GL_CLIP_DISTANCE0 + i);
    for (std::size_t i = 0; i < store_names.size(); ++i) glPixelStorei(store_names[i], store_[i]);
    glBindSamplers(0, units, sampler_.data());
    for (GLuint i = 0; i < units; ++i) {
      glActiveTexture(GL_TEXTURE0 + i);
      glBindTexture(GL_TEXTURE_2D, texture_2d_[i]);
      glBindTexture(GL_TEXTURE_2D_ARRAY, texture_array_[i]);
    }
    glActiveTexture(static_cast<GLenum>(active_texture_));
  }
  StateGuard(const StateGuard&) = delete;
  StateGuard& operator=(const StateGuard&) = delete;

 private:
  /// Capabilities saved, turned off for the library's calls and restored (GL_BLEND per buffer).
  static constexpr std::array<GLenum, 9> caps = {GL_BLEND,        GL_DEPTH_TEST,        GL_STENCIL_TEST,
                                                 GL_SCISSOR_TEST, GL_CULL_FACE,         GL_FRAMEBUFFER_SRGB,
                                                 GL_DITHER,       GL_COLOR_LOGIC_OP,    GL_RASTERIZER_DISCARD};
  static constexpr std::array<GLenum, 16> store_names = {
      GL_UNPACK_ALIGNMENT,  GL_UNPACK_ROW_LENGTH,  GL_UNPACK_IMAGE_HEIGHT, GL_UNPACK_SKIP_PIXELS,
      GL_UNPACK_SKIP_ROWS,  GL_UNPACK_SKIP_IMAGES, GL_UNPACK_SWAP_BYTES,   GL_UNPACK_LSB_FIRST,
      GL_PACK_ALIGNMENT,    GL_PACK_ROW_LENGTH,    GL_PACK_IMAGE_HEIGHT,   GL_PACK_SKIP_PIXELS,
      GL_PACK_SKIP_ROWS,    GL_PACK_SKIP_IMAGES,   GL_PACK_SWAP_BYTES,     GL_PACK_LSB_FIRST};
  static constexpr GLuint max_buffers = 16, max_clips = 16;
  static constexpr GLuint units = 15;  ///< the texture units the library binds: 0 to 14
  struct Buffer {
    GLboolean blend = GL_FALSE;
    GLint eq_rgb = GL_FUNC_ADD, eq_alpha = GL_FUNC_ADD, src_rgb = GL_ONE, dst_rgb = GL_ZERO, src_alpha = GL_ONE,
          dst_alpha = GL_ZERO;
    GLboolean mask[4] = {GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE};
  };
  GLint draw_fbo_ = 0, read_fbo_ = 0, program_ = 0, vao_ = 0, pack_buffer_ = 0, unpack_buffer_ = 0;
  GLint viewport_[4] = {0, 0, 0, 0};
  GLint polygon_mode_[2] = {GL_FILL, GL_FILL};
  GLint provoking_ = GL_LAST_VERTEX_CONVENTION, clamp_read_ = GL_FIXED_ONLY;
  GLint active_texture_ = GL_TEXTURE0;
  GLuint buffers_ = 1, clips_ = 0;
  std::array<GLuint, units> sampler_{}, texture_2d_{}, texture_array_{};
  std::array<Buffer, max_buffers> buffer_{};
  std::array<GLboolean, max_clips> clip_{};
  std::array<GLboolean, caps.size()> cap_{};
  std::array<GLint, store_names.size()> store_{};
};

}  // namespace lightslab::gl
