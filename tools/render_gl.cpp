// SPDX-License-Identifier: MIT
#include "render_gl.hpp"

#include <algorithm>
#include <chrono>
#include <vector>

#if LIGHTSLAB_TOOL_HAVE_GL
#include <lightslab/gl/context.hpp>
#include <lightslab/gl/renderer.hpp>
#endif
#include <lightslab/core/error.hpp>

namespace lightslab_tool {

#if LIGHTSLAB_TOOL_HAVE_GL
bool have_gl() { return true; }

template <class Refr, class Env, class Model>
GlResult render_gl(const Refr& refr, const GlReflSet* refl, const Env& env, const Env* glossy,
                   const ls::PinholeCamera& camera, Model model, unsigned repeat) {
  const ls::gl::Context ctx = ls::gl::Context::headless();
  ls::gl::TwoPassRenderer<Refr, GlReflSet, Env> renderer(ctx, refr, refl, env);
  if (glossy) renderer.set_reflection_environment(glossy);
  GlResult r;
  r.renderer = ctx.renderer();
  std::vector<double> t;
  for (unsigned i = 0; i < std::max(1u, repeat); ++i) {
    const auto a = std::chrono::steady_clock::now();
    renderer.render(camera, model);
    t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  r.frame_ms = t[t.size() / 2];
  r.frame = renderer.frame();
  return r;
}
#else
bool have_gl() { return false; }

template <class Refr, class Env, class Model>
GlResult render_gl(const Refr&, const GlReflSet*, const Env&, const Env*, const ls::PinholeCamera&, Model, unsigned) {
  throw ls::Error("--backend gl: this lightslab was built without the GL backend (lightslab::gl needs OpenGL, EGL "
                  "and libepoxy: Debian libgl-dev libegl-dev libepoxy-dev)");
}
#endif

// The instantiations lightslab.cpp uses.
#define LIGHTSLAB_TOOL_GL_MODELS(Refr, Env)                                                                         \
  template GlResult render_gl(const Refr&, const GlReflSet*, const Env&, const Env*, const ls::PinholeCamera&,      \
                              ls::shading::Refract, unsigned);                                                      \
  template GlResult render_gl(const Refr&, const GlReflSet*, const Env&, const Env*, const ls::PinholeCamera&,      \
                              ls::shading::Mirror, unsigned);                                                       \
  template GlResult render_gl(const Refr&, const GlReflSet*, const Env&, const Env*, const ls::PinholeCamera&,      \
                              ls::shading::Fresnel, unsigned);

using DirSet = ls::SlabSet<ls::Covered<ls::Direction3<ls::Half>>>;
using CoordSet = ls::SlabSet<ls::Covered<ls::TexCoord2<ls::Half>>>;
LIGHTSLAB_TOOL_GL_MODELS(DirSet, ls::EnvironmentMap<ls::LatLong>)
LIGHTSLAB_TOOL_GL_MODELS(CoordSet, ls::EnvironmentMap<ls::LatLong>)
LIGHTSLAB_TOOL_GL_MODELS(CoordSet, ls::EnvironmentMap<ls::SphereMap>)
LIGHTSLAB_TOOL_GL_MODELS(CoordSet, ls::EnvironmentMap<ls::Parabolic>)
LIGHTSLAB_TOOL_GL_MODELS(CoordSet, ls::EnvironmentMap<ls::DualParaboloid>)
LIGHTSLAB_TOOL_GL_MODELS(CoordSet, ls::EnvironmentMap<ls::CubeMap>)
LIGHTSLAB_TOOL_GL_MODELS(CoordSet, ls::EnvironmentMap<ls::Octahedral>)

}  // namespace lightslab_tool
