// SPDX-License-Identifier: MIT
/// @file
/// The lightslab command line's arguments: every subcommand and option (CLI11), and every check
/// of them that needs no file, apart from what the commands do. tools/lightslab.cpp runs the
/// commands; fuzz/cli_fuzz.cpp feeds this parser arbitrary argument vectors.
///
/// Contract: CommandLine::app.parse either succeeds or throws CLI::ParseError; then
/// CommandLine::check() either succeeds or throws UsageError (one line, naming the option). No
/// other exception, no crash, and nothing read or written: a command that passes check() fails,
/// if at all, on its files only.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/scene.hpp>
#include <lightslab/bake/surroundings.hpp>
#include <lightslab/core/camera.hpp>
#include <lightslab/field/part.hpp>
#include <lightslab/param/env_params.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/choose.hpp>
#include <lightslab/render/relight.hpp>
#include <lightslab/vq/train.hpp>

namespace lightslab_tool {

namespace ls = lightslab;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline std::vector<float> parse_floats(const std::string& s, const char* what, std::size_t n_min, std::size_t n_max) {
  std::vector<float> v;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    char* end = nullptr;
    const float f = std::strtof(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(f))
      throw UsageError(std::string(what) + ": '" + item + "' is not a finite number");
    v.push_back(f);
  }
  if (v.size() < n_min || v.size() > n_max)
    throw UsageError(std::string(what) + ": expected " + std::to_string(n_min) +
                     (n_max != n_min ? " to " + std::to_string(n_max) : std::string()) + " comma-separated numbers, got '" +
                     s + "'");
  return v;
}

inline glm::uvec2 parse_resolution(const std::string& s, const char* what) {
  unsigned a = 0, b = 0;
  char x = 0, extra = 0;
  const int n = std::sscanf(s.c_str(), "%u%c%u%c", &a, &x, &b, &extra);
  if (n == 1) b = a;
  else if (!(n == 3 && (x == 'x' || x == 'X'))) throw UsageError(std::string(what) + ": '" + s + "' is not N or NxM");
  if (a == 0 || b == 0 || a > 65536 || b > 65536)
    throw UsageError(std::string(what) + ": '" + s + "' must be between 1 and 65536");
  return {a, b};
}

inline ls::BakePart parse_part(const std::string& s) {
  unsigned i = 0, n = 0;
  char slash = 0, extra = 0;
  if (std::sscanf(s.c_str(), "%u%c%u%c", &i, &slash, &n, &extra) != 3 || slash != '/' || n == 0 || i >= n)
    throw UsageError("--part: '" + s + "' is not i/n with 0 <= i < n");
  return {i, n};
}


/// --codebook: 1 to 65536 codewords (16-bit indices).
inline std::size_t parse_codebook(const std::string& s) {
  if (s.empty()) throw UsageError("compress: --codebook N is required (1 to 65536 codewords per slab)");
  if (s.find_first_not_of("0123456789") != std::string::npos)
    throw UsageError("--codebook: '" + s + "' is not a whole number of codewords (1 to 65536)");
  constexpr std::size_t most = std::size_t{std::numeric_limits<std::uint16_t>::max()} + 1;
  const std::size_t digits = s.find_first_not_of('0');
  const std::size_t k = digits == std::string::npos || s.size() - digits > 9 ? 0 : std::stoul(s.substr(digits));
  if (k == 0 || k > most)  // 0, or above (also far above: more than nine digits)
    throw UsageError("--codebook: " + s + " is not between 1 and 65536 (the 16-bit indices' range)");
  return k;
}

inline void check_roughness(float r) {
  if (!(r >= 0.0f && r <= 1.0f)) throw UsageError("--roughness: " + std::to_string(r) + " is not in [0, 1]");
}

inline void check_material(const std::string& m) {
  if (m != "refract" && m != "mirror" && m != "fresnel")
    throw UsageError("--material: '" + m + "' is not refract, mirror or fresnel");
}

/// Relighting (render/relight.hpp), for render (with --surface) and reference: the lights of the
/// highlights and their lobe.
struct HighlightArgs {
  std::vector<std::string> lights;  ///< --highlight point:X,Y,Z,I or dir:DX,DY,DZ,E (I, E: one value or r,g,b)
  std::string lobe = "ggx:0.1";

  void add_to(CLI::App* app, const std::string& where) {
    app->add_option("--highlight", lights,
                    "relight: the specular highlight of a point light point:X,Y,Z,I (intensity I, irradiance I / r^2) "
                    "or a directional light dir:DX,DY,DZ,E (towards the light, irradiance E); I and E one value or "
                    "r,g,b; repeatable; " + where)
        ->allow_extra_args(false);
    app->add_option("--lobe", lobe,
                    "the highlights' lobe: ggx:ALPHA (GGX, roughness alpha >= 0.001; default ggx:0.1) or phong:K "
                    "(normalized Phong, exponent K >= 0)");
  }
  bool given() const { return !lights.empty(); }

  /// The lights, every value checked. @throws UsageError
  std::vector<ls::LocalLight> light_list() const {
    std::vector<ls::LocalLight> out;
    for (const std::string& l : lights) {
      const auto colon = l.find(':');
      const std::string kind = l.substr(0, colon == std::string::npos ? 0 : colon);
      if (kind != "point" && kind != "dir")
        throw UsageError("--highlight: '" + l + "' is not point:X,Y,Z,I or dir:DX,DY,DZ,E");
      const auto v = parse_floats(l.substr(colon + 1), "--highlight", 4, 6);
      if (v.size() == 5) throw UsageError("--highlight: '" + l + "': give one power or three (r,g,b)");
      const glm::vec3 x(v[0], v[1], v[2]), power = v.size() == 4 ? glm::vec3(v[3]) : glm::vec3(v[3], v[4], v[5]);
      for (float f : v)
        if (!std::isfinite(f)) throw UsageError("--highlight: '" + l + "': every value must be finite");
      if (!(power.x >= 0.0f && power.y >= 0.0f && power.z >= 0.0f))
        throw UsageError("--highlight: '" + l + "': the power must be >= 0");
      if (kind == "point") {
        out.push_back(ls::LocalLight::point(x, power));
      } else {
        if (x == glm::vec3(0.0f)) throw UsageError("--highlight: '" + l + "': the direction is zero");
        out.push_back(ls::LocalLight::directional(x, power));
      }
    }
    return out;
  }

