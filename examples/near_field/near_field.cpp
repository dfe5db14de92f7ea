// SPDX-License-Identifier: MIT
// Near-field illumination (the paper's section 4.1): a solid glass object (the analytic sphere,
// IOR 1.5, a lens that shows parallax plainly; or a mesh with --mesh, e.g. the shipped bunny)
// stands on a tiled floor right in front of a
// brick wall, with a second wall at its side; light comes from a directional light, ambient light
// and, through the open sides, the lat-long environment map.
//
// An environment map assumes the surroundings infinitely far away. Seen from the object's centre
// (capture_environment) it is exact for rays from there and wrong, by parallax, for the rays that
// leave the object elsewhere. The paper's answer: the surroundings as a radiance light field (six
// slabs of a box around the object, captured with Embree, bake/capture.hpp), and the geometry
// field stores each outgoing ray as 4D coordinates in it (Ray4 codes in a SlabAtlas), so pass 2
// is a 4D lookup.
//
// Three images of one camera: the environment map's illumination, the light field's, and the
// direct Embree reference tracing the object in the same surroundings. It prints the PSNR of each
// against the reference (on the whole frame and on the object's pixels), with frame times and
// memory, and writes the three side by side. Then it relights the light-field frame (a third
// field of first-surface normals and distances; highlights of a point and a directional light)
// and measures it against the reference relit alike.
//   near_field [--small] [--sphere (the default) | --mesh FILE] [--env FILE.exr] [--wall FILE] [--floor FILE]
//              [--geometry-res S,U] [--illumination-res S,U] [--out DIR] [--threads N]
//              [--min-psnr DB] [--min-gap DB]
// (--geometry-res: the view slab's (s,t) and (u,v) resolutions, default 16,192; --illumination-res:
// each of the six illumination slabs', default 28,40; --small: 8,64 and 16,24 and a 160 x 160 frame.)
#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/capture.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/bake/surroundings.hpp>
#include <lightslab/field/illumination.hpp>
#include <lightslab/io/environment.hpp>
#include <lightslab/io/image.hpp>
#include <lightslab/io/mesh.hpp>
#include <lightslab/lightslab.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/relight.hpp>
#include <lightslab/render/two_pass.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

namespace ls = lightslab;
using Clock = std::chrono::steady_clock;
using Env = ls::EnvironmentMap<ls::LatLong>;

