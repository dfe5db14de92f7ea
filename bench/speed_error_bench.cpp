// SPDX-License-Identifier: MIT
// REQUIRES: embree mesh oiio
// The speed-against-error table of issue 4: a plain main() that prints one Markdown table
// (bench/results/speed_error.md holds a run), and the same rows as CSV with --csv FILE.
//
// Scene: the shipped Stanford bunny (examples/data/bunny.obj, smooth vertex normals), scaled and
// moved into the unit sphere at the origin (as examples/common/configured.hpp's add_normalized),
// solid glass of IOR 1.5, up to 8 interactions per path, in examples/data/city.exr. Camera: the
// examples' view between (s,t) samples, eye (0.137, 0.213, 3.6), looking at the origin, +Y up, 36
// degrees vertical field of view, 512 x 512 (128 x 128 with --quick).
//
// Each row is one geometry field, varied one axis at a time around the centre configuration
// Covered<Direction3<Half>> at 32 x 32 (s,t) x 256 x 256 (u,v):
//   - (s,t) resolution 16, 32, 64 at (u,v) 256;
//   - (u,v) resolution 128, 256, 512 at (s,t) 32;
//   - the scalar of Covered<Direction3<T>>: float, Half, Unorm16, Unorm8, at 32 / 256;
//   - coordinate codes Covered<TexCoord2<Half>> (EnvCoordCode, pass 2 a plain texture read) in a
//     LatLong map and in an Octahedral one, at 32 / 256. Their environment is the lat-long source
//     resampled into that parameterization (ls::resample at about the source's texel count, as
//     configured.hpp's environment_in does; LatLong: the source itself), and their reference is
//     traced through that same map, so the error is the light field's alone. Parabolic codes are
//     left out: a parabolic map holds one hemisphere, and a viewer on +Z sees refracted
//     directions on both sides.
// Precisions are not baked one by one: each resolution is baked once as Covered<Direction3<float>>
// and converted sample by sample into the other scalars, encode of the float sample's value and
// coverage, which is exactly what bake<Covered<Direction3<T>>> stores (bake_code encodes the
// traced direction, float, with coverage 0 or 1). A check at the start bakes a small field at
// every precision directly and compares it byte for byte with the conversion.
//
// Columns: MiB of the field; bake s (2 threads; for a converted field, the float bake it was
// converted from: the trace is the cost, the encoding is not); frame ms: median of 7 renders by
// TwoPassRenderer (shading::Refract, quadrilinear lookups, 2 threads; after one warm-up render), its
// pass 1 (camera rays + field lookups) and pass 2 (environment lookups, compositing) medians; ref
// ms: median of 3 direct Embree traces of the same camera, environment and material
// (render_reference), measured in the same row; speed-up = ref ms / frame ms; the error of the
// light-field frame against that reference (render/metrics.hpp): PSNR of the 8-bit sRGB images,
// PSNR of linear radiance with peak 1, SSIM of the 8-bit luma, largest linear channel error.
//
//   speed_error_bench [--quick] [--csv FILE] [--slab fit|view] [--view-half R] [--view-uv-height H]
//                     [--threads N]
// --slab fit (default): ls::fit_slab, viewers on +Z within ls::default_slab_half_angle. --slab
// view: ls::fit_view_slab, the (s,t) plane through the camera's eye (the eye region's centre is
// the eye, so with an even (s,t) resolution the eye lies midway between the 2 x 2 samples it
// reads), over a square of half-size R radii (default 0.2), the (u,v) plane H radii above the
// centre (default 0).
#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/io/environment.hpp>
#include <lightslab/io/mesh.hpp>
#include <lightslab/lightslab.hpp>
#include <lightslab/param/env_params.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/env_resample.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/two_pass.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <sys/resource.h>

#include "common.hpp"

namespace ls = lightslab;
using Clock = std::chrono::steady_clock;

