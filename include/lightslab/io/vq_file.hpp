// SPDX-License-Identifier: MIT
/// @file
/// Vector-quantized field files: two-plane fields `LightField<S, TwoPlane, Vq<Index, Shape>>`
/// (backend/vq.hpp) saved and loaded as OpenEXR through OpenImageIO (target lightslab::oiio),
/// bit for bit, in their compressed form: index arrays and codebooks, never the decompressed samples.
///
/// @code
///   lightslab::save_vq_field("bunny-vq.exr", vq_field, info);   // one slab, a span or a vector
///   lightslab::save_vq_field("atlas.exr", vq_field, info, {.index_coding = lightslab::VqIndexCoding::atlas});
///   auto file = lightslab::load_vq_field<lightslab::Covered<lightslab::Direction3<lightslab::Half>>>("bunny-vq.exr");
///   if (lightslab::read_field_header(p).storage == lightslab::FieldStorage::vq) { /* load_vq_field */ }
/// @endcode
///
/// **Layout.** The format of io/field_file.hpp (read its comment first) with two EXR parts (OIIO
/// subimages) per slab, slab k's at 2k and 2k + 1:
///  - "slab<k>.indices", with lightslab:vq.index_coding "zstd" or "zstd-planes" (what
///    save_vq_field writes unless told otherwise): the index array entropy-coded
///    (io/index_coding.hpp: one zstd frame with its size and checksum, of the indices in storage
///    order, dimension 0 fastest, as plain bytes or as byte planes), its
///    lightslab:vq.index_stream_bytes bytes packed little-endian into one UINT channel named
///    "zstd", rows of 4096 pixels (vq_stream_extent: fewer when the stream is shorter), the last
///    row padded with zero bytes, uncompressed (the stream does not deflate further).
///    With lightslab:vq.index_coding "atlas" (or without the key: files written before the zstd
///    coding) the index array is an image, one UINT channel named "index" holding each block's
///    codeword index, laid out as field_file.hpp's atlas but at block resolution: for block
///    extents (bu, bv, bs, bt) = ceil((nu, nv, ns, nt) / block), width bs*bu and height bt*bv,
///    pixel (x, y) (y = 0 at the top) is block u = x % bu, s = x / bu, v = r % bv, t = r / bv with
///    r = bt*bv - 1 - y. Tiled like the dense atlas (one tile per (u,v) index image when it is at
///    least 8x8 and at most 2^20 pixels, else 64x64).
///  - "slab<k>.codebook": the paper's parity tables, width K (the codebook size) and height the
///    block volume V: pixel (x = k, y = p) is sample p of codeword k (table p, row p from the top;
///    p the position in the block, dimension 0 fastest: p = ou + bu*(ov + bv*(os + bs*ot))).
///    Channels are named and typed as field_file.hpp's for S (raw stored scalars: float -> FLOAT,
///    Half -> HALF bits, unorm -> UINT codes); tiles of min(K, 1024) x min(V, 64).
/// The codebook and an index atlas are ZIP (deflate) compressed. Indices and codebook round trip
/// bit-exactly in every coding. zstd codes the indices 3 to 4 times smaller than ZIP does the
/// 32-bit atlas (bench/vq_bench; the README has the numbers). The display window, shared by all parts as OpenEXR requires,
/// is the largest width and height of them; every data window sits at (0, 0).
///
/// **Metadata.** Every part carries all of field_file.hpp's keys for its slab (lightslab:slab is
/// the slab index on both of a slab's parts; parameterization and FieldInfo as there), plus
///   lightslab:storage ("vq")                  lightslab:vq.index_bits (int: 8, 16 or 32)
///   lightslab:vq.block.uv, lightslab:vq.block.st (v2i: the block shape (bu, bv), (bs, bt))
///   lightslab:vq.codebook_size (int: K of the part's slab, 1..2^index_bits and below 2^31)
///   lightslab:vq.index_coding (index parts: "atlas", "zstd" or "zstd-planes"; absent: atlas)
///   lightslab:vq.index_stream_bytes (zstd index parts only: int, the stream's bytes, >= 1).
/// (OpenEXR has no four-int attribute that OpenImageIO writes, hence the block shape as two v2i,
/// named like lightslab:uv.resolution and lightslab:st.resolution.) A VQ file holds a whole
/// field: FieldInfo::part must be part 0 of 1.
///
/// **Writing** is deterministic and atomic (a temporary file renamed over the destination when
/// complete), as save_field's. **Reading** trusts nothing: read_field_header checks every
/// attribute against every part's structure before anything is allocated (codebook size against
/// the index width, block volume at most 2^20, index atlas extents ceil(n / b), codebook K x V,
/// channel names, count and pixel types; a zstd part's image against its stream's size);
/// load_vq_field then checks the file's index width and block shape against its template
/// arguments, a zstd stream (one frame of exactly the index array's bytes, its checksum, zero
/// padding after it), every index below K and every codebook value
/// (finite floats and halves, unorm codes in range). Every refusal is one lightslab::Error
/// "lightslab::<function>: <file>: <what is wrong>". load_field refuses a VQ file and
/// load_vq_field a dense one, each naming the other.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <new>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <OpenImageIO/imageio.h>

