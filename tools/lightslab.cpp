// SPDX-License-Identifier: MIT
// lightslab: the command line.
//
//   lightslab capture --bound cx,cy,cz,r --room x0,y0,z0,x1,y1,z1 [--wall-texture FILE] [--floor-texture FILE]
//                   [--texture-repeat N] [--open +y,...|none] [--light dx,dy,dz,E]... [--ambient A] [--env MAP.exr]
//                   [--st-res S] [--uv-res U] [--spp N] [--precision f16|f32] [--threads T] -o I.exr
//   lightslab capture --bound ... --room ... [...] [--target-psnr DB] [--max-mib M] [--max-frame-ms T]
//                   [--cheapest memory|time] [--curves report.csv] [--curves-scene NAME] [--dry-run] [-o I.exr]
//   lightslab bake  (--mesh FILE | --sphere cx,cy,cz,r) --ior N[,N,N] [--mirror] [--slab auto|box|...]
//                   --st-res S[xT] --uv-res U[xV] [--code dir3|reflection|surface|texcoord:MAP|ray4 [--illumination I.exr]]
//                   [--precision f32|f16|unorm16|unorm8]
//                   [--max-bounces K] [--part i/n] [--threads T] [--checkpoint SECONDS] [--resume] -o F.exr
//   lightslab bake  (--mesh FILE | --sphere ...) --ior N [...] [--target-psnr DB] [--max-mib M] [--max-frame-ms T]
//                   [--cheapest memory|time] [--curves report.csv] [--curves-scene NAME] [--dry-run] -o F.exr
//   lightslab trace (--mesh FILE | --sphere ...) --ior N [--mirror] [--max-bounces K]   < rays
//   lightslab query F.exr                                                             < rays
//   lightslab info  F.exr [--json]
//   lightslab merge PART.exr... -o F.exr
//   lightslab compress F.exr --codebook N [--block 2] [--seed S] [--iterations I] [--training-blocks B]
//                   [--search auto|exhaustive|pruned] [--probes P] [--verify B] [--threads T] [--quiet] -o F.vq.exr
//   lightslab render F.exr [--reflect R.exr] --env MAP.exr [--material refract|mirror|fresnel] CAMERA -o OUT [--repeat N]
//   lightslab render F.exr --illumination I.exr [--env MAP.exr] CAMERA -o OUT [--repeat N]        (F: bake --code ray4)
//                   [--material mirror|fresnel --surface S.exr]
//   lightslab render ... [--surface S.exr --highlight point:X,Y,Z,I|dir:DX,DY,DZ,E ... [--lobe ggx:A|phong:K]]  (relit)
//   lightslab reference (--mesh FILE | --sphere ...) --ior N [--material ...] --env MAP.exr CAMERA -o OUT [--spp N] [--repeat N]
//                   [--highlight ... [--lobe ...]]
//   lightslab reference (--mesh FILE | --sphere ...) --ior N [--material ...] --room ... (capture's room options)
//                   [--env MAP.exr] CAMERA -o OUT [--spp N] [--repeat N]
//   lightslab compare A B [--peak P]
//     CAMERA: --eye x,y,z --target x,y,z --up x,y,z --fov DEG --size WxH; OUT: .exr (linear) or .png (sRGB)
//
// trace and query read one ray "ox oy oz dx dy dz" per line from standard input and print the
// outgoing ray "ox oy oz dx dy dz status" per line. status: hit, miss, outside (query: the ray is
// not covered by the field), and for trace also leak (the mesh is open along the path) and
// bounce_limit. Where a code stores no position (direction codes), the origin is "nan nan nan".
//
// compress vector-quantizes a dense field (the paper's section 5: 2x2x2x2 blocks, 16-bit
// indices, vq/train.hpp) into a VQ file (io/vq_file.hpp), slab by slab, keeping its FieldInfo.
// It reads the codes bake writes (covered_direction3, covered_reflection, covered_texcoord2)
// and compresses their half-float variant, as render renders it: f16 stays f16, f32, unorm16 and
// unorm8 samples are converted first (it says so, and records vq.source_precision). It prints
// one line per slab (codebook, blocks, iterations, distortions, seconds, memory ratio) and the
// file sizes; progress goes to standard error (a bar on a terminal, else a line per stage).
// info, query and render read VQ files as they read dense ones, and query and render look rays
// up in the compressed form directly, without decompressing: the f16 VQ files of 16-bit indices
// and 2x2x2x2 blocks that compress writes (query: covered_direction3 or covered_reflection;
// render: one covered_direction3 or covered_texcoord2 field, whose --reflect must then be a VQ
// file too; the three fields of a dispersive render stay dense).
//
// Near-field illumination (the paper's section 4.1): capture traces the inside of a room box
// (floor and walls textured, PNG/JPEG textures read as sRGB and linearized, the sides of --open
// left open onto --env or a constant 0.5 sky; directional lights and ambient light, Lambertian,
// bake/surroundings.hpp) into RGB radiance light fields over the six slabs of a box around
// --bound (fit_box_slabs), seen from inside that sphere (bake/capture.hpp), and records
// illumination = box and bound = cx,cy,cz,r. bake --code ray4 --illumination I.exr codes each
// outgoing ray in the SlabAtlas of I.exr's slabs (a fallback band holds the direction of a ray
// that leaves through none: render looks it up in its --env map, black without), and records
// illumination (the file), illumination.slabs and illumination.atlas (a hash of the slabs'
// planes: a capture at another resolution around the same bound fits the same codes); render
// refuses an illumination of other slabs. With --material mirror or fresnel it also needs --surface
// S.exr (bake --code surface): each pixel's reflected ray leaves the first surface S gives (its
// normal and hit point; F from S's recorded index) and is looked up in the same light field
// (render/surface_reflection.hpp), on the CPU or the GPU. reference --room traces the object inside the same
// room (give it capture's room options and --env), so compare measures a near-field render.
//
// Relighting (render/relight.hpp, the paper's closing idea): bake --code surface stores the first
// surface's normal and distance (covered_surface, f32 or f16); render --surface S.exr adds the
// specular highlights of the --highlight lights (point:X,Y,Z,I, intensity I; dir:DX,DY,DZ,E,
// towards the light, irradiance E; I and E one value or r,g,b) with the --lobe (ggx:ALPHA, default
// ggx:0.1, or phong:K), Schlick's F0 from S's recorded index (green): on the CPU after the frame
// (relight_ms with --repeat), with --backend gl in its shaders (in frame_ms); reference --highlight adds the same highlights at
// the traced first hits (F0 from --ior), so compare measures a relit render.
//
// Choosing a field (issue 8): bake --target-psnr DB, --max-mib M and --max-frame-ms T (any of them)
// choose --st-res, --uv-res, --precision and --code (dir3, or texcoord:lat_long, :octahedral or
// :cube_map for the report's coordinate codes) for you from the measured curves of bench/report
// (--curves report.csv, default the source tree's bench/results/report.csv; its VQ rows are left
// out): per configuration the mean PSNR (8-bit, against the direct reference) and frame time over
// the views of --curves-scene (default the object's: the mesh file's stem, or sphere; when the
// curves lack it, per configuration the worst of every scene's means), the unmeasured
// combinations predicted from them (render/choose.hpp). The cheapest configuration meeting the
// target within the limits (--cheapest memory, the default, or time; limits alone: the best PSNR
// within them) is printed on one line ("measured" or "predicted", and the curves' scene) and baked
// as if its options had been given, recording choice.target_psnr, choice.predicted_psnr,
// choice.curves and choice.scene (and choice.max_mib, choice.max_frame_ms) in the field's extra;
// --dry-run stops after that line. The curves' MiB and ms are of one slab (the report's --slab
// auto) on the machine that measured them. Giving a chosen option too is a bad argument; no
// configuration meeting the budget is an error naming the best PSNR reached within the limits.
// The curves are the report's geometry rows (axes st, uv, precision and code); its material,
// slab and illumination rows are not (a CSV without those columns reads the same).
//
// Choosing the illumination: capture --target-psnr DB, --max-mib M, --max-frame-ms T (and
// --cheapest, --curves, --curves-scene, --dry-run as bake's) choose from the curves' illumination
// rows (bench/report's room scenes: the environment map seen from the centre, and illumination
// light fields of (s,t) and (u,v) resolutions; PSNR of the frame against the reference traced in
// the room, MiB with the light field) with choose_illumination, measured points only: per
// configuration the mean over the views of --curves-scene (a scene with illumination rows;
// default, per configuration the worst of every such scene's means: the most demanding
// surroundings). The map is chosen whenever it meets the budget: the line says so and that no
// light field is needed (bake --code dir3, render with --env), and nothing is captured (-o not
// written, and not needed). Else the light field's --st-res and --uv-res are printed and captured
// as if given, recording choice.target_psnr, choice.measured_psnr, choice.curves and choice.scene
// (-o is then needed, unless --dry-run).
// Errors: one line on standard error, exit status 1 (2 for bad arguments, 130 when interrupted).
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <type_traits>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include <unistd.h>

#include <CLI/CLI.hpp>

#include "cli.hpp"
#include "render_gl.hpp"

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/capture.hpp>
#include <lightslab/bake/surroundings.hpp>
#include <lightslab/bake/tracer.hpp>
#include <lightslab/field/illumination.hpp>
#include <lightslab/field/slab_set.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/io/environment.hpp>
#include <lightslab/io/field_file.hpp>
#include <lightslab/io/image.hpp>
#include <lightslab/io/mesh.hpp>
#include <lightslab/io/vq_file.hpp>
#include <lightslab/param/env_params.hpp>
#include <lightslab/param/slab_atlas.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/choose.hpp>
#include <lightslab/render/env_resample.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/prefilter.hpp>
#include <lightslab/render/prefilter_illumination.hpp>
#include <lightslab/render/two_pass.hpp>
#include <lightslab/vq/train.hpp>

namespace ls = lightslab;
namespace fs = std::filesystem;
using namespace lightslab_tool;