namespace {

// ---- the slab --------------------------------------------------------------------------------

struct SlabChoice {
  bool view = false;         // --slab view: fit_view_slab through the camera's eye
  glm::vec3 eye{0.0f};       // the camera's eye (the eye region's centre)
  float half = 0.2f;         // eye region half-size, radii
  float uv_height = 0.0f;    // (u,v) plane above the centre, radii
};
SlabChoice g_slab;

/// The slab of every field: by default the library's automatic one (viewers on +Z within 35
/// degrees); with --slab view, the plane of eye points through the camera's eye.
ls::TwoPlane make_slab(const ls::Sphere& bound, unsigned st, unsigned uv) {
  if (g_slab.view)
    return ls::fit_view_slab(bound, g_slab.eye, g_slab.half * bound.radius, {st, st}, {uv, uv}, g_slab.uv_height);
  return ls::fit_slab(bound, {0, 0, 1}, ls::default_slab_half_angle, {st, st}, {uv, uv});
}

// ---- setup -----------------------------------------------------------------------------------

constexpr float kIor = 1.5f, kFov = 36.0f;
constexpr unsigned kMaxInteractions = 8;
const glm::vec3 kEye{0.137f, 0.213f, 3.6f};

std::filesystem::path data_dir() {
#ifdef LIGHTSLAB_BENCH_DATA
  return LIGHTSLAB_BENCH_DATA;
#else
  return std::filesystem::path(__FILE__).parent_path().parent_path() / "examples" / "data";
#endif
}

using F32 = ls::Covered<ls::Direction3<float>>;
using F16 = ls::Covered<ls::Direction3<ls::Half>>;
using U16 = ls::Covered<ls::Direction3<ls::Unorm16>>;
using U8 = ls::Covered<ls::Direction3<ls::Unorm8>>;
using Coord = ls::Covered<ls::TexCoord2<ls::Half>>;
template <class S>
using Field = ls::LightField<S, ls::TwoPlane, ls::Cpu<>>;
using Refl = Field<ls::Covered<ls::Reflection<ls::Half>>>;  // the renderer's (unused) reflection type

using lightslab_bench::cpu_model;
using lightslab_bench::median;
using lightslab_bench::seconds_since;

std::string today() {
  const std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M %Z", std::localtime(&t));
  return buf;
}

std::string loadavg() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a + " " + b + " " + c;
}

struct World {
  ls::Scene scene;
  ls::Sphere bound;
  ls::TraceOptions trace{.max_interactions = kMaxInteractions};
  ls::Parallel exec;
  ls::PinholeCamera camera{kEye, {0, 0, 0}, {0, 1, 0}, kFov, 16, 16};
  std::uint32_t size = 512;
  ls::EnvironmentMap<ls::LatLong> latlong{ls::LatLong(2, 1)};
  std::optional<ls::EnvironmentMap<ls::Octahedral>> octahedral;
  double resample_ms = 0.0;
};

// ---- precision conversion --------------------------------------------------------------------

/// The float field in scalar T: for every sample, encode(its value, its coverage) in the code of
/// T, which is what bake<Covered<Direction3<T>>> stores for the same trace (bake_code: a miss is
/// encode({0, 0}), a path that never got out encode({0, 1}), a hit encode({direction, 1}), the
/// direction a float; the float field holds those floats exactly).
template <class Dst>
Field<Dst> convert(const Field<F32>& src, const ls::Parallel& exec) {
  return lightslab_bench::convert_directions<Dst>(src, exec);
}

template <class S>
bool same_bytes(const Field<S>& a, const Field<S>& b) {
  return a.size_bytes() == b.size_bytes() &&
         std::memcmp(a.storage().data(), b.storage().data(), a.size_bytes()) == 0;
}

/// Bakes a small field at every precision directly and compares it with the conversion.
std::string verify_conversion(World& w, const ls::Tracer& tracer) {
  const ls::TwoPlane slab = make_slab(w.bound, 8, 64);
  ls::BakeOptions bo;
  bo.exec = w.exec;
  const auto f32 = std::move(ls::bake<F32>(tracer, slab, bo).slabs[0]);
  const bool h = same_bytes(convert<F16>(f32, w.exec), ls::bake<F16>(tracer, slab, bo).slabs[0]);
  const bool u16 = same_bytes(convert<U16>(f32, w.exec), ls::bake<U16>(tracer, slab, bo).slabs[0]);
  const bool u8 = same_bytes(convert<U8>(f32, w.exec), ls::bake<U8>(tracer, slab, bo).slabs[0]);
  if (!(h && u16 && u8))
    throw ls::Error(std::string("conversion check failed: f16 ") + (h ? "same" : "DIFFERS") + ", unorm16 " +
                    (u16 ? "same" : "DIFFERS") + ", unorm8 " + (u8 ? "same" : "DIFFERS"));
  return "checked: at 8 x 8 (s,t) x 64 x 64 (u,v) (" + std::to_string(f32.size()) +
         " samples), the conversions to f16, unorm16 and unorm8 are byte-identical to bakes at those precisions";
}

