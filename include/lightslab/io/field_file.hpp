// SPDX-License-Identifier: MIT
/// @file
/// Light-field files: two-plane fields `LightField<S, TwoPlane, Cpu<>>` saved and loaded as
/// OpenEXR through OpenImageIO (target lightslab::oiio), bit for bit.
///
/// @code
///   lightslab::FieldInfo info{.object = "bunny", .ior = {1.5f, 1.5f, 1.5f}, .max_bounces = 8};
///   lightslab::save_field("bunny.exr", field, info);                  // one slab (or a span of them)
///   auto file = lightslab::load_field<lightslab::Covered<lightslab::Direction3<lightslab::Half>>>("bunny.exr");
///   lightslab::FieldHeader h = lightslab::read_field_header("bunny.exr");   // metadata only
///   lightslab::visit_field_type(h, []<class S>(std::type_identity<S>) { /* load_field<S> ... */ });
/// @endcode
///
/// **Layout.** A file holds one or more slabs of one sample type S; slab k is EXR part (OIIO
/// subimage) k, named "slab<k>". A slab is an *atlas* of its (u,v) images: width ns*nu, height
/// nt*nv, the (u,v) image of sample (s,t) in tile column s, tile row t counted *from the bottom*,
/// and inside it u to the right and v upwards. The atlas sits at the top left of the display
/// window, which OpenEXR requires to be the same for all parts: the largest atlas width and
/// height over the slabs. So atlas pixel (x, y), row y = 0 at the top as image viewers show it,
/// is the sample
///     u = x % nu, s = x / nu, v = r % nv, t = r / nv,  with r = nt*nv - 1 - y,
/// that is local +x right and +y up, which shows the slab unmirrored when it is viewed along its
/// local -z axis (the (s,t) plane above the (u,v) plane, as in the demo; otherwise mirrored left
/// to right). The EXR is tiled, one tile per (u,v) image when 8 <= nu, nv and nu*nv <= 2^20,
/// else 64x64 tiles; ZIP compressed (lossless).
///
/// **Channels** (in memory order of S), named for the code:
///   Rgb: R, G, B;  TexCoord2: tex.u, tex.v;  Direction3: dir.x, dir.y, dir.z;
///   Ray4: ray.u, ray.v, ray.s, ray.t;  Reflection: refl.x, refl.y, refl.z, refl.f (mirror
///   direction and Fresnel reflectance);  Surface: surf.x, surf.y, surf.z, surf.d (the first
///   surface's normal and distance, for relighting; f32 or f16 only);  Covered<...>: the inner
///   channels, then A (coverage).
/// Values are the raw stored scalars (premultiplication as stored; unorm Direction3 as
/// (d+1)/2 codes): float -> FLOAT, Half -> HALF (its bits), Unorm8/Unorm16 -> UINT holding the
/// integer code. Round trips are bit-exact. Only finite float/half values are written or read.
///
/// **Metadata** (EXR attributes; every part carries all file-wide keys, checked to agree):
///   lightslab:version (int, 1)            lightslab:code (string, see code_name)
///   lightslab:precision ("f32", "f16", "unorm16", "unorm8")
///   lightslab:parameterization ("two_plane")  lightslab:slab (int, the part's index)
///   lightslab:slabs (int)                 lightslab:frame.origin, .x, .y, .z (v3f)
///   lightslab:st.z, lightslab:uv.z (float)   lightslab:st.min, .max, lightslab:uv.min, .max (v2f)
///   lightslab:st.resolution, lightslab:uv.resolution (v2i: (ns, nt), (nu, nv))
///   FieldInfo: lightslab:object (string; absent when empty), lightslab:ior (v3f), lightslab:mirror (int 0/1),
///   lightslab:max_bounces (int), lightslab:part, lightslab:parts (int),
///   lightslab:extra:<key> (string) for each entry of FieldInfo::extra.
/// Other attributes are ignored.
///
/// **Storage.** These files hold dense samples and carry no lightslab:storage key (a value
/// "dense" is accepted too). lightslab:storage = "vq" marks a vector-quantized field
/// (io/vq_file.hpp: an index part and a codebook part per slab, load_vq_field); read_field_header
/// reads both and says which (FieldHeader::storage, FieldHeader::vq), load_field and
/// merge_field_parts refuse a VQ file and name the function to use instead.
///
/// **Parts.** A bake split over its (s,t) grid saves part i of n (FieldInfo::part) holding t-rows
/// [floor(i*nt/n), floor((i+1)*nt/n)) of every slab (with each slab's own nt); the part's EXR data
/// window covers only those atlas rows (the display window is the full atlas). n may not exceed
/// any slab's nt: EXR cannot store an empty part, so such a split is refused. A whole field is
/// part 0 of 1. merge_field_parts checks that the parts agree on everything but the part index
/// and that each of 0..n-1 appears exactly once, and writes exactly the bytes save_field writes
/// for the whole field.
///
/// **Writing** is deterministic (no time stamp: capDate is empty), so equal fields give equal
/// files. It goes to a temporary file in the destination's folder, renamed over the
/// destination once complete; on any failure the temporary is removed and an existing file is
/// left intact. **Reading** trusts nothing: every attribute is checked against the data before
/// anything is allocated (sizes bounded by max_field_samples and max_field_slabs), and so is
/// every value (unorm codes in range, float and half finite). Every refusal is a lightslab::Error
/// "lightslab::<function>: <file>: <what is wrong, naming the attribute or slab>".
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <new>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <utility>
#include <vector>

#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "../backend/cpu.hpp"
#include "../core/error.hpp"
#include "../core/ray.hpp"
#include "../field/light_field.hpp"
#include "../field/part.hpp"
#include "../param/two_plane.hpp"
#include "../sample/covered.hpp"
#include "../sample/direction3.hpp"
#include "../sample/ray4.hpp"
#include "../sample/reflection.hpp"
#include "../sample/rgb.hpp"
#include "../sample/surface.hpp"
#include "../sample/texcoord2.hpp"
#include "checked_file.hpp"
#include "exr_check.hpp"

