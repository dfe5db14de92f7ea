// SPDX-License-Identifier: MIT
// REQUIRES: embree mesh oiio
// The speed-against-error report (issue 8, item 1): a matrix over the shipped scenes, HDRIs and
// cameras and over the choices a user makes for a geometry field, each point measured against
// the direct Embree reference of the same view in the same run. bench/report builds and runs it.
//
// Scenes: the shipped bunny and Suzanne (examples/data, smooth normals, scaled into the unit
// sphere at the origin) and the analytic unit sphere, solid glass of IOR 1.5, up to 8
// interactions. HDRIs: studio, city, sunset (lat-long). Cameras, three per scene, at distances
// 3.0, 3.6 and 4.5 from the centre and 8, 15 and 22 degrees off the slab's axis (so their rays
// cross the (s,t) plane between samples), looking at the centre, 512 x 512 (--quick: 128 x 128).
// Every field is on the automatic slab fit_slab(bound, +Z, 35 degrees), which serves all three.
//
// Choices, one axis at a time around the centre configuration Covered<Direction3<Half>> at
// 16 x 16 (s,t) x 128 x 128 (u,v), CPU backend, 2 threads:
//   st  (s,t) resolution 8, 16, 24;     uv  (u,v) resolution 64, 128, 256;
//   precision  f32, f16, unorm16, unorm8 (converted sample by sample from the f32 bake, which
//              is what a bake at that precision stores: see bench/speed_error_bench.cpp);
//   code  environment-map coordinates (Covered<TexCoord2<Half>>) in every parameterization:
//         LatLong 512 x 256, Octahedral 362^2, CubeMap 6 x 148^2, SphereMap 362^2,
//         DualParaboloid 512 x 256 (about 131k texels each) and Parabolic 362^2 (one hemisphere:
//         rays leaving backwards read its rim); the HDRI resampled into each, against the
//         reference in the HDRI itself (what the map loses counts);
//   vq    the centre field vector-quantized (PaperVq: 2x2x2x2 blocks, K = 256 and 4096), rendered
//         without decompression.
//   backend  the centre field on the GL backend (gl::TwoPassRenderer, exact quadrilinear pass 1,
//            read-back included), where a GL context can be made (named in the output; on
//            this machine llvmpipe, which shares the same two cores).
//   material  the shading models on the centre field with its first-surface reflection field
//            (Covered<Reflection<Half>>, its own bake): mirror, fresnel (the paper's section 4.2
//            combination) and glossy (fresnel, the reflection read from the HDRI prefiltered
//            with a GGX lobe of roughness 0.3), each against the reference of that model.
//   slab     per camera, a view slab (fit_view_slab around its eye, 0.2 wide) at the centre's
//            resolution, instead of the automatic slab.
//   illumination  two more scenes, room_near and room_far (tests/support/near_field.hpp: a
//            glass sphere of radius 0.5 before textured, lit walls at scale 1 and 100), three
//            cameras each, the reference traced in the room: the environment map seen from the
//            centre (direction codes) against illumination light fields of six slabs at
//            6 x 8^2 x 16^2, 6 x 16^2 x 24^2 and 6 x 24^2 x 32^2 (Ray4 codes); their MiB include
//            the light field. `lightslab capture --target-psnr` chooses from these rows.
//
// Per point: frame ms (median of 5 renders after a warm-up), bake s (the f32 bake, or the coordinate
// bake; VQ: plus its compression), MiB of the field, ref ms (the direct reference of the same view,
// median of 3 after an untimed one), PSNR (8-bit sRGB), SSIM (8-bit luma) and max error (linear) against it.
// Output (--out DIR): report.csv (every point), report.md (per scene and configuration: mean and
// worst PSNR over the 9 views, mean SSIM, mean frame and reference ms), report-error-time.png and
// report-error-memory.png (mean PSNR against frame ms and against MiB, one colour per scene), with
// the machine and the renderer named on them.
//   report_bench [--quick] [--out DIR] [--threads N]
#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/capture.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/field/illumination.hpp>
#include <lightslab/io/environment.hpp>
#include <lightslab/io/image.hpp>
#include <lightslab/io/mesh.hpp>
#include <lightslab/lightslab.hpp>
#include <lightslab/param/cube_map.hpp>
#include <lightslab/param/dual_paraboloid.hpp>
#include <lightslab/param/octahedral.hpp>
#include <lightslab/param/parabolic.hpp>
#include <lightslab/param/sphere_map.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/env_resample.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/prefilter.hpp>
#include <lightslab/render/two_pass.hpp>
#include <lightslab/vq/train.hpp>

#if LIGHTSLAB_BENCH_HAVE_GL
#include <lightslab/gl/context.hpp>
#include <lightslab/gl/renderer.hpp>
#endif

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "../tests/support/near_field.hpp"
#include "common.hpp"

namespace ls = lightslab;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

fs::path data_dir() { return fs::path(__FILE__).parent_path().parent_path() / "examples" / "data"; }

