// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Vq<Index, Shape>: vector-quantized storage of a field (the paper's section 5), a
/// backend policy like Cpu, so a compressed field is still one `LightField<Sample, Param, Vq<>>`.
///
/// The grid is cut into blocks of `Shape` samples (default 2 in every dimension: 2x2x2x2 = 16
/// samples of a two-plane field). Each block is replaced by the index of a *codeword*, a block of
/// samples from a codebook of K entries. The storage holds
///  - the index array: one `Index` per block, extents ceil(n_d / b_d), dimension 0 fastest;
///  - the codebook: K codewords of V samples (V = the block's volume), stored codeword by
///    codeword, codeword k's sample p at k * V + p, where p, the sample's "parity", is its
///    position inside the block (the grid index modulo the block shape, dimension 0 fastest).
///    The paper's *parity tables* are views of it: table(p), a StridedSpan, is sample p of every
///    codeword, table[parity][k] = sample `parity` of codeword k (file formats and the GL
///    backend store the tables so). A linear lookup's taps in one block thus share the cache
///    line(s) of one codeword, where separate tables put each tap in a line of its own.
/// So fetch(idx) = table[idx mod b][index[idx / b]]: a table lookup, and reconstruction (nearest or
/// quadrilinear, backend/reconstruct.hpp) samples the compressed form directly through fetch, with
/// no decompressed copy. Since reconstruction evaluates the same arithmetic for every storage, a
/// lookup in a Vq field is bit-identical to the same lookup in its decompressed Cpu copy
/// (`decompress`, for tests and tools) for every sample type.
/// Where n_d is not a multiple of b_d, the last blocks hang over the edge; the samples outside
/// the grid are never fetched (the trainer fills them by clamping to the edge).
///
/// Sizes: K <= 2^bits(Index) (a `std::uint16_t` index, the paper's, allows 65,536 codewords), and
/// size_bytes() = indices + codebook, the memory the compressed field occupies. A storage made
/// from extents alone has one all-zero codeword and every index 0 (a zero field, like Cpu's).
/// Codebook and index arrays are checked for consistency (every index below K) by `validate`,
/// which the readers call; fetch itself trusts them.
#pragma once

#include <array>
#include <bit>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "../concepts/backend.hpp"
#include "../core/error.hpp"
#include "../core/strided_span.hpp"
#include "../detail/simd.hpp"
#include "cpu.hpp"

namespace lightslab {

/// Blocks of Side samples in every dimension (the paper's: CubicBlock<2>).
template <std::uint32_t Side>
  requires(Side >= 1)
struct CubicBlock {
  template <std::size_t R>
  static constexpr Extents<R> shape() noexcept {
    Extents<R> e{};
    for (auto& x : e) x = Side;
    return e;
  }
};

/// Blocks of the given extents, one per dimension (dimension 0 first), e.g. BlockShape<2, 2, 1, 1>
/// for 2x2 blocks in (u,v) only.
template <std::uint32_t... Sides>
  requires(sizeof...(Sides) >= 1 && ((Sides >= 1) && ...))
struct BlockShape {
  template <std::size_t R>
    requires(R == sizeof...(Sides))
  static constexpr Extents<R> shape() noexcept {
    return Extents<R>{Sides...};
  }
};

template <std::unsigned_integral Index = std::uint16_t, class Shape = CubicBlock<2>>
struct Vq {
  using index_type = Index;
  using shape_type = Shape;

  template <SampleType S, std::size_t R>
  class storage {
   public:
    using sample_type = S;
    using index_type = Index;
    static constexpr std::size_t rank = R;
    /// Samples per block along each dimension.
    static constexpr Extents<R> block = Shape::template shape<R>();
    /// Samples per block (the number of parity tables).
    static constexpr std::size_t block_volume = [] {
      std::size_t v = 1;
      for (auto b : block) v *= b;
      return v;
    }();
    /// Whether every block side is 2 (the paper's blocks; corners() has a path of its own).
    static constexpr bool sides_of_two = [] {
      for (auto b : block)
        if (b != 2) return false;
      return true;
    }();
    /// The parity step of each dimension (parity_of's weights): the product of the lower
    /// dimensions' block sides, as ImageMajor lays out a grid of the block's extents.
    static constexpr std::array<std::size_t, R> parity_stride = ImageMajor::strides<R>(block);
    /// One zero sample follows the codebook, so that vector loads of a sample's channels may read
    /// past the last one (the 3-channel quadrilinear kernel, backend/reconstruct.hpp).
    static constexpr bool pads_one_sample = true;
    /// The largest codebook an Index can address.
    static constexpr std::size_t max_codebook_size = std::size_t{std::numeric_limits<Index>::max()} + 1;

