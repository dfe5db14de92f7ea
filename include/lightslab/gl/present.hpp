// SPDX-License-Identifier: MIT
/// @file
/// lightslab::gl::Presenter: shows a rendered frame (the RGBA32F image of
/// gl::TwoPassRenderer::image(): linear radiance, row 0 at the top) in the current draw
/// framebuffer, a window's or the caller's: exposure, clamp to [0, 1], sRGB encode, the same
/// display transform as the PNG writer (io/image.hpp), so a screenshot of a window matches the
/// PNG of the same frame to within the rounding to 8 bits.
#pragma once

#include <cstdint>

#include "context.hpp"
#include "program.hpp"
#include "texture.hpp"

namespace lightslab::gl {

class Presenter {
 public:
  explicit Presenter(const Context& ctx) : ctx_(&ctx) {
    program_ = link_program(ctx, "present", fullscreen_vertex_glsl(),
                            R"(#version 450 core
layout(binding = 0) uniform sampler2D image;
uniform ivec2 viewport_origin, viewport_size, image_size;
uniform float exposure;
layout(location = 0) out vec4 o_color;
float srgb(float x) {
  x = clamp(x, 0.0, 1.0);
  return x <= 0.0031308 ? 12.92 * x : 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}
void main() {
  // window y grows upwards, the image's rows downwards
  ivec2 q = ivec2(gl_FragCoord.xy) - viewport_origin;
  ivec2 px = ivec2(q.x * image_size.x / viewport_size.x, (viewport_size.y - 1 - q.y) * image_size.y / viewport_size.y);
  vec3 c = exposure * texelFetch(image, px, 0).rgb;
  o_color = vec4(srgb(c.r), srgb(c.g), srgb(c.b), 1.0);
}
)");
    GLuint vao = 0;
    glCreateVertexArrays(1, &vao);
    vao_ = VertexArray(vao);
  }

  /// Draws image (w x h texels) into the viewport (x, y, vw, vh) of the bound draw framebuffer
  /// (nearest texel: a window the image's size shows it texel for texel).
  void draw(GLuint image, std::uint32_t w, std::uint32_t h, int x, int y, int vw, int vh, float exposure = 1.0f) {
    ctx_->check("lightslab::gl::Presenter::draw");
    // the user's state as it was afterwards; meanwhile the guard's baseline: no blending, tests,
    // scissor, culling or sRGB conversion (the shader encodes), every channel written
    const StateGuard guard;
    glViewport(x, y, vw, vh);
    glUseProgram(program_.get());
    uniform(program_.get(), "viewport_origin", glm::ivec2(x, y));
    uniform(program_.get(), "viewport_size", glm::ivec2(vw, vh));
    uniform(program_.get(), "image_size", glm::ivec2(static_cast<int>(w), static_cast<int>(h)));
    uniform(program_.get(), "exposure", exposure);
    glBindTextureUnit(0, image);
    glBindVertexArray(vao_.get());
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindVertexArray(0);
    glUseProgram(0);
    ctx_->check_errors("presenting a frame");
  }

 private:
  const Context* ctx_;
  Program program_;
  VertexArray vao_;
};

}  // namespace lightslab::gl
