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
// report training and encoding seconds (2 threads), the ratio raw / indices and raw / (indices +
// codebook), and the error:
//  - geometry field: the two-pass frame rendered from the Vq field (TwoPassRenderer, Refract) against
//    the frame from the uncompressed field (PSNR, 8-bit sRGB) and against the direct Embree
//    reference; frame ms, median of 7, and its ratio to the uncompressed frame's, same run;
//  - radiance field: the batch lookup of the camera's rays (quadrilinear), against the same lookup
//    in the uncompressed field (PSNR on 8-bit sRGB); lookup ms, median of 7, ratio.
// plus, on 20,000 evenly spaced blocks, the pruned search's distortion against exhaustive search's
// (dB = 10 log10 of their ratio: the cost of the approximate search).
//
//   vq_bench [--quick] [--threads N] [--k K1,K2,...] [--field geometry|radiance|both]
#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/io/environment.hpp>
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

template <class F, class Env>
std::pair<double, std::vector<glm::vec3>> frame(const F& field, const Env& env, const ls::PinholeCamera& cam,
                                                const ls::Parallel& exec) {
  ls::TwoPassRenderer<F, Refl, Env> r(field, nullptr, env);
  r.render(cam, ls::shading::Refract{}, exec);
  std::vector<double> t, p1;
  for (int i = 0; i < 7; ++i) {
    const auto t0 = Clock::now();
    p1.push_back(r.render(cam, ls::shading::Refract{}, exec).pass1_ms);
    t.push_back(seconds_since(t0) * 1e3);
  }
  std::fprintf(stderr, "  frame %.2f ms, pass 1 %.2f ms\n", median(t), median(p1));
  return {median(t), r.frame().pixels};
}

template <class F>
std::pair<double, std::vector<glm::vec3>> radiance_lookup(const F& field, const std::vector<ls::Ray>& rays,
                                                          const ls::Parallel& exec) {
  std::vector<glm::vec3> out(rays.size());
  field.lookup(std::span<const ls::Ray>(rays), std::span(out), {}, ls::Linear{}, exec);
  std::vector<double> t;
  for (int i = 0; i < 7; ++i) {
    const auto t0 = Clock::now();
    field.lookup(std::span<const ls::Ray>(rays), std::span(out), {}, ls::Linear{}, exec);
    t.push_back(seconds_since(t0) * 1e3);
  }
  return {median(t), out};
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  unsigned threads = 2;
  std::vector<std::size_t> ks;
  std::string which = "both";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") {
      quick = true;
    } else if (a == "--threads" && i + 1 < argc) {
      threads = static_cast<unsigned>(std::stoul(argv[++i]));
    } else if (a == "--field" && i + 1 < argc) {
      which = argv[++i];
    } else if (a == "--k" && i + 1 < argc) {
      std::stringstream s(argv[++i]);
      for (std::string k; std::getline(s, k, ',');) ks.push_back(std::stoull(k));
    } else {
      std::fprintf(stderr, "usage: vq_bench [--quick] [--threads N] [--k K1,K2,...] [--field geometry|radiance|both]\n");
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
  const auto [geo_ms, geo_img] = frame(geo, env, cam, exec);
  const auto [rad_ms, rad_img] = radiance_lookup(rad, rays, exec);
  const auto m_dense = ls::compare_images(geo_img, ref.pixels, size, size, 1.0);

  std::printf("# vq_bench%s, %s, %u threads\n\n", quick ? " --quick" : "", cpu_model().c_str(), threads);
  std::printf("Fields %u x %u (s,t) x %u x %u (u,v), view slab; PaperVq (2x2x2x2 blocks, 16-bit indices); "
              "%u x %u frames.\n",
              st, st, uv, uv, size, size);
  std::printf("Uncompressed: geometry %.1f MiB, frame %.2f ms, PSNR against the reference %.2f dB; radiance %.1f "
              "MiB, lookup %.2f ms.\n\n",
              geo.size_bytes() / 1048576.0, geo_ms, m_dense.psnr_8bit, rad.size_bytes() / 1048576.0, rad_ms);
  std::printf("| field | K | train s | encode s | iterations | raw/indices | raw/(indices+codebook) | PSNR vs "
              "uncompressed dB | PSNR vs reference dB | ms | ms ratio | pruned vs exhaustive dB |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::fflush(stdout);
  for (const std::size_t k : ks) {
    if (which != "radiance") {
      ls::VqReport rep;
      std::fprintf(stderr, "compress geometry, K = %zu ...\n", k);
      const auto vq = ls::compress(geo, {.codebook_size = k, .verify_blocks = 20000}, &rep, exec);
      const auto [ms, img] = frame(vq, env, cam, exec);
      const auto a = ls::compare_images(img, geo_img, size, size, 1.0);
      const auto b = ls::compare_images(img, ref.pixels, size, size, 1.0);
      std::printf("| geometry | %zu | %.1f | %.1f | %zu | %.1f | %.1f | %.2f | %.2f | %.2f | %.2f | %.3f |\n", k,
                  rep.seed_seconds + rep.train_seconds, rep.encode_seconds, rep.distortion.size() - 1,
                  double(geo.size_bytes()) / double(vq.storage().index_bytes()),
                  double(geo.size_bytes()) / double(vq.size_bytes()), a.psnr_8bit, b.psnr_8bit, ms, ms / geo_ms,
                  rep.verify_exhaustive_distortion > 0.0 ? 10.0 * std::log10(rep.verify_search_distortion / rep.verify_exhaustive_distortion) : 0.0);
      std::fflush(stdout);
    }
    if (which != "geometry") {
      ls::VqReport rep;
      std::fprintf(stderr, "compress radiance, K = %zu ...\n", k);
      const auto vq = ls::compress(rad, {.codebook_size = k, .verify_blocks = 20000}, &rep, exec);
      const auto [ms, img] = radiance_lookup(vq, rays, exec);
      const auto a = ls::compare_images(img, rad_img, size, size, 1.0);
      std::printf("| radiance | %zu | %.1f | %.1f | %zu | %.1f | %.1f | %.2f | | %.2f | %.2f | %.3f |\n", k,
                  rep.seed_seconds + rep.train_seconds, rep.encode_seconds, rep.distortion.size() - 1,
                  double(rad.size_bytes()) / double(vq.storage().index_bytes()),
                  double(rad.size_bytes()) / double(vq.size_bytes()), a.psnr_8bit, ms, ms / rad_ms,
                  rep.verify_exhaustive_distortion > 0.0 ? 10.0 * std::log10(rep.verify_search_distortion / rep.verify_exhaustive_distortion) : 0.0);
      std::fflush(stdout);
    }
  }
  std::printf("\n(train s: seeding and Lloyd iterations on up to max(2^18, 4K) blocks; encode s: every block; "
              "ms: median of 7 frames (geometry: two-pass, Refract) or batch lookups (radiance); ms ratio: "
              "against the uncompressed field in the same run; last column: 10 log10 of the pruned search's "
              "distortion over exhaustive search's on 20,000 blocks, 0 when the search is exhaustive)\n");
  return 0;
}