    /// A zero field: one all-zero codeword, every index 0.
    explicit storage(const Extents<R>& extents) : storage(extents, 1) {}

    /// Extents and a codebook of `codebook_size` all-zero codewords, every index 0; fill with
    /// set_codeword and set_index. @throws Error on a zero extent, overflow or a codebook size
    /// of 0 or above max_codebook_size.
    storage(const Extents<R>& extents, std::size_t codebook_size) : extents_(extents) {
      (void)detail::checked_count(extents, sizeof(S), "lightslab::Vq storage");
      for (std::size_t d = 0; d < R; ++d) blocks_[d] = (extents[d] + block[d] - 1) / block[d];
      const std::size_t n_blocks = detail::checked_count(blocks_, sizeof(Index), "lightslab::Vq storage (index array)");
      check_codebook_size(codebook_size);
      k_ = codebook_size;
      index_stride_ = ImageMajor::strides<R>(blocks_);
      n_blocks_ = n_blocks;
      indices_.assign(n_blocks + 1, Index{0});  // + one padding index (corner_block's paired reads)
      codebook_.assign(block_volume * k_ + 1, S{});  // + the padding sample (pads_one_sample)
    }

    const Extents<R>& extents() const noexcept { return extents_; }
    /// Extents of the index array: blocks along each dimension.
    const Extents<R>& block_extents() const noexcept { return blocks_; }
    /// Samples of the field (the grid's, not the compressed size).
    std::size_t size() const noexcept {
      std::size_t n = 1;
      for (auto e : extents_) n *= e;
      return n;
    }
    /// Bytes of the compressed form: the index array plus the codebook.
    std::size_t size_bytes() const noexcept { return index_bytes() + codebook_bytes(); }
    std::size_t index_bytes() const noexcept { return n_blocks_ * sizeof(Index); }
    std::size_t codebook_bytes() const noexcept { return block_volume * k_ * sizeof(S); }
    std::size_t codebook_size() const noexcept { return k_; }
    std::size_t block_count() const noexcept { return n_blocks_; }

    /// The stored sample at grid index idx: table[parity][index of its block].
    /// @pre idx[d] < extents()[d]
    S fetch(const Extents<R>& idx) const noexcept {
      std::size_t o = 0, p = 0;
      for (std::size_t d = 0; d < R; ++d) {
        o += std::size_t{idx[d] / block[d]} * index_stride_[d];
        p += std::size_t{idx[d] % block[d]} * parity_stride[d];
      }
      return codebook_[std::size_t{indices_[o]} * block_volume + p];
    }

