// SPDX-License-Identifier: MIT
/// @file
/// GLSL programs: compiling and linking with the driver's log in the error, and setting
/// uniforms by name (a name the linker optimized away is ignored, as GL does).
#pragma once

#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "context.hpp"
#include "texture.hpp"

namespace lightslab::gl {

namespace detail {

/// The source with line numbers, for a compile error.
inline std::string numbered(const std::string& src) {
  std::string out;
  int line = 1;
  std::size_t p = 0;
  while (p < src.size()) {
    const std::size_t q = src.find('\n', p);
    out += std::to_string(line++) + ": " + src.substr(p, q == std::string::npos ? std::string::npos : q - p) + "\n";
    if (q == std::string::npos) break;
    p = q + 1;
  }
  return out;
}

inline Shader compile(const Context& ctx, GLenum type, const std::string& what, const std::string& src) {
  Shader s(glCreateShader(type));
  const char* p = src.c_str();
  glShaderSource(s.get(), 1, &p, nullptr);
  glCompileShader(s.get());
  GLint ok = 0;
  glGetShaderiv(s.get(), GL_COMPILE_STATUS, &ok);
  if (!ok) {
    GLint n = 0;
    glGetShaderiv(s.get(), GL_INFO_LOG_LENGTH, &n);
    std::string log(static_cast<std::size_t>(n > 0 ? n : 1), '\0');
    glGetShaderInfoLog(s.get(), n, nullptr, log.data());
    throw Error("lightslab::gl: compiling the " + what + " shader failed on " + ctx.renderer() + ":\n" + log.c_str() +
                "\n" + numbered(src));
  }
  return s;
}

}  // namespace detail

/// Compiles and links a vertex + fragment program. @throws Error with the driver's log.
inline Program link_program(const Context& ctx, const std::string& what, const std::string& vs, const std::string& fs) {
  ctx.check("lightslab::gl::link_program");
  const Shader v = detail::compile(ctx, GL_VERTEX_SHADER, what + " vertex", vs);
  const Shader f = detail::compile(ctx, GL_FRAGMENT_SHADER, what + " fragment", fs);
  Program p(glCreateProgram());
  glAttachShader(p.get(), v.get());
  glAttachShader(p.get(), f.get());
  glLinkProgram(p.get());
  GLint ok = 0;
  glGetProgramiv(p.get(), GL_LINK_STATUS, &ok);
  glDetachShader(p.get(), v.get());
  glDetachShader(p.get(), f.get());
  if (!ok) {
    GLint n = 0;
    glGetProgramiv(p.get(), GL_INFO_LOG_LENGTH, &n);
    std::string log(static_cast<std::size_t>(n > 0 ? n : 1), '\0');
    glGetProgramInfoLog(p.get(), n, nullptr, log.data());
    throw Error("lightslab::gl: linking the " + what + " program failed on " + ctx.renderer() + ":\n" + log.c_str());
  }
  ctx.check_errors("building the " + what + " program");
  return p;
}

/// The vertex shader of a full-screen pass: one triangle covering the viewport, drawn with
/// glDrawArrays(GL_TRIANGLES, 0, 3) and no vertex buffer.
inline const char* fullscreen_vertex_glsl() {
  return R"(#version 450 core
void main() {
  vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
  gl_Position = vec4(p, 0.0, 1.0);
}
)";
}

inline void uniform(GLuint p, const std::string& name, float v) { glProgramUniform1f(p, glGetUniformLocation(p, name.c_str()), v); }
inline void uniform(GLuint p, const std::string& name, int v) { glProgramUniform1i(p, glGetUniformLocation(p, name.c_str()), v); }
inline void uniform(GLuint p, const std::string& name, glm::vec2 v) {
  glProgramUniform2f(p, glGetUniformLocation(p, name.c_str()), v.x, v.y);
}
inline void uniform(GLuint p, const std::string& name, glm::vec3 v) {
  glProgramUniform3f(p, glGetUniformLocation(p, name.c_str()), v.x, v.y, v.z);
}
inline void uniform(GLuint p, const std::string& name, glm::vec4 v) {
  glProgramUniform4f(p, glGetUniformLocation(p, name.c_str()), v.x, v.y, v.z, v.w);
}
inline void uniform(GLuint p, const std::string& name, glm::ivec2 v) {
  glProgramUniform2i(p, glGetUniformLocation(p, name.c_str()), v.x, v.y);
}
inline void uniform(GLuint p, const std::string& name, glm::ivec4 v) {
  glProgramUniform4i(p, glGetUniformLocation(p, name.c_str()), v.x, v.y, v.z, v.w);
}

}  // namespace lightslab::gl