namespace lightslab {

/// What a sample codes, without its precision or coverage.
enum class SampleCode : std::uint8_t { rgb, texcoord2, direction3, ray4, reflection, surface };
/// The storage scalar: float, Half, Unorm16, Unorm8.
enum class Precision : std::uint8_t { f32, f16, unorm16, unorm8 };

/// The largest field a file may hold (all slabs together), and the most slabs.
inline constexpr std::uint64_t max_field_samples = std::uint64_t{1} << 34;
inline constexpr std::uint32_t max_field_slabs = 4096;
/// The format version this library writes and reads.
inline constexpr int field_format_version = 1;

/// This machine's physical memory in bytes (2^40 where the system does not say).
inline std::uint64_t physical_memory_bytes() noexcept {
#if defined(_SC_PHYS_PAGES) && defined(_SC_PAGESIZE)
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  if (pages > 0 && page > 0) return std::uint64_t(pages) * std::uint64_t(page);
#endif
  return std::uint64_t{1} << 40;
}

/// What a reader may believe of a file before it allocates: the samples of a file are
/// allocated only when they need at most `max_bytes` of memory, and at most `max_expansion`
/// bytes of memory per byte of file (no lossless OpenEXR compression comes near: zlib's bound
/// is about 1032:1), so a small file claiming a huge field (a corrupt header or a decompression
/// bomb) is refused with a message instead of attempted.
struct ReadLimits {
  std::uint64_t max_bytes = physical_memory_bytes();
  std::uint64_t max_expansion = 4096;
};

/// The metadata keys.
namespace field_key {
inline constexpr const char* version = "lightslab:version";
inline constexpr const char* code = "lightslab:code";
inline constexpr const char* precision = "lightslab:precision";
inline constexpr const char* parameterization = "lightslab:parameterization";
inline constexpr const char* slab = "lightslab:slab";
inline constexpr const char* slabs = "lightslab:slabs";
inline constexpr const char* frame_origin = "lightslab:frame.origin";
inline constexpr const char* frame_x = "lightslab:frame.x";
inline constexpr const char* frame_y = "lightslab:frame.y";
inline constexpr const char* frame_z = "lightslab:frame.z";
inline constexpr const char* st_z = "lightslab:st.z";
inline constexpr const char* st_min = "lightslab:st.min";
inline constexpr const char* st_max = "lightslab:st.max";
inline constexpr const char* st_resolution = "lightslab:st.resolution";
inline constexpr const char* uv_z = "lightslab:uv.z";
inline constexpr const char* uv_min = "lightslab:uv.min";
inline constexpr const char* uv_max = "lightslab:uv.max";
inline constexpr const char* uv_resolution = "lightslab:uv.resolution";
inline constexpr const char* object = "lightslab:object";
inline constexpr const char* ior = "lightslab:ior";
inline constexpr const char* mirror = "lightslab:mirror";
inline constexpr const char* max_bounces = "lightslab:max_bounces";
inline constexpr const char* part = "lightslab:part";
inline constexpr const char* parts = "lightslab:parts";
inline constexpr std::string_view extra_prefix = "lightslab:extra:";
// vector-quantized files (io/vq_file.hpp)
inline constexpr const char* storage = "lightslab:storage";
inline constexpr const char* vq_codebook_size = "lightslab:vq.codebook_size";
inline constexpr const char* vq_block_uv = "lightslab:vq.block.uv";
inline constexpr const char* vq_block_st = "lightslab:vq.block.st";
inline constexpr const char* vq_index_bits = "lightslab:vq.index_bits";
inline constexpr const char* vq_index_coding = "lightslab:vq.index_coding";
inline constexpr const char* vq_index_stream_bytes = "lightslab:vq.index_stream_bytes";
}  // namespace field_key

/// How a file stores its samples: dense (this header) or vector-quantized (io/vq_file.hpp).
enum class FieldStorage : std::uint8_t { dense, vq };
/// "dense", "vq": the values of lightslab:storage.
constexpr std::string_view storage_name(FieldStorage s) noexcept {
  return s == FieldStorage::vq ? std::string_view("vq") : std::string_view("dense");
}
/// The most samples in one block of a VQ file (the number of its parity tables).
inline constexpr std::uint64_t max_vq_block_samples = std::uint64_t{1} << 20;
/// The channel name of a VQ file's index parts (index coding atlas).
inline constexpr std::string_view vq_index_channel = "index";

/// How a VQ file's index part holds its slab's index array (lightslab:vq.index_coding):
///  - atlas: one UINT pixel per block, in the file's lossless compression (ZIP);
///  - zstd, zstd_planes: one zstd frame (io/index_coding.hpp) of the indices in storage order
///    (dimension 0 fastest), their bytes as stored or split into byte planes, the frame's bytes
///    packed little-endian into UINT pixels of rows of vq_stream_width (vq_stream_extent).
enum class VqIndexCoding : std::uint8_t { atlas, zstd, zstd_planes };
/// "atlas", "zstd", "zstd-planes": the values of lightslab:vq.index_coding.
constexpr std::string_view index_coding_name(VqIndexCoding c) noexcept {
  return c == VqIndexCoding::zstd          ? std::string_view("zstd")
         : c == VqIndexCoding::zstd_planes ? std::string_view("zstd-planes")
                                           : std::string_view("atlas");
}
/// The channel name of a zstd index part.
inline constexpr std::string_view vq_stream_channel = "zstd";
/// Pixels per row of a zstd index part.
inline constexpr std::uint64_t vq_stream_width = 4096;
/// The most bytes of one zstd index part's stream (an int attribute).
inline constexpr std::uint64_t max_vq_stream_bytes = 0x7fffffff;
/// The image of a zstd index part holding `bytes` (1..max_vq_stream_bytes) bytes of stream:
/// ceil(bytes / 4) pixels in rows of vq_stream_width (one shorter row when fewer).
inline glm::ivec2 vq_stream_extent(std::uint64_t bytes) noexcept {
  const std::uint64_t words = (bytes + 3) / 4;
  const std::uint64_t w = std::max<std::uint64_t>(1, std::min(words, vq_stream_width));
  return {static_cast<int>(w), static_cast<int>((words + w - 1) / w)};
}

/// Number of SampleCode values.
inline constexpr int sample_code_count = 6;
/// "rgb", "texcoord2", "direction3", "ray4", "reflection", "surface", or "covered_" followed by
/// one of them.
constexpr std::string_view code_name(SampleCode c, bool covered) noexcept {
  constexpr std::string_view plain[] = {"rgb", "texcoord2", "direction3", "ray4", "reflection", "surface"};
  constexpr std::string_view with[] = {"covered_rgb",  "covered_texcoord2",  "covered_direction3",
                                       "covered_ray4", "covered_reflection", "covered_surface"};
  const auto i = static_cast<std::size_t>(c);
  return i < sample_code_count ? (covered ? with[i] : plain[i]) : std::string_view("?");
}
/// "f32", "f16", "unorm16", "unorm8".
constexpr std::string_view precision_name(Precision p) noexcept {
  constexpr std::string_view names[] = {"f32", "f16", "unorm16", "unorm8"};
  const auto i = static_cast<std::size_t>(p);
  return i < 4 ? names[i] : std::string_view("?");
}
/// The EXR channel names of a code, in the sample's memory order.
inline std::vector<std::string> field_channel_names(SampleCode c, bool covered) {
  std::vector<std::string> n;
  switch (c) {
    case SampleCode::rgb: n = {"R", "G", "B"}; break;
    case SampleCode::texcoord2: n = {"tex.u", "tex.v"}; break;
    case SampleCode::direction3: n = {"dir.x", "dir.y", "dir.z"}; break;
    case SampleCode::ray4: n = {"ray.u", "ray.v", "ray.s", "ray.t"}; break;
    case SampleCode::reflection: n = {"refl.x", "refl.y", "refl.z", "refl.f"}; break;
    case SampleCode::surface: n = {"surf.x", "surf.y", "surf.z", "surf.d"}; break;
  }
  if (covered) n.emplace_back("A");
  return n;
}

/// What a field file says about its field besides the samples.
struct FieldInfo {
  std::string object{};                     ///< the baked object's name
  glm::vec3 ior{1.0f};                      ///< index of refraction per R, G, B (finite)
  bool mirror = false;                      ///< baked as a mirror (reflection) rather than refraction
  std::uint32_t max_bounces = 0;            ///< bounce limit of the bake (at most 2^31 - 1)
  std::map<std::string, std::string> extra{};  ///< free-form (statistics, ...): keys 1..200 bytes, no NUL,
                                               ///< unique ignoring ASCII case; values non-empty, no NUL
  PartRange part{};                         ///< which part of a split bake this file holds
  friend bool operator==(const FieldInfo&, const FieldInfo&) = default;
};

/// What a VQ file says about its storage (FieldHeader::vq; empty for a dense file).
struct VqHeader {
  Extents<4> block{};                         ///< the block shape, (u, v, s, t) samples
  std::uint32_t index_bits = 0;               ///< 8, 16 or 32: the index type's width
  std::vector<std::uint64_t> codebook_sizes;  ///< per slab, in file order: K
  std::vector<VqIndexCoding> index_codings;   ///< per slab: how its index part holds the indices
  std::vector<std::uint64_t> stream_bytes;    ///< per slab: bytes of its zstd stream (0 for atlas)
  friend bool operator==(const VqHeader&, const VqHeader&) = default;
};

/// Everything a file says, without its samples: read_field_header's result.
struct FieldHeader {
  int version = field_format_version;
  SampleCode code = SampleCode::rgb;
  bool covered = false;
  Precision precision = Precision::f32;
  FieldStorage storage = FieldStorage::dense;  ///< vq: a vector-quantized file (load_vq_field)
  VqHeader vq{};                               ///< for storage == vq only
  std::vector<TwoPlane> slabs;  ///< the slabs' parameterizations, in file order
  FieldInfo info;
  /// Samples of all slabs together.
  std::uint64_t samples() const noexcept {
    std::uint64_t n = 0;
    for (const TwoPlane& p : slabs) {
      const Extents<4> e = p.extents();
      n += std::uint64_t{e[0]} * e[1] * e[2] * e[3];
    }
    return n;
  }
};

namespace detail {

/// How one storage scalar goes to and from an EXR channel.
template <class T>
struct file_scalar {};  // not storable
template <>
struct file_scalar<float> {
  static constexpr Precision precision = Precision::f32;
  using file_type = float;
  static OIIO::TypeDesc type() noexcept { return OIIO::TypeDesc::FLOAT; }
  static file_type put(float v) noexcept { return v; }
  static float get(file_type v) noexcept { return v; }
  static bool valid(file_type v) noexcept { return std::isfinite(v); }
  static constexpr const char* invalid_why = "NaN or infinity in float data";
};
template <>
struct file_scalar<Half> {
  static constexpr Precision precision = Precision::f16;
  using file_type = std::uint16_t;
  static OIIO::TypeDesc type() noexcept { return OIIO::TypeDesc::HALF; }
  static file_type put(Half v) noexcept { return v.bits; }
  static Half get(file_type v) noexcept { return Half::from_bits(v); }
  static bool valid(file_type v) noexcept { return (v & 0x7c00u) != 0x7c00u; }
  static constexpr const char* invalid_why = "NaN or infinity in half data";
};
template <int Bits>
struct file_scalar<Unorm<Bits>> {
  static constexpr Precision precision = Bits == 8 ? Precision::unorm8 : Precision::unorm16;
  using file_type = std::uint32_t;
  static OIIO::TypeDesc type() noexcept { return OIIO::TypeDesc::UINT; }
  static file_type put(Unorm<Bits> v) noexcept { return v.code; }
  static Unorm<Bits> get(file_type v) noexcept {
    return Unorm<Bits>::from_code(static_cast<typename Unorm<Bits>::storage_type>(v));
  }
  static bool valid(file_type v) noexcept { return v <= Unorm<Bits>::max_code; }
  static constexpr const char* invalid_why =
      Bits == 8 ? "unorm8 code above 255" : "unorm16 code above 65535";
};

/// A sample type's code; empty for types a file cannot hold.
template <class S>
struct file_sample {};
template <class T>
struct file_sample<Rgb<T>> : file_scalar<T> {
  static constexpr SampleCode code = SampleCode::rgb;
  static constexpr bool covered = false;
};
template <class T>
struct file_sample<TexCoord2<T>> : file_scalar<T> {
  static constexpr SampleCode code = SampleCode::texcoord2;
  static constexpr bool covered = false;
};
template <class T>
struct file_sample<Direction3<T>> : file_scalar<T> {
  static constexpr SampleCode code = SampleCode::direction3;
  static constexpr bool covered = false;
};
template <class T>
struct file_sample<Ray4<T>> : file_scalar<T> {
  static constexpr SampleCode code = SampleCode::ray4;
  static constexpr bool covered = false;
};
template <class T>
struct file_sample<Reflection<T>> : file_scalar<T> {
  static constexpr SampleCode code = SampleCode::reflection;
  static constexpr bool covered = false;
};
template <class T>
struct file_sample<Surface<T>> : file_scalar<T> {
  static constexpr SampleCode code = SampleCode::surface;
  static constexpr bool covered = false;
};
template <class S>
struct file_sample<Covered<S>> : file_sample<S> {
  static constexpr bool covered = true;
};

}  // namespace detail

/// A sample type a field file can hold: Rgb, TexCoord2, Direction3, Ray4, Reflection and Covered of each,
/// over float, Half, Unorm16 and Unorm8; Surface and Covered<Surface> over float and Half.
template <class S>
concept FileSample = SampleType<S> && requires {
  { detail::file_sample<S>::code } -> std::convertible_to<SampleCode>;
  { detail::file_sample<S>::precision } -> std::convertible_to<Precision>;
  { detail::file_sample<S>::covered } -> std::convertible_to<bool>;
};

/// True when a file with this header holds samples of type S.
template <FileSample S>
constexpr bool holds_sample_type(const FieldHeader& h) noexcept {
  using F = detail::file_sample<S>;
  return h.code == F::code && h.covered == F::covered && h.precision == F::precision;
}

/// A loaded file: its slabs and its info. For a part file, rows outside the part are zero.
template <FileSample S>
struct FieldFile {
  std::vector<LightField<S, TwoPlane, Cpu<>>> slabs;
  FieldInfo info;
};

namespace detail {

[[noreturn]] inline void field_error(std::string_view who, const std::filesystem::path& p, const std::string& why) {
  std::string m("lightslab::");
  m.append(who).append(": ").append(p.string()).append(": ").append(why);
  throw Error(m);
}

inline std::optional<std::pair<SampleCode, bool>> parse_code(std::string_view s) noexcept {
  for (int c = 0; c < sample_code_count; ++c)
    for (bool cov : {false, true})
      if (s == code_name(static_cast<SampleCode>(c), cov)) return std::pair{static_cast<SampleCode>(c), cov};
  return std::nullopt;
}
inline std::optional<Precision> parse_precision(std::string_view s) noexcept {
  for (int p = 0; p < 4; ++p)
    if (s == precision_name(static_cast<Precision>(p))) return static_cast<Precision>(p);
  return std::nullopt;
}
inline OIIO::TypeDesc precision_type(Precision p) noexcept {
  switch (p) {
    case Precision::f32: return OIIO::TypeDesc::FLOAT;
    case Precision::f16: return OIIO::TypeDesc::HALF;
    default: return OIIO::TypeDesc::UINT;
  }
}

/// Why an info cannot be saved, or empty.
inline std::string check_info(const FieldInfo& info) {
  if (info.object.find('\0') != std::string::npos) return "FieldInfo::object contains a NUL byte";
  if (!std::isfinite(info.ior.x) || !std::isfinite(info.ior.y) || !std::isfinite(info.ior.z))
    return "FieldInfo::ior is not finite";
  if (info.max_bounces > static_cast<std::uint32_t>(std::numeric_limits<int>::max()))
    return "FieldInfo::max_bounces exceeds 2^31 - 1";
  if (info.part.count == 0 || info.part.index >= info.part.count) {
    std::ostringstream s;
    s << "FieldInfo::part: part index " << info.part.index << " is not below the part count " << info.part.count;
    return s.str();
  }
  if (info.part.count > static_cast<std::uint32_t>(std::numeric_limits<int>::max()))
    return "FieldInfo::part: part count exceeds 2^31 - 1";
  std::map<std::string, std::string> folded;
  for (const auto& [k, v] : info.extra) {
    if (k.empty() || k.size() > 200 || k.find('\0') != std::string::npos)
      return "FieldInfo::extra: key '" + k + "' must be 1 to 200 bytes without NUL";
    if (v.empty() || v.find('\0') != std::string::npos)
      return "FieldInfo::extra: value of '" + k + "' must be non-empty without NUL (OpenEXR readers drop empty strings)";
    std::string f = k;
    for (char& c : f) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
    if (auto [it, fresh] = folded.emplace(f, k); !fresh)
      return "FieldInfo::extra: keys '" + it->second + "' and '" + k + "' differ only in case";
  }
  return {};
}

/// Why a slab's grid cannot be stored (sizes), or empty. Adds its samples to `total`.
inline std::string check_slab_size(const TwoPlane& p, std::uint32_t k, std::uint64_t& total) {
  const Extents<4> e = p.extents();  // nu, nv, ns, nt
  std::ostringstream s;
  s << "slab " << k << ": ";
  if (e[0] == 0 || e[1] == 0 || e[2] == 0 || e[3] == 0) {
    s << field_key::st_resolution << " / " << field_key::uv_resolution << " must be at least 1 x 1";
    return s.str();
  }
  const std::uint64_t w = std::uint64_t{e[2]} * e[0], h = std::uint64_t{e[3]} * e[1];
  const std::uint64_t imax = static_cast<std::uint64_t>(std::numeric_limits<int>::max());
  if (w > imax || h > imax) {
    s << "atlas of " << w << " x " << h << " pixels (" << field_key::st_resolution << " (" << e[2] << ", " << e[3]
      << ") times " << field_key::uv_resolution << " (" << e[0] << ", " << e[1] << ")) is too large (above 2^31 - 1)";
    return s.str();
  }
  const std::uint64_t n = w * h;  // <= 2^62
  if (n > max_field_samples || total + n > max_field_samples) {
    s << "too many samples (" << field_key::st_resolution << " (" << e[2] << ", " << e[3] << ") times "
      << field_key::uv_resolution << " (" << e[0] << ", " << e[1] << "): " << n << " samples, "
      << total + n << " in the file so far; at most 2^34)";
    return s.str();
  }
  total += n;
  return {};
}

inline glm::ivec2 tile_size(std::uint32_t nu, std::uint32_t nv) noexcept {
  if (nu >= 8 && nv >= 8 && std::uint64_t{nu} * nv <= (std::uint64_t{1} << 20))
    return {static_cast<int>(nu), static_cast<int>(nv)};
  return {64, 64};
}

inline OIIO::TypeDesc v2i_type() { return OIIO::TypeDesc(OIIO::TypeDesc::INT, OIIO::TypeDesc::VEC2); }
inline OIIO::TypeDesc v2f_type() { return OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::VEC2); }
inline OIIO::TypeDesc v3f_type() {
  return OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::VEC3, OIIO::TypeDesc::VECTOR);
}