    /// The addresses of the 2^R samples at i0 + (bit d of c) * next[d], into out[c] (dimension 0
    /// in the lowest bit): the footprint of a linear lookup, with one block/parity split per
    /// dimension. @pre i0[d] + next[d] < extents()[d], next[d] in {0, 1}
    void corners(const Extents<R>& i0, const std::array<std::uint32_t, R>& next, const S** out) const noexcept {
      constexpr std::size_t C = std::size_t{1} << R;
      const S* const book = codebook_.data();
      if constexpr (sides_of_two) {
        // Blocks of 2 in every dimension. The lower tap's parity P has bit d = i0[d] odd; the
        // upper tap of dimension d flips bit d where next[d] = 1, so corner c's parity is
        // P ^ (c & flip); its block is the lower tap's plus index_stride[d] for each dimension
        // d of c where i0[d] is odd and next[d] = 1 (an even i0[d] keeps both taps in one block).
        std::size_t base = 0, parity = 0, flip = 0, step[R];
        [&]<std::size_t... D>(std::index_sequence<D...>) {
          ((base += std::size_t{i0[D] >> 1} * index_stride_[D],
            parity |= std::size_t{i0[D] & 1u} << D,
            flip |= std::size_t{next[D]} << D,
            step[D] = index_stride_[D] & (std::size_t{0} - std::size_t{i0[D] & next[D] & 1u})),
           ...);
        }(std::make_index_sequence<R>{});
        // the 2^R block offsets: sums over the subsets of step, doubling per dimension
        std::size_t off[C];
        off[0] = base;
        [&]<std::size_t... D>(std::index_sequence<D...>) {
          ((subset_sums<D>(off, step[D])), ...);
        }(std::make_index_sequence<R>{});
        [&]<std::size_t... Cs>(std::index_sequence<Cs...>) {
          ((out[Cs] = book + std::size_t{indices_[off[Cs]]} * C + (parity ^ (Cs & flip))), ...);
        }(std::make_index_sequence<C>{});
      } else {
        // per dimension, the lower and upper tap's index offset (o) and parity offset (p), with
        // the dimension a constant so that the block sides are too (shifts and masks, not divisions)
        std::size_t o[R][2], p[R][2];
        [&]<std::size_t... D>(std::index_sequence<D...>) {
          ((o[D][0] = std::size_t{i0[D] / block[D]} * index_stride_[D],
            o[D][1] = std::size_t{(i0[D] + next[D]) / block[D]} * index_stride_[D],
            p[D][0] = std::size_t{i0[D] % block[D]} * parity_stride[D],
            p[D][1] = std::size_t{(i0[D] + next[D]) % block[D]} * parity_stride[D]),
           ...);
        }(std::make_index_sequence<R>{});
        [&]<std::size_t... Cs>(std::index_sequence<Cs...>) {
          ((out[Cs] = book + std::size_t{indices_[corner_offset<Cs>(o)]} * block_volume + corner_offset<Cs>(p)), ...);
        }(std::make_index_sequence<C>{});
      }
    }

    /// The origin of corner_block's offsets: the first codebook sample.
    const S* corner_origin() const noexcept { return codebook_.data(); }
    /// Whether corner_block's int32 offsets reach every index and every codebook sample's byte.
    bool has_corner_block() const noexcept {
      constexpr std::size_t top = static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max());
      return sides_of_two && n_blocks_ < top && k_ < top / (block_volume * sizeof(S));
    }

    /// corners() for detail::block_lanes footprints at once, in lane-wise vector code (blocks of
    /// 2): out[c][k] = the offset in bytes from corner_origin() of corner c of lane k, whose
    /// lower taps are i0[d][k]: the sample corners() addresses for that lane, lane for lane (in
    /// bytes, so that the per-lane loads need no scaling of their own). A pair of
    /// 16-bit indices of dimension-0 neighbour blocks is read as one 32-bit word (scalar loads:
    /// on Zen 4 they beat AVX-512 gathers, 1.34x against 1.45x the dense lookup's time in one
    /// measurement), hence the padding index.
    /// @pre has_corner_block(); for every lane the preconditions of corners()
    void corner_block(const std::int32_t (&i0)[R][detail::block_lanes], const std::array<std::uint32_t, R>& next,
                      std::int32_t (&out)[std::size_t{1} << R][detail::block_lanes]) const noexcept
      requires sides_of_two
    {
      constexpr std::size_t C = std::size_t{1} << R;
#if defined(LIGHTSLAB_VECTOR_EXT)
      using detail::i32xN;
      i32xN base{}, parity{}, step[R];
      std::int32_t flip = 0;
      for (std::size_t d = 0; d < R; ++d) {
        i32xN i;
        std::memcpy(&i, i0[d], sizeof i);
        const i32xN odd = i & 1;
        const auto stride = static_cast<std::int32_t>(index_stride_[d]);
        base += (i >> 1) * stride;
        parity |= odd << static_cast<int>(d);
        step[d] = next[d] ? odd * stride : i32xN{};
        flip |= static_cast<std::int32_t>(next[d] << d);
      }
      // the 2^R block offsets: sums over the subsets of step, doubling per dimension
      i32xN off[C];
      off[0] = base;
      for (std::size_t d = 0; d < R; ++d)
        for (std::size_t m = 0; m < (std::size_t{1} << d); ++m) off[m + (std::size_t{1} << d)] = off[m] + step[d];
      // corner c + 1 (upper in dimension 0) is in the block after corner c's where step[0] = 1
      // (index_stride_[0] == 1), else in the same one
      const i32xN upper0 = step[0] != 0;
#if defined(__AVX512F__) && defined(__FMA__)  // as detail/simd.hpp includes immintrin.h
      const Window window = [&] {  // the block's lanes in a window of 32 indices, for index_window
        i32xN i;
        std::memcpy(&i, i0[0], sizeof i);
        return Window(i >> 1);
      }();
#endif
      constexpr auto word = static_cast<std::int32_t>(C * sizeof(S));  // bytes of a codeword
      constexpr auto size = static_cast<std::int32_t>(sizeof(S));
      for (std::size_t c = 0; c < C; c += 2) {
        i32xN lo, hi;
#if defined(__AVX512F__) && defined(__FMA__)  // as detail/simd.hpp includes immintrin.h
        if (!(window.narrow && index_window(off[c], window, lo, hi)))
#endif
          index_pair(off[c], lo, hi);
        const i32xN a = lo * word + (parity ^ static_cast<std::int32_t>(c & flip)) * size;
        const i32xN b = ((upper0 & hi) | (~upper0 & lo)) * word + (parity ^ static_cast<std::int32_t>((c + 1) & flip)) * size;
        std::memcpy(out[c], &a, sizeof a);
        std::memcpy(out[c + 1], &b, sizeof b);
      }
#else
      const S* const book = codebook_.data();
      for (std::size_t k = 0; k < detail::block_lanes; ++k) {
        Extents<R> lane;
        for (std::size_t d = 0; d < R; ++d) lane[d] = static_cast<std::uint32_t>(i0[d][k]);
        const S* c[C];
        corners(lane, next, c);
        for (std::size_t j = 0; j < C; ++j) out[j][k] = static_cast<std::int32_t>((c[j] - book) * sizeof(S));
      }
#endif
    }