// ---- one row ---------------------------------------------------------------------------------

struct Row {
  int order = 0;  // position in the table
  std::string axis, code, precision;
  unsigned st = 0, uv = 0;
  bool converted = false;
  std::size_t direction_blended = 0;  // coordinate codes: pixels blend::Detect blended as directions
  double mib = 0, bake_s = 0, frame_ms = 0, pass1_ms = 0, pass2_ms = 0, ref_ms = 0;
  ls::ImageMetrics m;
};
std::vector<Row> g_rows;

template <class F, class Env>
void measure(World& w, const F& field, const Env& env, Row row) {
  ls::TwoPassRenderer<F, Refl, Env> renderer(field, nullptr, env);
  renderer.render(w.camera, ls::shading::Refract{}, w.exec);  // warm-up: the buffers
  std::vector<double> total, p1, p2;
  for (int i = 0; i < 7; ++i) {
    const auto t = Clock::now();
    const ls::RenderedFrame& f = renderer.render(w.camera, ls::shading::Refract{}, w.exec);
    total.push_back(seconds_since(t) * 1e3);
    p1.push_back(f.pass1_ms);
    p2.push_back(f.pass2_ms);
  }
  row.frame_ms = median(total);
  row.pass1_ms = median(p1);
  row.pass2_ms = median(p2);
  // The direct reference through the same map, in the same run; after one untimed run, as the
  // frames (a first run pays for page faults on fresh allocations).
  const auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
  ls::ReferenceImage ref;
  row.ref_ms = lightslab_bench::warm_median_ms(
      3, [&] { ls::render_reference_into(ref, w.scene, w.camera, env_fn, ls::shading::Refract{}, w.trace, w.exec); });
  row.mib = double(field.size_bytes()) / 1048576.0;
  row.m = ls::compare_images(renderer.frame().pixels, ref.pixels, w.size, w.size, 1.0);
  row.direction_blended = renderer.frame().direction_blended;
  std::fprintf(stderr, "  %-10s %-8s %3u %4u  %8.1f MiB  frame %7.2f ms  ref %7.2f ms  PSNR %6.2f dB\n",
               row.code.c_str(), row.precision.c_str(), row.st, row.uv, row.mib, row.frame_ms, row.ref_ms,
               row.m.psnr_8bit);
  g_rows.push_back(row);
}

Field<F32> bake_f32(World& w, const ls::Tracer& tracer, unsigned st, unsigned uv, double& seconds) {
  ls::BakeOptions bo;
  bo.exec = w.exec;
  std::fprintf(stderr, "bake Covered<Direction3<float>> %u x %u x %u x %u ...\n", st, st, uv, uv);
  auto r = ls::bake<F32>(tracer, make_slab(w.bound, st, uv), bo);
  seconds = r.stats.seconds;
  return std::move(r.slabs[0]);
}

Row base_row(int order, const std::string& axis, const std::string& code, const std::string& precision, unsigned st,
             unsigned uv, double bake_s, bool converted) {
  Row r;
  r.order = order;
  r.axis = axis;
  r.code = code;
  r.precision = precision;
  r.st = st;
  r.uv = uv;
  r.bake_s = bake_s;
  r.converted = converted;
  return r;
}

// ---- output ----------------------------------------------------------------------------------

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

