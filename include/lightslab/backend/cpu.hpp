// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Cpu<Layout>, the reference backend: dense samples in one contiguous, 64-byte
/// aligned block of memory.
///
/// Layout policies map a grid index to a memory offset:
///  - `ImageMajor` (default): dimension 0 fastest, so each (s,t) sample of a two-plane field owns
///    one contiguous, row-major (u,v) image (the paper's "2D array of images"). The 16 taps of a
///    quadrilinear lookup are 8 pairs of neighbouring samples (a u-pair in 2 rows of 4 images),
///    so 8 cache lines in the usual case. No dense order does better for a 2^4 footprint: some
///    dimension's neighbours are always a stride apart, and blocked orders (2x2x2x2 bricks)
///    straddle brick borders often enough to touch more lines on average. Camera rays are
///    coherent in (u,v) along a row and nearly constant in (s,t), so neighbouring rays reuse
///    the same lines; bench/lookup_bench measures both coherent and random rays.
/// Storage is zero-initialized; its size is checked for overflow before allocating, and a failed
/// allocation throws lightslab::Error naming the size. On Linux, storage of 4 MiB or more is
/// aligned to 2 MiB and advised as huge pages (madvise MADV_HUGEPAGE, honoured where transparent
/// huge pages are enabled "always" or "madvise"): a 4D lookup's taps lie in four images far
/// apart, and 4 KiB pages made TLB misses a large part of a lookup's cost.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstring>
#include <limits>
#include <memory>
#include <new>
#include <sstream>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "../concepts/backend.hpp"
#include "../core/error.hpp"
#include "../fwd.hpp"

namespace lightslab {

/// Dimension 0 fastest, then 1, ... (row-major over the reversed index).
struct ImageMajor {
  template <std::size_t R>
  static constexpr std::array<std::size_t, R> strides(const Extents<R>& e) noexcept {
    std::array<std::size_t, R> s{};
    std::size_t acc = 1;
    for (std::size_t d = 0; d < R; ++d) {
      s[d] = acc;
      acc *= e[d];
    }
    return s;
  }
};

namespace detail {

/// Bytes from which storage is aligned to and advised as huge pages.
inline constexpr std::size_t huge_page_threshold = std::size_t{4} << 20;
inline constexpr std::size_t huge_page_bytes = std::size_t{2} << 20;

/// A std::allocator-like allocator with the policy for large arrays (the Cpu storage's grid, the
/// Vq storage's index array and codebook): blocks of huge_page_threshold bytes or more are
/// aligned to huge_page_bytes and, on Linux, advised as huge pages (advice only: failure changes
/// nothing but speed); smaller ones are aligned to 64 bytes. The alignment depends only on the
/// element count, so deallocate finds it again.
template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() noexcept = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}
  static std::align_val_t alignment(std::size_t n) noexcept {
    return std::align_val_t{n * sizeof(T) >= huge_page_threshold ? huge_page_bytes
                                                                 : std::max<std::size_t>(alignof(T), 64)};
  }
  T* allocate(std::size_t n) {
    if (n > std::numeric_limits<std::size_t>::max() / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
    void* p = ::operator new(bytes, alignment(n));
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (bytes >= huge_page_threshold) (void)::madvise(p, bytes / huge_page_bytes * huge_page_bytes, MADV_HUGEPAGE);
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) noexcept { ::operator delete(static_cast<void*>(p), alignment(n)); }
  template <class U>
  friend bool operator==(const HugePageAllocator&, const HugePageAllocator<U>&) noexcept {
    return true;
  }
};

/// Number of elements of the extents, or throws when it (or its size in bytes) overflows.
template <std::size_t R>
std::size_t checked_count(const Extents<R>& e, std::size_t element_bytes, const char* who) {
  std::size_t n = 1;
  for (std::size_t d = 0; d < R; ++d) {
    if (e[d] == 0) {
      std::ostringstream s;
      s << who << ": extent " << d << " is zero";
      throw Error(s.str());
    }
    if (n > std::numeric_limits<std::size_t>::max() / e[d] / element_bytes) {
      std::ostringstream s;
      s << who << ": extents overflow the address space (";
      for (std::size_t k = 0; k < R; ++k) s << (k ? " x " : "") << e[k];
      s << " samples of " << element_bytes << " bytes)";
      throw Error(s.str());
    }
    n *= e[d];
  }
  return n;
}

}  // namespace detail

template <class Layout>
struct Cpu {
  using layout_type = Layout;

  template <SampleType S, std::size_t R>
  class storage {
   public:
    using sample_type = S;
    static constexpr std::size_t rank = R;
    /// One zero sample follows the grid, so that vector loads of a sample's channels may read
    /// past the last one (the 3-channel quadrilinear kernel, backend/reconstruct.hpp).
    static constexpr bool pads_one_sample = true;

    /// Allocates a zero-initialized grid. @throws Error on a zero extent, overflow or out of memory.
    explicit storage(const Extents<R>& extents)
        : extents_(extents),
          strides_(Layout::strides(extents)),
          size_(detail::checked_count(extents, sizeof(S), "lightslab::Cpu storage")) {
      allocate();
      std::memset(static_cast<void*>(data_.get()), 0, (size_ + 1) * sizeof(S));
    }
    storage(const storage& o) : extents_(o.extents_), strides_(o.strides_), size_(o.size_) {
      allocate();
      std::memcpy(static_cast<void*>(data_.get()), o.data_.get(), (size_ + 1) * sizeof(S));
    }
    storage& operator=(const storage& o) {
      if (this != &o) *this = storage(o);
      return *this;
    }
    storage(storage&&) noexcept = default;
    storage& operator=(storage&&) noexcept = default;

    const Extents<R>& extents() const noexcept { return extents_; }
    const std::array<std::size_t, R>& strides() const noexcept { return strides_; }
    std::size_t size() const noexcept { return size_; }
    std::size_t size_bytes() const noexcept { return size_ * sizeof(S); }
    S* data() noexcept { return data_.get(); }
    const S* data() const noexcept { return data_.get(); }

    std::size_t offset(const Extents<R>& idx) const noexcept {
      std::size_t o = 0;
      for (std::size_t d = 0; d < R; ++d) o += std::size_t{idx[d]} * strides_[d];
      return o;
    }
    /// @pre idx[d] < extents()[d] for every d
    S fetch(const Extents<R>& idx) const noexcept { return data_[offset(idx)]; }
    void store(const Extents<R>& idx, const S& s) noexcept { data_[offset(idx)] = s; }

   private:
    void allocate() {
      const std::size_t n = size_ + 1;  // + the padding sample
      try {
        data_ = std::unique_ptr<S[], Free>(detail::HugePageAllocator<S>{}.allocate(n), Free{n});
      } catch (const std::bad_alloc&) {
        std::ostringstream s;
        s << "lightslab::Cpu storage: cannot allocate " << size_ * sizeof(S) << " bytes";
        throw Error(s.str());
      }
    }
    /// Gives the grid back to the allocator it came from.
    struct Free {
      std::size_t n = 0;
      void operator()(S* p) const noexcept { detail::HugePageAllocator<S>{}.deallocate(p, n); }
    };

    Extents<R> extents_;
    std::array<std::size_t, R> strides_;
    std::size_t size_;
    std::unique_ptr<S[], Free> data_;
  };
};

}  // namespace lightslab
