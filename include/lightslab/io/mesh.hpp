// SPDX-License-Identifier: MIT
/// @file
/// Loading triangle meshes from Wavefront OBJ (tinyobjloader) and glTF 2.0 `.gltf`/`.glb`
/// (tinygltf, with KHR_draco_mesh_compression decoded by libdraco where this build has it);
/// target lightslab::mesh.
///
/// Every loader returns one merged, validated `TriangleMesh` named after the file's stem, and throws
/// `lightslab::Error` naming the file and the fault for anything it cannot read: a missing file, a
/// parse error (with the loader's message), an index out of range, a non-finite vertex, an accessor
/// that reaches past its buffer, an unsupported primitive mode, no triangles at all. Sizes and offsets
/// from the file are checked before anything is read.
///
/// - OBJ: polygons are triangulated (ear clipping in the polygon's plane, keeping its winding).
///   When every face corner has a normal, a vertex is a distinct (position, normal) pair, in order
///   of first use; otherwise normals are left empty and vertex i is the file's i-th `v` line.
/// - glTF: the default scene (else scene 0, else every root node) is walked with the node
///   transforms (matrix or TRS) applied; every primitive of mode TRIANGLES, TRIANGLE_STRIP or
///   TRIANGLE_FAN is taken (points and lines are skipped), with POSITION, NORMAL when present, and
///   indices of any integer type (or none). Sparse accessors and KHR_mesh_quantization are
///   supported; a file that requires another extension changing geometry (say EXT_meshopt_compression)
///   is refused. When only some primitives have normals, the others get area-weighted vertex normals.
/// - Normals are returned with unit length (a zero normal is replaced by the geometric one).
///
/// A Draco-compressed file needs a build in which CMake found libdraco (it then defines
/// LIGHTSLAB_HAVE_DRACO=1 on lightslab::mesh); without it, loading one throws an Error that says so.
///
/// @code
///   lightslab::TriangleMesh bunny = lightslab::load_mesh("examples/data/bunny.glb");
/// @endcode
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <tiny_gltf.h>
#include <tiny_obj_loader.h>
#if defined(LIGHTSLAB_HAVE_DRACO) && LIGHTSLAB_HAVE_DRACO
#include <draco/compression/decode.h>
#include <draco/core/decoder_buffer.h>
#include <draco/mesh/mesh.h>
#endif

#include "../core/error.hpp"
#include "../core/mesh.hpp"

namespace lightslab {

/// True when this build decodes KHR_draco_mesh_compression.
inline constexpr bool mesh_io_has_draco =
#if defined(LIGHTSLAB_HAVE_DRACO) && LIGHTSLAB_HAVE_DRACO
    true;
#else
    false;
#endif

namespace detail::mesh_io {

[[noreturn]] inline void fail(const char* who, const std::filesystem::path& p, const std::string& why) {
  throw Error(std::string("lightslab::") + who + ": " + p.string() + ": " + why);
}

inline std::string lower_extension(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  for (char& c : e) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  return e;
}

inline std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ' || s.back() == '.')) s.pop_back();
  std::size_t b = 0;
  while (b < s.size() && (s[b] == '\n' || s[b] == ' ')) ++b;
  return s.substr(b);
}

inline void require_regular_file(const char* who, const std::filesystem::path& p) {
  std::error_code ec;
  const auto st = std::filesystem::status(p, ec);
  if (!std::filesystem::exists(st)) fail(who, p, "file does not exist");
  if (!std::filesystem::is_regular_file(st)) fail(who, p, "not a regular file");
}

inline std::vector<unsigned char> read_bytes(const char* who, const std::filesystem::path& p) {
  require_regular_file(who, p);
  std::ifstream in(p, std::ios::binary);
  if (!in) fail(who, p, "cannot open the file");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) fail(who, p, "cannot read the file");
  if (static_cast<std::uint64_t>(size) > std::numeric_limits<unsigned int>::max())
    fail(who, p, "file is larger than 4 GiB");
  std::vector<unsigned char> bytes(static_cast<std::size_t>(size));
  in.seekg(0, std::ios::beg);
  if (!bytes.empty() && !in.read(reinterpret_cast<char*>(bytes.data()), size)) fail(who, p, "cannot read the file");
  return bytes;
}

/// Makes every normal unit length (zero ones become the area-weighted geometric normal, or +z on
/// degenerate geometry), then validates the mesh; errors name the file.
inline void finish(const char* who, const std::filesystem::path& p, TriangleMesh& m) {
  if (m.triangles.empty()) fail(who, p, "no triangles");
  if (m.positions.size() > std::numeric_limits<std::uint32_t>::max()) fail(who, p, "more than 2^32 vertices");
  bool have_zero = false;
  for (std::size_t i = 0; i < m.normals.size(); ++i) {
    glm::vec3& n = m.normals[i];
    if (!(std::isfinite(n.x) && std::isfinite(n.y) && std::isfinite(n.z)))
      fail(who, p, "normal of vertex " + std::to_string(i) + " is not finite");
    const float len = glm::length(n);
    if (len > 0.0f && std::isfinite(len)) n /= len;
    else have_zero = true;
  }
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    const glm::vec3& q = m.positions[i];
    if (!(std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z)))
      fail(who, p, "vertex " + std::to_string(i) + " is not finite");
  }
  for (std::size_t i = 0; i < m.triangles.size(); ++i)
    for (auto v : m.triangles[i])
      if (v >= m.positions.size())
        fail(who, p, "triangle " + std::to_string(i) + " refers to vertex " + std::to_string(v) + " of " +
                         std::to_string(m.positions.size()));
  if (have_zero) {
    std::vector<glm::vec3> geometric(m.positions.size(), glm::vec3(0.0f));
    for (const auto& t : m.triangles) {
      const glm::vec3 g = glm::cross(m.positions[t[1]] - m.positions[t[0]], m.positions[t[2]] - m.positions[t[0]]);
      for (auto v : t) geometric[v] += g;
    }
    for (std::size_t i = 0; i < m.normals.size(); ++i) {
      glm::vec3& n = m.normals[i];
      const float len = glm::length(n);
      if (len > 0.0f && std::isfinite(len)) continue;
      const float gl = glm::length(geometric[i]);
      n = gl > 0.0f && std::isfinite(gl) ? geometric[i] / gl : glm::vec3(0.0f, 0.0f, 1.0f);
    }
  }
  try {
    m.validate();
  } catch (const Error& e) {
    fail(who, p, e.what());
  }
}