namespace {

template <class F>
double median_ms(int repeats, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    const auto a = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

int main(int argc, char** argv) try {
  const std::filesystem::path data(LIGHTSLAB_EXAMPLE_DATA);
  bool small = false, use_sphere = true;
  std::filesystem::path env_path = data / "sunset.exr", mesh_path = data / "bunny.obj", wall_path = data / "bricks.png",
                        floor_path = data / "tiles.png", out_dir = ".";
  unsigned threads = 0;
  double min_psnr = 0.0, min_gap = -1e9;
  std::string geo_flag, ill_flag;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw ls::Error("near_field: " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--small") small = true;
    else if (a == "--sphere") use_sphere = true;
    else if (a == "--mesh") {
      mesh_path = value();
      use_sphere = false;
    }
    else if (a == "--env") env_path = value();
    else if (a == "--wall") wall_path = value();
    else if (a == "--floor") floor_path = value();
    else if (a == "--out") out_dir = value();
    else if (a == "--geometry-res") geo_flag = value();
    else if (a == "--illumination-res") ill_flag = value();
    else if (a == "--threads") threads = static_cast<unsigned>(std::stoul(value()));
    else if (a == "--min-psnr") min_psnr = std::stod(value());
    else if (a == "--min-gap") min_gap = std::stod(value());
    else if (a == "--help" || a == "-h") {
      std::printf("usage: near_field [--small] [--sphere | --mesh FILE] [--env FILE.exr] [--wall FILE] [--floor FILE]\n"
                  "                  [--geometry-res S,U] [--illumination-res S,U] [--out DIR] [--threads N] [--min-psnr DB] [--min-gap DB]\n");
      return 0;
    } else throw ls::Error("near_field: unknown argument '" + a + "' (try --help)");
  }
  const ls::Parallel exec{.threads = threads};
  const std::uint32_t image = small ? 160 : 512;
  std::uint32_t geo_st = small ? 8 : 16, geo_uv = small ? 64 : 192;
  std::uint32_t ill_st = small ? 16 : 28, ill_uv = small ? 24 : 40;
  for (const auto& [flag, st, uv] : {std::tuple{&geo_flag, &geo_st, &geo_uv}, std::tuple{&ill_flag, &ill_st, &ill_uv}})
    if (!flag->empty() && std::sscanf(flag->c_str(), "%u,%u", st, uv) != 2)
      throw ls::Error("near_field: expected S,U (the (s,t) and (u,v) resolutions), got '" + *flag + "'");
  const int repeats = small ? 3 : 7;

  // The object, scaled to a unit bounding sphere at the origin.
  ls::Scene scene;
  std::string object = "analytic sphere";
  if (use_sphere) {
    scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  } else {
    ls::TriangleMesh mesh = ls::load_mesh(mesh_path);
    if (!mesh.has_normals()) mesh.compute_vertex_normals();
    object = mesh_path.filename().string() + " (" + std::to_string(mesh.triangle_count()) + " triangles)";
    const ls::Bounds3 b = mesh.bounds();
    const float s = 1.0f / b.radius();
    glm::mat4 m(s);
    m[3] = glm::vec4(-s * b.center(), 1.0f);
    scene.add(std::move(mesh), ls::Material::glass(1.5f), m);
  }
  const ls::TraceOptions trace_options{.max_interactions = 8};
  const ls::Tracer tracer(scene, trace_options);
  const ls::Sphere bound{scene.bounds().center(), scene.bounds().radius()};
  // The free volume: the object's bound and a little more. The surroundings stay outside it.
  const ls::Sphere volume{bound.center, bound.radius * 1.04f};

  // The surroundings: the floor just below the object's bound, the brick wall just behind it,
  // a side wall to its left; open above, in front and to the right, where the map shows.
  const Env env = ls::load_environment(env_path);
  const auto sky = [&](const glm::vec3& d) { return env.lookup(d).value; };
  ls::Surroundings room;
  const auto bricks = std::make_shared<ls::Texture>(ls::read_texture(wall_path));
  const auto tiles = std::make_shared<ls::Texture>(ls::read_texture(floor_path));
  const float y0 = bound.center.y - volume.radius - 0.01f, z0 = bound.center.z - volume.radius - 0.25f,
              x0 = bound.center.x - volume.radius - 0.5f;
  room.add_quad({-4.0f, y0, z0}, {8.0f, 0.0f, 0.0f}, {0.0f, 4.0f, 0.0f}, ls::Diffuse{bricks, glm::vec3(1.0f), {2.0f, 1.0f}},
                "brick wall");
  room.add_quad({-4.0f, y0, 5.0f}, {8.0f, 0.0f, 0.0f}, {0.0f, 0.0f, z0 - 5.0f}, ls::Diffuse{tiles, glm::vec3(1.0f), {2.0f, 1.25f}},
                "floor");
  room.add_quad({x0, y0, 3.0f}, {0.0f, 0.0f, z0 - 3.0f}, {0.0f, 4.0f, 0.0f},
                ls::Diffuse{bricks, glm::vec3(0.8f, 0.85f, 1.0f), {1.0f, 1.0f}}, "side wall");
  room.add_light(ls::Light::directional({0.5f, 1.0f, 0.8f}, glm::vec3(1.1f, 1.0f, 0.9f)));
  room.set_ambient(glm::vec3(0.3f));
  room.commit();

  // The camera, in front and a little above, its eye between the (s,t) samples of the view slab.
  const glm::vec3 eye = bound.center + glm::vec3(0.35f, 0.45f, 3.9f);
  const ls::PinholeCamera camera(eye, bound.center + glm::vec3(0.0f, -0.1f, 0.0f), {0, 1, 0}, 40.0f, image, image);
  const ls::TwoPlane view = ls::fit_view_slab(bound, bound.center + glm::vec3(0.3f, 0.4f, 3.9f), 0.3f, {geo_st, geo_st},
                                              {geo_uv, geo_uv});
  ls::BakeOptions bake_options;
  bake_options.exec = exec;

  // (1) The environment map: the surroundings seen from the object's centre, and direction codes.
  auto t0 = Clock::now();
  const Env near_env = ls::capture_environment(room, bound.center, ls::LatLong(small ? 256 : 1024, small ? 128 : 512), sky, exec);
  const double env_capture_s = seconds_since(t0);
  auto dirs = ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, view, bake_options);
  // (2) The light field: six slabs around the volume, and Ray4 codes in their atlas; rays that
  // leave through no slab look the map up instead.
  const auto box = ls::fit_box_slabs(volume, {ill_st, ill_st}, {ill_uv, ill_uv});
  t0 = Clock::now();
  ls::Illumination<ls::Rgb<ls::Half>, Env> illum(
      ls::capture<ls::Rgb<ls::Half>>(room, std::vector<ls::TwoPlane>(box.begin(), box.end()), volume, sky,
                                     ls::CaptureOptions{exec, 1}),
      near_env);
  const double lf_capture_s = seconds_since(t0);
  illum.set_free_volume(volume);  // background rays that pass by the volume read the map
  auto rays4 = ls::bake(tracer, view, bake_options, ls::AtlasRay4Code<ls::Half>{illum.atlas()});
  const auto& dir_field = dirs.slabs[0];
  const auto& ray4_field = rays4.slabs[0];
  using DirField = std::decay_t<decltype(dir_field)>;
  using Ray4Field = std::decay_t<decltype(ray4_field)>;
  using Refl = ls::LightField<ls::Covered<ls::Reflection<ls::Half>>, ls::TwoPlane>;
  std::size_t fallback = 0, covered = 0;
  using tr4 = ls::sample_traits<ls::Covered<ls::Ray4<ls::Half>>>;
  for (std::size_t i = 0; i < ray4_field.size(); ++i) {
    const auto v = tr4::decode(tr4::load(ray4_field.storage().data()[i]));
    if (!(v.coverage > 0.0f)) continue;
    ++covered;
    fallback += illum.atlas().band_of(v.value) == illum.atlas().fallback_band();
  }

  ls::TwoPassRenderer<DirField, Refl, Env> env_renderer(dir_field, nullptr, near_env);
  ls::TwoPassRenderer<Ray4Field, Refl, ls::Illumination<ls::Rgb<ls::Half>, Env>> lf_renderer(ray4_field, nullptr, illum);
  const double env_ms = median_ms(repeats, [&] { env_renderer.render(camera, ls::shading::Refract{}, exec); });
  const double lf_ms = median_ms(repeats, [&] { lf_renderer.render(camera, ls::shading::Refract{}, exec); });
  const auto& ef = env_renderer.frame();
  const auto& lf = lf_renderer.frame();
  ls::ReferenceImage reference;
  const double ref_ms = median_ms(1, [&] {
    reference = ls::render_reference(scene, camera, ls::SurroundingsRadiance{&room, sky}, ls::shading::Refract{},
                                     trace_options, exec);
  });

  // The room around the object is drawn as a renderer draws the scene, by tracing it directly
  // (the light fields are for the object): each frame's own background (the map, or the light
  // field and the map) is exchanged for it, at silhouettes in proportion to 1 - coverage. So the
  // three images differ only in the object's pixels.
  const ls::SurroundingsRadiance traced{&room, sky};
  std::vector<glm::vec3> traced_bg(camera.pixel_count()), env_bg(camera.pixel_count()), lf_bg(camera.pixel_count());
  for (std::uint32_t y = 0; y < image; ++y)
    for (std::uint32_t x = 0; x < image; ++x) {
      const std::size_t i = std::size_t{y} * image + x;
      const ls::Ray r = camera.ray(x, y);
      traced_bg[i] = traced(r);
      env_bg[i] = near_env.lookup(r.direction).value;
      lf_bg[i] = illum.lookup(r).value;
    }
  // A frame's pixels with its own background (`own`) exchanged for the traced room.
  auto with_traced_background = [&](const ls::RenderedFrame& f, const std::vector<glm::vec3>& own) {
    std::vector<glm::vec3> p = f.pixels;
    for (std::size_t i = 0; i < p.size(); ++i) p[i] += (1.0f - f.coverage[i]) * (traced_bg[i] - own[i]);
    return p;
  };
  std::vector<glm::vec3> env_pixels = with_traced_background(ef, env_bg), lf_pixels = with_traced_background(lf, lf_bg);

  std::vector<char> object_mask(camera.pixel_count());
  std::size_t object_pixels = 0;
  for (std::size_t i = 0; i < object_mask.size(); ++i) {
    object_mask[i] = reference.coverage[i] >= 1.0f && ef.coverage[i] >= 1.0f && lf.coverage[i] >= 1.0f;
    object_pixels += object_mask[i];
  }
  const double env_all = ls::compare_images(env_pixels, reference.pixels, image, image).psnr_8bit,
               lf_all = ls::compare_images(lf_pixels, reference.pixels, image, image).psnr_8bit;
  const double env_obj = ls::psnr_8bit_masked(env_pixels, reference.pixels, object_mask),
               lf_obj = ls::psnr_8bit_masked(lf_pixels, reference.pixels, object_mask);
  const double env_own = ls::compare_images(ef.pixels, reference.pixels, image, image).psnr_8bit,
               lf_own = ls::compare_images(lf.pixels, reference.pixels, image, image).psnr_8bit;

  std::filesystem::create_directories(out_dir);
  const auto env_png = out_dir / "near-field-envmap.png", lf_png = out_dir / "near-field-lightfield.png",
             ref_png = out_dir / "near-field-reference.png", three_png = out_dir / "near-field.png";
  ls::write_radiance(env_png, env_pixels, image, image);
  ls::write_radiance(lf_png, lf_pixels, image, image);
  ls::write_radiance(ref_png, reference.pixels, image, image);
  // environment map | light field | reference, side by side in sRGB
  auto write_three = [&](const std::filesystem::path& path, const std::vector<glm::vec3>& a,
                         const std::vector<glm::vec3>& b, const std::vector<glm::vec3>& c) {
    ls::Image three(3 * image, image, 3);
    for (std::uint32_t y = 0; y < image; ++y)
      for (std::uint32_t x = 0; x < image; ++x) {
        const std::size_t i = std::size_t{y} * image + x;
        for (int ch = 0; ch < 3; ++ch) {
          three.pixel(x, y)[ch] = static_cast<float>(ls::detail::srgb_encode(a[i][ch]));
          three.pixel(image + x, y)[ch] = static_cast<float>(ls::detail::srgb_encode(b[i][ch]));
          three.pixel(2 * image + x, y)[ch] = static_cast<float>(ls::detail::srgb_encode(c[i][ch]));
        }
      }
    ls::write_image(path, three);
  };
  write_three(three_png, env_pixels, lf_pixels, reference.pixels);

  const double mib = 1.0 / 1048576.0;
  std::printf("lightslab near_field: solid glass %s (IOR 1.5) before a brick wall on a tiled floor, %s through the "
              "open sides, %u x %u frame, %u threads\n",
              object.c_str(), env_path.filename().string().c_str(), image, image, threads ? threads : ls::hardware_threads());
  std::printf("  geometry fields: view slab %u x %u (s,t) x %u x %u (u,v); direction codes %.1f MiB, Ray4 codes %.1f MiB "
              "(%zu of %zu covered samples fell back to the map)\n",
              geo_st, geo_st, geo_uv, geo_uv, dir_field.size_bytes() * mib, ray4_field.size_bytes() * mib, fallback, covered);
  std::printf("  illumination: environment map %u x %u captured at the centre in %.2f s (%.1f MiB); light field 6 slabs "
              "x %u x %u x %u x %u captured in %.2f s (%.1f MiB)\n",
              near_env.param().width(), near_env.param().height(), env_capture_s, near_env.size_bytes() * mib, ill_st,
              ill_st, ill_uv, ill_uv, lf_capture_s, illum.size_bytes() * mib);
  std::printf("  %-34s %10s %10s %10s %14s %14s\n", "illumination", "frame ms", "pass 2 ms", "speed-up", "PSNR frame dB",
              "PSNR object dB");
  std::printf("  %-34s %10.2f %10s %10s %14s %14s\n", "direct Embree reference", ref_ms, "-", "1", "-", "-");
  std::printf("  %-34s %10.2f %10.2f %9.1fx %14.2f %14.2f\n", "environment map (direction codes)", env_ms, ef.pass2_ms,
              ref_ms / env_ms, env_all, env_obj);
  std::printf("  %-34s %10.2f %10.2f %9.1fx %14.2f %14.2f\n", "light field (Ray4 codes, 4D lookup)", lf_ms, lf.pass2_ms,
              ref_ms / lf_ms, lf_all, lf_obj);
  std::printf("  (%zu object pixels; %zu pixels blended as rays across slab seams; PSNR on 8-bit sRGB; frame ms medians;\n"
              "  the frames' background is the room traced directly; with their own background, the map seen from the\n"
              "  centre, or the light field where the ray passes the object's volume and the map elsewhere: %.2f and\n"
              "  %.2f dB)\n",
              object_pixels, lf.direction_blended, env_own, lf_own);
  std::printf("  wrote %s, %s, %s and %s (environment map | light field | reference)\n", env_png.string().c_str(),
              lf_png.string().c_str(), ref_png.string().c_str(), three_png.string().c_str());

  // Relighting (the paper's closing idea): the first surface's normal and distance in a third
  // field, and the highlight of a point light (GGX lobe) added on top of the light-field frame;
  // the reference gets the same highlight at its traced first hits. Lights change at run time.
  const ls::Tracer first_surface(scene, {.max_interactions = 1});
  const auto surface = ls::bake<ls::Covered<ls::Surface<ls::Half>>>(first_surface, view, bake_options);
  const std::vector<ls::LocalLight> lights{ls::LocalLight::point(bound.center + glm::vec3(1.6f, 2.2f, 2.4f), glm::vec3(14.0f)),
                                           ls::LocalLight::directional({-0.8f, 0.5f, 0.6f}, glm::vec3(0.8f, 0.9f, 1.0f))};
  ls::RenderedFrame relit = lf;
  relit.pixels = lf_pixels;
  const ls::CoverageTiles surface_tiles(surface.slabs[0], exec);  // once: the rays in its empty tiles are not looked up
  const double relight_ms = median_ms(repeats, [&] {
    relit.pixels = lf_pixels;
    ls::relight(relit, camera, surface.slabs[0], surface_tiles, lights, ls::lobe::Ggx{0.05f}, 1.5f, exec);
  });
  ls::ReferenceImage reference_relit = reference;
  ls::add_highlights(reference_relit, scene, camera, lights, ls::lobe::Ggx{0.05f}, 1.5f, exec);
  const double relit_obj = ls::psnr_8bit_masked(relit.pixels, reference_relit.pixels, object_mask);
  const auto relit_png = out_dir / "near-field-relit.png";
  ls::write_image(relit_png, ls::side_by_side(relit.pixels, reference_relit.pixels, image, image));
  std::printf("  relit (a point and a directional light, GGX alpha 0.05, surface field %.1f MiB): highlights %.2f ms,\n"
              "  PSNR object %.2f dB against the reference relit alike; wrote %s (light field | reference | 4x difference)\n",
              surface.slabs[0].size_bytes() * mib, relight_ms, relit_obj, relit_png.string().c_str());

  // Fresnel glass: the first-surface reflection as well. The map's frame reads it by direction
  // from a Reflection field; the light field's computes each pixel's reflected ray from the
  // surface field (its normal and hit point) and looks it up in the illumination light field, as
  // the refracted rays are: the reflections of the near walls and floor get their parallax too.
  const auto reflections = ls::bake<ls::Covered<ls::Reflection<ls::Half>>>(tracer, view, bake_options);
  using SurfaceField = std::decay_t<decltype(surface.slabs[0])>;
  const ls::SurfaceReflection<SurfaceField> by_surface(surface.slabs[0], 1.5f);
  ls::TwoPassRenderer<DirField, Refl, Env> env_fresnel(dir_field, &reflections.slabs[0], near_env);
  ls::TwoPassRenderer<Ray4Field, ls::SurfaceReflection<SurfaceField>, ls::Illumination<ls::Rgb<ls::Half>, Env>> lf_fresnel(
      ray4_field, &by_surface, illum);
  const double env_f_ms = median_ms(repeats, [&] { env_fresnel.render(camera, ls::shading::Fresnel{}, exec); });
  const double lf_f_ms = median_ms(repeats, [&] { lf_fresnel.render(camera, ls::shading::Fresnel{}, exec); });
  ls::ReferenceImage reference_fresnel;
  const double ref_f_ms = median_ms(1, [&] {
    reference_fresnel = ls::render_reference(scene, camera, traced, ls::shading::Fresnel{}, trace_options, exec);
  });
  const std::vector<glm::vec3> env_f_pixels = with_traced_background(env_fresnel.frame(), env_bg),
                               lf_f_pixels = with_traced_background(lf_fresnel.frame(), lf_bg);
  const double env_f_obj = ls::psnr_8bit_masked(env_f_pixels, reference_fresnel.pixels, object_mask),
               lf_f_obj = ls::psnr_8bit_masked(lf_f_pixels, reference_fresnel.pixels, object_mask);
  const auto fresnel_png = out_dir / "near-field-fresnel.png";
  write_three(fresnel_png, env_f_pixels, lf_f_pixels, reference_fresnel.pixels);
  std::printf("  Fresnel (the first-surface reflection too: the map's from a Reflection field, %.1f MiB; the light field's\n"
              "  from the surface field and the IOR):\n",
              reflections.slabs[0].size_bytes() * mib);
  std::printf("  %-34s %10s %10s %10s %14s\n", "illumination", "frame ms", "pass 2 ms", "speed-up", "PSNR object dB");
  std::printf("  %-34s %10.2f %10s %10s %14s\n", "direct Embree reference", ref_f_ms, "-", "1", "-");
  std::printf("  %-34s %10.2f %10.2f %9.1fx %14.2f\n", "map (reflection by direction)", env_f_ms,
              env_fresnel.frame().pass2_ms, ref_f_ms / env_f_ms, env_f_obj);
  std::printf("  %-34s %10.2f %10.2f %9.1fx %14.2f\n", "light field (reflection along rays)", lf_f_ms,
              lf_fresnel.frame().pass2_ms, ref_f_ms / lf_f_ms, lf_f_obj);
  std::printf("  wrote %s (environment map | light field | reference)\n", fresnel_png.string().c_str());

  if (lf_obj < min_psnr || lf_obj - env_obj < min_gap) {
    std::fprintf(stderr, "near_field: light field %.2f dB (needed %.2f), %.2f dB above the map (needed %.2f)\n", lf_obj,
                 min_psnr, lf_obj - env_obj, min_gap);
    return 2;
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "near_field: %s\n", e.what());
  return 1;
}
