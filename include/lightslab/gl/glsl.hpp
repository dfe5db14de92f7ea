// SPDX-License-Identifier: MIT
/// @file
/// GLSL 4.50 sources of the GL backend, generated per type from the same definitions the CPU
/// uses, so that the two backends compute the same thing:
///  - `sample_glsl<S>(name)`: `mat2x4 name_load(mat2x4 texel)` (the sample traits' load: signed
///    channels 2x - 1, premultiplied coverage; channel i is a[i / 4][i % 4], so up to 8 channels
///    in two texture planes) and `void name_decode(mat2x4 acc, out vec4 value, out float
///    coverage)` (the traits' decode: a direction renormalized or zero below the traits' zero
///    length, coverage divided back out);
///  - `env_encode_glsl<P>`, `env_decode_glsl<P>`: the environment parameterization's encode
///    (with its status) and decode; `env_lookup_glsl<P>`: the seam-correct bilinear lookup in
///    the padded tiles of gl/texture.hpp, with the CPU's tap arithmetic (backend/seam.hpp);
///  - `slab_glsl()`: the two-plane encode (TwoPlane::encode's classification: only rays that
///    cross both rectangles forwards are `ok`) and the exact 16-tap quadrilinear fetch with
///    the CPU's clamp-to-edge taps (backend/reconstruct.hpp: axis_tap).
/// Each environment parameterization's header documents its axes and seams; the encoders here
/// are line-for-line ports (in float where the CPU uses double: the sphere map's halfway vector).
#pragma once

#include <sstream>
#include <string>
#include <type_traits>

#include "../backend/seam.hpp"
#include "../param/cube_map.hpp"
#include "../param/dual_paraboloid.hpp"
#include "../param/lat_long.hpp"
#include "../param/octahedral.hpp"
#include "../param/parabolic.hpp"
#include "../param/slab_atlas.hpp"
#include "../param/sphere_map.hpp"
#include "../sample/covered.hpp"
#include "../sample/direction3.hpp"
#include "../sample/ray4.hpp"
#include "../sample/reflection.hpp"
#include "../sample/rgb.hpp"
#include "../sample/surface.hpp"
#include "../sample/texcoord2.hpp"

