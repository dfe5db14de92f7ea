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

template <class Refr, class Refl, class Env, class Model>
GlResult render_gl(const Refr& refr, const Refl* refl, const Env& env, const Env* glossy,
                   const ls::PinholeCamera& camera, Model model, unsigned repeat, const Highlights* highlights) {
  const ls::gl::Context ctx = ls::gl::Context::headless();
  ls::gl::TwoPassRenderer<Refr, Refl, Env> renderer(ctx, refr, refl, env);
  if constexpr (Env::rank == 2 || requires { env.atlas(); })  // a map, or an Illumination's (its own slabs)
    if (glossy) renderer.set_reflection_environment(glossy);
  if (highlights)
    highlights->visit([&](const auto& surface, auto lobe) {
      renderer.set_highlights(&surface, highlights->lights, lobe, highlights->ior);
    });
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

template <class Refr, class Refl, class Env, class Model>
GlResult render_gl(const Refr&, const Refl*, const Env&, const Env*, const ls::PinholeCamera&, Model, unsigned,
                   const Highlights*) {
  require_gl();
  return {};
}
#endif

void require_gl() {
  if (!have_gl())
    throw ls::Error("--backend gl: this lightslab was built without the GL backend (lightslab::gl needs OpenGL, EGL "
                    "and libepoxy: Debian libgl-dev libegl-dev libepoxy-dev)");
}

// The instantiations lightslab.cpp uses.
#define LIGHTSLAB_TOOL_GL_MODELS(Refr, Refl, Env)                                                                \
  template GlResult render_gl(const Refr&, const Refl*, const Env&, const Env*, const ls::PinholeCamera&,        \
                              ls::shading::Refract, unsigned, const Highlights*);                                \
  template GlResult render_gl(const Refr&, const Refl*, const Env&, const Env*, const ls::PinholeCamera&,        \
                              ls::shading::Mirror, unsigned, const Highlights*);                                 \
  template GlResult render_gl(const Refr&, const Refl*, const Env&, const Env*, const ls::PinholeCamera&,        \
                              ls::shading::Fresnel, unsigned, const Highlights*);
#define LIGHTSLAB_TOOL_GL_STORAGES(Refr, Env)                 \
  LIGHTSLAB_TOOL_GL_MODELS(Refr, GlReflSet, Env)              \
  LIGHTSLAB_TOOL_GL_MODELS(Vq##Refr, GlVqReflSet, Env)        \
  LIGHTSLAB_TOOL_GL_MODELS(ls::PerChannel<Refr>, GlReflSet, Env)

using DirSet = ls::SlabSet<ls::Covered<ls::Direction3<ls::Half>>>;
using CoordSet = ls::SlabSet<ls::Covered<ls::TexCoord2<ls::Half>>>;
using VqDirSet = ls::SlabSet<ls::Covered<ls::Direction3<ls::Half>>, ls::PaperVq>;
using VqCoordSet = ls::SlabSet<ls::Covered<ls::TexCoord2<ls::Half>>, ls::PaperVq>;
LIGHTSLAB_TOOL_GL_STORAGES(DirSet, ls::EnvironmentMap<ls::LatLong>)
LIGHTSLAB_TOOL_GL_STORAGES(CoordSet, ls::EnvironmentMap<ls::LatLong>)
LIGHTSLAB_TOOL_GL_STORAGES(CoordSet, ls::EnvironmentMap<ls::SphereMap>)
LIGHTSLAB_TOOL_GL_STORAGES(CoordSet, ls::EnvironmentMap<ls::Parabolic>)
LIGHTSLAB_TOOL_GL_STORAGES(CoordSet, ls::EnvironmentMap<ls::DualParaboloid>)
LIGHTSLAB_TOOL_GL_STORAGES(CoordSet, ls::EnvironmentMap<ls::CubeMap>)
LIGHTSLAB_TOOL_GL_STORAGES(CoordSet, ls::EnvironmentMap<ls::Octahedral>)
template GlResult render_gl(const GlRay4Set&, const GlReflSet*, const GlIllum&, const GlIllum*,
                            const ls::PinholeCamera&, ls::shading::Refract, unsigned, const Highlights*);
template GlResult render_gl(const GlRay4Set&, const GlSurfaceReflection*, const GlIllum&, const GlIllum*,
                            const ls::PinholeCamera&, ls::shading::Mirror, unsigned, const Highlights*);
template GlResult render_gl(const GlRay4Set&, const GlSurfaceReflection*, const GlIllum&, const GlIllum*,
                            const ls::PinholeCamera&, ls::shading::Fresnel, unsigned, const Highlights*);

}  // namespace lightslab_tool