using F32 = ls::Covered<ls::Direction3<float>>;
using F16 = ls::Covered<ls::Direction3<ls::Half>>;
using U16 = ls::Covered<ls::Direction3<ls::Unorm16>>;
using U8 = ls::Covered<ls::Direction3<ls::Unorm8>>;
template <class S>
using Field = ls::LightField<S, ls::TwoPlane, ls::Cpu<>>;
using Refl = Field<ls::Covered<ls::Reflection<ls::Half>>>;
using LatLongMap = ls::EnvironmentMap<ls::LatLong>;

using lightslab_bench::median;
using lightslab_bench::seconds_since;

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  char b[64];
  std::strftime(b, sizeof b, "%Y-%m-%d %H:%M UTC", std::gmtime(&t));
  return b;
}

template <class Dst>
Field<Dst> convert(const Field<F32>& src, const ls::Parallel& exec) {
  return lightslab_bench::convert_directions<Dst>(src, exec);
}

struct View {
  std::string hdri;
  int camera = 0;
  ls::PinholeCamera cam;
};

struct Point {
  std::string scene, hdri, axis, config, code = "direction3", precision = "f16", backend = "cpu";
  std::string material = "refract", slab = "auto", illumination = "map";
  int camera = 0;
  unsigned st = 16, uv = 128, vq_k = 0;
  unsigned illum_st = 0, illum_uv = 0;  ///< the illumination light field's (s,t) and (u,v) resolution (0: the map)
  double mib = 0, bake_s = 0, frame_ms = 0, ref_ms = 0;
  ls::ImageMetrics m;
};

/// A direct reference of one view, and its time (median of 3 traces after an untimed one).
struct Reference {
  ls::ReferenceImage image;
  double ms = 0.0;
};

struct Context {
  ls::Parallel exec;
  std::uint32_t size = 512;
  bool quick = false;
  std::vector<Point> points;
  /// The references of the current scene, by view, environment and shading: each traced once and
  /// compared with every configuration of that view (cleared per scene).
  std::map<std::string, Reference> refs;
};

/// The reference `key` (traced by `trace`, a callable rendering into a ReferenceImage, on first use).
template <class Trace>
const Reference& reference(Context& c, const std::string& key, Trace&& trace) {
  const auto it = c.refs.find(key);
  if (it != c.refs.end()) return it->second;
  Reference r;
  r.ms = lightslab_bench::warm_median_ms(3, [&] { trace(r.image); });
  return c.refs.emplace(key, std::move(r)).first->second;
}

/// The refraction reference of view v in env (the scene's glass, up to 8 interactions).
template <class Env>
const Reference& refract_reference(Context& c, ls::Scene& scene, const View& v, const Env& env, const std::string& env_name) {
  return reference(c, env_name + "/" + std::to_string(v.camera) + "/refract", [&](ls::ReferenceImage& img) {
    const auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
    ls::render_reference_into(img, scene, v.cam, env_fn, ls::shading::Refract{}, {.max_interactions = 8}, c.exec);
  });
}

/// Times `render` (a callable returning the frame) from the view and measures its frame against
/// the reference.
template <class Render>
void measure_frames(Context& c, const View& v, const Reference& ref, std::size_t bytes, Point p, Render&& render) {
  render();  // warm-up: buffers (and GL programs)
  std::vector<double> t;
  for (int i = 0; i < (c.quick ? 3 : 5); ++i) {
    const auto a = Clock::now();
    render();
    t.push_back(seconds_since(a) * 1e3);
  }
  p.frame_ms = median(t);
  p.ref_ms = ref.ms;
  p.mib = double(bytes) / 1048576.0;
  p.m = ls::compare_images(render().pixels, ref.image.pixels, c.size, c.size, 1.0);
  p.hdri = v.hdri;
  p.camera = v.camera;
  c.points.push_back(p);
}

/// The CPU backend's TwoPassRenderer of `field` in `env` (refraction), measured.
template <class F, class Env>
void measure(Context& c, ls::Scene& scene, const View& v, const F& field, const Env& env, Point p,
             const std::string& env_name) {
  ls::TwoPassRenderer<F, Refl, Env> r(field, nullptr, env);
  measure_frames(c, v, refract_reference(c, scene, v, env, env_name), field.size_bytes(), p,
                 [&]() -> const ls::RenderedFrame& { return r.render(v.cam, ls::shading::Refract{}, c.exec); });
}

// ---- the plots ---------------------------------------------------------------------------------

struct Series {
  std::string name;
  glm::vec3 colour;
  std::vector<std::pair<double, double>> xy;  // (x, PSNR)
  double marker_x = 0.0;                      // > 0: a dashed vertical line there (the reference's ms)
};

