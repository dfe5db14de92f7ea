// SPDX-License-Identifier: MIT
/// @file
/// lightslab::detail::exr_structure_problem: a check of an OpenEXR file's headers made before
/// OpenEXR (through OpenImageIO) is allowed to parse them.
///
/// OpenEXR believes the sizes a header declares and allocates them: an attribute claiming 900 MB
/// in a 2 KB file is allocated before the read fails (found by fuzz/field_file_fuzz.cpp), and so
/// would be the offset table and line buffers of a data window of 2^31 rows. This walks the
/// headers with nothing but the file's bytes (the layout of the OpenEXR file-format document:
/// magic, version and flags; attributes `name\0type\0size value` up to an empty name; in a
/// multi-part file one header per part up to an empty header) and refuses a file where
///   - the magic number or version is wrong, or the file holds deep data;
///   - a name or type is longer than the format allows, or an attribute's size is negative or
///     runs past the end of the file;
///   - there are more than `max_parts` parts;
///   - a part's data window is empty or inverted, or its pixels (the channels' bytes times the
///     window's area) are more than `max_expansion` times the file's size plus 1 MiB (no lossless
///     compression comes near: see ReadLimits), or its offset table (8 bytes a chunk) is larger
///     than the file.
/// What it accepts OpenEXR still reads and checks; this only bounds what it can be made to
/// allocate by the file's own size.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

namespace lightslab::detail {

struct ExrCheckLimits {
  std::uint64_t max_expansion = 4096;
  std::uint32_t max_parts = 2 * 4096;
  /// Also read every part's offset table and every chunk's header, and require each chunk to lie
  /// whole inside the file (only the container: the compressed data is not decoded). The
  /// writers check what they wrote with it (a file cut short shows here).
  bool chunks = false;
};

/// True when the file begins with OpenEXR's magic number.
inline bool starts_with_exr_magic(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char b[4] = {};
  in.read(reinterpret_cast<char*>(b), 4);
  return in && b[0] == 0x76 && b[1] == 0x2f && b[2] == 0x31 && b[3] == 0x01;
}

/// The size in bytes of a value of OpenEXR attribute type `type`, or -1 for types of variable
/// size (string, chlist, preview, vectors) and types this check does not know.
inline int exr_fixed_size(const std::string& type) noexcept {
  static constexpr struct {
    const char* name;
    int size;
  } table[] = {{"int", 4},       {"float", 4},         {"double", 8},    {"v2i", 8},          {"v2f", 8},
               {"v2d", 16},      {"v3i", 12},          {"v3f", 12},      {"v3d", 24},         {"box2i", 16},
               {"box2f", 16},    {"m33f", 36},         {"m44f", 64},     {"m33d", 72},        {"m44d", 128},
               {"compression", 1}, {"lineOrder", 1},   {"envmap", 1},    {"deepImageState", 1}, {"chromaticities", 32},
               {"keycode", 28},  {"timecode", 8},      {"tiledesc", 9},  {"rational", 8}};
  for (const auto& t : table)
    if (type == t.name) return t.size;
  return -1;
}

/// Why the file at `path` must not be given to OpenEXR, or empty when its headers are sound.
inline std::string exr_structure_problem(const std::filesystem::path& path, const ExrCheckLimits& limits = {}) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "cannot be opened for reading";
  std::error_code ec;
  const std::uint64_t file_bytes = std::filesystem::file_size(path, ec);
  if (ec) return "cannot stat: " + ec.message();

  std::uint64_t pos = 0;
  auto read = [&](void* dst, std::size_t n) -> bool {
    if (n > file_bytes - std::min(pos, file_bytes)) return false;
    in.read(static_cast<char*>(dst), static_cast<std::streamsize>(n));
    if (!in) return false;
    pos += n;
    return true;
  };
  auto u32 = [](const unsigned char* b) {
    return std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 | std::uint32_t(b[3]) << 24;
  };
  auto i32 = [&](const unsigned char* b) { return static_cast<std::int32_t>(u32(b)); };

  unsigned char head[8];
  if (!read(head, 8)) return "OpenEXR header: the file is shorter than the magic number and version";
  if (u32(head) != 20000630u) return "OpenEXR header: not an OpenEXR file (wrong magic number)";
  const std::uint32_t version = u32(head + 4);
  if ((version & 0xffu) != 2u) return "OpenEXR header: format version " + std::to_string(version & 0xffu) + " (want 2)";
  const bool tiled_flag = version & 0x200u, long_names = version & 0x400u, deep = version & 0x800u,
             multipart = version & 0x1000u;
  if (deep) return "OpenEXR header: the file holds deep data, not images";
  const std::size_t max_name = long_names ? 255 : 31;

  // A null-terminated name of at most max_name bytes; nullopt when longer or cut short.
  auto read_name = [&](std::string& s) -> bool {
    s.clear();
    for (;;) {
      char c;
      if (!read(&c, 1)) return false;
      if (c == '\0') return true;
      if (s.size() == max_name) return false;
      s.push_back(c);
    }
  };

