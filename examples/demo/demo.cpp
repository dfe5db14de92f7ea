// SPDX-License-Identifier: MIT
// The lightslab demo: a solid glass sphere (IOR 1.5) in an HDR environment, captured once as a
// radiance light field (LightField<Rgb<Half>, TwoPlane>, refracted radiance per ray) and rendered
// for a camera placed between the (s,t) samples by quadrilinear lookup; pixels whose ray leaves
// the slab see the environment directly. The reference traces the analytic sphere per pixel.
// It also bakes the paper's geometry light field (outgoing direction + coverage per ray) and renders
// it in two passes. Prints bake and frame times against the direct trace, errors, writes images.
// Until the baking and rendering issues land this is the most the library does end to end.
//   demo [--small] [--env FILE.exr] [--out DIR] [--threads N] [--min-psnr DB]
#include <lightslab/io/image.hpp>
#include <lightslab/lightslab.hpp>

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

// Closed-form refraction through a solid sphere: enter, cross the chord, leave. A sphere never
// totally reflects a ray that entered it (the exit angle equals the entry angle).
struct GlassSphere {
  glm::vec3 centre{0.0f};
  float radius = 1.0f, ior = 1.5f;
  bool hit(const ls::Ray& r, float& t) const {
    const glm::vec3 oc = r.origin - centre;
    const float b = glm::dot(oc, r.direction), c = glm::dot(oc, oc) - radius * radius;
    const float disc = b * b - c;
    if (disc <= 0.0f) return false;
    t = -b - std::sqrt(disc);
    return t > 0.0f;
  }
  bool hits(const ls::Ray& r) const {
    float t;
    return hit(r, t);
  }
  glm::vec3 outgoing(const ls::Ray& r) const {
    float t;
    if (!hit(r, t)) return r.direction;
    const glm::vec3 p = r.at(t), n = glm::normalize(p - centre);
    const glm::vec3 inside = glm::refract(r.direction, n, 1.0f / ior);
    const float chord = -2.0f * glm::dot(inside, n) * radius;  // second intersection along `inside`
    const glm::vec3 q = p + chord * inside, m = glm::normalize(q - centre);
    const glm::vec3 out = glm::refract(inside, -m, ior);
    return glm::length(out) > 0.0f ? glm::normalize(out) : glm::reflect(inside, -m);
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
  bool small = false;
  std::filesystem::path env_path = std::filesystem::path(LIGHTSLAB_EXAMPLE_DATA) / "studio.exr";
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
    else if (a == "--env") env_path = value();
    else if (a == "--out") out_dir = value();
    else if (a == "--threads") threads = static_cast<unsigned>(std::stoul(value()));
    else if (a == "--min-psnr") min_psnr = std::stod(value());
    else if (a == "--help" || a == "-h") {
      std::printf("usage: demo [--small] [--env FILE.exr] [--out DIR] [--threads N] [--min-psnr DB]\n");
      return 0;
    } else throw ls::Error("demo: unknown argument '" + a + "' (try --help)");
  }
  const std::uint32_t st_res = small ? 16 : 32, uv_res = small ? 128 : 256, image = small ? 256 : 512;
  const ls::Parallel exec{.threads = threads};

  const LatLong env{ls::read_image(env_path)};
  const GlassSphere sphere;
  auto radiance = [&](const ls::Ray& r) { return env(sphere.outgoing(r)); };

  // The slab: the (s,t) plane near the viewing region (eye points within about 0.3 of the z axis
  // at z = 4), the (u,v) plane through the sphere's centre, wide enough that every ray from that
  // region which meets the sphere crosses both rectangles.
  const ls::TwoPlane slab({.z = 3.0f, .min = {-0.6f, -0.6f}, .max = {0.6f, 0.6f}, .resolution = {st_res, st_res}},
                          {.z = 0.0f, .min = {-1.3f, -1.3f}, .max = {1.3f, 1.3f}, .resolution = {uv_res, uv_res}});
  ls::RadianceField field(slab);
  auto t0 = Clock::now();
  field.fill(radiance, exec);
  const double bake_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();

  // The paper's geometry light field over the same slab: per ray, the outgoing direction and
  // whether the ray hit the glass. Pass 2 looks the interpolated direction up in the environment.
  ls::DirectionField geometry(slab);
  t0 = Clock::now();
  geometry.fill([&](const ls::Ray& r) { return ls::CoveredValue<glm::vec3>{sphere.outgoing(r), sphere.hits(r) ? 1.0f : 0.0f}; }, exec);
  const double bake_geometry_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();