// ---------------------------------------------------------------------------------------------
// OBJ

/// Triangulates a polygon given by its corners in order, appending triples of corner numbers with
/// the polygon's winding. Ear clipping in the plane of the Newell normal; where no ear is left
/// (a self-intersecting or degenerate polygon), a fan over the remaining corners.
inline void triangulate_polygon(const std::vector<glm::vec3>& pts, std::vector<std::array<std::uint32_t, 3>>& out) {
  const auto n = static_cast<std::uint32_t>(pts.size());
  if (n < 3) return;
  if (n == 3) {
    out.push_back({0, 1, 2});
    return;
  }
  glm::dvec3 normal(0.0);
  for (std::uint32_t i = 0; i < n; ++i) {
    const glm::dvec3 a(pts[i]), b(pts[(i + 1) % n]);
    normal += glm::dvec3((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
  }
  std::vector<std::uint32_t> left(n);
  for (std::uint32_t i = 0; i < n; ++i) left[i] = i;
  auto fan = [&] {
    for (std::size_t k = 1; k + 1 < left.size(); ++k) out.push_back({left[0], left[k], left[k + 1]});
  };
  const double len = glm::length(normal);
  if (!(len > 0.0) || !std::isfinite(len)) return fan();
  normal /= len;
  glm::dvec3 u = std::abs(normal.x) > 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
  u = glm::normalize(u - glm::dot(u, normal) * normal);
  const glm::dvec3 v = glm::cross(normal, u);  // (u, v, normal) right-handed: the winding is counter-clockwise in 2D
  std::vector<glm::dvec2> q(n);
  for (std::uint32_t i = 0; i < n; ++i) q[i] = {glm::dot(glm::dvec3(pts[i]), u), glm::dot(glm::dvec3(pts[i]), v)};
  auto orient = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    return (q[b].x - q[a].x) * (q[c].y - q[a].y) - (q[b].y - q[a].y) * (q[c].x - q[a].x);
  };
  while (left.size() > 3) {
    const std::size_t m = left.size();
    bool clipped = false;
    for (std::size_t k = 0; k < m && !clipped; ++k) {
      const std::uint32_t a = left[(k + m - 1) % m], b = left[k], c = left[(k + 1) % m];
      if (!(orient(a, b, c) > 0.0)) continue;  // reflex or flat corner
      bool blocked = false;
      for (std::uint32_t j : left) {
        if (j == a || j == b || j == c || q[j] == q[a] || q[j] == q[b] || q[j] == q[c]) continue;
        if (orient(a, b, j) >= 0.0 && orient(b, c, j) >= 0.0 && orient(c, a, j) >= 0.0) {
          blocked = true;
          break;
        }
      }
      if (blocked) continue;
      out.push_back({a, b, c});
      left.erase(left.begin() + static_cast<std::ptrdiff_t>(k));
      clipped = true;
    }
    if (!clipped) return fan();
  }
  out.push_back({left[0], left[1], left[2]});
}

// ---------------------------------------------------------------------------------------------
// glTF

/// A just-enough JSON scanner, used before tinygltf sees the text: tinygltf 2.7 refuses a primitive
/// whose `indices` accessor has no bufferView, which is how every Draco-compressed primitive is
/// written. The scanner finds the `"indices"` key of each primitive with KHR_draco_mesh_compression
/// and renames it in place (same length, so GLB chunk sizes hold) to a key tinygltf ignores.
class JsonScanner {
 public:
  JsonScanner(const char* s, std::size_t n) : s_(s), n_(n) {
    if (n_ >= 3 && static_cast<unsigned char>(s_[0]) == 0xEF && static_cast<unsigned char>(s_[1]) == 0xBB &&
        static_cast<unsigned char>(s_[2]) == 0xBF)
      i_ = 3;
  }
  bool string(std::size_t& begin, std::size_t& end) {
    ws();
    if (i_ >= n_ || s_[i_] != '"') return false;
    begin = ++i_;
    while (i_ < n_ && s_[i_] != '"') i_ += s_[i_] == '\\' ? 2 : 1;
    if (i_ >= n_) return false;
    end = i_++;
    return true;
  }
  bool integer(long long& out) {
    ws();
    const std::size_t b = i_;
    if (!skip(0)) return false;
    const std::string_view text(s_ + b, i_ - b);
    if (text.empty() || text.size() > 18 || text.find_first_not_of("0123456789") != std::string_view::npos) {
      out = -1;
      return true;
    }
    out = 0;
    for (char c : text) out = out * 10 + (c - '0');
    return true;
  }
  /// Calls member(key) for each member; member must consume the value.
  template <class F>
  bool object(int depth, F&& member) {
    if (depth > 64 || !lit('{')) return false;
    ws();
    if (i_ < n_ && s_[i_] == '}') {
      ++i_;
      return true;
    }
    for (;;) {
      std::size_t kb = 0, ke = 0;
      if (!string(kb, ke) || !lit(':')) return false;
      if (!member(std::string_view(s_ + kb, ke - kb), kb)) return false;
      if (lit(',')) continue;
      return lit('}');
    }
  }
  /// Calls element() for each element; element must consume the value.
  template <class F>
  bool array(int depth, F&& element) {
    if (depth > 64 || !lit('[')) return false;
    ws();
    if (i_ < n_ && s_[i_] == ']') {
      ++i_;
      return true;
    }
    for (;;) {
      if (!element()) return false;
      if (lit(',')) continue;
      return lit(']');
    }
  }
  bool skip(int depth) {
    ws();
    if (i_ >= n_ || depth > 64) return false;
    const char c = s_[i_];
    if (c == '{') return object(depth + 1, [&](std::string_view, std::size_t) { return skip(depth + 1); });
    if (c == '[') return array(depth + 1, [&] { return skip(depth + 1); });
    if (c == '"') {
      std::size_t b = 0, e = 0;
      return string(b, e);
    }
    const std::size_t b = i_;
    while (i_ < n_ && std::strchr(",]} \t\r\n:{[\"", s_[i_]) == nullptr) ++i_;
    return i_ > b;
  }

 private:
  void ws() {
    while (i_ < n_ && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) ++i_;
  }
  bool lit(char c) {
    ws();
    if (i_ >= n_ || s_[i_] != c) return false;
    ++i_;
    return true;
  }
  const char* s_;
  std::size_t n_;
  std::size_t i_ = 0;
};

inline constexpr const char* draco_extension = "KHR_draco_mesh_compression";

/// (mesh, primitive) -> the primitive's original `indices` accessor, for the primitives whose key
/// hide_draco_indices renamed.
using HiddenIndices = std::map<std::pair<std::size_t, std::size_t>, long long>;

inline HiddenIndices hide_draco_indices(char* json, std::size_t n) {
  HiddenIndices hidden;
  if (std::string_view(json, n).find(draco_extension) == std::string_view::npos) return hidden;
  std::vector<std::size_t> renames;
  JsonScanner js(json, n);
  const bool ok = js.object(0, [&](std::string_view key, std::size_t) {
    if (key != "meshes") return js.skip(1);
    std::size_t mesh = 0;
    return js.array(1, [&] {
      const bool mesh_ok = js.object(2, [&](std::string_view mkey, std::size_t) {
        if (mkey != "primitives") return js.skip(3);
        std::size_t prim = 0;
        return js.array(3, [&] {
          bool draco = false;
          std::size_t indices_key = 0;
          long long indices = -1;
          const bool prim_ok = js.object(4, [&](std::string_view pkey, std::size_t key_begin) {
            if (pkey == "indices") {
              indices_key = key_begin;
              return js.integer(indices);
            }
            if (pkey != "extensions") return js.skip(5);
            return js.object(5, [&](std::string_view ekey, std::size_t) {
              draco = draco || ekey == draco_extension;
              return js.skip(6);
            });
          });
          if (prim_ok && draco && indices_key != 0) {
            renames.push_back(indices_key);
            hidden[{mesh, prim}] = indices;
          }
          ++prim;
          return prim_ok;
        });
      });
      ++mesh;
      return mesh_ok;
    });
  });
  if (!ok) return {};  // malformed: tinygltf will say where
  for (std::size_t k : renames) json[k] = '_';
  return hidden;
}

/// Required extensions that change nothing load_gltf reads (materials, textures, lights), or that
/// it handles anyway (KHR_mesh_quantization: integer and normalized attributes).
inline bool geometry_neutral_extension(std::string_view e) {
  for (std::string_view prefix : {"KHR_materials_", "KHR_texture_", "EXT_texture_", "KHR_lights_", "EXT_lights_"})
    if (e.substr(0, prefix.size()) == prefix) return true;
  return e == "KHR_mesh_quantization" || e == "KHR_xmp_json_ld" || e == "MSFT_texture_dds";
}

inline bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                       void*) {
  return true;  // meshes only: images are neither decoded nor needed
}

