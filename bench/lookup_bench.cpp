// SPDX-License-Identifier: MIT
// Quadrilinear lookups per second: the library's LightField against a plain hand-written
// 16-tap loop over a raw array holding the same samples in the same layout, for a
// 32x32 (s,t) x 256x256 (u,v) field of TexCoord2<float> and TexCoord2<Half>, camera-coherent
// and random rays, 1 and 2 threads. Each library result is checked against the raw loop before
// timing; the ratio library/raw of each pair is printed at the end (one run, same machine).
#include <benchmark/benchmark.h>

#include <lightslab/lightslab.hpp>

#include "reporter_color.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace ls = lightslab;

namespace {

constexpr std::uint32_t kSt = 32, kUv = 256, kImage = 512;

ls::TwoPlane make_slab() {
  return ls::TwoPlane({.z = 1.0f, .min = {-1.0f, -1.0f}, .max = {1.0f, 1.0f}, .resolution = {kSt, kSt}},
                      {.z = 0.0f, .min = {-1.0f, -1.0f}, .max = {1.0f, 1.0f}, .resolution = {kUv, kUv}});
}

// A smooth code: what a geometry field of environment-map coordinates looks like.
glm::vec2 code_of(const ls::Ray& r) { return {0.5f + 0.45f * r.direction.x, 0.5f + 0.45f * r.direction.y}; }

template <class T>
struct Fixture {
  using Field = ls::LightField<ls::TexCoord2<T>, ls::TwoPlane>;
  Field field{make_slab()};
  std::vector<ls::Ray> camera_rays, random_rays;
  std::vector<glm::vec2> out;
  Fixture() {
    field.fill(code_of);
    const ls::PinholeCamera cam({0.15f, -0.1f, 3.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, 40.0f, kImage, kImage);
    camera_rays = cam.generate();
    std::mt19937 rng(12345);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    random_rays.resize(camera_rays.size());
    for (auto& r : random_rays) {
      const glm::vec3 ps{u(rng), u(rng), 1.0f}, pu{u(rng), u(rng), 0.0f};
      r = {ps + glm::vec3(0, 0, 1), glm::normalize(pu - ps)};
    }
    out.resize(camera_rays.size());
  }
  static Fixture& get() {
    static Fixture f;
    return f;
  }
};

// ---- the raw twin: what a user would write by hand for an axis-aligned slab ---------------------
template <class T>
inline float to_f(T v) {
  return ls::scalar_traits<T>::to_float(v);
}

template <class T>
void raw_lookup(const ls::TexCoord2<T>* data, const ls::Ray* rays, glm::vec2* out, std::size_t begin, std::size_t end) {
  const float zs = 1.0f, zu = 0.0f;
  const float scale_uv = (kUv - 1) / 2.0f, scale_st = (kSt - 1) / 2.0f;
  const std::size_t su = 1, sv = kUv, ss = std::size_t{kUv} * kUv, st = ss * kSt;
  for (std::size_t i = begin; i < end; ++i) {
    const ls::Ray& r = rays[i];
    const float inv = 1.0f / r.direction.z;
    const float ts = (zs - r.origin.z) * inv, tu = (zu - r.origin.z) * inv;
    float g[4] = {(r.origin.x + tu * r.direction.x + 1.0f) * scale_uv, (r.origin.y + tu * r.direction.y + 1.0f) * scale_uv,
                  (r.origin.x + ts * r.direction.x + 1.0f) * scale_st, (r.origin.y + ts * r.direction.y + 1.0f) * scale_st};
    const float top[4] = {kUv - 1, kUv - 1, kSt - 1, kSt - 1};
    const std::uint32_t last[4] = {kUv - 2, kUv - 2, kSt - 2, kSt - 2};
    std::uint32_t idx[4];
    float f[4];
    for (int d = 0; d < 4; ++d) {
      float x = g[d] > 0.0f ? g[d] : 0.0f;
      x = x < top[d] ? x : top[d];
      std::uint32_t k = static_cast<std::uint32_t>(x);
      k = k < last[d] ? k : last[d];
      idx[d] = k;
      f[d] = x - static_cast<float>(k);
    }
    const ls::TexCoord2<T>* p = data + idx[0] * su + idx[1] * sv + idx[2] * ss + idx[3] * st;
    float acc_u = 0.0f, acc_v = 0.0f;
    for (int dt = 0; dt < 2; ++dt)
      for (int ds = 0; ds < 2; ++ds)
        for (int dv = 0; dv < 2; ++dv)
          for (int du = 0; du < 2; ++du) {
            const float w = (dt ? f[3] : 1 - f[3]) * (ds ? f[2] : 1 - f[2]) * (dv ? f[1] : 1 - f[1]) * (du ? f[0] : 1 - f[0]);
            const ls::TexCoord2<T>& s = p[dt * st + ds * ss + dv * sv + du * su];
            acc_u += w * to_f(s.u);
            acc_v += w * to_f(s.v);
          }
    out[i] = {acc_u, acc_v};
  }
}

template <class T>
void check_against_raw(Fixture<T>& fx, const std::vector<ls::Ray>& rays) {
  std::vector<glm::vec2> raw(rays.size());
  raw_lookup<T>(fx.field.storage().data(), rays.data(), raw.data(), 0, rays.size());
  fx.field.lookup(std::span<const ls::Ray>(rays), std::span(fx.out), {}, ls::Linear{}, ls::Serial{});
  double worst = 0;
  for (std::size_t i = 0; i < rays.size(); ++i)
    worst = std::max<double>(worst, glm::length(raw[i] - fx.out[i]));
  if (!(worst < 1e-5)) {
    std::fprintf(stderr, "library and raw loop disagree by %g: not timing\n", worst);
    std::exit(1);
  }
}

template <class T>
void BM_library(benchmark::State& state) {
  auto& fx = Fixture<T>::get();
  const auto& rays = state.range(0) ? fx.random_rays : fx.camera_rays;
  const unsigned threads = static_cast<unsigned>(state.range(1));
  check_against_raw(fx, rays);
  for (auto _ : state) {
    fx.field.lookup(std::span<const ls::Ray>(rays), std::span(fx.out), {}, ls::Linear{},
                    ls::Parallel{.threads = threads});
    benchmark::DoNotOptimize(fx.out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * rays.size()));
}

template <class T>
void BM_raw(benchmark::State& state) {
  auto& fx = Fixture<T>::get();
  const auto& rays = state.range(0) ? fx.random_rays : fx.camera_rays;
  const unsigned threads = static_cast<unsigned>(state.range(1));
  const auto* data = fx.field.storage().data();
  for (auto _ : state) {
    ls::parallel_for(ls::Parallel{.threads = threads}, rays.size(), 4096, [&](std::size_t b, std::size_t e) {
      raw_lookup<T>(data, rays.data(), fx.out.data(), b, e);
    });
    benchmark::DoNotOptimize(fx.out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * rays.size()));
}

void args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"random", "threads"});
  for (int random : {0, 1})
    for (int threads : {1, 2}) b->Args({random, threads});
  b->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5)->Repetitions(9)->ReportAggregatesOnly(true);
}