namespace {

std::atomic<bool> g_cancel{false};
extern "C" void on_sigint(int) { g_cancel.store(true); }


/// Builds the scene of checked arguments; returns the object's name and its bounding sphere.
std::pair<std::string, ls::Sphere> build_scene(const SceneArgs& a, ls::Scene& scene) {
  a.check();
  const ls::Material mat = a.material();
  const glm::mat4 xf = a.transform();
  std::string name;
  if (!a.sphere.empty()) {
    scene.add(a.sphere_geometry(), mat, xf);
    name = "sphere";
  } else {
    auto m = ls::load_mesh(a.mesh);
    if (a.flat)
      m.normals.clear();
    else if (!m.has_normals())
      m.compute_vertex_normals();
    name = m.name.empty() ? fs::path(a.mesh).stem().string() : m.name;
    scene.add(std::move(m), mat, xf);
  }
  scene.commit();
  const ls::Bounds3 b = scene.bounds();
  return {name, ls::Sphere{b.center(), b.radius()}};
}

// ---- images and rooms -------------------------------------------------------------------------

/// An image as linear RGB: PNG/JPEG hold sRGB (decoded to linear here), EXR/HDR linear values.
std::vector<glm::vec3> read_rgb(const std::string& path, std::uint32_t& w, std::uint32_t& h) {
  const ls::Image img = ls::read_image(path);
  w = img.width;
  h = img.height;
  std::vector<glm::vec3> px(std::size_t{w} * h);
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const bool display = ext == ".png" || ext == ".jpg" || ext == ".jpeg";
  auto linear = [&](float v) {  // PNG/JPEG hold sRGB: back to linear
    if (!display) return v;
    return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
  };
  for (std::size_t i = 0; i < px.size(); ++i) {
    const float* p = img.pixel(static_cast<std::uint32_t>(i % w), static_cast<std::uint32_t>(i / w));
    px[i] = img.channels >= 3 ? glm::vec3(linear(p[0]), linear(p[1]), linear(p[2])) : glm::vec3(linear(p[0]));
  }
  return px;
}

/// What a room shows through its open sides: the lat-long map, or a constant sky.
struct RoomBackground {
  const ls::EnvironmentMap<ls::LatLong>* map = nullptr;
  glm::vec3 sky{0.5f};
  glm::vec3 operator()(const glm::vec3& d) const { return map ? glm::vec3(map->lookup(d).value) : sky; }
};

/// The room of --room and its options as Surroundings (committed): what capture captures and
/// reference --room traces, built here for both.
ls::Surroundings build_room(const RoomArgs& a) {
  a.check();
  const ls::Bounds3 box = a.box();
  const std::array<bool, 6> open = a.open_sides();
  const auto texture = [](const std::string& path) {
    if (path.empty()) return std::make_shared<const ls::Texture>(ls::Texture::constant(glm::vec3(0.6f)));
    std::uint32_t w = 0, h = 0;
    auto px = read_rgb(path, w, h);
    try {
      return std::make_shared<const ls::Texture>(w, h, std::move(px));
    } catch (const ls::Error& e) {
      throw ls::Error(path + ": " + e.what());
    }
  };
  const auto wall = texture(a.wall_texture), floor = texture(a.floor_texture), grey = texture("");
  // The sides' (u, v) edges as add_room lays them (-x, +x, -y, +y, -z, +z): the walls' v is up.
  const glm::vec3 e = box.max - box.min;
  const glm::vec2 edges[6] = {{e.z, e.y}, {e.z, e.y}, {e.x, e.z}, {e.x, e.z}, {e.x, e.y}, {e.x, e.y}};
  std::array<ls::Diffuse, 6> material;
  std::array<const ls::Diffuse*, 6> sides{};
  for (std::size_t k = 0; k < 6; ++k) {
    const float longest = std::max(edges[k].x, edges[k].y);
    material[k] = ls::Diffuse{k == 2 ? floor : k == 3 ? grey : wall, glm::vec3(1.0f), a.texture_repeat * edges[k] / longest};
    if (!open[k]) sides[k] = &material[k];
  }
  ls::Surroundings room;
  room.add_room(box, sides);
  for (const ls::Light& l : a.light_list()) room.add_light(l);
  room.set_ambient(a.ambient_rgb());
  room.commit();
  return room;
}

/// A lat-long map, or none for an empty path.
std::optional<ls::EnvironmentMap<ls::LatLong>> optional_environment(const std::string& path) {
  std::optional<ls::EnvironmentMap<ls::LatLong>> env;
  if (!path.empty()) env.emplace(ls::load_environment(path));
  return env;
}

// ---- rays on standard input ----------------------------------------------------------------

template <class Fn>
void for_each_input_ray(Fn&& fn) {
  std::string line;
  std::size_t n = 0;
  while (std::getline(std::cin, line)) {
    ++n;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream in(line);
    float v[6];
    for (float& x : v)
      if (!(in >> x)) throw ls::Error("standard input, line " + std::to_string(n) + ": expected 'ox oy oz dx dy dz'");
    std::string rest;
    if (in >> rest) throw ls::Error("standard input, line " + std::to_string(n) + ": unexpected '" + rest + "'");
    fn(ls::Ray{{v[0], v[1], v[2]}, {v[3], v[4], v[5]}});
  }
}

void print_ray(const glm::vec3& o, const glm::vec3& d, const char* status) {
  std::printf("%.9g %.9g %.9g %.9g %.9g %.9g %s\n", o.x, o.y, o.z, d.x, d.y, d.z, status);
}

// ---- bake ------------------------------------------------------------------------------------



void progress_bar(const ls::BakeProgress& p) {
  const double f = p.total ? double(p.done) / double(p.total) : 1.0;
  const int w = 30, fill = static_cast<int>(f * w + 0.5);
  std::fprintf(stderr, "\r  [%.*s%*s] %5.1f%%  %.1f s elapsed, %.1f s left ", fill, "##############################",
               w - fill, "", 100.0 * f, p.elapsed_seconds, p.remaining_seconds);
  std::fflush(stderr);
}

// ---- illumination light fields ----------------------------------------------------------------

/// FNV-1a, 64 bits, of a string, as 16 hex digits.
std::string fnv1a64_hex(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ull;
  char b[24];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}

/// A hash of the slabs' frames and planes, not their resolutions (Ray4 codes in a SlabAtlas are
/// normalized coordinates: a capture at another resolution of the same slabs fits them).
std::string atlas_fingerprint(const std::vector<ls::TwoPlane>& slabs) {
  std::string s;
  const auto put = [&](float v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.9g,", static_cast<double>(v));
    s += b;
  };
  const auto put3 = [&](const glm::vec3& v) { put(v.x), put(v.y), put(v.z); };
  for (const ls::TwoPlane& p : slabs) {
    const auto& f = p.frame();
    put3(f.origin), put3(f.x), put3(f.y), put3(f.z);
    for (const ls::PlaneRect* r : {&p.st_plane(), &p.uv_plane()}) put(r->z), put(r->min.x), put(r->min.y), put(r->max.x), put(r->max.y);
    s += ';';
  }
  return fnv1a64_hex(s);
}

/// The header of an illumination light field (capture's output), checked: dense RGB, whole.
ls::FieldHeader illumination_header(const std::string& path) {
  ls::FieldHeader h = ls::read_field_header(path);
  const bool vq = h.storage == ls::FieldStorage::vq;
  if (h.code != ls::SampleCode::rgb || h.covered || vq)
    throw ls::Error(path + ": is not an illumination light field (lightslab capture writes dense rgb fields); this one "
                    "holds " + std::string(ls::code_name(h.code, h.covered)) + (vq ? ", VQ" : ""));
  if (!h.info.part.whole())
    throw ls::Error(path + ": holds part " + std::to_string(h.info.part.index) + " of " +
                    std::to_string(h.info.part.count) + " of a field, not a whole illumination light field");
  if (h.slabs.size() > ls::SlabAtlas::max_slabs)
    throw ls::Error(path + ": " + std::to_string(h.slabs.size()) + " slabs; an illumination atlas holds at most " +
                    std::to_string(ls::SlabAtlas::max_slabs));
  return h;
}

using IllumSlab = ls::LightField<ls::Rgb<ls::Half>, ls::TwoPlane, ls::Cpu<>>;
using Illum = GlIllum;  // render_gl.hpp: the GL renderer is instantiated for it too

template <class S>
constexpr bool is_rgb_code = false;
template <class T>
constexpr bool is_rgb_code<ls::Rgb<T>> = true;

/// The slabs of an illumination light field as half-float RGB (f32 captures converted).
std::vector<IllumSlab> load_illumination(const std::string& path) {
  const ls::FieldHeader h = illumination_header(path);
  std::vector<IllumSlab> out;
  ls::visit_field_type(h, [&]<class S>(std::type_identity<S>) {
    if constexpr (std::is_same_v<S, ls::Rgb<ls::Half>>) {
      out = std::move(ls::load_field<S>(path).slabs);
    } else if constexpr (is_rgb_code<S>) {
      for (const auto& f : ls::load_field<S>(path).slabs) {
        auto& d = out.emplace_back(f.param());
        d.fill_index([&](const ls::Extents<4>& i) {
          using ts = ls::sample_traits<S>;
          return ls::sample_traits<ls::Rgb<ls::Half>>::encode(glm::min(ts::decode(ts::load(f.at(i))), glm::vec3(65504.0f)));
        });
      }
    }
  });
  return out;
}

// ---- bake checkpoints (--checkpoint SECONDS, --resume) ----------------------------------------
//
// A checkpointed bake runs in chunks: chunk j of N is part (i N + j)/(n N) of the t rows, which
// for j = 0..N-1 are exactly the rows of the bake's part i/n (the whole field: 0/1). After a chunk,
// when SECONDS have passed since the last checkpoint, the fields are saved (save_field, atomic) to
// <output>.checkpoint.exr with the output's FieldInfo plus the extra keys
//   checkpoint.of       the fingerprint: every option that changes the samples (and a hash of the mesh file)
//   checkpoint.chunks   "d/N": chunks 0..d-1 are complete
//   checkpoint.stats.*  the statistics of those chunks (carried into the output's stats.*)
// --resume loads it, checks that it belongs to this bake and bakes chunks d..N-1 into it. Each
// sample depends only on its own line, so the output holds exactly the samples of a bake in one go.

/// FNV-1a, 64 bits, of a file's bytes.
std::uint64_t fnv1a64_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw ls::Error(path + ": cannot read the mesh file to fingerprint it");
  std::uint64_t h = 0xcbf29ce484222325ull;
  std::vector<unsigned char> buf(1 << 16);
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), f)) > 0)
    for (std::size_t i = 0; i < n; ++i) h = (h ^ buf[i]) * 0x100000001b3ull;
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) throw ls::Error(path + ": read error while fingerprinting the mesh file");
  return h;
}

/// Numbers as the fingerprint writes them (so that "1.5" and "1.50" agree).
std::string fingerprint_floats(const std::string& s, const char* what, std::size_t n_min, std::size_t n_max) {
  if (s.empty()) return {};
  std::string out;
  for (float f : parse_floats(s, what, n_min, n_max)) {
    char b[32];
    std::snprintf(b, sizeof b, "%.9g", static_cast<double>(f));
    out += (out.empty() ? "" : ",") + std::string(b);
  }
  return out;
}

constexpr const char* checkpoint_magic = "lightslab-bake-checkpoint/1";
constexpr const char* mesh_hash_key = "mesh-fnv1a64";

/// The options that change a bake's samples, as (option, value), in a fixed order.
using Fingerprint = std::vector<std::pair<std::string, std::string>>;

Fingerprint bake_fingerprint(const BakeArgs& a, glm::uvec2 st, glm::uvec2 uv, unsigned channel) {
  const SceneArgs& s = a.scene;
  Fingerprint f;
  std::string mesh, hash;
  if (!s.mesh.empty()) {
    std::error_code ec;
    const fs::path abs = fs::weakly_canonical(fs::absolute(s.mesh), ec);
    mesh = ec ? fs::absolute(s.mesh).lexically_normal().string() : abs.string();
    char b[24];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(fnv1a64_file(s.mesh)));
    hash = b;
  }
  f.emplace_back("--mesh", mesh);
  f.emplace_back(mesh_hash_key, hash);
  f.emplace_back("--sphere", fingerprint_floats(s.sphere, "--sphere", 4, 4));
  f.emplace_back("--ior", fingerprint_floats(s.ior, "--ior", 1, 3));
  f.emplace_back("--mirror", s.mirror ? "1" : "0");
  f.emplace_back("--flat", s.flat ? "1" : "0");
  f.emplace_back("--max-bounces", std::to_string(s.max_bounces));
  f.emplace_back("--translate", fingerprint_floats(s.translate, "--translate", 3, 3));
  f.emplace_back("--scale", fingerprint_floats(s.scale, "--scale", 1, 1));
  f.emplace_back("--slab", a.slab);
  f.emplace_back("--st-res", std::to_string(st.x) + "x" + std::to_string(st.y));
  f.emplace_back("--uv-res", std::to_string(uv.x) + "x" + std::to_string(uv.y));
  f.emplace_back("--code", a.code);
  if (a.code == "ray4")  // the atlas the codes address (only for ray4: older checkpoints stay valid)
    f.emplace_back("--illumination", atlas_fingerprint(illumination_header(a.illumination).slabs));
  f.emplace_back("--precision", a.precision);
  f.emplace_back("--channel", std::to_string(channel));
  const ls::BakePart part = parse_part(a.part);
  f.emplace_back("--part", std::to_string(part.index) + "/" + std::to_string(part.count));
  return f;
}

/// One string: "magic;key=value;...", with '\' and ';' in values escaped by '\'.
std::string serialize_fingerprint(const Fingerprint& f) {
  std::string out = checkpoint_magic;
  for (const auto& [k, v] : f) {
    out += ';' + k + '=';
    for (char c : v) {
      if (c == '\\' || c == ';') out += '\\';
      out += c;
    }
  }
  return out;
}

/// The inverse of serialize_fingerprint; nullopt when `s` is not one.
std::optional<Fingerprint> parse_fingerprint(const std::string& s) {
  std::vector<std::string> fields(1);
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\\' && i + 1 < s.size()) fields.back() += s[++i];
    else if (s[i] == ';') fields.emplace_back();
    else fields.back() += s[i];
  }
  if (fields[0] != checkpoint_magic) return std::nullopt;
  Fingerprint f;
  for (std::size_t i = 1; i < fields.size(); ++i) {
    const auto eq = fields[i].find('=');
    if (eq == std::string::npos) return std::nullopt;
    f.emplace_back(fields[i].substr(0, eq), fields[i].substr(eq + 1));
  }
  return f;
}

/// What a checkpointed bake knows before it starts.
struct CheckpointPlan {
  bool active = false;           ///< --checkpoint > 0 or --resume: bake in chunks, save on Ctrl-C
  double interval = 0.0;         ///< seconds between checkpoints; 0: only on Ctrl-C (--resume alone)
  std::string path;              ///< <output>.checkpoint.exr
  std::string fingerprint;       ///< serialize_fingerprint(...)
  std::optional<ls::FieldHeader> header;  ///< the checkpoint's header, for --resume
};

/// --resume: the checkpoint exists and was written by this bake (the same options, the same mesh).
ls::FieldHeader check_checkpoint(const std::string& path, const Fingerprint& want) {
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw ls::Error(path + ": no checkpoint to resume from (bake with --checkpoint SECONDS first, or drop --resume)");
  ls::FieldHeader h = ls::read_field_header(path);
  const auto it = h.info.extra.find("checkpoint.of");
  const auto have = it == h.info.extra.end() ? std::nullopt : parse_fingerprint(it->second);
  if (!have) throw ls::Error(path + ": is not a lightslab bake checkpoint (no valid checkpoint.of)");
  for (const auto& [key, value] : want) {
    const auto other = std::find_if(have->begin(), have->end(), [&](const auto& kv) { return kv.first == key; });
    if (other == have->end())
      throw ls::Error(path + ": the checkpoint does not record " + key + "; it belongs to another bake");
    if (other->second == value) continue;
    const auto shown = [](const std::string& v) { return v.empty() ? std::string("(none)") : v; };
    if (key == mesh_hash_key)
      throw ls::Error(path + ": the mesh file changed since the checkpoint was written (its contents differ); "
                      "bake without --resume to start over");
    throw ls::Error(path + ": the checkpoint belongs to another bake: " + key + " differs (" + shown(other->second) +
                    " in the checkpoint, " + shown(value) + " now); rerun with the checkpoint's options, or without "
                    "--resume to start over");
  }
  if (have->size() != want.size()) throw ls::Error(path + ": the checkpoint records other options; it belongs to another bake");
  return h;
}

/// A bake's statistics as FieldInfo::extra entries <prefix>lines, segments, hits, misses, leaks,
/// bounce_limit and seconds (the output's "stats.", a checkpoint's "checkpoint.stats.").
void insert_stats(std::map<std::string, std::string>& extra, const std::string& prefix, const ls::BakeStats& st) {
  extra.insert({{prefix + "lines", std::to_string(st.lines)},
                {prefix + "segments", std::to_string(st.segments)},
                {prefix + "hits", std::to_string(st.hits)},
                {prefix + "misses", std::to_string(st.misses)},
                {prefix + "leaks", std::to_string(st.leaks)},
                {prefix + "bounce_limit", std::to_string(st.bounce_limit)},
                {prefix + "seconds", std::to_string(st.seconds)}});
}

std::string stat_value(const ls::FieldInfo& info, const std::string& path, const std::string& key) {
  const auto it = info.extra.find(key);
  if (it == info.extra.end()) throw ls::Error(path + ": the checkpoint lacks " + key);
  return it->second;
}

// ---- capture ----------------------------------------------------------------------------------

template <class S>
int capture_as(const CaptureArgs& a, ls::Surroundings& room, const std::vector<ls::TwoPlane>& slabs,
               const ls::Sphere& bound, const RoomBackground& background, ls::FieldInfo info) {
  using Field = ls::LightField<S, ls::TwoPlane, ls::Cpu<>>;
  const ls::CaptureOptions o{ls::Parallel{a.threads, 0}, a.spp};
  const bool tty = isatty(2) != 0;
  std::uint64_t samples = 0, done = 0;
  for (const auto& p : slabs) {
    const ls::Extents<4> e = p.extents();
    samples += std::uint64_t{e[0]} * e[1] * e[2] * e[3];
  }
  const auto start = std::chrono::steady_clock::now();
  const auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  std::vector<Field> fields;
  for (const ls::TwoPlane& p : slabs) {  // slab by slab: Ctrl-C is honoured between them
    if (g_cancel.load()) throw ls::Cancelled();
    fields.push_back(std::move(ls::capture<S>(room, std::span(&p, 1), bound, background, o)[0]));
    done += fields.back().size();
    if (tty) {
      const double t = seconds();
      progress_bar({done, samples, t, done ? t * double(samples - done) / double(done) : 0.0});
    }
  }
  if (tty) std::fputc('\n', stderr);
  if (g_cancel.load()) throw ls::Cancelled();
  const double t = seconds();
  std::size_t bytes = 0;
  for (const auto& f : fields) bytes += f.size_bytes();
  info.extra["stats.seconds"] = std::to_string(t);
  ls::save_field<S>(a.out, std::span<const Field>(fields), info);
  std::printf("captured %zu slab(s), %llu samples, %.2f MiB in %.3f s (%.3f M lines/s); wrote %s\n", fields.size(),
              static_cast<unsigned long long>(samples), double(bytes) / (1024.0 * 1024.0), t,
              double(samples) * a.spp / std::max(t, 1e-9) * 1e-6, a.out.c_str());
  return 0;
}