void plot(const fs::path& path, const std::string& title, const std::string& subtitle, const std::string& xlabel,
          const std::vector<Series>& series) {
  const int W = 960, H = 640, L = 80, R = 200, T = 90, B = 60;
  OIIO::ImageBuf buf(OIIO::ImageSpec(W, H, 3, OIIO::TypeDesc::FLOAT));
  const float white[3] = {1, 1, 1};
  OIIO::ImageBufAlgo::fill(buf, white);
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& s : series)
  {
    for (const auto& [x, y] : s.xy) {
      x0 = std::min(x0, std::log10(x));
      x1 = std::max(x1, std::log10(x));
      y0 = std::min(y0, y);
      y1 = std::max(y1, y);
    }
    if (s.marker_x > 0.0) {
      x0 = std::min(x0, std::log10(s.marker_x));
      x1 = std::max(x1, std::log10(s.marker_x));
    }
  }
  if (!(x0 <= x1)) return;
  x0 = std::floor(x0 * 2.0) / 2.0;
  x1 = std::ceil(x1 * 2.0 + 1e-9) / 2.0;
  y0 = std::floor(y0 / 2.0) * 2.0;
  y1 = std::ceil(y1 / 2.0 + 1e-9) * 2.0;
  auto px = [&](double x) { return L + (std::log10(x) - x0) / (x1 - x0) * (W - L - R); };
  auto py = [&](double y) { return H - B - (y - y0) / (y1 - y0) * (H - T - B); };
  auto put = [&](int x, int y, const glm::vec3& c) {
    if (x < 0 || y < 0 || x >= W || y >= H) return;
    const float v[3] = {c.x, c.y, c.z};
    buf.setpixel(x, y, v);
  };
  auto line = [&](double ax, double ay, double bx, double by, const glm::vec3& c) {
    const int n = static_cast<int>(std::max(std::abs(bx - ax), std::abs(by - ay))) + 1;
    for (int i = 0; i <= n; ++i)
      put(static_cast<int>(std::lround(ax + (bx - ax) * i / n)), static_cast<int>(std::lround(ay + (by - ay) * i / n)), c);
  };
  auto text = [&](int x, int y, const std::string& s, int size = 16) {
    const float black[3] = {0.1f, 0.1f, 0.1f};
    const char* font = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
    OIIO::ImageBufAlgo::render_text(buf, x, y, s, size, fs::exists(font) ? font : "", black);
  };
  const glm::vec3 grey(0.85f), axis(0.2f);
  for (double e = x0; e <= x1 + 1e-9; e += 0.5) {
    const double v = std::pow(10.0, e);
    line(px(v), T, px(v), H - B, grey);
    char b[32];
    std::snprintf(b, sizeof b, v >= 10 ? "%.0f" : "%.1f", v);
    text(static_cast<int>(px(v)) - 12, H - B + 22, b, 14);
  }
  for (double y = y0; y <= y1 + 1e-9; y += 2.0) {
    line(L, py(y), W - R, py(y), grey);
    char b[32];
    std::snprintf(b, sizeof b, "%.0f", y);
    text(L - 34, static_cast<int>(py(y)) + 5, b, 14);
  }
  line(L, H - B, W - R, H - B, axis);
  line(L, T, L, H - B, axis);
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    if (s.marker_x > 0.0)
      for (int y = T; y < H - B; y += 12) line(px(s.marker_x), y, px(s.marker_x), std::min(y + 6, H - B), s.colour);
    for (const auto& [x, y] : s.xy)
      for (int dy = -3; dy <= 3; ++dy)
        for (int dx = -3; dx <= 3; ++dx)
          if (dx * dx + dy * dy <= 10) put(static_cast<int>(px(x)) + dx, static_cast<int>(py(y)) + dy, s.colour);
    const int ly = T + 20 + 26 * static_cast<int>(k);
    for (int dy = -4; dy <= 4; ++dy)
      for (int dx = -4; dx <= 4; ++dx) put(W - R + 24 + dx, ly - 5 + dy, s.colour);
    text(W - R + 36, ly, s.name + (s.marker_x > 0.0 ? ", - - trace" : ""), 14);
  }
  text(L, 28, title, 18);
  {  // the subtitle, one line per '\n'
    std::size_t start = 0;
    for (int line_y = 50; start <= subtitle.size(); line_y += 17) {
      const std::size_t end = std::min(subtitle.find('\n', start), subtitle.size());
      text(L, line_y, subtitle.substr(start, end - start), 13);
      start = end + 1;
    }
  }
  text(L + (W - L - R) / 2 - 4 * static_cast<int>(xlabel.size()), H - 12, xlabel, 15);
  text(8, T - 10, "PSNR dB", 15);
  ls::Image img(W, H, 3);
  buf.get_pixels(OIIO::ROI(0, W, 0, H, 0, 1, 0, 3), OIIO::TypeDesc::FLOAT, img.pixels.data());
  ls::write_image(path, img);
}

}  // namespace

int main(int argc, char** argv) try {
  Context c;
  unsigned threads = 2;
  fs::path out = ".";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") c.quick = true;
    else if (a == "--threads" && i + 1 < argc) threads = static_cast<unsigned>(std::stoul(argv[++i]));
    else if (a == "--out" && i + 1 < argc) out = argv[++i];
    else {
      std::fprintf(stderr, "usage: report_bench [--quick] [--out DIR] [--threads N]\n");
      return 2;
    }
  }
  c.exec = ls::Parallel{.threads = threads};
  c.size = c.quick ? 128 : 512;
  fs::create_directories(out);
  const auto t_start = Clock::now();
  auto loadavg = [] {
    std::ifstream f("/proc/loadavg");
    std::string l1, l5, l15;
    f >> l1 >> l5 >> l15;
    return l1 + " " + l5 + " " + l15;
  };
  const std::string load_start = loadavg();