/// Reads one glTF file's accessors with every size and offset checked against its buffers.
class GltfReader {
 public:
  GltfReader(const tinygltf::Model& model, const std::filesystem::path& path) : model_(model), path_(path) {}

  [[noreturn]] void fail(const std::string& why) const { mesh_io::fail("load_gltf", path_, why); }

  /// Elements of `components` components of `component_type`, from `offset` in a buffer view.
  struct View {
    const unsigned char* data = nullptr;
    std::size_t stride = 0;
    std::size_t count = 0;
    int component_type = 0;
    int components = 0;
    std::size_t component_size = 0;
  };

  View view(int buffer_view, std::size_t offset, std::size_t count, int component_type, int components,
            bool strided, const std::string& what) const {
    if (buffer_view < 0 || static_cast<std::size_t>(buffer_view) >= model_.bufferViews.size())
      fail(what + ": bufferView " + std::to_string(buffer_view) + " does not exist");
    const tinygltf::BufferView& bv = model_.bufferViews[static_cast<std::size_t>(buffer_view)];
    if (bv.buffer < 0 || static_cast<std::size_t>(bv.buffer) >= model_.buffers.size())
      fail(what + ": bufferView " + std::to_string(buffer_view) + " refers to buffer " + std::to_string(bv.buffer) +
           " which does not exist");
    const auto& data = model_.buffers[static_cast<std::size_t>(bv.buffer)].data;
    if (bv.byteOffset > data.size() || bv.byteLength > data.size() - bv.byteOffset)
      fail(what + ": bufferView " + std::to_string(buffer_view) + " (offset " + std::to_string(bv.byteOffset) +
           ", length " + std::to_string(bv.byteLength) + ") reaches past its buffer of " +
           std::to_string(data.size()) + " bytes");
    const int size = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(component_type));
    if (size <= 0 || size > 8) fail(what + ": unknown component type " + std::to_string(component_type));
    View v;
    v.component_type = component_type;
    v.components = components;
    v.component_size = static_cast<std::size_t>(size);
    const std::size_t element = v.component_size * static_cast<std::size_t>(components);
    v.stride = strided && bv.byteStride != 0 ? bv.byteStride : element;
    if (v.stride < element)
      fail(what + ": byteStride " + std::to_string(v.stride) + " is smaller than an element (" +
           std::to_string(element) + " bytes)");
    v.count = count;
    if (count > 0) {
      const std::size_t room = bv.byteLength;
      if (offset > room || room - offset < element || (count - 1) > (room - offset - element) / v.stride)
        fail(what + ": " + std::to_string(count) + " elements of " + std::to_string(element) + " bytes (stride " +
             std::to_string(v.stride) + ") from offset " + std::to_string(offset) +
             " reach past bufferView " + std::to_string(buffer_view) + " of " + std::to_string(room) + " bytes");
      v.data = data.data() + bv.byteOffset + offset;
    }
    return v;
  }

  static double component(const View& v, std::size_t element, int c, bool normalized) noexcept {
    const unsigned char* p = v.data + element * v.stride + static_cast<std::size_t>(c) * v.component_size;
    auto get = [p](auto zero) {
      decltype(zero) x;
      std::memcpy(&x, p, sizeof x);
      return x;
    };
    switch (v.component_type) {
      case TINYGLTF_COMPONENT_TYPE_BYTE: {
        const double x = get(std::int8_t{});
        return normalized ? std::max(x / 127.0, -1.0) : x;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
        const double x = get(std::uint8_t{});
        return normalized ? x / 255.0 : x;
      }
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        const double x = get(std::int16_t{});
        return normalized ? std::max(x / 32767.0, -1.0) : x;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        const double x = get(std::uint16_t{});
        return normalized ? x / 65535.0 : x;
      }
      case TINYGLTF_COMPONENT_TYPE_INT: return get(std::int32_t{});
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return get(std::uint32_t{});
      case TINYGLTF_COMPONENT_TYPE_FLOAT: return get(float{});
      case TINYGLTF_COMPONENT_TYPE_DOUBLE: return get(double{});
      default: return std::numeric_limits<double>::quiet_NaN();
    }
  }

  /// The accessor's values as doubles, `components` per element (sparse substitutions applied).
  std::vector<double> accessor(int index, int type, const std::string& what, std::size_t& count) const {
    if (index < 0 || static_cast<std::size_t>(index) >= model_.accessors.size())
      fail(what + ": accessor " + std::to_string(index) + " does not exist");
    const tinygltf::Accessor& a = model_.accessors[static_cast<std::size_t>(index)];
    const std::string who = what + " (accessor " + std::to_string(index) + ")";
    if (a.type != type) fail(who + ": wrong type " + std::to_string(a.type) + ", expected " + std::to_string(type));
    const int nc = tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(type));
    const auto ncs = static_cast<std::size_t>(nc);
    count = a.count;
    std::vector<double> out;
    if (a.bufferView >= 0) {
      const View v = view(a.bufferView, a.byteOffset, a.count, a.componentType, nc, true, who);
      out.resize(a.count * ncs);
      for (std::size_t e = 0; e < a.count; ++e)
        for (int c = 0; c < nc; ++c) out[e * ncs + static_cast<std::size_t>(c)] = component(v, e, c, a.normalized);
    } else {
      if (!a.sparse.isSparse) fail(who + ": no bufferView");
      if (a.count > (std::size_t{1} << 24)) fail(who + ": " + std::to_string(a.count) + " elements without a bufferView");
      if (tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(a.componentType)) <= 0)
        fail(who + ": unknown component type " + std::to_string(a.componentType));
      out.assign(a.count * ncs, 0.0);
    }
    if (a.sparse.isSparse) {
      const auto& s = a.sparse;
      if (s.count < 1 || static_cast<std::size_t>(s.count) > a.count)
        fail(who + ": sparse count " + std::to_string(s.count) + " for " + std::to_string(a.count) + " elements");
      if (s.indices.byteOffset < 0 || s.values.byteOffset < 0) fail(who + ": negative sparse byteOffset");
      const auto sc = static_cast<std::size_t>(s.count);
      if (s.indices.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
          s.indices.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
          s.indices.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
        fail(who + ": sparse indices of component type " + std::to_string(s.indices.componentType));
      const View iv = view(s.indices.bufferView, static_cast<std::size_t>(s.indices.byteOffset), sc,
                           s.indices.componentType, 1, false, who + " sparse indices");
      const View vv = view(s.values.bufferView, static_cast<std::size_t>(s.values.byteOffset), sc, a.componentType, nc,
                           false, who + " sparse values");
      for (std::size_t k = 0; k < sc; ++k) {
        const double target = component(iv, k, 0, false);
        if (!(target >= 0.0 && target < static_cast<double>(a.count)))
          fail(who + ": sparse index " + std::to_string(static_cast<long long>(target)) + " out of range (" +
               std::to_string(a.count) + " elements)");
        const auto e = static_cast<std::size_t>(target);
        for (int c = 0; c < nc; ++c)
          out[e * ncs + static_cast<std::size_t>(c)] = component(vv, k, c, a.normalized);
      }
    }
    return out;
  }

  std::vector<glm::vec3> vec3s(int index, const std::string& what) const {
    std::size_t count = 0;
    const std::vector<double> d = accessor(index, TINYGLTF_TYPE_VEC3, what, count);
    std::vector<glm::vec3> out(count);
    for (std::size_t i = 0; i < count; ++i)
      out[i] = glm::vec3(static_cast<float>(d[3 * i]), static_cast<float>(d[3 * i + 1]), static_cast<float>(d[3 * i + 2]));
    return out;
  }

  std::vector<std::uint32_t> indices(int index, std::size_t vertices, const std::string& what) const {
    if (index >= 0 && static_cast<std::size_t>(index) < model_.accessors.size()) {
      const int ct = model_.accessors[static_cast<std::size_t>(index)].componentType;
      if (ct == TINYGLTF_COMPONENT_TYPE_FLOAT || ct == TINYGLTF_COMPONENT_TYPE_DOUBLE)
        fail(what + " (accessor " + std::to_string(index) + "): indices must be integers, not component type " +
             std::to_string(ct));
    }
    std::size_t count = 0;
    const std::vector<double> d = accessor(index, TINYGLTF_TYPE_SCALAR, what, count);
    std::vector<std::uint32_t> out(count);
    for (std::size_t i = 0; i < count; ++i) {
      if (!(d[i] >= 0.0 && d[i] < static_cast<double>(vertices)))
        fail(what + ": index " + std::to_string(static_cast<long long>(d[i])) + " (at " + std::to_string(i) +
             ") out of range for " + std::to_string(vertices) + " vertices");
      out[i] = static_cast<std::uint32_t>(d[i]);
    }
    return out;
  }

 private:
  const tinygltf::Model& model_;
  const std::filesystem::path& path_;
};