namespace lightslab::gl {

namespace detail {

template <class S>
struct sample_kind;  // 0 plain vector (RGB, coordinates), 1 direction, 2 reflection (direction + Fresnel)
template <StorageScalar T>
struct sample_kind<Rgb<T>> : std::integral_constant<int, 0> {};
template <StorageScalar T>
struct sample_kind<TexCoord2<T>> : std::integral_constant<int, 0> {};
template <StorageScalar T>
struct sample_kind<Ray4<T>> : std::integral_constant<int, 0> {};
template <StorageScalar T>
struct sample_kind<Direction3<T>> : std::integral_constant<int, 1> {};
template <StorageScalar T>
struct sample_kind<Reflection<T>> : std::integral_constant<int, 2> {};
template <StorageScalar T>
  requires(!scalar_traits<T>::normalized)
struct sample_kind<Surface<T>> : std::integral_constant<int, 2> {};  // a unit normal and a distance

template <class S>
struct covered_inner {
  using type = S;
  static constexpr bool covered = false;
};
template <class S>
struct covered_inner<Covered<S>> {
  using type = S;
  static constexpr bool covered = true;
};

inline std::string glsl_float(float x) {
  std::ostringstream s;
  s.precision(9);
  s << std::scientific << x;
  return s.str();
}

}  // namespace detail

/// A sample type the GLSL sources know: Rgb, TexCoord2, Ray4, Direction3, Reflection, Surface,
/// optionally Covered.
template <class S>
concept GlslSample = requires { detail::sample_kind<typename detail::covered_inner<S>::type>::value; } &&
                     sample_traits<S>::channels <= 8;

/// Texture planes a sample needs: one per 4 channels (a 5-channel Covered<Reflection> takes two).
template <class S>
inline constexpr int texel_planes = sample_traits<S>::channels > 4 ? 2 : 1;

template <GlslSample S>
std::string sample_glsl(const std::string& name) {
  using ci = detail::covered_inner<S>;
  using inner = typename ci::type;
  using it = sample_traits<inner>;
  constexpr std::size_t n = it::channels;  // channels of the inner sample
  constexpr bool sign = it::signed_channels;
  constexpr int kind = detail::sample_kind<inner>::value;
  // Accumulators are mat2x4: channel i is a[i / 4][i % 4] (up to 8 channels, two texture planes).
  auto ch = [](std::size_t i) { return "a[" + std::to_string(i / 4) + "][" + std::to_string(i % 4) + "]"; };
  std::ostringstream s;
  s << "mat2x4 " << name << "_load(mat2x4 a) {\n";
  if (sign)
    for (std::size_t i = 0; i < n; ++i) s << "  " << ch(i) << " = 2.0 * " << ch(i) << " - 1.0;\n";
  if constexpr (ci::covered)
    for (std::size_t i = 0; i < n; ++i) s << "  " << ch(i) << " *= " << ch(n) << ";\n";
  s << "  return a;\n}\n";
  s << "void " << name << "_decode(mat2x4 a, out vec4 value, out float coverage) {\n";
  if constexpr (ci::covered) {
    s << "  coverage = " << ch(n) << ";\n"
      << "  if (!(coverage > 0.0)) { value = vec4(0.0); coverage = 0.0; return; }\n"
      << "  float inv = 1.0 / coverage;\n";
    for (std::size_t i = 0; i < n; ++i) s << "  " << ch(i) << " *= inv;\n";
  } else {
    s << "  coverage = 1.0;\n";
  }
  s << "  value = vec4(0.0);\n";
  for (std::size_t i = 0; i < n && i < 4; ++i) s << "  value[" << i << "] = " << ch(i) << ";\n";
  if constexpr (kind != 0) {
    const float z = sample_traits<inner>::zero_length;
    s << "  float len2 = dot(value.xyz, value.xyz);\n"
      << "  value.xyz = (len2 > " << detail::glsl_float(z * z)
      << " && !isinf(len2)) ? value.xyz * (1.0 / sqrt(len2)) : vec3(0.0);\n";
  }
  s << "}\n";
  return s.str();
}

/// `mat2x4 <name>_fetch(sampler2DArray t0, sampler2DArray t1, Slab sl, ivec4 i)`: the stored
/// sample at grid index i = (u, v, s, t) of a dense field: texel (u, v) of layer
/// layer0 + s + ns t (the second plane read only for samples of more than 4 channels).
template <GlslSample S>
std::string fetch_glsl(const std::string& name) {
  std::ostringstream s;
  s << "mat2x4 " << name << "_fetch(sampler2DArray t0, sampler2DArray t1, Slab sl, ivec4 i) {\n"
    << "  ivec3 p = ivec3(i.xy, sl.layer0 + i.z + sl.ext.z * i.w);\n"
    << (texel_planes<S> == 2 ? "  return mat2x4(texelFetch(t0, p, 0), texelFetch(t1, p, 0));\n"
                             : "  return mat2x4(texelFetch(t0, p, 0), vec4(0.0));\n")
    << "}\n";
  return s.str();
}

/// The same for a vector-quantized field (backend/vq.hpp), decoded per tap with no decompressed
/// copy: the block's index from the index texture `<name>_idx` (unsigned, one texel per block,
/// layer vq_index0 + bs + Bs bt), then sample `parity` of that codeword from the parity tables
/// t0/t1 (table p of slab k is layer vq_table0 + p; entry j at texel (j % W, j / W)).
template <GlslSample S>
std::string fetch_vq_glsl(const std::string& name, int index_binding, int table_width) {
  std::ostringstream s;
  s << "layout(binding = " << index_binding << ") uniform usampler2DArray " << name << "_idx;\n"
    << "mat2x4 " << name << "_fetch(sampler2DArray t0, sampler2DArray t1, Slab sl, ivec4 i) {\n"
    << "  ivec4 b = i / sl.vq_block;\n"
    << "  ivec4 par = i - b * sl.vq_block;\n"
    << "  uint k = texelFetch(" << name << "_idx, ivec3(b.xy, sl.vq_index0 + b.z + sl.vq_blocks.z * b.w), 0).r;\n"
    << "  int p = par.x + sl.vq_block.x * (par.y + sl.vq_block.y * (par.z + sl.vq_block.z * par.w));\n"
    << "  ivec3 c = ivec3(int(k % " << table_width << "u), int(k / " << table_width << "u), sl.vq_table0 + p);\n"
    << (texel_planes<S> == 2 ? "  return mat2x4(texelFetch(t0, c, 0), texelFetch(t1, c, 0));\n"
                             : "  return mat2x4(texelFetch(t0, c, 0), vec4(0.0));\n")
    << "}\n";
  return s.str();
}

/// Common GLSL: unit_direction (detail/env_map.hpp) and clamp01.
inline std::string common_glsl() {
  return R"(
float clamp01(float x) { return x > 0.0 ? (x < 1.0 ? x : 1.0) : 0.0; }
bool unit_direction(vec3 d, out vec3 n) {
  n = vec3(0.0);
  if (any(isinf(d)) || any(isnan(d))) return false;
  float m = max(abs(d.x), max(abs(d.y), abs(d.z)));
  if (!(m > 0.0)) return false;
  vec3 s = d / m;
  n = s / sqrt(dot(s, s));
  return true;
}
float sgn1(float x) { return x >= 0.0 ? 1.0 : -1.0; }
)";
}