void print_table(const std::vector<Row>& rows) {
  std::printf("| axis | code | precision | st | uv | MiB | bake s | frame ms | pass1 ms | pass2 ms | ref ms | speed-up "
              "| PSNR 8-bit dB | PSNR lin dB | SSIM | max |\n");
  std::printf("|---|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n");
  for (const Row& r : rows)
    std::printf("| %s | %s | %s%s | %u | %u | %s | %s | %s | %s | %s | %s | %sx | %s | %s | %s | %s |\n",
                r.axis.c_str(), r.code.c_str(), r.precision.c_str(), r.converted ? "*" : "", r.st, r.uv,
                fmt("%.1f", r.mib).c_str(), fmt("%.2f", r.bake_s).c_str(), fmt("%.2f", r.frame_ms).c_str(),
                fmt("%.2f", r.pass1_ms).c_str(), fmt("%.2f", r.pass2_ms).c_str(), fmt("%.2f", r.ref_ms).c_str(),
                fmt("%.2f", r.ref_ms / r.frame_ms).c_str(), fmt("%.2f", r.m.psnr_8bit).c_str(),
                fmt("%.2f", r.m.psnr_linear).c_str(), fmt("%.4f", r.m.ssim).c_str(), fmt("%.3f", r.m.max_error).c_str());
}

void write_csv(const std::filesystem::path& path, const std::vector<Row>& rows) {
  std::FILE* f = std::fopen(path.string().c_str(), "w");
  if (!f) throw ls::Error("cannot write " + path.string());
  std::fprintf(f, "axis,code,precision,converted_from_f32,st,uv,mib,bake_s,frame_ms,pass1_ms,pass2_ms,ref_ms,speedup,"
                  "psnr_8bit,psnr_linear,ssim,max_error\n");
  for (const Row& r : rows)
    std::fprintf(f, "%s,%s,%s,%d,%u,%u,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.4f,%.4f,%.5f,%.5f\n", r.axis.c_str(),
                 r.code.c_str(), r.precision.c_str(), r.converted ? 1 : 0, r.st, r.uv, r.mib, r.bake_s, r.frame_ms,
                 r.pass1_ms, r.pass2_ms, r.ref_ms, r.ref_ms / r.frame_ms, r.m.psnr_8bit, r.m.psnr_linear, r.m.ssim,
                 r.m.max_error);
  std::fclose(f);
}

[[noreturn]] void usage(int code) {
  std::printf("usage: speed_error_bench [--quick] [--csv FILE] [--slab fit|view] [--view-half R] "
              "[--view-uv-height H] [--threads N]\n");
  std::exit(code);
}

}  // namespace

