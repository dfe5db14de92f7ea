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
// Groups: (a) fit_slab; (b) view slabs by region size, eye between samples, with (c) the eye on a
// sample; (d) the (u,v) plane's height; (e) (u,v) 384 and 512; (e') (u,v) 256 to 4096 (stand-ins,
// below); (f) one budget (~67 M samples) split as 16 x 362, 32 x 256, 64 x 181; (g) Half storage;
// (h) a partial bake against the whole one; (r) the reference against itself: the camera moved by
// a tiny parallel shift, which says how much any field can hope to match a point-sampled
// reference; (s) the same on the analytic glass sphere (no internal reflections); (i) the bunny
// with at most 2 and 4 interactions per path.
//
// Partial bakes. A camera whose eye lies on the (s,t) plane sends every ray through one (s,t)
// point, so its lookups touch only the 2 x 2 (s,t) samples around it. The view-slab rows bake only
// the (s,t) rows that the cameras need (BakePart, the library's split bake: a sample depends only
// on its own line, so the baked samples are bit-identical to a whole bake's, and the rest are never
// read); each row checks that every camera ray stays inside the baked rows (the run fails
// otherwise), and group (h) shows a partial and a whole bake giving the same numbers. "bake s" is
// the time of the part baked, "full s" the same rate over the whole field. The rows "st2-equiv"
// are 2 x 2 (s,t) fields over 1/31 of the region: the same (s,t) spacing as 32 x 32, the camera
// between the samples at the same fractions (0.37, 0.61), so they read the same kind of 2 x 2
// (s,t) neighbourhood and stand for 32 x 32 fields whose (u,v) planes would not fit in memory here
// (32 x 32 x 1024^2 floats is 16 GiB); the row at 256 shows how close the stand-in is.
//
// Columns: PSNR8 (psnr_8bit: tone-mapped 8-bit images), PSNRln (linear radiance, peak = the
// reference's largest value, which the studio's lights make ~3000), SSIM (render/metrics.hpp);
// then where the error is: pixels are "silhouette" where the field's coverage is strictly between
// 0 and 1 or the field and the reference disagree about coverage, "interior" where both say
// covered, "background" where both say missed (exact by construction); for silhouette and
// interior, the pixel count, their own PSNR8 (mean over those pixels) and their share of the
// image's total 8-bit squared error; "top1%": the share of the interior's error in its worst 1% of
// pixels; "2-ref": the PSNR8 of the interior pixels whose reference path is two refractions (in,
// out), "multi": the share of the interior's error in the others (internal reflections, or the
// bounce limit). What-ifs, not the renderer: "hard", the PSNR8 the same lookups would give if
// pass 2 composited with a hard edge (object where the interpolated coverage >= 0.5, background
// elsewhere) instead of blending, as the point-sampled reference does; "aa4x4", the PSNR8 with
// both images 4 x 4 supersampled and box-filtered. "out": camera rays that hit the object but are
// outside the slab. LF ms / ref ms: median frame times of the two-pass render (5 runs) and of the
// direct Embree reference (3 runs), 2 threads, on a shared machine (they move by 2x between runs).
//   slab_accuracy_bench [--images DIR] [--quick] [--groups abdeEfghrsi]   (the groups to run; E is (e'))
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

#include "common.hpp"

namespace ls = lightslab;
using Clock = std::chrono::steady_clock;

