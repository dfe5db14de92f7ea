// SPDX-License-Identifier: MIT
// REQUIRES: embree
// Near-field illumination (issue 5): the frame time of pass 2 as a 4D lookup in an illumination
// light field beside pass 2 as an environment-map lookup, the memory of each field, and the
// speed against error of the illumination field's resolution, all in one run.
//
// Scene: tests/support/near_field.hpp (a glass sphere of radius 0.5, IOR 1.5, in front of a
// textured wall over a textured floor beside a side wall, directional + ambient light, sky); the
// walls close (scale 1). Camera (0.15, 0.25, 2.6) looking at the sphere, 26 degrees, 512 x 512
// (--quick: 256 x 256), 2 threads. Geometry fields on a view slab through the eye,
// 16 x 16 x 192 x 192 (--quick: 8 x 8 x 96 x 96): direction codes (Covered<Direction3<Half>>) for
// the map, Ray4 codes in the SlabAtlas of the six box slabs around the sphere's free volume
// (Covered<Ray4<Half>>, AtlasRay4Code). The map: the surroundings seen from the centre,
// lat-long 1024 x 512. The light field: six slabs, each (s,t) S x S and (u,v) U x U, swept.
//
// Each row: capture time, frame ms (median of 9), pass 1 and pass 2 ms of that frame, the
// illumination's memory, and PSNR (8-bit sRGB) against the direct Embree reference over the pixels
// all renders see as the object; "x map" is the map frame's ms over the row's (same run).
// Relighting (render/relight.hpp): the map's frame and the finest light field's relit by a point
// and a directional light (GGX, alpha 0.05; a Covered<Surface<Half>> field on the same view
// slab, its CoverageTiles built once), the highlights' ms (median of 9 after an untimed run)
// beside that frame's, and PSNR against the reference relit alike at its traced first hits
// (add_highlights).
// Fresnel glass (the first-surface reflection too): the map's frame with a Reflection field (its
// direction looked up in the map) and the finest light field's with a SurfaceReflection of the
// surface field (the reflected ray looked up in the light field), frame ms beside the same
// renderer's refraction frame, and PSNR against the reference's Fresnel model.
//   illumination_bench [--quick] [--threads N]
#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/capture.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/field/illumination.hpp>
#include <lightslab/param/lat_long.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/relight.hpp>
#include <lightslab/render/prefilter.hpp>
#include <lightslab/render/prefilter_illumination.hpp>
#include <lightslab/render/two_pass.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"

#include "../tests/support/near_field.hpp"

namespace ls = lightslab;
using Clock = std::chrono::steady_clock;
using Env = ls::EnvironmentMap<ls::LatLong>;
using Illum = ls::Illumination<ls::Rgb<ls::Half>, Env>;
using Refl = ls::LightField<ls::Covered<ls::Reflection<ls::Half>>, ls::TwoPlane>;

namespace {

struct Timed {
  double frame_ms, pass1_ms, pass2_ms;
};

template <class R, class M = ls::shading::Refract>
Timed time_frames(R& renderer, const ls::PinholeCamera& cam, const ls::Parallel& exec, M model = {}) {
  std::vector<Timed> t;
  for (int i = 0; i < 9; ++i) {
    const auto a = Clock::now();
    const auto& f = renderer.render(cam, model, exec);
    t.push_back({std::chrono::duration<double, std::milli>(Clock::now() - a).count(), f.pass1_ms, f.pass2_ms});
  }
  std::sort(t.begin(), t.end(), [](const Timed& x, const Timed& y) { return x.frame_ms < y.frame_ms; });
  return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) try {
  bool quick = false;
  unsigned threads = 2;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") quick = true;
    else if (a == "--threads" && i + 1 < argc) threads = static_cast<unsigned>(std::stoul(argv[++i]));
    else {
      std::fprintf(stderr, "usage: illumination_bench [--quick] [--threads N]\n");
      return 2;
    }
  }
  const ls::Parallel exec{.threads = threads};
  const std::uint32_t size = quick ? 256 : 512, gst = quick ? 8 : 16, guv = quick ? 96 : 192;