  struct Part {
    std::array<std::int32_t, 4> window{};
    bool has_window = false, tiled = false;
    std::uint32_t tile_x = 0, tile_y = 0;
    int compression = 0;
    std::uint64_t pixel_bytes = 0;  // per pixel, over the channels (sampling ignored: an upper bound)
    std::optional<std::int64_t> chunk_count;
  };
  std::vector<Part> parts;
  const std::uint64_t slack = std::uint64_t{1} << 20;

  for (;;) {  // headers
    Part part;
    part.tiled = tiled_flag;
    std::string name, type;
    bool first_attribute = true;
    for (;;) {  // attributes
      if (!read_name(name))
        return "OpenEXR header " + std::to_string(parts.size()) + ": an attribute name is longer than " +
               std::to_string(max_name) + " bytes or cut off by the end of the file";
      if (name.empty()) break;
      first_attribute = false;
      if (!read_name(type))
        return "OpenEXR header " + std::to_string(parts.size()) + ": attribute '" + name +
               "': the type name is too long or cut off";
      unsigned char sb[4];
      if (!read(sb, 4)) return "OpenEXR header: attribute '" + name + "': cut off before its size";
      const std::int32_t size = i32(sb);
      if (size < 0 || std::uint64_t(size) > file_bytes - pos)
        return "OpenEXR header " + std::to_string(parts.size()) + ": attribute '" + name + "' (" + type + ") claims " +
               std::to_string(size) + " bytes, but " + std::to_string(file_bytes - pos) + " remain in the file";
      // OpenEXR reads a value of a fixed-size type by its type, not by the declared size, and
      // would go on reading from the wrong place: the two must agree.
      if (const int want = exr_fixed_size(type); want >= 0 && size != want)
        return "OpenEXR header " + std::to_string(parts.size()) + ": attribute '" + name + "' of type " + type +
               " declares " + std::to_string(size) + " bytes, not " + std::to_string(want);
      std::vector<unsigned char> v(static_cast<std::size_t>(size));
      if (size && !read(v.data(), v.size())) return "OpenEXR header: attribute '" + name + "': cut off";
      if (name == "dataWindow" && type == "box2i" && size == 16) {
        for (int i = 0; i < 4; ++i) part.window[i] = i32(v.data() + 4 * i);
        part.has_window = true;
      } else if (name == "tiles" && type == "tiledesc" && size == 9) {
        part.tile_x = u32(v.data());
        part.tile_y = u32(v.data() + 4);
      } else if (name == "compression" && type == "compression" && size == 1) {
        part.compression = v[0];
      } else if (name == "type" && type == "string") {
        const std::string t(v.begin(), v.end());
        part.tiled = t == "tiledimage";
        if (t == "deepscanline" || t == "deeptile") return "OpenEXR header: the file holds deep data, not images";
      } else if (name == "chunkCount" && type == "int" && size == 4) {
        part.chunk_count = i32(v.data());
      } else if (name == "channels" && type == "chlist") {
        // name\0, pixel type (int32), pLinear + 3 reserved, xSampling, ySampling; an empty name ends it.
        std::size_t o = 0;
        while (o < v.size() && v[o] != 0) {
          const auto* end = static_cast<const unsigned char*>(std::memchr(v.data() + o, 0, v.size() - o));
          if (!end || std::size_t(end - v.data()) + 1 + 16 > v.size())
            return "OpenEXR header: attribute 'channels' is malformed";
          o = std::size_t(end - v.data()) + 1;
          const std::int32_t pt = i32(v.data() + o);
          if (pt < 0 || pt > 2) return "OpenEXR header: attribute 'channels': pixel type " + std::to_string(pt);
          part.pixel_bytes += pt == 1 ? 2 : 4;  // HALF : UINT, FLOAT
          o += 16;
        }
        // OpenEXR reads channels up to the empty name, whatever the size says.
        if (o + 1 != v.size()) return "OpenEXR header: attribute 'channels' does not end where its size says";
      } else if (type == "chlist") {
        return "OpenEXR header: attribute '" + name + "' of type chlist (only 'channels' may be one)";
      } else if (type == "preview") {  // width, height, then 4 bytes a pixel, allocated as declared
        if (size < 8 || std::uint64_t(u32(v.data())) * u32(v.data() + 4) * 4 != std::uint64_t(size) - 8)
          return "OpenEXR header: attribute '" + name + "' (preview) declares a size its pixels do not fill";
      } else if (type == "stringvector") {  // (length, bytes)*, read to the declared size
        std::size_t o = 0;
        while (o < v.size()) {
          if (v.size() - o < 4) return "OpenEXR header: attribute '" + name + "' (stringvector) is malformed";
          const std::int32_t n = i32(v.data() + o);
          o += 4;
          if (n < 0 || std::size_t(n) > v.size() - o)
            return "OpenEXR header: attribute '" + name + "' (stringvector) holds a string past its end";
          o += std::size_t(n);
        }
      } else if (type == "floatvector" && size % 4 != 0) {
        return "OpenEXR header: attribute '" + name + "' (floatvector) is not a whole number of floats";
      }
    }
    if (first_attribute && multipart && !parts.empty()) break;  // the empty header ending the list
    if (first_attribute) return "OpenEXR header " + std::to_string(parts.size()) + ": no attributes";
    parts.push_back(part);
    if (parts.size() > limits.max_parts)
      return "OpenEXR header: more than " + std::to_string(limits.max_parts) + " parts";
    if (!multipart) break;
  }