inline int value_int(const tinygltf::Value& v, const std::string& key) {
  if (!v.IsObject() || !v.Has(key)) return -1;
  const tinygltf::Value& x = v.Get(key);
  if (!x.IsNumber()) return -1;
  const double d = x.GetNumberAsDouble();
  return d >= 0.0 && d <= static_cast<double>(std::numeric_limits<int>::max()) ? static_cast<int>(d) : -1;
}

/// Positions, normals and triangles of a KHR_draco_mesh_compression primitive.
inline TriangleMesh decode_draco(const GltfReader& reader, const tinygltf::Model& model, const tinygltf::Value& ext,
                                 const std::string& what) {
  const std::string who = what + " (KHR_draco_mesh_compression)";
#if !(defined(LIGHTSLAB_HAVE_DRACO) && LIGHTSLAB_HAVE_DRACO)
  (void)model;
  (void)ext;
  reader.fail("the file is Draco-compressed (" + who +
              ") and this build of lightslab has no Draco support (lightslab::mesh was configured without libdraco)");
#else
  const int bv_index = value_int(ext, "bufferView");
  const int pos_id = ext.IsObject() && ext.Has("attributes") ? value_int(ext.Get("attributes"), "POSITION") : -1;
  const int nrm_id = ext.IsObject() && ext.Has("attributes") ? value_int(ext.Get("attributes"), "NORMAL") : -1;
  if (bv_index < 0) reader.fail(who + ": no valid bufferView");
  if (pos_id < 0) reader.fail(who + ": no POSITION attribute id");
  std::size_t length = 0;
  if (static_cast<std::size_t>(bv_index) < model.bufferViews.size())
    length = model.bufferViews[static_cast<std::size_t>(bv_index)].byteLength;
  const GltfReader::View bytes =
      reader.view(bv_index, 0, length, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, 1, false, who);
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(bytes.data), bytes.count);
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) reader.fail(who + ": Draco cannot decode it: " + decoded.status().error_msg_string());
  const std::unique_ptr<draco::Mesh>& dm = decoded.value();
  if (!dm) reader.fail(who + ": Draco decoded no mesh");
  const std::uint32_t points = dm->num_points();
  auto attribute = [&](int id, const char* name) -> const draco::PointAttribute* {
    const draco::PointAttribute* a = dm->GetAttributeByUniqueId(static_cast<std::uint32_t>(id));
    if (!a) reader.fail(who + ": the Draco data has no attribute " + std::to_string(id) + " (" + name + ")");
    if (a->num_components() != 3)
      reader.fail(who + ": " + name + " has " + std::to_string(a->num_components()) + " components, expected 3");
    return a;
  };
  auto read = [&](const draco::PointAttribute* a, const char* name) {
    std::vector<glm::vec3> out(points);
    for (std::uint32_t i = 0; i < points; ++i) {
      const draco::AttributeValueIndex vi = a->mapped_index(draco::PointIndex(i));
      if (vi.value() >= a->size()) reader.fail(who + ": " + name + " value index out of range");
      float x[3] = {0, 0, 0};
      if (!a->ConvertValue<float>(vi, 3, x)) reader.fail(who + ": " + name + " cannot be converted to float");
      out[i] = glm::vec3(x[0], x[1], x[2]);
    }
    return out;
  };
  TriangleMesh m;
  m.positions = read(attribute(pos_id, "POSITION"), "POSITION");
  if (nrm_id >= 0) m.normals = read(attribute(nrm_id, "NORMAL"), "NORMAL");
  m.triangles.reserve(dm->num_faces());
  for (std::uint32_t f = 0; f < dm->num_faces(); ++f) {
    const draco::Mesh::Face& face = dm->face(draco::FaceIndex(f));
    std::array<std::uint32_t, 3> t{face[0].value(), face[1].value(), face[2].value()};
    for (auto v : t)
      if (v >= points)
        reader.fail(who + ": face " + std::to_string(f) + " refers to point " + std::to_string(v) + " of " +
                    std::to_string(points));
    m.triangles.push_back(t);
  }
  return m;
