// SPDX-License-Identifier: MIT
// REQUIRES: embree mesh oiio
// Which slab placement gives the most accurate image for a given sample budget: an experiment,
// a plain main() that prints one table (bench/results/slab_accuracy.txt holds a run).
//
// The object is the demo's: the shipped Stanford bunny (examples/data/bunny.obj, smooth vertex
// normals), scaled to the unit bounding sphere of its box at the origin, solid glass of IOR 1.5,
// up to 8 interactions per path, in examples/data/studio.exr. Each field is a
// LightField<Covered<Direction3<float>>, TwoPlane> baked with lightslab::bake (one row uses Half),
// rendered by TwoPassRenderer (shading::Refract, quadrilinear codes, lat-long lookups) and
// compared with render_reference of the SAME camera: 512 x 512, 36 degrees vertical field of
// view, looking at the centre, eye about 3.6 radii away (the demo's framing; the demo's eye is
// (0.137, 0.213, 3.6)).
//
// Slabs:
//  - fit_slab: the automatic slab (viewers on +Z within 35 degrees), (s,t) plane touching the
//    sphere, (u,v) through the centre, with the camera at the demo's eye;
//  - fit_view_slab: the (s,t) plane is the plane of eye points, through the demo's eye, over a
//    square of half-size `half` radii; (u,v) at height `uv_h` radii above the centre. The camera's
//    eye is on that plane, at (s,t) grid position (16.37, 16.61) ("between": between samples, the
//    eye centre itself is at 15.5, 15.5), or exactly on the sample (17, 17) ("node").
//
// Partial bakes. A camera whose eye lies on the (s,t) plane sends every ray through one (s,t)
// point, so its lookups touch only the 2 x 2 (s,t) samples around it. The view-slab rows bake only
// the (s,t) rows that the cameras need (BakePart, the library's split bake: a sample depends only
// on its own line, so the baked samples are bit-identical to a whole bake's, and the rest are never
// read); each row checks that every camera ray stays inside the baked rows, and one row ("check")
// bakes the whole field to show the same numbers. "bake s" is the time of the part baked, "full s"
// the same rate over the whole field. The rows with (s,t) 8 x 8 over 7/31 of the region have the
// same (s,t) spacing as 32 x 32 (and the camera the same offset from its samples), so they stand
// for 32 x 32 fields whose (u,v) planes would not fit in memory here (32 x 32 x 1024^2 floats is
// 16 GiB); a row at 256 shows that the equivalence holds.
//
// Columns: PSNR8 (psnr_8bit: tone-mapped 8-bit images), PSNRlin (linear, peak 1), SSIM
// (render/metrics.hpp); then where the error is: pixels are "silhouette" where the field's
// coverage is strictly between 0 and 1 or the field and the reference disagree about coverage,
// "interior" where both say covered, "background" where both say missed (exact by construction);
// for each, its pixel count, its own PSNR8 (mean over its pixels) and its share of the image's
// total 8-bit squared error; "top1%" is the share of the interior's error held by its worst 1% of
// pixels. "hard" is a what-if, not the renderer: the PSNR8 the same lookups would give if pass 2
// composited with a hard edge (object where the interpolated coverage >= 0.5, background elsewhere)
// instead of blending, to match a reference that point-samples each pixel. "out" counts camera
// rays that hit the object but are outside the slab. LF ms / ref ms: median frame times of the
// two-pass render (5 runs) and of the direct Embree reference (3 runs), 2 threads.
//   slab_accuracy_bench [--images DIR] [--quick]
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
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ls = lightslab;
using Clock = std::chrono::steady_clock;