/// Sets ZIP compression, no time stamp, the part name and every metadata key of slab k of n
/// (the file-wide keys and the slab's parameterization) on a part's spec.
inline void put_slab_attributes(OIIO::ImageSpec& s, const std::string& part_name, const TwoPlane& p, std::uint32_t k,
                                std::uint32_t n, SampleCode code, bool covered, Precision precision,
                                const FieldInfo& info) {
  s.attribute("compression", "zip");
  s.attribute("DateTime", "");  // else OpenImageIO stamps the time, and equal fields give unequal files
  s.attribute("oiio:subimagename", part_name);
  s.attribute(field_key::version, field_format_version);
  s.attribute(field_key::code, std::string(code_name(code, covered)));
  s.attribute(field_key::precision, std::string(precision_name(precision)));
  s.attribute(field_key::parameterization, "two_plane");
  s.attribute(field_key::slab, static_cast<int>(k));
  s.attribute(field_key::slabs, static_cast<int>(n));
  const Frame& f = p.frame();
  s.attribute(field_key::frame_origin, v3f_type(), &f.origin.x);
  s.attribute(field_key::frame_x, v3f_type(), &f.x.x);
  s.attribute(field_key::frame_y, v3f_type(), &f.y.x);
  s.attribute(field_key::frame_z, v3f_type(), &f.z.x);
  const PlaneRect* planes[2] = {&p.st_plane(), &p.uv_plane()};
  const char* keys[2][4] = {{field_key::st_z, field_key::st_min, field_key::st_max, field_key::st_resolution},
                            {field_key::uv_z, field_key::uv_min, field_key::uv_max, field_key::uv_resolution}};
  for (int i = 0; i < 2; ++i) {
    const PlaneRect& r = *planes[i];
    s.attribute(keys[i][0], r.z);
    s.attribute(keys[i][1], v2f_type(), &r.min.x);
    s.attribute(keys[i][2], v2f_type(), &r.max.x);
    const int res[2] = {static_cast<int>(r.resolution.x), static_cast<int>(r.resolution.y)};
    s.attribute(keys[i][3], v2i_type(), res);
  }
  s.attribute(field_key::object, info.object);
  s.attribute(field_key::ior, v3f_type(), &info.ior.x);
  s.attribute(field_key::mirror, info.mirror ? 1 : 0);
  s.attribute(field_key::max_bounces, static_cast<int>(info.max_bounces));
  s.attribute(field_key::part, static_cast<int>(info.part.index));
  s.attribute(field_key::parts, static_cast<int>(info.part.count));
  for (const auto& [key, value] : info.extra) {
    std::string name(field_key::extra_prefix);
    name += key;
    s.attribute(name, value);
  }
}

/// The EXR spec of slab k of n; `display` is the display window shared by all parts (OpenEXR
/// requires one). Sizes checked before.
inline OIIO::ImageSpec slab_spec(const TwoPlane& p, std::uint32_t k, std::uint32_t n, glm::ivec2 display, SampleCode code,
                                 bool covered, Precision precision, const FieldInfo& info) {
  const Extents<4> e = p.extents();
  const int nu = static_cast<int>(e[0]), nv = static_cast<int>(e[1]);
  const int ns = static_cast<int>(e[2]), nt = static_cast<int>(e[3]);
  const std::vector<std::string> names = field_channel_names(code, covered);
  const RowRange rows = info.part.t_rows(e[3]);
  OIIO::ImageSpec s(ns * nu, nt * nv, static_cast<int>(names.size()), precision_type(precision));
  s.channelnames = names;
  s.alpha_channel = covered ? static_cast<int>(names.size()) - 1 : -1;
  s.full_x = 0;
  s.full_y = 0;
  s.full_width = display.x;
  s.full_height = display.y;
  s.x = 0;
  s.y = (nt - static_cast<int>(rows.end)) * nv;
  s.height = static_cast<int>(rows.end - rows.begin) * nv;
  const glm::ivec2 tile = tile_size(e[0], e[1]);
  s.tile_width = tile.x;
  s.tile_height = tile.y;
  s.tile_depth = 1;
  put_slab_attributes(s, "slab" + std::to_string(k), p, k, n, code, covered, precision, info);
  return s;
}

/// An EXR being written to a temporary file next to its destination. Unless commit() succeeds,
/// the destructor closes and removes the temporary, leaving the destination untouched.
class AtomicExr {
 public:
  AtomicExr(const std::filesystem::path& path, std::string_view who) : path_(path), who_(who) {
    static std::atomic<unsigned> counter{0};
    std::string name(1, '.');
    name.append(path.filename().string()).append(".tmp").append(std::to_string(::getpid()));
    name.append(1, '-').append(std::to_string(counter++)).append(".exr");
    tmp_ = path;
    tmp_.replace_filename(name);
  }
  AtomicExr(const AtomicExr&) = delete;
  AtomicExr& operator=(const AtomicExr&) = delete;
  ~AtomicExr() {
    if (committed_) return;
    if (out_) {
      out_->close();
      (void)out_->geterror();
      out_.reset();
    }
    if (opened_) {
      std::error_code ec;
      std::filesystem::remove(tmp_, ec);
    }
  }