int main(int argc, char** argv) try {
  bool quick = false;
  std::string csv;
  unsigned threads = 2;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw ls::Error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--quick") {
      quick = true;
    } else if (a == "--csv") {
      csv = value();
    } else if (a == "--slab") {
      const std::string v = value();
      if (v == "fit") g_slab.view = false;
      else if (v == "view") g_slab.view = true;
      else throw ls::Error("--slab takes fit or view, not '" + v + "'");
    } else if (a == "--view-half") {
      g_slab.half = std::stof(value());
    } else if (a == "--view-uv-height") {
      g_slab.uv_height = std::stof(value());
    } else if (a == "--threads") {
      threads = static_cast<unsigned>(std::stoul(value()));
    } else if (a == "--help" || a == "-h") {
      usage(0);
    } else {
      std::fprintf(stderr, "speed_error_bench: unknown argument '%s'\n", a.c_str());
      usage(2);
    }
  }
  const auto t_start = Clock::now();
  const std::string load_start = loadavg();

  // Resolutions: the centre and the two axes.
  const unsigned st0 = quick ? 12 : 32, uv0 = quick ? 96 : 256;
  const std::vector<unsigned> st_axis = quick ? std::vector<unsigned>{8, 12, 16} : std::vector<unsigned>{16, 32, 64};
  const std::vector<unsigned> uv_axis =
      quick ? std::vector<unsigned>{64, 96, 128} : std::vector<unsigned>{128, 256, 512};

  World w;
  w.exec = ls::Parallel{.threads = threads};
  w.size = quick ? 128 : 512;
  w.camera = ls::PinholeCamera(kEye, {0, 0, 0}, {0, 1, 0}, kFov, w.size, w.size);
  g_slab.eye = kEye;
  {
    ls::TriangleMesh mesh = ls::load_mesh(data_dir() / "bunny.obj");
    if (!mesh.has_normals()) mesh.compute_vertex_normals();
    const ls::Bounds3 b = mesh.bounds();
    const float s = 1.0f / b.radius();
    glm::mat4 t(s);
    t[3] = glm::vec4(-s * b.center(), 1.0f);
    w.scene.add(std::move(mesh), ls::Material::glass(kIor), t);
  }
  w.scene.commit();
  w.bound = ls::Sphere{w.scene.bounds().center(), w.scene.bounds().radius()};
  const ls::Tracer tracer(w.scene, w.trace);

  std::fprintf(stderr, "load and resample the environment ...\n");
  w.latlong = ls::load_environment(data_dir() / "city.exr");
  {
    const auto t = Clock::now();
    const auto n = static_cast<std::uint32_t>(std::max(16.0, std::round(w.latlong.param().height() * std::sqrt(2.0))));
    w.octahedral.emplace(ls::resample(w.latlong, ls::Octahedral(n, n), {}, w.exec));
    w.resample_ms = seconds_since(t) * 1e3;
  }

  std::fprintf(stderr, "check the precision conversion ...\n");
  const std::string check = verify_conversion(w, tracer);

  // Table order: (s,t) axis, (u,v) axis, precisions, coordinate codes; the centre appears once.
  const std::string dir = "Direction3";
  auto order_of_st = [&](unsigned st) { return 10 + int(std::find(st_axis.begin(), st_axis.end(), st) - st_axis.begin()); };
  auto order_of_uv = [&](unsigned uv) { return 20 + int(std::find(uv_axis.begin(), uv_axis.end(), uv) - uv_axis.begin()); };

  // The centre: float, and its conversions to every precision.
  {
    double bs = 0;
    Field<F32> f32 = bake_f32(w, tracer, st0, uv0, bs);
    measure(w, f32, w.latlong, base_row(30, "precision", dir, "f32", st0, uv0, bs, false));
    {
      const Field<F16> f = convert<F16>(f32, w.exec);
      measure(w, f, w.latlong, base_row(order_of_st(st0), "centre", dir, "f16", st0, uv0, bs, true));
    }
    {
      const Field<U16> f = convert<U16>(f32, w.exec);
      measure(w, f, w.latlong, base_row(32, "precision", dir, "unorm16", st0, uv0, bs, true));
    }
    {
      const Field<U8> f = convert<U8>(f32, w.exec);
      measure(w, f, w.latlong, base_row(33, "precision", dir, "unorm8", st0, uv0, bs, true));
    }
  }
  // The resolution axes, in half floats (the float field freed before the half one is measured).
  auto half_row = [&](unsigned st, unsigned uv, int ord, const std::string& axis) {
    double bs = 0;
    std::optional<Field<F32>> f32(bake_f32(w, tracer, st, uv, bs));
    const Field<F16> f = convert<F16>(*f32, w.exec);
    f32.reset();
    measure(w, f, w.latlong, base_row(ord, axis, dir, "f16", st, uv, bs, true));
  };
  for (const unsigned st : st_axis)
    if (st != st0) half_row(st, uv0, order_of_st(st), "st");
  for (const unsigned uv : uv_axis)
    if (uv != uv0) half_row(st0, uv, order_of_uv(uv), "uv");
  // Coordinate codes, each in its own map's coordinates (baked: a coordinate code is not a
  // conversion of a direction code, it stores coordinates for paths that never got out).
  {
    ls::BakeOptions bo;
    bo.exec = w.exec;
    std::fprintf(stderr, "bake Covered<TexCoord2<Half>> lat_long ...\n");
    auto r = ls::bake(tracer, make_slab(w.bound, st0, uv0), bo, ls::EnvCoordCode<ls::Half, ls::LatLong>{w.latlong.param()});
    measure(w, r.slabs[0], w.latlong, base_row(40, "code", "TexCoord2 LatLong", "f16", st0, uv0, r.stats.seconds, false));
  }
  {
    ls::BakeOptions bo;
    bo.exec = w.exec;
    std::fprintf(stderr, "bake Covered<TexCoord2<Half>> octahedral ...\n");
    auto r = ls::bake(tracer, make_slab(w.bound, st0, uv0), bo,
                      ls::EnvCoordCode<ls::Half, ls::Octahedral>{w.octahedral->param()});
    measure(w, r.slabs[0], *w.octahedral,
            base_row(41, "code", "TexCoord2 Octahedral", "f16", st0, uv0, r.stats.seconds, false));
  }
  std::stable_sort(g_rows.begin(), g_rows.end(), [](const Row& a, const Row& b) { return a.order < b.order; });
  const double total_s = seconds_since(t_start);

  // ---- the report ----
  const auto& ll = w.latlong.param();
  const auto& oct = w.octahedral->param();
  const ls::TwoPlane centre_slab = make_slab(w.bound, st0, uv0);
  std::printf("## Speed against error: glass bunny in city.exr%s\n\n", quick ? " (--quick)" : "");
  std::string command = argv[0];
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  std::printf("- command: `%s` (built with -DCMAKE_BUILD_TYPE=Release -DLIGHTSLAB_BUILD_BENCH=ON: -O3 -march=native)\n",
              command.c_str());
  std::printf("- machine: %s, %u hardware threads, %u used (bakes, renders and references); %s\n", cpu_model().c_str(),
              ls::hardware_threads(), threads, today().c_str());
  std::printf("- scene: examples/data/bunny.obj (normalized to the unit sphere at the origin), glass IOR %.2g, up to %u "
              "interactions; environment examples/data/city.exr, lat-long %u x %u (octahedral rows: resampled to %u x %u "
              "in %.0f ms, and their reference traced through that map)\n",
              double(kIor), kMaxInteractions, ll.extents()[0], ll.extents()[1], oct.extents()[0], oct.extents()[1],
              w.resample_ms);
  std::printf("- camera: eye (0.137, 0.213, 3.6), target origin, fov %.0f, %u x %u; shading::Refract, quadrilinear "
              "codes; bunny bound: centre (%.3g, %.3g, %.3g), radius %.3g\n",
              double(kFov), w.size, w.size, double(w.bound.center.x), double(w.bound.center.y),
              double(w.bound.center.z), double(w.bound.radius));
  // Where the central ray (eye to the origin) crosses the (s,t) grid of the centre's slab.
  const glm::vec4 eg = centre_slab.to_grid(centre_slab.encode(ls::Ray{kEye, -kEye}).coord);
  if (g_slab.view)
    std::printf("- slab: --slab view: fit_view_slab through the eye, half-size %.3g radii, (u,v) plane %.2g radii above "
                "the centre; the eye is on the (s,t) plane, at grid (%.2f, %.2f) of %u x %u\n",
                double(g_slab.half), double(g_slab.uv_height), double(eg[2]), double(eg[3]), st0, st0);
  else
    std::printf("- slab: --slab fit: fit_slab(bound, +Z, %.0f degrees), every view within %.0f degrees of +Z; the "
                "central ray crosses the (s,t) plane at grid (%.2f, %.2f) of %u x %u\n",
                double(ls::default_slab_half_angle), double(ls::default_slab_half_angle), double(eg[2]), double(eg[3]),
                st0, st0);
  std::printf("- precisions: * = not baked at that precision but converted sample by sample from the float bake "
              "(encode of the float sample's value and coverage), which is exactly what baking at that precision "
              "stores; %s. Their bake s is the float bake's (the trace is the cost)\n",
              check.c_str());
  std::printf("- Parabolic coordinate codes are not in the table: a parabolic map holds one hemisphere, a +Z viewer "
              "sees refracted directions on both sides\n");
  std::printf("- frame ms: median of 7 two-pass renders (after a warm-up); pass 1/2 their medians; ref ms: median of "
              "3 render_reference in the same row (after an untimed one); speed-up = ref ms / frame ms; PSNR 8-bit on sRGB of clamped "
              "radiance, PSNR lin on linear radiance (peak 1), SSIM on 8-bit luma, max = largest linear channel "
              "error\n\n");
  print_table(g_rows);
  std::printf("\n");
  for (const Row& r : g_rows)
    if (r.axis == "code")
      std::printf("- %s: %zu of %u pixels blended in direction space (blend::Detect found a seam between their "
                  "taps)\n",
                  r.code.c_str(), r.direction_blended, w.size * w.size);
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  std::printf("- total run time %.0f s, peak resident memory %.2f GiB; load average (1, 5, 15 min) %s at the start, "
              "%s at the end (the machine is shared)\n",
              total_s, double(ru.ru_maxrss) / 1048576.0, load_start.c_str(), loadavg().c_str());
  if (!csv.empty()) write_csv(csv, g_rows);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "speed_error_bench: %s\n", e.what());
  return 1;
}