  // A camera whose eye lies between (s,t) samples, so every pixel interpolates in all four dimensions.
  const ls::PinholeCamera camera({0.137f, 0.093f, 4.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, 35.0f, image, image);
  const std::vector<ls::Ray> rays = camera.generate();
  const std::size_t n = rays.size();
  std::vector<glm::vec3> radiance_frame(n), geometry_frame(n), reference(n);
  std::vector<ls::CoveredValue<glm::vec3>> codes(n);
  std::vector<ls::QueryStatus> status(n);

  // Rays outside the slab miss the sphere (the slab bounds it from the viewing region): they see
  // the environment directly.
  auto render_radiance = [&] {
    field.lookup(std::span<const ls::Ray>(rays), std::span(radiance_frame), std::span(status), ls::Linear{}, exec);
    ls::parallel_for(exec, n, 4096, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i)
        if (status[i] != ls::QueryStatus::ok) radiance_frame[i] = env(rays[i].direction);
    });
  };
  // Pass 1: coded rays; pass 2: environment lookups, blended by coverage at the silhouette.
  auto pass1 = [&] {
    geometry.lookup(std::span<const ls::Ray>(rays), std::span(codes), std::span(status), ls::Linear{}, exec);
  };
  auto render_geometry = [&] {
    pass1();
    ls::parallel_for(exec, n, 4096, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        const float c = status[i] == ls::QueryStatus::ok ? codes[i].coverage : 0.0f;
        const glm::vec3 background = env(rays[i].direction);
        geometry_frame[i] = c > 0.0f ? c * env(codes[i].value) + (1.0f - c) * background : background;
      }
    });
  };
  auto trace = [&] {
    ls::parallel_for(exec, n, 4096, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) reference[i] = radiance(rays[i]);
    });
  };
  const int repeats = small ? 5 : 9;
  const double trace_ms = time_ms(repeats, trace);
  const double radiance_ms = time_ms(repeats, render_radiance);
  const double geometry_ms = time_ms(repeats, render_geometry);
  const double pass1_ms = time_ms(repeats, pass1);
  std::size_t in_slab = 0;
  for (auto s : status) in_slab += s == ls::QueryStatus::ok;

  std::filesystem::create_directories(out_dir);
  const auto geometry_png = out_dir / "lightslab-demo.png", geometry_exr = out_dir / "lightslab-demo.exr",
             radiance_png = out_dir / "lightslab-demo-radiance-field.png",
             reference_png = out_dir / "lightslab-demo-reference.png";
  ls::write_image(geometry_png, to_image(geometry_frame, image, image, true));
  ls::write_image(geometry_exr, to_image(geometry_frame, image, image, false));
  ls::write_image(radiance_png, to_image(radiance_frame, image, image, true));
  ls::write_image(reference_png, to_image(reference, image, image, true));

  const Error radiance_err = measure(radiance_frame, reference), geometry_err = measure(geometry_frame, reference);
  std::printf("lightslab demo: solid glass sphere (IOR 1.5) in %s, %u x %u frame, camera between (s,t) samples\n",
              env_path.filename().string().c_str(), image, image);
  std::printf("  slab: %u x %u (s,t) x %u x %u (u,v); %zu of %zu camera rays inside; %u threads\n", st_res, st_res,
              uv_res, uv_res, in_slab, n, threads ? threads : ls::hardware_threads());
  std::printf("  %-38s %9s %10s %10s %9s %8s %9s\n", "technique", "MiB", "bake ms", "frame ms", "PSNR dB", "max", "rel RMSE");
  std::printf("  %-38s %9s %10s %10.3f %9s %8s %9s\n", "direct analytic trace (reference)", "-", "-", trace_ms, "-", "-", "-");
  std::printf("  %-38s %9.1f %10.1f %10.3f %9.2f %8.3f %9.4f\n", "radiance field, RGB half", field.size_bytes() / 1048576.0,
              bake_ms, radiance_ms, radiance_err.psnr, radiance_err.max, radiance_err.rel_rmse);
  std::printf("  %-38s %9.1f %10.1f %10.3f %9.2f %8.3f %9.4f\n", "geometry field, direction+coverage half",
              geometry.size_bytes() / 1048576.0, bake_geometry_ms, geometry_ms, geometry_err.psnr, geometry_err.max,
              geometry_err.rel_rmse);
  std::printf("  geometry field pass 1 alone (quadrilinear lookup of the codes): %.3f ms\n", pass1_ms);
  std::printf("  (frame ms: median of %d, including the demo's scalar lat-long lookups; PSNR and max on sRGB of\n"
              "   clamped radiance, relative RMSE on linear radiance)\n", repeats);
  std::printf("  wrote %s (geometry field), %s, %s, %s\n", geometry_png.string().c_str(), geometry_exr.string().c_str(),
              radiance_png.string().c_str(), reference_png.string().c_str());
  if (geometry_err.psnr < min_psnr) {
    std::fprintf(stderr, "demo: geometry-field PSNR %.2f dB is below the required %.2f dB\n", geometry_err.psnr, min_psnr);
    return 2;
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "demo: %s\n", e.what());
  return 1;
}