   private:
#if defined(LIGHTSLAB_VECTOR_EXT) && defined(__AVX512F__) && defined(__FMA__)
    /// index_window's reach: the largest spread of the lanes' dimension-0 blocks it serves (the
    /// pair of block b0 + 30 is the last that 32 indices from b0 hold).
    static constexpr std::int32_t window_reach = 30;
    /// Where the lanes of a block find their index pairs in a window of 32 indices starting at
    /// their least dimension-0 block: the same for every pair of the block, so found once.
    struct Window {
      explicit Window(detail::i32xN blocks) noexcept : b0(blocks) {
        // (no _mm512_reduce_*, _mm512_min_epi32 or unmasked permutes: GCC 12 warns of the
        // undefined sources its forms of them use, -Wmaybe-uninitialized, wherever they inline)
        detail::i32xN lo = b0, hi = b0;  // folded four times: lane 0 holds the least and the largest
        const auto fold = [&](auto rotated) {
          const detail::i32xN l = rotated(lo), h = rotated(hi);
          lo = l < lo ? l : lo, hi = h > hi ? h : hi;
        };
        fold([](detail::i32xN v) { return __builtin_shufflevector(v, v, 8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7); });
        fold([](detail::i32xN v) { return __builtin_shufflevector(v, v, 4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11); });
        fold([](detail::i32xN v) { return __builtin_shufflevector(v, v, 2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13); });
        fold([](detail::i32xN v) { return __builtin_shufflevector(v, v, 1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14); });
        b0_min = lo[0];
        narrow = hi[0] - b0_min <= window_reach;
        // lane k's pair starts at index d = b0[k] - b0_min of the window: dword d / 2, and for
        // an odd d the high half of it with the low half of the next
        const detail::i32xN d = b0 - b0_min;
        const detail::i32xN next = (d >> 1) + 1;
        j = reinterpret_cast<__m512i>(d >> 1);
        j1 = reinterpret_cast<__m512i>(next < 15 ? next : detail::i32xN{} + 15);
        odd = reinterpret_cast<detail::u32xN>(d & 1);
      }
      detail::i32xN b0;         ///< each lane's dimension-0 block
      std::int32_t b0_min = 0;  ///< the least of them
      bool narrow = false;      ///< whether their spread is at most window_reach
      __m512i j, j1;            ///< the dwords holding each lane's pair, and the next ones
      detail::u32xN odd;        ///< 1 where a lane's pair starts at an odd index
    };
    /// index_pair's result, read from one 64-byte window of the index array instead of one word
    /// per lane, where the 16 lanes share the rest of their offset (off[k] - b0[k] is the same in
    /// every lane: they lie in one row of blocks along dimension 0, as a frame's neighbouring
    /// pixels do) and the window lies inside the array. False, with lo and hi untouched, where not.
    /// @pre w.narrow
    bool index_window(detail::i32xN off, const Window& w, detail::i32xN& lo, detail::i32xN& hi) const noexcept {
      if constexpr (sizeof(Index) != 2 || std::endian::native != std::endian::little) {
        return false;
      } else {
        const detail::i32xN row = off - w.b0;  // the offset of block 0 of each lane's row
        const std::int32_t r0 = row[0];
        if (detail::mask_bits(row != r0) != 0) return false;
        const std::size_t start = static_cast<std::size_t>(r0) + static_cast<std::size_t>(w.b0_min);
        if (start + 32 > indices_.size()) return false;  // the window's 32 indices, the padding one included
        const __m512i words = _mm512_loadu_si512(indices_.data() + start);
        const auto a = reinterpret_cast<detail::u32xN>(_mm512_maskz_permutexvar_epi32(0xFFFF, w.j, words));
        const auto b = reinterpret_cast<detail::u32xN>(_mm512_maskz_permutexvar_epi32(0xFFFF, w.j1, words));
        const detail::u32xN pair = (a >> (w.odd * 16u)) | ((b << 16u) & (0u - w.odd));
        lo = reinterpret_cast<detail::i32xN>(pair & 0xFFFFu);
        hi = reinterpret_cast<detail::i32xN>(pair >> 16u);
        return true;
      }
    }
#endif
#if defined(LIGHTSLAB_VECTOR_EXT)
    /// lo[k] = indices_[off[k]], hi[k] = indices_[off[k] + 1] (the padding index past the last).
    void index_pair(detail::i32xN off, detail::i32xN& lo, detail::i32xN& hi) const noexcept {
      const Index* const ix = indices_.data();
      if constexpr (sizeof(Index) == 2 && std::endian::native == std::endian::little) {
        detail::i32xN w;
        for (std::size_t k = 0; k < detail::block_lanes; ++k) {
          std::uint32_t x;
          std::memcpy(&x, ix + off[k], sizeof x);
          w[k] = static_cast<std::int32_t>(x);
        }
        // the little-endian word: index off in the low half, off + 1 in the high half
        lo = w & 0xFFFF;
        hi = (w >> 16) & 0xFFFF;
      } else {
        for (std::size_t k = 0; k < detail::block_lanes; ++k) {
          lo[k] = static_cast<std::int32_t>(ix[off[k]]);
          hi[k] = static_cast<std::int32_t>(ix[off[k] + 1]);
        }
      }
    }
#endif