  /// fn(ls::lobe::Ggx{...}) or fn(ls::lobe::Phong{...}), as --lobe says. @throws UsageError
  template <class Fn>
  decltype(auto) visit_lobe(Fn&& fn) const {
    const auto colon = lobe.find(':');
    const std::string kind = lobe.substr(0, colon == std::string::npos ? lobe.size() : colon);
    if ((kind != "ggx" && kind != "phong") || colon == std::string::npos)
      throw UsageError("--lobe: '" + lobe + "' is not ggx:ALPHA or phong:K");
    const float x = parse_floats(lobe.substr(colon + 1), "--lobe", 1, 1)[0];
    if (kind == "ggx") {
      if (!(x >= ls::lobe::Ggx::min_alpha) || !std::isfinite(x))
        throw UsageError("--lobe: '" + lobe + "': alpha must be finite and at least 0.001");
      return fn(ls::lobe::Ggx{x});
    }
    if (!(x >= 0.0f) || !std::isfinite(x)) throw UsageError("--lobe: '" + lobe + "': the exponent must be finite and >= 0");
    return fn(ls::lobe::Phong{x});
  }

  void check() const {
    (void)light_list();
    visit_lobe([](auto) {});
  }
};

/// The scene options shared by bake and trace.
struct SceneArgs {
  std::string mesh, sphere, ior = "1.5", translate, scale;
  bool mirror = false, flat = false;
  unsigned max_bounces = 8;

  void add_to(CLI::App* app) {
    auto* m = app->add_option("--mesh", mesh, "triangle mesh (.obj, .gltf, .glb)");
    auto* s = app->add_option("--sphere", sphere, "analytic sphere cx,cy,cz,r");
    m->excludes(s);
    app->add_option("--ior", ior, "index of refraction, or r,g,b for dispersion (default 1.5)");
    app->add_flag("--mirror", mirror, "a mirror instead of glass");
    app->add_flag("--flat", flat,
                  "flat facets: ignore the mesh's normals (by default a mesh without normals gets smooth "
                  "area-weighted vertex normals, since the objects are curved)");
    app->add_option("--max-bounces", max_bounces, "interactions followed per path (default 8)");
    app->add_option("--translate", translate, "translate the object by x,y,z");
    app->add_option("--scale", scale, "scale the object uniformly");
  }

  ls::Material material() const {
    if (mirror) return ls::Material::mirror();
    const auto v = parse_floats(ior, "--ior", 1, 3);
    if (v.size() == 2) throw UsageError("--ior: give one index or three (r,g,b)");
    for (float f : v)
      if (!(f > 0.0f)) throw UsageError("--ior: " + std::to_string(f) + " must be positive");
    return v.size() == 1 ? ls::Material::glass(v[0]) : ls::Material::dispersive({v[0], v[1], v[2]});
  }

  /// The index that relighting's Schlick term takes: --ior's, the green one of r,g,b (1.5 for a
  /// mirror, whose --ior is not used).
  float highlight_ior() const {
    if (mirror) return 1.5f;
    const auto v = parse_floats(ior, "--ior", 1, 3);
    return v.size() == 3 ? v[1] : v[0];
  }

  glm::mat4 transform() const {
    glm::mat4 m(1.0f);
    if (!translate.empty()) {
      const auto t = parse_floats(translate, "--translate", 3, 3);
      m[3] = glm::vec4(t[0], t[1], t[2], 1.0f);
    }
    if (!scale.empty()) {
      const float s = parse_floats(scale, "--scale", 1, 1)[0];
      if (!(s > 0.0f)) throw UsageError("--scale: must be positive");
      m[0] *= s;
      m[1] *= s;
      m[2] *= s;
    }
    return m;
  }

  /// The analytic sphere of --sphere. @pre !sphere.empty()
  ls::Sphere sphere_geometry() const {
    const auto v = parse_floats(sphere, "--sphere", 4, 4);
    if (!(v[3] > 0.0f)) throw UsageError("--sphere: the radius must be positive");
    return ls::Sphere{{v[0], v[1], v[2]}, v[3]};
  }

  /// Every check that needs no file: one object, its material and transform.
  void check() const {
    if (mesh.empty() == sphere.empty()) throw UsageError("give exactly one of --mesh FILE or --sphere cx,cy,cz,r");
    if (!sphere.empty()) (void)sphere_geometry();
    (void)material();
    (void)transform();
  }
};

/// The slabs of --slab around the object's bounding sphere. @throws UsageError for a bad spec.
inline std::vector<ls::TwoPlane> make_slabs(const std::string& spec, const ls::Sphere& bound, glm::uvec2 st, glm::uvec2 uv) {
  try {
    if (spec == "auto") return {ls::fit_slab(bound, {0, 0, 1}, ls::default_slab_half_angle, st, uv)};
    if (spec == "box") {
      const auto b = ls::fit_box_slabs(bound, st, uv);
      return {b.begin(), b.end()};
    }
    if (spec.rfind("auto:", 0) == 0) {  // auto:AX,AY,AZ[,DEG]
      const auto v = parse_floats(spec.substr(5), "--slab auto:", 3, 4);
      return {ls::fit_slab(bound, {v[0], v[1], v[2]}, v.size() == 4 ? v[3] : ls::default_slab_half_angle, st, uv)};
    }
    if (spec.rfind("view:", 0) == 0) {  // view:EX,EY,EZ,HALF: fit_view_slab, eyes in a square around E
      const auto v = parse_floats(spec.substr(5), "--slab view:", 4, 4);
      return {ls::fit_view_slab(bound, {v[0], v[1], v[2]}, v[3], st, uv)};
    }
    if (spec.rfind("planes:", 0) == 0) {  // planes:ST_Z,UV_Z,XMIN,YMIN,XMAX,YMAX (world axes)
      const auto v = parse_floats(spec.substr(7), "--slab planes:", 6, 6);
      const glm::vec2 lo{v[2], v[3]}, hi{v[4], v[5]};
      return {ls::TwoPlane(ls::PlaneRect{v[0], lo, hi, st}, ls::PlaneRect{v[1], lo, hi, uv})};
    }
    throw UsageError("--slab: '" + spec +
                     "' is not auto, box, auto:AX,AY,AZ[,DEG], view:EX,EY,EZ,HALF or planes:ST_Z,UV_Z,XMIN,YMIN,XMAX,YMAX");
  } catch (const ls::Error& e) {  // a planes: rectangle or an angle the fit refuses
    throw UsageError("--slab: '" + spec + "': " + e.what());
  }
}