/// The environment parameterization's encode as `int <name>_encode(vec3 d, out vec2 c)`: 0 for an
/// invalid direction (no coordinates), 1 ok, 2 outside the map's domain (the parabolic map's lower
/// hemisphere: coordinates on the rim), the parameterization's QueryStatus.
template <class P>
std::string env_encode_glsl(const std::string& name) {
  std::ostringstream s;
  s << "int " << name << "_encode(vec3 d, out vec2 c) {\n  vec3 n; c = vec2(0.0); int status = 1;\n"
    << "  if (!unit_direction(d, n)) return 0;\n";
  if constexpr (std::is_same_v<P, LatLong>) {
    // GLSL leaves atan(0, 0) undefined: at the poles, atan2 of the signed zeros as the CPU's
    // (detail/atan2.hpp: +-0 for -z = +0, +-pi for -z = -0, the sign of x)
    s << R"(  float phi;
  if (n.x == 0.0 && n.z == 0.0) {
    float a = (floatBitsToUint(n.z) & 0x80000000u) == 0u ? 3.14159274 : 0.0;
    phi = (floatBitsToUint(n.x) & 0x80000000u) != 0u ? -a : a;
  } else {
    phi = atan(n.x, -n.z);
  }
  float theta = atan(sqrt(n.x * n.x + n.z * n.z), n.y);
  c = vec2(clamp01(0.5 + phi * 0.15915494309), clamp01(theta * 0.31830988618));
)";
  } else if constexpr (std::is_same_v<P, SphereMap>) {
    s << R"(  float hx, hy;
  if (n.z >= 0.0) {
    float k = 1.0 / sqrt(2.0 + 2.0 * n.z);
    hx = n.x * k; hy = n.y * k;
  } else {
    float r2 = n.x * n.x + n.y * n.y;
    if (!(r2 > 0.0)) { hx = 1.0; hy = 0.0; }
    else {
      float k2 = r2 / ((1.0 - n.z) * (1.0 - n.z));
      float sc = 1.0 / sqrt(r2 * (1.0 + k2));
      hx = n.x * sc; hy = n.y * sc;
    }
  }
  c = vec2(clamp01(0.5 + 0.5 * hx), clamp01(0.5 - 0.5 * hy));
)";
  } else if constexpr (std::is_same_v<P, Parabolic>) {
    s << R"(  vec2 p;
  if (n.z >= 0.0) p = n.xy / (1.0 + n.z);
  else {
    float m = max(abs(n.x), abs(n.y));
    if (!(m > 0.0)) p = vec2(1.0, 0.0);
    else { vec2 ab = n.xy / m; p = ab / sqrt(dot(ab, ab)); }
    status = 2;
  }
  c = vec2(clamp01(0.5 + 0.5 * p.x), clamp01(0.5 - 0.5 * p.y));
)";
  } else if constexpr (std::is_same_v<P, DualParaboloid>) {
    s << "  const float front_max_u = " << detail::glsl_float(0.5f - 0x1p-25f) << ";  // DualParaboloid's\n"
      << R"(  if (n.z >= 0.0) {
    vec2 p = n.xy / (1.0 + n.z);
    c = vec2(clamp(0.25 + 0.25 * p.x, 0.0, front_max_u), clamp(0.5 - 0.5 * p.y, 0.0, 1.0));
  } else {
    vec2 p = vec2(-n.x, n.y) / (1.0 - n.z);
    c = vec2(clamp(0.75 + 0.25 * p.x, 0.5, 1.0), clamp(0.5 - 0.5 * p.y, 0.0, 1.0));
  }
)";
  } else if constexpr (std::is_same_v<P, Octahedral>) {
    s << R"(  float l1 = abs(n.x) + abs(n.y) + abs(n.z);
  float px = n.x / l1, py = n.y / l1;
  if (n.z < 0.0) {
    float fx = (1.0 - abs(py)) * sgn1(px);
    py = (1.0 - abs(px)) * sgn1(py);
    px = fx;
  }
  c = vec2(clamp01(0.5 + 0.5 * px), clamp01(0.5 - 0.5 * py));
)";
  } else if constexpr (std::is_same_v<P, CubeMap>) {
    const auto& fr = lightslab::detail::cube::frames;
    auto v = [](const std::array<int, 3>& a) {
      std::ostringstream o;
      o << "vec3(" << a[0] << ".0, " << a[1] << ".0, " << a[2] << ".0)";
      return o.str();
    };
    s << "  const vec3 fs[6] = vec3[6](";
    for (int f = 0; f < 6; ++f) s << (f ? ", " : "") << v(fr[static_cast<std::size_t>(f)].s);
    s << ");\n  const vec3 ft[6] = vec3[6](";
    for (int f = 0; f < 6; ++f) s << (f ? ", " : "") << v(fr[static_cast<std::size_t>(f)].t);
    s << ");\n"
      << R"(  vec3 a = abs(n);
  int f; float ma;
  if (a.x >= a.y && a.x >= a.z) { f = n.x >= 0.0 ? 0 : 1; ma = a.x; }
  else if (a.y >= a.z) { f = n.y >= 0.0 ? 2 : 3; ma = a.y; }
  else { f = n.z >= 0.0 ? 4 : 5; ma = a.z; }
  float sc = dot(n, fs[f]) / ma, tc = dot(n, ft[f]) / ma;
  float s = clamp01(0.5 + 0.5 * sc), t = clamp01(0.5 + 0.5 * tc);
  float u = (float(f) + s) / 6.0;
  // keep u on its own face, as the CPU's encode does
  u = clamp(u, float(f) / 6.0, (float(f) + 1.0) / 6.0);
  if (f < 5 && floor(u * 6.0) > float(f)) u = uintBitsToFloat(floatBitsToUint(u) - 1u);
  c = vec2(u, t);
)";
  } else {
    static_assert(sizeof(P) == 0, "gl: no GLSL encoder for this environment parameterization");
  }
  s << "  return status;\n}\n";
  return s.str();
}

