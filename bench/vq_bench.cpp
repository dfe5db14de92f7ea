// SPDX-License-Identifier: MIT
// REQUIRES: embree mesh oiio
// Vector quantization (issue 6): compression ratio against error, training and encoding time, and
// rendering straight from the compressed field against the uncompressed one, in one run.
//
// Fields: the shipped bunny (examples/data/bunny.obj, smooth normals, into the unit sphere), glass
// of IOR 1.5, up to 8 interactions, baked as Covered<Direction3<Half>> on the examples' view slab
// (fit_view_slab through the eye (0.137, 0.213, 3.6), half-size 0.2 radii) at 32 x 32 (s,t) x
// 256 x 256 (u,v) (--quick: 16 x 16 x 128 x 128); and an RGB radiance field Rgb<Half> of the same
// slab: for each sample, what the two-pass renderer shows along its ray in examples/data/city.exr
// (the refracted environment where the ray hits the bunny, the environment itself where it misses).
// Camera: the same eye, looking at the origin, 36 degrees, 512 x 512 (--quick: 256 x 256).
//
// For each codebook size K (2^8 .. 2^16; --quick 2^8, 2^12) and each field: compress (PaperVq:
// 2x2x2x2 blocks, 16-bit indices; the default VqOptions: pruned search above 1024 codewords),
// report training and encoding seconds (2 threads), the ratios raw / indices, raw / (indices +
// codebook), raw / (zstd-coded indices + codebook) and raw / the VQ file's size (zstd index parts,
// the default, and the 32-bit ZIP atlas), and the error:
//  - geometry field: the two-pass frame rendered from the Vq field (TwoPassRenderer, Refract) against
//    the frame from the uncompressed field (PSNR, 8-bit sRGB) and against the direct Embree
//    reference; frame ms, median of 25, and its ratio to the uncompressed frame's median, the two
//    fields' frames alternating (so both medians come from the same stretch of the run);
//  - radiance field: the batch lookup of the camera's rays (quadrilinear), against the same lookup
//    in the uncompressed field (PSNR on 8-bit sRGB); lookup ms and ratio likewise.
// plus, on 20,000 evenly spaced blocks, the pruned search's distortion against exhaustive search's
// (dB = 10 log10 of their ratio: the cost of the approximate search).
//
//   vq_bench [--quick] [--threads N] [--k K1,K2,...] [--probes P] [--field geometry|radiance|both]
#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/io/environment.hpp>
#include <lightslab/io/index_coding.hpp>
#include <lightslab/io/vq_file.hpp>
#include <lightslab/io/mesh.hpp>
#include <lightslab/lightslab.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/two_pass.hpp>
#include <lightslab/vq/train.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "common.hpp"

namespace ls = lightslab;
using Clock = std::chrono::steady_clock;

