// SPDX-License-Identifier: MIT
// REQUIRES: embree mesh gl
// The GL backend (issue 7): ms per frame of every GL path beside the CPU backend in the same run,
// and each path's error against the direct Embree reference and against the CPU's image. Prints
// GL_RENDERER, so the numbers say what they were measured on (llvmpipe here; the same binary runs
// unchanged on a GPU machine, where the EGL device platform is picked).
//
// Scene: the shipped bunny (examples/data/bunny.obj into the unit sphere), glass of IOR 1.5, up to
// 8 interactions, baked as Covered<Direction3<Half>> (and its first-surface Covered<Reflection<Half>>
// for Fresnel) on a slab around it facing the eye (0.137, 0.213, 3.6) (fit_slab) at 32 x 32 x 256 x 256
// (--quick: 16 x 16 x 128 x 128); environment examples/data/city.exr (lat-long); camera: the same
// eye, looking at the origin, 36 degrees, 512 x 512 (--quick: 256 x 256).
//
// Rows: the CPU TwoPassRenderer (2 threads) and gl::TwoPassRenderer with pass 1 by exact
// quadrilinear interpolation or by the paper's triangle fans, on the dense field and on a VQ copy
// (PaperVq, K = 4096: single-pass decode per tap; fans: the paper's four parity passes), for the
// refract and fresnel models. For each: frame ms (wall, median of 9, read-back of the RGBA32F
// frame included), the GPU time of pass 1 and pass 2 (timer queries), and PSNR (8-bit sRGB) against
// the reference and against the CPU's frame of the same field. Then a dispersive bunny (IOR 1.48 /
// 1.5 / 1.53: three refraction fields, PerChannel), CPU and GL; Ray4 codes into an illumination
// light field of one slab (pass 2 as a 4D lookup), on a synthetic scene, CPU and GL; and Ray4 codes
// in the SlabAtlas of a multi-slab Illumination (tests/support/near_field.hpp: a glass sphere in a
// room, six box slabs of 16^2 x 24^2 and a fallback map; geometry on a view slab 16 x 16 x 192 x 192,
// --quick 8 x 8 x 96 x 96; blend::Detect), CPU and GL, against the reference of the same room;
// there also Fresnel glass, its reflection along rays in the same light field (a SurfaceReflection
// of a Covered<Surface<Half>> field on the view slab), against the reference's Fresnel model, and
// a glossy mirror, its reflected rays in the light field prefiltered with the GGX lobe.
//
//   gl_bench [--quick] [--threads N] [--env-raw FILE] [--write-env-raw FILE]
//
// Built without lightslab::oiio (scripts/gpu-check's bundle for a GPU machine, which has none of
// OpenImageIO's libraries), it reads city.exr's texels from the raw file that
// `gl_bench --write-env-raw FILE` (an OIIO build) wrote: "LSENVRAW", width and height (uint32),
// then width x height x 3 floats, row 0 at the top. The numbers are then the same as with the EXR.
#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/capture.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/field/illumination.hpp>
#include <lightslab/field/lat_long_texels.hpp>
#include <lightslab/gl/context.hpp>
#include <lightslab/gl/renderer.hpp>
#if LIGHTSLAB_BENCH_HAVE_OIIO
#include <lightslab/io/environment.hpp>
#endif
#include <lightslab/io/mesh.hpp>
#include <lightslab/lightslab.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/prefilter_illumination.hpp>
#include <lightslab/render/two_pass.hpp>
#include <lightslab/vq/train.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "../tests/support/near_field.hpp"
#include "common.hpp"

namespace ls = lightslab;
using Clock = std::chrono::steady_clock;