#endif
}

inline glm::dmat4 node_transform(const GltfReader& reader, const tinygltf::Node& node, std::size_t index) {
  const std::string who = "node " + std::to_string(index);
  glm::dmat4 m(1.0);
  if (!node.matrix.empty()) {
    if (node.matrix.size() != 16) reader.fail(who + ": matrix has " + std::to_string(node.matrix.size()) + " numbers");
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m[c][r] = node.matrix[static_cast<std::size_t>(4 * c + r)];
    return m;
  }
  if (!node.translation.empty()) {
    if (node.translation.size() != 3) reader.fail(who + ": translation has " + std::to_string(node.translation.size()) + " numbers");
    m[3] = glm::dvec4(node.translation[0], node.translation[1], node.translation[2], 1.0);
  }
  glm::dmat3 rs(1.0);
  if (!node.rotation.empty()) {
    if (node.rotation.size() != 4) reader.fail(who + ": rotation has " + std::to_string(node.rotation.size()) + " numbers");
    double x = node.rotation[0], y = node.rotation[1], z = node.rotation[2], w = node.rotation[3];
    const double len = std::sqrt(x * x + y * y + z * z + w * w);
    if (!(len > 0.0) || !std::isfinite(len)) reader.fail(who + ": rotation is not a unit quaternion");
    x /= len, y /= len, z /= len, w /= len;
    rs[0] = glm::dvec3(1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y));
    rs[1] = glm::dvec3(2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x));
    rs[2] = glm::dvec3(2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y));
  }
  if (!node.scale.empty()) {
    if (node.scale.size() != 3) reader.fail(who + ": scale has " + std::to_string(node.scale.size()) + " numbers");
    for (int c = 0; c < 3; ++c) rs[c] *= node.scale[static_cast<std::size_t>(c)];
  }
  for (int c = 0; c < 3; ++c) m[c] = glm::dvec4(rs[c], 0.0);
  return m;
}

}  // namespace detail::mesh_io