/// The environment parameterization's decode as `vec3 <name>_decode(vec2 c)` (a unit direction).
template <class P>
std::string env_decode_glsl(const std::string& name) {
  std::ostringstream s;
  s << "vec3 " << name << "_decode(vec2 c) {\n";
  if constexpr (std::is_same_v<P, LatLong>) {
    s << R"(  float u = (isinf(c.x) || isnan(c.x)) ? 0.0 : c.x;
  u -= floor(u);
  float phi = (u - 0.5) * 6.28318530718, theta = clamp01(c.y) * 3.14159265359;
  float st = sin(theta);
  return vec3(st * sin(phi), cos(theta), -st * cos(phi));
)";
  } else if constexpr (std::is_same_v<P, SphereMap>) {
    s << R"(  float hx = 2.0 * clamp01(c.x) - 1.0, hy = 1.0 - 2.0 * clamp01(c.y);
  float hz2 = 1.0 - hx * hx - hy * hy;
  if (!(hz2 > 0.0)) return vec3(0.0, 0.0, -1.0);
  float hz = sqrt(hz2);
  return vec3(2.0 * hz * hx, 2.0 * hz * hy, 2.0 * hz2 - 1.0);
)";
  } else if constexpr (std::is_same_v<P, Parabolic>) {
    s << R"(  vec2 p = vec2(2.0 * clamp01(c.x) - 1.0, 1.0 - 2.0 * clamp01(c.y));
  float s = dot(p, p);
  if (s > 1.0) { p /= sqrt(s); s = 1.0; }
  float k = 1.0 / (1.0 + s);
  return vec3(2.0 * p.x * k, 2.0 * p.y * k, (1.0 - s) * k);
)";
  } else if constexpr (std::is_same_v<P, DualParaboloid>) {
    s << R"(  float u = clamp(c.x, 0.0, 1.0);
  bool front = u < 0.5;
  vec2 p = vec2(4.0 * (u - (front ? 0.25 : 0.75)), 1.0 - 2.0 * clamp(c.y, 0.0, 1.0));
  float s = dot(p, p);
  if (s > 1.0) { p /= sqrt(s); s = 1.0; }
  float k = 1.0 / (1.0 + s);
  if (front) return vec3(2.0 * p.x * k, 2.0 * p.y * k, (1.0 - s) * k);
  return vec3(-2.0 * p.x * k, 2.0 * p.y * k, (s - 1.0) * k);
)";
  } else if constexpr (std::is_same_v<P, Octahedral>) {
    s << R"(  float px = 2.0 * clamp01(c.x) - 1.0, py = 1.0 - 2.0 * clamp01(c.y);
  float pz = 1.0 - abs(px) - abs(py);
  if (pz < 0.0) {
    float fx = (1.0 - abs(py)) * sgn1(px);
    py = (1.0 - abs(px)) * sgn1(py);
    px = fx;
  }
  vec3 q = vec3(px, py, pz);
  return q / sqrt(dot(q, q));
)";
  } else if constexpr (std::is_same_v<P, CubeMap>) {
    const auto& fr = lightslab::detail::cube::frames;
    auto v = [](const std::array<int, 3>& a) {
      std::ostringstream o;
      o << "vec3(" << a[0] << ".0, " << a[1] << ".0, " << a[2] << ".0)";
      return o.str();
    };
    for (const char* which : {"fa", "fs", "ft"}) {
      s << "  const vec3 " << which << "[6] = vec3[6](";
      for (int f = 0; f < 6; ++f) {
        const auto& F = fr[static_cast<std::size_t>(f)];
        s << (f ? ", " : "") << v(which[1] == 'a' ? F.a : which[1] == 's' ? F.s : F.t);
      }
      s << ");\n";
    }
    s << R"(  float u = clamp01(c.x);
  int f = min(int(floor(u * 6.0)), 5);
  float s = clamp01(u * 6.0 - float(f));
  float sc = 2.0 * s - 1.0, tc = 2.0 * clamp01(c.y) - 1.0;
  vec3 p = fa[f] + sc * fs[f] + tc * ft[f];
  return p / sqrt(1.0 + sc * sc + tc * tc);
)";
  } else {
    static_assert(sizeof(P) == 0, "gl: no GLSL decoder for this environment parameterization");
  }
  s << "}\n";
  return s.str();
}

namespace detail {
/// The blends' common start: `uniform float max_spread;`, the signature of <name>_blend, the
/// taps of g (i0, f, nx) and the accumulator acc; then the blend's own declarations.
inline std::string blend_head_glsl(const std::string& name) {
  return "uniform float max_spread;\nvoid " + name +
         "_blend(sampler2DArray t0, sampler2DArray t1, Slab sl, vec4 g, out vec4 value, out float cov) {\n"
         "  ivec4 i0; vec4 f; ivec4 nx;\n  slab_taps(sl, g, i0, f, nx);\n  mat2x4 acc = mat2x4(0.0);\n";
}
/// The loop over the 16 taps: tap weight w, its loaded sample a (premultiplied), acc and cov
/// summed; cov = 0 first. The blend's loop body follows (with `float cw = <coverage> * w;`).
inline std::string blend_tap_loop_glsl(const std::string& name) {
  return R"(  cov = 0.0;
  for (int corner = 0; corner < 16; ++corner) {
    ivec4 up = ivec4(corner & 1, (corner >> 1) & 1, (corner >> 2) & 1, (corner >> 3) & 1);
    vec4 wv = mix(1.0 - f, f, vec4(up));
    float w = wv.x * wv.y * wv.z * wv.w;
    ivec4 idx = i0 + up * nx;
    mat2x4 a = )" + name + "_load(" + name + R"(_fetch(t0, t1, sl, idx));
    acc += w * a;
)";
}
}  // namespace detail