namespace {

using lightslab_bench::median;
using lightslab_bench::seconds_since;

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



double psnr8(double se, std::size_t n) {
  if (n == 0) return std::nan("");
  return ls::detail::psnr_of(se / (3.0 * static_cast<double>(n)), 255.0);
}

std::uint64_t next_world_id() {
  static std::uint64_t n = 0;
  return ++n;
}

struct World {
  ls::Scene& scene;
  const ls::Tracer& tracer;
  ls::TraceOptions trace;
  ls::Sphere bound;
  const ls::EnvironmentMap<ls::LatLong>& env;
  ls::Parallel exec;
  std::optional<std::filesystem::path> images;
  std::uint64_t id = next_world_id();  // keys the reference cache (scene, trace options)
};

ls::PinholeCamera camera_at(const World& w, const glm::vec3& eye) {
  return ls::PinholeCamera(eye, w.bound.center, {0.0f, 1.0f, 0.0f}, kFov, kImage, kImage);
}

// The direct reference of a camera, cached by eye (several fields share a camera).
struct Reference {
  std::uint64_t world;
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
    if (r->world == w.id && r->eye == eye) return *r;
  auto r = std::make_unique<Reference>();
  r->world = w.id;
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

// (s,t) 2 x 2 with the spacing of 32 x 32 over `half`: the camera between the two samples of each
// axis reads the same 2 x 2 (s,t) neighbourhood as in 32 x 32, whatever the (u,v) resolution.
std::vector<Row> view_equivalent2(World& w, const std::string& label, std::uint32_t uv, float half, float uv_h) {
  const float h2 = half / 31.0f;
  const ls::TwoPlane slab = ls::fit_view_slab(w.bound, kDemoEye, h2 * w.bound.radius, {2, 2}, {uv, uv}, uv_h);
  return run_slab<Float>(w, label, slab, {{"between", {0.37f, 0.61f}}}, h2, uv_h);
}

// The reference against itself (group r).
void stability(World& w) {
  // How stable the target itself is: the reference of an eye moved by delta (in the image plane's
  // right + up direction, a parallel shift of every ray by delta at the object) against the
  // reference of the eye: how far the image moves when every ray moves by delta. A field's lookup
  // errs by about its sample spacing times the local variation; where the image changes this much
  // under a shift of 1e-5 r (a few float roundings of the eye), no interpolation between samples
  // can be expected to match a point-sampled reference.
  std::printf("-- (r) the reference against itself: the eye moved by delta radii (parallel rays; pixel = %.4f r "
              "at the object)\n",
              2.0 * std::tan(0.5 * double(kFov) * 3.14159265358979 / 180.0) * double(glm::length(kDemoEye)) / kImage);
  const auto env_fn = [&](const glm::vec3& d) { return w.env.lookup(d).value; };
  const Reference& base = reference_for(w, kDemoEye);
  const ls::PinholeCamera c0 = camera_at(w, kDemoEye);
  const glm::vec3 dir = glm::normalize(c0.right() + c0.true_up());
  std::printf("  %-10s %8s %8s %8s %8s %8s\n", "delta", "PSNR8", "SSIM", "int", "2-ref", "aa4x4");
  for (const float delta : {1e-6f, 1e-5f, 1e-4f, 1e-3f, 3e-3f}) {
    const glm::vec3 eye = kDemoEye + delta * dir;
    // Same direction of view: the target moves with the eye.
    const ls::PinholeCamera cam(eye, w.bound.center + delta * dir, {0.0f, 1.0f, 0.0f}, kFov, kImage, kImage);
    const ls::ReferenceImage img = ls::render_reference(w.scene, cam, env_fn, ls::shading::Refract{}, w.trace, w.exec);
    const ls::PinholeCamera big(eye, w.bound.center + delta * dir, {0.0f, 1.0f, 0.0f}, kFov, kAA * kImage,
                                kAA * kImage);
    const std::vector<glm::vec3> aa =
        downsample(ls::render_reference(w.scene, big, env_fn, ls::shading::Refract{}, w.trace, w.exec).pixels);
    const ls::ImageMetrics m = ls::compare_images(img.pixels, base.image.pixels, kImage, kImage, 1.0);
    double se_int = 0, se_simple = 0;
    std::size_t n_int = 0, n_simple = 0;
    for (std::size_t i = 0; i < img.pixels.size(); ++i) {
      if (!(img.coverage[i] > 0.5f && base.image.coverage[i] > 0.5f)) continue;
      double se = 0;
      for (int k = 0; k < 3; ++k) {
        const double d = ls::detail::to_8bit(img.pixels[i][k]) - ls::detail::to_8bit(base.image.pixels[i][k]);
        se += d * d;
      }
      se_int += se;
      ++n_int;
      if (base.simple[i]) se_simple += se, ++n_simple;
    }
    std::printf("  %-10.0e %8.2f %8.3f %8.2f %8.2f %8.2f\n", double(delta), m.psnr_8bit, m.ssim, psnr8(se_int, n_int),
                psnr8(se_simple, n_simple), ls::compare_images(aa, base.aa, kImage, kImage, 1.0).psnr_8bit);
  }
}

}  // namespace

int main(int argc, char** argv) try {
  bool quick = false;
  std::string groups = "abdeEfghrsi";  // E: (e'); (c) runs with (b)
  std::optional<std::filesystem::path> images;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") quick = true;
    else if (a == "--images" && i + 1 < argc) images = argv[++i];
    else if (a == "--groups" && i + 1 < argc) groups = argv[++i];
    else {
      std::fprintf(stderr, "usage: slab_accuracy_bench [--images DIR] [--quick] [--groups abdeEfghrsi]\n");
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
  auto run = [&](char g) { return groups.find(g) != std::string::npos; };
  // (a) the automatic slab
  if (run('a')) {
    std::printf("-- (a) fit_slab (+Z, 35 deg): (s,t) touching the sphere, (u,v) through the centre\n");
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
  if (run('b')) {
    std::printf("-- (b) fit_view_slab, eye between (s,t) samples, and (c) on a sample: region half-size (radii)\n");
    const std::vector<float> halves =
        quick ? std::vector<float>{0.05f, 0.2f} : std::vector<float>{0.02f, 0.05f, 0.1f, 0.2f, 0.5f};
    for (const float h : halves) add(view(w, "view", 32, 256, h, 0.0f, kBoth));
  }
  // (d) the height of the (u,v) plane
  if (run('d')) {
    std::printf("-- (d) fit_view_slab: height of the (u,v) plane above the centre (radii; +1 = front of the sphere)\n");
    for (const float half : quick ? std::vector<float>{0.2f} : std::vector<float>{0.05f, 0.2f})
      for (const float uvh : {-0.5f, 0.5f, 1.0f}) add(view(w, "view uv height", 32, 256, half, uvh));
  }
  // (e) (u,v) resolution
  if (run('e')) {
    std::printf("-- (e) fit_view_slab: (u,v) resolution\n");
    add(view(w, "view uv 384", 32, 384, 0.2f, 0.0f));
    add(view(w, "view uv 512", 32, 512, 0.2f, 0.0f));
    if (!quick) add(view(w, "view uv 512", 32, 512, 0.05f, 0.0f));
  }
  if (run('E')) {
    std::printf("-- (e') (u,v) resolution alone: (s,t) 2x2 with the spacing of 32x32 over 0.05 r (see the header)\n");
    const std::vector<std::uint32_t> uvs =
        quick ? std::vector<std::uint32_t>{256, 1024} : std::vector<std::uint32_t>{256, 512, 1024, 2048, 4096};
    for (const std::uint32_t uv : uvs)
      add(view_equivalent2(w, "view st2-equiv", uv, 0.05f, 0.0f));
  }
  // (f) the same budget split differently
  if (run('f')) {
    std::printf("-- (f) fit_view_slab, about 67 M samples split between (s,t) and (u,v), region 0.2 r\n");
    add(view(w, "view budget", 16, 362, 0.2f, 0.0f, {{"between", {8.37f, 8.61f}}}));
    add(view(w, "view budget", 64, 181, 0.2f, 0.0f, {{"between", {32.37f, 32.61f}}}));
  }
  // (g) storage precision, (h) the partial bake against the whole one
  if (run('g') || run('h'))
    std::printf("-- (g) Half storage; (h) a partial bake against the whole one (8x8 (s,t): must be identical)\n");
  if (run('g')) add(view(w, "view Half", 32, 256, 0.2f, 0.0f, kBetween, false, true));
  if (run('h')) {
    // 8 x 8 (s,t) to keep the whole bake short; the two rows must be identical.
    const std::vector<Eye> eye8{{"between", {4.37f, 4.61f}}};
    add(view(w, "view st8 part bake", 8, 256, 0.2f, 0.0f, eye8));
    add(view(w, "view st8 whole bake (check)", 8, 256, 0.2f, 0.0f, eye8, true));
  }

  if (run('r')) stability(w);
  if (run('s')) {
    // The same slabs around the analytic glass sphere (no internal reflection: every covered
    // path is two refractions).
    std::printf("-- (s) the analytic glass sphere (radius 1, IOR 1.5), same camera and environment\n");
    ls::Scene sphere_scene;
    sphere_scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
    const ls::Tracer sphere_tracer(sphere_scene, trace);
    World ws{sphere_scene, sphere_tracer, trace, {sphere_scene.bounds().center(), sphere_scene.bounds().radius()},
             env, {}, images};
    {
      const ls::TwoPlane slab = ls::fit_slab(ws.bound, {0, 0, 1}, ls::default_slab_half_angle, {32, 32}, {256, 256});
      ls::BakeOptions opt;
      opt.exec = ws.exec;
      const auto t0 = Clock::now();
      auto baked = ls::bake<Float>(ws.tracer, slab, opt);
      Row row;
      row.label = "sphere fit_slab 35deg";
      row.st = 32;
      row.uv = 256;
      row.eye = "demo";
      row.mib = baked.slabs[0].size_bytes() / 1048576.0;
      row.bake_s = row.full_s = seconds_since(t0);
      measure(ws, baked.slabs[0], kDemoEye, {0, 32}, row);
      print_row(row);
      all.push_back(row);
    }
    for (const float h : {0.05f, 0.2f}) add(view(ws, "sphere view", 32, 256, h, 0.0f, kBoth));
    add(view(ws, "sphere view uv 512", 32, 512, 0.2f, 0.0f));
    for (const std::uint32_t uv : {1024u, 2048u}) add(view_equivalent2(ws, "sphere view st2-equiv", uv, 0.2f, 0.0f));
    stability(ws);
  }

  if (run('i')) {
    // The bunny with fewer interactions per path (paths still inside at the limit are dark in both).
    for (const unsigned k : {2u, 4u}) {
      std::printf("-- (i) the bunny with at most %u interactions per path\n", k);
      const ls::TraceOptions tk{.max_interactions = k};
      const ls::Tracer tracer_k(scene, tk);
      World wk{scene, tracer_k, tk, w.bound, env, {}, images};
      add(view(wk, "view max " + std::to_string(k) + " interactions", 32, 256, 0.05f, 0.0f));
      add(view_equivalent2(wk, "st2-equiv max " + std::to_string(k), 1024, 0.05f, 0.0f));
      stability(wk);
    }
  }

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
  if (!all.empty())
    std::printf("(PSNRln: linear radiance, peak = the reference's largest channel value, %.1f to %.1f)\n", pmin, pmax);
  std::printf("total %.0f s; %zu lookups read unbaked rows\n", seconds_since(start), unbaked);
  return unbaked ? 1 : 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "slab_accuracy_bench: %s\n", e.what());
  return 1;
}