#if LIGHTSLAB_BENCH_HAVE_GL
  std::optional<ls::gl::Context> gl;
  try {
    gl.emplace(ls::gl::Context::headless());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "no GL rows: %s\n", e.what());
  }
  const std::string gl_name = gl ? gl->renderer() : std::string();
#else
  const std::string gl_name;
#endif
  const std::vector<std::string> scene_names = c.quick ? std::vector<std::string>{"sphere"}
                                                       : std::vector<std::string>{"bunny", "suzanne", "sphere"};
  const std::vector<std::string> hdris = c.quick ? std::vector<std::string>{"city"}
                                                 : std::vector<std::string>{"studio", "city", "sunset"};
  std::map<std::string, LatLongMap> maps;
  for (const auto& h : hdris) maps.emplace(h, ls::load_environment(data_dir() / (h + ".exr")));
  struct CamSpec {
    float distance, off_deg, around_deg, fov;
  };
  const std::vector<CamSpec> cams = c.quick ? std::vector<CamSpec>{{3.6f, 15.0f, 150.0f, 36.0f}}
                                            : std::vector<CamSpec>{{3.0f, 8.0f, 30.0f, 42.0f},
                                                                   {3.6f, 15.0f, 150.0f, 36.0f},
                                                                   {4.5f, 22.0f, 260.0f, 29.0f}};

  for (const std::string& name : scene_names) {
    std::fprintf(stderr, "scene %s\n", name.c_str());
    ls::Scene scene;
    if (name == "sphere") {
      scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
    } else {
      ls::TriangleMesh mesh = ls::load_mesh(data_dir() / (name + ".obj"));
      if (!mesh.has_normals()) mesh.compute_vertex_normals();
      const ls::Bounds3 b = mesh.bounds();
      const float s = 1.0f / b.radius();
      glm::mat4 m(s);
      m[3] = glm::vec4(-s * b.center(), 1.0f);
      scene.add(std::move(mesh), ls::Material::glass(1.5f), m);
    }
    const ls::Tracer tracer(scene, {.max_interactions = 8});
    const ls::Sphere bound{{0, 0, 0}, 1.0f};
    std::vector<View> views;
    for (const auto& h : hdris)
      for (std::size_t k = 0; k < cams.size(); ++k) {
        const CamSpec& cs = cams[k];
        const float th = glm::radians(cs.off_deg), ph = glm::radians(cs.around_deg);
        const glm::vec3 eye = cs.distance * glm::vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
        views.push_back({h, int(k), ls::PinholeCamera(eye, {0, 0, 0}, {0, 1, 0}, cs.fov, c.size, c.size)});
      }
    ls::BakeOptions bo;
    bo.exec = c.exec;
    auto bake_f32 = [&](unsigned st, unsigned uv, double& s) {
      std::fprintf(stderr, "  bake %u x %u x %u x %u\n", st, st, uv, uv);
      auto r = ls::bake<F32>(tracer, ls::fit_slab(bound, {0, 0, 1}, ls::default_slab_half_angle, {st, st}, {uv, uv}), bo);
      s = r.stats.seconds;
      return std::move(r.slabs[0]);
    };
    auto base = [&](const std::string& axis, const std::string& config) {
      Point p;
      p.scene = name;
      p.axis = axis;
      p.config = config;
      return p;
    };
    // Resolutions (f16 direction codes).
    const std::vector<std::pair<unsigned, unsigned>> res =
        c.quick ? std::vector<std::pair<unsigned, unsigned>>{{8, 64}, {16, 128}}
                : std::vector<std::pair<unsigned, unsigned>>{{8, 128}, {16, 128}, {24, 128}, {16, 64}, {16, 256}};
    for (const auto& [st, uv] : res) {
      double bs = 0.0;
      const Field<F32> f32 = bake_f32(st, uv, bs);
      const Field<F16> f16 = convert<F16>(f32, c.exec);
      const bool centre = st == 16 && uv == 128;
      for (const View& v : views) {
        Point p = base(uv == 128 ? "st" : "uv", "f16 " + std::to_string(st) + "^2 x " + std::to_string(uv) + "^2");
        p.st = st;
        p.uv = uv;
        p.bake_s = bs;
        measure(c, scene, v, f16, maps.at(v.hdri), p, v.hdri);
        if (centre && uv == 128 && st == 16) {  // the centre also counts for the uv axis
          Point q = c.points.back();
          q.axis = "uv";
          c.points.push_back(q);
        }
      }
      if (!centre) continue;
      // Precision and VQ around the centre.
      auto precision = [&](const auto& field, const char* prec) {
        for (const View& v : views) {
          Point p = base("precision", std::string(prec) + " 16^2 x 128^2");
          p.precision = prec;
          p.st = st;
          p.uv = uv;
          p.bake_s = bs;
          measure(c, scene, v, field, maps.at(v.hdri), p, v.hdri);
        }
      };
#if LIGHTSLAB_BENCH_HAVE_GL
      if (gl)  // the GL backend, exact quadrilinear pass 1, on the centre field
        for (const View& v : views) {
          Point p = base("backend", "GL f16 16^2 x 128^2");
          p.backend = "gl";
          p.st = st;
          p.uv = uv;
          p.bake_s = bs;
          const auto& env = maps.at(v.hdri);
          ls::gl::TwoPassRenderer<Field<F16>, Refl, LatLongMap> r(*gl, f16, nullptr, env);
          measure_frames(c, v, refract_reference(c, scene, v, env, v.hdri), f16.size_bytes(), p,
                         [&]() -> const ls::RenderedFrame& { return r.render(v.cam, ls::shading::Refract{}); });
        }
#endif
      precision(f32, "f32");
      precision(f16, "f16");
      precision(convert<U16>(f32, c.exec), "unorm16");
      precision(convert<U8>(f32, c.exec), "unorm8");
      for (const unsigned K : c.quick ? std::vector<unsigned>{256} : std::vector<unsigned>{256, 4096}) {
        std::fprintf(stderr, "  compress K = %u\n", K);
        const auto t0 = Clock::now();
        const auto vq = ls::compress(f16, ls::VqOptions{.codebook_size = K});
        const double cs = seconds_since(t0);
        for (const View& v : views) {
          Point p = base("vq", "VQ K " + std::to_string(K) + " of f16 16^2 x 128^2");
          p.vq_k = K;
          p.st = st;
          p.uv = uv;
          p.bake_s = bs + cs;
          measure(c, scene, v, vq, maps.at(v.hdri), p, v.hdri);
        }
      }
      // Coordinate codes, each in its own map (the HDRI resampled), its reference through that map.
      auto coords = [&]<class P>(const char* code, auto make_param) {
        std::fprintf(stderr, "  coordinate codes %s\n", code);
        const auto t0 = Clock::now();
        const P param = make_param();
        auto r = ls::bake(tracer, ls::fit_slab(bound, {0, 0, 1}, ls::default_slab_half_angle, {st, st}, {uv, uv}), bo,
                          ls::EnvCoordCode<ls::Half, P>{param});
        const double s = seconds_since(t0);
        std::map<std::string, ls::EnvironmentMap<P>> resampled;
        for (const auto& h : hdris) resampled.emplace(h, ls::resample(maps.at(h), param, {}, c.exec));
        for (const View& v : views) {
          Point p = base("code", std::string(code) + " coordinates 16^2 x 128^2");
          p.code = code;
          p.st = st;
          p.uv = uv;
          p.bake_s = s;
          // Against the reference in the HDRI itself: what resampling into the map loses (all of
          // the back hemisphere, for the parabolic map) counts as the code's error.
          ls::TwoPassRenderer<std::decay_t<decltype(r.slabs[0])>, Refl, ls::EnvironmentMap<P>> rr(r.slabs[0], nullptr,
                                                                                                 resampled.at(v.hdri));
          measure_frames(c, v, refract_reference(c, scene, v, maps.at(v.hdri), v.hdri), r.slabs[0].size_bytes(), p,
                         [&]() -> const ls::RenderedFrame& { return rr.render(v.cam, ls::shading::Refract{}, c.exec); });
        }
      };
      coords.template operator()<ls::LatLong>("latlong", [] { return ls::LatLong(512, 256); });
      coords.template operator()<ls::Octahedral>("octahedral", [] { return ls::Octahedral(362, 362); });
      coords.template operator()<ls::CubeMap>("cube", [] { return ls::CubeMap(6 * 148, 148); });
      coords.template operator()<ls::SphereMap>("sphere_map", [] { return ls::SphereMap(362, 362); });
      coords.template operator()<ls::DualParaboloid>("dual_paraboloid", [] { return ls::DualParaboloid(512, 256); });
      // One hemisphere (+Z): the refracted rays that leave backwards read its rim (reported as is).
      coords.template operator()<ls::Parabolic>("parabolic", [] { return ls::Parabolic(362, 362); });

      // Shading models on the centre field: the first-surface reflection field (its own bake),
      // mirror, the paper's Fresnel combination, and Fresnel with glossy reflection (a GGX lobe of
      // roughness 0.3, the HDRI prefiltered); each against the reference of the same model.
      std::fprintf(stderr, "  shading models\n");
      const auto t_refl = Clock::now();
      const auto refl = std::move(ls::bake<ls::Covered<ls::Reflection<ls::Half>>>(
                                      tracer, ls::fit_slab(bound, {0, 0, 1}, ls::default_slab_half_angle, {st, st}, {uv, uv}), bo)
                                      .slabs[0]);
      const double refl_s = seconds_since(t_refl);
      std::map<std::string, LatLongMap> glossy;
      for (const auto& h : hdris) glossy.emplace(h, ls::prefilter_ggx(maps.at(h), ls::LatLong(256, 128), 0.3f));
      auto model = [&]<class M>(M m, const std::string& model_name, bool rough) {
        for (const View& v : views) {
          Point p = base("material", model_name + " f16 16^2 x 128^2");
          p.material = model_name;
          p.st = st;
          p.uv = uv;
          p.bake_s = bs + refl_s;
          const LatLongMap& env = maps.at(v.hdri);
          const LatLongMap& refl_env = rough ? glossy.at(v.hdri) : env;
          const Reference& ref = reference(c, v.hdri + "/" + std::to_string(v.camera) + "/" + model_name,
                                           [&](ls::ReferenceImage& img) {
            const auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
            const auto refl_fn = [&](const glm::vec3& d) { return refl_env.lookup(d).value; };
            ls::render_reference_into(img, scene, v.cam, env_fn, refl_fn, m, {.max_interactions = 8}, c.exec);
          });
          ls::TwoPassRenderer<Field<F16>, Refl, LatLongMap> r(f16, &refl, env);
          if (rough) r.set_reflection_environment(&refl_env);
          measure_frames(c, v, ref, f16.size_bytes() + refl.size_bytes(), p,
                         [&]() -> const ls::RenderedFrame& { return r.render(v.cam, m, c.exec); });
        }
      };
      model(ls::shading::Mirror{}, "mirror", false);
      model(ls::shading::Fresnel{}, "fresnel", false);
      model(ls::shading::Fresnel{}, "glossy", true);

      // View slabs: per camera, a slab fitted to a small region (0.2 wide) of eye points around
      // it (fit_view_slab), at the centre's resolution: all its lines serve that view.
      std::fprintf(stderr, "  view slabs\n");
      for (std::size_t k = 0; k < cams.size(); ++k) {
        const glm::vec3 eye = views[k].cam.eye();
        double vs = 0.0;
        const auto t_view = Clock::now();
        const Field<F32> v32 = std::move(ls::bake<F32>(tracer, ls::fit_view_slab(bound, eye, 0.1f, {st, st}, {uv, uv}), bo).slabs[0]);
        vs = seconds_since(t_view);
        const Field<F16> v16 = convert<F16>(v32, c.exec);
        for (const View& v : views) {
          if (v.camera != int(k)) continue;
          Point p = base("slab", "view slab f16 16^2 x 128^2");
          p.slab = "view";
          p.st = st;
          p.uv = uv;
          p.bake_s = vs;
          measure(c, scene, v, v16, maps.at(v.hdri), p, v.hdri);
        }
      }
    }
    c.refs.clear();
  }

  // Near-field illumination (tests/support/near_field.hpp: a glass sphere of radius 0.5 before
  // textured, lit walls under a sky), the walls close (room_near, scale 1) and far (room_far,
  // scale 100): the environment map seen from the centre (direction codes) against illumination
  // light fields of six slabs around the sphere's free volume at three resolutions (Ray4 codes in
  // their SlabAtlas), against the reference traced in the room itself.
  const std::vector<std::string> room_names = c.quick ? std::vector<std::string>{"room_near"}
                                                      : std::vector<std::string>{"room_near", "room_far"};
  for (const std::string& name : room_names) {
    std::fprintf(stderr, "scene %s\n", name.c_str());
    ls::Surroundings room;
    ls::test::add_near_field_room(room, name == "room_near" ? 1.0f : 100.0f);
    room.commit();
    ls::Scene scene;
    ls::test::add_near_field_object(scene);
    const ls::Tracer tracer(scene, {.max_interactions = 8});
    const ls::Sphere bound = ls::test::near_field_sphere;
    struct RoomCam {
      glm::vec3 eye;
      float fov;
    };
    const std::vector<RoomCam> room_cams = c.quick ? std::vector<RoomCam>{{{0.15f, 0.25f, 2.6f}, 26.0f}}
                                                   : std::vector<RoomCam>{{{0.15f, 0.25f, 2.6f}, 26.0f},
                                                                          {{-0.31f, 0.12f, 2.1f}, 32.0f},
                                                                          {{0.42f, -0.08f, 3.0f}, 23.0f}};
    std::vector<View> views;
    for (std::size_t k = 0; k < room_cams.size(); ++k)
      views.push_back({"sky", int(k), ls::PinholeCamera(room_cams[k].eye, {0, 0, 0}, {0, 1, 0}, room_cams[k].fov, c.size, c.size)});
    ls::BakeOptions bo;
    bo.exec = c.exec;
    const unsigned st = 16, uv = 128;
    const ls::TwoPlane slab = ls::fit_slab(bound, {0, 0, 1}, ls::default_slab_half_angle, {st, st}, {uv, uv});
    auto t0 = Clock::now();
    const auto dirs = std::move(ls::bake<F16>(tracer, slab, bo).slabs[0]);
    const double dir_s = seconds_since(t0);
    t0 = Clock::now();
    const LatLongMap env = ls::capture_environment(room, glm::vec3(0.0f), ls::LatLong(1024, 512), ls::test::Sky{}, c.exec);
    const double env_s = seconds_since(t0);
    auto room_reference = [&](const View& v) -> const Reference& {
      return reference(c, "room/" + std::to_string(v.camera), [&](ls::ReferenceImage& img) {
        ls::render_reference_into(img, scene, v.cam, ls::SurroundingsRadiance{&room, ls::test::Sky{}},
                                  ls::shading::Refract{}, {.max_interactions = 8}, c.exec);
      });
    };
    auto base = [&](const std::string& config) {
      Point p;
      p.scene = name;
      p.axis = "illumination";
      p.config = config;
      p.st = st;
      p.uv = uv;
      return p;
    };
    for (const View& v : views) {
      Point p = base("map (lat-long 1024 x 512 seen from the centre)");
      p.bake_s = dir_s + env_s;
      ls::TwoPassRenderer<Field<F16>, Refl, LatLongMap> r(dirs, nullptr, env);
      measure_frames(c, v, room_reference(v), dirs.size_bytes(), p,
                     [&]() -> const ls::RenderedFrame& { return r.render(v.cam, ls::shading::Refract{}, c.exec); });
    }
    using Illum = ls::Illumination<ls::Rgb<ls::Half>, LatLongMap>;
    const std::vector<std::pair<unsigned, unsigned>> sweep =
        c.quick ? std::vector<std::pair<unsigned, unsigned>>{{8, 16}}
                : std::vector<std::pair<unsigned, unsigned>>{{8, 16}, {16, 24}, {24, 32}};
    for (const auto& [ist, iuv] : sweep) {
      std::fprintf(stderr, "  illumination light field 6 x %u^2 x %u^2\n", ist, iuv);
      t0 = Clock::now();
      const auto box = ls::fit_box_slabs(ls::test::near_field_volume, {ist, ist}, {iuv, iuv});
      Illum illum(ls::capture<ls::Rgb<ls::Half>>(room, std::vector<ls::TwoPlane>(box.begin(), box.end()),
                                                 ls::test::near_field_volume, ls::test::Sky{},
                                                 ls::CaptureOptions{c.exec, 1}),
                  env);
      // no free volume for the frames, as `lightslab render` draws them (and as its
      // `capture --target-psnr` assumes, choosing from these rows): a background line that passes
      // by the volume reads the light field, not the map seen from the centre. Measured on these
      // rooms (6 x 24^2 x 32^2, means over the three views): near walls 20.4 -> 28.3 dB without the
      // volume (the map's parallax), far walls 30.3 -> 29.8.
      const double cap_s = seconds_since(t0);
      t0 = Clock::now();
      const auto r4 = std::move(ls::bake(tracer, slab, bo, ls::AtlasRay4Code<ls::Half>{illum.atlas()}).slabs[0]);
      const double r4_s = seconds_since(t0);
      for (const View& v : views) {
        Point p = base("light field 6 x " + std::to_string(ist) + "^2 x " + std::to_string(iuv) + "^2 (Ray4 codes)");
        p.code = "ray4";
        p.illumination = "light_field";
        p.illum_st = ist;
        p.illum_uv = iuv;
        p.bake_s = r4_s + cap_s + env_s;
        ls::TwoPassRenderer<std::decay_t<decltype(r4)>, Refl, Illum> r(r4, nullptr, illum);
        measure_frames(c, v, room_reference(v), r4.size_bytes() + (illum.size_bytes() - env.size_bytes()), p,
                       [&]() -> const ls::RenderedFrame& { return r.render(v.cam, ls::shading::Refract{}, c.exec); });
      }
    }
    c.refs.clear();
  }

  // ---- output ----------------------------------------------------------------------------------
  const std::string cpu = lightslab_bench::cpu_model();
  const std::string machine = cpu + ", " + std::to_string(threads) + " threads, CPU backend (TwoPassRenderer)" +
                              (gl_name.empty() ? std::string() : "; GL rows: " + gl_name);
  {
    std::ofstream f(out / "report.csv");
    f << "scene,hdri,camera,axis,config,code,precision,st,uv,vq_k,mib,bake_s,frame_ms,ref_ms,speedup,psnr_8bit,ssim,"
         "max_error,backend,material,slab,illumination,illum_st,illum_uv\n";
    for (const Point& p : c.points) {
      char b[768];
      std::snprintf(b, sizeof b, "%s,%s,%d,%s,%s,%s,%s,%u,%u,%u,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.5f,%.5f,%s,%s,%s,%s,%u,%u\n",
                    p.scene.c_str(), p.hdri.c_str(), p.camera, p.axis.c_str(), p.config.c_str(), p.code.c_str(),
                    p.precision.c_str(), p.st, p.uv, p.vq_k, p.mib, p.bake_s, p.frame_ms, p.ref_ms, p.ref_ms / p.frame_ms,
                    p.m.psnr_8bit, p.m.ssim, p.m.max_error, p.backend.c_str(), p.material.c_str(), p.slab.c_str(),
                    p.illumination.c_str(), p.illum_st, p.illum_uv);
      f << b;
    }
  }
  struct Agg {
    std::string scene, axis, config;
    double mib = 0, bake_s = 0, frame = 0, ref = 0, psnr = 0, worst = 1e9, ssim = 0;
    int n = 0;
  };
  std::vector<Agg> aggs;
  for (const Point& p : c.points) {
    auto it = std::find_if(aggs.begin(), aggs.end(), [&](const Agg& a) {
      return a.scene == p.scene && a.axis == p.axis && a.config == p.config;
    });
    if (it == aggs.end()) {
      aggs.push_back({p.scene, p.axis, p.config});
      it = aggs.end() - 1;
    }
    it->mib = p.mib;
    it->bake_s = p.bake_s;
    it->frame += p.frame_ms;
    it->ref += p.ref_ms;
    it->psnr += p.m.psnr_8bit;
    it->ssim += p.m.ssim;
    it->worst = std::min(it->worst, p.m.psnr_8bit);
    ++it->n;
  }
  const double total_s = seconds_since(t_start);
  {
    std::ofstream f(out / "report.md");
    char b[1024];
    f << "# lightslab speed against error\n\n";
    std::snprintf(b, sizeof b,
                  "Machine: %s; %s; frames %u x %u; the whole run took %.0f s (load average %s at the start, %s at "
                  "the end: other work on the machine slows the time columns, not the errors). Regenerate: "
                  "`bench/report%s`.\n\n",
                  machine.c_str(), now_utc().c_str(), c.size, c.size, total_s, load_start.c_str(), loadavg().c_str(),
                  c.quick ? " --quick" : "");
    f << b;
    f << "Each row: one configuration of one scene, over " << hdris.size() * cams.size() << " views ("
      << cams.size() << " cameras in each of " << hdris.size() << " HDRIs; the room scenes: 3 cameras under their sky); PSNR on 8-bit sRGB against the direct Embree reference of the same view "
         "in the same run (mean and worst), SSIM mean, frame and reference ms means of medians, speed-up = ref / "
         "frame. Every point is in report.csv.\n\n";
    f << "| scene | axis | configuration | MiB | bake s | frame ms | ref ms | speed-up | PSNR mean dB | PSNR worst dB | SSIM |\n";
    f << "|---|---|---|--:|--:|--:|--:|--:|--:|--:|--:|\n";
    for (const Agg& a : aggs) {
      std::snprintf(b, sizeof b, "| %s | %s | %s | %.1f | %.2f | %.2f | %.2f | %.2fx | %.2f | %.2f | %.4f |\n",
                    a.scene.c_str(), a.axis.c_str(), a.config.c_str(), a.mib, a.bake_s, a.frame / a.n, a.ref / a.n,
                    a.ref / a.frame, a.psnr / a.n, a.worst, a.ssim / a.n);
      f << b;
    }
  }
  const glm::vec3 colours[5] = {{0.85f, 0.33f, 0.1f}, {0.1f, 0.45f, 0.8f}, {0.2f, 0.65f, 0.25f}, {0.6f, 0.3f, 0.7f},
                                {0.55f, 0.45f, 0.1f}};
  std::vector<Series> by_time, by_memory;
  std::vector<std::string> all_scenes = scene_names;
  all_scenes.insert(all_scenes.end(), room_names.begin(), room_names.end());
  for (std::size_t k = 0; k < all_scenes.size(); ++k) {
    Series t{all_scenes[k], colours[k % 5], {}}, m{all_scenes[k], colours[k % 5], {}};
    double ref = 0.0;
    int refs = 0;
    for (const Agg& a : aggs)
      if (a.scene == all_scenes[k] && !(a.axis == "uv" && a.config.find("16^2 x 128^2") != std::string::npos)) {
        t.xy.push_back({a.frame / a.n, a.psnr / a.n});
        m.xy.push_back({a.mib, a.psnr / a.n});
        ref += a.ref / a.n;
        ++refs;
      }
    t.marker_x = refs ? ref / refs : 0.0;
    by_time.push_back(t);
    by_memory.push_back(m);
  }
  const std::string sub = machine + "\n" + now_utc() + "; mean over " + std::to_string(hdris.size() * cams.size()) +
                          " views per point (the room scenes: 3)";
  plot(out / "report-error-time.png", "lightslab: error against frame time (one point per configuration)", sub,
       "frame ms (log; dashed: the direct Embree trace of the same views)", by_time);
  plot(out / "report-error-memory.png", "lightslab: error against field memory (one point per configuration)", sub,
       "field MiB, illumination light fields included (log)", by_memory);
  std::printf("wrote %s, %s, %s and %s (%zu points, %.0f s)\n", (out / "report.csv").string().c_str(),
              (out / "report.md").string().c_str(), (out / "report-error-time.png").string().c_str(),
              (out / "report-error-memory.png").string().c_str(), c.points.size(), total_s);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "report_bench: %s\n", e.what());
  return 1;
}