/// The sides of a room box, in Surroundings::add_room's order.
inline constexpr const char* room_side_names[6] = {"-x", "+x", "-y", "+y", "-z", "+z"};

/// The near-field room options shared by capture and reference (--room and the rest): the inside
/// of an axis-aligned box, its floor (-y) and four walls (-x, +x, -z, +z) textured, the ceiling
/// (+y) open by default, lit by directional lights and ambient light.
struct RoomArgs {
  std::string room, wall_texture, floor_texture, open = "+y", ambient = "0.35";
  std::vector<std::string> lights;  ///< --light dx,dy,dz,E (repeatable); none given: the default light
  float texture_repeat = 1.0f;

  void add_to(CLI::App* app) {
    app->add_option("--room", room, "the room around the object: the inside of the box x0,y0,z0,x1,y1,z1");
    app->add_option("--wall-texture", wall_texture,
                    "image on the four walls (-x, +x, -z, +z; PNG/JPEG read as sRGB, EXR/HDR as linear; default: a "
                    "constant grey albedo 0.6)");
    app->add_option("--floor-texture", floor_texture, "image on the floor (-y; default: grey 0.6)");
    app->add_option("--texture-repeat", texture_repeat,
                    "times a texture repeats along each side's longer edge, square tiles (default 1)");
    app->add_option("--open", open,
                    "sides left open, comma-separated from -x,+x,-y,+y,-z,+z, or none (default +y: no ceiling); the "
                    "background is seen through them");
    app->add_option("--light", lights,
                    "a directional light dx,dy,dz,E: towards the light, irradiance E (repeatable; default one light "
                    "0.4,1,0.7,0.9)")
        ->allow_extra_args(false);
    app->add_option("--ambient", ambient, "ambient irradiance A or r,g,b (default 0.35)");
  }

  bool given() const { return !room.empty(); }

  /// The room's box. @pre given()
  ls::Bounds3 box() const {
    const auto v = parse_floats(room, "--room", 6, 6);
    ls::Bounds3 b;
    b.min = {v[0], v[1], v[2]};
    b.max = {v[3], v[4], v[5]};
    if (!(b.min.x < b.max.x && b.min.y < b.max.y && b.min.z < b.max.z))
      throw UsageError("--room: '" + room + "' is not a box: need x0 < x1, y0 < y1 and z0 < z1");
    return b;
  }

  /// Which sides are open, in room_side_names' order.
  std::array<bool, 6> open_sides() const {
    std::array<bool, 6> o{};
    if (open == "none") return o;
    std::stringstream in(open);
    std::string item;
    std::size_t n = 0;
    while (std::getline(in, item, ',')) {
      ++n;
      const auto it = std::find(std::begin(room_side_names), std::end(room_side_names), item);
      if (it == std::end(room_side_names))
        throw UsageError("--open: '" + item + "' is not a side: -x, +x, -y, +y, -z or +z (or none)");
      o[static_cast<std::size_t>(it - std::begin(room_side_names))] = true;
    }
    if (n == 0) throw UsageError("--open: give sides from -x,+x,-y,+y,-z,+z, or none");
    return o;
  }

  /// --light, or the default light.
  std::vector<ls::Light> light_list() const {
    std::vector<ls::Light> out;
    if (lights.empty()) {
      out.push_back(ls::Light::directional({0.4f, 1.0f, 0.7f}, glm::vec3(0.9f)));
      return out;
    }
    for (const auto& l : lights) {
      const auto v = parse_floats(l, "--light", 4, 4);
      const glm::vec3 d(v[0], v[1], v[2]);
      if (!(d.x * d.x + d.y * d.y + d.z * d.z > 0.0f)) throw UsageError("--light: '" + l + "': the direction is zero");
      if (!(v[3] >= 0.0f)) throw UsageError("--light: '" + l + "': the irradiance must be >= 0");
      out.push_back(ls::Light::directional(d, glm::vec3(v[3])));
    }
    return out;
  }

  glm::vec3 ambient_rgb() const {
    const auto v = parse_floats(ambient, "--ambient", 1, 3);
    if (v.size() == 2) throw UsageError("--ambient: give one value or three (r,g,b)");
    const glm::vec3 a = v.size() == 1 ? glm::vec3(v[0]) : glm::vec3(v[0], v[1], v[2]);
    if (!(a.x >= 0.0f && a.y >= 0.0f && a.z >= 0.0f)) throw UsageError("--ambient: must be >= 0");
    return a;
  }

  /// Every check that needs no file. @pre given()
  void check() const {
    (void)box();
    const auto o = open_sides();
    if (std::all_of(o.begin(), o.end(), [](bool b) { return b; }))
      throw UsageError("--open: every side is open: the room has nothing to see (use render --env for a distant map)");
    (void)light_list();
    (void)ambient_rgb();
    if (!(texture_repeat > 0.0f) || !std::isfinite(texture_repeat) || texture_repeat > 1e6f)
      throw UsageError("--texture-repeat: must be a positive number (at most 1e6)");
  }

  /// The options that need --room, refused without it.
  void check_unused(const char* cmd) const {
    if (given()) return;
    const bool any = !wall_texture.empty() || !floor_texture.empty() || open != "+y" || ambient != "0.35" ||
                     !lights.empty() || texture_repeat != 1.0f;
    if (any)
      throw UsageError(std::string(cmd) + ": --wall-texture, --floor-texture, --texture-repeat, --open, --light and "
                       "--ambient describe a --room: give --room x0,y0,z0,x1,y1,z1");
  }