namespace {

using lightslab_bench::seconds_since;
using lightslab_bench::median;
using lightslab_bench::cpu_model;

constexpr float kIor = 1.5f, kFov = 36.0f;
const glm::vec3 kEye{0.137f, 0.213f, 3.6f};

std::filesystem::path data_dir() {
#ifdef LIGHTSLAB_BENCH_DATA
  return LIGHTSLAB_BENCH_DATA;
#else
  return std::filesystem::path(__FILE__).parent_path().parent_path() / "examples" / "data";
#endif
}


using Geo = ls::Covered<ls::Direction3<ls::Half>>;
using Rad = ls::Rgb<ls::Half>;
template <class S, class B = ls::Cpu<>>
using Field = ls::LightField<S, ls::TwoPlane, B>;
using Refl = Field<ls::Covered<ls::Reflection<ls::Half>>>;

// The median times of `a` and `b` (ms), run alternately 25 times each after one warm-up of each:
// both medians from the same stretch of this shared machine's time, so their ratio holds when
// the machine's load changes between configurations.
template <class A, class B>
std::pair<double, double> paired_ms(A&& a, B&& b) {
  a();
  b();
  std::vector<double> ta, tb;
  for (int i = 0; i < 25; ++i) {
    auto t0 = Clock::now();
    a();
    ta.push_back(seconds_since(t0) * 1e3);
    t0 = Clock::now();
    b();
    tb.push_back(seconds_since(t0) * 1e3);
  }
  return {median(ta), median(tb)};
}

// A two-pass frame (Refract) of `field` and of `dense` alternately: (field ms, dense ms, field's image).
template <class F, class D, class Env>
std::tuple<double, double, std::vector<glm::vec3>> frame(const F& field, const D& dense, const Env& env,
                                                         const ls::PinholeCamera& cam, const ls::Parallel& exec) {
  ls::TwoPassRenderer<F, Refl, Env> r(field, nullptr, env);
  ls::TwoPassRenderer<D, Refl, Env> rd(dense, nullptr, env);
  const auto [ms, dense_ms] = paired_ms([&] { r.render(cam, ls::shading::Refract{}, exec); },
                                        [&] { rd.render(cam, ls::shading::Refract{}, exec); });
  std::fprintf(stderr, "  frame %.2f ms (uncompressed %.2f ms); last frames' passes 1 / 2: %.2f / %.2f ms (uncompressed %.2f / %.2f ms)\n",
               ms, dense_ms, r.frame().pass1_ms, r.frame().pass2_ms, rd.frame().pass1_ms, rd.frame().pass2_ms);
  return {ms, dense_ms, r.frame().pixels};
}

// The batch lookup of the camera's rays in `field` and in `dense` alternately, likewise.
template <class F, class D>
std::tuple<double, double, std::vector<glm::vec3>> radiance_lookup(const F& field, const D& dense,
                                                                   const std::vector<ls::Ray>& rays,
                                                                   const ls::Parallel& exec) {
  std::vector<glm::vec3> out(rays.size()), out_dense(rays.size());
  const auto [ms, dense_ms] = paired_ms(
      [&] { field.lookup(std::span<const ls::Ray>(rays), std::span(out), {}, ls::Linear{}, exec); },
      [&] { dense.lookup(std::span<const ls::Ray>(rays), std::span(out_dense), {}, ls::Linear{}, exec); });
  return {ms, dense_ms, out};
}

// Storage of a VQ field: the index array entropy-coded with zstd (the file's level 12, the smaller
// of byte planes and plain bytes, as save_vq_field keeps) and the sizes of the VQ file written
// with those zstd index parts and with the ZIP-compressed 32-bit atlas instead.
struct Stored {
  double zstd = 0, file_zstd = 0, file_atlas = 0;
};
template <class V>
Stored stored(const V& vq) {
  Stored r;
  const auto idx = vq.storage().indices();
  r.zstd = double(std::min(ls::encode_indices(idx).size(), ls::encode_indices(idx, {.byte_planes = false}).size()));
  const auto path = std::filesystem::temp_directory_path() / "lightslab_vq_bench.exr";
  ls::save_vq_field(path, vq);
  r.file_zstd = double(std::filesystem::file_size(path));
  ls::save_vq_field(path, vq, {}, {.index_coding = ls::VqIndexCoding::atlas});
  r.file_atlas = double(std::filesystem::file_size(path));
  std::filesystem::remove(path);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  unsigned threads = 2;
  std::vector<std::size_t> ks;
  std::string which = "both";
  std::size_t probes = ls::VqOptions{}.probes;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") {
      quick = true;
    } else if (a == "--threads" && i + 1 < argc) {
      threads = static_cast<unsigned>(std::stoul(argv[++i]));
    } else if (a == "--probes" && i + 1 < argc) {
      probes = std::stoul(argv[++i]);
    } else if (a == "--field" && i + 1 < argc) {
      which = argv[++i];
    } else if (a == "--k" && i + 1 < argc) {
      std::stringstream s(argv[++i]);
      for (std::string k; std::getline(s, k, ',');) ks.push_back(std::stoull(k));
    } else {
      std::fprintf(stderr, "usage: vq_bench [--quick] [--threads N] [--k K1,K2,...] [--probes P] [--field geometry|radiance|both]\n");
      return 2;
    }
  }
  if (ks.empty()) ks = quick ? std::vector<std::size_t>{256, 4096} : std::vector<std::size_t>{256, 1024, 4096, 16384, 65536};
  const unsigned st = quick ? 16 : 32, uv = quick ? 128 : 256, size = quick ? 256 : 512;
  const ls::Parallel exec{.threads = threads};

  ls::Scene scene;
  {
    ls::TriangleMesh mesh = ls::load_mesh(data_dir() / "bunny.obj");
    if (!mesh.has_normals()) mesh.compute_vertex_normals();
    const ls::Bounds3 b = mesh.bounds();
    const float s = 1.0f / b.radius();
    glm::mat4 t(s);
    t[3] = glm::vec4(-s * b.center(), 1.0f);
    scene.add(std::move(mesh), ls::Material::glass(kIor), t);
  }
  scene.commit();
  const ls::Sphere bound{scene.bounds().center(), scene.bounds().radius()};
  const ls::TraceOptions trace{.max_interactions = 8};
  const ls::Tracer tracer(scene, trace);
  const auto env = ls::load_environment(data_dir() / "city.exr");
  const ls::PinholeCamera cam(kEye, {0, 0, 0}, {0, 1, 0}, kFov, size, size);
  const ls::TwoPlane slab = ls::fit_view_slab(bound, kEye, 0.2f * bound.radius, {st, st}, {uv, uv});

  std::fprintf(stderr, "bake %u x %u x %u x %u ...\n", st, st, uv, uv);
  ls::BakeOptions bo;
  bo.exec = exec;
  const Field<Geo> geo = std::move(ls::bake<Geo>(tracer, slab, bo).slabs[0]);
  // the radiance field: what pass 2 shows along each sample's ray
  Field<Rad> rad(slab);
  rad.fill_index(
      [&](const ls::Extents<4>& idx) {
        const auto g = ls::sample_traits<Geo>::decode(ls::sample_traits<Geo>::load(geo.at(idx)));
        const glm::vec3 miss = env.lookup(geo.sample_query(idx).direction).value;
        const glm::vec3 hit = g.coverage > 0.0f ? env.lookup(g.value).value : glm::vec3(0.0f);
        return ls::sample_traits<Rad>::encode(g.coverage * hit + (1.0f - g.coverage) * miss);
      },
      exec);
  const auto rays = cam.generate();

  std::fprintf(stderr, "reference and uncompressed renders ...\n");
  const auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
  const auto ref = ls::render_reference(scene, cam, env_fn, ls::shading::Refract{}, trace, exec);
  const auto [geo_ms, geo_ms_again, geo_img] = frame(geo, geo, env, cam, exec);
  const auto [rad_ms, rad_ms_again, rad_img] = radiance_lookup(rad, rad, rays, exec);
  const auto m_dense = ls::compare_images(geo_img, ref.pixels, size, size, 1.0);

  std::printf("# vq_bench%s, %s, %u threads\n\n", quick ? " --quick" : "", cpu_model().c_str(), threads);
  std::printf("Fields %u x %u (s,t) x %u x %u (u,v), view slab; PaperVq (2x2x2x2 blocks, 16-bit indices); "
              "%u x %u frames.\n",
              st, st, uv, uv, size, size);
  std::printf("Uncompressed: geometry %.1f MiB, frame %.2f ms, PSNR against the reference %.2f dB; radiance %.1f "
              "MiB, lookup %.2f ms.\n\n",
              geo.size_bytes() / 1048576.0, geo_ms, m_dense.psnr_8bit, rad.size_bytes() / 1048576.0, rad_ms);
  std::printf("| field | K | train s | encode s | iterations | raw/indices | raw/(indices+codebook) | "
              "raw/(zstd indices+codebook) | raw/file zstd | raw/file ZIP atlas | PSNR vs uncompressed dB | PSNR vs "
              "reference dB | ms | ms ratio | pruned vs exhaustive dB |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::fflush(stdout);
  // one table row; psnr_ref < 0: no reference column (the radiance field's)
  auto row = [&](const char* name, std::size_t k, const ls::VqReport& rep, const auto& vq, double raw,
                 double psnr_dense, double psnr_ref, double ms, double dense_ms) {
    const Stored z = stored(vq);
    char ref_cell[32] = "";
    if (psnr_ref >= 0.0) std::snprintf(ref_cell, sizeof ref_cell, "%.2f", psnr_ref);
    std::printf("| %s | %zu | %.1f | %.1f | %zu | %.1f | %.1f | %.1f | %.1f | %.1f | %.2f | %s | %.2f | %.2f | %.3f |\n",
                name, k, rep.seed_seconds + rep.train_seconds, rep.encode_seconds, rep.distortion.size() - 1,
                raw / double(vq.storage().index_bytes()), raw / double(vq.size_bytes()),
                raw / (z.zstd + double(vq.storage().codebook_bytes())), raw / z.file_zstd, raw / z.file_atlas,
                psnr_dense, ref_cell, ms, ms / dense_ms,
                rep.verify_exhaustive_distortion > 0.0
                    ? 10.0 * std::log10(rep.verify_search_distortion / rep.verify_exhaustive_distortion)
                    : 0.0);
    std::fflush(stdout);
  };
  for (const std::size_t k : ks) {
    if (which != "radiance") {
      ls::VqReport rep;
      std::fprintf(stderr, "compress geometry, K = %zu ...\n", k);
      const auto vq = ls::compress(geo, {.codebook_size = k, .probes = probes, .verify_blocks = 20000}, &rep, exec);
      const auto [ms, dense_ms, img] = frame(vq, geo, env, cam, exec);
      row("geometry", k, rep, vq, double(geo.size_bytes()), ls::compare_images(img, geo_img, size, size, 1.0).psnr_8bit,
          ls::compare_images(img, ref.pixels, size, size, 1.0).psnr_8bit, ms, dense_ms);
    }
    if (which != "geometry") {
      ls::VqReport rep;
      std::fprintf(stderr, "compress radiance, K = %zu ...\n", k);
      const auto vq = ls::compress(rad, {.codebook_size = k, .probes = probes, .verify_blocks = 20000}, &rep, exec);
      const auto [ms, dense_ms, img] = radiance_lookup(vq, rad, rays, exec);
      row("radiance", k, rep, vq, double(rad.size_bytes()), ls::compare_images(img, rad_img, size, size, 1.0).psnr_8bit,
          -1.0, ms, dense_ms);
    }
  }
  std::printf("\n(raw: the uncompressed field in memory; zstd indices: the index array as a VQ file stores it "
              "(zstd level 12, byte planes or not, the smaller); file zstd / ZIP atlas: the whole VQ file (codebook "
              "ZIP-compressed, metadata) with zstd index parts (the default) or the 32-bit index atlas in ZIP; "
              "train s: seeding and Lloyd iterations on up to max(2^18, 4K) blocks; encode s: every block; "
              "ms: median of 25 frames (geometry: two-pass, Refract) or batch lookups (radiance); ms ratio: "
              "against the uncompressed field's median, its frames alternating with these; last column: 10 log10 of the pruned search's "
              "distortion over exhaustive search's on 20,000 blocks, 0 when the search is exhaustive)\n");
  return 0;
}