std::optional<CaptureArgs> choose_capture(const CaptureArgs& a);  // below, with bake's choice

int run_capture(const CaptureArgs& in) {
  in.check();
  std::optional<CaptureArgs> chosen;
  if (in.choice.choosing()) {
    chosen = choose_capture(in);
    if (!chosen || in.choice.dry_run) return 0;  // the map (nothing to capture), or only the choice
    if (in.out.empty())
      throw UsageError("capture: -o I.exr is required: the curves chose a light field to capture (or give --dry-run)");
  }
  const CaptureArgs& a = chosen ? *chosen : in;
  const ls::Sphere bound = a.sphere();
  const auto env = optional_environment(a.env);
  ls::Surroundings room = build_room(a.room);
  const RoomBackground background{env ? &*env : nullptr};
  const auto box = ls::fit_box_slabs(bound, a.st(), a.uv());
  const std::vector<ls::TwoPlane> slabs(box.begin(), box.end());
  ls::FieldInfo info;
  info.object = "room";
  info.extra = {{"illumination", "box"},
                {"bound", fingerprint_floats(a.bound, "--bound", 4, 4)},
                {"room", fingerprint_floats(a.room.room, "--room", 6, 6)},
                {"open", a.room.open},
                {"background", a.env.empty() ? std::string("0.5") : a.env},
                {"spp", std::to_string(a.spp)}};
  info.extra.insert(a.extra.begin(), a.extra.end());
  if (a.precision == "f32") return capture_as<ls::Rgb<float>>(a, room, slabs, bound, background, info);
  return capture_as<ls::Rgb<ls::Half>>(a, room, slabs, bound, background, info);
}

template <class Code, class Maker = ls::DefaultCode<Code>>
int bake_as(const BakeArgs& a, ls::Tracer& tracer, const std::vector<ls::TwoPlane>& slabs, const std::string& object,
            const CheckpointPlan& plan, const Maker& maker = {}) {
  using Field = ls::LightField<Code, ls::TwoPlane, ls::Cpu<>>;
  ls::BakeOptions o;
  o.exec = ls::Parallel{a.threads, 0};
  o.cancel = &g_cancel;
  o.part = parse_part(a.part);
  const bool tty = isatty(2) && !a.quiet;

  ls::FieldInfo info;
  info.object = object;
  const ls::Material& m = tracer.scene().material(0);
  info.ior = m.ior;
  info.mirror = m.is_mirror();
  info.max_bounces = tracer.options().max_interactions;
  info.part = o.part;
  info.extra = {{"code", a.code}, {"slab", a.slab}, {"channel", std::to_string(tracer.options().channel)}};
  info.extra.insert(a.extra.begin(), a.extra.end());  // choice.* (bake --target-psnr ...)
  constexpr bool atlas_codes = requires(const Maker& m) { m.atlas.fallback_band(); };  // --code ray4
  if constexpr (atlas_codes)
    info.extra.insert({{"illumination", a.illumination},
                       {"illumination.slabs", std::to_string(maker.atlas.slab_count())},
                       {"illumination.atlas", atlas_fingerprint(maker.atlas.slabs())}});

  // Chunks: one (the part itself) without checkpoints; else N = the rows of the part in the slab
  // with the most, at most 32, chunk j being part (i N + j)/(n N).
  std::uint32_t chunks = 1;
  if (plan.active) {
    std::uint32_t rows = 1;
    for (const auto& s : slabs) {
      const auto r = o.part.t_rows(s.extents()[3]);
      rows = std::max(rows, r.end - r.begin);
    }
    chunks = std::min<std::uint32_t>(rows, 32);
  }
  const auto chunk_part = [&](std::uint32_t j) { return ls::BakePart{o.part.index * chunks + j, o.part.count * chunks}; };
  const auto samples_of = [&](ls::BakePart p) {
    std::uint64_t n = 0;
    for (const auto& s : slabs) {
      const auto e = s.extents();
      const auto r = p.t_rows(e[3]);
      n += std::uint64_t{r.end - r.begin} * e[0] * e[1] * e[2];
    }
    return n;
  };

  std::vector<Field> fields;
  std::uint32_t first = 0;  // the first chunk this run bakes
  ls::BakeStats before;     // the statistics of the chunks a resumed checkpoint holds
  if (plan.header) {
    const ls::FieldHeader& h = *plan.header;
    unsigned d = 0, n = 0;
    char slash = 0, extra = 0;
    const std::string c = stat_value(h.info, plan.path, "checkpoint.chunks");
    if (std::sscanf(c.c_str(), "%u%c%u%c", &d, &slash, &n, &extra) != 3 || slash != '/' || d > n)
      throw ls::Error(plan.path + ": checkpoint.chunks '" + c + "' is not d/N");
    if (n != chunks)
      throw ls::Error(plan.path + ": the checkpoint has " + std::to_string(n) + " chunks, this bake " +
                      std::to_string(chunks) + "; it belongs to another bake");
    if (h.slabs != slabs || h.info.part != o.part)
      throw ls::Error(plan.path + ": the checkpoint's slabs differ from this bake's; it belongs to another bake");
    const auto u64 = [&](const char* key) {
      const std::string v = stat_value(h.info, plan.path, std::string("checkpoint.stats.") + key);
      char* end = nullptr;
      const unsigned long long x = std::strtoull(v.c_str(), &end, 10);
      if (v.empty() || *end) throw ls::Error(plan.path + ": checkpoint.stats." + key + " '" + v + "' is not a count");
      return static_cast<std::uint64_t>(x);
    };
    before.lines = u64("lines");
    before.segments = u64("segments");
    before.hits = u64("hits");
    before.misses = u64("misses");
    before.leaks = u64("leaks");
    before.bounce_limit = u64("bounce_limit");
    before.seconds = std::strtod(stat_value(h.info, plan.path, "checkpoint.stats.seconds").c_str(), nullptr);
    fields = std::move(ls::load_field<Code>(plan.path).slabs);
    first = d;
  } else {
    fields.reserve(slabs.size());
    for (const auto& p : slabs) fields.emplace_back(p);
  }

  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  auto last_checkpoint = start;
  std::uint64_t total_samples = 0, done_samples = 0, run_samples = 0;  // run: baked by this run, in finished chunks
  for (std::uint32_t j = 0; j < chunks; ++j) {
    total_samples += samples_of(chunk_part(j));
    if (j < first) done_samples += samples_of(chunk_part(j));
  }
  if (tty)
    o.progress = [&](const ls::BakeProgress& p) {
      ls::BakeProgress q;
      q.total = total_samples;
      q.done = done_samples + run_samples + p.done;
      q.elapsed_seconds = std::chrono::duration<double>(clock::now() - start).count();
      const double rate = double(run_samples + p.done) / std::max(q.elapsed_seconds, 1e-9);
      q.remaining_seconds = rate > 0.0 ? double(q.total - std::min(q.done, q.total)) / rate : 0.0;
      progress_bar(q);
    };

  ls::BakeStats st;  // this run's
  std::uint32_t saved = plan.header ? first : chunks + 1;  // the chunks the checkpoint file holds (chunks + 1: none)
  const auto save_checkpoint = [&](std::uint32_t done) {
    ls::BakeStats all = before;
    all += st;
    ls::FieldInfo ci = info;
    ci.extra.insert({{"checkpoint.of", plan.fingerprint},
                     {"checkpoint.chunks", std::to_string(done) + "/" + std::to_string(chunks)}});
    insert_stats(ci.extra, "checkpoint.stats.", all);
    ls::save_field<Code>(plan.path, std::span<const Field>(fields), ci);
    saved = done;
  };
  std::uint32_t j = first;
  try {
    for (; j < chunks; ++j) {
      ls::BakeOptions co = o;
      co.part = chunk_part(j);
      st += ls::bake_into(tracer, std::span<Field>(fields), co, maker);
      run_samples += samples_of(co.part);
      if (plan.interval > 0.0 && j + 1 < chunks &&
          std::chrono::duration<double>(clock::now() - last_checkpoint).count() >= plan.interval) {
        save_checkpoint(j + 1);
        last_checkpoint = clock::now();
      }
    }
  } catch (const ls::Cancelled&) {
    if (!plan.active) throw;
    if (tty) std::fputc('\n', stderr);
    if (saved != j) save_checkpoint(j);  // chunk j was under way: its rows are baked again on --resume
    std::cerr << "lightslab: interrupted; checkpoint saved to " << plan.path << " (" << j << " of " << chunks
              << " chunks); rerun with --resume\n";
    return 130;
  }
  if (tty) std::fputc('\n', stderr);

  // Statistics differ between the parts of a split bake, which must agree on everything to merge:
  // only a whole bake records them. A resumed bake records those of all its runs.
  ls::BakeStats all = before;
  all += st;
  if (o.part.whole()) insert_stats(info.extra, "stats.", all);
  // Ray4 codes: the covered samples whose ray no illumination slab holds (the fallback band).
  std::uint64_t covered = 0, fallback = 0;
  if constexpr (atlas_codes) {
    using tr = ls::sample_traits<Code>;
    for (const Field& f : fields)
      for (std::size_t i = 0; i < f.size(); ++i) {
        const auto v = tr::decode(tr::load(f.storage().data()[i]));
        if (!(v.coverage > 0.0f)) continue;
        ++covered;
        fallback += maker.atlas.band_of(v.value) == maker.atlas.fallback_band();
      }
    if (o.part.whole()) info.extra["stats.fallback"] = std::to_string(fallback);
  }
  ls::save_field<Code>(a.out, std::span<const Field>(fields), info);
  if (plan.active) {
    std::error_code ec;
    fs::remove(plan.path, ec);
  }
  if (!a.quiet) {
    std::printf("baked %s: %zu slab(s), %llu lines, %llu segments in %.3f s (%.2f M segments/s)\n", object.c_str(),
                slabs.size(), static_cast<unsigned long long>(st.lines), static_cast<unsigned long long>(st.segments),
                st.seconds, st.segments_per_second() * 1e-6);
    std::printf("  hits %llu, misses %llu, leaks %llu, bounce limit %llu\n", static_cast<unsigned long long>(st.hits),
                static_cast<unsigned long long>(st.misses), static_cast<unsigned long long>(st.leaks),
                static_cast<unsigned long long>(st.bounce_limit));
    if constexpr (atlas_codes)
      std::printf("  ray4 in %zu illumination slab(s): %llu of %llu covered samples fell back (their ray leaves through "
                  "no slab: render looks its direction up in --env)\n",
                  maker.atlas.slab_count(), static_cast<unsigned long long>(fallback),
                  static_cast<unsigned long long>(covered));
    if (plan.header)
      std::printf("  resumed from chunk %u of %u (%s); the counts are this run's\n", first, chunks, plan.path.c_str());
    std::printf("  wrote %s\n", a.out.c_str());
  }
  return 0;
}

template <template <class> class Wrap>
int bake_precision(const BakeArgs& a, ls::Tracer& t, const std::vector<ls::TwoPlane>& s, const std::string& obj,
                   const CheckpointPlan& plan) {
  if (a.precision == "f32") return bake_as<Wrap<float>>(a, t, s, obj, plan);
  if (a.precision == "f16") return bake_as<Wrap<ls::Half>>(a, t, s, obj, plan);
  if (a.precision == "unorm16") return bake_as<Wrap<ls::Unorm16>>(a, t, s, obj, plan);
  if (a.precision == "unorm8") return bake_as<Wrap<ls::Unorm8>>(a, t, s, obj, plan);
  throw UsageError("--precision: '" + a.precision + "' is not f32, f16, unorm16 or unorm8");
}

/// A coordinate code in the map called `map`: EnvCoordCode at each precision.
int bake_coords(const BakeArgs& a, ls::Tracer& t, const std::vector<ls::TwoPlane>& s, const std::string& obj,
                const std::string& map, const CheckpointPlan& plan) {
  return ls::visit_env_param(map, 1, [&]<class P>(const P& param) {
    auto go = [&]<class T>(std::type_identity<T>) {
      return bake_as<ls::Covered<ls::TexCoord2<T>>>(a, t, s, obj, plan, ls::EnvCoordCode<T, P>{param});
    };
    if (a.precision == "f32") return go(std::type_identity<float>{});
    if (a.precision == "f16") return go(std::type_identity<ls::Half>{});
    if (a.precision == "unorm16") return go(std::type_identity<ls::Unorm16>{});
    if (a.precision == "unorm8") return go(std::type_identity<ls::Unorm8>{});
    throw UsageError("--precision: '" + a.precision + "' is not f32, f16, unorm16 or unorm8");
  });
}

/// Ray4 codes in the atlas of the illumination light field's slabs: AtlasRay4Code at each precision.
int bake_ray4(const BakeArgs& a, ls::Tracer& t, const std::vector<ls::TwoPlane>& s, const std::string& obj,
              const ls::SlabAtlas& atlas, const CheckpointPlan& plan) {
  auto go = [&]<class T>(std::type_identity<T>) {
    return bake_as<ls::Covered<ls::Ray4<T>>>(a, t, s, obj, plan, ls::AtlasRay4Code<T>{atlas});
  };
  if (a.precision == "f32") return go(std::type_identity<float>{});
  if (a.precision == "f16") return go(std::type_identity<ls::Half>{});
  if (a.precision == "unorm16") return go(std::type_identity<ls::Unorm16>{});
  if (a.precision == "unorm8") return go(std::type_identity<ls::Unorm8>{});
  throw UsageError("--precision: '" + a.precision + "' is not f32, f16, unorm16 or unorm8");
}

template <class T>
using CoveredDir = ls::Covered<ls::Direction3<T>>;
template <class T>
using CoveredReflection = ls::Covered<ls::Reflection<T>>;

