// SPDX-License-Identifier: MIT
// Shared by the GL tests: one headless context per test binary (llvmpipe here), skipped when no
// context can be made unless LIGHTSLAB_REQUIRE_GL=1 (scripts/test and CI set it).
// LIGHTSLAB_REQUIRE_GPU=1 (scripts/gpu-check sets it) also fails a context on a software renderer,
// so that a GPU machine's run cannot pass on llvmpipe unnoticed.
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

inline bool env_is_1(const char* name) {
  const char* v = std::getenv(name);
  return v && std::string(v) == "1";
}
inline bool gpu_required() { return env_is_1("LIGHTSLAB_REQUIRE_GPU"); }
inline bool gl_required() { return env_is_1("LIGHTSLAB_REQUIRE_GL") || gpu_required(); }

/// The test binary's context and why there is none.
struct SharedContext {
  std::optional<gl::Context> ctx;
  std::string error;
  bool tried = false;
};
inline SharedContext& shared_context_state() {
  static SharedContext s;
  return s;
}

/// Destroys the shared context when the tests are done, before main returns: a driver may tear
/// its EGL down in an exit handler, after which a static's destructor could not call EGL.
class SharedContextTeardown : public ::testing::Environment {
 public:
  void TearDown() override { shared_context_state().ctx.reset(); }
};
inline ::testing::Environment* const shared_context_teardown =
    ::testing::AddGlobalTestEnvironment(new SharedContextTeardown);

/// The test binary's context, made on first use; null (with the reason) when there is none.
inline gl::Context* shared_context(std::string* why = nullptr) {
  SharedContext& s = shared_context_state();
  if (!s.tried) {
    s.tried = true;
    try {
      s.ctx.emplace(gl::Context::headless());
      if (gpu_required() && s.ctx->software()) {
        s.error = "LIGHTSLAB_REQUIRE_GPU=1, but the context runs on a software renderer (" + s.ctx->renderer() +
                  ", EGL platform " + s.ctx->platform() + ")";
        s.ctx.reset();
      }
    } catch (const std::exception& e) {
      s.error = e.what();
    }
  }
  if (why) *why = s.error;
  if (s.ctx) s.ctx->make_current();
  return s.ctx ? &*s.ctx : nullptr;
}

#define LIGHTSLAB_GL_CONTEXT_OR_SKIP(ctx)                                                     \
  std::string gl_why_;                                                                        \
  ::lightslab::gl::Context* ctx = ::lightslab::test::shared_context(&gl_why_);                \
  if (!ctx) {                                                                                 \
    if (::lightslab::test::gl_required()) FAIL() << "LIGHTSLAB_REQUIRE_GL/GPU=1: " << gl_why_; \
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