  /// Refuses a room that does not hold the sphere (the free volume the surroundings must stay out of).
  void check_contains(const ls::Sphere& s, const std::string& what) const {
    const ls::Bounds3 b = box();
    const glm::vec3 lo = s.center - glm::vec3(s.radius), hi = s.center + glm::vec3(s.radius);
    if (!(lo.x > b.min.x && lo.y > b.min.y && lo.z > b.min.z && hi.x < b.max.x && hi.y < b.max.y && hi.z < b.max.z))
      throw UsageError("--room: the box " + room + " does not contain " + what +
                       " (the surroundings must stay outside it): make the room larger or the bound smaller");
  }
};

/// The options that choose a configuration from bench/report's measured curves, shared by bake
/// (the geometry field's resolutions, precision and code) and capture (the illumination: the
/// environment map, or a light field's resolutions). Any of the three budget options turns it on.
struct ChoiceArgs {
  std::string target_psnr, max_mib, max_frame_ms, cheapest = "memory";
  std::string curves;        ///< the curves' CSV (empty: the source tree's bench/results/report.csv)
  std::string curves_scene;  ///< the CSV's scene to read (empty: the command's default)
  bool dry_run = false;      ///< print the choice, write nothing

  /// The options, with the help of the command's own: what --target-psnr chooses, what --max-mib
  /// counts, which scene --curves-scene defaults to.
  void add_to(CLI::App* app, const std::string& target_help, const std::string& mib_help, const std::string& scene_help,
              const std::string& dry_run_help) {
    app->add_option("--target-psnr", target_psnr, target_help);
    app->add_option("--max-mib", max_mib, mib_help);
    app->add_option("--max-frame-ms", max_frame_ms,
                    "choose (as --target-psnr) within T ms per frame on the curves' machine; alone: the best PSNR "
                    "within it");
    app->add_option("--cheapest", cheapest,
                    "with --target-psnr: memory (default: the least MiB) or time (the least frame time)");
    app->add_option("--curves", curves,
                    "the measured curves, bench/report's report.csv (default: bench/results/report.csv of the source "
                    "tree)");
    app->add_option("--curves-scene", curves_scene, scene_help);
    app->add_flag("--dry-run", dry_run, dry_run_help);
  }

  bool choosing() const { return !target_psnr.empty() || !max_mib.empty() || !max_frame_ms.empty(); }
  /// The first budget option given ("--target-psnr", ...). @pre choosing()
  std::string choosing_option() const {
    return !target_psnr.empty() ? "--target-psnr" : !max_mib.empty() ? "--max-mib" : "--max-frame-ms";
  }
  /// The budget of --target-psnr, --max-mib, --max-frame-ms and --cheapest, every argument checked.
  ls::FieldBudget budget() const {
    ls::FieldBudget b;
    const auto number = [](const std::string& s, const char* what, const char* unit) -> std::optional<double> {
      if (s.empty()) return std::nullopt;
      const float v = parse_floats(s, what, 1, 1)[0];
      if (!(v > 0.0f)) throw UsageError(std::string(what) + ": " + s + " must be a positive number (" + unit + ")");
      return double(v);
    };
    b.target_psnr = number(target_psnr, "--target-psnr", "dB");
    b.max_mib = number(max_mib, "--max-mib", "MiB");
    b.max_frame_ms = number(max_frame_ms, "--max-frame-ms", "ms");
    if (cheapest == "memory") b.cheapest = ls::FieldBudget::Cheapest::memory;
    else if (cheapest == "time") b.cheapest = ls::FieldBudget::Cheapest::time;
    else throw UsageError("--cheapest: '" + cheapest + "' is not memory or time");
    return b;
  }
  /// Choosing: the budget checked, and none of the options it chooses (`chosen`, described by
  /// `what`: "--st-res and --uv-res from the illumination curves") given too. Not choosing: none
  /// of --cheapest, --curves, --curves-scene and --dry-run given.
  void check(const std::string& cmd, std::span<const CLI::Option* const> chosen, const std::string& what) const {
    if (choosing()) {
      (void)budget();
      for (const CLI::Option* o : chosen)
        if (o && o->count() > 0)
          throw UsageError(choosing_option() + " chooses " + what + ": do not give " + o->get_name() + " with it");
    } else if (cheapest != "memory" || !curves.empty() || !curves_scene.empty() || dry_run) {
      throw UsageError(cmd + ": --cheapest, --curves, --curves-scene and --dry-run choose a configuration: give "
                       "--target-psnr DB, --max-mib M or --max-frame-ms T");
    }
  }
};

/// capture: the illumination light field of a room around a bound.
struct CaptureArgs {
  RoomArgs room;
  std::string bound, env, st_res = "16", uv_res = "24", precision = "f16", out;
  unsigned spp = 1, threads = 0;
  /// Choosing the illumination from the curves' illumination rows (capture --target-psnr ...):
  /// the environment map (nothing captured), or a light field's --st-res and --uv-res.
  ChoiceArgs choice;
  /// --st-res and --uv-res, which choosing sets: given by the user, they conflict with it (set by
  /// CommandLine; null in a CaptureArgs of its own).
  std::array<const CLI::Option*, 2> chosen_options{};
  /// FieldInfo::extra entries the capture records (run_capture's choice.*).
  std::map<std::string, std::string> extra;