  void open(std::span<const OIIO::ImageSpec> specs) {
    out_ = OIIO::ImageOutput::create("openexr");
    if (!out_) fail("no OpenEXR writer: " + OIIO::geterror());
    opened_ = true;  // a failed open may still have created the file
    if (!out_->open(tmp_.string(), static_cast<int>(specs.size()), specs.data())) fail("cannot create: " + out_->geterror());
  }
  void append(const OIIO::ImageSpec& spec) {
    if (!out_->open(tmp_.string(), spec, OIIO::ImageOutput::AppendSubimage)) fail("cannot add a part: " + out_->geterror());
  }
  void write_tiles(int x0, int x1, int y0, int y1, OIIO::TypeDesc type, const void* data) {
    if (!out_->write_tiles(x0, x1, y0, y1, 0, 1, type, data)) fail("cannot write pixels: " + out_->geterror());
  }
  void commit() {
    const bool closed = out_->close();
    if (!closed) fail("cannot finish the file: " + out_->geterror());
    out_.reset();
    // OpenImageIO's OpenEXR writer loses the errors of its last flush (a full disk gives a file
    // cut short and no error): sync what was written and check that every chunk is there.
    if (const std::string e = sync_file(tmp_); !e.empty()) fail(e);
    ExrCheckLimits whole;
    whole.chunks = true;
    if (const std::string e = exr_structure_problem(tmp_, whole); !e.empty())
      fail("the file was not completely written (is the disk full?): " + e);
    std::error_code ec;
    std::filesystem::rename(tmp_, path_, ec);
    if (ec) fail("cannot rename the temporary file into place: " + ec.message());
    sync_folder(path_.parent_path());
    committed_ = true;
  }
  [[noreturn]] void fail(const std::string& why) const { field_error(who_, path_, why); }

 private:
  std::filesystem::path path_, tmp_;
  std::string_view who_;
  std::unique_ptr<OIIO::ImageOutput> out_;
  bool opened_ = false, committed_ = false;
};

/// Reads typed attributes of one part's spec; each failure names the file, the part, the key.
class AttrReader {
 public:
  AttrReader(const OIIO::ImageSpec& spec, const std::filesystem::path& path, std::string_view who, std::string context)
      : spec_(spec), path_(path), who_(who), context_(std::move(context)) {}

  [[noreturn]] void fail(std::string_view key, const std::string& why) const {
    std::string m = context_;
    if (!key.empty()) m.append(key).append(": ");
    m.append(why);
    field_error(who_, path_, m);
  }
  const OIIO::ParamValue* find(const char* key) const {
    return spec_.find_attribute(key, OIIO::TypeDesc::UNKNOWN, /*casesensitive=*/true);
  }
  const OIIO::ParamValue& get(const char* key, OIIO::TypeDesc want, const char* want_name) const {
    const OIIO::ParamValue* p = find(key);
    if (!p) fail(key, "missing");
    const OIIO::TypeDesc t = p->type();
    if (t.basetype != want.basetype || t.aggregate != want.aggregate || t.arraylen != want.arraylen ||
        p->nvalues() != 1)
      fail(key, std::string("has type ") + t.c_str() + ", expected " + want_name);
    return *p;
  }
  int get_int(const char* key) const { return get(key, OIIO::TypeDesc::INT, "int").get<int>(); }
  float get_float(const char* key) const { return get(key, OIIO::TypeDesc::FLOAT, "float").get<float>(); }
  std::string get_string(const char* key) const {
    return std::string(get(key, OIIO::TypeDesc::STRING, "string").get<OIIO::ustring>().string());
  }
  glm::vec2 get_vec2(const char* key) const {
    const auto* v = static_cast<const float*>(get(key, v2f_type(), "float[2] (v2f)").data());
    return {v[0], v[1]};
  }
  glm::vec3 get_vec3(const char* key) const {
    const auto* v = static_cast<const float*>(get(key, v3f_type(), "float[3] (v3f)").data());
    return {v[0], v[1], v[2]};
  }
  glm::ivec2 get_ivec2(const char* key) const {
    const auto* v = static_cast<const int*>(get(key, v2i_type(), "int[2] (v2i)").data());
    return {v[0], v[1]};
  }
  const std::string& context() const noexcept { return context_; }

 private:
  const OIIO::ImageSpec& spec_;
  const std::filesystem::path& path_;
  std::string_view who_;
  std::string context_;
};

/// The file-wide part of one part's header.
struct CommonHeader {
  SampleCode code{};
  bool covered = false;
  Precision precision{};
  FieldStorage storage = FieldStorage::dense;
  std::uint32_t slabs = 0;
  FieldInfo info;
};

inline CommonHeader read_common(const AttrReader& a) {
  if (!a.find(field_key::version))
    a.fail(field_key::version, "missing (not a lightslab field file?)");
  const int version = a.get_int(field_key::version);
  if (version != field_format_version)
    a.fail(field_key::version, "unknown format version " + std::to_string(version) + " (this library reads version " +
                                   std::to_string(field_format_version) + ")");
  CommonHeader h;
  const std::string code = a.get_string(field_key::code);
  const auto c = parse_code(code);
  if (!c) a.fail(field_key::code, "unknown code '" + code + "'");
  h.code = c->first;
  h.covered = c->second;
  const std::string prec = a.get_string(field_key::precision);
  const auto p = parse_precision(prec);
  if (!p) a.fail(field_key::precision, "unknown precision '" + prec + "' (expected f32, f16, unorm16 or unorm8)");
  h.precision = *p;
  if (h.code == SampleCode::surface && (h.precision == Precision::unorm16 || h.precision == Precision::unorm8))
    a.fail(field_key::precision, "'" + prec + "' for " + code + " samples (a surface's distance has no fixed range: f32 or f16)");
  const std::string param = a.get_string(field_key::parameterization);
  if (param != "two_plane") a.fail(field_key::parameterization, "unknown parameterization '" + param + "'");
  const int slabs = a.get_int(field_key::slabs);
  if (slabs < 1 || static_cast<std::uint32_t>(slabs) > max_field_slabs)
    a.fail(field_key::slabs, std::to_string(slabs) + " slabs (must be 1 to " + std::to_string(max_field_slabs) + ")");
  h.slabs = static_cast<std::uint32_t>(slabs);
  // Absent in dense files.
  if (a.find(field_key::storage)) {
    const std::string storage = a.get_string(field_key::storage);
    if (storage == storage_name(FieldStorage::vq))
      h.storage = FieldStorage::vq;
    else if (storage != storage_name(FieldStorage::dense))
      a.fail(field_key::storage, "unknown storage '" + storage + "' (expected dense or vq)");
  }

  // OpenImageIO drops empty strings on reading: an absent object name is the empty one.
  if (a.find(field_key::object)) h.info.object = a.get_string(field_key::object);
  h.info.ior = a.get_vec3(field_key::ior);
  if (!std::isfinite(h.info.ior.x) || !std::isfinite(h.info.ior.y) || !std::isfinite(h.info.ior.z))
    a.fail(field_key::ior, "not finite");
  const int mirror = a.get_int(field_key::mirror);
  if (mirror != 0 && mirror != 1) a.fail(field_key::mirror, std::to_string(mirror) + " (must be 0 or 1)");
  h.info.mirror = mirror == 1;
  const int bounces = a.get_int(field_key::max_bounces);
  if (bounces < 0) a.fail(field_key::max_bounces, std::to_string(bounces) + " is negative");
  h.info.max_bounces = static_cast<std::uint32_t>(bounces);
  const int parts = a.get_int(field_key::parts);
  if (parts < 1) a.fail(field_key::parts, std::to_string(parts) + " (must be at least 1)");
  const int part = a.get_int(field_key::part);
  if (part < 0 || part >= parts)
    a.fail(field_key::part, "part index " + std::to_string(part) + " is not below " + field_key::parts + " = " +
                                std::to_string(parts));
  h.info.part = {static_cast<std::uint32_t>(part), static_cast<std::uint32_t>(parts)};
  return h;
}

/// The first file-wide key on which two parts differ, or nullptr.
inline const char* common_difference(const CommonHeader& a, const CommonHeader& b) {
  if (a.storage != b.storage) return field_key::storage;
  if (a.code != b.code || a.covered != b.covered) return field_key::code;
  if (a.precision != b.precision) return field_key::precision;
  if (a.slabs != b.slabs) return field_key::slabs;
  if (a.info.object != b.info.object) return field_key::object;
  if (a.info.ior != b.info.ior) return field_key::ior;
  if (a.info.mirror != b.info.mirror) return field_key::mirror;
  if (a.info.max_bounces != b.info.max_bounces) return field_key::max_bounces;
  if (a.info.part.index != b.info.part.index) return field_key::part;
  if (a.info.part.count != b.info.part.count) return field_key::parts;
  if (a.info.extra != b.info.extra) return "lightslab:extra:*";
  return nullptr;
}

/// Where one part's pixels sit in the file and how its channels map to the sample's (for a
/// dense file the slab's atlas; for a VQ file an index atlas or a codebook).
struct SlabLayout {
  int width = 0, height = 0;          ///< the full image (atlas, index atlas or codebook)
  int y_begin = 0, y_end = 0;         ///< the data window's rows
  int tile_height = 0;                ///< 0: scanlines
  int channels = 0;                   ///< channels in the part
  std::array<int, 4> display{};       ///< the part's display window: x, y, width, height
  std::array<int, 8> channel_of{};    ///< file channel of sample channel c
};

/// Samples in a block.
inline std::uint64_t block_samples(const Extents<4>& b) noexcept {
  return std::uint64_t{b[0]} * b[1] * b[2] * b[3];
}

/// An open field file (dense or VQ) whose header has been read and checked against its parts.
class FieldReader {
 public:
  FieldReader(const std::filesystem::path& path, std::string_view who) : path_(path), who_(who) {
    in_ = OIIO::ImageInput::create("openexr");
    if (!in_) fail("no OpenEXR reader: " + OIIO::geterror());
    // OpenEXR allocates what a header declares: check it against the file's size first.
    if (std::string why = exr_structure_problem(path); !why.empty()) fail(why);
    OIIO::ImageSpec first;
    if (!in_->open(path.string(), first)) fail("cannot open as OpenEXR: " + in_->geterror());
    std::error_code ec;
    file_bytes_ = std::filesystem::file_size(path, ec);
    if (ec) fail("cannot stat: " + ec.message());
    read_header();
  }
  FieldReader(const FieldReader&) = delete;
  FieldReader& operator=(const FieldReader&) = delete;
  ~FieldReader() {
    if (in_) {
      in_->close();
      (void)in_->geterror();
    }
  }

  const FieldHeader& header() const noexcept { return header_; }
  [[noreturn]] void fail(const std::string& why) const { field_error(who_, path_, why); }

