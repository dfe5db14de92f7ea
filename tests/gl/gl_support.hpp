// SPDX-License-Identifier: MIT
// Shared by the GL tests: one headless context per test binary (llvmpipe here), skipped when no
// context can be made unless LIGHTSLAB_REQUIRE_GL=1 (scripts/test and CI set it).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>

#include <lightslab/gl/context.hpp>
#include <lightslab/render/two_pass.hpp>

namespace lightslab::test {

inline bool gl_required() {
  const char* v = std::getenv("LIGHTSLAB_REQUIRE_GL");
  return v && std::string(v) == "1";
}

/// The test binary's context, made on first use; null (with the reason) when there is none.
inline gl::Context* shared_context(std::string* why = nullptr) {
  static std::optional<gl::Context> ctx;
  static std::string error;
  static bool tried = false;
  if (!tried) {
    tried = true;
    try {
      ctx.emplace(gl::Context::headless());
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  if (why) *why = error;
  if (ctx) ctx->make_current();
  return ctx ? &*ctx : nullptr;
}

#define LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx)                                                     \
  std::string gl_why_;                                                                        \
  ::lightslab::gl::Context* ctx = ::lightslab::test::shared_context(&gl_why_);                \
  if (!ctx) {                                                                                 \
    if (::lightslab::test::gl_required()) FAIL() << "LIGHTSLAB_REQUIRE_GL=1: " << gl_why_;    \
    GTEST_SKIP() << "no OpenGL 4.5 context: " << gl_why_;                                     \
  }

/// Mean and max absolute difference per channel between two frames, over the pixels both cover
/// fully (mask = 1), the background (mask = 0) or all; silhouette pixels counted apart.
struct FrameDiff {
  double mean = 0.0, max = 0.0;
  std::size_t pixels = 0;
  double max_silhouette = 0.0;  ///< over pixels whose coverage is strictly between 0 and 1 in either
  std::size_t silhouette = 0;
  std::size_t coverage_mismatch = 0;  ///< pixels whose coverage differs by more than 1e-4
};

inline FrameDiff compare_frames(const RenderedFrame& a, const RenderedFrame& b) {
  FrameDiff d;
  double sum = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    const bool edge = (a.coverage[i] > 0.0f && a.coverage[i] < 1.0f) || (b.coverage[i] > 0.0f && b.coverage[i] < 1.0f);
    if (std::abs(a.coverage[i] - b.coverage[i]) > 1e-4f) ++d.coverage_mismatch;
    double m = 0.0;
    for (int c = 0; c < 3; ++c) m = std::max(m, static_cast<double>(std::abs(a.pixels[i][c] - b.pixels[i][c])));
    if (!std::isfinite(a.pixels[i].x + a.pixels[i].y + a.pixels[i].z)) m = 1e30;
    if (edge) {
      d.max_silhouette = std::max(d.max_silhouette, m);
      ++d.silhouette;
      continue;
    }
    for (int c = 0; c < 3; ++c) sum += std::abs(a.pixels[i][c] - b.pixels[i][c]);
    d.max = std::max(d.max, m);
    ++d.pixels;
  }
  d.mean = d.pixels ? sum / (3.0 * static_cast<double>(d.pixels)) : 0.0;
  return d;
}

inline std::ostream& operator<<(std::ostream& o, const FrameDiff& d) {
  return o << "mean " << d.mean << " max " << d.max << " over " << d.pixels << " px; silhouette max "
           << d.max_silhouette << " over " << d.silhouette << " px; coverage mismatches " << d.coverage_mismatch;
}

}  // namespace lightslab::test