BENCHMARK_TEMPLATE(BM_library, float)->Apply(args);
BENCHMARK_TEMPLATE(BM_raw, float)->Apply(args);
BENCHMARK_TEMPLATE(BM_library, ls::Half)->Apply(args);
BENCHMARK_TEMPLATE(BM_raw, ls::Half)->Apply(args);

// Collects medians so that the library/raw ratio of each configuration is printed at the end.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  explicit RatioReporter(bool color) : ConsoleReporter(color ? OO_ColorTabular : OO_Tabular) {}
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs)
      if (r.aggregate_name == "median") medians_[r.benchmark_name()] = r.GetAdjustedRealTime();
    ConsoleReporter::ReportRuns(runs);
  }
  void print_ratios() const {
    std::printf("\nlibrary / raw loop (median real time, same run; < 1 means the library is faster)\n");
    std::printf("%-8s %-8s %-8s %12s %12s %8s %14s\n", "sample", "rays", "threads", "library ms", "raw ms", "ratio",
                "Mlookups/s");
    for (const auto& [name, t_lib] : medians_) {
      if (name.rfind("BM_library", 0) != 0) continue;
      std::string raw = name;
      raw.replace(0, 10, "BM_raw");
      const auto it = medians_.find(raw);
      if (it == medians_.end()) continue;
      const bool half = name.find("Half") != std::string::npos;
      const bool random = name.find("random:1") != std::string::npos;
      const char* threads = name.find("threads:2") != std::string::npos ? "2" : "1";
      std::printf("%-8s %-8s %-8s %12.3f %12.3f %8.3f %14.1f\n", half ? "half" : "float", random ? "random" : "camera",
                  threads, t_lib, it->second, t_lib / it->second, kImage * kImage / t_lib / 1e3);
    }
  }

 private:
  std::map<std::string, double> medians_;
};

}  // namespace

int main(int argc, char** argv) {
  const bool color = lightslab_bench::reporter_color(argc, argv);
  benchmark::Initialize(&argc, argv);
  RatioReporter reporter(color);
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print_ratios();
  benchmark::Shutdown();
  return 0;
}