namespace {

using lightslab_bench::median;
using lightslab_bench::cpu_model;

constexpr float kIor = 1.5f, kFov = 36.0f;
const glm::vec3 kEye{0.137f, 0.213f, 3.6f};

std::filesystem::path data_dir() {
  return std::filesystem::path(__FILE__).parent_path().parent_path() / "examples" / "data";
}

constexpr char kRawMagic[8] = {'L', 'S', 'E', 'N', 'V', 'R', 'A', 'W'};

/// The lat-long map in a raw file (see the top), checked as load_environment checks its images.
ls::EnvironmentMap<ls::LatLong> read_env_raw(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ls::Error("gl_bench: cannot open " + path.string());
  char magic[8];
  std::uint32_t wh[2];
  if (!in.read(magic, sizeof magic) || !std::equal(magic, magic + 8, kRawMagic) ||
      !in.read(reinterpret_cast<char*>(wh), sizeof wh))
    throw ls::Error("gl_bench: " + path.string() + " is not a raw environment (no LSENVRAW header)");
  if (wh[0] == 0 || wh[0] > 65536 || wh[1] > 32768)  // (the shape itself is lat_long_environment's check)
    throw ls::Error("gl_bench: " + path.string() + ": a raw environment of " + std::to_string(wh[0]) + " x " +
                    std::to_string(wh[1]) + " texels is not one this bench wrote");
  std::vector<float> texels(std::size_t{wh[0]} * wh[1] * 3);
  if (!in.read(reinterpret_cast<char*>(texels.data()), static_cast<std::streamsize>(texels.size() * sizeof(float))) ||
      in.peek() != std::char_traits<char>::eof())
    throw ls::Error("gl_bench: " + path.string() + ": the texel data is not " + std::to_string(texels.size()) +
                    " floats long");
  return ls::lat_long_environment(
      wh[0], wh[1],
      [&](std::uint32_t x, std::uint32_t y) {
        const float* p = texels.data() + (std::size_t{y} * wh[0] + x) * 3;
        return glm::vec3(p[0], p[1], p[2]);
      },
      "gl_bench: " + path.string());
}

#if LIGHTSLAB_BENCH_HAVE_OIIO
/// city.exr as a raw file for read_env_raw (written to a temporary name, then renamed).
void write_env_raw(const ls::EnvironmentMap<ls::LatLong>& env, const std::filesystem::path& path) {
  const std::uint32_t wh[2] = {env.extents()[0], env.extents()[1]};
  std::vector<float> texels(std::size_t{wh[0]} * wh[1] * 3);
  for (std::uint32_t y = 0; y < wh[1]; ++y)
    for (std::uint32_t x = 0; x < wh[0]; ++x) {
      const glm::vec3 c = ls::sample_traits<ls::Rgb<ls::Half>>::decode(
          ls::sample_traits<ls::Rgb<ls::Half>>::load(env.storage().fetch(ls::Extents<2>{x, y})));
      std::copy(&c.x, &c.x + 3, texels.data() + (std::size_t{y} * wh[0] + x) * 3);
    }
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(kRawMagic, sizeof kRawMagic);
    out.write(reinterpret_cast<const char*>(wh), sizeof wh);
    out.write(reinterpret_cast<const char*>(texels.data()), static_cast<std::streamsize>(texels.size() * sizeof(float)));
    if (!out.flush()) throw ls::Error("gl_bench: cannot write " + tmp.string());
  }
  std::filesystem::rename(tmp, path);
}
#endif

using Geo = ls::Covered<ls::Direction3<ls::Half>>;
using ReflS = ls::Covered<ls::Reflection<ls::Half>>;
template <class S, class B = ls::Cpu<>>
using Field = ls::LightField<S, ls::TwoPlane, B>;
using Env = ls::EnvironmentMap<ls::LatLong>;

struct Timed {
  double ms = 0, pass1 = 0, pass2 = 0;
  std::vector<glm::vec3> pixels;
};

template <class R, class M, class... Exec>
Timed time_frames(R& r, const ls::PinholeCamera& cam, M model, const Exec&... exec) {
  r.render(cam, model, exec...);  // warm-up: programs, first-touch
  std::vector<double> t, p1, p2;
  for (int i = 0; i < 9; ++i) {
    const auto t0 = Clock::now();
    const auto& f = r.render(cam, model, exec...);
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    p1.push_back(f.pass1_ms);
    p2.push_back(f.pass2_ms);
  }
  return {median(t), median(p1), median(p2), r.frame().pixels};
}