/// `void <name>_blend(sampler2DArray tex, Slab sl, vec4 g, out vec4 value, out float cov)` for a
/// coordinate code (Covered<TexCoord2>): with BLEND_DIRECTIONS, the direction-space blend of
/// TwoPassRenderer::blend_pixel (every covered tap decoded to its direction, blended with the
/// taps' weights, encoded; the heaviest tap where the blend is not ok); with BLEND_DETECT, that
/// blend only where the covered taps' coordinates spread over more than `max_spread` in u or v
/// (SeamMask's criterion, on the same 16 samples), else the coordinates' interpolation. Needs
/// env_encode, env_decode and <name>_load.
inline std::string direction_blend_glsl(const std::string& name) {
  std::ostringstream s;
  s << detail::blend_head_glsl(name) << R"(  vec2 uv[16]; float tw[16]; int n = 0;
  vec2 lo = vec2(1e30), hi = vec2(-1e30);
)" << detail::blend_tap_loop_glsl(name)
    << R"(    float cw = a[0].z * w;
    cov += cw;
    if (a[0].z > 0.0) {
      vec2 c = a[0].xy / a[0].z;
      lo = min(lo, c); hi = max(hi, c);
      uv[n] = c; tw[n] = cw; ++n;
    }
  }
  value = vec4(0.0);
  if (!(cov > 0.0)) { cov = 0.0; return; }
#ifdef BLEND_DETECT
  if (!(hi.x - lo.x > max_spread || hi.y - lo.y > max_spread)) {
    )" << name << R"(_decode(acc, value, cov);
    return;
  }
#endif
  vec3 d = vec3(0.0);
  for (int j = 0; j < n; ++j) d += tw[j] * env_decode(uv[j]);
  vec2 c;
  if (env_encode(d, c) == 1) {
    value.xy = c;
  } else {
    int best = 0;
    for (int j = 1; j < n; ++j) if (tw[j] > tw[best]) best = j;
    value.xy = uv[best];
  }
}
)";
  return s.str();
}

/// Whether the environment's tiles are per cube face (seams anchored to the lookup's face).
template <class P>
inline constexpr bool env_faces = lightslab::detail::AnchoredSeams<P>;

/// `vec3 <name>_at(sampler2DArray tex, ivec2 size, vec2 c)`: the seam-aware bilinear lookup at
/// normalized coordinates c (SeamLinearSampler's arithmetic) in padded tiles; size = the map's
/// extents (the whole strip for a cube map).
template <class P>
std::string env_lookup_glsl(const std::string& name) {
  std::ostringstream s;
  s << "vec3 " << name << "_at(sampler2DArray tex, ivec2 size, vec2 c) {\n"
    << R"(  vec2 g = c * vec2(size) - 0.5;
  ivec2 i0; vec2 f;
  for (int k = 0; k < 2; ++k) {
    float x = g[k];
    float hi = float(size[k]);
    if (isnan(x)) x = 0.0;
    x = x > -1.0 ? x : -1.0;
    x = x < hi ? x : hi;
    float fl = floor(x);
    i0[k] = int(fl);
    f[k] = x - fl;
    if (i0[k] >= size[k]) { i0[k] = size[k] - 1; f[k] = 1.0; }
  }
  int layer = 0;
)";
  if constexpr (env_faces<P>) {
    s << R"(  // the face of the anchor (the texel nearest the position), as CubeMap::remap_tap
  float ax = floor(clamp(isnan(g.x) ? 0.0 : g.x, -1.0, float(size.x)) + 0.5);
  int anchor = clamp(int(ax), 0, size.x - 1);
  int n = size.y;
  layer = clamp(anchor / n, 0, 5);
  i0.x -= layer * n;
)";
  }
  s << R"(  ivec3 b = ivec3(i0 + 1, layer);
  vec3 t00 = texelFetch(tex, b, 0).rgb, t10 = texelFetch(tex, b + ivec3(1, 0, 0), 0).rgb;
  vec3 t01 = texelFetch(tex, b + ivec3(0, 1, 0), 0).rgb, t11 = texelFetch(tex, b + ivec3(1, 1, 0), 0).rgb;
  vec3 a = fma(vec3(f.x), t10, (1.0 - f.x) * t00);
  vec3 bb = fma(vec3(f.x), t11, (1.0 - f.x) * t01);
  return fma(vec3(f.y), bb, (1.0 - f.y) * a);
}
)";
  return s.str();
}