/// The first surface's normal and distance (relighting's field), in f32 or f16.
int bake_surface(const BakeArgs& a, ls::Tracer& t, const std::vector<ls::TwoPlane>& s, const std::string& obj,
                 const CheckpointPlan& plan) {
  if (a.precision == "f32") return bake_as<ls::Covered<ls::Surface<float>>>(a, t, s, obj, plan);
  if (a.precision == "f16") return bake_as<ls::Covered<ls::Surface<ls::Half>>>(a, t, s, obj, plan);
  throw UsageError("--code surface: --precision f32 or f16, not " + a.precision);
}

// ---- choosing from measured curves (bake --target-psnr ..., capture --target-psnr ...) ---------

#ifndef LIGHTSLAB_TOOL_DEFAULT_CURVES  // tools/CMakeLists.txt: the source tree's bench/results/report.csv
#define LIGHTSLAB_TOOL_DEFAULT_CURVES ""
#endif

/// The curves' code names (bench/report's) and bake's --code for each.
constexpr std::array<std::pair<std::string_view, std::string_view>, 7> curve_codes = {
    {{"direction3", "dir3"},
     {"latlong", "texcoord:lat_long"},
     {"octahedral", "texcoord:octahedral"},
     {"cube", "texcoord:cube_map"},
     {"sphere_map", "texcoord:sphere_map"},
     {"dual_paraboloid", "texcoord:dual_paraboloid"},
     {"parabolic", "texcoord:parabolic"}}};

/// bench/report's axes whose rows are geometry-field configurations (choose_field's curves).
constexpr std::array<std::string_view, 4> geometry_axes = {"st", "uv", "precision", "code"};

/// One configuration of one scene on the curves: its views' PSNRs and frame times.
struct CurvePoint {
  double psnr_sum = 0.0, worst = std::numeric_limits<double>::infinity(), frame_sum = 0.0, mib = 0.0;
  std::size_t n = 0;
  double psnr() const { return psnr_sum / double(n); }
  double frame_ms() const { return frame_sum / double(n); }
  void add(double psnr, double frame_ms, double mib_) {
    psnr_sum += psnr;
    worst = std::min(worst, psnr);
    frame_sum += frame_ms;
    mib = std::max(mib, mib_);
    ++n;
  }
};
using CurveKey = std::tuple<std::string, std::string, unsigned, unsigned>;  ///< code, precision, st, uv
using IllumKey = std::tuple<bool, unsigned, unsigned>;  ///< a light field (else the map), its st, uv
/// Per scene, per configuration: the views' point.
template <class Key>
using CurvesOf = std::map<std::string, std::map<Key, CurvePoint>>;

/// bench/report's report.csv, per scene and configuration.
struct Curves {
  CurvesOf<CurveKey> geometry;      ///< the rows of axes st, uv, precision and code (all rows of a CSV without axes)
  CurvesOf<IllumKey> illumination;  ///< the rows of axis illumination (the room scenes)
};

