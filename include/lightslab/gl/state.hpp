// SPDX-License-Identifier: MIT
/// @file
/// lightslab::gl::StateGuard: the GL state the library changes, restored on the way out of every
/// entry point that draws or uploads (TwoPassRenderer, Presenter, the uploads), so a context of
/// the user's own keeps its state.
#pragma once

#include <array>
#include <cstddef>

#include <epoxy/gl.h>

namespace lightslab::gl {

/// The binding and pipeline state the library's GL calls change, saved when made and restored
/// when destroyed, so that a context of the user's own (Context::adopt_current) keeps its state
/// across a render: the draw and read framebuffers, the program, the vertex array, the viewport,
/// blending (enable, equation, factors), depth test, GL_FRAMEBUFFER_SRGB, and the pixel-store
/// alignments and row lengths. Not restored: the texture bindings of the units the renderer uses
/// (0 to 14) and the active texture unit's bindings, which the user must rebind if needed (the
/// renderer binds by unit, with glBindTextureUnit, every draw).
class StateGuard {
 public:
  StateGuard() noexcept {
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &draw_fbo_);
    glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &read_fbo_);
    glGetIntegerv(GL_CURRENT_PROGRAM, &program_);
    glGetIntegerv(GL_VERTEX_ARRAY_BINDING, &vao_);
    glGetIntegerv(GL_VIEWPORT, viewport_);
    blend_ = glIsEnabled(GL_BLEND);
    depth_ = glIsEnabled(GL_DEPTH_TEST);
    srgb_ = glIsEnabled(GL_FRAMEBUFFER_SRGB);
    glGetIntegerv(GL_BLEND_EQUATION_RGB, &eq_rgb_);
    glGetIntegerv(GL_BLEND_EQUATION_ALPHA, &eq_alpha_);
    glGetIntegerv(GL_BLEND_SRC_RGB, &src_rgb_);
    glGetIntegerv(GL_BLEND_DST_RGB, &dst_rgb_);
    glGetIntegerv(GL_BLEND_SRC_ALPHA, &src_alpha_);
    glGetIntegerv(GL_BLEND_DST_ALPHA, &dst_alpha_);
    for (std::size_t i = 0; i < store_.size(); ++i) glGetIntegerv(store_names[i], &store_[i]);
  }
  ~StateGuard() {
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(draw_fbo_));
    glBindFramebuffer(GL_READ_FRAMEBUFFER, static_cast<GLuint>(read_fbo_));
    glUseProgram(static_cast<GLuint>(program_));
    glBindVertexArray(static_cast<GLuint>(vao_));
    glViewport(viewport_[0], viewport_[1], viewport_[2], viewport_[3]);
    auto set = [](GLenum cap, GLboolean on) { on ? glEnable(cap) : glDisable(cap); };
    set(GL_BLEND, blend_);
    set(GL_DEPTH_TEST, depth_);
    set(GL_FRAMEBUFFER_SRGB, srgb_);
    glBlendEquationSeparate(static_cast<GLenum>(eq_rgb_), static_cast<GLenum>(eq_alpha_));
    glBlendFuncSeparate(static_cast<GLenum>(src_rgb_), static_cast<GLenum>(dst_rgb_), static_cast<GLenum>(src_alpha_),
                        static_cast<GLenum>(dst_alpha_));
    for (std::size_t i = 0; i < store_.size(); ++i) glPixelStorei(store_names[i], store_[i]);
  }
  StateGuard(const StateGuard&) = delete;
  StateGuard& operator=(const StateGuard&) = delete;

 private:
  static constexpr std::array<GLenum, 4> store_names = {GL_UNPACK_ALIGNMENT, GL_UNPACK_ROW_LENGTH, GL_PACK_ALIGNMENT,
                                                        GL_PACK_ROW_LENGTH};
  GLint draw_fbo_ = 0, read_fbo_ = 0, program_ = 0, vao_ = 0;
  GLint viewport_[4] = {0, 0, 0, 0};
  GLboolean blend_ = GL_FALSE, depth_ = GL_FALSE, srgb_ = GL_FALSE;
  GLint eq_rgb_ = 0, eq_alpha_ = 0, src_rgb_ = 0, dst_rgb_ = 0, src_alpha_ = 0, dst_alpha_ = 0;
  std::array<GLint, 4> store_{};
};

}  // namespace lightslab::gl