  /// Refuses to allocate `bytes` for the file's samples beyond what `limits` allow.
  void check_allocation(std::uint64_t bytes, const ReadLimits& limits) const {
    auto mib = [](std::uint64_t b) {
      std::ostringstream s;
      s.precision(4);
      s << double(b) / double(1 << 20) << " MiB";
      return s.str();
    };
    if (bytes > limits.max_bytes)
      fail("the field needs " + mib(bytes) + " of memory, more than the " + mib(limits.max_bytes) +
           " a load may take (ReadLimits::max_bytes" +
           (limits.max_bytes == physical_memory_bytes() ? ": this machine's memory)" : ")"));
    const std::uint64_t slack = std::uint64_t{1} << 20;
    if (bytes > slack && bytes / limits.max_expansion > file_bytes_)
      fail("the header claims " + mib(bytes) + " of samples, but the file has only " + std::to_string(file_bytes_) +
           " bytes: more than " + std::to_string(limits.max_expansion) +
           " times as much as any lossless compression gives (ReadLimits::max_expansion): a corrupt header");
  }

  /// Refuses a file stored otherwise than `want`, naming the function that loads it.
  void require_storage(FieldStorage want) const {
    if (header_.storage == want) return;
    if (header_.storage == FieldStorage::vq)
      fail(std::string(field_key::storage) +
           ": the file holds a vector-quantized (VQ) field, not a dense one; load it with load_vq_field "
           "(lightslab/io/vq_file.hpp)");
    fail(std::string(field_key::storage) +
         ": the file holds a dense field, not a vector-quantized (VQ) one; load it with load_field");
  }

  /// Refuses a file whose samples are not of type S.
  template <FileSample S>
  void require_type() const {
    using F = file_sample<S>;
    if (header_.code != F::code || header_.covered != F::covered)
      fail(std::string(field_key::code) + ": the file holds " + std::string(code_name(header_.code, header_.covered)) +
           " samples, not the requested " + std::string(code_name(F::code, F::covered)));
    if (header_.precision != F::precision)
      fail(std::string(field_key::precision) + ": the file holds " + std::string(precision_name(header_.precision)) +
           " samples, not the requested " + std::string(precision_name(F::precision)));
  }

  /// Part (subimage) i's layout: slab i of a dense file; of a VQ file, slab k's index atlas is
  /// part 2k and its codebook part 2k + 1.
  const SlabLayout& layout(std::uint32_t part) const noexcept { return layouts_[part]; }
  /// Rows to read from a part at a time: a row of tiles, or 64 scanlines (at most its rows).
  int band_rows(std::uint32_t part) const noexcept {
    const SlabLayout& L = layouts_[part];
    return std::min(L.tile_height > 0 ? L.tile_height : 64, L.y_end - L.y_begin);
  }
  /// Reads rows [y0, y1) of a part, every column and channel in file order, as `type`, into
  /// buf. @pre y0 is the part's first row plus a multiple of band_rows(part), y1 is y0 plus
  /// band_rows(part) or the part's last row + 1. `what` names the part in an error.
  void read_rows(std::uint32_t part, int y0, int y1, OIIO::TypeDesc type, void* buf, const std::string& what) {
    const SlabLayout& L = layouts_[part];
    const int sub = static_cast<int>(part);
    const bool ok = L.tile_height > 0
                        ? in_->read_tiles(sub, 0, 0, L.width, y0, y1, 0, 1, 0, L.channels, type, buf)
                        : in_->read_scanlines(sub, 0, y0, y1, 0, 0, L.channels, type, buf);
    if (!ok) {
      std::string why = in_->geterror();
      fail(what + ": cannot read pixel rows " + std::to_string(y0) + " to " + std::to_string(y1) + ": " +
           (why.empty() ? std::string("read failed") : why));
    }
  }

  /// Reads slab k's rows (the part's) into `field`, whose parameterization is the header's.
  /// @pre a dense file (require_storage)
  template <FileSample S>
  void read_slab(std::uint32_t k, LightField<S, TwoPlane, Cpu<>>& field) {
    using F = file_sample<S>;
    using T = typename sample_traits<S>::scalar_type;
    using FT = typename F::file_type;
    constexpr std::size_t C = sample_traits<S>::channels;
    static_assert(sizeof(S) == C * sizeof(T), "a file sample must be C packed scalars");
    const SlabLayout& L = layouts_[k];
    const Extents<4> e = field.extents();
    const std::uint32_t nu = e[0], nv = e[1], ns = e[2];
    const std::uint32_t H = static_cast<std::uint32_t>(L.height);
    const int band = band_rows(k);
    const std::vector<std::string> names = field_channel_names(F::code, F::covered);
    std::vector<FT> buf;
    try {
      buf.resize(static_cast<std::size_t>(L.width) * static_cast<std::size_t>(band) * C);
    } catch (const std::bad_alloc&) {
      fail("slab " + std::to_string(k) + ": out of memory for a band of pixels");
    }
    auto& storage = field.storage();
    for (int y0 = L.y_begin; y0 < L.y_end; y0 += band) {
      const int y1 = std::min(y0 + band, L.y_end);
      read_rows(k, y0, y1, F::type(), buf.data(), "slab " + std::to_string(k));
      const FT* px = buf.data();
      for (int y = y0; y < y1; ++y) {
        const std::uint32_t r = H - 1u - static_cast<std::uint32_t>(y);
        const std::uint32_t t = r / nv, v = r % nv;
        for (std::uint32_t s = 0; s < ns; ++s) {
          S* dst = storage.data() + storage.offset({0, v, s, t});
          for (std::uint32_t u = 0; u < nu; ++u, px += C) {
            std::array<T, C> ch;
            for (std::size_t c = 0; c < C; ++c) {
              const FT f = px[L.channel_of[c]];
              if (!F::valid(f)) {
                std::ostringstream m;
                m << "slab " << k << ", sample (u,v,s,t) = (" << u << ", " << v << ", " << s << ", " << t
                  << "), channel " << names[c] << ": " << F::invalid_why;
                fail(m.str());
              }
              ch[c] = F::get(f);
            }
            dst[u] = std::bit_cast<S>(ch);
          }
        }
      }
    }
  }

 private:
  static void read_extras(const AttrReader& a, const OIIO::ImageSpec& spec, FieldInfo& info) {
    for (const OIIO::ParamValue& p : spec.extra_attribs) {
      const std::string name = p.name().string();
      if (name.rfind(field_key::extra_prefix, 0) != 0) continue;
      const std::string key = name.substr(field_key::extra_prefix.size());
      if (p.type() != OIIO::TypeDesc::STRING || p.nvalues() != 1) a.fail(name, "has a non-string value");
      if (key.empty()) a.fail(name, "empty key");
      info.extra[key] = std::string(p.get<OIIO::ustring>().string());
    }
  }

  bool vq() const noexcept { return header_.storage == FieldStorage::vq; }
  /// How errors name part i: "slab k: " (dense), "slab k indices: " or "slab k codebook: " (VQ).
  std::string part_context(std::uint32_t i) const {
    if (!vq()) return "slab " + std::to_string(i) + ": ";
    return "slab " + std::to_string(i / 2) + (i % 2 ? " codebook: " : " indices: ");
  }
  std::string slab_count_claim(std::uint32_t slabs) const {
    std::string m = std::string(field_key::slabs) + " says " + std::to_string(slabs) + " slabs";
    if (vq()) m += " (" + std::to_string(2 * std::uint64_t{slabs}) + " parts: an index part and a codebook part each)";
    return m;
  }

  void read_header() {
    CommonHeader first;
    std::uint64_t total = 0, codebook_total = 0;
    std::uint32_t n_parts = 1;  // known once part 0 is read
    for (std::uint32_t i = 0; i < n_parts; ++i) {
      if (i > 0 && !in_->seek_subimage(static_cast<int>(i), 0)) {
        (void)in_->geterror();
        fail(slab_count_claim(first.slabs) + " but the file has only " + std::to_string(i) + " parts (subimages)");
      }
      const OIIO::ImageSpec spec = in_->spec();
      // File-wide keys of part 0 are reported without a slab, those of later parts with theirs.
      const AttrReader file_wide(spec, path_, who_, i == 0 ? std::string() : part_context(i));
      CommonHeader c = read_common(file_wide);
      read_extras(file_wide, spec, c.info);
      if (i == 0) {
        first = c;
        header_.code = c.code;
        header_.covered = c.covered;
        header_.precision = c.precision;
        header_.storage = c.storage;
        header_.info = c.info;
        n_parts = vq() ? 2 * c.slabs : c.slabs;
        if (vq() && !c.info.part.whole())
          file_wide.fail(field_key::parts, "part " + std::to_string(c.info.part.index) + " of " +
                                               std::to_string(c.info.part.count) +
                                               ": a VQ field file holds a whole field (part 0 of 1)");
      } else if (const char* key = common_difference(c, first)) {
        file_wide.fail(key, vq() ? "differs from the first part's (slab 0 indices)" : "differs from slab 0's");
      }
      const AttrReader a(spec, path_, who_, part_context(i));
      const std::uint32_t k = vq() ? i / 2 : i;
      const int index = a.get_int(field_key::slab);
      if (index != static_cast<int>(k)) a.fail(field_key::slab, std::to_string(index) + " in part " + std::to_string(i));
      if (vq()) {
        read_vq_part(file_wide, a, spec, i, total, codebook_total);
      } else {
        header_.slabs.push_back(read_plane(a, total));
        layouts_.push_back(read_layout(a, spec, header_.slabs.back()));
      }
    }
    if (in_->seek_subimage(static_cast<int>(n_parts), 0))
      fail(slab_count_claim(first.slabs) + " but the file has more parts");
    (void)in_->geterror();
    std::array<int, 4> display{0, 0, 0, 0};
    for (const SlabLayout& L : layouts_) {
      display[2] = std::max(display[2], L.width);
      display[3] = std::max(display[3], L.height);
    }
    for (std::size_t i = 0; i < layouts_.size(); ++i)
      if (layouts_[i].display != display) {
        const auto& d = layouts_[i].display;
        std::ostringstream m;
        m << part_context(static_cast<std::uint32_t>(i)) << "display window " << d[2] << " x " << d[3] << " at ("
          << d[0] << ", " << d[1] << ") differs from the largest ";
        if (vq())
          m << "image of the parts (index atlases and codebooks)";
        else
          m << "atlas of the slabs' " << field_key::st_resolution << " times " << field_key::uv_resolution;
        m << ", " << display[2] << " x " << display[3] << " at (0, 0)";
        fail(m.str());
      }
  }