  glm::uvec2 st() const { return parse_resolution(st_res, "--st-res"); }
  glm::uvec2 uv() const { return parse_resolution(uv_res, "--uv-res"); }
  /// The free volume: --bound cx,cy,cz,r.
  ls::Sphere sphere() const {
    if (bound.empty()) throw UsageError("capture: --bound cx,cy,cz,r is required (the object's bounding sphere)");
    const auto v = parse_floats(bound, "--bound", 4, 4);
    if (!(v[3] > 0.0f)) throw UsageError("--bound: the radius must be positive");
    return ls::Sphere{{v[0], v[1], v[2]}, v[3]};
  }
  /// Every check that needs no file. Choosing, -o may be left out: the curves may choose the
  /// map, which captures nothing (run_capture asks for -o when they choose a light field).
  void check() const {
    choice.check("capture", chosen_options, "--st-res and --uv-res from the illumination curves");
    if (out.empty() && !choice.choosing()) throw UsageError("capture: -o I.exr is required");
    if (!room.given()) throw UsageError("capture: --room x0,y0,z0,x1,y1,z1 is required");
    if (precision != "f16" && precision != "f32")
      throw UsageError("--precision: '" + precision + "' is not f16 or f32 (capture stores radiance)");
    if (spp < 1 || spp > 1024) throw UsageError("--spp: " + std::to_string(spp) + " is not in [1, 1024]");
    const ls::Sphere s = sphere();
    room.check();
    room.check_contains(s, "the --bound sphere " + bound);
    (void)st();
    (void)uv();
  }
};

struct BakeArgs {
  SceneArgs scene;
  std::string slab = "auto", st_res = "16", uv_res = "64", code = "dir3", precision = "f16", part = "0/1", out;
  std::string channel = "G";
  std::string illumination;  ///< --code ray4: the captured illumination (lightslab capture) whose atlas the codes address
  unsigned threads = 0;
  bool quiet = false;
  double checkpoint = 0.0;  ///< seconds between checkpoints (0: none)
  bool resume = false;      ///< continue from <out>.checkpoint.exr
  /// Choosing --st-res, --uv-res, --precision and --code from the curves (bake --target-psnr ...).
  ChoiceArgs choice;
  /// --st-res, --uv-res, --precision and --code, which choosing sets: given by the user, they
  /// conflict with it (set by CommandLine; null in a BakeArgs of its own).
  std::array<const CLI::Option*, 4> chosen_options{};
  /// FieldInfo::extra entries the bake records (run_bake's choice.*).
  std::map<std::string, std::string> extra;

  bool coords() const { return code.rfind("texcoord:", 0) == 0; }
  glm::uvec2 st() const { return parse_resolution(st_res, "--st-res"); }
  glm::uvec2 uv() const { return parse_resolution(uv_res, "--uv-res"); }
  /// The colour channel whose IOR is baked: 0, 1 or 2.
  unsigned channel_index() const {
    if (channel == "R" || channel == "0") return 0;
    if (channel == "G" || channel == "1") return 1;
    if (channel == "B" || channel == "2") return 2;
    throw UsageError("--channel: '" + channel + "' is not R, G or B");
  }
  /// Every check that needs no file (the slab's shape is checked around a unit sphere).
  void check() const {
    choice.check("bake", chosen_options, "--st-res, --uv-res, --precision and --code from the curves");
    if (out.empty() && !choice.dry_run) throw UsageError("bake: -o F.exr is required");
    if (code != "dir3" && code != "reflection" && code != "surface" && code != "ray4" && !coords())
      throw UsageError("--code: '" + code + "' is not dir3, reflection, surface, texcoord:MAP or ray4");
    if (code == "surface" && precision != "f32" && precision != "f16")
      throw UsageError("--code surface: --precision f32 or f16 (a surface's distance has no fixed range for " +
                       precision + ")");
    if (code == "ray4" && illumination.empty())
      throw UsageError("--code ray4: needs --illumination I.exr (lightslab capture): the codes are rays in its slabs");
    if (code != "ray4" && !illumination.empty())
      throw UsageError("--illumination: only for --code ray4 (--code " + code + " stores no rays)");
    if (coords()) {
      const std::string map = code.substr(9);
      if (std::find(ls::env_param_names.begin(), ls::env_param_names.end(), map) == ls::env_param_names.end())
        throw UsageError("--code texcoord:MAP: '" + map + "' is not lat_long, sphere_map, parabolic, dual_paraboloid, "
                         "cube_map or octahedral");
    }
    if (precision != "f32" && precision != "f16" && precision != "unorm16" && precision != "unorm8")
      throw UsageError("--precision: '" + precision + "' is not f32, f16, unorm16 or unorm8");
    if (!std::isfinite(checkpoint) || checkpoint < 0.0)
      throw UsageError("--checkpoint: SECONDS must be a finite number >= 0 (0: no checkpoints)");
    (void)parse_part(part);
    (void)channel_index();
    scene.check();
    (void)make_slabs(slab, ls::Sphere{{0, 0, 0}, 1}, st(), uv());
  }
};

struct CameraArgs {
  std::string eye = "0,0,4", target = "0,0,0", up = "0,1,0", size = "512x512";
  float fov = 35.0f;
  void add_to(CLI::App* app) {
    app->add_option("--eye", eye, "camera position x,y,z (default 0,0,4)");
    app->add_option("--target", target, "point looked at (default 0,0,0)");
    app->add_option("--up", up, "up vector (default 0,1,0)");
    app->add_option("--fov", fov, "vertical field of view, degrees (default 35)");
    app->add_option("--size", size, "image size WxH (default 512x512)");
  }
  ls::PinholeCamera camera() const {
    auto v3 = [](const std::string& s, const char* what) {
      const auto v = parse_floats(s, what, 3, 3);
      return glm::vec3(v[0], v[1], v[2]);
    };
    const glm::uvec2 wh = parse_resolution(size, "--size");
    try {
      return ls::PinholeCamera(v3(eye, "--eye"), v3(target, "--target"), v3(up, "--up"), fov, wh.x, wh.y);
    } catch (const ls::Error& e) {  // eye at the target, up along the view, a bad field of view
      throw UsageError(std::string("camera: ") + e.what());
    }
  }
};

struct RenderArgs {
  std::vector<std::string> fields;
  std::string reflect, env, material = "refract", out, backend = "cpu";
  std::string illumination;  ///< covered_ray4 fields: the captured illumination they were baked against
  std::string surface;       ///< relighting: a surface field (bake --code surface), with highlight
  HighlightArgs highlight;
  CameraArgs cam;
  unsigned repeat = 0;
  float roughness = 0.0f;