/// The slab struct and the two-plane encode.
inline std::string slab_glsl() {
  return R"(
struct Slab {
  vec3 origin, x, y, z;     // the frame
  float st_z, uv_z, dir_sign;
  vec2 st_min, uv_min, inv_st_size, inv_uv_size;
  vec2 st_size, uv_size;    // the rectangles' sizes (decode)
  vec4 grid_scale;          // (nu - 1, nv - 1, ns - 1, nt - 1), 0 where n == 1
  ivec4 ext;                // (nu, nv, ns, nt)
  int layer0;               // the array layer of sample (s, t) = (0, 0)
  ivec4 vq_block, vq_blocks; // VQ: block shape, blocks per dimension
  int vq_index0, vq_table0;  // VQ: first layer of this slab's index array, of its parity tables
};
// TwoPlane::encode's classification: 0 no coordinates (parallel, backward, invalid), 1 ok (the ray
// crosses both rectangles forwards), 2 outside (c unclamped: a lookup clamps it to the edge);
// c = the normalized coordinates (u, v, s, t).
int slab_encode_c(Slab sl, vec3 ro, vec3 rd, out vec4 c) {
  vec3 ol = ro - sl.origin;
  vec3 o = vec3(dot(ol, sl.x), dot(ol, sl.y), dot(ol, sl.z));
  vec3 d = vec3(dot(rd, sl.x), dot(rd, sl.y), dot(rd, sl.z));
  c = vec4(0.0);
  if (!(d.z * sl.dir_sign > 0.0)) return 0;
  float inv_dz = 1.0 / d.z;
  float ts = (sl.st_z - o.z) * inv_dz, tu = (sl.uv_z - o.z) * inv_dz;
  c = vec4((fma(tu, d.x, o.x) - sl.uv_min.x) * sl.inv_uv_size.x,
           (fma(tu, d.y, o.y) - sl.uv_min.y) * sl.inv_uv_size.y,
           (fma(ts, d.x, o.x) - sl.st_min.x) * sl.inv_st_size.x,
           (fma(ts, d.y, o.y) - sl.st_min.y) * sl.inv_st_size.y);
  const float tol = 1e-5;
  if (any(isnan(c)) || any(isinf(c))) { c = vec4(0.0); return 0; }
  if (any(lessThan(c, vec4(-tol))) || any(greaterThan(c, vec4(1.0 + tol)))) return 2;
  c = clamp(c, 0.0, 1.0);
  return 1;
}
// the same with g = to_grid(coordinates)
int slab_encode_status(Slab sl, vec3 ro, vec3 rd, out vec4 g) {
  vec4 c;
  int status = slab_encode_c(sl, ro, rd, c);
  g = c * sl.grid_scale;
  return status;
}
// TwoPlane::decode of coordinates in [0, 1]: the ray from the (s,t) point towards the (u,v) point.
void slab_decode(Slab sl, vec4 c, out vec3 o, out vec3 d) {
  vec3 ps = sl.origin + (sl.st_min.x + c.z * sl.st_size.x) * sl.x + (sl.st_min.y + c.w * sl.st_size.y) * sl.y +
            sl.st_z * sl.z;
  vec3 pu = sl.origin + (sl.uv_min.x + c.x * sl.uv_size.x) * sl.x + (sl.uv_min.y + c.y * sl.uv_size.y) * sl.y +
            sl.uv_z * sl.z;
  o = ps;
  d = normalize(pu - ps);
}
bool slab_encode(Slab sl, vec3 ro, vec3 rd, out vec4 g) { return slab_encode_status(sl, ro, rd, g) == 1; }
// The taps of a linear lookup at grid position g, per dimension (detail::axis_tap): lower index
// i0, upper weight f, step to the upper neighbour nx (0 where the grid has one sample).
void slab_taps(Slab sl, vec4 g, out ivec4 i0, out vec4 f, out ivec4 nx) {
  for (int k = 0; k < 4; ++k) {
    float top = float(sl.ext[k] - 1);
    int last = sl.ext[k] > 1 ? sl.ext[k] - 2 : 0;
    float x = g[k] > 0.0 ? g[k] : 0.0;
    x = x < top ? x : top;
    int i = min(int(x), last);
    i0[k] = i;
    f[k] = x - float(i);
    nx[k] = sl.ext[k] > 1 ? 1 : 0;
  }
}
)";
}

/// SlabAtlas (param/slab_atlas.hpp) in GLSL, over the uniforms `Slab atlas_slabs[MAX_SLABS]`,
/// `vec3 atlas_slabs_axis[MAX_SLABS]`, `int atlas_slabs_count` and `vec3 atlas_center`:
/// atlas_band, atlas_local, atlas_to, atlas_fallback (encode_fallback), atlas_encode (false for
/// an invalid ray) and atlas_decode, with the CPU's arithmetic. Needs slab_glsl() and
/// common_glsl(); defines oct_encode and oct_decode.
inline std::string atlas_glsl() {
  std::ostringstream s;
  s << env_encode_glsl<Octahedral>("oct") << env_decode_glsl<Octahedral>("oct") << "const float atlas_margin = "
    << detail::glsl_float(SlabAtlas::band_margin) << ";\n"
    << R"(uniform Slab atlas_slabs[MAX_SLABS];
uniform vec3 atlas_slabs_axis[MAX_SLABS];
uniform int atlas_slabs_count;
uniform vec3 atlas_center;
float atlas_bands() { return float(atlas_slabs_count + 1); }
int atlas_band(vec4 c) {
  float b = floor(c.z * atlas_bands());
  if (!(b > 0.0)) return 0;
  if (b >= float(atlas_slabs_count)) return atlas_slabs_count;
  return int(b);
}
vec4 atlas_local(vec4 c, int band) {
  float s = (c.z * atlas_bands() - float(band) - atlas_margin) / (1.0 - 2.0 * atlas_margin);
  return vec4(c.x, c.y, clamp01(s), c.w);
}
vec4 atlas_to(int k, vec4 c) {
  float s = clamp01(c.z);
  return vec4(c.x, c.y, (float(k) + atlas_margin + s * (1.0 - 2.0 * atlas_margin)) / atlas_bands(), c.w);
}
bool atlas_fallback(vec3 d, out vec4 c) {
  vec2 o;
  c = vec4(0.0);
  if (oct_encode(d, o) == 0) return false;
  c = vec4(o, (float(atlas_slabs_count) + 0.5) / atlas_bands(), 0.5);
  return true;
}
// the slab whose travel axis is closest to the ray among those that hold it, else the fallback band
bool atlas_encode(vec3 o, vec3 d, out vec4 c) {
  vec3 n;
  c = vec4(0.0);
  if (any(isnan(o)) || any(isinf(o)) || !unit_direction(d, n)) return false;
  int best = -1;
  float best_dot = -2.0;
  vec4 best_c = vec4(0.0);
  for (int k = 0; k < atlas_slabs_count; ++k) {
    float x = dot(atlas_slabs_axis[k], n);
    if (!(x > best_dot)) continue;
    vec4 lc;
    if (slab_encode_c(atlas_slabs[k], o, n, lc) != 1) continue;
    best = k;
    best_dot = x;
    best_c = lc;
  }
  if (best >= 0) { c = atlas_to(best, best_c); return true; }
  return atlas_fallback(n, c);
}
void atlas_decode(vec4 c, out vec3 o, out vec3 d) {
  int b = atlas_band(c);
  if (b < atlas_slabs_count) { slab_decode(atlas_slabs[b], atlas_local(c, b), o, d); return; }
  o = atlas_center;
  d = oct_decode(c.xy);
}
)";
  return s.str();
}