  TwoPlane read_plane(const AttrReader& a, std::uint64_t& total) const {
    Frame f;
    f.origin = a.get_vec3(field_key::frame_origin);
    f.x = a.get_vec3(field_key::frame_x);
    f.y = a.get_vec3(field_key::frame_y);
    f.z = a.get_vec3(field_key::frame_z);
    PlaneRect planes[2];
    const char* keys[2][4] = {{field_key::st_z, field_key::st_min, field_key::st_max, field_key::st_resolution},
                              {field_key::uv_z, field_key::uv_min, field_key::uv_max, field_key::uv_resolution}};
    for (int i = 0; i < 2; ++i) {
      planes[i].z = a.get_float(keys[i][0]);
      planes[i].min = a.get_vec2(keys[i][1]);
      planes[i].max = a.get_vec2(keys[i][2]);
      const glm::ivec2 res = a.get_ivec2(keys[i][3]);
      if (res.x < 1 || res.y < 1)
        a.fail(keys[i][3], "(" + std::to_string(res.x) + ", " + std::to_string(res.y) + ") must be at least (1, 1)");
      planes[i].resolution = {static_cast<std::uint32_t>(res.x), static_cast<std::uint32_t>(res.y)};
    }
    // Sizes, before anything is derived from them (each resolution is below 2^31).
    const std::uint64_t nu = planes[1].resolution.x, nv = planes[1].resolution.y;
    const std::uint64_t ns = planes[0].resolution.x, nt = planes[0].resolution.y;
    const std::uint64_t w = ns * nu, h = nt * nv;
    const std::uint64_t imax = static_cast<std::uint64_t>(std::numeric_limits<int>::max());
    if (w > imax || h > imax || w * h > max_field_samples || total + w * h > max_field_samples) {
      std::ostringstream s;
      s << field_key::st_resolution << " (" << ns << ", " << nt << ") and " << field_key::uv_resolution << " (" << nu
        << ", " << nv << "): field too large (atlas " << w << " x " << h
        << "; at most 2^31 - 1 pixels a side and 2^34 samples in the file)";
      a.fail("", s.str());
    }
    total += w * h;
    if (header_.info.part.count > nt)
      a.fail(field_key::parts, std::to_string(header_.info.part.count) + " parts exceed the slab's " +
                                   std::to_string(nt) + " t rows");
    std::optional<TwoPlane> p;
    try {
      p.emplace(f, planes[0], planes[1]);
    } catch (const Error& err) {
      a.fail("lightslab:frame.*, lightslab:st.*, lightslab:uv.*", std::string("invalid slab: ") + err.what());
    }
    return *p;
  }

  static void check_flat(const AttrReader& a, const OIIO::ImageSpec& spec) {
    if (spec.deep || spec.depth != 1 || spec.full_depth != 1 || spec.z != 0 || spec.full_z != 0)
      a.fail("", "not a flat 2D image");
  }

  /// The display window, tiles and channels of a part whose data window is checked; `expected`
  /// says which channels the part needs, `type_of` what its pixel type follows.
  static void finish_layout(const AttrReader& a, const OIIO::ImageSpec& spec, SlabLayout& L,
                            const std::vector<std::string>& names, OIIO::TypeDesc type, const std::string& expected,
                            const std::string& type_of) {
    auto refuse = [&](const std::string& why) { a.fail("", why); };
    L.display = {spec.full_x, spec.full_y, spec.full_width, spec.full_height};
    if (spec.tile_width < 0 || spec.tile_height < 0 || (spec.tile_width > 0) != (spec.tile_height > 0) ||
        spec.tile_depth > 1)
      refuse("invalid tile size");
    L.tile_height = spec.tile_width > 0 ? spec.tile_height : 0;
    auto list = [](const std::vector<std::string>& v) {
      std::string r;
      for (const std::string& n : v) r.append(r.empty() ? "" : ", ").append(n);
      return r;
    };
    if (spec.nchannels != static_cast<int>(names.size()) || spec.channelnames.size() != names.size())
      refuse("channels: the file has " + std::to_string(spec.nchannels) + " (" + list(spec.channelnames) + "); " +
             expected + list(names));
    L.channels = spec.nchannels;
    for (std::size_t c = 0; c < names.size(); ++c) {
      int found = -1;
      for (std::size_t j = 0; j < spec.channelnames.size(); ++j)
        if (spec.channelnames[j] == names[c]) found = static_cast<int>(j);
      if (found < 0)
        refuse("channels: '" + names[c] + "' is missing (the file has " + list(spec.channelnames) + "); " + expected +
               list(names));
      L.channel_of[c] = found;
      const OIIO::TypeDesc t = spec.channelformat(found);
      if (t != type)
        refuse("channel " + names[c] + ": pixel type " + t.c_str() + " does not match " + type_of + " (needs " +
               type.c_str() + ")");
    }
  }

  /// What the channels of a part holding samples need, and what their type follows.
  std::string sample_channels_expected() const {
    return std::string(code_name(header_.code, header_.covered)) + " needs channels ";
  }
  std::string sample_type_of() const {
    return std::string(field_key::precision) + " " + std::string(precision_name(header_.precision));
  }

  SlabLayout read_layout(const AttrReader& a, const OIIO::ImageSpec& spec, const TwoPlane& p) const {
    const Extents<4> e = p.extents();
    SlabLayout L;
    L.width = static_cast<int>(e[2] * e[0]);
    L.height = static_cast<int>(e[3] * e[1]);
    const RowRange rows = header_.info.part.t_rows(e[3]);
    L.y_begin = static_cast<int>((e[3] - rows.end) * e[1]);
    L.y_end = static_cast<int>((e[3] - rows.begin) * e[1]);
    check_flat(a, spec);
    if (spec.x != 0 || spec.width != L.width || spec.y != L.y_begin || spec.height != L.y_end - L.y_begin) {
      std::ostringstream s;
      s << "data window " << spec.width << " x " << spec.height << " at (" << spec.x << ", " << spec.y
        << ") differs from the rows of " << field_key::part << " " << header_.info.part.index << " of "
        << header_.info.part.count << " in the atlas of " << field_key::st_resolution << " (" << e[2] << ", " << e[3]
        << ") times " << field_key::uv_resolution << " (" << e[0] << ", " << e[1] << "): " << L.width << " x "
        << (L.y_end - L.y_begin) << " at (0, " << L.y_begin << ")";
      a.fail("", s.str());
    }
    finish_layout(a, spec, L, field_channel_names(header_.code, header_.covered), precision_type(header_.precision),
                  sample_channels_expected(), sample_type_of());
    return L;
  }

  // ---- VQ files: parts 2k (slab k's index atlas) and 2k + 1 (its codebook) ---------------------

  /// The block shape and index width, file-wide; checked on every part.
  static VqHeader read_vq_common(const AttrReader& a) {
    VqHeader v;
    const int bits = a.get_int(field_key::vq_index_bits);
    if (bits != 8 && bits != 16 && bits != 32)
      a.fail(field_key::vq_index_bits, std::to_string(bits) + " (must be 8, 16 or 32)");
    v.index_bits = static_cast<std::uint32_t>(bits);
    const char* keys[2] = {field_key::vq_block_uv, field_key::vq_block_st};
    for (int i = 0; i < 2; ++i) {
      const glm::ivec2 b = a.get_ivec2(keys[i]);
      if (b.x < 1 || b.y < 1)
        a.fail(keys[i], "(" + std::to_string(b.x) + ", " + std::to_string(b.y) + ") must be at least (1, 1)");
      v.block[2 * i] = static_cast<std::uint32_t>(b.x);
      v.block[2 * i + 1] = static_cast<std::uint32_t>(b.y);
    }
    std::uint64_t n = 1;
    for (const std::uint32_t b : v.block) {
      n *= b;  // below 2^20 * 2^31
      if (n > max_vq_block_samples) {
        std::ostringstream s;
        s << "blocks of (" << v.block[0] << ", " << v.block[1] << ", " << v.block[2] << ", " << v.block[3]
          << ") samples: more than 2^20 samples a block";
        a.fail("lightslab:vq.block.*", s.str());
      }
    }
    return v;
  }

  std::string block_desc() const {
    const Extents<4>& b = header_.vq.block;
    std::ostringstream s;
    s << field_key::vq_block_uv << " (" << b[0] << ", " << b[1] << ") and " << field_key::vq_block_st << " (" << b[2]
      << ", " << b[3] << ")";
    return s.str();
  }

