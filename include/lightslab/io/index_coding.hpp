// SPDX-License-Identifier: MIT
/// @file
/// Entropy coding of a VQ field's index array for storage (issue 6's stage after quantization):
/// zstd (Debian libzstd-dev, linked by lightslab::oiio) over the indices split into byte planes.
/// Rendering never sees this form: a Vq storage holds its indices plain, so that a lookup is a
/// table lookup; io/vq_file.hpp uses this coding for a file's index parts (VqSaveOptions).
///
/// @code
///   const std::vector<std::byte> z = lightslab::encode_indices(vq.storage().indices());
///   lightslab::decode_indices(z, other.storage().indices(), "my.vq");  // throws on a bad stream
/// @endcode
///
/// **Stream.** One zstd frame (with its content size and checksum, so a damaged stream is
/// refused rather than decoded into other indices) of the n indices' bytes as byte planes:
/// plane j holds byte j (little-endian, byte 0 the least significant) of every index, in index
/// order, plane 0 first: n * sizeof(Index) bytes (or, without byte planes, the indices' bytes as
/// stored, little-endian). Splitting the planes puts the mostly equal high bytes of a small
/// codebook's 16-bit indices together, where zstd codes them in almost nothing; with large
/// codebooks the plain bytes can code smaller (bench/vq_bench measures both; save_vq_field keeps
/// the smaller).
/// The stream says nothing about the index width or count: the reader knows both (a VQ file's
/// header does) and checks the frame against them.
#pragma once

#include <zstd.h>

#include <bit>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "../core/error.hpp"

namespace lightslab {

/// How to entropy-code an index array.
struct IndexCodingOptions {
  int level = 12;           ///< zstd level, 1 (fast) to ZSTD_maxCLevel() (22: smallest)
  bool byte_planes = true;  ///< split the bytes into planes first (false: the indices' bytes as stored)
};

namespace detail {

[[noreturn]] inline void entropy_error(std::string_view where, const std::string& what) {
  throw Error("lightslab::" + std::string(where) + ": " + what);
}

}  // namespace detail

/// Codes n indices (see the file comment) into one zstd frame.
/// @throws Error for a level outside 1..ZSTD_maxCLevel() or when zstd fails (out of memory).
template <std::unsigned_integral Index>
std::vector<std::byte> encode_indices(std::span<const Index> indices, const IndexCodingOptions& options = {}) {
  static_assert(std::endian::native == std::endian::little || sizeof(Index) == 1,
                "encode_indices writes little-endian bytes through a byte view of the indices");
  constexpr std::size_t B = sizeof(Index);
  if (options.level < 1 || options.level > ZSTD_maxCLevel())
    detail::entropy_error("encode_indices", "zstd level " + std::to_string(options.level) + " (must be 1 to " +
                                                std::to_string(ZSTD_maxCLevel()) + ")");
  const std::size_t n = indices.size(), bytes = n * B;
  std::vector<std::byte> planes;
  const void* src = indices.data();
  if (options.byte_planes && B > 1) {
    planes.resize(bytes);
    for (std::size_t i = 0; i < n; ++i) {
      const Index x = indices[i];
      for (std::size_t j = 0; j < B; ++j) planes[j * n + i] = static_cast<std::byte>((x >> (8 * j)) & 0xffu);
    }
    src = planes.data();
  }
  std::vector<std::byte> out(ZSTD_compressBound(bytes));
  ZSTD_CCtx* cctx = ZSTD_createCCtx();
  if (!cctx) detail::entropy_error("encode_indices", "zstd: cannot create a compression context (out of memory)");
  std::size_t z = ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, options.level);
  if (!ZSTD_isError(z)) z = ZSTD_CCtx_setParameter(cctx, ZSTD_c_checksumFlag, 1);
  if (!ZSTD_isError(z)) z = ZSTD_compress2(cctx, out.data(), out.size(), src, bytes);
  ZSTD_freeCCtx(cctx);
  if (ZSTD_isError(z)) detail::entropy_error("encode_indices", std::string("zstd: ") + ZSTD_getErrorName(z));
  out.resize(z);
  out.shrink_to_fit();
  return out;
}

/// encode_indices of mutable indices.
template <std::unsigned_integral Index>
std::vector<std::byte> encode_indices(std::span<Index> indices, const IndexCodingOptions& options = {}) {
  return encode_indices(std::span<const Index>(indices), options);
}

namespace detail {

/// decode_indices without the exception: what is wrong with the stream, or empty when it decoded.
template <std::unsigned_integral Index>
std::string decode_indices_problem(std::span<const std::byte> stream, std::span<Index> out, bool byte_planes) {
  constexpr std::size_t B = sizeof(Index);
  const std::size_t n = out.size(), bytes = n * B;
  const unsigned long long content = ZSTD_getFrameContentSize(stream.data(), stream.size());
  if (content == ZSTD_CONTENTSIZE_ERROR) return "not a zstd frame";
  if (content == ZSTD_CONTENTSIZE_UNKNOWN) return "the zstd frame does not state its size";
  if (content != bytes)
    return "the zstd frame holds " + std::to_string(content) + " bytes, not the " + std::to_string(bytes) + " of " +
           std::to_string(n) + " " + std::to_string(8 * B) + "-bit indices";
  const std::size_t frame = ZSTD_findFrameCompressedSize(stream.data(), stream.size());
  if (ZSTD_isError(frame)) return std::string("zstd: ") + ZSTD_getErrorName(frame);
  if (frame != stream.size())
    return std::to_string(stream.size() - frame) + " bytes after the zstd frame (the stream is one frame)";
  std::vector<std::byte> planes;
  void* dst = out.data();
  if (byte_planes && B > 1) {
    planes.resize(bytes);
    dst = planes.data();
  }
  const std::size_t got = ZSTD_decompress(dst, bytes, stream.data(), stream.size());
  if (ZSTD_isError(got)) return std::string("zstd: ") + ZSTD_getErrorName(got);
  if (got != bytes) return "the zstd frame decoded to " + std::to_string(got) + " bytes, not " + std::to_string(bytes);
  if (!planes.empty())
    for (std::size_t i = 0; i < n; ++i) {
      Index x = 0;
      for (std::size_t j = 0; j < B; ++j)
        x = static_cast<Index>(x | static_cast<Index>(std::to_integer<unsigned>(planes[j * n + i]) << (8 * j)));
      out[i] = x;
    }
  return {};
}

}  // namespace detail

/// Decodes a stream of encode_indices into out (its size is the index count), undoing the byte
/// planes when `byte_planes`. Does not check the indices against a codebook: the caller does.
/// @throws Error "lightslab::decode_indices: <what>: ..." when the stream is not one zstd frame of
///         exactly out.size() * sizeof(Index) bytes (corrupt, truncated, trailing data, too short
///         or too long), never writing past out.
template <std::unsigned_integral Index>
void decode_indices(std::span<const std::byte> stream, std::span<Index> out, std::string_view what,
                    bool byte_planes = true) {
  if (std::string why = detail::decode_indices_problem(stream, out, byte_planes); !why.empty())
    detail::entropy_error("decode_indices", std::string(what) + ": " + why);
}

}  // namespace lightslab