  std::uint64_t offsets = 0;
  std::vector<std::uint64_t> chunk_counts;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const Part& p = parts[i];
    const std::string where = "OpenEXR part " + std::to_string(i) + ": ";
    if (!p.has_window) return where + "no dataWindow";
    const std::int64_t w = std::int64_t(p.window[2]) - p.window[0] + 1, h = std::int64_t(p.window[3]) - p.window[1] + 1;
    if (w <= 0 || h <= 0) return where + "the data window is empty or inverted";
    const std::uint64_t pixels = std::uint64_t(w) * std::uint64_t(h);  // < 2^64: each below 2^33
    const std::uint64_t bpp = std::max<std::uint64_t>(p.pixel_bytes, 1);
    if (pixels > (limits.max_expansion * file_bytes + slack) / bpp)
      return where + "the data window is " + std::to_string(w) + " x " + std::to_string(h) + " pixels of " +
             std::to_string(bpp) + " bytes, more than " + std::to_string(limits.max_expansion) +
             " times the file's " + std::to_string(file_bytes) + " bytes: a corrupt header";
    std::uint64_t chunks = 0;
    if (p.tiled) {
      if (p.tile_x == 0 || p.tile_y == 0) return where + "tiled, with a zero tile size";
      if (std::uint64_t(p.tile_x) * p.tile_y > (limits.max_expansion * file_bytes + slack) / bpp)
        return where + "tiles of " + std::to_string(p.tile_x) + " x " + std::to_string(p.tile_y) +
               " pixels, more than the file could hold: a corrupt header";
      chunks = ((std::uint64_t(w) + p.tile_x - 1) / p.tile_x) * ((std::uint64_t(h) + p.tile_y - 1) / p.tile_y);
    } else {
      static constexpr int lines[] = {1, 1, 1, 16, 32, 16, 32, 32, 32, 256};  // by compression, in format order
      const int n = p.compression >= 0 && p.compression < 10 ? lines[p.compression] : 1;
      chunks = (std::uint64_t(h) + n - 1) / std::uint64_t(n);
    }
    if (p.chunk_count && (*p.chunk_count < 0 || std::uint64_t(*p.chunk_count) > file_bytes / 8))
      return where + "chunkCount " + std::to_string(*p.chunk_count) + " does not fit in the file";
    offsets += 8 * chunks;
    if (offsets > file_bytes)
      return where + "its offset table (" + std::to_string(chunks) + " chunks of the data window " + std::to_string(w) +
             " x " + std::to_string(h) + ") is larger than the file: a corrupt header";
    chunk_counts.push_back(p.chunk_count ? std::uint64_t(*p.chunk_count) : chunks);
  }
  if (!limits.chunks) return {};

  // The offset tables follow the headers, one per part, in part order; a chunk is [part number
  // (multi-part files)] then tile x, y, level x, y (tiled) or y (scanlines), then its data size.
  const std::uint64_t tables_begin = pos;
  std::vector<std::uint64_t> offsets_of;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    offsets_of.resize(chunk_counts[i]);
    for (std::uint64_t c = 0; c < chunk_counts[i]; ++c) {
      unsigned char b[8];
      if (!read(b, 8)) return "OpenEXR part " + std::to_string(i) + ": the offset table is cut off: the file is truncated";
      offsets_of[c] = std::uint64_t(u32(b)) | std::uint64_t(u32(b + 4)) << 32;
    }
    const std::size_t chunk_head = (multipart ? 4 : 0) + (parts[i].tiled ? 16 : 4);
    for (std::uint64_t c = 0; c < chunk_counts[i]; ++c) {
      const std::uint64_t o = offsets_of[c];
      const std::string where = "OpenEXR part " + std::to_string(i) + ", chunk " + std::to_string(c) + ": ";
      if (o < tables_begin || o > file_bytes || file_bytes - o < chunk_head + 4)
        return where + "at offset " + std::to_string(o) + ", outside the file's " + std::to_string(file_bytes) +
               " bytes: the file is truncated or corrupt";
      unsigned char b[24];
      in.seekg(static_cast<std::streamoff>(o));
      in.read(reinterpret_cast<char*>(b), static_cast<std::streamsize>(chunk_head + 4));
      if (!in) return where + "cannot be read";
      const std::int32_t n = i32(b + chunk_head);
      if (n < 0 || std::uint64_t(n) > file_bytes - o - chunk_head - 4)
        return where + std::to_string(n) + " bytes of data at offset " + std::to_string(o) + " run past the end of the " +
               std::to_string(file_bytes) + "-byte file: it is truncated";
    }
    in.seekg(static_cast<std::streamoff>(pos));
  }
  return {};
}

}  // namespace lightslab::detail