namespace {

constexpr std::uint32_t kImage = 512;
constexpr float kFov = 36.0f;
const glm::vec3 kDemoEye{0.137f, 0.213f, 3.6f};
constexpr float kFull = 1.0f - 1e-4f, kNone = 1e-4f;  // coverage tolerances (weights sum to 1 in float)

std::filesystem::path data_dir() {
#ifdef LIGHTSLAB_BENCH_DATA
  return LIGHTSLAB_BENCH_DATA;
#else
  return std::filesystem::path(__FILE__).parent_path().parent_path() / "examples" / "data";
#endif
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double psnr8(double se, std::size_t n) {
  if (n == 0) return std::nan("");
  return ls::detail::psnr_of(se / (3.0 * static_cast<double>(n)), 255.0);
}

struct World {
  ls::Scene& scene;
  const ls::Tracer& tracer;
  ls::TraceOptions trace;
  ls::Sphere bound;
  const ls::EnvironmentMap<ls::LatLong>& env;
  ls::Parallel exec;
  std::optional<std::filesystem::path> images;
};

ls::PinholeCamera camera_at(const World& w, const glm::vec3& eye) {
  return ls::PinholeCamera(eye, w.bound.center, {0.0f, 1.0f, 0.0f}, kFov, kImage, kImage);
}

// The direct reference of a camera, cached by eye (several fields share a camera).
struct Reference {
  glm::vec3 eye;
  ls::ReferenceImage image;
  double ms = 0.0;
  std::vector<std::uint8_t> simple;  // per pixel: the path entered and left with 2 refractions
  std::vector<glm::vec3> aa;         // the 4 x 4 supersampled reference, box-filtered to kImage
};

constexpr std::uint32_t kAA = 4;

// The mean of each kAA x kAA block of a (kAA kImage)^2 image.
std::vector<glm::vec3> downsample(const std::vector<glm::vec3>& big) {
  std::vector<glm::vec3> out(std::size_t{kImage} * kImage, glm::vec3(0.0f));
  const std::uint32_t W = kAA * kImage;
  for (std::uint32_t y = 0; y < W; ++y)
    for (std::uint32_t x = 0; x < W; ++x) out[(y / kAA) * kImage + x / kAA] += big[std::size_t{y} * W + x];
  for (auto& p : out) p /= float(kAA * kAA);
  return out;
}

ls::PinholeCamera aa_camera_at(const glm::vec3& eye, const glm::vec3& target) {
  return ls::PinholeCamera(eye, target, {0.0f, 1.0f, 0.0f}, kFov, kAA * kImage, kAA * kImage);
}
std::vector<std::unique_ptr<Reference>> g_references;

const Reference& reference_for(World& w, const glm::vec3& eye) {
  for (const auto& r : g_references)
    if (r->eye == eye) return *r;
  auto r = std::make_unique<Reference>();
  r->eye = eye;
  const ls::PinholeCamera cam = camera_at(w, eye);
  const auto env_fn = [&](const glm::vec3& d) { return w.env.lookup(d).value; };
  std::vector<double> t;
  for (int i = 0; i < 3; ++i) {
    const auto t0 = Clock::now();
    r->image = ls::render_reference(w.scene, cam, env_fn, ls::shading::Refract{}, w.trace, w.exec);
    t.push_back(1e3 * seconds_since(t0));
  }
  r->ms = median(t);
  // The kind of path behind each pixel (traced again: the reference keeps only its colour).
  const std::vector<ls::Ray> rays = cam.generate();
  std::vector<ls::TraceResult> res(rays.size());
  w.tracer.trace(rays, res);
  r->simple.resize(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i)
    r->simple[i] = res[i].end == ls::PathEnd::exit && res[i].interactions == 2;
  const ls::ReferenceImage big =
      ls::render_reference(w.scene, aa_camera_at(eye, w.bound.center), env_fn, ls::shading::Refract{}, w.trace, w.exec);
  r->aa = downsample(big.pixels);
  g_references.push_back(std::move(r));
  return *g_references.back();
}

struct Row {
  std::string label;
  std::uint32_t st = 0, uv = 0;
  float half = 0.0f, uv_h = 0.0f;  // view slabs: region half-size and (u,v) height, radii
  std::string eye;
  double mib = 0.0, bake_s = 0.0, full_s = 0.0;
  double lf_ms = 0.0, ref_ms = 0.0;
  ls::ImageMetrics m;
  std::size_t sil_px = 0, int_px = 0, bg_px = 0;
  double sil_psnr = 0, int_psnr = 0, sil_share = 0, int_share = 0, bg_share = 0, int_top1 = 0, hard = 0;
  double simple_psnr = 0, multi_share = 0, aa = 0, peak = 1;
  std::size_t simple_px = 0;
  std::size_t outside = 0, unbaked = 0;
};

void print_header() {
  std::printf("%-26s %3s %4s %6s %4s %-7s %5s %6s %6s %6s %6s %6s %6s %5s | %5s %6s %5s | %5s %6s %5s %5s %6s %5s |"
              " %6s %6s %3s\n",
              "field", "st", "uv", "half", "uv_h", "eye", "MiB", "bake s", "full s", "LF ms", "ref ms", "PSNR8",
              "PSNRln", "SSIM", "silpx", "PSNR8", "share", "intpx", "PSNR8", "share", "top1%", "2-ref", "multi",
              "hard", "aa4x4", "out");
}

void print_row(const Row& r) {
  char half[16] = "-", uvh[16] = "-";
  if (r.half > 0.0f) {
    std::snprintf(half, sizeof half, "%.3g", double(r.half));
    std::snprintf(uvh, sizeof uvh, "%+.2g", double(r.uv_h));
  }
  std::printf("%-26s %3u %4u %6s %4s %-7s %5.0f %6.1f %6.1f %6.2f %6.2f %6.2f %6.2f %5.3f | %5zu %6.2f %5.2f | %5zu "
              "%6.2f %5.2f %5.2f %6.2f %5.2f | %6.2f %6.2f %3zu%s\n",
              r.label.c_str(), r.st, r.uv, half, uvh, r.eye.c_str(), r.mib, r.bake_s, r.full_s, r.lf_ms, r.ref_ms,
              r.m.psnr_8bit, r.m.psnr_linear, r.m.ssim, r.sil_px, r.sil_psnr, r.sil_share, r.int_px, r.int_psnr,
              r.int_share, r.int_top1, r.simple_psnr, r.multi_share, r.hard, r.aa, r.outside,
              r.unbaked ? "  UNBAKED ROWS READ" : "");
  std::fflush(stdout);
}

float srgb(float x) {
  x = std::clamp(x, 0.0f, 1.0f);
  return x <= 0.0031308f ? 12.92f * x : 1.055f * std::pow(x, 1.0f / 2.4f) - 0.055f;
}

void write_images(const World& w, const std::string& stem, const std::vector<glm::vec3>& lf,
                  const std::vector<glm::vec3>& ref) {
  ls::Image img(3 * kImage, kImage, 3);
  for (std::uint32_t y = 0; y < kImage; ++y)
    for (std::uint32_t x = 0; x < kImage; ++x)
      for (int c = 0; c < 3; ++c) {
        const float a = srgb(lf[y * kImage + x][c]), b = srgb(ref[y * kImage + x][c]);
        img.pixel(x, y)[c] = a;
        img.pixel(kImage + x, y)[c] = b;
        img.pixel(2 * kImage + x, y)[c] = std::min(1.0f, 4.0f * std::abs(a - b));
      }
  std::string name = stem;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  ls::write_image(*w.images / (name + ".png"), img);
}

// Renders the field from the camera, measures it against the reference, fills the row's image columns.
template <class Field>
void measure(World& w, const Field& field, const glm::vec3& eye, ls::RowRange baked, Row& row) {
  const ls::PinholeCamera cam = camera_at(w, eye);
  const Reference& ref = reference_for(w, eye);
  ls::TwoPassRenderer<Field, Field, ls::EnvironmentMap<ls::LatLong>> renderer(field, nullptr, w.env);
  std::vector<double> t;
  for (int i = 0; i < 5; ++i) {
    const auto t0 = Clock::now();
    renderer.render(cam, ls::shading::Refract{}, w.exec);
    t.push_back(1e3 * seconds_since(t0));
  }
  const ls::RenderedFrame& f = renderer.frame();
  row.lf_ms = median(t);
  row.ref_ms = ref.ms;
  float peak = 0.0f;
  for (const glm::vec3& p : ref.image.pixels) peak = std::max({peak, p.x, p.y, p.z});
  row.peak = peak;
  row.m = ls::compare_images(f.pixels, ref.image.pixels, kImage, kImage, peak);

  const std::size_t n = f.pixels.size();
  const ls::TwoPlane& slab = field.param();
  double se_sil = 0, se_int = 0, se_bg = 0, se_hard = 0, se_simple = 0, se_multi = 0;
  std::vector<double> int_se;
  for (std::size_t i = 0; i < n; ++i) {
    const ls::Ray ray = cam.ray(static_cast<std::uint32_t>(i % kImage), static_cast<std::uint32_t>(i / kImage));
    const float c = f.coverage[i];
    const bool hit = ref.image.coverage[i] > 0.5f;
    const ls::Encoded<4> e = slab.encode(ray);
    if (hit && e.status != ls::QueryStatus::ok) ++row.outside;
    if (e.status == ls::QueryStatus::ok) {  // the (s,t) rows this lookup reads must have been baked
      const float gt = slab.to_grid(e.coord).w;
      const auto r0 = static_cast<std::uint32_t>(std::floor(gt));
      const std::uint32_t r1 = gt > float(r0) ? r0 + 1 : r0;
      if (r0 < baked.begin || r1 >= baked.end) ++row.unbaked;
    }
    double se = 0, se_h = 0;
    const glm::vec3 bg = w.env.lookup(ray.direction).value;
    // The hard-edge what-if: recover the shaded value from the blend, keep it or the background.
    glm::vec3 hard = bg;
    if (c >= 0.5f) hard = c < 1.0f ? (f.pixels[i] - (1.0f - c) * bg) / c : f.pixels[i];
    for (int k = 0; k < 3; ++k) {
      const double b8 = ls::detail::to_8bit(ref.image.pixels[i][k]);
      const double d = ls::detail::to_8bit(f.pixels[i][k]) - b8, dh = ls::detail::to_8bit(hard[k]) - b8;
      se += d * d;
      se_h += dh * dh;
    }
    se_hard += se_h;
    const bool sil = (c > kNone && c < kFull) || ((c > kNone) != hit);
    if (sil) {
      ++row.sil_px;
      se_sil += se;
    } else if (hit) {
      ++row.int_px;
      se_int += se;
      int_se.push_back(se);
      if (ref.simple[i]) {
        ++row.simple_px;
        se_simple += se;
      } else {
        se_multi += se;
      }
    } else {
      ++row.bg_px;
      se_bg += se;
    }
  }
  const double total = se_sil + se_int + se_bg;
  row.sil_psnr = psnr8(se_sil, row.sil_px);
  row.int_psnr = psnr8(se_int, row.int_px);
  row.sil_share = total > 0 ? se_sil / total : 0.0;
  row.int_share = total > 0 ? se_int / total : 0.0;
  row.bg_share = total > 0 ? se_bg / total : 0.0;
  std::sort(int_se.begin(), int_se.end(), std::greater<>());
  double top = 0;
  for (std::size_t i = 0; i < int_se.size() / 100; ++i) top += int_se[i];
  row.int_top1 = se_int > 0 ? top / se_int : 0.0;
  row.hard = psnr8(se_hard, n);
  row.simple_psnr = psnr8(se_simple, row.simple_px);
  row.multi_share = se_int > 0 ? se_multi / se_int : 0.0;
  if (w.images) write_images(w, row.label + "_" + row.eye, f.pixels, ref.image.pixels);
  // The antialiased what-if: both images 4 x 4 supersampled and box-filtered.
  {
    const ls::PinholeCamera big = aa_camera_at(eye, w.bound.center);
    const std::vector<glm::vec3> lf_aa = downsample(renderer.render(big, ls::shading::Refract{}, w.exec).pixels);
    row.aa = ls::compare_images(lf_aa, ref.aa, kImage, kImage, 1.0).psnr_8bit;
  }
}

// The smallest part of the t rows holding rows [lo, hi].
ls::BakePart part_for_rows(std::uint32_t nt, std::uint32_t lo, std::uint32_t hi) {
  for (std::uint32_t n = nt; n >= 1; --n)
    for (std::uint32_t i = 0; i < n; ++i) {
      const ls::RowRange r = ls::PartRange{i, n}.t_rows(nt);
      if (r.begin <= lo && r.end > hi) return {i, n};
    }
  return {};
}

struct Eye {
  std::string name;
  glm::vec2 grid;  // (s,t) grid position of the camera's eye
};

const std::vector<Eye> kBetween{{"between", {16.37f, 16.61f}}};
const std::vector<Eye> kBoth{{"between", {16.37f, 16.61f}}, {"node", {17.0f, 17.0f}}};

// Bakes the part of `slab` that the eyes need (or all of it) and measures each eye.
template <class Code>
std::vector<Row> run_slab(World& w, const std::string& label, const ls::TwoPlane& slab, const std::vector<Eye>& eyes,
                          float half, float uv_h, bool whole = false) {
  const auto ext = slab.extents();
  std::uint32_t lo = ext[3], hi = 0;
  for (const Eye& e : eyes) {
    lo = std::min(lo, static_cast<std::uint32_t>(std::max(0.0f, std::floor(e.grid.y - 0.01f))));
    hi = std::max(hi, std::min(ext[3] - 1, static_cast<std::uint32_t>(std::floor(e.grid.y + 0.01f)) + 1));
  }
  ls::BakeOptions opt;
  opt.exec = w.exec;
  opt.part = whole ? ls::BakePart{} : part_for_rows(ext[3], lo, hi);
  const auto t0 = Clock::now();
  auto baked = ls::bake<Code>(w.tracer, slab, opt);
  const double s = seconds_since(t0);
  const auto& field = baked.slabs[0];
  const double total_lines = double(field.size());
  std::vector<Row> rows;
  for (const Eye& e : eyes) {
    Row row;
    row.label = label;
    row.st = ext[2];
    row.uv = ext[0];
    row.half = half;
    row.uv_h = uv_h;
    row.eye = e.name;
    row.mib = field.size_bytes() / 1048576.0;
    row.bake_s = s;
    row.full_s = s * total_lines / double(baked.stats.lines);
    const glm::vec3 eye = slab.st_point(slab.from_grid({0.0f, 0.0f, e.grid.x, e.grid.y}));
    measure(w, field, eye, opt.part.t_rows(ext[3]), row);
    print_row(row);
    rows.push_back(row);
  }
  return rows;
}

using Float = ls::Covered<ls::Direction3<float>>;
using HalfCode = ls::Covered<ls::Direction3<ls::Half>>;

std::vector<Row> view(World& w, const std::string& label, std::uint32_t st, std::uint32_t uv, float half,
                      float uv_h, const std::vector<Eye>& eyes = kBetween, bool whole = false, bool half_code = false) {
  const ls::TwoPlane slab = ls::fit_view_slab(w.bound, kDemoEye, half * w.bound.radius, {st, st}, {uv, uv}, uv_h);
  return half_code ? run_slab<HalfCode>(w, label, slab, eyes, half, uv_h, whole)
                   : run_slab<Float>(w, label, slab, eyes, half, uv_h, whole);
}

// (s,t) 8 x 8 with the spacing of 32 x 32 over `half` (the camera at the same offset from its samples).
std::vector<Row> view_equivalent8(World& w, const std::string& label, std::uint32_t uv, float half, float uv_h) {
  const float h8 = half * 7.0f / 31.0f;
  const ls::TwoPlane slab = ls::fit_view_slab(w.bound, kDemoEye, h8 * w.bound.radius, {8, 8}, {uv, uv}, uv_h);
  // 16.37 - 15.5 = 0.87 samples from the centre in 32 x 32; the centre of 8 x 8 is 3.5.
  return run_slab<Float>(w, label, slab, {{"between", {4.37f, 4.61f}}}, h8, uv_h);
}

}  // namespace

int main(int argc, char** argv) try {
  bool quick = false;
  std::optional<std::filesystem::path> images;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") quick = true;
    else if (a == "--images" && i + 1 < argc) images = argv[++i];
    else {
      std::fprintf(stderr, "usage: slab_accuracy_bench [--images DIR] [--quick]\n");
      return 2;
    }
  }
  const auto start = Clock::now();
  const ls::EnvironmentMap<ls::LatLong> env = ls::load_environment(data_dir() / "studio.exr");
  ls::Scene scene;
  ls::TriangleMesh mesh = ls::load_mesh(data_dir() / "bunny.obj");
  if (!mesh.has_normals()) mesh.compute_vertex_normals();
  const std::size_t triangles = mesh.triangle_count();
  {
    const ls::Bounds3 b = mesh.bounds();
    const float s = 1.0f / b.radius();
    glm::mat4 m(s);
    m[3] = glm::vec4(-s * b.center(), 1.0f);
    scene.add(std::move(mesh), ls::Material::glass(1.5f), m);
  }
  const ls::TraceOptions trace{.max_interactions = 8};
  const ls::Tracer tracer(scene, trace);
  World w{scene, tracer, trace, {scene.bounds().center(), scene.bounds().radius()}, env, {}, images};
  if (images) std::filesystem::create_directories(*images);

