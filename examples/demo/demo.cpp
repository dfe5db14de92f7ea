// SPDX-License-Identifier: MIT
// The lightslab demo, the library's main job end to end: a solid glass object (the shipped
// Stanford bunny, IOR 1.5; or the analytic sphere with --sphere) is baked once with Embree into the
// paper's geometry light fields over a view slab (the (s,t) plane through the viewing region): per ray, the outgoing
// direction with coverage (refraction), and the first-surface mirror direction with its Fresnel
// reflectance (reflection). A camera placed between the (s,t) samples is then rendered in two
// passes by lightslab::TwoPassRenderer (pass 1: quadrilinear lookup of the codes; pass 2: lookups
// in the lat-long environment map, seams filtered across), as pure
// refraction and as the paper's Fresnel combination F * reflection + (1 - F) * refraction, and
// each image is measured against the direct Embree ray-traced reference of the same view.
//   demo [--small] [--sphere | --mesh FILE] [--env FILE.exr] [--out DIR] [--threads N] [--min-psnr DB]
#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/io/environment.hpp>
#include <lightslab/io/image.hpp>
#include <lightslab/io/mesh.hpp>
#include <lightslab/lightslab.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/two_pass.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace ls = lightslab;
using Clock = std::chrono::steady_clock;

namespace {

double median_ms(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The median of `repeats` timed runs of f after one untimed run: steady state for both sides of
// every comparison (a first run pays for page faults on fresh buffers: a 512x512 image's cost
// about 8 ms here; the renderer keeps its frame, the reference renders into its image again).
template <class F>
double time_ms(int repeats, F&& f) {
  f();
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    const auto a = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
  }
  return median_ms(t);
}

struct Error {
  double psnr, max, ssim;
};

// PSNR (8-bit sRGB), max error (sRGB) and SSIM, by the library's metrics (render/metrics.hpp).
Error measure(const std::vector<glm::vec3>& frame, const std::vector<glm::vec3>& reference, std::uint32_t w,
              std::uint32_t h) {
  const ls::ImageMetrics m = ls::compare_images(frame, reference, w, h);
  // max_error is on linear values; the display error is what a viewer sees.
  double max_err = 0.0;
  for (std::size_t i = 0; i < frame.size(); ++i)
    for (int c = 0; c < 3; ++c)
      max_err = std::max(max_err, std::abs(ls::detail::srgb_encode(frame[i][c]) - ls::detail::srgb_encode(reference[i][c])));
  return {m.psnr_8bit, max_err, m.ssim};
}

}  // namespace