   public:
    /// off[m + 2^D] = off[m] + step for m < 2^D.
    template <std::size_t D>
    static void subset_sums(std::size_t* off, std::size_t step) noexcept {
      [&]<std::size_t... M>(std::index_sequence<M...>) {
        ((off[M + (std::size_t{1} << D)] = off[M] + step), ...);
      }(std::make_index_sequence<std::size_t{1} << D>{});
    }

    /// The sum over dimensions d of off[d][bit d of c].
    template <std::size_t Corner>
    static std::size_t corner_offset(const std::size_t (&off)[R][2]) noexcept {
      return [&]<std::size_t... D>(std::index_sequence<D...>) {
        return (off[D][(Corner >> D) & 1u] + ...);
      }(std::make_index_sequence<R>{});
    }

    // ---- the index array ----------------------------------------------------------------------
    std::size_t block_offset(const Extents<R>& b) const noexcept {
      std::size_t o = 0;
      for (std::size_t d = 0; d < R; ++d) o += std::size_t{b[d]} * index_stride_[d];
      return o;
    }
    /// The codeword index of block b (a block-grid index). @pre b[d] < block_extents()[d]
    Index index(const Extents<R>& b) const noexcept { return indices_[block_offset(b)]; }
    /// @pre b inside block_extents(), k < codebook_size()
    void set_index(const Extents<R>& b, Index k) noexcept { indices_[block_offset(b)] = k; }
    /// Every block's index, dimension 0 fastest.
    std::span<const Index> indices() const noexcept { return {indices_.data(), n_blocks_}; }
    std::span<Index> indices() noexcept { return {indices_.data(), n_blocks_}; }

