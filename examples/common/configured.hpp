// SPDX-License-Identifier: MIT
// The shared body of the compile-time configured examples (examples/paper_parabolic, ...): each
// example is a configuration *type* that names the stored code, the environment map of pass 2,
// the shading model and the scene, and `run_configured<Config>(argc, argv)` does the rest: bakes
// the geometry field(s) the configuration needs, renders them with the two-pass renderer, renders
// the direct Embree reference of the same view through the same environment map, and prints the
// speed of both and the error of the light-field image against the reference.
//
// A configuration provides:
//   using code  = Covered<TexCoord2<T>> (coordinates in `map`, the paper's codes) or
//                 Covered<Direction3<T>> (directions);
//   using map   = the environment map parameterization (LatLong, Parabolic, Octahedral, ...);
//   using model = shading::Refract, Mirror or Fresnel;
//   static constexpr std::string_view name, summary;
//   static constexpr bool dispersive: one field per colour channel (PerChannel);
//   static void build(Scene&, const std::filesystem::path& data): the object, within the unit
//     sphere at the origin;
//   static PinholeCamera camera(std::uint32_t size);
//   static TwoPlane slab(const Sphere& bound, unsigned st, unsigned uv).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <lightslab/bake/bake.hpp>
#include <lightslab/bake/reference.hpp>
#include <lightslab/field/aliases.hpp>
#include <lightslab/io/environment.hpp>
#include <lightslab/io/image.hpp>
#include <lightslab/io/mesh.hpp>
#include <lightslab/param/env_params.hpp>
#include <lightslab/param/slab_fit.hpp>
#include <lightslab/render/env_resample.hpp>
#include <lightslab/render/metrics.hpp>
#include <lightslab/render/two_pass.hpp>

namespace lightslab::examples {

template <class C>
concept Configuration = requires(Scene& scene, const std::filesystem::path& data, const Sphere& bound) {
  typename C::code;
  typename C::map;
  typename C::model;
  { C::name } -> std::convertible_to<std::string_view>;
  { C::summary } -> std::convertible_to<std::string_view>;
  { C::dispersive } -> std::convertible_to<bool>;
  C::build(scene, data);
  { C::camera(1u) } -> std::same_as<PinholeCamera>;
  { C::slab(bound, 1u, 1u) } -> std::same_as<TwoPlane>;
} && shading::Model<typename C::model> && SampleType<typename C::code>;

/// Adds a mesh file to the scene, scaled and moved into the unit sphere at the origin.
inline void add_normalized(Scene& scene, TriangleMesh mesh, const Material& m) {
  if (!mesh.has_normals()) mesh.compute_vertex_normals();
  const Bounds3 b = mesh.bounds();
  const float s = 1.0f / b.radius();
  glm::mat4 t(s);
  t[3] = glm::vec4(-s * b.center(), 1.0f);
  scene.add(std::move(mesh), m, t);
}

/// The examples' view: 3.6 units from the object's centre on the +Z side (side = -1: the -Z
/// side, looking along +Z), 36 degrees, the eye between (s,t) samples of front_slab (at grid
/// position 23.25, 25.83 of 32 samples; 5.25, 5.83 of 8).
inline PinholeCamera front_camera(std::uint32_t n, float side = 1.0f) {
  return {{side * 0.15f, 0.2f, side * 3.6f}, {0, 0, 0}, {0, 1, 0}, 36.0f, n, n};
}
/// A view slab for front_camera: a square of eye points 0.6 wide around (0, 0, 3.6 side), the
/// (u,v) plane through the object (param/slab_fit.hpp).
inline TwoPlane front_slab(const Sphere& b, unsigned st, unsigned uv, float side = 1.0f) {
  return fit_view_slab(b, b.center + glm::vec3(0.0f, 0.0f, side * 3.6f), 0.3f, {st, st}, {uv, uv});
}

namespace detail {

template <class Code>
inline constexpr bool is_coordinate_code = false;
template <class T>
inline constexpr bool is_coordinate_code<Covered<TexCoord2<T>>> = true;

template <class Fn>
double median_ms(int repeats, Fn&& fn) {
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    const auto a = std::chrono::steady_clock::now();
    fn();
    t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

/// The lat-long source resampled into P at about the same texel count (LatLong: the source).
template <class P>
EnvironmentMap<P> environment_in(const EnvironmentMap<LatLong>& src, const Parallel& exec) {
  if constexpr (std::is_same_v<P, LatLong>)
    return src;
  else
    return resample(src, env_param_like<P>(src.param()), {}, exec);
}

}  // namespace detail

struct Options {
  bool small = false;
  std::filesystem::path data, env, out = ".";
  unsigned threads = 0;
  double min_psnr = 0.0;
};

inline Options parse_options(std::string_view name, int argc, char** argv, const std::filesystem::path& data) {
  Options o;
  o.data = data;
  o.env = data / "city.exr";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw Error(std::string(name) + ": " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--small") o.small = true;
    else if (a == "--env") o.env = value();
    else if (a == "--out") o.out = value();
    else if (a == "--threads") o.threads = static_cast<unsigned>(std::stoul(value()));
    else if (a == "--min-psnr") o.min_psnr = std::stod(value());
    else if (a == "--help" || a == "-h") {
      std::printf("usage: %s [--small] [--env FILE] [--out DIR] [--threads N] [--min-psnr DB]\n", std::string(name).c_str());
      std::exit(0);
    } else {
      throw Error(std::string(name) + ": unknown argument '" + a + "' (try --help)");
    }
  }
  return o;
}

/// Bakes, renders and measures configuration C. Returns the process exit status.
template <Configuration C>
int run_configured(int argc, char** argv, const std::filesystem::path& data) {
  using Code = typename C::code;
  using Map = typename C::map;
  using Model = typename C::model;
  using Field = LightField<Code, TwoPlane, Cpu<>>;
  using Env = EnvironmentMap<Map>;
  const std::string name(C::name);
  const Options o = parse_options(name, argc, argv, data);
  const unsigned st = o.small ? 8 : 32, uv = o.small ? 48 : 256, size = o.small ? 128 : 512;
  const int repeats = o.small ? 3 : 7;
  const Parallel exec{.threads = o.threads};

  Scene scene;
  C::build(scene, o.data);
  scene.commit();
  const Sphere bound{scene.bounds().center(), scene.bounds().radius()};
  const TwoPlane slab = C::slab(bound, st, uv);
  const auto t_env = std::chrono::steady_clock::now();
  const Env env = detail::environment_in<Map>(load_environment(o.env), exec);
  const double env_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_env).count();