  std::time_t now = std::time(nullptr);
  char date[64];
  std::strftime(date, sizeof date, "%Y-%m-%dT%H:%MZ", std::gmtime(&now));
  std::printf("slab_accuracy_bench, %s, %u threads: glass bunny.obj (%zu triangles, IOR 1.5, up to %u interactions) "
              "in studio.exr,\n%u x %u, fov %.0f, eye ~3.6 r from the centre, shading::Refract, "
              "Covered<Direction3<float>> unless noted\n",
              date, ls::hardware_threads(), triangles, trace.max_interactions, kImage, kImage, double(kFov));
  print_header();

  std::vector<Row> all;
  auto add = [&](std::vector<Row> r) { all.insert(all.end(), r.begin(), r.end()); };
  // (a) the automatic slab
  std::printf("-- (a) fit_slab (+Z, 35 deg): (s,t) touching the sphere, (u,v) through the centre\n");
  {
    const ls::TwoPlane slab = ls::fit_slab(w.bound, {0, 0, 1}, ls::default_slab_half_angle, {32, 32}, {256, 256});
    ls::BakeOptions opt;
    opt.exec = w.exec;
    const auto t0 = Clock::now();
    auto baked = ls::bake<Float>(w.tracer, slab, opt);
    Row row;
    row.label = "fit_slab 35deg";
    row.st = 32;
    row.uv = 256;
    row.eye = "demo";
    row.mib = baked.slabs[0].size_bytes() / 1048576.0;
    row.bake_s = row.full_s = seconds_since(t0);
    measure(w, baked.slabs[0], kDemoEye, {0, 32}, row);
    print_row(row);
    all.push_back(row);
  }
  // (b), (c) view slabs: the size of the eye region
  std::printf("-- (b) fit_view_slab, eye between (s,t) samples, and (c) on a sample: region half-size (radii)\n");
  const std::vector<float> halves = quick ? std::vector<float>{0.05f, 0.2f} : std::vector<float>{0.02f, 0.05f, 0.1f, 0.2f, 0.5f};
  for (const float h : halves) add(view(w, "view", 32, 256, h, 0.0f, kBoth));
  // (d) the height of the (u,v) plane
  std::printf("-- (d) fit_view_slab: height of the (u,v) plane above the centre (radii; +1 = front of the sphere)\n");
  for (const float half : quick ? std::vector<float>{0.2f} : std::vector<float>{0.05f, 0.2f, 0.5f})
    for (const float uvh : {-0.5f, 0.5f, 1.0f}) add(view(w, "view uv height", 32, 256, half, uvh));
  // (e) (u,v) resolution
  std::printf("-- (e) fit_view_slab: (u,v) resolution (8x8 rows: the (s,t) spacing of 32x32, see the header)\n");
  for (const float half : quick ? std::vector<float>{0.2f} : std::vector<float>{0.05f, 0.2f}) {
    add(view(w, "view uv 384", 32, 384, half, 0.0f));
    add(view(w, "view uv 512", 32, 512, half, 0.0f));
  }
  add(view_equivalent8(w, "view st8-equiv (check)", 256, 0.05f, 0.0f));
  add(view_equivalent8(w, "view st8-equiv uv 1024", 1024, 0.05f, 0.0f));
  // (f) the same budget split differently
  std::printf("-- (f) fit_view_slab, about 67 M samples split between (s,t) and (u,v), region 0.2 r\n");
  add(view(w, "view budget", 16, 362, 0.2f, 0.0f, {{"between", {8.37f, 8.61f}}}));
  add(view(w, "view budget", 64, 181, 0.2f, 0.0f, {{"between", {32.37f, 32.61f}}}));
  // (g) storage precision, (h) the partial bake against the whole one
  std::printf("-- (g) Half storage; (h) the whole field baked (must match the partial bake above)\n");
  add(view(w, "view Half", 32, 256, 0.2f, 0.0f, kBetween, false, true));
  if (!quick) add(view(w, "view whole bake (check)", 32, 256, 0.2f, 0.0f, kBetween, true));

  std::size_t unbaked = 0;
  for (const Row& r : all) unbaked += r.unbaked;
  std::printf("(PSNR8/PSNRln/SSIM: whole image; sil/int: silhouette and interior pixels, their PSNR8 and share of the "
              "squared error; background pixels are exact: their share is %.3f at most)\n",
              [&] {
                double m = 0;
                for (const Row& r : all) m = std::max(m, r.bg_share);
                return m;
              }());
  double pmin = 1e30, pmax = 0;
  for (const Row& r : all) pmin = std::min(pmin, r.peak), pmax = std::max(pmax, r.peak);
  std::printf("(PSNRln: linear radiance, peak = the reference's largest channel value, %.1f to %.1f)\n", pmin, pmax);
  std::printf("total %.0f s; %zu lookups read unbaked rows\n", seconds_since(start), unbaked);
  return unbaked ? 1 : 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "slab_accuracy_bench: %s\n", e.what());
  return 1;
}