#include <glm/common.hpp>
#include <glm/vec2.hpp>

#include "../backend/vq.hpp"
#include "../core/error.hpp"
#include "../field/light_field.hpp"
#include "../param/two_plane.hpp"
#include "field_file.hpp"
#include "index_coding.hpp"

namespace lightslab {

/// A loaded VQ file: its slabs (compressed, as stored) and its info.
template <FileSample S, std::unsigned_integral Index = std::uint16_t, class Shape = CubicBlock<2>>
struct VqFieldFile {
  std::vector<LightField<S, TwoPlane, Vq<Index, Shape>>> slabs;
  FieldInfo info;
};

/// How save_vq_field stores the index arrays (the codebooks are always ZIP-compressed).
struct VqSaveOptions {
  /// atlas, zstd or zstd_planes for every slab; empty (the default): per slab, the smaller of
  /// its zstd and zstd_planes streams (ties: zstd_planes).
  std::optional<VqIndexCoding> index_coding{};
  int zstd_level = 12;  ///< 1..ZSTD_maxCLevel()
};

namespace detail {

/// Index types a VQ file stores: 8, 16 or 32 bits.
template <class Index>
inline constexpr bool vq_file_index_v =
    std::numeric_limits<Index>::digits == 8 || std::numeric_limits<Index>::digits == 16 ||
    std::numeric_limits<Index>::digits == 32;

inline glm::ivec2 vq_codebook_tile(std::uint64_t k, std::uint64_t volume) noexcept {
  return {static_cast<int>(std::min<std::uint64_t>(k, 1024)), static_cast<int>(std::min<std::uint64_t>(volume, 64))};
}

/// The spec of slab k's index part (codebook = false) or codebook part; sizes checked before.
inline OIIO::ImageSpec vq_part_spec(bool codebook, const TwoPlane& p, const Extents<4>& blocks,
                                    const Extents<4>& block, std::uint32_t index_bits, std::uint64_t codebook_size,
                                    VqIndexCoding coding, std::uint64_t stream_bytes, std::uint32_t k,
                                    std::uint32_t n, glm::ivec2 display, SampleCode code, bool covered,
                                    Precision precision, const FieldInfo& info) {
  const std::uint64_t volume = block_samples(block);
  OIIO::ImageSpec s;
  if (codebook) {
    const std::vector<std::string> names = field_channel_names(code, covered);
    s = OIIO::ImageSpec(static_cast<int>(codebook_size), static_cast<int>(volume), static_cast<int>(names.size()),
                        precision_type(precision));
    s.channelnames = names;
    s.alpha_channel = covered ? static_cast<int>(names.size()) - 1 : -1;
    const glm::ivec2 tile = vq_codebook_tile(codebook_size, volume);
    s.tile_width = tile.x;
    s.tile_height = tile.y;
  } else if (coding == VqIndexCoding::atlas) {
    s = OIIO::ImageSpec(static_cast<int>(blocks[2] * blocks[0]), static_cast<int>(blocks[3] * blocks[1]), 1,
                        OIIO::TypeDesc::UINT);
    s.channelnames = {std::string(vq_index_channel)};
    s.alpha_channel = -1;
    const glm::ivec2 tile = tile_size(blocks[0], blocks[1]);
    s.tile_width = tile.x;
    s.tile_height = tile.y;
  } else {
    const glm::ivec2 e = vq_stream_extent(stream_bytes);
    s = OIIO::ImageSpec(e.x, e.y, 1, OIIO::TypeDesc::UINT);
    s.channelnames = {std::string(vq_stream_channel)};
    s.alpha_channel = -1;
    s.tile_width = e.x;
    s.tile_height = std::min(e.y, 16);
  }
  s.tile_depth = 1;
  s.x = 0;
  s.y = 0;
  s.full_x = 0;
  s.full_y = 0;
  s.full_width = display.x;
  s.full_height = display.y;
  put_slab_attributes(s, "slab" + std::to_string(k) + (codebook ? ".codebook" : ".indices"), p, k, n, code, covered,
                      precision, info);
  s.attribute(field_key::storage, std::string(storage_name(FieldStorage::vq)));
  s.attribute(field_key::vq_index_bits, static_cast<int>(index_bits));
  const int uv[2] = {static_cast<int>(block[0]), static_cast<int>(block[1])};
  const int st[2] = {static_cast<int>(block[2]), static_cast<int>(block[3])};
  s.attribute(field_key::vq_block_uv, v2i_type(), uv);
  s.attribute(field_key::vq_block_st, v2i_type(), st);
  s.attribute(field_key::vq_codebook_size, static_cast<int>(codebook_size));
  if (!codebook) {
    s.attribute(field_key::vq_index_coding, std::string(index_coding_name(coding)));
    if (coding != VqIndexCoding::atlas) {
      s.attribute(field_key::vq_index_stream_bytes, static_cast<int>(stream_bytes));
      s.attribute("compression", "none");  // a zstd frame does not deflate further
    }
  }
  return s;
}

}  // namespace detail

/// Saves VQ slabs (at least one, all of sample type S, index type Index and block shape Shape)
/// with their info, atomically, in their compressed form (see the file comment).
/// @throws Error naming the file: no slabs, an invalid info or one naming a part of a split
///         bake, too large a field or codebook (K at most 2^31 - 1), an index at or above its
///         slab's codebook size, a NaN or infinite float/half codebook value, or any I/O failure.
///         The destination is then untouched and no temporary file remains.
template <FileSample S, std::unsigned_integral Index, class Shape>
void save_vq_field(const std::filesystem::path& path, std::span<const LightField<S, TwoPlane, Vq<Index, Shape>>> slabs,
                   const FieldInfo& info = {}, const VqSaveOptions& options = {}) {
  constexpr std::string_view who = "save_vq_field";
  using F = detail::file_sample<S>;
  using T = typename sample_traits<S>::scalar_type;
  using FT = typename F::file_type;
  using St = typename Vq<Index, Shape>::template storage<S, 4>;
  constexpr std::size_t C = sample_traits<S>::channels;
  static_assert(sizeof(S) == C * sizeof(T), "a file sample must be C packed scalars");
  static_assert(detail::vq_file_index_v<Index>, "a VQ field file stores 8-, 16- or 32-bit indices");
  static_assert(St::block_volume <= max_vq_block_samples, "a VQ field file holds blocks of at most 2^20 samples");
  constexpr std::uint32_t index_bits = std::numeric_limits<Index>::digits;

  if (slabs.empty()) detail::field_error(who, path, "no slabs to save");
  if (slabs.size() > max_field_slabs)
    detail::field_error(who, path,
                        std::to_string(slabs.size()) + " slabs (at most " + std::to_string(max_field_slabs) + ")");
  if (std::string why = detail::check_info(info); !why.empty()) detail::field_error(who, path, why);
  if (!info.part.whole())
    detail::field_error(who, path, "FieldInfo::part: part " + std::to_string(info.part.index) + " of " +
                                       std::to_string(info.part.count) +
                                       ": a VQ field file holds a whole field (part 0 of 1)");
  std::uint64_t total = 0, codebook_total = 0;
  glm::ivec2 display{0, 0};
  for (std::size_t k = 0; k < slabs.size(); ++k) {
    const TwoPlane& p = slabs[k].param();
    const St& st = slabs[k].storage();
    if (std::string why = detail::check_slab_size(p, static_cast<std::uint32_t>(k), total); !why.empty())
      detail::field_error(who, path, why);
    const std::uint64_t K = st.codebook_size();
    const std::uint64_t n = K * St::block_volume;  // below 2^32 * 2^20
    if (K > static_cast<std::uint64_t>(std::numeric_limits<int>::max()) || n > max_field_samples ||
        codebook_total + n > max_field_samples)
      detail::field_error(who, path, "slab " + std::to_string(k) + ": codebook of " + std::to_string(K) +
                                         " codewords of " + std::to_string(St::block_volume) +
                                         " samples is too large (at most 2^31 - 1 codewords and 2^34 codebook "
                                         "samples in the file)");
    codebook_total += n;
    st.validate(std::string("lightslab::save_vq_field: ") + path.string() + ": slab " + std::to_string(k));
    display.x = std::max(display.x, static_cast<int>(K));  // the index parts' below
    display.y = std::max(display.y, static_cast<int>(St::block_volume));
  }
  // The index streams (empty for atlas parts), each checked to fit its part.
  std::vector<VqIndexCoding> codings(slabs.size(), VqIndexCoding::atlas);
  std::vector<std::vector<std::byte>> streams(slabs.size());
  for (std::size_t k = 0; k < slabs.size(); ++k) {
    const std::span<const Index> indices = slabs[k].storage().indices();
    try {
      if (!options.index_coding || *options.index_coding != VqIndexCoding::atlas) {
        const bool both = !options.index_coding;
        if (both || *options.index_coding == VqIndexCoding::zstd_planes) {
          streams[k] = encode_indices(indices, {.level = options.zstd_level, .byte_planes = true});
          codings[k] = VqIndexCoding::zstd_planes;
        }
        if (both || *options.index_coding == VqIndexCoding::zstd) {
          std::vector<std::byte> z = encode_indices(indices, {.level = options.zstd_level, .byte_planes = false});
          if (!both || z.size() < streams[k].size()) {
            streams[k] = std::move(z);
            codings[k] = VqIndexCoding::zstd;
          }
        }
      }
    } catch (const Error& e) {
      detail::field_error(who, path, "slab " + std::to_string(k) + " indices: " + e.what());
    } catch (const std::bad_alloc&) {
      detail::field_error(who, path, "slab " + std::to_string(k) + " indices: out of memory for the zstd stream");
    }
    if (streams[k].size() > max_vq_stream_bytes)
      detail::field_error(who, path, "slab " + std::to_string(k) + " indices: a zstd stream of " +
                                         std::to_string(streams[k].size()) +
                                         " bytes (at most 2^31 - 1 a part; save it as atlas)");
    const Extents<4> b = slabs[k].storage().block_extents();
    display = glm::max(display, codings[k] != VqIndexCoding::atlas
                                    ? vq_stream_extent(streams[k].size())
                                    : glm::ivec2(static_cast<int>(b[2] * b[0]), static_cast<int>(b[3] * b[1])));
  }
  std::vector<OIIO::ImageSpec> specs;
  for (std::size_t k = 0; k < slabs.size(); ++k)
    for (const bool codebook : {false, true})
      specs.push_back(detail::vq_part_spec(codebook, slabs[k].param(), slabs[k].storage().block_extents(), St::block,
                                           index_bits, slabs[k].storage().codebook_size(), codings[k],
                                           streams[k].size(), static_cast<std::uint32_t>(k),
                                           static_cast<std::uint32_t>(slabs.size()), display, F::code, F::covered,
                                           F::precision, info));
  const std::vector<std::string> names = field_channel_names(F::code, F::covered);

  detail::AtomicExr file(path, who);
  file.open(specs);
  auto band_buffer = [&](auto& buf, const OIIO::ImageSpec& spec, std::size_t channels, const std::string& what) {
    try {
      const auto rows = static_cast<std::size_t>(std::min(spec.tile_height, spec.height));
      buf.resize(static_cast<std::size_t>(spec.width) * rows * channels);
    } catch (const std::bad_alloc&) {
      file.fail(what + ": out of memory for a band of pixels");
    }
  };
  for (std::size_t k = 0; k < slabs.size(); ++k) {
    const St& st = slabs[k].storage();
    // The index stream: its bytes little-endian in UINT pixels, zero-padded to whole rows.
    if (codings[k] != VqIndexCoding::atlas) {
      const OIIO::ImageSpec& spec = specs[2 * k];
      if (k > 0) file.append(spec);
      const std::vector<std::byte>& z = streams[k];
      std::vector<std::uint32_t> buf;
      band_buffer(buf, spec, 1, "slab " + std::to_string(k) + " indices");
      for (int y0 = 0; y0 < spec.height; y0 += spec.tile_height) {
        const int y1 = std::min(y0 + spec.tile_height, spec.height);
        const std::size_t first = static_cast<std::size_t>(y0) * static_cast<std::size_t>(spec.width);
        const std::size_t words = static_cast<std::size_t>(y1 - y0) * static_cast<std::size_t>(spec.width);
        for (std::size_t w = 0; w < words; ++w) {
          std::uint32_t x = 0;
          for (std::size_t j = 0; j < 4; ++j) {
            const std::size_t b = 4 * (first + w) + j;
            if (b < z.size()) x |= std::uint32_t{std::to_integer<std::uint8_t>(z[b])} << (8 * j);
          }
          buf[w] = x;
        }
        file.write_tiles(0, spec.width, y0, y1, OIIO::TypeDesc::UINT, buf.data());
      }
    }
    // The index atlas, rows from the bottom as in a dense atlas.
    else {
      const OIIO::ImageSpec& spec = specs[2 * k];
      if (k > 0) file.append(spec);
      const Extents<4> b = st.block_extents();
      const std::uint32_t bu = b[0], bv = b[1], bs = b[2];
      const std::uint32_t H = static_cast<std::uint32_t>(spec.height);
      const std::span<const Index> indices = st.indices();
      std::vector<std::uint32_t> buf;
      band_buffer(buf, spec, 1, "slab " + std::to_string(k) + " indices");
      for (int y0 = 0; y0 < spec.height; y0 += spec.tile_height) {
        const int y1 = std::min(y0 + spec.tile_height, spec.height);
        std::uint32_t* px = buf.data();
        for (int y = y0; y < y1; ++y) {
          const std::uint32_t r = H - 1u - static_cast<std::uint32_t>(y);
          const std::uint32_t t = r / bv, v = r % bv;
          for (std::uint32_t s = 0; s < bs; ++s) {
            const std::size_t o = st.block_offset({0, v, s, t});
            for (std::uint32_t u = 0; u < bu; ++u) *px++ = std::uint32_t{indices[o + u]};
          }
        }
        file.write_tiles(0, spec.width, y0, y1, OIIO::TypeDesc::UINT, buf.data());
      }
    }
    // The codebook: row p is parity table p.
    {
      const OIIO::ImageSpec& spec = specs[2 * k + 1];
      file.append(spec);
      const std::size_t K = st.codebook_size();
      std::vector<FT> buf;
      band_buffer(buf, spec, C, "slab " + std::to_string(k) + " codebook");
      for (int y0 = 0; y0 < spec.height; y0 += spec.tile_height) {
        const int y1 = std::min(y0 + spec.tile_height, spec.height);
        FT* px = buf.data();
        for (int y = y0; y < y1; ++y) {
          const auto table = st.table(static_cast<std::size_t>(y));
          for (std::size_t c = 0; c < K; ++c) {
            const auto ch = std::bit_cast<std::array<T, C>>(table[c]);
            for (std::size_t j = 0; j < C; ++j) {
              const FT f = F::put(ch[j]);
              if (!F::valid(f)) {
                std::ostringstream m;
                m << "slab " << k << " codebook: codeword " << c << ", sample " << y << " (parity table " << y
                  << "), channel " << names[j] << ": " << F::invalid_why << " (a field file holds finite values only)";
                file.fail(m.str());
              }
              *px++ = f;
            }
          }
        }
        file.write_tiles(0, spec.width, y0, y1, F::type(), buf.data());
      }
    }
  }
  file.commit();
}

/// Saves one VQ slab.
template <FileSample S, std::unsigned_integral Index, class Shape>
void save_vq_field(const std::filesystem::path& path, const LightField<S, TwoPlane, Vq<Index, Shape>>& slab,
                   const FieldInfo& info = {}, const VqSaveOptions& options = {}) {
  save_vq_field<S, Index, Shape>(path, std::span<const LightField<S, TwoPlane, Vq<Index, Shape>>>(&slab, 1), info,
                                 options);
}
/// Saves a vector of VQ slabs.
template <FileSample S, std::unsigned_integral Index, class Shape>
void save_vq_field(const std::filesystem::path& path, const std::vector<LightField<S, TwoPlane, Vq<Index, Shape>>>& slabs,
                   const FieldInfo& info = {}, const VqSaveOptions& options = {}) {
  save_vq_field<S, Index, Shape>(path, std::span<const LightField<S, TwoPlane, Vq<Index, Shape>>>(slabs), info,
                                 options);
}
/// Saves a loaded VQ file.
template <FileSample S, std::unsigned_integral Index, class Shape>
void save_vq_field(const std::filesystem::path& path, const VqFieldFile<S, Index, Shape>& file,
                   const VqSaveOptions& options = {}) {
  save_vq_field<S, Index, Shape>(path, std::span<const LightField<S, TwoPlane, Vq<Index, Shape>>>(file.slabs),
                                 file.info, options);
}

/// Loads a VQ file of samples S, indices of type Index and blocks of Shape, as stored: the
/// slabs' index arrays and codebooks (look them up directly, or decompress_storage them).
/// @throws Error naming the file and the field that is wrong, also when the file holds another
///         sample type, another index width (lightslab:vq.index_bits) or block shape
///         (lightslab:vq.block.*), or a dense field (lightslab:storage: load_field reads those).
template <FileSample S, std::unsigned_integral Index = std::uint16_t, class Shape = CubicBlock<2>>
VqFieldFile<S, Index, Shape> load_vq_field(const std::filesystem::path& path, const ReadLimits& limits = {}) {
  using F = detail::file_sample<S>;
  using T = typename sample_traits<S>::scalar_type;
  using FT = typename F::file_type;
  using St = typename Vq<Index, Shape>::template storage<S, 4>;
  constexpr std::size_t C = sample_traits<S>::channels;
  static_assert(sizeof(S) == C * sizeof(T), "a file sample must be C packed scalars");
  static_assert(detail::vq_file_index_v<Index>, "a VQ field file stores 8-, 16- or 32-bit indices");
  constexpr std::uint32_t index_bits = std::numeric_limits<Index>::digits;

  detail::FieldReader r(path, "load_vq_field");
  r.require_storage(FieldStorage::vq);
  r.template require_type<S>();
  const FieldHeader& h = r.header();
  if (h.vq.index_bits != index_bits)
    r.fail(std::string(field_key::vq_index_bits) + ": the file holds " + std::to_string(h.vq.index_bits) +
           "-bit indices, not the requested " + std::to_string(index_bits) + "-bit ones (the Index type)");
  if (h.vq.block != St::block) {
    auto shape = [](const Extents<4>& b) {
      std::ostringstream s;
      s << b[0] << " x " << b[1] << " x " << b[2] << " x " << b[3];
      return s.str();
    };
    r.fail("lightslab:vq.block.*: the file's blocks are " + shape(h.vq.block) + " (u, v, s, t) samples, not the " +
           "requested " + shape(St::block) + " (the Shape type)");
  }
  {
    std::uint64_t bytes = 0;  // indices and codebooks; each count below 2^34: no overflow
    for (std::uint32_t k = 0; k < h.slabs.size(); ++k) {
      const auto e = h.slabs[k].extents();
      std::uint64_t blocks = 1;
      for (std::size_t a = 0; a < 4; ++a) blocks *= (e[a] + St::block[a] - 1) / St::block[a];
      bytes += blocks * sizeof(Index) + h.vq.codebook_sizes[k] * St::block_volume * sizeof(S) +
               2 * h.vq.stream_bytes[k];  // the stream and its byte planes (at most the indices' size)
    }
    r.check_allocation(bytes, limits);
  }
  const std::vector<std::string> names = field_channel_names(F::code, F::covered);
  VqFieldFile<S, Index, Shape> out;
  out.info = h.info;
  out.slabs.reserve(h.slabs.size());
  for (std::uint32_t k = 0; k < h.slabs.size(); ++k) {
    const std::string slab = "slab " + std::to_string(k);
    const std::uint64_t K = h.vq.codebook_sizes[k];  // 1..2^index_bits, checked with the header
    std::optional<St> st;
    try {
      st.emplace(h.slabs[k].extents(), static_cast<std::size_t>(K));
    } catch (const Error& e) {
      r.fail(slab + ": " + e.what());
    } catch (const std::bad_alloc&) {
      r.fail(slab + ": out of memory");
    }
    // The index stream: one zstd frame, then the indices checked against K.
    if (h.vq.index_codings[k] != VqIndexCoding::atlas) {
      const std::uint32_t part = 2 * k;
      const detail::SlabLayout& L = r.layout(part);
      const int band = r.band_rows(part);
      const std::string what = slab + " indices";
      const std::uint64_t n = h.vq.stream_bytes[k];
      std::vector<std::uint32_t> buf;
      std::vector<std::byte> z;
      try {
        buf.resize(static_cast<std::size_t>(L.width) * static_cast<std::size_t>(band));
        z.resize(static_cast<std::size_t>(n));
      } catch (const std::bad_alloc&) {
        r.fail(what + ": out of memory for the zstd stream");
      }
      for (int y0 = 0; y0 < L.height; y0 += band) {
        const int y1 = std::min(y0 + band, L.height);
        r.read_rows(part, y0, y1, OIIO::TypeDesc::UINT, buf.data(), what);
        const std::size_t first = static_cast<std::size_t>(y0) * static_cast<std::size_t>(L.width);
        const std::size_t words = static_cast<std::size_t>(y1 - y0) * static_cast<std::size_t>(L.width);
        for (std::size_t w = 0; w < words; ++w)
          for (std::size_t j = 0; j < 4; ++j) {
            const std::size_t b = 4 * (first + w) + j;
            const auto byte = static_cast<std::uint8_t>(buf[w] >> (8 * j));
            if (b < n)
              z[b] = std::byte{byte};
            else if (byte != 0)
              r.fail(what + ": nonzero padding after the " + std::to_string(n) + " bytes of the zstd stream (" +
                     field_key::vq_index_stream_bytes + ")");
          }
      }
      const std::span<Index> indices = st->indices();
      try {
        const std::string why = detail::decode_indices_problem(std::span<const std::byte>(z), indices,
                                                               h.vq.index_codings[k] == VqIndexCoding::zstd_planes);
        if (!why.empty()) r.fail(what + ": " + why);
      } catch (const std::bad_alloc&) {
        r.fail(what + ": out of memory for the byte planes");
      }
      const Extents<4> b = st->block_extents();
      for (std::size_t o = 0; o < indices.size(); ++o)
        if (indices[o] >= K) {
          const std::size_t u = o % b[0], v = o / b[0] % b[1], s = o / (std::size_t{b[0]} * b[1]) % b[2],
                            t = o / (std::size_t{b[0]} * b[1] * b[2]);
          std::ostringstream m;
          m << what << ": block (u,v,s,t) = (" << u << ", " << v << ", " << s << ", " << t
            << ") has codeword index " << std::uint64_t{indices[o]} << ", but " << field_key::vq_codebook_size
            << " is " << K;
          r.fail(m.str());
        }
    }
    // The index atlas.
    else {
      const std::uint32_t part = 2 * k;
      const detail::SlabLayout& L = r.layout(part);
      const Extents<4> b = st->block_extents();  // the atlas's, checked with the header
      const std::uint32_t bu = b[0], bv = b[1], bs = b[2];
      const std::uint32_t H = static_cast<std::uint32_t>(L.height);
      const int band = r.band_rows(part);
      const std::string what = slab + " indices";
      std::vector<std::uint32_t> buf;
      try {
        buf.resize(static_cast<std::size_t>(L.width) * static_cast<std::size_t>(band));
      } catch (const std::bad_alloc&) {
        r.fail(what + ": out of memory for a band of pixels");
      }
      const std::span<Index> indices = st->indices();
      for (int y0 = 0; y0 < L.height; y0 += band) {
        const int y1 = std::min(y0 + band, L.height);
        r.read_rows(part, y0, y1, OIIO::TypeDesc::UINT, buf.data(), what);
        const std::uint32_t* px = buf.data();
        for (int y = y0; y < y1; ++y) {
          const std::uint32_t row = H - 1u - static_cast<std::uint32_t>(y);
          const std::uint32_t t = row / bv, v = row % bv;
          for (std::uint32_t s = 0; s < bs; ++s) {
            const std::size_t o = st->block_offset({0, v, s, t});
            for (std::uint32_t u = 0; u < bu; ++u) {
              const std::uint32_t i = *px++;
              if (i >= K) {
                std::ostringstream m;
                m << what << ": block (u,v,s,t) = (" << u << ", " << v << ", " << s << ", " << t
                  << ") has codeword index " << i << ", but " << field_key::vq_codebook_size << " is " << K;
                r.fail(m.str());
              }
              indices[o + u] = static_cast<Index>(i);
            }
          }
        }
      }
    }
    // The codebook: row p is parity table p.
    {
      const std::uint32_t part = 2 * k + 1;
      const detail::SlabLayout& L = r.layout(part);
      const int band = r.band_rows(part);
      const std::string what = slab + " codebook";
      std::vector<FT> buf;
      try {
        buf.resize(static_cast<std::size_t>(L.width) * static_cast<std::size_t>(band) * C);
      } catch (const std::bad_alloc&) {
        r.fail(what + ": out of memory for a band of pixels");
      }
      for (int y0 = 0; y0 < L.height; y0 += band) {
        const int y1 = std::min(y0 + band, L.height);
        r.read_rows(part, y0, y1, F::type(), buf.data(), what);
        const FT* px = buf.data();
        for (int y = y0; y < y1; ++y) {
          const auto table = st->table(static_cast<std::size_t>(y));
          for (std::size_t c = 0; c < K; ++c, px += C) {
            std::array<T, C> ch;
            for (std::size_t j = 0; j < C; ++j) {
              const FT f = px[L.channel_of[j]];
              if (!F::valid(f)) {
                std::ostringstream m;
                m << what << ": codeword " << c << ", sample " << y << " (parity table " << y << "), channel "
                  << names[j] << ": " << F::invalid_why;
                r.fail(m.str());
              }
              ch[j] = F::get(f);
            }
            table[c] = std::bit_cast<S>(ch);
          }
        }
      }
    }
    out.slabs.emplace_back(h.slabs[k], std::move(*st));
  }
  return out;
}

}  // namespace lightslab