    // ---- the codebook ---------------------------------------------------------------------------
    /// Parity p of a position inside a block (o[d] < block[d]): sum of o[d] * parity stride.
    static constexpr std::size_t parity_of(const Extents<R>& o) noexcept {
      std::size_t p = 0;
      for (std::size_t d = 0; d < R; ++d) p += std::size_t{o[d]} * parity_stride[d];
      return p;
    }
    /// The paper's parity table p: sample p of every codeword (a view: every block_volume-th
    /// sample of the codebook). @pre p < block_volume
    StridedSpan<const S> table(std::size_t p) const noexcept { return {codebook_.data() + p, k_, block_volume}; }
    StridedSpan<S> table(std::size_t p) noexcept { return {codebook_.data() + p, k_, block_volume}; }
    /// Codeword k: its block_volume samples in parity order (dimension 0 fastest). @pre k < codebook_size()
    std::span<const S, block_volume> codeword(std::size_t k) const noexcept {
      return std::span<const S, block_volume>(codebook_.data() + k * block_volume, block_volume);
    }
    /// The whole codebook, codeword by codeword: codebook_size() * block_volume samples.
    std::span<const S> codewords() const noexcept { return {codebook_.data(), block_volume * k_}; }
    /// Sample p of codeword k.
    S codeword_sample(std::size_t k, std::size_t p) const noexcept { return codebook_[k * block_volume + p]; }
    /// Sets codeword k from block_volume samples in parity order (dimension 0 fastest).
    void set_codeword(std::size_t k, std::span<const S> samples) noexcept {
      for (std::size_t p = 0; p < block_volume; ++p) codebook_[k * block_volume + p] = samples[p];
    }

    /// Throws Error naming the first index at or above codebook_size(), if any.
    void validate(const std::string& where = "lightslab::Vq storage") const {
      for (std::size_t i = 0; i < n_blocks_; ++i)
        if (std::size_t{indices_[i]} >= k_) {
          std::ostringstream s;
          s << where << ": block " << i << " has codeword index " << std::size_t{indices_[i]}
            << ", but the codebook has " << k_ << " entries";
          throw Error(s.str());
        }
    }

   private:
    static void check_codebook_size(std::size_t k) {
      if (k == 0 || k > max_codebook_size) {
        std::ostringstream s;
        s << "lightslab::Vq storage: codebook size " << k << " outside 1.." << max_codebook_size
          << " (the index type's range)";
        throw Error(s.str());
      }
    }

    Extents<R> extents_{};
    Extents<R> blocks_{};
    std::array<std::size_t, R> index_stride_{};
    std::size_t k_ = 0;
    std::size_t n_blocks_ = 0;
    // both arrays as the Cpu storage allocates its grid: 2 MiB aligned and advised as huge pages
    // from 4 MiB on (4 KiB pages cost a 2^16 codebook's random reads TLB misses)
    std::vector<Index, detail::HugePageAllocator<Index>> indices_;  ///< n_blocks_ indices and one padding index (0)
    std::vector<S, detail::HugePageAllocator<S>> codebook_;  ///< k_ codewords of block_volume samples, codeword k at k * block_volume; one padding sample
  };
};

/// The paper's configuration: 16-bit indices, 2x2x2x2 blocks.
using PaperVq = Vq<std::uint16_t, CubicBlock<2>>;

/// Whether B is a Vq backend.
template <class B>
struct is_vq_backend : std::false_type {};
template <std::unsigned_integral I, class Shape>
struct is_vq_backend<Vq<I, Shape>> : std::true_type {};
template <class B>
inline constexpr bool is_vq_backend_v = is_vq_backend<B>::value;

/// A dense Cpu copy of a Vq storage's samples (for tests and tools: rendering reads the
/// compressed form directly and never makes one).
template <class Layout = ImageMajor, class VqStorage>
  requires requires(const VqStorage& v) { v.table(0); VqStorage::block_volume; }
typename Cpu<Layout>::template storage<typename VqStorage::sample_type, VqStorage::rank> decompress_storage(
    const VqStorage& vq) {
  constexpr std::size_t R = VqStorage::rank;
  typename Cpu<Layout>::template storage<typename VqStorage::sample_type, R> out(vq.extents());
  const Extents<R> e = vq.extents();
  Extents<R> idx{};
  const std::size_t n = out.size();
  for (std::size_t i = 0; i < n; ++i) {
    out.store(idx, vq.fetch(idx));
    for (std::size_t d = 0; d < R; ++d) {
      if (++idx[d] < e[d]) break;
      idx[d] = 0;
    }
  }
  return out;
}

}  // namespace lightslab