/// Reads report.csv: VQ rows (vq_k != 0), other backends' rows (a backend column other than
/// "cpu") and the other axes' rows (material, slab) left out. Older CSVs, without the illumination
/// columns (or without axes), hold geometry rows only.
Curves read_curves(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ls::Error(path + ": cannot read the curves");
  const auto split = [](const std::string& line) {
    std::vector<std::string> v;
    std::stringstream ss(line);
    std::string item;
    while (std::getline(ss, item, ',')) v.push_back(item);
    if (!line.empty() && line.back() == ',') v.emplace_back();
    return v;
  };
  std::string line;
  if (!std::getline(in, line)) throw ls::Error(path + ": is empty (expected bench/report's report.csv)");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const std::vector<std::string> header = split(line);
  const auto optional_column = [&](const char* name) {  // == header.size(): no such column
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const auto column = [&](const char* name) {
    const std::size_t c = optional_column(name);
    if (c == header.size())
      throw ls::Error(path + ": has no column '" + name + "' (expected bench/report's report.csv)");
    return c;
  };
  const std::size_t c_scene = column("scene"), c_code = column("code"), c_prec = column("precision"), c_st = column("st"),
                    c_uv = column("uv"), c_vq = column("vq_k"), c_mib = column("mib"), c_frame = column("frame_ms"),
                    c_psnr = column("psnr_8bit");
  const std::size_t c_backend = optional_column("backend"), c_axis = optional_column("axis");
  Curves out;
  for (std::size_t n = 2; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string> f = split(line);
    const std::string where = path + ", line " + std::to_string(n);
    if (f.size() != header.size())
      throw ls::Error(where + ": " + std::to_string(f.size()) + " fields, the header has " + std::to_string(header.size()));
    const auto number = [&](std::size_t c, bool infinite_ok) {
      char* end = nullptr;
      const double v = std::strtod(f[c].c_str(), &end);
      if (f[c].empty() || *end || std::isnan(v) || (!infinite_ok && !std::isfinite(v)) || v < 0.0)
        throw ls::Error(where + ": " + header[c] + " '" + f[c] + "' is not a number >= 0");
      return v;
    };
    const auto whole = [&](std::size_t c) {
      const double v = number(c, false);
      if (v != std::floor(v) || v > 65536.0) throw ls::Error(where + ": " + header[c] + " '" + f[c] + "' is not a resolution");
      return static_cast<unsigned>(v);
    };
    if (number(c_vq, false) != 0.0) continue;  // a VQ point: not a configuration bake writes
    if (c_backend < f.size() && f[c_backend] != "cpu") continue;  // the curves are the CPU backend's
    const std::string axis = c_axis < f.size() ? f[c_axis] : std::string("st");
    const auto add = [&](auto& curves, const auto& key) {
      const double psnr = number(c_psnr, true), frame_ms = number(c_frame, false), mib = number(c_mib, false);
      curves[f[c_scene]][key].add(psnr, frame_ms, mib);
    };
    if (axis == "illumination") {  // the room scenes: the map, or an illumination light field
      const std::size_t c_illum = column("illumination"), c_ist = column("illum_st"), c_iuv = column("illum_uv");
      const std::string& kind = f[c_illum];
      if (kind != "map" && kind != "light_field")
        throw ls::Error(where + ": illumination '" + kind + "' is not map or light_field");
      const bool light_field = kind == "light_field";
      const unsigned st = light_field ? whole(c_ist) : 0, uv = light_field ? whole(c_iuv) : 0;
      if (light_field && (st == 0 || uv == 0)) throw ls::Error(where + ": an illumination resolution of 0");
      add(out.illumination, IllumKey{light_field, st, uv});
      continue;
    }
    if (std::find(geometry_axes.begin(), geometry_axes.end(), axis) == geometry_axes.end()) continue;  // material, slab
    const std::string& code = f[c_code];
    if (std::none_of(curve_codes.begin(), curve_codes.end(), [&](const auto& c) { return c.first == code; }))
      throw ls::Error(where + ": code '" + code + "' is not one of bench/report's codes (direction3, latlong, octahedral, cube, sphere_map, dual_paraboloid, parabolic)");
    const std::string& prec = f[c_prec];
    if (prec != "f32" && prec != "f16" && prec != "unorm16" && prec != "unorm8")
      throw ls::Error(where + ": precision '" + prec + "' is not f32, f16, unorm16 or unorm8");
    const unsigned st = whole(c_st), uv = whole(c_uv);
    if (st == 0 || uv == 0) throw ls::Error(where + ": a resolution of 0");
    add(out.geometry, CurveKey{code, prec, st, uv});
  }
  return out;
}

/// One configuration on the curves a choice reads: one scene's means, or the worst of every scene's.
struct ChosenPoint {
  double psnr = 0.0, frame_ms = 0.0, mib = 0.0, worst_view = 0.0;
};

template <class Key>
struct ChosenCurves {
  std::vector<std::pair<Key, ChosenPoint>> points;
  std::string scene;      ///< for the output: "scene sphere", or "the worst of scenes bunny, sphere (why)"
  std::string scene_key;  ///< for FieldInfo::extra choice.scene
};

/// The curves to choose from: scene `wanted`'s where `all` holds it; else, unless `wanted_given`
/// (an error, naming the scenes there are), per configuration the worst of every scene's means
/// (`why`, in the output's words). `rows`: what `all` holds ("" the geometry, "illumination").
template <class Key>
ChosenCurves<Key> select_curves(const CurvesOf<Key>& all, const std::string& path, const std::string& wanted,
                                bool wanted_given, const std::string& rows, const std::string& why) {
  std::string names;
  for (const auto& [name, c] : all) names += (names.empty() ? "" : ", ") + name;
  ChosenCurves<Key> out;
  std::vector<const std::map<Key, CurvePoint>*> scenes;
  if (all.count(wanted)) {
    scenes.push_back(&all.at(wanted));
    out.scene = "scene " + wanted;
    out.scene_key = wanted;
  } else if (wanted_given) {
    throw ls::Error("--curves-scene: " + path + " holds no " + (rows.empty() ? "" : rows + " rows of ") + "scene '" +
                    wanted + "' (" + (rows.empty() ? "it holds " : "the scenes with them: ") + names + ")");
  } else {
    for (const auto& [name, c] : all) scenes.push_back(&c);
    out.scene = (all.size() == 1 ? "scene " : "the worst of scenes ") + names + " (" + why + ")";
    out.scene_key = all.size() == 1 ? names : "worst of " + names;
  }
  // A configuration every scene measured: the worst mean PSNR, the slowest mean frame.
  for (const auto& [key, p] : *scenes.front()) {
    ChosenPoint c{p.psnr(), p.frame_ms(), p.mib, p.worst};
    bool everywhere = true;
    for (const auto* s : scenes) {
      const auto it = s->find(key);
      if (it == s->end()) {
        everywhere = false;
        break;
      }
      c.psnr = std::min(c.psnr, it->second.psnr());
      c.frame_ms = std::max(c.frame_ms, it->second.frame_ms());
      c.mib = std::max(c.mib, it->second.mib);
      c.worst_view = std::min(c.worst_view, it->second.worst);
    }
    if (everywhere) out.points.emplace_back(key, c);
  }
  if (out.points.empty())
    throw ls::Error(path + ": no " + (rows.empty() ? "" : rows + " ") + "configuration is measured in every scene (" +
                    names + ")");
  return out;
}

std::string format_number(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

/// The budget's limits in words: " within --max-mib 8 and --max-frame-ms 5" (empty: none).
std::string limits_text(const ChoiceArgs& a) {
  std::string t;
  if (!a.max_mib.empty()) t += " --max-mib " + a.max_mib;
  if (!a.max_frame_ms.empty()) t += std::string(t.empty() ? "" : " and") + " --max-frame-ms " + a.max_frame_ms;
  return t.empty() ? t : " within" + t;
}

/// The curves' file: --curves, or the source tree's (an error naming `cmd` where there is none).
std::string curves_path(const std::string& cmd, const ChoiceArgs& a) {
  if (!a.curves.empty()) return a.curves;
  const std::string path = LIGHTSLAB_TOOL_DEFAULT_CURVES;
  if (path.empty() || !fs::exists(path))
    throw ls::Error(cmd + " " + a.choosing_option() + ": no measured curves at " +
                    (path.empty() ? std::string("the source tree's bench/results/report.csv") : path) +
                    ": pass --curves report.csv, or run bench/report to measure them");
  return path;
}

/// The error for a budget none of the candidates meets (`what`: "configuration", ...): the best
/// PSNR within the limits, to say how far the target is, or, where none is within them, the least
/// memory and frame time there are. `describe` names a candidate.
template <class Config, class Describe>
ls::Error budget_missed(const std::string& cmd, const std::string& what, const ChoiceArgs& a, std::span<const Config> candidates,
                        const std::string& from, Describe describe) {
  const ls::FieldBudget budget = a.budget();
  const Config* best = nullptr;
  double least_mib = std::numeric_limits<double>::infinity(), least_ms = least_mib;
  for (const Config& f : candidates) {
    least_mib = std::min(least_mib, f.mib);
    least_ms = std::min(least_ms, f.frame_ms);
    if ((budget.max_mib && f.mib > *budget.max_mib) || (budget.max_frame_ms && f.frame_ms > *budget.max_frame_ms)) continue;
    if (!best || f.psnr > best->psnr) best = &f;
  }
  if (!best)
    return ls::Error(cmd + ": no " + what + " fits" + limits_text(a) + ": the least memory on the " + from + " is " +
                     format_number(least_mib, 3) + " MiB, the least frame time " + format_number(least_ms, 3) + " ms");
  return ls::Error(cmd + ": no " + what + " reaches --target-psnr " + a.target_psnr + " dB" + limits_text(a) + ": the best the " +
                   from + " reach" + (limits_text(a).empty() ? "" : " there") + " is " + format_number(best->psnr, 2) +
                   " dB (" + describe(*best) + ", " + format_number(best->mib, 3) + " MiB)");
}

/// The choice's numbers for its line: "24.40 dB predicted, 1.000 MiB, 10.000 ms per frame"
/// (measured: with the worst view's PSNR).
std::string choice_numbers(double psnr, bool predicted, std::optional<double> worst_view, double mib, double frame_ms) {
  return format_number(psnr, 2) + " dB " + (predicted ? "predicted" : "measured") +
         (worst_view && !predicted ? " (worst view " + format_number(*worst_view, 2) + " dB)" : std::string()) + ", " +
         format_number(mib, 3) + " MiB, " + format_number(frame_ms, 3) + " ms per frame";
}

/// The choice as FieldInfo::extra records it (choice.*; `psnr_key`: the chosen PSNR's name).
void record_choice(std::map<std::string, std::string>& extra, const ChoiceArgs& a, const std::string& path,
                   const std::string& scene_key, const std::string& psnr_key, double psnr) {
  extra["choice.target_psnr"] = a.target_psnr.empty() ? std::string("none") : a.target_psnr;
  extra["choice." + psnr_key] = format_number(psnr, 3);
  extra["choice.curves"] = fs::path(path).filename().string();
  extra["choice.scene"] = scene_key;
  if (!a.max_mib.empty()) extra["choice.max_mib"] = a.max_mib;
  if (!a.max_frame_ms.empty()) extra["choice.max_frame_ms"] = a.max_frame_ms;
}

/// The chosen curves' points as the library's configurations (`unpack` sets a key's fields).
template <class Config, class Key, class Unpack>
std::vector<Config> measured_configs(const ChosenCurves<Key>& curves, Unpack unpack) {
  std::vector<Config> out;
  for (const auto& [key, p] : curves.points) {
    Config f;
    unpack(key, f);
    f.psnr = p.psnr;
    f.frame_ms = p.frame_ms;
    f.mib = p.mib;
    out.push_back(f);
  }
  return out;
}

/// The worst view's PSNR of a measured configuration (nothing for a predicted one).
template <class Key>
std::optional<double> worst_view(const ChosenCurves<Key>& curves, const Key& key) {
  for (const auto& [k, p] : curves.points)
    if (k == key) return p.worst_view;
  return std::nullopt;
}

/// A command's arguments with the chosen resolutions set as if given, and the budget cleared
/// (what is chosen is chosen). `Args`: BakeArgs or CaptureArgs.
template <class Args>
Args with_chosen_resolutions(const Args& a, unsigned st, unsigned uv) {
  Args b = a;
  b.choice.target_psnr.clear();
  b.choice.max_mib.clear();
  b.choice.max_frame_ms.clear();
  b.st_res = std::to_string(st);
  b.uv_res = std::to_string(uv);
  return b;
}

/// bake's arguments with the configuration chosen from the curves (--target-psnr, --max-mib,
/// --max-frame-ms): --st-res, --uv-res, --precision and --code set, the choice printed and
/// recorded in extra (choice.*). @pre a.choice.choosing() and a.check()
BakeArgs choose_bake(const BakeArgs& a) {
  const ChoiceArgs& ch = a.choice;
  const std::string path = curves_path("bake", ch);
  const Curves all = read_curves(path);
  if (all.geometry.empty())
    throw ls::Error(path + ": holds no configurations (only VQ, material, slab or illumination points, or no rows)");
  const std::string object = a.scene.sphere.empty() ? fs::path(a.scene.mesh).stem().string() : std::string("sphere");
  const std::string wanted = ch.curves_scene.empty() ? object : ch.curves_scene;
  const ChosenCurves<CurveKey> curves =
      select_curves(all.geometry, path, wanted, !ch.curves_scene.empty(), "", "the curves hold no " + wanted);
  const std::vector<ls::FieldConfig> measured = measured_configs<ls::FieldConfig>(
      curves, [](const CurveKey& k, ls::FieldConfig& f) { std::tie(f.code, f.precision, f.st, f.uv) = k; });
  const std::string from = "curves of " + curves.scene + " in " + path;
  const std::optional<ls::FieldConfig> c = ls::choose_field(measured, ch.budget());
  if (!c)
    throw budget_missed<ls::FieldConfig>("bake", "configuration", ch, ls::predict_field_configs(measured), from,
                                         [](const ls::FieldConfig& f) {
                                           return f.code + " " + f.precision + " " + std::to_string(f.st) + "^2 x " +
                                                  std::to_string(f.uv) + "^2";
                                         });
  const auto code = std::find_if(curve_codes.begin(), curve_codes.end(), [&](const auto& k) { return k.first == c->code; });
  BakeArgs b = with_chosen_resolutions(a, c->st, c->uv);
  b.precision = c->precision;
  b.code = std::string(code->second);
  const std::optional<double> worst = worst_view(curves, CurveKey{c->code, c->precision, c->st, c->uv});
  if (!a.quiet || ch.dry_run)
    std::printf("chose --code %s --precision %s --st-res %u --uv-res %u: %s; %s\n", b.code.c_str(), b.precision.c_str(),
                c->st, c->uv, choice_numbers(c->psnr, c->predicted, worst, c->mib, c->frame_ms).c_str(), from.c_str());
  std::fflush(stdout);
  record_choice(b.extra, ch, path, curves.scene_key, "predicted_psnr", c->psnr);
  return b;
}

/// capture's arguments with the illumination chosen from the curves' illumination rows
/// (--target-psnr, --max-mib, --max-frame-ms): a light field's --st-res and --uv-res set, the
/// choice printed and recorded in extra (choice.*); nothing where the environment map is chosen
/// (nothing to capture). @pre a.choice.choosing() and a.check()
std::optional<CaptureArgs> choose_capture(const CaptureArgs& a) {
  const ChoiceArgs& ch = a.choice;
  const std::string path = curves_path("capture", ch);
  const Curves all = read_curves(path);
  if (all.illumination.empty())
    throw ls::Error(path + ": holds no illumination rows (bench/report measures them in its room scenes, "
                    "room_near and room_far)");
  const ChosenCurves<IllumKey> curves =
      select_curves(all.illumination, path, ch.curves_scene, !ch.curves_scene.empty(), "illumination",
                    all.illumination.size() == 1 ? "the only scene with illumination rows"
                                                 : "the most demanding surroundings");
  const std::vector<ls::IlluminationConfig> measured = measured_configs<ls::IlluminationConfig>(
      curves, [](const IllumKey& k, ls::IlluminationConfig& f) { std::tie(f.light_field, f.st, f.uv) = k; });
  const auto describe = [](const ls::IlluminationConfig& f) {
    return f.light_field ? "light field " + std::to_string(f.st) + "^2 x " + std::to_string(f.uv) + "^2"
                         : std::string("the environment map");
  };
  const std::string from = "illumination curves of " + curves.scene + " in " + path;
  const std::optional<ls::IlluminationConfig> c = ls::choose_illumination(measured, ch.budget());
  if (!c) throw budget_missed<ls::IlluminationConfig>("capture", "illumination", ch, measured, from, describe);
  const std::string numbers =
      choice_numbers(c->psnr, false, worst_view(curves, IllumKey{c->light_field, c->st, c->uv}), c->mib, c->frame_ms);
  if (!c->light_field) {
    std::printf("chose the environment map: %s; %s; no illumination light field needed: bake --code dir3 and render "
                "with --env; nothing captured%s\n",
                numbers.c_str(), from.c_str(),
                a.out.empty() || ch.dry_run ? "" : (" (" + a.out + " not written)").c_str());
    std::fflush(stdout);
    return std::nullopt;
  }
  std::printf("chose --st-res %u --uv-res %u: %s; %s\n", c->st, c->uv, numbers.c_str(), from.c_str());
  std::fflush(stdout);
  CaptureArgs b = with_chosen_resolutions(a, c->st, c->uv);
  record_choice(b.extra, ch, path, curves.scene_key, "measured_psnr", c->psnr);
  return b;
}

int run_bake(const BakeArgs& in) {
  in.check();
  std::optional<BakeArgs> chosen;
  if (in.choice.choosing()) {
    chosen.emplace(choose_bake(in));
    if (in.choice.dry_run) return 0;
  }
  const BakeArgs& a = chosen ? *chosen : in;
  const bool coords = a.coords();
  const glm::uvec2 st = a.st(), uv = a.uv();
  const unsigned channel = a.channel_index();
  CheckpointPlan plan;
  plan.active = a.checkpoint > 0.0 || a.resume;
  plan.interval = a.checkpoint;
  if (plan.active) {
    plan.path = a.out + ".checkpoint.exr";
    const Fingerprint f = bake_fingerprint(a, st, uv, channel);
    plan.fingerprint = serialize_fingerprint(f);
    if (a.resume) plan.header = check_checkpoint(plan.path, f);  // before the scene is built
  }
  std::optional<ls::SlabAtlas> atlas;  // --code ray4: read before the scene is built
  if (a.code == "ray4") atlas.emplace(illumination_header(a.illumination).slabs);
  ls::Scene scene;
  const auto [object, bound] = build_scene(a.scene, scene);
  const auto slabs = make_slabs(a.slab, bound, st, uv);
  if (a.code == "reflection" || a.code == "surface") {  // the first surface's codes need only the first hit
    ls::Tracer first(scene, {.max_interactions = 1, .channel = channel});
    if (a.code == "surface") return bake_surface(a, first, slabs, object, plan);
    return bake_precision<CoveredReflection>(a, first, slabs, object, plan);
  }
  ls::Tracer tracer(scene, {.max_interactions = a.scene.max_bounces, .channel = channel});
  if (coords) return bake_coords(a, tracer, slabs, object, a.code.substr(9), plan);
  if (atlas) return bake_ray4(a, tracer, slabs, object, *atlas, plan);
  return bake_precision<CoveredDir>(a, tracer, slabs, object, plan);
}

// ---- trace, query, info, merge ----------------------------------------------------------------

int run_trace(const SceneArgs& a) {
  ls::Scene scene;
  build_scene(a, scene);
  ls::Tracer tracer(scene, {.max_interactions = a.max_bounces, .channel = 1});
  for_each_input_ray([&](const ls::Ray& r) {
    const auto t = tracer.trace(r);
    const char* status = t.end == ls::PathEnd::miss ? "miss" : t.end == ls::PathEnd::exit ? "hit" : ls::to_string(t.end);
    print_ray(t.out.origin, t.out.direction, status);
  });
  return 0;
}

template <class S>
constexpr bool is_direction_code = false;
template <class T>
constexpr bool is_direction_code<ls::Direction3<T>> = true;
template <class T>
constexpr bool is_direction_code<ls::Covered<ls::Direction3<T>>> = true;
template <class T>
constexpr bool is_direction_code<ls::Reflection<T>> = true;
template <class T>
constexpr bool is_direction_code<ls::Covered<ls::Reflection<T>>> = true;

glm::vec3 direction_of(const glm::vec3& d) { return d; }
glm::vec3 direction_of(const ls::ReflectionValue& r) { return r.direction; }

// ---- VQ files ----------------------------------------------------------------------------------

/// The VQ storage the tool reads and writes: the paper's 16-bit indices and 2x2x2x2 blocks.
using ToolVq = ls::PaperVq;
constexpr ls::Extents<4> tool_vq_block{2, 2, 2, 2};

bool is_vq(const ls::FieldHeader& h) { return h.storage == ls::FieldStorage::vq; }

std::string block_shape(const ls::Extents<4>& b) {
  return std::to_string(b[0]) + "x" + std::to_string(b[1]) + "x" + std::to_string(b[2]) + "x" + std::to_string(b[3]);
}

std::string code_and_precision(const ls::FieldHeader& h) {
  return std::string(ls::code_name(h.code, h.covered)) + " at precision " +
         std::string(ls::precision_name(h.precision));
}

/// Refuses a VQ file that `who` cannot read: a code other than `codes` (code_ok false), a
/// precision other than f16, or indices and blocks other than ToolVq's (what compress writes).
void require_tool_vq(const std::string& path, const ls::FieldHeader& h, const std::string& who, bool code_ok,
                     const std::string& codes) {
  if (!code_ok || h.precision != ls::Precision::f16)
    throw ls::Error(path + ": " + who + " reads VQ files of " + codes + " at precision f16 (what lightslab compress " +
                    "writes); this one holds " + code_and_precision(h));
  if (h.vq.index_bits != 16 || h.vq.block != tool_vq_block)
    throw ls::Error(path + ": " + who + " reads VQ files of 16-bit indices and 2x2x2x2 blocks (what lightslab " +
                    "compress writes); this one has " + std::to_string(h.vq.index_bits) + "-bit indices and " +
                    block_shape(h.vq.block) + " blocks");
}

/// A VQ file's slabs as stored, compressed (lookups read the codebook directly).
template <class S>
ls::SlabSet<S, ToolVq> load_vq_slabs(const std::string& path) {
  auto file = ls::load_vq_field<S, ToolVq::index_type, ToolVq::shape_type>(path);
  return ls::SlabSet<S, ToolVq>(std::move(file.slabs));
}

/// The bytes a VQ file's slab k occupies in memory (indices + codebook) for samples of
/// `sample_bytes` bytes.
std::uint64_t vq_slab_bytes(const ls::FieldHeader& h, std::size_t k, std::size_t sample_bytes) {
  const ls::Extents<4> e = h.slabs[k].extents();
  std::uint64_t blocks = 1, volume = 1;
  for (std::size_t d = 0; d < 4; ++d) {
    blocks *= (e[d] + h.vq.block[d] - 1) / h.vq.block[d];
    volume *= h.vq.block[d];
  }
  return blocks * (h.vq.index_bits / 8) + h.vq.codebook_sizes[k] * volume * sample_bytes;
}

/// "12 B", "1.5 KiB", "2.25 MiB", "1.10 GiB".
std::string human_bytes(std::uint64_t n) {
  char b[32];
  if (n < 1024) std::snprintf(b, sizeof b, "%llu B", static_cast<unsigned long long>(n));
  else if (n < 1024ull * 1024) std::snprintf(b, sizeof b, "%.1f KiB", double(n) / 1024.0);
  else if (n < 1024ull * 1024 * 1024) std::snprintf(b, sizeof b, "%.2f MiB", double(n) / (1024.0 * 1024.0));
  else std::snprintf(b, sizeof b, "%.2f GiB", double(n) / (1024.0 * 1024.0 * 1024.0));
  return b;
}

/// "zstd-planes (1.2 KiB of stream)" or "atlas": how slab k's index part is stored.
std::string index_coding_desc(const ls::FieldHeader& h, std::size_t k) {
  std::string d(ls::index_coding_name(h.vq.index_codings[k]));
  if (h.vq.stream_bytes[k] > 0) d += " (" + human_bytes(h.vq.stream_bytes[k]) + " of stream)";
  return d;
}

template <class Set>
void query_rays(const Set& set) {
  using S = typename Set::sample_type;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for_each_input_ray([&](const ls::Ray& r) {
    const float len = glm::length(r.direction);
    const ls::Ray ray{r.origin, len > 0.0f ? r.direction / len : r.direction};
    const auto l = set.lookup(ray);
    if (l.status != ls::QueryStatus::ok) return print_ray(ray.origin, ray.direction, "outside");
    if constexpr (ls::sample_traits<S>::has_coverage) {
      if (l.value.coverage < 0.5f) return print_ray(ray.origin, ray.direction, "miss");
      print_ray(glm::vec3(nan), direction_of(l.value.value), "hit");
    } else {
      print_ray(glm::vec3(nan), direction_of(l.value), "hit");
    }
  });
}

int run_query(const std::string& path) {
  const ls::FieldHeader h = ls::read_field_header(path);
  if (h.code != ls::SampleCode::direction3 && h.code != ls::SampleCode::reflection)
    throw ls::Error(path + ": query needs a direction code (direction3 or reflection), this file holds " +
                    std::string(ls::code_name(h.code, h.covered)));
  if (!h.info.part.whole())
    throw ls::Error(path + ": holds part " + std::to_string(h.info.part.index) + " of " +
                    std::to_string(h.info.part.count) + " of a bake; merge the parts first (lightslab merge)");
  if (is_vq(h)) {  // looked up in the compressed form, no decompressed copy
    require_tool_vq(path, h, "query", h.covered, "covered_direction3 or covered_reflection");
    if (h.code == ls::SampleCode::direction3)
      query_rays(load_vq_slabs<ls::Covered<ls::Direction3<ls::Half>>>(path));
    else
      query_rays(load_vq_slabs<ls::Covered<ls::Reflection<ls::Half>>>(path));
    return 0;
  }
  ls::visit_field_type(h, [&]<class S>(std::type_identity<S>) {
    if constexpr (is_direction_code<S>) {
      auto file = ls::load_field<S>(path);
      query_rays(ls::SlabSet<S>(std::move(file.slabs)));
    }
  });
  return 0;
}

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\', o += c;
    else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else
      o += c;
  }
  return o;
}

