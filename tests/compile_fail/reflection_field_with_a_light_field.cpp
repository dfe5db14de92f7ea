// EXPECT-ERROR: the reflection must be a SurfaceReflection
// The Fresnel model of Ray4 codes into an illumination light field needs the reflected rays, and a
// Reflection field holds only directions: TwoPassRenderer::render refuses it, and the diagnostic
// says what to use. The positive twin reflects through a SurfaceReflection of a surface field and
// must compile.
#include <lightslab/field/illumination.hpp>
#include <lightslab/lightslab.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/render/two_pass.hpp>

namespace ls = lightslab;
using Env = ls::LightField<ls::Rgb<float>, ls::LatLong>;
using Illum = ls::Illumination<ls::Rgb<float>, Env>;
using Ray4Field = ls::LightField<ls::Covered<ls::Ray4<float>>, ls::TwoPlane>;
using SurfaceField = ls::LightField<ls::Covered<ls::Surface<float>>, ls::TwoPlane>;
#ifdef LIGHTSLAB_POSITIVE_TWIN
using Reflection = ls::SurfaceReflection<SurfaceField>;
#else
using Reflection = ls::LightField<ls::Covered<ls::Reflection<float>>, ls::TwoPlane>;
#endif

void render(ls::TwoPassRenderer<Ray4Field, Reflection, Illum>& renderer, const ls::PinholeCamera& camera) {
  renderer.render(camera, ls::shading::Fresnel{});
}

int main() { return 0; }