  ls::Surroundings room;
  ls::test::add_near_field_room(room, 1.0f);
  room.commit();
  ls::Scene scene;
  ls::test::add_near_field_object(scene);
  const ls::Tracer tracer(scene);
  const glm::vec3 eye = ls::test::near_field_eye;
  const ls::PinholeCamera cam(eye, {0, 0, 0}, {0, 1, 0}, 26.0f, size, size);
  const ls::TwoPlane view = ls::test::near_field_view(gst, guv);
  ls::BakeOptions bo;
  bo.exec = exec;
  const auto dirs = ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, view, bo);

  auto t0 = Clock::now();
  const Env env = ls::capture_environment(room, glm::vec3(0.0f), ls::LatLong(1024, 512), ls::test::Sky{}, exec);
  const double env_s = std::chrono::duration<double>(Clock::now() - t0).count();

  // the reference: the median of 3 traces after an untimed one (a first run pays for page faults
  // on fresh allocations), as the frames' medians are of warm renderers
  ls::ReferenceImage ref;
  const double ref_ms = lightslab_bench::warm_median_ms(3, [&] {
    ls::render_reference_into(ref, scene, cam, ls::SurroundingsRadiance{&room, ls::test::Sky{}}, ls::shading::Refract{},
                              {}, exec);
  });

  ls::TwoPassRenderer<std::decay_t<decltype(dirs.slabs[0])>, Refl, Env> map_r(dirs.slabs[0], nullptr, env);
  const Timed map_t = time_frames(map_r, cam, exec);
  const std::vector<glm::vec3> map_px = map_r.frame().pixels;
  const std::vector<float> map_cov = map_r.frame().coverage;

  struct Row {
    unsigned st, uv;
    double capture_s, mib, psnr;
    Timed t;
    std::size_t blended;
  };
  std::vector<Row> rows;
  std::vector<std::vector<glm::vec3>> frames;
  std::vector<std::vector<float>> covs;
  const std::vector<std::pair<unsigned, unsigned>> sweep =
      quick ? std::vector<std::pair<unsigned, unsigned>>{{8, 16}, {16, 24}}
            : std::vector<std::pair<unsigned, unsigned>>{{8, 16}, {12, 24}, {16, 24}, {24, 32}, {32, 48}, {48, 64}};
  std::size_t ray4_bytes = 0;
  using R4Field = ls::LightField<ls::Covered<ls::Ray4<ls::Half>>, ls::TwoPlane>;
  std::optional<Illum> finest;  // the last row's light field and codes, for the Fresnel table
  std::optional<R4Field> finest_codes;
  std::optional<Illum> glossy_src;  // the 16^2 x 24^2 row's, for the glossy table
  std::optional<R4Field> glossy_codes;
  for (const auto& [st, uv] : sweep) {
    const auto box = ls::fit_box_slabs(ls::test::near_field_volume, {st, st}, {uv, uv});
    t0 = Clock::now();
    Illum illum(ls::capture<ls::Rgb<ls::Half>>(room, std::vector<ls::TwoPlane>(box.begin(), box.end()),
                                               ls::test::near_field_volume, ls::test::Sky{}, ls::CaptureOptions{exec, 1}),
                env);
    const double cap_s = std::chrono::duration<double>(Clock::now() - t0).count();
    auto r4 = ls::bake(tracer, view, bo, ls::AtlasRay4Code<ls::Half>{illum.atlas()});
    ray4_bytes = r4.slabs[0].size_bytes();
    {
      ls::TwoPassRenderer<R4Field, Refl, Illum> r(r4.slabs[0], nullptr, illum);
      const Timed t = time_frames(r, cam, exec);
      frames.push_back(r.frame().pixels);
      covs.push_back(r.frame().coverage);
      rows.push_back({st, uv, cap_s, (illum.size_bytes() - env.size_bytes()) / 1048576.0, 0.0, t, r.frame().direction_blended});
    }
    if (st == 16 && uv == 24) {  // the glossy table's light field
      glossy_src.emplace(illum);
      glossy_codes.emplace(r4.slabs[0]);
    }
    finest.emplace(std::move(illum));
    finest_codes.emplace(std::move(r4.slabs[0]));
  }
  std::vector<char> mask(cam.pixel_count());
  std::size_t obj = 0;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    bool m = ref.coverage[i] >= 1.0f && map_cov[i] >= 1.0f;
    for (const auto& c : covs) m = m && c[i] >= 1.0f;
    mask[i] = m;
    obj += m;
  }
  for (std::size_t k = 0; k < rows.size(); ++k) rows[k].psnr = ls::psnr_8bit_masked(frames[k], ref.pixels, mask);
  const double map_psnr = ls::psnr_8bit_masked(map_px, ref.pixels, mask);

  const ls::Tracer first(scene, {.max_interactions = 1});
  const auto surface = ls::bake<ls::Covered<ls::Surface<ls::Half>>>(first, view, bo);
  const ls::CoverageTiles surface_tiles(surface.slabs[0], exec);  // built once, as the renderer's
  const std::vector<ls::LocalLight> lights{ls::LocalLight::point({1.6f, 2.2f, 2.4f}, glm::vec3(14.0f)),
                                           ls::LocalLight::directional({-0.8f, 0.5f, 0.6f}, glm::vec3(0.8f, 0.9f, 1.0f))};
  const ls::lobe::Ggx lobe{0.05f};
  ls::ReferenceImage ref_relit = ref;
  ls::add_highlights(ref_relit, scene, cam, lights, lobe, 1.5f, exec);
  struct Relit {
    double ms, untiled_ms, psnr;
  };
  auto relit = [&](const std::vector<glm::vec3>& px, const std::vector<float>& cov) {
    ls::RenderedFrame f;
    f.width = f.height = size;
    f.coverage = cov;
    std::vector<double> t, u;  // alternated: with the tiles, and every ray looked up
    for (int i = 0; i < 10; ++i) {
      f.pixels = px;
      auto a = Clock::now();
      ls::relight(f, cam, surface.slabs[0], lights, lobe, 1.5f, exec);
      if (i > 0) u.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
      f.pixels = px;
      a = Clock::now();
      ls::relight(f, cam, surface.slabs[0], surface_tiles, lights, lobe, 1.5f, exec);
      if (i > 0) t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
    }
    std::sort(t.begin(), t.end());
    std::sort(u.begin(), u.end());
    return Relit{t[t.size() / 2], u[u.size() / 2], ls::psnr_8bit_masked(f.pixels, ref_relit.pixels, mask)};
  };
  const Relit map_relit = relit(map_px, map_cov), lf_relit = relit(frames.back(), covs.back());

  // Fresnel: the map's reflection by direction from a Reflection field, the light field's along
  // rays from the surface field (SurfaceReflection); each beside its refraction frame
  const auto reflection = ls::bake<ls::Covered<ls::Reflection<ls::Half>>>(first, view, bo);
  ls::ReferenceImage ref_f;
  ls::render_reference_into(ref_f, scene, cam, ls::SurroundingsRadiance{&room, ls::test::Sky{}}, ls::shading::Fresnel{},
                            {}, exec);
  using SurfaceField = std::decay_t<decltype(surface.slabs[0])>;
  const ls::SurfaceReflection<SurfaceField> by_surface(surface.slabs[0], 1.5f);
  ls::TwoPassRenderer<std::decay_t<decltype(dirs.slabs[0])>, Refl, Env> map_f(dirs.slabs[0], &reflection.slabs[0], env);
  ls::TwoPassRenderer<R4Field, ls::SurfaceReflection<SurfaceField>, Illum> lf_f(*finest_codes, &by_surface, *finest);
  const Timed map_ft = time_frames(map_f, cam, exec, ls::shading::Fresnel{});
  const double map_f_psnr = ls::psnr_8bit_masked(map_f.frame().pixels, ref_f.pixels, mask);
  const Timed lf_ft = time_frames(lf_f, cam, exec, ls::shading::Fresnel{});
  const double lf_f_psnr = ls::psnr_8bit_masked(lf_f.frame().pixels, ref_f.pixels, mask);
  const Timed lf_rt = time_frames(lf_f, cam, exec, ls::shading::Refract{});  // the same renderer, refraction only

  // Glossy mirror: reflection along rays in the 16^2 x 24^2 light field prefiltered with the GGX
  // lobe (render/prefilter_illumination.hpp), against the same field unfiltered and by direction
  // in the map prefiltered alike; the reference integrates the lobe over the room at the traced
  // first hit (GlossyRadiance, 32 x 24 rays a pixel)
  struct GlossyRow {
    float roughness;
    double prefilter_s, small_prefilter_s, map_prefilter_s, psnr_lf, psnr_small, psnr_sharp, psnr_map;
    Timed lf, map;
  };
  std::vector<GlossyRow> glossy_rows;
  {
    glossy_src->set_free_volume(ls::test::near_field_volume);
    ls::TwoPassRenderer<R4Field, ls::SurfaceReflection<SurfaceField>, Illum> lf_g(*glossy_codes, &by_surface, *glossy_src);
    ls::TwoPassRenderer<std::decay_t<decltype(dirs.slabs[0])>, Refl, Env> map_g(dirs.slabs[0], &reflection.slabs[0], env);
    const std::vector<glm::vec3> sharp = lf_g.render(cam, ls::shading::Mirror{}, exec).pixels;
    const ls::SurroundingsRadiance radiance{&room, ls::test::Sky{}};
    for (const float r : {0.3f, 0.5f, 0.7f}) {
      GlossyRow g{r, 0, 0, 0, 0, 0, 0, 0, {}, {}};
      ls::PrefilterOptions opt;
      opt.samples = 32;
      t0 = Clock::now();
      const Illum glossy = ls::prefilter_ggx(*glossy_src, r, opt, exec);
      g.prefilter_s = std::chrono::duration<double>(Clock::now() - t0).count();
      // the same, its fallback map prefiltered into one sized to the lobe (the same slabs)
      t0 = Clock::now();
      const Illum glossy_small =
          ls::prefilter_ggx(*glossy_src, r, ls::glossy_param(glossy_src->fallback()->param(), r), opt, exec);
      g.small_prefilter_s = std::chrono::duration<double>(Clock::now() - t0).count();
      lf_g.set_reflection_environment(&glossy_small);
      const std::vector<glm::vec3> small_px = lf_g.render(cam, ls::shading::Mirror{}, exec).pixels;
      t0 = Clock::now();
      const Env glossy_map = ls::prefilter_ggx(env, ls::LatLong(256, 128), r, {}, exec);
      g.map_prefilter_s = std::chrono::duration<double>(Clock::now() - t0).count();
      lf_g.set_reflection_environment(&glossy);
      map_g.set_reflection_environment(&glossy_map);
      g.lf = time_frames(lf_g, cam, exec, ls::shading::Mirror{});
      const std::vector<glm::vec3> lf_px = lf_g.frame().pixels;
      g.map = time_frames(map_g, cam, exec, ls::shading::Mirror{});
      ls::ReferenceImage ref_g;
      ls::render_reference_into(ref_g, scene, cam, radiance, ls::GlossyRadiance{radiance, r}, ls::shading::Mirror{}, {},
                                exec);
      g.psnr_lf = ls::psnr_8bit_masked(lf_px, ref_g.pixels, mask);
      g.psnr_small = ls::psnr_8bit_masked(small_px, ref_g.pixels, mask);
      g.psnr_sharp = ls::psnr_8bit_masked(sharp, ref_g.pixels, mask);
      g.psnr_map = ls::psnr_8bit_masked(map_g.frame().pixels, ref_g.pixels, mask);
      glossy_rows.push_back(g);
    }
  }

  std::printf("# illumination_bench\n\n");
  std::printf("Near-field scene (tests/support/near_field.hpp, walls at scale 1), glass sphere IOR 1.5; %u x %u frames, "
              "%u threads; geometry view slab %u x %u x %u x %u (direction codes %.1f MiB, Ray4 codes %.1f MiB); "
              "%zu object pixels. Direct Embree reference: %.1f ms.\n\n",
              size, size, threads, gst, gst, guv, guv, dirs.slabs[0].size_bytes() / 1048576.0, ray4_bytes / 1048576.0,
              obj, ref_ms);
  std::printf("| illumination | capture s | MiB | frame ms | pass 1 ms | pass 2 ms | x map | x reference | pixels blended as rays | PSNR object dB |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  std::printf("| lat-long map 1024 x 512 (seen from the centre) | %.2f | %.1f | %.2f | %.2f | %.2f | 1.00 | %.1f | - | %.2f |\n",
              env_s, env.size_bytes() / 1048576.0, map_t.frame_ms, map_t.pass1_ms, map_t.pass2_ms, ref_ms / map_t.frame_ms,
              map_psnr);
  for (const Row& r : rows)
    std::printf("| light field 6 x %u^2 x %u^2 (+ map) | %.2f | %.1f | %.2f | %.2f | %.2f | %.2f | %.1f | %zu | %.2f |\n", r.st,
                r.uv, r.capture_s, r.mib, r.t.frame_ms, r.t.pass1_ms, r.t.pass2_ms, map_t.frame_ms / r.t.frame_ms,
                ref_ms / r.t.frame_ms, r.blended, r.psnr);
  std::printf("\nx map: the map frame's ms over the row's; x reference: the reference's ms over the row's (same run). "
              "MiB: the illumination field alone (the light field's fallback map adds the map's).\n");
  std::printf("\n| relit by a point and a directional light, GGX 0.05 (surface field %.1f MiB) | highlights ms | "
              "without tiles ms | frame ms | x frame | PSNR object dB relit | PSNR object dB unrelit |\n"
              "|---|---|---|---|---|---|---|\n",
              surface.slabs[0].size_bytes() / 1048576.0);
  std::printf("| lat-long map frame | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", map_relit.ms, map_relit.untiled_ms,
              map_t.frame_ms, map_relit.ms / map_t.frame_ms, map_relit.psnr, map_psnr);
  std::printf("| light field 6 x %u^2 x %u^2 frame | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", rows.back().st,
              rows.back().uv, lf_relit.ms, lf_relit.untiled_ms, rows.back().t.frame_ms, lf_relit.ms / rows.back().t.frame_ms,
              lf_relit.psnr, rows.back().psnr);
  std::printf("\nx frame: the highlights' ms (with the surface's CoverageTiles) over the frame's (same run): what "
              "relighting adds to a frame; without tiles: every camera ray looked up (alternated with it). PSNR relit: "
              "against the reference relit alike (its highlights at traced first hits).\n");
  std::printf("\n| Fresnel (reflection %.1f MiB Reflection field / the surface field) | frame ms | pass 1 ms | pass 2 ms | "
              "refraction frame ms | x refraction | PSNR object dB |\n|---|---|---|---|---|---|---|\n",
              reflection.slabs[0].size_bytes() / 1048576.0);
  std::printf("| lat-long map, reflection by direction | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", map_ft.frame_ms,
              map_ft.pass1_ms, map_ft.pass2_ms, map_t.frame_ms, map_ft.frame_ms / map_t.frame_ms, map_f_psnr);
  std::printf("| light field 6 x %u^2 x %u^2, reflection along rays (SurfaceReflection) | %.2f | %.2f | %.2f | %.2f | %.2f "
              "| %.2f |\n",
              rows.back().st, rows.back().uv, lf_ft.frame_ms, lf_ft.pass1_ms, lf_ft.pass2_ms, lf_rt.frame_ms,
              lf_ft.frame_ms / lf_rt.frame_ms, lf_f_psnr);
  std::printf("\nx refraction: the Fresnel frame's ms over the same illumination's refraction frame (same run). PSNR: "
              "against the reference's Fresnel model (direct Embree, reflection from the first hit in the room).\n");
  std::printf("\n| glossy mirror, GGX roughness | light field 6 x 16^2 x 24^2 prefiltered, s | its frame ms | with a "
              "lobe-sized fallback, s (fallback size) | map 256 x 128 prefiltered, s | its frame ms | PSNR object dB, "
              "prefiltered light field | with the lobe-sized fallback | the same field unfiltered | prefiltered map |\n"
              "|---|---|---|---|---|---|---|---|---|---|\n");
  for (const GlossyRow& g : glossy_rows) {
    const ls::LatLong small = ls::glossy_param(glossy_src->fallback()->param(), g.roughness);
    std::printf("| %.1f | %.2f | %.2f | %.2f (%u x %u) | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", g.roughness,
                g.prefilter_s, g.lf.frame_ms, g.small_prefilter_s, small.width(), small.height(), g.map_prefilter_s,
                g.map.frame_ms, g.psnr_lf, g.psnr_small, g.psnr_sharp, g.psnr_map);
  }
  std::printf("\nGlossy: the mirror model, its reflection through a SurfaceReflection along rays in the light field "
              "prefiltered with the lobe (32 lobe rays a sample, pivoted at the free volume's centre; its 1024 x 512 "
              "fallback map prefiltered at that size, or at the size glossy_param gives the lobe), or by direction "
              "from a Reflection field in the map prefiltered alike; PSNR against the reference that integrates the "
              "lobe over the room at the traced first hit (GlossyRadiance, 768 rays a pixel).\n");
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "illumination_bench: %s\n", e.what());
  return 1;
}