  // Bake what the configuration needs: one field, or one per colour channel.
  const TraceOptions trace{.max_interactions = 8};
  BakeOptions bo;
  bo.exec = exec;
  std::vector<Field> fields;
  BakeStats stats;
  for (unsigned c = 0; c < (C::dispersive ? 3u : 1u); ++c) {
    TraceOptions t = trace;
    t.channel = C::dispersive ? c : 1u;
    const Tracer tracer(scene, t);
    auto baked = [&] {
      if constexpr (detail::is_coordinate_code<Code>)
        return bake(tracer, slab, bo, EnvCoordCode<typename sample_traits<Code>::scalar_type, Map>{env.param()});
      else
        return bake<Code>(tracer, slab, bo);
    }();
    stats += baked.stats;
    fields.push_back(std::move(baked.slabs[0]));
  }
  using Refl = LightField<Covered<Reflection<Half>>, TwoPlane, Cpu<>>;
  std::vector<Refl> refl;
  if constexpr (Model::needs_reflection) {
    const Tracer first(scene, {.max_interactions = 1});
    refl.push_back(std::move(bake<Covered<Reflection<Half>>>(first, slab, bo).slabs[0]));
  }
  std::size_t bytes = 0;
  for (const auto& f : fields) bytes += f.size_bytes();
  for (const auto& f : refl) bytes += f.size_bytes();

  const PinholeCamera camera = C::camera(size);
  RenderedFrame frame;
  double frame_ms = 0.0;
  auto measure = [&](auto& renderer) {
    frame_ms = detail::median_ms(repeats, [&] { renderer.render(camera, Model{}, exec); });
    frame = renderer.frame();
  };
  const Refl* refl_ptr = refl.empty() ? nullptr : &refl[0];
  if constexpr (C::dispersive) {
    TwoPassRenderer<PerChannel<Field>, Refl, Env> r(PerChannel<Field>{{&fields[0], &fields[1], &fields[2]}}, refl_ptr, env);
    measure(r);
  } else {
    TwoPassRenderer<Field, Refl, Env> r(fields[0], refl_ptr, env);
    measure(r);
  }

  // The direct reference: the same view, object and environment map, traced per pixel.
  const auto env_fn = [&](const glm::vec3& d) { return env.lookup(d).value; };
  ReferenceImage ref;
  const double ref_ms =
      detail::median_ms(o.small ? 1 : 3, [&] { ref = render_reference(scene, camera, env_fn, Model{}, trace, exec); });
  const ImageMetrics m = compare_images(frame.pixels, ref.pixels, size, size);

  std::filesystem::create_directories(o.out);
  const auto img = o.out / (name + ".png"), ref_img = o.out / (name + "-reference.png"),
             cmp_img = o.out / (name + "-compare.png");
  write_radiance(img, frame.pixels, size, size);
  write_radiance(ref_img, ref.pixels, size, size);
  write_image(cmp_img, side_by_side(frame.pixels, ref.pixels, size, size));

  std::printf("%s: %s\n", name.c_str(), std::string(C::summary).c_str());
  std::printf("  field %u x %u (s,t) x %u x %u (u,v)%s, %.1f MiB; bake %.2f s (%.2f M segments/s); map %s %u x %u "
              "(%.0f ms to prepare)\n",
              st, st, uv, uv, C::dispersive ? " x 3 channels" : "", double(bytes) / 1048576.0, stats.seconds,
              stats.segments_per_second() * 1e-6, std::string(env_param_name<Map>).c_str(), env.param().extents()[0],
              env.param().extents()[1], env_ms);
  std::printf("  %u x %u frame, %u threads: light field %.2f ms (pass 1 %.2f, pass 2 %.2f), direct trace %.2f ms, "
              "speed-up %.1fx\n",
              size, size, o.threads ? o.threads : hardware_threads(), frame_ms, frame.pass1_ms, frame.pass2_ms, ref_ms,
              ref_ms / frame_ms);
  std::printf("  error against the direct trace: PSNR %.2f dB (8-bit sRGB), %.2f dB (linear, peak %.3g), SSIM %.4f, "
              "max %.3f\n",
              m.psnr_8bit, m.psnr_linear, m.peak, m.ssim, m.max_error);
  if (frame.direction_blended)
    std::printf("  %zu pixels blended in direction space (a seam between their taps)\n", frame.direction_blended);
  std::printf("  wrote %s, %s, %s\n", img.string().c_str(), ref_img.string().c_str(), cmp_img.string().c_str());
  if (m.psnr_8bit < o.min_psnr) {
    std::fprintf(stderr, "%s: PSNR %.2f dB is below the required %.2f dB\n", name.c_str(), m.psnr_8bit, o.min_psnr);
    return 2;
  }
  return 0;
}

}  // namespace lightslab::examples