int run_info(const std::string& path, bool json) {
  const ls::FieldHeader h = ls::read_field_header(path);
  auto v3 = [](const glm::vec3& v) {
    char b[96];
    std::snprintf(b, sizeof b, "[%.9g, %.9g, %.9g]", v.x, v.y, v.z);
    return std::string(b);
  };
  auto v2 = [](const glm::vec2& v) {
    char b[64];
    std::snprintf(b, sizeof b, "[%.9g, %.9g]", v.x, v.y);
    return std::string(b);
  };
  std::size_t sample_bytes = 0;
  ls::visit_field_type(h, [&]<class S>(std::type_identity<S>) { sample_bytes = sizeof(S); });
  const std::uint64_t bytes = h.samples() * sample_bytes;  // dense, in memory
  const bool vq = is_vq(h);
  std::vector<std::uint64_t> vq_bytes;  // per slab: indices + codebook, in memory
  std::uint64_t vq_total = 0;
  if (vq)
    for (std::size_t k = 0; k < h.slabs.size(); ++k)
      vq_total += vq_bytes.emplace_back(vq_slab_bytes(h, k, sample_bytes));
  const auto& b = h.vq.block;
  if (json) {
    std::printf("{\n  \"file\": \"%s\",\n  \"version\": %d,\n  \"code\": \"%s\",\n  \"precision\": \"%s\",\n",
                json_escape(path).c_str(), h.version, std::string(ls::code_name(h.code, h.covered)).c_str(),
                std::string(ls::precision_name(h.precision)).c_str());
    std::printf("  \"storage\": \"%s\",\n", std::string(ls::storage_name(h.storage)).c_str());
    if (vq) {
      std::printf("  \"vq\": {\"block\": [%u, %u, %u, %u], \"index_bits\": %u, \"codebook_sizes\": [", b[0], b[1], b[2],
                  b[3], h.vq.index_bits);
      for (std::size_t k = 0; k < h.vq.codebook_sizes.size(); ++k)
        std::printf("%s%llu", k ? ", " : "", static_cast<unsigned long long>(h.vq.codebook_sizes[k]));
      std::printf("], \"index_codings\": [");
      for (std::size_t k = 0; k < h.vq.index_codings.size(); ++k)
        std::printf("%s\"%s\"", k ? ", " : "", std::string(ls::index_coding_name(h.vq.index_codings[k])).c_str());
      std::printf("], \"stream_bytes\": [");
      for (std::size_t k = 0; k < h.vq.stream_bytes.size(); ++k)
        std::printf("%s%llu", k ? ", " : "", static_cast<unsigned long long>(h.vq.stream_bytes[k]));
      std::printf("], \"bytes\": %llu},\n", static_cast<unsigned long long>(vq_total));
    }
    std::printf("  \"parameterization\": \"two_plane\",\n  \"samples\": %llu,\n  \"bytes\": %llu,\n",
                static_cast<unsigned long long>(h.samples()), static_cast<unsigned long long>(bytes));
    std::printf("  \"object\": \"%s\",\n  \"ior\": %s,\n  \"mirror\": %s,\n  \"max_bounces\": %u,\n",
                json_escape(h.info.object).c_str(), v3(h.info.ior).c_str(), h.info.mirror ? "true" : "false",
                h.info.max_bounces);
    std::printf("  \"part\": %u,\n  \"parts\": %u,\n  \"slabs\": [\n", h.info.part.index, h.info.part.count);
    for (std::size_t k = 0; k < h.slabs.size(); ++k) {
      const auto& p = h.slabs[k];
      const auto& f = p.frame();
      std::printf("    {\"origin\": %s, \"x\": %s, \"y\": %s, \"z\": %s,\n", v3(f.origin).c_str(), v3(f.x).c_str(),
                  v3(f.y).c_str(), v3(f.z).c_str());
      std::printf("     \"st\": {\"z\": %.9g, \"min\": %s, \"max\": %s, \"resolution\": [%u, %u]},\n", p.st_plane().z,
                  v2(p.st_plane().min).c_str(), v2(p.st_plane().max).c_str(), p.st_plane().resolution.x,
                  p.st_plane().resolution.y);
      std::printf("     \"uv\": {\"z\": %.9g, \"min\": %s, \"max\": %s, \"resolution\": [%u, %u]}}%s\n", p.uv_plane().z,
                  v2(p.uv_plane().min).c_str(), v2(p.uv_plane().max).c_str(), p.uv_plane().resolution.x,
                  p.uv_plane().resolution.y, k + 1 < h.slabs.size() ? "," : "");
    }
    std::printf("  ],\n  \"extra\": {");
    std::size_t i = 0;
    for (const auto& [k, v] : h.info.extra)
      std::printf("%s\n    \"%s\": \"%s\"", i++ ? "," : "", json_escape(k).c_str(), json_escape(v).c_str());
    std::printf("%s}\n}\n", h.info.extra.empty() ? "" : "\n  ");
    return 0;
  }
  std::printf("%s: lightslab field, format version %d\n", path.c_str(), h.version);
  std::printf("  code %s, precision %s, parameterization two_plane\n", std::string(ls::code_name(h.code, h.covered)).c_str(),
              std::string(ls::precision_name(h.precision)).c_str());
  if (vq) {
    std::printf("  storage vq: blocks of %u x %u x %u x %u samples (u, v, s, t), %u-bit indices; index coding", b[0],
                b[1], b[2], b[3], h.vq.index_bits);
    for (std::size_t k = 0; k < h.vq.index_codings.size(); ++k)
      std::printf("%s slab %zu %s", k ? "," : "", k, index_coding_desc(h, k).c_str());
    std::printf("\n");
    std::printf("  %zu slab(s), %llu samples, %.2f MiB in memory compressed (%.2f MiB dense, ratio %.2f)\n",
                h.slabs.size(), static_cast<unsigned long long>(h.samples()), double(vq_total) / (1024.0 * 1024.0),
                double(bytes) / (1024.0 * 1024.0), double(bytes) / double(vq_total));
  } else {
    std::printf("  %zu slab(s), %llu samples, %.2f MiB in memory\n", h.slabs.size(),
                static_cast<unsigned long long>(h.samples()), double(bytes) / (1024.0 * 1024.0));
  }
  std::printf("  object '%s', ior %s, %s, max bounces %u, part %u of %u\n", h.info.object.c_str(), v3(h.info.ior).c_str(),
              h.info.mirror ? "mirror" : "dielectric", h.info.max_bounces, h.info.part.index, h.info.part.count);
  for (std::size_t k = 0; k < h.slabs.size(); ++k) {
    const auto& p = h.slabs[k];
    const auto& f = p.frame();
    std::printf("  slab %zu: frame origin %s, x %s, y %s, z %s\n", k, v3(f.origin).c_str(), v3(f.x).c_str(),
                v3(f.y).c_str(), v3(f.z).c_str());
    std::printf("    (s,t) plane z %.9g, rect %s to %s, %u x %u samples\n", p.st_plane().z, v2(p.st_plane().min).c_str(),
                v2(p.st_plane().max).c_str(), p.st_plane().resolution.x, p.st_plane().resolution.y);
    std::printf("    (u,v) plane z %.9g, rect %s to %s, %u x %u samples\n", p.uv_plane().z, v2(p.uv_plane().min).c_str(),
                v2(p.uv_plane().max).c_str(), p.uv_plane().resolution.x, p.uv_plane().resolution.y);
    if (vq) {
      const ls::Extents<4> e = p.extents();
      std::uint64_t blocks = 1;
      for (std::size_t d = 0; d < 4; ++d) blocks *= (e[d] + b[d] - 1) / b[d];
      std::printf("    codebook %llu codewords, %llu blocks, %.3f MiB compressed\n",
                  static_cast<unsigned long long>(h.vq.codebook_sizes[k]), static_cast<unsigned long long>(blocks),
                  double(vq_bytes[k]) / (1024.0 * 1024.0));
    }
  }
  for (const auto& [k, v] : h.info.extra) std::printf("  %s = %s\n", k.c_str(), v.c_str());
  return 0;
}

int run_merge(const std::vector<std::string>& parts, const std::string& out) {
  if (parts.empty()) throw UsageError("merge: give the part files");
  if (out.empty()) throw UsageError("merge: -o F.exr is required");
  std::vector<fs::path> p(parts.begin(), parts.end());
  ls::merge_field_parts(std::span<const fs::path>(p), fs::path(out));
  std::printf("merged %zu part(s) into %s\n", parts.size(), out.c_str());
  return 0;
}


// ---- render, reference, compare ---------------------------------------------------------------


/// Writes linear radiance: .exr as is, .png/.jpg tone-mapped (clamped, sRGB).
void write_radiance(const std::string& path, const std::vector<glm::vec3>& px, std::uint32_t w, std::uint32_t h) {
  const std::string ext = ls::detail::lower_extension(path);
  if (ext != ".exr" && ext != ".png" && ext != ".jpg" && ext != ".jpeg")
    throw UsageError("-o: '" + path + "' must end in .exr, .png or .jpg");
  ls::write_radiance(path, px, w, h);
}