int main(int argc, char** argv) try {
  bool small = false, use_sphere = false;
  std::filesystem::path env_path = std::filesystem::path(LIGHTSLAB_EXAMPLE_DATA) / "studio.exr";
  std::filesystem::path mesh_path = std::filesystem::path(LIGHTSLAB_EXAMPLE_DATA) / "bunny.obj";
  std::filesystem::path out_dir = ".";
  unsigned threads = 0;
  double min_psnr = 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw ls::Error("demo: " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--small") small = true;
    else if (a == "--sphere") use_sphere = true;
    else if (a == "--mesh") mesh_path = value();
    else if (a == "--env") env_path = value();
    else if (a == "--out") out_dir = value();
    else if (a == "--threads") threads = static_cast<unsigned>(std::stoul(value()));
    else if (a == "--min-psnr") min_psnr = std::stod(value());
    else if (a == "--help" || a == "-h") {
      std::printf("usage: demo [--small] [--sphere | --mesh FILE] [--env FILE.exr] [--out DIR] [--threads N] [--min-psnr DB]\n");
      return 0;
    } else throw ls::Error("demo: unknown argument '" + a + "' (try --help)");
  }
  const std::uint32_t st_res = small ? 12 : 32, uv_res = small ? 64 : 256, image = small ? 192 : 512;
  const ls::Parallel exec{.threads = threads};
  const ls::EnvironmentMap<ls::LatLong> env = ls::load_environment(env_path);
  const auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };  // for the reference

  // The object, normalized to a unit bounding sphere at the origin.
  ls::Scene scene;
  std::string object = "analytic sphere";
  if (use_sphere) {
    scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
  } else {
    ls::TriangleMesh mesh = ls::load_mesh(mesh_path);
    if (!mesh.has_normals()) mesh.compute_vertex_normals();  // a curved object: smooth shading normals
    object = mesh_path.filename().string() + " (" + std::to_string(mesh.triangle_count()) + " triangles)";
    const ls::Bounds3 b = mesh.bounds();
    const float s = 1.0f / b.radius();
    glm::mat4 m(s);
    m[3] = glm::vec4(-s * b.center(), 1.0f);
    scene.add(std::move(mesh), ls::Material::glass(1.5f), m);
  }
  const ls::TraceOptions trace_options{.max_interactions = 8};
  ls::Tracer tracer(scene, trace_options);
  const ls::Sphere bound{scene.bounds().center(), scene.bounds().radius()};

  // Bake over a view slab (the paper's and the Lumigraph's placement): the (s,t) plane is a square
  // of eye positions, 0.6 wide at distance 3.6 in front of the object, the (u,v) plane through the
  // object (param/slab_fit.hpp: fit_view_slab; at equal size it beats the all-round fit_slab by
  // 3 dB, bench/results/slab_accuracy.txt). Both codes.
  const ls::TwoPlane slab = ls::fit_view_slab(bound, bound.center + glm::vec3(0.0f, 0.0f, 3.6f), 0.3f, {st_res, st_res},
                                              {uv_res, uv_res});
  ls::BakeOptions bake_options;
  bake_options.exec = exec;
  auto refraction = ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slab, bake_options);
  // The reflection part needs only the first surface: a tracer that stops there.
  ls::Tracer first_surface(scene, {.max_interactions = 1});
  auto reflection = ls::bake<ls::Covered<ls::Reflection<ls::Half>>>(first_surface, slab, bake_options);
  const auto& refr_field = refraction.slabs[0];
  const auto& refl_field = reflection.slabs[0];

  // A camera whose eye lies in the region, between (s,t) samples (at grid position 23.25, 25.83
  // of 32; 8.25, 9.17 of 12), so every pixel interpolates in all four dimensions.
  const ls::PinholeCamera camera(bound.center + glm::vec3(0.15f, 0.2f, 3.6f), bound.center, {0.0f, 1.0f, 0.0f}, 36.0f,
                                 image, image);
  const std::size_t n = camera.pixel_count();
  using RefrField = std::decay_t<decltype(refr_field)>;
  using ReflField = std::decay_t<decltype(refl_field)>;
  ls::TwoPassRenderer<RefrField, ReflField, ls::EnvironmentMap<ls::LatLong>> renderer(refr_field, &refl_field, env);
  std::vector<glm::vec3> frame, fresnel_frame;
  double pass1_ms = 0.0, pass2_ms = 0.0;
  auto render = [&] {
    const auto& f = renderer.render(camera, ls::shading::Refract{}, exec);
    pass1_ms = f.pass1_ms;
    pass2_ms = f.pass2_ms;
  };
  auto render_fresnel = [&] { renderer.render(camera, ls::shading::Fresnel{}, exec); };
  // medians of about 60 ms of frames on each side (a shared machine's bursts move a short run)
  const int repeats = small ? 3 : 31, trace_repeats = small ? 1 : 5;
  ls::ReferenceImage reference, reference_fresnel;
  const double trace_ms = time_ms(trace_repeats, [&] {
    ls::render_reference_into(reference, scene, camera, env_fn, ls::shading::Refract{}, trace_options, exec);
  });
  const double trace_fresnel_ms = time_ms(trace_repeats, [&] {
    ls::render_reference_into(reference_fresnel, scene, camera, env_fn, ls::shading::Fresnel{}, trace_options, exec);
  });
  const double fresnel_ms = time_ms(repeats, render_fresnel);
  fresnel_frame = renderer.frame().pixels;
  // A plain batch lookup of every camera ray, on rays generated once: what pass 1 would cost
  // without skipping the rays outside the slab and the empty tiles (render/coverage_tiles.hpp).
  const std::vector<ls::Ray> rays = camera.generate();
  std::vector<ls::CoveredValue<glm::vec3>> codes(n);
  const double lookup_ms = time_ms(repeats, [&] {
    refr_field.lookup(std::span<const ls::Ray>(rays), std::span(codes), {}, ls::Linear{}, exec);
  });
  const double frame_ms = time_ms(repeats, render);
  frame = renderer.frame().pixels;
  // The same field with hard silhouettes (coverage cut at 0.5, as the one-ray reference's edge).
  ls::TwoPassRenderer<RefrField, ReflField, ls::EnvironmentMap<ls::LatLong>, ls::blend::Detect, ls::silhouette::Hard>
      hard_renderer(refr_field, &refl_field, env);
  const double hard_ms = time_ms(repeats, [&] { hard_renderer.render(camera, ls::shading::Refract{}, exec); });
  const std::vector<glm::vec3> hard_frame = hard_renderer.frame().pixels;
  // The paper's codes: lat-long coordinates instead of directions (pass 2 is a texture read).
  auto coords = ls::bake(tracer, slab, bake_options, ls::EnvCoordCode<ls::Half, ls::LatLong>{env.param()});
  using CoordField = std::decay_t<decltype(coords.slabs[0])>;
  ls::TwoPassRenderer<CoordField, ReflField, ls::EnvironmentMap<ls::LatLong>> coord_renderer(coords.slabs[0], nullptr, env);
  const double coord_ms = time_ms(repeats, [&] { coord_renderer.render(camera, ls::shading::Refract{}, exec); });
  const std::vector<glm::vec3> coord_frame = coord_renderer.frame().pixels;
  const double coord_pass1 = coord_renderer.frame().pass1_ms, coord_pass2 = coord_renderer.frame().pass2_ms;
  std::size_t in_slab = 0;
  for (float c : renderer.frame().coverage) in_slab += c > 0.0f;

  std::filesystem::create_directories(out_dir);
  const auto png = out_dir / "lightslab-demo.png", exr = out_dir / "lightslab-demo.exr",
             fresnel_png = out_dir / "lightslab-demo-fresnel.png", reference_png = out_dir / "lightslab-demo-reference.png",
             reference_fresnel_png = out_dir / "lightslab-demo-reference-fresnel.png",
             compare_png = out_dir / "lightslab-demo-compare.png";
  ls::write_radiance(png, frame, image, image);
  ls::write_radiance(exr, frame, image, image);
  ls::write_radiance(fresnel_png, fresnel_frame, image, image);
  ls::write_radiance(reference_png, reference.pixels, image, image);
  ls::write_radiance(reference_fresnel_png, reference_fresnel.pixels, image, image);
  ls::write_image(compare_png, ls::side_by_side(fresnel_frame, reference_fresnel.pixels, image, image));

  const Error err = measure(frame, reference.pixels, image, image),
              fresnel_err = measure(fresnel_frame, reference_fresnel.pixels, image, image);
  const auto& bs = refraction.stats;
  std::printf("lightslab demo: solid glass %s (IOR 1.5, up to %u interactions) in %s, %u x %u frame\n", object.c_str(),
              trace_options.max_interactions, env_path.filename().string().c_str(), image, image);
  std::printf("  bake: slab %u x %u (s,t) x %u x %u (u,v), %llu lines, %.2f M segments/s, %.2f s (refraction) + %.2f s "
              "(reflection); %llu leaks, %llu at the bounce limit\n",
              st_res, st_res, uv_res, uv_res, static_cast<unsigned long long>(bs.lines), bs.segments_per_second() * 1e-6,
              bs.seconds, reflection.stats.seconds, static_cast<unsigned long long>(bs.leaks),
              static_cast<unsigned long long>(bs.bounce_limit));
  std::printf("  camera between (s,t) samples; %zu of %zu pixels cover the object; %u threads\n", in_slab, n,
              threads ? threads : ls::hardware_threads());
  std::printf("  %-40s %9s %10s %9s %9s %8s %9s\n", "technique", "MiB", "frame ms", "speed-up", "PSNR dB", "max", "SSIM");
  std::printf("  %-40s %9s %10.2f %9s %9s %8s %9s\n", "direct Embree trace, refraction (ref.)", "-", trace_ms, "1", "-", "-", "-");
  std::printf("  %-40s %9.1f %10.2f %8.1fx %9.2f %8.3f %9.4f\n", "geometry field, refraction",
              refr_field.size_bytes() / 1048576.0, frame_ms, trace_ms / frame_ms, err.psnr, err.max, err.ssim);
  const Error hard_err = measure(hard_frame, reference.pixels, image, image),
              coord_err = measure(coord_frame, reference.pixels, image, image);
  std::printf("  %-40s %9.1f %10.2f %8.1fx %9.2f %8.3f %9.4f\n", "  the same, hard silhouettes",
              refr_field.size_bytes() / 1048576.0, hard_ms, trace_ms / hard_ms, hard_err.psnr, hard_err.max, hard_err.ssim);
  std::printf("  %-40s %9.1f %10.2f %8.1fx %9.2f %8.3f %9.4f\n", "  lat-long coordinate codes",
              coords.slabs[0].size_bytes() / 1048576.0, coord_ms, trace_ms / coord_ms, coord_err.psnr, coord_err.max,
              coord_err.ssim);
  std::printf("  %-40s %9s %10.2f %9s %9s %8s %9s\n", "direct Embree trace, Fresnel (ref.)", "-", trace_fresnel_ms, "1", "-", "-", "-");
  std::printf("  %-40s %9.1f %10.2f %8.1fx %9.2f %8.3f %9.4f\n", "geometry fields, Fresnel combination",
              (refr_field.size_bytes() + refl_field.size_bytes()) / 1048576.0, fresnel_ms, trace_fresnel_ms / fresnel_ms,
              fresnel_err.psnr, fresnel_err.max, fresnel_err.ssim);
  std::printf("  refraction frame: pass 1 (camera rays + quadrilinear lookups of the codes, empty tiles skipped) %.3f ms\n"
              "  (a plain lookup of every ray: %.3f ms), pass 2 (lat-long lookups, background and refraction) %.3f ms;\n"
              "  with coordinate codes pass 1 %.3f ms (%zu pixels blended as directions across a seam), pass 2 %.3f ms\n",
              pass1_ms, lookup_ms, pass2_ms, coord_pass1, coord_renderer.frame().direction_blended, coord_pass2);
  std::printf("  (frame ms: medians after an untimed run; PSNR on the 8-bit sRGB image, max on sRGB of clamped radiance, SSIM on 8-bit luma)\n");
  std::printf("  wrote %s, %s, %s, %s, %s and %s (Fresnel: light field | reference | 4x difference)\n",
              png.string().c_str(), exr.string().c_str(), fresnel_png.string().c_str(), reference_png.string().c_str(),
              reference_fresnel_png.string().c_str(), compare_png.string().c_str());

  // The same baked fields in every shipped HDRI: the environment is exchanged at run time.
  std::printf("  the same fields in each shipped environment (Fresnel combination, no re-bake):\n");
  std::printf("  %-12s %12s %12s %9s %9s\n", "environment", "field ms", "trace ms", "speed-up", "PSNR dB");
  for (const char* name : {"studio.exr", "city.exr", "sunset.exr"}) {
    const auto path = std::filesystem::path(LIGHTSLAB_EXAMPLE_DATA) / name;
    const ls::EnvironmentMap<ls::LatLong> other = ls::load_environment(path);
    renderer.set_environment(other);
    const double ms = time_ms(repeats, render_fresnel);
    const std::vector<glm::vec3> img = renderer.frame().pixels;
    const auto other_fn = [&](const glm::vec3& d) { return other.lookup(d).value; };
    ls::ReferenceImage ref_img;
    const double ref_ms = time_ms(trace_repeats, [&] {
      ls::render_reference_into(ref_img, scene, camera, other_fn, ls::shading::Fresnel{}, trace_options, exec);
    });
    const Error e = measure(img, ref_img.pixels, image, image);
    const auto out = out_dir / ("lightslab-demo-" + std::filesystem::path(name).stem().string() + ".png");
    ls::write_image(out, ls::side_by_side(img, ref_img.pixels, image, image));
    std::printf("  %-12s %12.2f %12.2f %8.1fx %9.2f   %s\n", name, ms, ref_ms, ref_ms / ms, e.psnr, out.string().c_str());
  }
  renderer.set_environment(env);

  if (err.psnr < min_psnr || fresnel_err.psnr < min_psnr || coord_err.psnr < min_psnr) {
    std::fprintf(stderr, "demo: PSNR %.2f / %.2f / %.2f dB is below the required %.2f dB\n", err.psnr, fresnel_err.psnr,
                 coord_err.psnr, min_psnr);
    return 2;
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "demo: %s\n", e.what());
  return 1;
}