  void read_vq_part(const AttrReader& file_wide, const AttrReader& a, const OIIO::ImageSpec& spec, std::uint32_t i,
                    std::uint64_t& total, std::uint64_t& codebook_total) {
    const std::uint32_t k = i / 2;
    const bool codebook = i % 2 == 1;
    const VqHeader v = read_vq_common(file_wide);
    if (i == 0) {
      header_.vq.block = v.block;
      header_.vq.index_bits = v.index_bits;
    } else if (v.index_bits != header_.vq.index_bits) {
      file_wide.fail(field_key::vq_index_bits, "differs from the first part's (slab 0 indices)");
    } else if (v.block[0] != header_.vq.block[0] || v.block[1] != header_.vq.block[1]) {
      file_wide.fail(field_key::vq_block_uv, "differs from the first part's (slab 0 indices)");
    } else if (v.block != header_.vq.block) {
      file_wide.fail(field_key::vq_block_st, "differs from the first part's (slab 0 indices)");
    }
    const std::string want = "slab" + std::to_string(k) + (codebook ? ".codebook" : ".indices");
    const std::string name = spec.get_string_attribute("oiio:subimagename");
    if (name != want)
      a.fail("", "part name '" + name + "' where '" + want +
                     "' belongs (a VQ file holds each slab's index part, then its codebook part)");
    const int kk = a.get_int(field_key::vq_codebook_size);
    const std::uint64_t max_k = std::uint64_t{1} << header_.vq.index_bits;
    if (kk < 1 || static_cast<std::uint64_t>(kk) > max_k)
      a.fail(field_key::vq_codebook_size, std::to_string(kk) + " codewords (must be 1 to " + std::to_string(max_k) +
                                              " for " + field_key::vq_index_bits + " " +
                                              std::to_string(header_.vq.index_bits) + ")");
    const auto K = static_cast<std::uint64_t>(kk);
    if (!codebook) {
      header_.slabs.push_back(read_plane(a, total));
      header_.vq.codebook_sizes.push_back(K);
      VqIndexCoding coding = VqIndexCoding::atlas;  // files without the key: atlas
      if (a.find(field_key::vq_index_coding)) {
        const std::string coding_name = a.get_string(field_key::vq_index_coding);
        bool known = false;
        for (const VqIndexCoding c : {VqIndexCoding::atlas, VqIndexCoding::zstd, VqIndexCoding::zstd_planes})
          if (coding_name == index_coding_name(c)) {
            coding = c;
            known = true;
          }
        if (!known) a.fail(field_key::vq_index_coding, "unknown index coding '" + coding_name +
                                                  "' (expected atlas, zstd or zstd-planes)");
      }
      header_.vq.index_codings.push_back(coding);
      if (coding == VqIndexCoding::atlas) {
        if (a.find(field_key::vq_index_stream_bytes))
          a.fail(field_key::vq_index_stream_bytes, "set, but the index coding is atlas (no stream)");
        header_.vq.stream_bytes.push_back(0);
        layouts_.push_back(read_index_layout(a, spec, header_.slabs.back()));
      } else {
        const int bytes = a.get_int(field_key::vq_index_stream_bytes);
        if (bytes < 1) a.fail(field_key::vq_index_stream_bytes, std::to_string(bytes) + " (must be at least 1)");
        header_.vq.stream_bytes.push_back(static_cast<std::uint64_t>(bytes));
        layouts_.push_back(read_stream_layout(a, spec, static_cast<std::uint64_t>(bytes)));
      }
      return;
    }
    std::uint64_t unused = 0;
    if (!(read_plane(a, unused) == header_.slabs.back()))
      a.fail("lightslab:frame.*, lightslab:st.*, lightslab:uv.*", "differ from the slab's index part");
    if (K != header_.vq.codebook_sizes.back())
      a.fail(field_key::vq_codebook_size, std::to_string(K) + " differs from the slab's index part (" +
                                              std::to_string(header_.vq.codebook_sizes.back()) + ")");
    const std::uint64_t n = K * block_samples(header_.vq.block);  // below 2^31 * 2^20
    if (n > max_field_samples || codebook_total + n > max_field_samples)
      a.fail(field_key::vq_codebook_size, std::to_string(K) + " codewords of " +
                                              std::to_string(block_samples(header_.vq.block)) +
                                              " samples: codebooks too large (" + std::to_string(codebook_total + n) +
                                              " samples in the file so far; at most 2^34)");
    codebook_total += n;
    layouts_.push_back(read_codebook_layout(a, spec, K));
  }

  /// The layout of a VQ part that is one whole w x h image at (0, 0), checked against spec:
  /// refused, saying what the image should be (`what`), when it is not.
  static SlabLayout whole_image_layout(const AttrReader& a, const OIIO::ImageSpec& spec, int w, int h,
                                       const std::string& what) {
    SlabLayout L;
    L.width = w;
    L.height = h;
    L.y_begin = 0;
    L.y_end = L.height;
    check_flat(a, spec);
    if (spec.x != 0 || spec.y != 0 || spec.width != L.width || spec.height != L.height) {
      std::ostringstream s;
      s << "data window " << spec.width << " x " << spec.height << " at (" << spec.x << ", " << spec.y
        << ") differs from " << what << ": " << L.width << " x " << L.height << " at (0, 0)";
      a.fail("", s.str());
    }
    return L;
  }

  SlabLayout read_index_layout(const AttrReader& a, const OIIO::ImageSpec& spec, const TwoPlane& p) const {
    const Extents<4> e = p.extents(), b = header_.vq.block;
    Extents<4> n{};
    for (std::size_t d = 0; d < 4; ++d) n[d] = e[d] / b[d] + (e[d] % b[d] != 0 ? 1u : 0u);
    std::ostringstream what;
    what << "the index atlas of " << field_key::st_resolution << " (" << e[2] << ", " << e[3] << ") times "
         << field_key::uv_resolution << " (" << e[0] << ", " << e[1] << ") in blocks of " << block_desc();
    SlabLayout L = whole_image_layout(a, spec, static_cast<int>(n[2] * n[0]), static_cast<int>(n[3] * n[1]),  // at most the atlas's
                                      what.str());
    finish_layout(a, spec, L, {std::string(vq_index_channel)}, OIIO::TypeDesc::UINT, "an index part needs channel ",
                  "a VQ index");
    return L;
  }

  SlabLayout read_stream_layout(const AttrReader& a, const OIIO::ImageSpec& spec, std::uint64_t bytes) const {
    const glm::ivec2 e = vq_stream_extent(bytes);
    std::ostringstream what;
    what << "the zstd stream of " << field_key::vq_index_stream_bytes << " " << bytes
         << " bytes in 4-byte pixels, rows of " << vq_stream_width;
    SlabLayout L = whole_image_layout(a, spec, e.x, e.y, what.str());
    finish_layout(a, spec, L, {std::string(vq_stream_channel)}, OIIO::TypeDesc::UINT,
                  "a zstd index part needs channel ", "a zstd stream");
    return L;
  }

  SlabLayout read_codebook_layout(const AttrReader& a, const OIIO::ImageSpec& spec, std::uint64_t K) const {
    const std::uint64_t V = block_samples(header_.vq.block);
    std::ostringstream what;
    what << "the codebook of " << field_key::vq_codebook_size << " " << K << " codewords (columns) by the " << V
         << " samples of a block (rows: the parity tables; " << block_desc() << ")";
    SlabLayout L = whole_image_layout(a, spec, static_cast<int>(K), static_cast<int>(V),  // an int attribute; at most 2^20
                                      what.str());
    finish_layout(a, spec, L, field_channel_names(header_.code, header_.covered), precision_type(header_.precision),
                  sample_channels_expected(), sample_type_of());
    return L;
  }

  std::filesystem::path path_;
  std::string_view who_;
  std::uint64_t file_bytes_ = 0;
  std::unique_ptr<OIIO::ImageInput> in_;
  FieldHeader header_;
  std::vector<SlabLayout> layouts_;  ///< per part (subimage)
};

template <FileSample S>
std::vector<LightField<S, TwoPlane, Cpu<>>> allocate_slabs(const FieldReader& r, const ReadLimits& limits) {
  std::uint64_t bytes = 0;
  for (const TwoPlane& p : r.header().slabs) {
    const auto e = p.extents();
    bytes += std::uint64_t{e[0]} * e[1] * e[2] * e[3] * sizeof(S);  // each below 2^34 samples: no overflow
  }
  r.check_allocation(bytes, limits);
  std::vector<LightField<S, TwoPlane, Cpu<>>> slabs;
  slabs.reserve(r.header().slabs.size());
  for (std::size_t k = 0; k < r.header().slabs.size(); ++k) {
    try {
      slabs.emplace_back(r.header().slabs[k]);
    } catch (const Error& e) {
      r.fail("slab " + std::to_string(k) + ": " + e.what());
    } catch (const std::bad_alloc&) {
      r.fail("slab " + std::to_string(k) + ": out of memory");
    }
  }
  return slabs;
}

/// The first field (other than the part index) on which two headers differ, or empty.
inline std::string header_difference(const FieldHeader& a, const FieldHeader& b) {
  if (a.storage != b.storage || a.vq != b.vq) return field_key::storage;
  if (a.code != b.code || a.covered != b.covered) return field_key::code;
  if (a.precision != b.precision) return field_key::precision;
  if (a.slabs.size() != b.slabs.size()) return field_key::slabs;
  for (std::size_t k = 0; k < a.slabs.size(); ++k) {
    if (a.slabs[k] == b.slabs[k]) continue;
    const std::string slab = "slab " + std::to_string(k) + " ";
    if (!(a.slabs[k].frame() == b.slabs[k].frame())) return slab + "lightslab:frame.*";
    if (!(a.slabs[k].st_plane() == b.slabs[k].st_plane())) return slab + "lightslab:st.*";
    return slab + "lightslab:uv.*";
  }
  if (a.info.part.count != b.info.part.count) return field_key::parts;
  if (a.info.object != b.info.object) return field_key::object;
  if (a.info.ior != b.info.ior) return field_key::ior;
  if (a.info.mirror != b.info.mirror) return field_key::mirror;
  if (a.info.max_bounces != b.info.max_bounces) return field_key::max_bounces;
  if (a.info.extra != b.info.extra) return "lightslab:extra:*";
  return {};
}

}  // namespace detail