  void check() const {
    check_roughness(roughness);
    // with --illumination, mirror and fresnel reflect the rays that leave --surface's first surfaces
    const bool reflects = material != "refract", surface_reflects = !illumination.empty() && reflects;
    if (!surface.empty() && !highlight.given() && !surface_reflects)
      throw UsageError("render: --surface S.exr relights with the lights of --highlight (give at least one), or, with "
                       "--illumination, reflects for --material mirror or fresnel");
    if (surface.empty() && highlight.given())
      throw UsageError("render: --highlight needs --surface S.exr (bake --code surface): the first surface it lights");
    if (highlight.given()) highlight.check();
    if (out.empty()) throw UsageError("render: -o OUT is required");
    if (env.empty() && illumination.empty())
      throw UsageError("render: --env MAP is required (or --illumination I.exr for a field baked with --code ray4)");
    if (fields.size() != 1 && fields.size() != 3)
      throw UsageError("render: give one geometry field, or three (R G B: one per channel of a dispersive object)");
    check_material(material);
    if (backend != "cpu" && backend != "gl") throw UsageError("--backend: '" + backend + "' is not cpu or gl");
    if (!illumination.empty()) {
      if (reflects && surface.empty())
        throw UsageError("--illumination: --material " + material + " needs --surface S.exr (bake --code surface, "
                         "the same slab): the first surface the reflected rays leave from");
      if (fields.size() != 1) throw UsageError("--illumination: renders one geometry field (no dispersion so far)");
      if (!reflect.empty())
        throw UsageError("--illumination: --reflect is not used (a reflection field holds directions; mirror and "
                         "fresnel reflect the rays of --surface)");
    }
    (void)cam.camera();
  }
};

struct CompressArgs {
  std::string input, out, codebook, block = "2", search = "auto", index_coding = "auto";
  int zstd_level = 12;  // VqSaveOptions{}.zstd_level
  std::uint64_t seed = ls::VqOptions{}.seed;
  unsigned iterations = ls::VqOptions{}.max_iterations, threads = 0;
  std::size_t training_blocks = 0, probes = ls::VqOptions{}.probes, verify = 0;
  bool quiet = false;

  /// The training options, every argument checked.
  ls::VqOptions options() const {
    ls::VqOptions opt;
    opt.codebook_size = parse_codebook(codebook);
    if (block != "2")
      throw UsageError("--block: '" + block + "': only 2 (blocks of 2x2x2x2 samples, the paper's) is supported");
    if (search == "auto") opt.search = ls::VqSearch::automatic;
    else if (search == "exhaustive") opt.search = ls::VqSearch::exhaustive;
    else if (search == "pruned") opt.search = ls::VqSearch::pruned;
    else throw UsageError("--search: '" + search + "' is not auto, exhaustive or pruned");
    if (iterations == 0) throw UsageError("--iterations: must be at least 1");
    if (probes == 0) throw UsageError("--probes: must be at least 1");
    if (out.empty()) throw UsageError("compress: -o F.vq.exr is required");
    opt.max_iterations = iterations;
    opt.training_blocks = training_blocks;
    opt.seed = seed;
    opt.probes = probes;
    opt.verify_blocks = verify;
    return opt;
  }
  /// --index-coding and --zstd-level, checked (run_compress turns them into VqSaveOptions).
  void check_index_coding() const {
    if (index_coding != "auto" && index_coding != "atlas" && index_coding != "zstd" && index_coding != "zstd-planes")
      throw UsageError("--index-coding: '" + index_coding + "' is not auto, atlas, zstd or zstd-planes");
    if (zstd_level < 1 || zstd_level > 22)
      throw UsageError("--zstd-level: " + std::to_string(zstd_level) + " is not in [1, 22]");
  }
  void check() const {
    (void)options();
    check_index_coding();
  }
};

struct ReferenceArgs {
  SceneArgs scene;
  RoomArgs room;  ///< --room: trace the object inside these surroundings (lightslab capture's)
  std::string env, material = "refract", out;
  CameraArgs cam;
  unsigned repeat = 0, spp = 1;
  float roughness = 0.0f;
  HighlightArgs highlight;

  void check() const {
    if (out.empty()) throw UsageError("reference: -o OUT is required");
    if (highlight.given()) highlight.check();
    if (env.empty() && !room.given())
      throw UsageError("reference: --env MAP is required (or --room x0,y0,z0,x1,y1,z1: the object in a room)");
    room.check_unused("reference");
    if (room.given()) {
      room.check();
    }
    if (spp < 1 || spp > 4096) throw UsageError("--spp: " + std::to_string(spp) + " is not in [1, 4096]");
    check_roughness(roughness);
    check_material(material);
    scene.check();
    (void)cam.camera();
  }
};

/// Every subcommand and its arguments. Non-copyable: the options point into it.
struct CommandLine {
  CaptureArgs capture;
  BakeArgs bake;
  SceneArgs trace;
  std::string query_file;
  std::string info_file;
  bool info_json = false;
  std::vector<std::string> merge_parts;
  std::string merge_out;
  CompressArgs compress_args;
  RenderArgs render;
  ReferenceArgs reference;
  std::string cmp_a, cmp_b;
  double cmp_peak = 1.0;
  CLI::App app{"lightslab: bake, trace, query, compress and inspect geometry light fields"};
  CLI::App *ca = nullptr, *cb = nullptr, *ct = nullptr, *cq = nullptr, *ci = nullptr, *cm = nullptr, *cz = nullptr, *cr = nullptr,
           *cf = nullptr, *cc = nullptr;

