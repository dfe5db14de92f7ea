// SPDX-License-Identifier: MIT
// The lightslab demo, the library's main job end to end: a solid glass object (the shipped
// Stanford bunny, IOR 1.5; or the analytic sphere with --sphere) is baked once with Embree into the
// paper's geometry light fields over an automatically fitted slab: per ray, the outgoing
// direction with coverage (refraction), and the first-surface mirror direction with its Fresnel
// reflectance (reflection). A camera placed between the (s,t) samples is then rendered in two
// passes (pass 1: quadrilinear lookup of the codes; pass 2: environment lookups), as pure
// refraction and as the paper's Fresnel combination F * reflection + (1 - F) * refraction, and
// each image is measured against the direct Embree ray-traced reference of the same view.
//   demo [--small] [--sphere | --mesh FILE] [--env FILE.exr] [--out DIR] [--threads N] [--min-psnr DB]
#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/io/image.hpp>
#include <lightslab/io/mesh.hpp>
#include <lightslab/lightslab.hpp>
#include <lightslab/param/slab_fit.hpp>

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

// Bilinear lat-long lookup with wrap-around in u (a stand-in until the environment-map issue):
// +Y up, u = 0.5 + atan2(d.x, -d.z) / 2pi, v = acos(d.y) / pi, row 0 at the top.
struct LatLong {
  ls::Image img;
  glm::vec3 texel(int x, int y) const {
    x = (x % static_cast<int>(img.width) + static_cast<int>(img.width)) % static_cast<int>(img.width);
    y = std::clamp(y, 0, static_cast<int>(img.height) - 1);
    const float* p = img.pixel(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y));
    return img.channels >= 3 ? glm::vec3(p[0], p[1], p[2]) : glm::vec3(p[0]);
  }
  glm::vec3 operator()(const glm::vec3& d) const {
    const float u = 0.5f + std::atan2(d.x, -d.z) / (2.0f * 3.14159265f);
    const float v = std::acos(std::clamp(d.y, -1.0f, 1.0f)) / 3.14159265f;
    const float x = u * static_cast<float>(img.width) - 0.5f, y = v * static_cast<float>(img.height) - 0.5f;
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
    return glm::mix(glm::mix(texel(x0, y0), texel(x0 + 1, y0), fx), glm::mix(texel(x0, y0 + 1), texel(x0 + 1, y0 + 1), fx), fy);
  }
};

float srgb(float x) {
  x = std::clamp(x, 0.0f, 1.0f);
  return x <= 0.0031308f ? 12.92f * x : 1.055f * std::pow(x, 1.0f / 2.4f) - 0.055f;
}

double median_ms(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <class F>
double time_ms(int repeats, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    const auto a = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
  }
  return median_ms(t);
}

struct Error {
  double psnr, max, rel_rmse;
};

// PSNR and max error on what the PNG shows (sRGB of clamped radiance), relative RMSE in linear radiance.
Error measure(const std::vector<glm::vec3>& frame, const std::vector<glm::vec3>& reference) {
  double se = 0.0, se_lin = 0.0, ref2 = 0.0, max_err = 0.0;
  for (std::size_t i = 0; i < frame.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const double d = srgb(frame[i][c]) - srgb(reference[i][c]);
      se += d * d;
      max_err = std::max(max_err, std::abs(d));
      se_lin += (frame[i][c] - reference[i][c]) * double(frame[i][c] - reference[i][c]);
      ref2 += reference[i][c] * double(reference[i][c]);
    }
  const double mse = se / (3.0 * static_cast<double>(frame.size()));
  return {10.0 * std::log10(1.0 / std::max(mse, 1e-20)), max_err, std::sqrt(se_lin / std::max(ref2, 1e-30))};
}