// The median over `repeat` timed frames; with more than one, after one untimed frame (a first
// frame pays for page faults on fresh allocations, which steady-state rendering does not).
template <class Fn>
double median_frame_ms(unsigned repeat, Fn&& fn) {
  if (repeat > 1) fn();
  std::vector<double> t;
  for (unsigned i = 0; i < std::max(1u, repeat); ++i) {
    const auto a = std::chrono::steady_clock::now();
    fn();
    t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

/// --surface's header, checked: a dense, whole covered_surface field.
ls::FieldHeader surface_header(const RenderArgs& a) {
  const ls::FieldHeader hs = ls::read_field_header(a.surface);
  if (!(hs.covered && hs.code == ls::SampleCode::surface) || is_vq(hs))
    throw ls::Error(a.surface + ": --surface needs a dense covered_surface field (bake --code surface), this one holds " +
                    std::string(ls::code_name(hs.code, hs.covered)) + (is_vq(hs) ? " (VQ)" : ""));
  if (!hs.info.part.whole())
    throw ls::Error(a.surface + ": holds part " + std::to_string(hs.info.part.index) + " of " +
                    std::to_string(hs.info.part.count) + " of a bake; merge the parts first (lightslab merge)");
  return hs;
}

/// render --surface --highlight: the surface field (checked: a dense, whole covered_surface
/// file), the lights and the lobe; none without both. Schlick's F0 from the field's green index
/// (1.5 for a mirror), as reference --highlight takes --ior's.
std::optional<Highlights> load_highlights(const RenderArgs& a) {
  if (a.surface.empty() || !a.highlight.given()) return std::nullopt;
  const ls::FieldHeader hs = surface_header(a);
  Highlights h;
  h.lights = a.highlight.light_list();
  a.highlight.visit_lobe([&](auto lobe) { h.lobe = lobe; });
  h.ior = hs.info.mirror ? 1.5f : hs.info.ior.y;
  if (hs.precision == ls::Precision::f16)
    h.half.emplace(std::move(ls::load_field<ls::Covered<ls::Surface<ls::Half>>>(a.surface).slabs));
  else
    h.full.emplace(std::move(ls::load_field<ls::Covered<ls::Surface<float>>>(a.surface).slabs));
  return h;
}

/// render's last step: relights the frame on the CPU with `cpu` (the CPU backend's frames; GL
/// relights in its shaders; relight_ms printed with --repeat), then writes it.
void finish_frame(const RenderArgs& a, const ls::PinholeCamera& camera, ls::RenderedFrame frame, const Highlights* cpu) {
  if (cpu) {
    const ls::RenderedFrame base = frame;
    cpu->visit([&](const auto& surface, auto lobe) {
      const double ms = median_frame_ms(a.repeat, [&] {
        frame.pixels = base.pixels;
        ls::relight(frame, camera, surface, cpu->lights, lobe, cpu->ior);
      });
      if (a.repeat) std::printf("relight_ms %.3f\n", ms);
    });
  }
  write_radiance(a.out, frame.pixels, frame.width, frame.height);
}

/// A GL render's output: the renderer's name on standard error, frame_ms with --repeat, the frame
/// (relit in the shaders).
void finish_gl(const RenderArgs& a, const ls::PinholeCamera& camera, const GlResult& res) {
  std::fprintf(stderr, "lightslab render: backend gl on %s\n", res.renderer.c_str());
  if (a.repeat) std::printf("frame_ms %.3f\n", res.frame_ms);
  finish_frame(a, camera, res.frame, nullptr);
}

/// A CPU renderer's frames: frame_ms (their median) with --repeat, then finish_frame, relit with `hl`.
template <class Renderer, class Model>
void render_cpu(const RenderArgs& a, const ls::PinholeCamera& camera, Renderer& renderer, Model model,
                const Highlights* hl) {
  const double ms = median_frame_ms(a.repeat, [&] { renderer.render(camera, model); });
  if (a.repeat) std::printf("frame_ms %.3f\n", ms);
  finish_frame(a, camera, renderer.frame(), hl);
}

template <class S>
constexpr bool is_covered_direction = false;
template <class T>
constexpr bool is_covered_direction<ls::Covered<ls::Direction3<T>>> = true;
template <class S>
constexpr bool is_covered_reflection = false;
template <class T>
constexpr bool is_covered_reflection<ls::Covered<ls::Reflection<T>>> = true;

template <class Fn>
void visit_material(const std::string& m, Fn&& fn) {
  if (m == "refract") return fn(ls::shading::Refract{});
  if (m == "mirror") return fn(ls::shading::Mirror{});
  if (m == "fresnel") return fn(ls::shading::Fresnel{});
  throw UsageError("--material: '" + m + "' is not refract, mirror or fresnel");
}

template <class S>
ls::SlabSet<S> load_slabs(const std::string& path) {
  auto file = ls::load_field<S>(path);
  if (!file.info.part.whole())
    throw ls::Error(path + ": holds part " + std::to_string(file.info.part.index) + " of " +
                    std::to_string(file.info.part.count) + " of a bake; merge the parts first (lightslab merge)");
  return ls::SlabSet<S>(std::move(file.slabs));
}

template <class S>
constexpr bool is_covered_coords = false;
template <class T>
constexpr bool is_covered_coords<ls::Covered<ls::TexCoord2<T>>> = true;

/// The map a coordinate-coded field was baked in ("texcoord:MAP" in its metadata).
std::string coordinate_map(const std::string& path) {
  const auto info = ls::read_field_header(path).info;
  const auto it = info.extra.find("code");
  if (it == info.extra.end() || it->second.rfind("texcoord:", 0) != 0)
    throw ls::Error(path + ": a covered_texcoord2 field without 'code = texcoord:MAP' metadata: its map is unknown");
  return it->second.substr(9);
}

/// The lat-long environment, resampled into parameterization P where the codes need it.
template <class P>
ls::EnvironmentMap<P> environment_in(const ls::EnvironmentMap<ls::LatLong>& env, const P&) {
  if constexpr (std::is_same_v<P, ls::LatLong>)
    return env;
  else
    return ls::resample(env, ls::env_param_like<P>(env.param()));
}


/// The environment prefiltered with a GGX lobe of roughness r, for glossy reflection, in the
/// same parameterization, sized to the lobe (lightslab::glossy_param: about four texels across
/// the lobe's width, between 16 and 256 texels per disk, face side or lat-long row count, and
/// never more than the source's).
template <class P>
ls::EnvironmentMap<P> glossy_map(const ls::EnvironmentMap<P>& env, float r) {
  return ls::prefilter_ggx(env, ls::glossy_param(env.param(), r), r);
}

/// A dense SlabSet of S as one of Dst: each sample decoded and encoded again.
template <class Dst, class S>
ls::SlabSet<Dst> convert_slabs(const ls::SlabSet<S>& src) {
  std::vector<ls::LightField<Dst, ls::TwoPlane, ls::Cpu<>>> slabs;
  for (const auto& f : src.slabs()) {
    auto& d = slabs.emplace_back(f.param());
    d.fill_index([&](const ls::Extents<4>& i) {
      using ts = ls::sample_traits<S>;
      return ls::sample_traits<Dst>::encode(ts::decode(ts::load(f.at(i))));
    });
  }
  return ls::SlabSet<Dst>(std::move(slabs));
}

/// The field file `path` as a SlabSet of Dst, converting from whatever precision it was stored
/// in: the renderer is instantiated for half-float codes only (one per code and map instead of
/// one per precision as well, which multiplied the command line's compile time and memory).
/// Half holds every unorm8 and unorm16 code to within a twentieth of its step.
template <class Dst, template <class> class Kind>
ls::SlabSet<Dst> load_as(const std::string& path, const char* want) {
  const ls::FieldHeader h = ls::read_field_header(path);
  std::optional<ls::SlabSet<Dst>> out;
  ls::visit_field_type(h, [&]<class S>(std::type_identity<S>) {
    if constexpr (!Kind<S>::value) {
      throw ls::Error(path + ": needs a " + std::string(want) + " field, this one holds " +
                      std::string(ls::code_name(h.code, h.covered)));
    } else if constexpr (std::is_same_v<S, Dst>) {
      out.emplace(load_slabs<S>(path));
    } else {
      out.emplace(convert_slabs<Dst>(load_slabs<S>(path)));
    }
  });
  return std::move(*out);
}

template <class S>
struct covered_direction_kind : std::bool_constant<is_covered_direction<S>> {};
template <class S>
struct covered_coords_kind : std::bool_constant<is_covered_coords<S>> {};
template <class S>
struct covered_reflection_kind : std::bool_constant<is_covered_reflection<S>> {};
template <class S>
constexpr bool is_covered_ray4 = false;
template <class T>
constexpr bool is_covered_ray4<ls::Covered<ls::Ray4<T>>> = true;
template <class S>
struct covered_ray4_kind : std::bool_constant<is_covered_ray4<S>> {};
template <class S>
constexpr bool is_covered_surface = false;
template <class T>
constexpr bool is_covered_surface<ls::Covered<ls::Surface<T>>> = true;
template <class S>
struct covered_surface_kind : std::bool_constant<is_covered_surface<S>> {};

/// A field of Ray4 codes (bake --code ray4) in its illumination light field (capture), with
/// --env as the fallback map, on the CPU or the GPU: refraction; mirror and fresnel reflecting
/// the rays that leave --surface's first surfaces (a SurfaceReflection, the IOR the surface file
/// records) in the same light field.
int render_ray4(const RenderArgs& a, const ls::PinholeCamera& camera, const ls::FieldHeader& h) {
  const std::string& path = a.fields[0];
  const auto& x = h.info.extra;
  const auto baked = x.find("illumination");
  if (a.illumination.empty())
    throw ls::Error(path + ": holds covered_ray4 codes, rays in an illumination light field: render it with "
                    "--illumination I.exr" + (baked != x.end() ? " (it was baked against " + baked->second + ")" : ""));
  if (is_vq(h)) throw ls::Error(path + ": a VQ covered_ray4 field; render reads dense covered_ray4 fields only");
  if (!h.info.part.whole())
    throw ls::Error(path + ": holds part " + std::to_string(h.info.part.index) + " of " +
                    std::to_string(h.info.part.count) + " of a bake; merge the parts first (lightslab merge)");
  const ls::FieldHeader hi = illumination_header(a.illumination);
  const std::string count = std::to_string(hi.slabs.size());
  if (const auto it = x.find("illumination.slabs"); it != x.end() && it->second != count)
    throw ls::Error(path + ": was baked against an illumination of " + it->second + " slab(s), but " + a.illumination +
                    " has " + count + ": bake it again with --illumination " + a.illumination);
  if (const auto it = x.find("illumination.atlas"); it != x.end() && it->second != atlas_fingerprint(hi.slabs))
    throw ls::Error(path + ": was baked against another illumination's slabs (their planes differ from " +
                    a.illumination + "'s): bake it again with --illumination " + a.illumination);
  using S = ls::Covered<ls::Ray4<ls::Half>>;
  const std::optional<Highlights> highlights = load_highlights(a);
  const auto refr = load_as<S, covered_ray4_kind>(path, "covered_ray4");
  Illum illum(load_illumination(a.illumination), optional_environment(a.env));
  using Refl = ls::SlabSet<ls::Covered<ls::Reflection<ls::Half>>>;
  const Highlights* hl = highlights ? &*highlights : nullptr;
  visit_material(a.material, [&]<class M>(M model) {
    auto run_gl = [&](const auto* refl, const Illum* glossy = nullptr) {
      finish_gl(a, camera, render_gl(refr, refl, illum, glossy, camera, model, a.repeat, hl));
    };
    auto run = [&](auto& renderer) { render_cpu(a, camera, renderer, model, hl); };
    if constexpr (!M::needs_reflection) {
      if (a.backend == "gl") return run_gl(static_cast<const Refl*>(nullptr));
      ls::TwoPassRenderer<ls::SlabSet<S>, Refl, Illum> renderer(refr, nullptr, illum);
      run(renderer);
    } else {
      const ls::FieldHeader hs = surface_header(a);
      if (hs.info.mirror && std::is_same_v<M, ls::shading::Fresnel>)
        throw ls::Error(a.surface + ": the surface field of a mirror: render it with --material mirror (a mirror "
                        "reflects everything)");
      using Surf = ls::SlabSet<ls::Covered<ls::Surface<ls::Half>>>;
      // the highlights' field where it is the same (half) one, converted from it where it is a
      // float one (not read from the file again), else loaded
      std::optional<Surf> loaded;
      const Surf* surface = highlights && highlights->half ? &*highlights->half : nullptr;
      if (!surface && highlights && highlights->full)
        surface = &loaded.emplace(convert_slabs<ls::Covered<ls::Surface<ls::Half>>>(*highlights->full));
      if (!surface)
        surface = &loaded.emplace(load_as<ls::Covered<ls::Surface<ls::Half>>, covered_surface_kind>(a.surface,
                                                                                                      "covered_surface"));
      const ls::SurfaceReflection<Surf> reflection(*surface, hs.info.mirror ? glm::vec3(1.5f) : hs.info.ior);
      std::optional<Illum> glossy;  // glossy reflection: the illumination prefiltered with the lobe
      if (a.roughness > 0.0f) {
        const auto t0 = std::chrono::steady_clock::now();
        ls::PrefilterOptions opt;
        opt.samples = 32;
        // the lobe's rays fan out from each line's point closest to the capture's bound: the free
        // volume for the prefilter only (the frame's own lookups do not use it, so its background
        // stays as it was), set on the loaded illumination and taken off again, not on a copy
        if (const auto b = hi.info.extra.find("bound"); b != hi.info.extra.end()) {
          const std::vector<float> v = parse_floats(b->second, "the illumination's bound", 4, 4);
          illum.set_free_volume(ls::Sphere{{v[0], v[1], v[2]}, v[3]});
        }
        // its fallback map sized to the lobe, as a map's glossy_map (the slabs are the same)
        if (illum.fallback())
          glossy.emplace(ls::prefilter_ggx(illum, a.roughness, ls::glossy_param(illum.fallback()->param(), a.roughness), opt));
        else
          glossy.emplace(ls::prefilter_ggx(illum, a.roughness, opt));
        illum.set_free_volume(std::nullopt);
        std::fprintf(stderr, "prefiltered the illumination with GGX %g (%u lobe rays per sample) in %.2f s\n",
                     double(a.roughness), opt.samples,
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
      if (a.backend == "gl") return run_gl(&reflection, glossy ? &*glossy : nullptr);
      ls::TwoPassRenderer<ls::SlabSet<S>, ls::SurfaceReflection<Surf>, Illum> renderer(refr, &reflection, illum);
      if (glossy) renderer.set_reflection_environment(&*glossy);
      run(renderer);
    }
  });
  return 0;
}

int run_render(const RenderArgs& a) {
  a.check();
  if (a.backend == "gl") require_gl();  // before loading anything
  const ls::PinholeCamera camera = a.cam.camera();
  const std::string& first = a.fields[0];
  const ls::FieldHeader h = ls::read_field_header(first);
  for (const auto& f : a.fields) {
    const ls::FieldHeader hf = ls::read_field_header(f);
    if (hf.code != h.code || hf.covered != h.covered || hf.precision != h.precision)
      throw ls::Error(f + ": holds " + std::string(ls::code_name(hf.code, hf.covered)) + " but " + first + " holds " +
                      std::string(ls::code_name(h.code, h.covered)) + " (the three fields must agree)");
  }
  const bool coords = h.covered && h.code == ls::SampleCode::texcoord2;
  const bool ray4 = h.covered && h.code == ls::SampleCode::ray4;
  if (!a.illumination.empty() && !ray4)
    throw ls::Error(first + ": --illumination renders covered_ray4 fields (bake --code ray4 --illumination), this one "
                    "holds " + std::string(ls::code_name(h.code, h.covered)));
  if (ray4) return render_ray4(a, camera, h);
  if (!coords && !(h.covered && h.code == ls::SampleCode::direction3))
    throw ls::Error(first + ": render needs a covered_direction3 or covered_texcoord2 field (or covered_ray4, with "
                    "--illumination), this one holds " + std::string(ls::code_name(h.code, h.covered)));
  // A VQ geometry field renders from its compressed form (TwoPassRenderer over Vq slabs), with
  // a VQ reflection field: one renderer type per storage, not per combination of storages.
  const bool vq = is_vq(h);
  if (a.fields.size() == 3)
    for (const auto& f : a.fields)
      if (is_vq(ls::read_field_header(f)))
        throw ls::Error(f + ": a VQ field; the three fields of a dispersive render must be dense (bake them)");
  if (vq) require_tool_vq(first, h, "render", true, "covered_direction3 or covered_texcoord2");
  const bool gl = a.backend == "gl";
  if (!a.reflect.empty()) {
    const ls::FieldHeader hr = ls::read_field_header(a.reflect);
    if (is_vq(hr) != vq)
      throw ls::Error(a.reflect + ": --reflect is a " + (vq ? "dense" : "VQ") + " field but " + first + " is " +
                      (vq ? "a VQ" : "a dense") + " one: give both dense or both VQ (lightslab compress)");
    if (vq)
      require_tool_vq(a.reflect, hr, "render --reflect", hr.covered && hr.code == ls::SampleCode::reflection,
                      "covered_reflection");
  }
  using Refl = ls::SlabSet<ls::Covered<ls::Reflection<ls::Half>>>;
  using VqRefl = ls::SlabSet<ls::Covered<ls::Reflection<ls::Half>>, ToolVq>;
  const std::optional<Highlights> highlights = load_highlights(a);
  const Highlights* hl = highlights ? &*highlights : nullptr;
  visit_material(a.material, [&]<class M>(M model) {
    if (M::needs_reflection && a.reflect.empty())
      throw UsageError("--material " + std::string(M::name) + " needs --reflect R.exr (bake it with --code reflection)");
    const auto latlong = ls::load_environment(a.env);
    std::optional<Refl> refl;
    std::optional<VqRefl> vq_refl;
    if (!a.reflect.empty()) {
      if (vq)
        vq_refl.emplace(load_vq_slabs<ls::Covered<ls::Reflection<ls::Half>>>(a.reflect));
      else
        refl.emplace(load_as<ls::Covered<ls::Reflection<ls::Half>>, covered_reflection_kind>(a.reflect,
                                                                                             "covered_reflection"));
    }
    auto render_with = [&]<class S>(std::type_identity<S>, const auto& env) {
      using Env = std::remove_cvref_t<decltype(env)>;
      std::optional<Env> glossy;
      if (a.roughness > 0.0f && M::needs_reflection) glossy.emplace(glossy_map(env, a.roughness));
      auto run_gl = [&](const auto& refr, const auto* refl_field, const Env& e, const Env* g) {
        finish_gl(a, camera, render_gl(refr, refl_field, e, g, camera, model, a.repeat, hl));
      };
      auto run = [&](auto& renderer) {
        if (glossy) renderer.set_reflection_environment(&*glossy);
        render_cpu(a, camera, renderer, model, hl);
      };
      if (vq) {
        const auto refr = load_vq_slabs<S>(first);
        if (gl) {
          run_gl(refr, vq_refl ? &*vq_refl : nullptr, env, glossy ? &*glossy : nullptr);
          return;
        }
        ls::TwoPassRenderer<ls::SlabSet<S, ToolVq>, VqRefl, Env> renderer(refr, vq_refl ? &*vq_refl : nullptr, env);
        run(renderer);
        return;
      }
      std::vector<ls::SlabSet<S>> refr;
      for (const auto& f : a.fields) {
        if constexpr (is_covered_coords<S>)
          refr.push_back(load_as<S, covered_coords_kind>(f, "covered_texcoord2"));
        else
          refr.push_back(load_as<S, covered_direction_kind>(f, "covered_direction3"));
      }
      const Refl* r = refl ? &*refl : nullptr;
      if (gl) {
        if (refr.size() == 3)
          run_gl(ls::PerChannel<ls::SlabSet<S>>{{&refr[0], &refr[1], &refr[2]}}, r, env, glossy ? &*glossy : nullptr);
        else
          run_gl(refr[0], r, env, glossy ? &*glossy : nullptr);
        return;
      }
      if (refr.size() == 3) {
        using PC = ls::PerChannel<ls::SlabSet<S>>;
        ls::TwoPassRenderer<PC, Refl, Env> renderer(PC{{&refr[0], &refr[1], &refr[2]}}, r, env);
        run(renderer);
      } else {
        ls::TwoPassRenderer<ls::SlabSet<S>, Refl, Env> renderer(refr[0], r, env);
        run(renderer);
      }
    };
    if (coords) {
      const std::string map = coordinate_map(first);
      for (const auto& f : a.fields)
        if (coordinate_map(f) != map)
          throw ls::Error(f + ": codes in " + coordinate_map(f) + ", but " + first + "'s are in " + map);
      ls::visit_env_param(map, 1, [&](const auto& shape) {
        render_with(std::type_identity<ls::Covered<ls::TexCoord2<ls::Half>>>{}, environment_in(latlong, shape));
      });
    } else {
      render_with(std::type_identity<ls::Covered<ls::Direction3<ls::Half>>>{}, latlong);
    }
  });
  return 0;
}

// ---- compress ---------------------------------------------------------------------------------


/// compress's progress on standard error: a bar updated in place on a terminal, else one line
/// per stage. Checks for Ctrl-C (compress calls it from the calling thread, between steps).
struct VqProgressPrinter {
  bool tty = false;
  std::size_t slab = 0, slabs = 1;
  std::string stage;
  void operator()(const ls::VqProgress& p) {
    if (g_cancel.load()) throw ls::Cancelled();
    std::string what(p.stage);
    if (p.stage == "training" && p.iteration > 0)
      what += " " + std::to_string(p.iteration) + "/" + std::to_string(p.max_iterations);
    if (tty) {
      const int w = 30, fill = static_cast<int>(p.fraction * w + 0.5);
      std::fprintf(stderr, "\r  slab %zu [%zu/%zu] %-14s [%.*s%*s] %5.1f%%  %.1f s elapsed, %.1f s left ", slab,
                   slab + 1, slabs, what.c_str(), fill, "##############################", w - fill, "",
                   100.0 * p.fraction, p.seconds, p.seconds_left);
      std::fflush(stderr);
    } else if (p.stage != stage) {
      std::fprintf(stderr, "  slab %zu [%zu/%zu] %s (%.1f s elapsed)\n", slab, slab + 1, slabs,
                   std::string(p.stage).c_str(), p.seconds);
    }
    stage = p.stage;
  }
};

/// Compresses every slab of `set` (samples S, f16) into PaperVq slabs, writes them with the
/// input's info and prints one line per slab and the file sizes.
template <class S>
int compress_as(const CompressArgs& a, const ls::FieldHeader& h, const ls::SlabSet<S>& set, ls::VqOptions opt,
                std::size_t input_sample_bytes) {
  const ls::Parallel exec{a.threads, 0};
  const bool tty = isatty(2) && !a.quiet;
  const std::size_t asked = opt.codebook_size;
  if (h.precision != ls::Precision::f16 && !a.quiet)
    std::printf("converted %s samples to f16 first (compress writes half-float codes)\n",
                std::string(ls::precision_name(h.precision)).c_str());
  std::vector<ls::LightField<S, ls::TwoPlane, ToolVq>> slabs;
  for (std::size_t k = 0; k < set.size(); ++k) {
    const auto& field = set[k];
    const std::uint64_t dense_bytes = std::uint64_t{field.size()} * input_sample_bytes;
    {
      std::uint64_t blocks = 1;
      for (std::size_t d = 0; d < 4; ++d) blocks *= (field.extents()[d] + tool_vq_block[d] - 1) / tool_vq_block[d];
      opt.codebook_size = static_cast<std::size_t>(std::min<std::uint64_t>(asked, blocks));  // no unused codewords
    }
    VqProgressPrinter printer{tty, k, set.size(), {}};
    if (!a.quiet) opt.progress = std::ref(printer);
    ls::VqReport rep;
    slabs.push_back(ls::compress<ToolVq::index_type, ToolVq::shape_type>(field, opt, &rep, exec));
    if (tty) std::fputc('\n', stderr);
    if (a.quiet) continue;
    const std::size_t vq_bytes = slabs.back().size_bytes();
    std::printf("slab %zu: codebook %zu", k, rep.codebook_size);
    if (rep.codebook_size < asked) std::printf(" (--codebook %zu, but the slab has %zu blocks)", asked, rep.blocks);
    std::printf(", %zu blocks, %zu zero blocks, %zu training blocks, %zu iteration(s), distortion %.6g seeded -> %.6g last, "
                "encode distortion %.6g, %s search, train %.3f s, encode %.3f s, memory %s dense -> %s vq (ratio %.2f)",
                rep.blocks, rep.zero_blocks, rep.training_blocks, rep.distortion.size() - 1, rep.distortion.front(),
                rep.distortion.back(), rep.encode_distortion, rep.pruned ? "pruned" : "exhaustive",
                rep.seed_seconds + rep.train_seconds, rep.encode_seconds, human_bytes(dense_bytes).c_str(),
                human_bytes(vq_bytes).c_str(), double(dense_bytes) / double(vq_bytes));
    if (rep.verify_blocks)
      std::printf(", verify %zu blocks: distortion %.6g searched vs %.6g exhaustive", rep.verify_blocks,
                  rep.verify_search_distortion, rep.verify_exhaustive_distortion);
    std::printf("\n");
  }
  ls::FieldInfo info = h.info;
  if (h.precision != ls::Precision::f16)
    info.extra["vq.source_precision"] = std::string(ls::precision_name(h.precision));
  const auto in = fs::file_size(a.input);  // before writing: -o may name the input
  a.check_index_coding();
  static_assert(ls::VqSaveOptions{}.zstd_level == 12, "CompressArgs::zstd_level's default is the library's");
  ls::VqSaveOptions save{.zstd_level = a.zstd_level};
  if (a.index_coding == "atlas") save.index_coding = ls::VqIndexCoding::atlas;
  if (a.index_coding == "zstd") save.index_coding = ls::VqIndexCoding::zstd;
  if (a.index_coding == "zstd-planes") save.index_coding = ls::VqIndexCoding::zstd_planes;
  ls::save_vq_field(a.out, slabs, info, save);
  if (!a.quiet) {
    const auto out = fs::file_size(a.out);
    const ls::FieldHeader written = ls::read_field_header(a.out);
    std::printf("file %s -> %s (ratio %.2f); index coding", human_bytes(in).c_str(), human_bytes(out).c_str(),
                double(in) / double(out));
    for (std::size_t k = 0; k < written.vq.index_codings.size(); ++k)
      std::printf("%s slab %zu %s", k ? "," : "", k, index_coding_desc(written, k).c_str());
    std::printf("\n  wrote %s\n", a.out.c_str());
  }
  return 0;
}

int run_compress(const CompressArgs& a) {
  const ls::VqOptions opt = a.options();

  const ls::FieldHeader h = ls::read_field_header(a.input);
  if (is_vq(h)) throw ls::Error(a.input + ": is a VQ file already; compress needs a dense field");
  if (!h.info.part.whole())
    throw ls::Error(a.input + ": holds part " + std::to_string(h.info.part.index) + " of " +
                    std::to_string(h.info.part.count) + " of a bake; merge the parts first (lightslab merge)");
  std::size_t sample_bytes = 0;
  ls::visit_field_type(h, [&]<class S>(std::type_identity<S>) { sample_bytes = sizeof(S); });
  // The codes lightslab bake writes, converted to f16 as render converts them (load_as): the
  // compressor, the writer and the readers are instantiated for those three sample types only.
  using Dir = ls::Covered<ls::Direction3<ls::Half>>;
  using Refl = ls::Covered<ls::Reflection<ls::Half>>;
  using Coords = ls::Covered<ls::TexCoord2<ls::Half>>;
  if (h.covered && h.code == ls::SampleCode::direction3)
    return compress_as(a, h, load_as<Dir, covered_direction_kind>(a.input, "covered_direction3"), opt, sample_bytes);
  if (h.covered && h.code == ls::SampleCode::reflection)
    return compress_as(a, h, load_as<Refl, covered_reflection_kind>(a.input, "covered_reflection"), opt, sample_bytes);
  if (h.covered && h.code == ls::SampleCode::texcoord2)
    return compress_as(a, h, load_as<Coords, covered_coords_kind>(a.input, "covered_texcoord2"), opt, sample_bytes);
  throw ls::Error(a.input + ": compress reads covered_direction3, covered_reflection and covered_texcoord2 fields " +
                  "(the codes lightslab bake writes); this one holds " + std::string(ls::code_name(h.code, h.covered)));
}


/// reference --highlight: the highlights traced at the first hits (add_highlights), with
/// Schlick's F0 from the green channel's index (--ior), as render --surface takes the field's.
void add_reference_highlights(const ReferenceArgs& a, ls::Scene& scene, const ls::PinholeCamera& camera,
                              ls::ReferenceImage& img) {
  if (!a.highlight.given()) return;
  const std::vector<ls::LocalLight> lights = a.highlight.light_list();
  a.highlight.visit_lobe([&](auto lobe) { ls::add_highlights(img, scene, camera, lights, lobe, a.scene.highlight_ior()); });
}

int run_reference(const ReferenceArgs& a) {
  a.check();
  const ls::PinholeCamera camera = a.cam.camera();
  ls::Scene scene;
  build_scene(a.scene, scene);
  if (a.room.given()) {  // the object in the room: every ray that leaves it sees the room (or the background)
    const auto background = optional_environment(a.env);
    const ls::Surroundings room = build_room(a.room);
    const ls::SurroundingsRadiance radiance{&room, RoomBackground{background ? &*background : nullptr}};
    visit_material(a.material, [&]<class M>(M model) {
      ls::ReferenceImage img;
      const double ms = median_frame_ms(a.repeat, [&] {
        if (a.roughness > 0.0f && M::needs_reflection)  // the lobe integrated over the room at each first hit
          ls::render_reference_into(img, scene, camera, radiance, ls::GlossyRadiance{radiance, a.roughness}, model,
                                    {.max_interactions = a.scene.max_bounces}, {}, a.spp);
        else
          ls::render_reference_into(img, scene, camera, radiance, radiance, model,
                                    {.max_interactions = a.scene.max_bounces}, {}, a.spp);
      });
      add_reference_highlights(a, scene, camera, img);
      write_radiance(a.out, img.pixels, img.width, img.height);
      if (a.repeat) std::printf("frame_ms %.3f\n", ms);
    });
    return 0;
  }
  const auto env = ls::load_environment(a.env);
  const auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
  visit_material(a.material, [&]<class M>(M model) {
    std::optional<ls::EnvironmentMap<ls::LatLong>> glossy;
    if (a.roughness > 0.0f && M::needs_reflection) glossy.emplace(glossy_map(env, a.roughness));
    const auto refl_fn = [&](const glm::vec3& d) { return (glossy ? *glossy : env).lookup(d).value; };
    ls::ReferenceImage img;
    const double ms = median_frame_ms(a.repeat, [&] {
      ls::render_reference_into(img, scene, camera, env_fn, refl_fn, model, {.max_interactions = a.scene.max_bounces},
                                {}, a.spp);
    });
    add_reference_highlights(a, scene, camera, img);
    write_radiance(a.out, img.pixels, img.width, img.height);
    if (a.repeat) std::printf("frame_ms %.3f\n", ms);
  });
  return 0;
}

int run_compare(const std::string& a, const std::string& b, double peak) {
  std::uint32_t wa, ha, wb, hb;
  const auto pa = read_rgb(a, wa, ha), pb = read_rgb(b, wb, hb);
  if (wa != wb || ha != hb)
    throw ls::Error("compare: " + a + " is " + std::to_string(wa) + "x" + std::to_string(ha) + " but " + b + " is " +
                    std::to_string(wb) + "x" + std::to_string(hb));
  const auto m = ls::compare_images(pa, pb, wa, ha, peak);
  std::printf("rmse %.9g\npsnr_linear %.6g\npeak %.6g\npsnr_8bit %.6g\nmax_error %.9g\nssim %.6g\n", m.rmse,
              m.psnr_linear, m.peak, m.psnr_8bit, m.max_error, m.ssim);
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CommandLine cl;
  CLI::App& app = cl.app;
  const BakeArgs& bake = cl.bake;
  const CompressArgs& compress_args = cl.compress_args;
  const RenderArgs& render = cl.render;
  const ReferenceArgs& reference = cl.reference;
  const SceneArgs& trace = cl.trace;
  const std::string &query_file = cl.query_file, &info_file = cl.info_file, &merge_out = cl.merge_out;
  const auto& merge_parts = cl.merge_parts;
  const std::string &cmp_a = cl.cmp_a, &cmp_b = cl.cmp_b;
  const bool& info_json = cl.info_json;
  const double& cmp_peak = cl.cmp_peak;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) {
      std::cout << app.help();
      return 0;
    }
    std::cerr << "lightslab: " << e.what() << "\n";
    return 2;
  }

  std::signal(SIGINT, on_sigint);
  try {
    cl.check();  // every argument that needs no file, before any file is read
    if (*cl.ca) return run_capture(cl.capture);
    if (*cl.cb) return run_bake(bake);
    if (*cl.ct) return run_trace(trace);
    if (*cl.cq) return run_query(query_file);
    if (*cl.ci) return run_info(info_file, info_json);
    if (*cl.cm) return run_merge(merge_parts, merge_out);
    if (*cl.cz) return run_compress(compress_args);
    if (*cl.cr) return run_render(render);
    if (*cl.cf) return run_reference(reference);
    if (*cl.cc) return run_compare(cmp_a, cmp_b, cmp_peak);
  } catch (const UsageError& e) {
    std::cerr << "lightslab: " << e.what() << "\n";
    return 2;
  } catch (const ls::Cancelled&) {
    std::cerr << "lightslab: interrupted; no file was written\n";
    return 130;
  } catch (const std::exception& e) {
    std::cerr << "lightslab: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