  CommandLine() {
    app.require_subcommand(1);

    ca = app.add_subcommand("capture",
                            "capture the illumination light field of a room around an object's bound (the six slabs "
                            "of a box around it): what bake --code ray4 codes rays in and render looks them up in; "
                            "--target-psnr chooses between the environment map and a light field's resolutions");
    ca->add_option("--bound", capture.bound,
                   "the object's bounding sphere cx,cy,cz,r: the free volume the lines are seen from (required)");
    capture.room.add_to(ca);
    ca->add_option("--env", capture.env,
                   "lat-long environment map seen through the open sides (default: a constant 0.5 sky)");
    capture.chosen_options[0] =
        ca->add_option("--st-res", capture.st_res, "(s,t) resolution of each slab, N or NxM (default 16)");
    capture.chosen_options[1] =
        ca->add_option("--uv-res", capture.uv_res, "(u,v) resolution of each slab, N or NxM (default 24)");
    capture.choice.add_to(
        ca,
        "choose the illumination for you from the measured curves' illumination rows (--curves): the environment "
        "map when its PSNR (8-bit, the frame against the reference traced in the room) is at least DB (then nothing "
        "is captured: bake --code dir3 and render with --env), else the cheapest measured --st-res and --uv-res of "
        "a light field that reaches it",
        "choose (as --target-psnr) within M MiB of memory per frame (the geometry field and the light field, as "
        "the curves measure); alone: the best PSNR within it",
        "the curves' scene to choose from, one with illumination rows (default: per configuration the worst of "
        "every such scene's means, the most demanding surroundings)",
        "print the choice and capture nothing (-o not needed)");
    ca->add_option("--spp", capture.spp,
                   "lines averaged per sample, spread over its cell (default 1; more: a box prefilter of fine textures)");
    ca->add_option("--precision", capture.precision, "f16 (default) or f32");
    ca->add_option("--threads", capture.threads, "threads (default: all)");
    ca->add_option("-o,--output", capture.out,
                   "output field of RGB radiance (.exr); choosing (--target-psnr, ...), needed only when the curves "
                   "choose a light field (the map captures nothing)");

    cb = app.add_subcommand("bake", "bake a geometry light field of a glass or mirror object");
    bake.scene.add_to(cb);
    cb->add_option("--slab", bake.slab,
                   "auto (default: +Z side, 35 degrees), box (six slabs), auto:AX,AY,AZ[,DEG], "
                   "view:EX,EY,EZ,HALF (the (s,t) plane a square of eye points of half-size HALF around E, the most "
                   "accurate for views from there), or planes:ST_Z,UV_Z,XMIN,YMIN,XMAX,YMAX");
    bake.chosen_options[0] = cb->add_option("--st-res", bake.st_res, "(s,t) resolution, N or NxM (default 16)");
    bake.chosen_options[1] = cb->add_option("--uv-res", bake.uv_res, "(u,v) resolution, N or NxM (default 64)");
    bake.chosen_options[2] = cb->add_option("--code", bake.code,
                   "stored code: dir3 (outgoing direction + coverage, default), reflection (first-surface mirror "
                   "direction + Fresnel reflectance + coverage), surface (the first surface's normal and distance + "
                   "coverage: what render --surface relights with), or texcoord:MAP (the outgoing direction's coordinates "
                   "in environment map MAP: lat_long, sphere_map, parabolic, dual_paraboloid, cube_map, octahedral; "
                   "pass 2 is then a plain texture read), or ray4 (the outgoing ray in the slabs of --illumination: "
                   "near-field surroundings, the paper's section 4.1)");
    bake.chosen_options[3] = cb->add_option("--precision", bake.precision, "f32, f16 (default), unorm16 or unorm8");
    bake.choice.add_to(
        cb,
        "choose --st-res, --uv-res, --precision and --code for you: the cheapest configuration whose PSNR (8-bit, "
        "against the direct reference) on the measured curves (--curves), measured or predicted from them, is at "
        "least DB",
        "choose (as --target-psnr) within M MiB of field memory (one slab, as the curves measure); alone: the best "
        "PSNR within it",
        "the curves' scene to choose from (default: the object's, the mesh file's stem or sphere, when the curves "
        "hold it; else the worst of every scene's means)",
        "print the choice and bake nothing (-o not needed)");
    cb->add_option("--illumination", bake.illumination,
                   "with --code ray4: the illumination light field (lightslab capture) whose slabs the outgoing rays "
                   "are coded in (plus a fallback band of directions for rays that leave through none of them)");
    cb->add_option("--channel", bake.channel,
                   "colour channel whose IOR is baked, R, G (default) or B: with --ior r,g,b (dispersion), bake one "
                   "field per channel");
    cb->add_option("--part", bake.part, "bake part i/n of the (s,t) grid (merge the parts with lightslab merge)");
    cb->add_option("--threads", bake.threads, "threads (default: all)");
    cb->add_flag("--quiet", bake.quiet, "no progress and no summary");
    cb->add_option("--checkpoint", bake.checkpoint,
                   "bake in chunks (up to 32, over the t rows of the part) and, after a chunk, when SECONDS have passed "
                   "since the last checkpoint, save the partial field to OUTPUT.checkpoint.exr; Ctrl-C saves it too; "
                   "removed when the bake completes (default 0: off)");
    cb->add_flag("--resume", bake.resume,
                 "continue the bake saved in OUTPUT.checkpoint.exr (refused unless every option that changes the "
                 "samples, and the mesh file, are the same)");
    cb->add_option("-o,--output", bake.out, "output field (.exr)");

    ct = app.add_subcommand("trace", "trace rays from standard input through an object, exactly");
    trace.add_to(ct);

    cq = app.add_subcommand("query", "look rays from standard input up in a baked field (quadrilinear)");
    cq->add_option("field", query_file,
                   "field file: dense, or VQ (from lightslab compress: covered_direction3 or covered_reflection, f16), "
                   "looked up in its compressed form")
        ->required();

    ci = app.add_subcommand("info", "print a field file's header");
    ci->add_option("field", info_file,
                   "field file, dense or VQ (then also its storage, block shape, index bits and each slab's codebook "
                   "size)")
        ->required();
    ci->add_flag("--json", info_json, "as JSON");

    cm = app.add_subcommand("merge", "join the parts of a split bake into one field");
    cm->add_option("parts", merge_parts, "part files")->required();
    cm->add_option("-o,--output", merge_out, "output field (.exr)")->required();

    cz = app.add_subcommand(
        "compress",
        "vector-quantize a dense field (the paper's section 5: 2x2x2x2 blocks, 16-bit indices) into a VQ file that "
        "info, query and render read directly; reads covered_direction3, covered_reflection and covered_texcoord2 "
        "fields (lightslab bake's codes) and converts f32, unorm16 and unorm8 samples to f16 first");
    cz->add_option("field", compress_args.input, "dense field file (.exr)")->required();
    cz->add_option("--codebook", compress_args.codebook,
                   "codewords per slab, 1 to 65536 (required; clamped to the slab's block count)");
    cz->add_option("--block", compress_args.block, "block side in samples: 2 (2x2x2x2 blocks, the only one supported)");
    cz->add_option("--seed", compress_args.seed, "seed of the training sample and of the seeding (default 24301)");
    cz->add_option("--iterations", compress_args.iterations,
                   "most Lloyd iterations (default 12; it stops earlier when the distortion falls by less than 0.1%)");
    cz->add_option("--training-blocks", compress_args.training_blocks,
                   "blocks to train on (default 0: all, up to max(262144, 4 x codebook))");
    cz->add_option("--search", compress_args.search,
                   "nearest-codeword search: auto (default: exhaustive up to 1024 codewords, else pruned), exhaustive, "
                   "or pruned (approximate: an inverted file of sqrt(codebook) cells, searched nearest first; see "
                   "--probes)");
    cz->add_option("--probes", compress_args.probes,
                   "the pruned search compares about P x sqrt(codebook) codewords per block (default 12)");
    cz->add_option("--verify", compress_args.verify,
                   "encode this many blocks both with the search used and exhaustively, and print both distortions");
    cz->add_option("--index-coding", compress_args.index_coding,
                   "how the file stores the index arrays: auto (default: the smaller zstd stream), zstd, "
                   "zstd-planes (zstd over byte planes) or atlas (an EXR image of 32-bit indices, ZIP)");
    cz->add_option("--zstd-level", compress_args.zstd_level, "zstd level, 1 to 22 (default 12)");
    cz->add_option("--threads", compress_args.threads, "threads (default: all)");
    cz->add_flag("--quiet", compress_args.quiet, "no progress and no summary");
    cz->add_option("-o,--output", compress_args.out, "output VQ field (.exr)");

    cr = app.add_subcommand("render", "render a baked field in an environment map, in two passes");
    cr->add_option("fields", render.fields,
                   "geometry field (covered_direction3, or covered_texcoord2 from bake --code texcoord:MAP: the "
                   "environment is then resampled into MAP), dense or VQ (lightslab compress: rendered from its "
                   "compressed form), or three dense fields R G B of a dispersive object (bake each with --channel)")
        ->required();
    cr->add_option("--reflect", render.reflect,
                   "reflection field (bake --code reflection), for mirror and fresnel: VQ when the geometry field is, "
                   "dense when it is dense");
    cr->add_option("--env", render.env,
                   "lat-long environment map (.exr, .hdr, ...); with --illumination: optional, the fallback for rays "
                   "that leave through none of its slabs (black without)");
    cr->add_option("--illumination", render.illumination,
                   "for a covered_ray4 field (bake --code ray4): the illumination light field it was baked against "
                   "(lightslab capture); mirror and fresnel reflect the rays leaving the first surfaces of --surface");
    cr->add_option("--material", render.material, "refract (default), mirror or fresnel");
    cr->add_option("--surface", render.surface,
                   "relight: the surface field (bake --code surface, the same slab) whose first surfaces the lights of "
                   "--highlight light (with --backend gl in its shaders, else on the CPU); with --illumination and "
                   "--material mirror or fresnel also where the reflected rays leave from (its IOR gives F)");
    render.highlight.add_to(cr, "needs --surface");
    cr->add_option("--roughness", render.roughness,
                   "glossy reflection: the reflection part (mirror, fresnel) reads the environment prefiltered with a "
                   "GGX lobe of this roughness in [0, 1] (default 0: a sharp mirror); with --illumination the light "
                   "field prefiltered alike (seconds for a large field)");
    render.cam.add_to(cr);
    cr->add_option("--repeat", render.repeat, "render N frames and print frame_ms, their median");
    cr->add_option("--backend", render.backend,
                   "cpu (default) or gl: OpenGL 4.5 on a headless EGL context (a GPU, else Mesa's llvmpipe); the same "
                   "flags and output (VQ fields rendered from their compressed form, dispersive three-field renders)");
    cr->add_option("-o,--output", render.out, "output image (.exr linear, .png sRGB)");

    cf = app.add_subcommand("reference", "ray trace the same view directly with Embree (the ground truth)");
    reference.scene.add_to(cf);
    reference.room.add_to(cf);
    cf->add_option("--env", reference.env,
                   "lat-long environment map; with --room: optional, the background seen through the open sides "
                   "(default: a constant 0.5 sky, as capture's)");
    cf->add_option("--material", reference.material, "refract (default), mirror or fresnel");
    reference.highlight.add_to(cf, "traced at the first hits (compare with render --surface ... --highlight)");
    cf->add_option("--roughness", reference.roughness,
                   "glossy reflection, as render --roughness (the same prefiltered map; with --room the lobe integrated "
                   "over the room at each first hit, 768 rays)");
    reference.cam.add_to(cf);
    cf->add_option("--spp", reference.spp,
                   "rays per pixel (default 1: through the pixel centre, as render looks up; N > 1: N points of a "
                   "stratified set in the pixel, averaged)");
    cf->add_option("--repeat", reference.repeat, "render N frames and print frame_ms, their median");
    cf->add_option("-o,--output", reference.out, "output image (.exr linear, .png sRGB)");

    cc = app.add_subcommand("compare", "error metrics of image A against reference B, one 'name value' per line");
    cc->add_option("a", cmp_a, "image")->required();
    cc->add_option("b", cmp_b, "reference image")->required();
    cc->add_option("--peak", cmp_peak, "peak for the linear PSNR (default 1)");
  }
  CommandLine(const CommandLine&) = delete;
  CommandLine& operator=(const CommandLine&) = delete;

  /// The checks of the chosen subcommand that need no file. @throws UsageError
  void check() const {
    if (*ca) capture.check();
    if (*cb) bake.check();
    if (*ct) trace.check();
    if (*cz) compress_args.check();
    if (*cr) render.check();
    if (*cf) reference.check();
  }
};

}  // namespace lightslab_tool