/// A row of a backend table: frame and pass ms, the speed against the CPU's frame `cpu`, PSNR
/// (8-bit) against the reference and against the CPU's frame ("-" for the CPU's own row).
void backend_row(const char* backend, const Timed& t, const Timed& cpu, const std::vector<glm::vec3>& ref,
                 std::uint32_t size) {
  std::printf("| %s | %.2f | %.3f | %.3f | %.2f | %.2f | %s |\n", backend, t.ms, t.pass1, t.pass2, cpu.ms / t.ms,
              ls::compare_images(t.pixels, ref, size, size, 1.0).psnr_8bit,
              &t == &cpu ? "-" : std::to_string(ls::compare_images(t.pixels, cpu.pixels, size, size, 1.0).psnr_8bit)
                                     .substr(0, 6)
                                     .c_str());
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) try {
  bool quick = false;
  unsigned threads = 2;
  std::filesystem::path env_raw, write_raw;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") quick = true;
    else if (a == "--threads" && i + 1 < argc) threads = static_cast<unsigned>(std::stoul(argv[++i]));
    else if (a == "--env-raw" && i + 1 < argc) env_raw = argv[++i];
    else if (a == "--write-env-raw" && i + 1 < argc) write_raw = argv[++i];
    else {
      std::fprintf(stderr, "usage: gl_bench [--quick] [--threads N] [--env-raw FILE] [--write-env-raw FILE]\n");
      return 2;
    }
  }
  // the environment: city.exr, or its raw copy
  const Env env = [&] {
    if (!env_raw.empty()) return read_env_raw(env_raw);
#if LIGHTSLAB_BENCH_HAVE_OIIO
    return ls::load_environment(data_dir() / "city.exr");
#else
    throw ls::Error("gl_bench: built without lightslab::oiio, so it needs --env-raw FILE (see the top of gl_bench.cpp)");
#endif
  }();
  if (!write_raw.empty()) {
#if LIGHTSLAB_BENCH_HAVE_OIIO
    write_env_raw(env, write_raw);
    std::fprintf(stderr, "wrote %s\n", write_raw.string().c_str());
    return 0;
#else
    throw ls::Error("gl_bench: --write-env-raw needs a build with lightslab::oiio");
#endif
  }
  const unsigned st = quick ? 16 : 32, uv = quick ? 128 : 256, size = quick ? 256 : 512;
  const ls::Parallel exec{.threads = threads};
  const ls::gl::Context ctx = ls::gl::Context::headless();

  // the bunny in the unit sphere, of a material
  auto add_bunny = [](ls::Scene& scene, const ls::Material& m) {
    ls::TriangleMesh mesh = ls::load_mesh(data_dir() / "bunny.obj");
    if (!mesh.has_normals()) mesh.compute_vertex_normals();
    const ls::Bounds3 b = mesh.bounds();
    const float s = 1.0f / b.radius();
    glm::mat4 t(s);
    t[3] = glm::vec4(-s * b.center(), 1.0f);
    scene.add(std::move(mesh), m, t);
    scene.commit();
  };
  ls::Scene scene;
  add_bunny(scene, ls::Material::glass(kIor));
  const ls::Sphere bound{scene.bounds().center(), scene.bounds().radius()};
  const ls::TraceOptions trace{.max_interactions = 8};
  const ls::Tracer tracer(scene, trace), first(scene, {.max_interactions = 1});
  const ls::PinholeCamera cam(kEye, {0, 0, 0}, {0, 1, 0}, kFov, size, size);
  // A slab around the bunny, facing the eye (not a view slab through the eye: the triangle fans
  // are drawn as seen from the eye and need it off the (s,t) plane).
  const ls::TwoPlane slab = ls::fit_slab(bound, glm::normalize(kEye), 30.0f, {st, st}, {uv, uv});
  std::fprintf(stderr, "bake %u x %u x %u x %u ...\n", st, st, uv, uv);
  ls::BakeOptions bo;
  bo.exec = exec;
  const Field<Geo> geo = std::move(ls::bake<Geo>(tracer, slab, bo).slabs[0]);
  const Field<ReflS> refl = std::move(ls::bake<ReflS>(first, slab, bo).slabs[0]);
  std::fprintf(stderr, "compress (K = 4096) ...\n");
  const auto vgeo = ls::compress(geo, {.codebook_size = 4096}, nullptr, exec);
  const auto vrefl = ls::compress(refl, {.codebook_size = 4096}, nullptr, exec);
  using VGeo = std::remove_cvref_t<decltype(vgeo)>;
  using VRefl = std::remove_cvref_t<decltype(vrefl)>;

  std::printf("# gl_bench%s\n\n", quick ? " --quick" : "");
  std::printf("GL: %s (%s, %s platform). CPU: %s, %u threads.\n", ctx.renderer().c_str(), ctx.version().c_str(),
              ctx.platform().c_str(), cpu_model().c_str(), threads);
  std::printf("Bunny, glass 1.5, %u x %u x %u x %u slab (Covered<Direction3<Half>>, %.1f MiB; VQ K = 4096: "
              "%.1f MiB), city.exr, %u x %u frames.\n\n",
              st, st, uv, uv, geo.size_bytes() / 1048576.0, vgeo.size_bytes() / 1048576.0, size, size);
  std::printf("| model | backend | pass 1 | field | frame ms | GPU pass 1 ms | GPU pass 2 ms | x CPU | PSNR vs "
              "reference dB | PSNR vs CPU dB |\n|---|---|---|---|---|---|---|---|---|---|\n");
  auto run_model = [&]<class M>(M model) {
    const auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
    std::fprintf(stderr, "reference (%s) ...\n", std::string(M::name).c_str());
    const auto ref = ls::render_reference(scene, cam, env_fn, env_fn, model, trace, exec);
    auto psnr = [&](const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
      return ls::compare_images(a, b, size, size, 1.0).psnr_8bit;
    };
    ls::TwoPassRenderer<Field<Geo>, Field<ReflS>, Env> cpu(geo, &refl, env);
    const Timed c = time_frames(cpu, cam, model, exec);
    ls::TwoPassRenderer<VGeo, VRefl, Env> vcpu(vgeo, &vrefl, env);
    const Timed vc = time_frames(vcpu, cam, model, exec);
    auto row = [&](const char* backend, const char* p1, const char* field, const Timed& t, const Timed& base) {
      std::printf("| %s | %s | %s | %s | %.2f | %s | %s | %.2f | %.2f | %s |\n", std::string(M::name).c_str(), backend,
                  p1, field, t.ms, backend[0] == 'g' ? std::to_string(t.pass1).substr(0, 6).c_str() : "-",
                  backend[0] == 'g' ? std::to_string(t.pass2).substr(0, 6).c_str() : "-", c.ms / t.ms,
                  psnr(t.pixels, ref.pixels),
                  &t == &base ? "-" : std::to_string(psnr(t.pixels, base.pixels)).substr(0, 6).c_str());
      std::fflush(stdout);
    };
    row("cpu", "quadrilinear", "dense", c, c);
    row("cpu", "quadrilinear", "VQ", vc, vc);
    using Q = ls::gl::pass1::Quadrilinear;
    using F = ls::gl::pass1::TriangleFan;
    using B = ls::blend::Detect;
    using S = ls::silhouette::Blend;
    {
      ls::gl::TwoPassRenderer<Field<Geo>, Field<ReflS>, Env, B, S, Q> g(ctx, geo, &refl, env);
      row("gl", "quadrilinear", "dense", time_frames(g, cam, model), c);
    }
    {
      ls::gl::TwoPassRenderer<Field<Geo>, Field<ReflS>, Env, B, S, F> g(ctx, geo, &refl, env);
      row("gl", "triangle fan", "dense", time_frames(g, cam, model), c);
    }
    {
      ls::gl::TwoPassRenderer<VGeo, VRefl, Env, B, S, Q> g(ctx, vgeo, &vrefl, env);
      row("gl", "quadrilinear", "VQ (1 pass)", time_frames(g, cam, model), vc);
    }
    {
      ls::gl::TwoPassRenderer<VGeo, VRefl, Env, B, S, F> g(ctx, vgeo, &vrefl, env);
      row("gl", "triangle fan", "VQ (4 parity passes)", time_frames(g, cam, model), vc);
    }
  };
  run_model(ls::shading::Refract{});
  run_model(ls::shading::Fresnel{});
  std::printf("\nx CPU: the CPU dense frame's ms over this row's (same model, same run). PSNR vs CPU: against the CPU "
              "frame of the same field (dense or VQ).\n\n");

  // Dispersion: three refraction fields, one per channel (the green one is geo), pass 1 once per
  // field, pass 2 each channel from its own.
  {
    ls::Scene disp;
    add_bunny(disp, ls::Material::dispersive({1.48f, kIor, 1.53f}));
    std::vector<Field<Geo>> fields;
    for (unsigned c : {0u, 2u}) {
      std::fprintf(stderr, "bake channel %u ...\n", c);
      ls::TraceOptions o = trace;
      o.channel = c;
      const ls::Tracer t(disp, o);
      fields.push_back(std::move(ls::bake<Geo>(t, slab, bo).slabs[0]));
    }
    using PC = ls::PerChannel<Field<Geo>>;
    const PC pc{{&fields[0], &geo, &fields[1]}};
    const auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
    std::fprintf(stderr, "reference (dispersive) ...\n");
    const auto ref = ls::render_reference(disp, cam, env_fn, env_fn, ls::shading::Refract{}, trace, exec);
    ls::TwoPassRenderer<PC, Field<ReflS>, Env> cpu(pc, nullptr, env);
    const Timed c = time_frames(cpu, cam, ls::shading::Refract{}, exec);
    std::printf("Dispersion (IOR 1.48 / 1.5 / 1.53, three %u x %u x %u x %u fields, refract):\n\n", st, st, uv, uv);
    std::printf("| backend | frame ms | pass 1 ms | pass 2 ms | x CPU | PSNR vs reference dB | PSNR vs CPU dB |\n"
                "|---|---|---|---|---|---|---|\n");
    auto rowd = [&](const char* backend, const Timed& t) { backend_row(backend, t, c, ref.pixels, size); };
    rowd("cpu", c);
    ls::gl::TwoPassRenderer<PC, Field<ReflS>, Env> g(ctx, pc, nullptr, env);
    rowd("gl", time_frames(g, cam, ls::shading::Refract{}));
    std::printf("\n");
  }

  // Pass 2 as a 4D lookup: Covered<Ray4<Half>> codes into an illumination light field. Until
  // issue 5 bakes such codes with Embree, a synthetic scene (as tests/support/ray4_scene.hpp):
  // each ray that hits a sphere of radius 0.8 leaves on a bent path, stored as (u,v,s,t) in an
  // illumination field of smooth RGB radiance behind it; no reference image, the CPU is the truth.
  {
    using R4 = ls::Covered<ls::Ray4<ls::Half>>;
    const unsigned gst = quick ? 8 : 16, guv = quick ? 128 : 256, ist = quick ? 16 : 32, iuv = quick ? 64 : 128;
    Field<ls::Rgb<ls::Half>> illum(ls::TwoPlane(ls::PlaneRect{-1.5f, {-2.5f, -2.5f}, {2.5f, 2.5f}, {ist, ist}},
                                                ls::PlaneRect{-3.5f, {-4.0f, -4.0f}, {4.0f, 4.0f}, {iuv, iuv}}));
    illum.fill(
        [](const ls::Ray& r) {
          const glm::vec3 p = r.origin, d = r.direction;
          return glm::vec3(0.5f + 0.4f * std::sin(2.0f * p.x + 3.0f * d.x),
                           0.5f + 0.3f * std::cos(1.5f * p.y - 2.0f * d.y), 0.4f + 0.3f * d.z * d.z);
        },
        exec);
    Field<R4> geo4(ls::TwoPlane(ls::PlaneRect{2.0f, {-1.6f, -1.6f}, {1.6f, 1.6f}, {gst, gst}},
                                ls::PlaneRect{0.0f, {-1.2f, -1.2f}, {1.2f, 1.2f}, {guv, guv}}));
    geo4.fill(
        [&](const ls::Ray& r) {
          ls::CoveredValue<glm::vec4> out;
          const glm::vec3 o = r.origin, d = glm::normalize(r.direction);
          const float b = glm::dot(o, d), c = glm::dot(o, o) - 0.64f, disc = b * b - c;
          if (disc <= 0.0f) return out;
          const glm::vec3 hit = o + (-b - std::sqrt(disc)) * d;
          const ls::Encoded<4> e = illum.param().encode(ls::Ray{hit, glm::normalize(d - 0.35f * hit)});
          if (e.status != ls::QueryStatus::ok) return out;
          out.value = e.coord;
          out.coverage = 1.0f;
          return out;
        },
        exec);
    const ls::PinholeCamera cam4({0.1f, 0.05f, 4.0f}, {0, 0, 0}, {0, 1, 0}, 35.0f, size, size);
    using I = Field<ls::Rgb<ls::Half>>;
    ls::TwoPassRenderer<Field<R4>, Field<ReflS>, I> cpu(geo4, nullptr, illum);
    const Timed c = time_frames(cpu, cam4, ls::shading::Refract{}, exec);
    std::printf("Ray4 codes (pass 2 as a 4D lookup, synthetic scene): geometry %u x %u x %u x %u (%.1f MiB), "
                "illumination %u x %u x %u x %u Rgb<Half>.\n\n",
                gst, gst, guv, guv, geo4.size_bytes() / 1048576.0, ist, ist, iuv, iuv);
    std::printf("| backend | pass 1 | frame ms | pass 1 ms | pass 2 ms | x CPU | PSNR vs CPU dB |\n"
                "|---|---|---|---|---|---|---|\n");
    auto row4 = [&](const char* backend, const char* p1, const Timed& t) {
      std::printf("| %s | %s | %.2f | %.3f | %.3f | %.2f | %s |\n", backend, p1, t.ms, t.pass1, t.pass2, c.ms / t.ms,
                  &t == &c ? "-" : std::to_string(ls::compare_images(t.pixels, c.pixels, size, size, 1.0).psnr_8bit)
                                       .substr(0, 6)
                                       .c_str());
      std::fflush(stdout);
    };
    row4("cpu", "quadrilinear", c);
    {
      ls::gl::TwoPassRenderer<Field<R4>, Field<ReflS>, I> g(ctx, geo4, nullptr, illum);
      row4("gl", "quadrilinear", time_frames(g, cam4, ls::shading::Refract{}));
    }
    {
      ls::gl::TwoPassRenderer<Field<R4>, Field<ReflS>, I, ls::blend::Detect, ls::silhouette::Blend,
                              ls::gl::pass1::TriangleFan>
          g(ctx, geo4, nullptr, illum);
      row4("gl", "triangle fan", time_frames(g, cam4, ls::shading::Refract{}));
    }
    std::printf("\n");
  }

  // Ray4 codes in the SlabAtlas of a multi-slab Illumination: the near-field room.
  {
    using Illum = ls::Illumination<ls::Rgb<ls::Half>, Env>;
    const unsigned gst = quick ? 8 : 16, guv = quick ? 96 : 192;
    ls::Surroundings room;
    ls::test::add_near_field_room(room, 1.0f);
    room.commit();
    ls::Scene sphere;
    ls::test::add_near_field_object(sphere);
    const ls::Tracer st4(sphere);
    const glm::vec3 eye = ls::test::near_field_eye;
    const ls::PinholeCamera camn(eye, {0, 0, 0}, {0, 1, 0}, 26.0f, size, size);
    const ls::TwoPlane view = ls::test::near_field_view(gst, guv);
    std::fprintf(stderr, "capture and bake (near field) ...\n");
    const Env map = ls::capture_environment(room, glm::vec3(0.0f), ls::LatLong(1024, 512), ls::test::Sky{}, exec);
    const auto box = ls::fit_box_slabs(ls::test::near_field_volume, {16, 16}, {24, 24});
    const Illum illum(ls::capture<ls::Rgb<ls::Half>>(room, std::vector<ls::TwoPlane>(box.begin(), box.end()),
                                                     ls::test::near_field_volume, ls::test::Sky{}, ls::CaptureOptions{exec, 1}),
                      map);
    using R4 = ls::Covered<ls::Ray4<ls::Half>>;
    const Field<R4> codes = std::move(ls::bake(st4, view, bo, ls::AtlasRay4Code<ls::Half>{illum.atlas()}).slabs[0]);
    const auto ref = ls::render_reference(sphere, camn, ls::SurroundingsRadiance{&room, ls::test::Sky{}},
                                          ls::shading::Refract{}, {}, exec);
    ls::TwoPassRenderer<Field<R4>, Field<ReflS>, Illum> cpu(codes, nullptr, illum);
    const Timed c = time_frames(cpu, camn, ls::shading::Refract{}, exec);
    std::printf("Ray4 codes in a multi-slab illumination (near-field room; six slabs of 16^2 x 24^2 Rgb<Half> + a "
                "1024 x 512 fallback map; geometry view slab %u x %u x %u x %u, %.1f MiB; blend::Detect):\n\n",
                gst, gst, guv, guv, codes.size_bytes() / 1048576.0);
    std::printf("| backend | frame ms | pass 1 ms | pass 2 ms | x CPU | PSNR vs reference dB | PSNR vs CPU dB |\n"
                "|---|---|---|---|---|---|---|\n");
    auto rowa = [&](const char* backend, const Timed& t) { backend_row(backend, t, c, ref.pixels, size); };
    rowa("cpu", c);
    ls::gl::TwoPassRenderer<Field<R4>, Field<ReflS>, Illum> g(ctx, codes, nullptr, illum);
    rowa("gl", time_frames(g, camn, ls::shading::Refract{}));
    std::printf("\nPSNR vs reference: the whole frame (the background is the illumination along the camera ray). "
                "Pass times: the CPU's wall time, the GPU's timer queries.\n");
    // Fresnel: the first-surface reflection along rays in the same light field
    using SurfS = ls::Covered<ls::Surface<ls::Half>>;
    const ls::Tracer first_surface(sphere, {.max_interactions = 1});
    const Field<SurfS> surf = std::move(ls::bake<SurfS>(first_surface, view, bo).slabs[0]);
    const ls::SurfaceReflection<Field<SurfS>> by_surface(surf, 1.5f);
    const auto ref_f = ls::render_reference(sphere, camn, ls::SurroundingsRadiance{&room, ls::test::Sky{}},
                                            ls::shading::Fresnel{}, {}, exec);
    ls::TwoPassRenderer<Field<R4>, ls::SurfaceReflection<Field<SurfS>>, Illum> cpu_f(codes, &by_surface, illum);
    const Timed cf = time_frames(cpu_f, camn, ls::shading::Fresnel{}, exec);
    std::printf("\nFresnel glass in the same room, the reflection along rays in the same light field (a "
                "SurfaceReflection of a %.1f MiB surface field; PSNR against the reference's Fresnel model):\n\n",
                surf.size_bytes() / 1048576.0);
    std::printf("| backend | frame ms | pass 1 ms | pass 2 ms | x CPU | PSNR vs reference dB | PSNR vs CPU dB |\n"
                "|---|---|---|---|---|---|---|\n");
    auto rowf = [&](const char* backend, const Timed& t) { backend_row(backend, t, cf, ref_f.pixels, size); };
    rowf("cpu", cf);
    ls::gl::TwoPassRenderer<Field<R4>, ls::SurfaceReflection<Field<SurfS>>, Illum> gf(ctx, codes, &by_surface, illum);
    rowf("gl", time_frames(gf, camn, ls::shading::Fresnel{}));
    // glossy mirror (GGX 0.5): the reflected rays read the illumination prefiltered with the lobe
    // (render/prefilter_illumination.hpp), pivoted at the free volume's centre
    Illum pivoted = illum;
    pivoted.set_free_volume(ls::test::near_field_volume);
    ls::PrefilterOptions po;
    po.samples = 32;
    const auto tp = std::chrono::steady_clock::now();
    const Illum glossy = ls::prefilter_ggx(pivoted, 0.5f, po, exec);
    const double prefilter_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count();
    const ls::SurroundingsRadiance radiance{&room, ls::test::Sky{}};
    const auto ref_g = ls::render_reference(sphere, camn, radiance, ls::GlossyRadiance{radiance, 0.5f, 16u, 12u},
                                            ls::shading::Mirror{}, {}, exec);
    cpu_f.set_reflection_environment(&glossy);
    const Timed cg = time_frames(cpu_f, camn, ls::shading::Mirror{}, exec);
    std::printf("\nA glossy mirror (GGX 0.5) in the same room, its reflected rays in the light field prefiltered with "
                "the lobe (32 lobe rays a sample, %.2f s on the CPU); PSNR against the reference that integrates the "
                "lobe at the traced first hit (GlossyRadiance, 16 x 12 rays a pixel):\n\n",
                prefilter_s);
    std::printf("| backend | frame ms | pass 1 ms | pass 2 ms | x CPU | PSNR vs reference dB | PSNR vs CPU dB |\n"
                "|---|---|---|---|---|---|---|\n");
    auto rowg = [&](const char* backend, const Timed& t) { backend_row(backend, t, cg, ref_g.pixels, size); };
    rowg("cpu", cg);
    gf.set_reflection_environment(&glossy);
    rowg("gl", time_frames(gf, camn, ls::shading::Mirror{}));
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "gl_bench: %s\n", e.what());
  return 1;
}