/// Saves slabs (at least one, all of sample type S) with their info, atomically. When
/// info.part is not {0, 1}, only that part's t rows are saved (see the file comment).
/// @throws Error naming the file: no slabs, an invalid info, too large a field, more parts than
///         some slab's t rows, a NaN or infinite float/half value, or any I/O failure. The
///         destination is then untouched and no temporary file remains.
template <FileSample S>
void save_field(const std::filesystem::path& path, std::span<const LightField<S, TwoPlane, Cpu<>>> slabs,
                const FieldInfo& info = {}) {
  constexpr std::string_view who = "save_field";
  using F = detail::file_sample<S>;
  using T = typename sample_traits<S>::scalar_type;
  using FT = typename F::file_type;
  constexpr std::size_t C = sample_traits<S>::channels;
  static_assert(sizeof(S) == C * sizeof(T), "a file sample must be C packed scalars");

  if (slabs.empty()) detail::field_error(who, path, "no slabs to save");
  if (slabs.size() > max_field_slabs)
    detail::field_error(who, path,
                        std::to_string(slabs.size()) + " slabs (at most " + std::to_string(max_field_slabs) + ")");
  if (std::string why = detail::check_info(info); !why.empty()) detail::field_error(who, path, why);
  std::uint64_t total = 0;
  glm::ivec2 display{0, 0};
  for (std::size_t k = 0; k < slabs.size(); ++k) {
    const TwoPlane& p = slabs[k].param();
    if (std::string why = detail::check_slab_size(p, static_cast<std::uint32_t>(k), total); !why.empty())
      detail::field_error(who, path, why);
    if (info.part.count > p.extents()[3])
      detail::field_error(who, path, "FieldInfo::part: " + std::to_string(info.part.count) + " parts exceed slab " +
                                         std::to_string(k) + "'s " + std::to_string(p.extents()[3]) +
                                         " t rows (an EXR part cannot be empty)");
    const Extents<4> e = p.extents();
    display.x = std::max(display.x, static_cast<int>(e[2] * e[0]));
    display.y = std::max(display.y, static_cast<int>(e[3] * e[1]));
  }
  std::vector<OIIO::ImageSpec> specs;
  for (std::size_t k = 0; k < slabs.size(); ++k)
    specs.push_back(detail::slab_spec(slabs[k].param(), static_cast<std::uint32_t>(k),
                                      static_cast<std::uint32_t>(slabs.size()), display, F::code, F::covered,
                                      F::precision, info));
  const std::vector<std::string> names = field_channel_names(F::code, F::covered);

  detail::AtomicExr file(path, who);
  file.open(specs);
  for (std::size_t k = 0; k < slabs.size(); ++k) {
    if (k > 0) file.append(specs[k]);
    const OIIO::ImageSpec& spec = specs[k];
    const auto& storage = slabs[k].storage();
    const Extents<4> e = slabs[k].extents();
    const std::uint32_t nu = e[0], nv = e[1], ns = e[2];
    const std::uint32_t H = e[3] * nv;
    const int y_end = spec.y + spec.height;
    std::vector<FT> buf;
    try {
      const auto rows = static_cast<std::size_t>(std::min(spec.tile_height, spec.height));
      buf.resize(static_cast<std::size_t>(spec.width) * rows * C);
    } catch (const std::bad_alloc&) {
      file.fail("slab " + std::to_string(k) + ": out of memory for a band of pixels");
    }
    for (int y0 = spec.y; y0 < y_end; y0 += spec.tile_height) {
      const int y1 = std::min(y0 + spec.tile_height, y_end);
      FT* px = buf.data();
      for (int y = y0; y < y1; ++y) {
        const std::uint32_t r = H - 1u - static_cast<std::uint32_t>(y);
        const std::uint32_t t = r / nv, v = r % nv;
        for (std::uint32_t s = 0; s < ns; ++s) {
          const S* src = storage.data() + storage.offset({0, v, s, t});
          for (std::uint32_t u = 0; u < nu; ++u) {
            const auto ch = std::bit_cast<std::array<T, C>>(src[u]);
            for (std::size_t c = 0; c < C; ++c) {
              const FT f = F::put(ch[c]);
              if (!F::valid(f)) {
                std::ostringstream m;
                m << "slab " << k << ", sample (u,v,s,t) = (" << u << ", " << v << ", " << s << ", " << t
                  << "), channel " << names[c] << ": " << F::invalid_why << " (a field file holds finite values only)";
                file.fail(m.str());
              }
              *px++ = f;
            }
          }
        }
      }
      file.write_tiles(0, spec.width, y0, y1, F::type(), buf.data());
    }
  }
  file.commit();
}

/// Saves one slab.
template <FileSample S>
void save_field(const std::filesystem::path& path, const LightField<S, TwoPlane, Cpu<>>& slab, const FieldInfo& info = {}) {
  save_field<S>(path, std::span<const LightField<S, TwoPlane, Cpu<>>>(&slab, 1), info);
}
/// Saves a vector of slabs.
template <FileSample S>
void save_field(const std::filesystem::path& path, const std::vector<LightField<S, TwoPlane, Cpu<>>>& slabs,
                const FieldInfo& info = {}) {
  save_field<S>(path, std::span<const LightField<S, TwoPlane, Cpu<>>>(slabs), info);
}
/// Saves a loaded file (its info says which part).
template <FileSample S>
void save_field(const std::filesystem::path& path, const FieldFile<S>& file) {
  save_field<S>(path, std::span<const LightField<S, TwoPlane, Cpu<>>>(file.slabs), file.info);
}

/// Reads a file's metadata and checks it against the file's structure (parts, sizes, channels,
/// pixel types), without reading samples or knowing their type. Reads dense and VQ files alike:
/// FieldHeader::storage says which (and FieldHeader::vq, for a VQ file, its block shape, index
/// width and codebook sizes), so a tool can choose load_field or load_vq_field.
/// @throws Error naming the file and what is wrong.
inline FieldHeader read_field_header(const std::filesystem::path& path) {
  return detail::FieldReader(path, "read_field_header").header();
}

/// Loads a file of samples S. For a part file, rows outside the part are zero.
/// @throws Error naming the file and the field that is wrong, also when the file holds another
///         sample type (lightslab:code or lightslab:precision) or a VQ field (lightslab:storage:
///         load_vq_field reads those).
///         Refuses, before allocating, a field beyond `limits` (by default this machine's memory).
template <FileSample S>
FieldFile<S> load_field(const std::filesystem::path& path, const ReadLimits& limits = {}) {
  detail::FieldReader r(path, "load_field");
  r.require_storage(FieldStorage::dense);
  r.template require_type<S>();
  FieldFile<S> f{detail::allocate_slabs<S>(r, limits), r.header().info};
  for (std::size_t k = 0; k < f.slabs.size(); ++k) r.read_slab<S>(static_cast<std::uint32_t>(k), f.slabs[k]);
  return f;
}

/// Calls f(std::type_identity<S>{}) with the sample type S that a file with this header holds,
/// and returns its result (the same type for every S).
/// @code
///   visit_field_type(read_field_header(p), [&]<class S>(std::type_identity<S>) { auto file = load_field<S>(p); ... });
/// @endcode
template <class F>
decltype(auto) visit_field_type(const FieldHeader& h, F&& f) {
  auto by_code = [&]<class T>(std::type_identity<T>) -> decltype(auto) {
    switch (h.code) {
      case SampleCode::texcoord2:
        if (h.covered) return f(std::type_identity<Covered<TexCoord2<T>>>{});
        return f(std::type_identity<TexCoord2<T>>{});
      case SampleCode::direction3:
        if (h.covered) return f(std::type_identity<Covered<Direction3<T>>>{});
        return f(std::type_identity<Direction3<T>>{});
      case SampleCode::ray4:
        if (h.covered) return f(std::type_identity<Covered<Ray4<T>>>{});
        return f(std::type_identity<Ray4<T>>{});
      case SampleCode::reflection:
        if (h.covered) return f(std::type_identity<Covered<Reflection<T>>>{});
        return f(std::type_identity<Reflection<T>>{});
      case SampleCode::surface:
        if constexpr (!scalar_traits<T>::normalized) {
          if (h.covered) return f(std::type_identity<Covered<Surface<T>>>{});
          return f(std::type_identity<Surface<T>>{});
        } else {  // read_field_header refuses these
          throw Error("lightslab::visit_field_type: surface samples are f32 or f16, not " +
                      std::string(precision_name(h.precision)));
        }
      case SampleCode::rgb:
      default:
        if (h.covered) return f(std::type_identity<Covered<Rgb<T>>>{});
        return f(std::type_identity<Rgb<T>>{});
    }
  };
  switch (h.precision) {
    case Precision::f16: return by_code(std::type_identity<Half>{});
    case Precision::unorm16: return by_code(std::type_identity<Unorm16>{});
    case Precision::unorm8: return by_code(std::type_identity<Unorm8>{});
    case Precision::f32:
    default: return by_code(std::type_identity<float>{});
  }
}

/// Merges part files (any order) into the whole field with its info (part {0, 1}).
/// @throws Error naming the file when the parts disagree on anything but their part index,
///         when a part is missing or given twice, or when a part cannot be read.
template <FileSample S>
FieldFile<S> merge_field_parts(std::span<const std::filesystem::path> parts) {
  constexpr std::string_view who = "merge_field_parts";
  if (parts.empty()) throw Error("lightslab::merge_field_parts: no part files given");
  std::vector<FieldHeader> headers;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    detail::FieldReader r(parts[i], who);
    r.require_storage(FieldStorage::dense);
    if (i == 0) r.template require_type<S>();  // the others must agree with it
    headers.push_back(r.header());
  }
  for (std::size_t i = 1; i < parts.size(); ++i)
    if (std::string key = detail::header_difference(headers[i], headers[0]); !key.empty())
      detail::field_error(who, parts[i], key + " differs from that of " + parts[0].string());
  const std::uint32_t n = headers[0].info.part.count;
  std::vector<std::size_t> owner(n, parts.size());
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const std::uint32_t idx = headers[i].info.part.index;
    if (owner[idx] != parts.size())
      detail::field_error(who, parts[i], std::string(field_key::part) + " " + std::to_string(idx) + " of " +
                                             std::to_string(n) + " is also in " + parts[owner[idx]].string());
    owner[idx] = i;
  }
  for (std::uint32_t idx = 0; idx < n; ++idx)
    if (owner[idx] == parts.size())
      detail::field_error(who, parts[0], std::string(field_key::part) + " " + std::to_string(idx) + " of " +
                                             std::to_string(n) + " is missing from the " + std::to_string(parts.size()) +
                                             " files given");
  FieldFile<S> out;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    detail::FieldReader r(parts[i], who);
    r.require_storage(FieldStorage::dense);
    r.template require_type<S>();
    if (std::string key = detail::header_difference(r.header(), headers[0]); !key.empty() ||
        r.header().info.part != headers[i].info.part)
      r.fail("changed while merging");
    if (i == 0) out.slabs = detail::allocate_slabs<S>(r, ReadLimits{});
    for (std::size_t k = 0; k < out.slabs.size(); ++k) r.read_slab<S>(static_cast<std::uint32_t>(k), out.slabs[k]);
  }
  out.info = headers[0].info;
  out.info.part = {};
  return out;
}

/// Merges part files into one file `out`, byte for byte what save_field writes for the whole
/// field; the sample type comes from the files. (A template only so that the sample types are
/// instantiated where this is used.)
template <int = 0>
void merge_field_parts(std::span<const std::filesystem::path> parts, const std::filesystem::path& out) {
  if (parts.empty()) throw Error("lightslab::merge_field_parts: " + out.string() + ": no part files given");
  const FieldHeader h = detail::FieldReader(parts[0], "merge_field_parts").header();
  visit_field_type(h, [&]<class S>(std::type_identity<S>) { save_field<S>(out, merge_field_parts<S>(parts)); });
}

}  // namespace lightslab