/// Loads a Wavefront OBJ file: every shape merged, polygons triangulated.
/// @throws Error naming the file when it is missing, does not parse, or holds bad geometry.
inline TriangleMesh load_obj(const std::filesystem::path& path) {
  namespace io = detail::mesh_io;
  constexpr const char* who = "load_obj";
  io::require_regular_file(who, path);
  tinyobj::ObjReaderConfig config;
  config.triangulate = false;  // done below, after the indices are checked: tinyobjloader's reads unchecked positions
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(path.string(), config)) {
    const std::string why = io::trim(reader.Error());
    io::fail(who, path, "cannot parse OBJ" + (why.empty() ? std::string() : ": " + why));
  }
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  const std::size_t nv = attrib.vertices.size() / 3, nn = attrib.normals.size() / 3;

  bool with_normals = nn > 0;
  for (const auto& shape : reader.GetShapes()) {
    std::size_t corners = 0;
    for (unsigned char c : shape.mesh.num_face_vertices) corners += c;
    if (corners != shape.mesh.indices.size())
      io::fail(who, path, "shape '" + shape.name + "' has a face with more than 255 corners (not supported)");
    for (const auto& ix : shape.mesh.indices) with_normals = with_normals && ix.normal_index >= 0;
  }

  TriangleMesh m;
  m.name = path.stem().string();
  std::unordered_map<std::uint64_t, std::uint32_t> pair_vertex;  // (position, normal) -> vertex
  if (!with_normals) {
    m.positions.resize(nv);
    for (std::size_t i = 0; i < nv; ++i)
      m.positions[i] = {attrib.vertices[3 * i], attrib.vertices[3 * i + 1], attrib.vertices[3 * i + 2]};
  }
  std::vector<std::uint32_t> corner_vertex;
  std::vector<glm::vec3> corner_position;
  std::vector<std::array<std::uint32_t, 3>> local;
  std::size_t face_number = 0;
  for (const auto& shape : reader.GetShapes()) {
    std::size_t offset = 0;
    for (unsigned char fv : shape.mesh.num_face_vertices) {
      ++face_number;
      corner_vertex.clear();
      corner_position.clear();
      for (std::size_t k = 0; k < fv; ++k) {
        const tinyobj::index_t& ix = shape.mesh.indices[offset + k];
        if (ix.vertex_index < 0 || static_cast<std::size_t>(ix.vertex_index) >= nv)
          io::fail(who, path, "face " + std::to_string(face_number) + ": vertex index " +
                                  std::to_string(static_cast<long long>(ix.vertex_index) + 1) +
                                  " out of range (the file has " + std::to_string(nv) + " vertices)");
        const auto vi = static_cast<std::size_t>(ix.vertex_index);
        const glm::vec3 p{attrib.vertices[3 * vi], attrib.vertices[3 * vi + 1], attrib.vertices[3 * vi + 2]};
        std::uint32_t vertex = static_cast<std::uint32_t>(vi);
        if (with_normals) {
          if (static_cast<std::size_t>(ix.normal_index) >= nn)
            io::fail(who, path, "face " + std::to_string(face_number) + ": normal index " +
                                    std::to_string(static_cast<long long>(ix.normal_index) + 1) +
                                    " out of range (the file has " + std::to_string(nn) + " normals)");
          const auto ni = static_cast<std::size_t>(ix.normal_index);
          const std::uint64_t key = (static_cast<std::uint64_t>(vi) << 32) | ni;
          const auto [it, added] = pair_vertex.try_emplace(key, static_cast<std::uint32_t>(m.positions.size()));
          if (added) {
            m.positions.push_back(p);
            m.normals.push_back({attrib.normals[3 * ni], attrib.normals[3 * ni + 1], attrib.normals[3 * ni + 2]});
          }
          vertex = it->second;
        }
        corner_vertex.push_back(vertex);
        corner_position.push_back(p);
      }
      offset += fv;
      local.clear();
      io::triangulate_polygon(corner_position, local);
      for (const auto& t : local) m.triangles.push_back({corner_vertex[t[0]], corner_vertex[t[1]], corner_vertex[t[2]]});
    }
  }
  io::finish(who, path, m);
  return m;
}