/// `void <name>_blend(sampler2DArray t0, sampler2DArray t1, Slab sl, vec4 g, out vec4 value, out
/// float cov)` for atlas Ray4 codes (Covered<Ray4>): with BLEND_DIRECTIONS, the ray-space blend of
/// TwoPassRenderer::blend_pixel (each covered tap decoded to its ray in the atlas, taken as its
/// point nearest the atlas's centre and its direction, blended with the taps' weights and encoded
/// anew; the heaviest tap where the blend has no direction); with BLEND_DETECT, that blend only
/// where the covered taps lie in different bands or, all in the fallback band, spread over more
/// than `max_spread` in u or v (SeamMask's atlas criterion on the same 16 samples), else the
/// codes' interpolation. Needs atlas_glsl() and <name>_load, <name>_fetch, <name>_decode.
inline std::string ray_blend_glsl(const std::string& name) {
  std::ostringstream s;
  s << detail::blend_head_glsl(name) << R"(  vec3 lo = vec3(1e30), hi = vec3(-1e30);
  vec3 P = vec3(0.0), D = vec3(0.0);
  vec4 heaviest = vec4(0.0);
  float best_w = -1.0;
)" << detail::blend_tap_loop_glsl(name)
    << R"(    float cw = a[1].x * w;
    cov += cw;
    if (!(a[1].x > 0.0)) continue;
    vec4 c = a[0] / a[1].x;
    int b = atlas_band(c);
    bool fb = b == atlas_slabs_count;
    vec3 key = vec3(float(b), fb ? c.x : 0.0, fb ? c.y : 0.0);
    lo = min(lo, key); hi = max(hi, key);
    vec3 o, d;
    atlas_decode(c, o, d);
    P += cw * (o + dot(atlas_center - o, d) * d);
    D += cw * d;
    if (cw > best_w) { best_w = cw; heaviest = c; }
  }
  value = vec4(0.0);
  if (!(cov > 0.0)) { cov = 0.0; return; }
#ifdef BLEND_DETECT
  if (!(hi.x - lo.x > 0.5 || hi.y - lo.y > max_spread || hi.z - lo.z > max_spread)) {
    )" << name << R"(_decode(acc, value, cov);
    return;
  }
#endif
  float wsum = best_w >= 0.0 ? length(D) : 0.0;
  vec4 e;
  value = (wsum > 1e-6 && atlas_encode(P / cov, D, e)) ? e : heaviest;
}
)";
  return s.str();
}

/// `mat2x4 <name>_quad(sampler2DArray t0, sampler2DArray t1, Slab sl, vec4 g)`: the 16-tap
/// quadrilinear reconstruction of loaded samples (premultiplied accumulators), taps and lerps as
/// LinearSampler's. Needs <name>_load and <name>_fetch.
inline std::string quad_glsl(const std::string& name) {
  std::ostringstream s;
  s << "mat2x4 " << name << "_quad(sampler2DArray t0, sampler2DArray t1, Slab sl, vec4 g) {\n"
    << R"(  ivec4 i0; vec4 f; ivec4 nx;
  slab_taps(sl, g, i0, f, nx);
  // nested lerps in u, v, s, t, as the CPU's LinearSampler: fma(f, b, (1 - f) * a)
  mat2x4 lt[2];
  for (int dt = 0; dt < 2; ++dt) {
    mat2x4 ls[2];
    for (int ds = 0; ds < 2; ++ds) {
      mat2x4 lv[2];
      for (int dv = 0; dv < 2; ++dv) {
        int v = i0.y + dv * nx.y;
        ivec4 ia = ivec4(i0.x, v, i0.z + ds * nx.z, i0.w + dt * nx.w);
        mat2x4 a = )" << name << R"(_load()" << name << R"(_fetch(t0, t1, sl, ia));
        mat2x4 b = )" << name << R"(_load()" << name << R"(_fetch(t0, t1, sl, ia + ivec4(nx.x, 0, 0, 0)));
        lv[dv] = f.x * b + (1.0 - f.x) * a;
      }
      ls[ds] = f.y * lv[1] + (1.0 - f.y) * lv[0];
    }
    lt[dt] = f.z * ls[1] + (1.0 - f.z) * ls[0];
  }
  return f.w * lt[1] + (1.0 - f.w) * lt[0];
}
)";
  return s.str();
}