ls::Image to_image(const std::vector<glm::vec3>& px, std::uint32_t w, std::uint32_t h, bool display) {
  ls::Image img(w, h, 3);
  for (std::size_t i = 0; i < px.size(); ++i)
    for (int c = 0; c < 3; ++c) img.pixels[i * 3 + c] = display ? srgb(px[i][c]) : px[i][c];
  return img;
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
  const std::uint32_t st_res = small ? 12 : 32, uv_res = small ? 64 : 192, image = small ? 192 : 512;
  const ls::Parallel exec{.threads = threads};
  const LatLong env{ls::read_image(env_path)};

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

  // Bake: the default automatic slab (viewers on +Z within 35 degrees), both codes.
  const ls::TwoPlane slab = ls::fit_slab(bound, {0, 0, 1}, ls::default_slab_half_angle, {st_res, st_res}, {uv_res, uv_res});
  ls::BakeOptions bake_options;
  bake_options.exec = exec;
  auto refraction = ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slab, bake_options);
  // The reflection part needs only the first surface: a tracer that stops there.
  ls::Tracer first_surface(scene, {.max_interactions = 1});
  auto reflection = ls::bake<ls::Covered<ls::Reflection<ls::Half>>>(first_surface, slab, bake_options);
  const auto& refr_field = refraction.slabs[0];
  const auto& refl_field = reflection.slabs[0];

  // A camera whose eye lies between (s,t) samples, so every pixel interpolates in all four dimensions.
  const ls::PinholeCamera camera({0.137f, 0.213f, 3.6f}, {0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, 36.0f, image, image);
  const std::vector<ls::Ray> rays = camera.generate();
  const std::size_t n = rays.size();
  std::vector<glm::vec3> frame(n), fresnel_frame(n);
  std::vector<ls::CoveredValue<glm::vec3>> codes(n);
  std::vector<ls::CoveredValue<ls::ReflectionValue>> refl_codes(n);
  std::vector<ls::QueryStatus> status(n);

  // Rays outside the slab cannot meet the object (the slab covers its bounding sphere for these
  // views): they see the environment directly. A zero direction (a path that never got out) is dark.
  auto shade = [&](const glm::vec3& d) { return glm::dot(d, d) > 0.0f ? env(d) : glm::vec3(0.0f); };
  auto pass1 = [&] {
    refr_field.lookup(std::span<const ls::Ray>(rays), std::span(codes), std::span(status), ls::Linear{}, exec);
  };
  auto render = [&] {
    pass1();
    ls::parallel_for(exec, n, 4096, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        const float c = status[i] == ls::QueryStatus::ok ? codes[i].coverage : 0.0f;
        const glm::vec3 background = env(rays[i].direction);
        frame[i] = c > 0.0f ? c * shade(codes[i].value) + (1.0f - c) * background : background;
      }
    });
  };
  auto render_fresnel = [&] {
    pass1();
    refl_field.lookup(std::span<const ls::Ray>(rays), std::span(refl_codes), {}, ls::Linear{}, exec);
    ls::parallel_for(exec, n, 4096, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        const float c = status[i] == ls::QueryStatus::ok ? codes[i].coverage : 0.0f;
        const glm::vec3 background = env(rays[i].direction);
        if (!(c > 0.0f)) {
          fresnel_frame[i] = background;
          continue;
        }
        const float F = refl_codes[i].value.fresnel;
        const glm::vec3 L = ls::shading::combine(ls::shading::Fresnel{}, F, shade(refl_codes[i].value.direction),
                                                 shade(codes[i].value));
        fresnel_frame[i] = c * L + (1.0f - c) * background;
      }
    });
  };
  const int repeats = small ? 3 : 7;
  ls::ReferenceImage reference, reference_fresnel;
  const double trace_ms = time_ms(small ? 1 : 3, [&] {
    reference = ls::render_reference(scene, camera, env, ls::shading::Refract{}, trace_options, exec);
  });
  const double trace_fresnel_ms = time_ms(small ? 1 : 3, [&] {
    reference_fresnel = ls::render_reference(scene, camera, env, ls::shading::Fresnel{}, trace_options, exec);
  });
  const double frame_ms = time_ms(repeats, render);
  const double fresnel_ms = time_ms(repeats, render_fresnel);
  const double pass1_ms = time_ms(repeats, pass1);
  std::size_t in_slab = 0;
  for (auto s : status) in_slab += s == ls::QueryStatus::ok;

  std::filesystem::create_directories(out_dir);
  const auto png = out_dir / "lightslab-demo.png", exr = out_dir / "lightslab-demo.exr",
             fresnel_png = out_dir / "lightslab-demo-fresnel.png", reference_png = out_dir / "lightslab-demo-reference.png",
             reference_fresnel_png = out_dir / "lightslab-demo-reference-fresnel.png";
  ls::write_image(png, to_image(frame, image, image, true));
  ls::write_image(exr, to_image(frame, image, image, false));
  ls::write_image(fresnel_png, to_image(fresnel_frame, image, image, true));
  ls::write_image(reference_png, to_image(reference.pixels, image, image, true));
  ls::write_image(reference_fresnel_png, to_image(reference_fresnel.pixels, image, image, true));

  const Error err = measure(frame, reference.pixels), fresnel_err = measure(fresnel_frame, reference_fresnel.pixels);
  const auto& bs = refraction.stats;
  std::printf("lightslab demo: solid glass %s (IOR 1.5, up to %u interactions) in %s, %u x %u frame\n", object.c_str(),
              trace_options.max_interactions, env_path.filename().string().c_str(), image, image);
  std::printf("  bake: slab %u x %u (s,t) x %u x %u (u,v), %llu lines, %.2f M segments/s, %.2f s (refraction) + %.2f s "
              "(reflection); %llu leaks, %llu at the bounce limit\n",
              st_res, st_res, uv_res, uv_res, static_cast<unsigned long long>(bs.lines), bs.segments_per_second() * 1e-6,
              bs.seconds, reflection.stats.seconds, static_cast<unsigned long long>(bs.leaks),
              static_cast<unsigned long long>(bs.bounce_limit));
  std::printf("  camera between (s,t) samples; %zu of %zu rays inside the slab; %u threads\n", in_slab, n,
              threads ? threads : ls::hardware_threads());
  std::printf("  %-40s %9s %10s %9s %9s %8s %9s\n", "technique", "MiB", "frame ms", "speed-up", "PSNR dB", "max", "rel RMSE");
  std::printf("  %-40s %9s %10.2f %9s %9s %8s %9s\n", "direct Embree trace, refraction (ref.)", "-", trace_ms, "1", "-", "-", "-");
  std::printf("  %-40s %9.1f %10.2f %8.1fx %9.2f %8.3f %9.4f\n", "geometry field, refraction",
              refr_field.size_bytes() / 1048576.0, frame_ms, trace_ms / frame_ms, err.psnr, err.max, err.rel_rmse);
  std::printf("  %-40s %9s %10.2f %9s %9s %8s %9s\n", "direct Embree trace, Fresnel (ref.)", "-", trace_fresnel_ms, "1", "-", "-", "-");
  std::printf("  %-40s %9.1f %10.2f %8.1fx %9.2f %8.3f %9.4f\n", "geometry fields, Fresnel combination",
              (refr_field.size_bytes() + refl_field.size_bytes()) / 1048576.0, fresnel_ms, trace_fresnel_ms / fresnel_ms,
              fresnel_err.psnr, fresnel_err.max, fresnel_err.rel_rmse);
  std::printf("  pass 1 alone (quadrilinear lookup of the refraction codes): %.3f ms\n", pass1_ms);
  std::printf("  (frame ms: medians, including the demo's scalar lat-long lookups; PSNR and max on sRGB of clamped\n"
              "   radiance, relative RMSE on linear radiance)\n");
  std::printf("  wrote %s, %s, %s, %s, %s\n", png.string().c_str(), exr.string().c_str(), fresnel_png.string().c_str(),
              reference_png.string().c_str(), reference_fresnel_png.string().c_str());
  if (err.psnr < min_psnr || fresnel_err.psnr < min_psnr) {
    std::fprintf(stderr, "demo: PSNR %.2f / %.2f dB is below the required %.2f dB\n", err.psnr, fresnel_err.psnr, min_psnr);
    return 2;
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "demo: %s\n", e.what());
  return 1;
}