/// Loads a glTF 2.0 file (`.gltf` with its buffers, or `.glb`): the default scene's triangle
/// primitives with their node transforms, merged into one mesh.
/// @throws Error naming the file when it is missing, does not parse, or holds bad geometry, and
///         for a Draco-compressed file when this build has no Draco support.
inline TriangleMesh load_gltf(const std::filesystem::path& path) {
  namespace io = detail::mesh_io;
  constexpr const char* who = "load_gltf";
  std::vector<unsigned char> bytes = io::read_bytes(who, path);
  const bool binary = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;

  io::HiddenIndices hidden;
  if (binary) {  // header (12 bytes), then the JSON chunk: length, type "JSON", text
    if (bytes.size() >= 20 && std::memcmp(bytes.data() + 16, "JSON", 4) == 0) {
      std::uint32_t json_length = 0;
      std::memcpy(&json_length, bytes.data() + 12, 4);
      if (json_length <= bytes.size() - 20)
        hidden = io::hide_draco_indices(reinterpret_cast<char*>(bytes.data() + 20), json_length);
    }
  } else {
    hidden = io::hide_draco_indices(reinterpret_cast<char*>(bytes.data()), bytes.size());
  }

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&io::skip_image, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const std::string base_dir = path.parent_path().string();
  const bool ok =
      binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()),
                                           base_dir)
             : loader.LoadASCIIFromString(&model, &err, &warn, reinterpret_cast<const char*>(bytes.data()),
                                          static_cast<unsigned int>(bytes.size()), base_dir);
  if (!ok) {
    const std::string why = io::trim(err);
    io::fail(who, path, std::string("cannot parse glTF") + (why.empty() ? "" : ": " + why));
  }

  const io::GltfReader reader(model, path);
  bool draco_required = false;
  for (const std::string& e : model.extensionsRequired) {
    if (e == io::draco_extension) {
      draco_required = true;  // decoded, or refused with its own message per primitive
    } else if (!io::geometry_neutral_extension(e)) {
      reader.fail("requires the glTF extension " + e + ", which lightslab::load_gltf does not support");
    }
  }

  std::vector<TriangleMesh> pieces;
  auto add_mesh = [&](std::size_t mesh_index, const glm::dmat4& world) {
    if (mesh_index >= model.meshes.size()) reader.fail("mesh " + std::to_string(mesh_index) + " does not exist");
    const double det = glm::determinant(glm::dmat3(world));
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!std::isfinite(world[c][r])) reader.fail("a node transform of mesh " + std::to_string(mesh_index) + " is not finite");
    if (det == 0.0) return;  // collapsed by a zero scale: no area to keep
    const tinygltf::Mesh& mesh = model.meshes[mesh_index];
    for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      tinygltf::Primitive prim = mesh.primitives[pi];
      const std::string what = "mesh " + std::to_string(mesh_index) + (mesh.name.empty() ? "" : " ('" + mesh.name + "')") +
                               " primitive " + std::to_string(pi);
      const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
      if (mode == TINYGLTF_MODE_POINTS || mode == TINYGLTF_MODE_LINE || mode == TINYGLTF_MODE_LINE_LOOP ||
          mode == TINYGLTF_MODE_LINE_STRIP)
        continue;  // not a surface
      if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN)
        reader.fail(what + ": unsupported primitive mode " + std::to_string(mode));
      TriangleMesh piece;
      const auto ext = prim.extensions.find(io::draco_extension);
      const auto hidden_it = hidden.find({mesh_index, pi});
      bool use_draco = ext != prim.extensions.end();
      if (use_draco && !mesh_io_has_draco) {
        // Without Draco, an optional extension may come with uncompressed fallback data.
        const auto pos = prim.attributes.find("POSITION");
        const bool fallback = !draco_required && pos != prim.attributes.end() && pos->second >= 0 &&
                              static_cast<std::size_t>(pos->second) < model.accessors.size() &&
                              model.accessors[static_cast<std::size_t>(pos->second)].bufferView >= 0;
        if (fallback) use_draco = false;
      }
      if (use_draco) {
        piece = io::decode_draco(reader, model, ext->second, what);
      } else {
        if (hidden_it != hidden.end())
          prim.indices = hidden_it->second >= 0 && hidden_it->second <= std::numeric_limits<int>::max()
                             ? static_cast<int>(hidden_it->second)
                             : std::numeric_limits<int>::max();
        const auto pos = prim.attributes.find("POSITION");
        if (pos == prim.attributes.end()) reader.fail(what + ": no POSITION attribute");
        piece.positions = reader.vec3s(pos->second, what + " POSITION");
        const auto nrm = prim.attributes.find("NORMAL");
        if (nrm != prim.attributes.end()) {
          piece.normals = reader.vec3s(nrm->second, what + " NORMAL");
          if (piece.normals.size() != piece.positions.size())
            reader.fail(what + ": " + std::to_string(piece.normals.size()) + " normals for " +
                        std::to_string(piece.positions.size()) + " positions");
        }
        const std::size_t nv = piece.positions.size();
        if (nv > std::numeric_limits<std::uint32_t>::max()) reader.fail(what + ": more than 2^32 vertices");
        std::vector<std::uint32_t> idx;
        if (prim.indices >= 0) {
          idx = reader.indices(prim.indices, nv, what + " indices");
        } else {
          idx.resize(nv);
          for (std::size_t i = 0; i < nv; ++i) idx[i] = static_cast<std::uint32_t>(i);
        }
        if (mode == TINYGLTF_MODE_TRIANGLES) {
          if (idx.size() % 3 != 0)
            reader.fail(what + ": " + std::to_string(idx.size()) + " indices is not a multiple of 3");
          for (std::size_t i = 0; i + 2 < idx.size(); i += 3) piece.triangles.push_back({idx[i], idx[i + 1], idx[i + 2]});
        } else {
          for (std::size_t i = 0; i + 2 < idx.size(); ++i) {
            std::array<std::uint32_t, 3> t = mode == TINYGLTF_MODE_TRIANGLE_FAN
                                                 ? std::array<std::uint32_t, 3>{idx[i + 1], idx[i + 2], idx[0]}
                                             : i % 2 == 0 ? std::array<std::uint32_t, 3>{idx[i], idx[i + 1], idx[i + 2]}
                                                          : std::array<std::uint32_t, 3>{idx[i + 1], idx[i], idx[i + 2]};
            if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) piece.triangles.push_back(t);  // restarts are degenerate
          }
        }
      }
      if (world != glm::dmat4(1.0)) piece.transform(glm::mat4(world));
      pieces.push_back(std::move(piece));
    }
  };

  std::vector<bool> visited(model.nodes.size(), false);
  auto walk = [&](auto&& self, int node_index, const glm::dmat4& parent, int depth) -> void {
    if (depth > 1000) reader.fail("the node hierarchy is deeper than 1000");
    if (node_index < 0 || static_cast<std::size_t>(node_index) >= model.nodes.size())
      reader.fail("node " + std::to_string(node_index) + " does not exist");
    const auto ni = static_cast<std::size_t>(node_index);
    if (visited[ni]) reader.fail("node " + std::to_string(ni) + " is reached twice (the node hierarchy is not a tree)");
    visited[ni] = true;
    const tinygltf::Node& node = model.nodes[ni];
    const glm::dmat4 world = parent * io::node_transform(reader, node, ni);
    if (node.mesh >= 0) add_mesh(static_cast<std::size_t>(node.mesh), world);
    for (int child : node.children) self(self, child, world, depth + 1);
  };
  const int scene = model.defaultScene >= 0 ? model.defaultScene : (model.scenes.empty() ? -1 : 0);
  if (scene >= 0) {
    if (static_cast<std::size_t>(scene) >= model.scenes.size()) reader.fail("scene " + std::to_string(scene) + " does not exist");
    for (int n : model.scenes[static_cast<std::size_t>(scene)].nodes) walk(walk, n, glm::dmat4(1.0), 0);
  } else if (!model.nodes.empty()) {
    std::vector<bool> is_child(model.nodes.size(), false);
    for (const auto& node : model.nodes)
      for (int c : node.children)
        if (c >= 0 && static_cast<std::size_t>(c) < is_child.size()) is_child[static_cast<std::size_t>(c)] = true;
    for (std::size_t n = 0; n < model.nodes.size(); ++n)
      if (!is_child[n]) walk(walk, static_cast<int>(n), glm::dmat4(1.0), 0);
  } else {
    for (std::size_t mi = 0; mi < model.meshes.size(); ++mi) add_mesh(mi, glm::dmat4(1.0));
  }

  const bool any_normals =
      std::any_of(pieces.begin(), pieces.end(), [](const TriangleMesh& p) { return p.has_normals(); });
  TriangleMesh m;
  m.name = path.stem().string();
  for (auto& piece : pieces) {
    if (any_normals && !piece.has_normals()) piece.compute_vertex_normals();
    if (m.positions.size() + piece.positions.size() > std::numeric_limits<std::uint32_t>::max())
      reader.fail("more than 2^32 vertices in all");
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    m.positions.insert(m.positions.end(), piece.positions.begin(), piece.positions.end());
    m.normals.insert(m.normals.end(), piece.normals.begin(), piece.normals.end());
    for (auto t : piece.triangles) m.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  io::finish(who, path, m);
  return m;
}

/// Loads a mesh by its extension (case-insensitive): `.obj` with load_obj, `.gltf` and `.glb`
/// with load_gltf. @throws Error naming the file for any other extension or a failed load.
inline TriangleMesh load_mesh(const std::filesystem::path& path) {
  const std::string ext = detail::mesh_io::lower_extension(path);
  if (ext == ".obj") return load_obj(path);
  if (ext == ".gltf" || ext == ".glb") return load_gltf(path);
  detail::mesh_io::fail("load_mesh", path,
                        "unknown mesh extension '" + path.extension().string() + "' (expected .obj, .gltf or .glb)");
}

}  // namespace lightslab