/// local_highlight (render/relight.hpp) in GLSL, over the uniforms `int hl_count`, `int
/// hl_kind[MAX_LIGHTS]` (0 directional, 1 point), `vec3 hl_vector[MAX_LIGHTS]`, `vec3
/// hl_power[MAX_LIGHTS]`, `int hl_lobe` (0 Phong, 1 GGX), `float hl_param` (exponent or alpha)
/// and `float hl_f0` (Schlick's F0): `vec3 highlight(vec3 p, vec3 n, vec3 v)`, the same formulas
/// (pow of a non-positive base as std::pow gives it: 1 for exponent 0, else 0).
inline std::string highlight_glsl() {
  return R"(
uniform int hl_count, hl_lobe;
uniform int hl_kind[MAX_LIGHTS];
uniform vec3 hl_vector[MAX_LIGHTS], hl_power[MAX_LIGHTS];
uniform float hl_param, hl_f0;
float hl_pow(float x, float y) { return x > 0.0 ? pow(x, y) : (y == 0.0 ? 1.0 : 0.0); }
vec3 highlight(vec3 p, vec3 n, vec3 v) {
  const float pi = 3.14159265358979;
  float nv = dot(n, v);
  if (!(nv > 0.0)) return vec3(0.0);
  vec3 sum = vec3(0.0);
  for (int i = 0; i < hl_count; ++i) {
    vec3 l, E;
    if (hl_kind[i] == 0) {
      l = hl_vector[i];
      E = hl_power[i];
    } else {
      vec3 to = hl_vector[i] - p;
      float r2 = dot(to, to);
      if (!(r2 > 0.0)) continue;
      l = to / sqrt(r2);
      E = hl_power[i] / r2;
    }
    float nl = dot(n, l);
    if (!(nl > 0.0)) continue;
    vec3 hv = v + l;
    float hlen = length(hv);
    if (!(hlen > 0.0)) continue;
    vec3 h = hv / hlen;
    float vh = clamp(dot(v, h), 0.0, 1.0);
    float F = hl_f0 + (1.0 - hl_f0) * hl_pow(1.0 - vh, 5.0);
    float f_nl;
    if (hl_lobe == 0) {
      vec3 r = 2.0 * nl * n - l;
      float rv = max(0.0, dot(r, v));
      f_nl = F * (hl_param + 2.0) / (2.0 * pi) * hl_pow(rv, hl_param) * nl;
    } else {
      float a2 = hl_param * hl_param, nh = max(0.0, dot(n, h));
      float dd = nh * nh * (a2 - 1.0) + 1.0;
      float D = a2 / (pi * dd * dd);
      float gv = 1.0 / (nv + sqrt(a2 + (1.0 - a2) * nv * nv)), gl = 1.0 / (nl + sqrt(a2 + (1.0 - a2) * nl * nl));
      f_nl = D * F * gv * gl * nl;
    }
    sum += f_nl * E;
  }
  return sum;
}
)";
}

/// A surface field's first surface along the camera ray (relight's lookup; after slab_glsl and
/// the "surf" sample's sample_glsl, fetch_glsl and quad_glsl), its textures at units `unit` and
/// `unit2`, its slabs in the uniforms `Slab surf_slabs[MAX_SLABS]`, `vec3
/// surf_slabs_axis[MAX_SLABS]`, `int surf_slabs_count`: `bool surface_at(vec3 d, out vec3 p, out
/// vec3 n, out float cov)`, the slab SlabSet::select picks for the ray from cam_eye along d, the
/// interpolated normal and coverage, and the point at the interpolated distance along the ray's
/// line (detail::surface_point's point to rounding: here through the encoded coordinates); false
/// where the ray misses the slab or no tap was covered.
inline std::string surface_glsl(int unit, int unit2) {
  return "layout(binding = " + std::to_string(unit) + ") uniform sampler2DArray surf_tex;\nlayout(binding = " +
         std::to_string(unit2) + ") uniform sampler2DArray surf_tex2;\n" + R"(
uniform Slab surf_slabs[MAX_SLABS];
uniform vec3 surf_slabs_axis[MAX_SLABS];
uniform int surf_slabs_count;
bool surface_at(vec3 d, out vec3 p, out vec3 n, out float cov) {
  p = vec3(0.0);
  n = vec3(0.0);
  cov = 0.0;
  int k = 0; float best = -2.0;
  for (int i = 0; i < surf_slabs_count; ++i) { float x = dot(surf_slabs_axis[i], d); if (x > best) { best = x; k = i; } }
  vec4 c;
  if (slab_encode_c(surf_slabs[k], cam_eye, d, c) != 1) return false;
  vec4 value;
  surf_decode(surf_quad(surf_tex, surf_tex2, surf_slabs[k], c * surf_slabs[k].grid_scale), value, cov);
  if (!(cov > 0.0) || value.xyz == vec3(0.0)) return false;
  vec3 lo, ld;
  slab_decode(surf_slabs[k], c, lo, ld);
  p = lo + value.w * ld;
  n = value.xyz;
  return true;
}
)";
}

/// fresnel_dielectric (render/shading.hpp) in GLSL: `float fresnel_dielectric(float cos_i, float
/// n1, float n2)`, the unpolarized reflectance from index n1 into n2; 1 past the critical angle.
inline std::string fresnel_glsl() {
  return R"(
float fresnel_dielectric(float cos_i, float n1, float n2) {
  cos_i = clamp(cos_i, 0.0, 1.0);
  float eta = n1 / n2, k = 1.0 - cos_i * cos_i;
  float sin2_t = eta * eta * (k > 0.0 ? k : 0.0);
  if (sin2_t >= 1.0) return 1.0;
  float cos_t = sqrt(1.0 - sin2_t);
  float rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
  float rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
  return 0.5 * (rs * rs + rp * rp);
}
)";
}

}  // namespace lightslab::gl
