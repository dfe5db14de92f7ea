// SPDX-License-Identifier: MIT
/// @file
/// lightslab::StridedSpan<T>: a view of `size()` elements spaced `stride()` elements apart,
/// element i at data()[i * stride()] (what C++23's one-dimensional std::mdspan with layout_stride
/// is; C++20 has no such view). Vq storage hands out its parity tables as these: the codebook is
/// stored codeword by codeword, so table p (sample p of every codeword) is every V-th sample.
/// Like std::span it does not own its elements, and a StridedSpan<T> converts to a
/// StridedSpan<const T>.
#pragma once

#include <compare>
#include <cstddef>
#include <iterator>
#include <type_traits>

namespace lightslab {

template <class T>
class StridedSpan {
 public:
  using element_type = T;
  using value_type = std::remove_cv_t<T>;
  using size_type = std::size_t;
  using difference_type = std::ptrdiff_t;
  using reference = T&;

  /// A random-access iterator over the view's elements (an index into it: no pointer is formed
  /// past the last element, even when the stride reaches beyond the array).
  class iterator {
   public:
    using iterator_category = std::random_access_iterator_tag;
    using iterator_concept = std::random_access_iterator_tag;
    using value_type = std::remove_cv_t<T>;
    using difference_type = std::ptrdiff_t;
    using pointer = T*;
    using reference = T&;

    constexpr iterator() noexcept = default;
    constexpr iterator(T* data, std::size_t stride, difference_type i) noexcept : data_(data), stride_(stride), i_(i) {}

    constexpr reference operator*() const noexcept { return data_[static_cast<std::size_t>(i_) * stride_]; }
    constexpr pointer operator->() const noexcept { return &**this; }
    constexpr reference operator[](difference_type n) const noexcept { return *(*this + n); }
    constexpr iterator& operator++() noexcept { ++i_; return *this; }
    constexpr iterator operator++(int) noexcept { iterator t = *this; ++i_; return t; }
    constexpr iterator& operator--() noexcept { --i_; return *this; }
    constexpr iterator operator--(int) noexcept { iterator t = *this; --i_; return t; }
    constexpr iterator& operator+=(difference_type n) noexcept { i_ += n; return *this; }
    constexpr iterator& operator-=(difference_type n) noexcept { i_ -= n; return *this; }
    friend constexpr iterator operator+(iterator i, difference_type n) noexcept { return i += n; }
    friend constexpr iterator operator+(difference_type n, iterator i) noexcept { return i += n; }
    friend constexpr iterator operator-(iterator i, difference_type n) noexcept { return i -= n; }
    /// @pre a and b iterate the same view
    friend constexpr difference_type operator-(const iterator& a, const iterator& b) noexcept { return a.i_ - b.i_; }
    friend constexpr bool operator==(const iterator& a, const iterator& b) noexcept { return a.i_ == b.i_; }
    friend constexpr auto operator<=>(const iterator& a, const iterator& b) noexcept { return a.i_ <=> b.i_; }

   private:
    T* data_ = nullptr;
    std::size_t stride_ = 1;
    difference_type i_ = 0;
  };

  constexpr StridedSpan() noexcept = default;
  /// @pre data[i * stride] is an element for every i < size
  constexpr StridedSpan(T* data, std::size_t size, std::size_t stride) noexcept
      : data_(data), size_(size), stride_(stride) {}
  /// The const view of the same elements.
  constexpr operator StridedSpan<const T>() const noexcept
    requires(!std::is_const_v<T>)
  {
    return {data_, size_, stride_};
  }

  /// @pre i < size()
  constexpr reference operator[](std::size_t i) const noexcept { return data_[i * stride_]; }
  constexpr T* data() const noexcept { return data_; }
  constexpr std::size_t size() const noexcept { return size_; }
  constexpr std::size_t stride() const noexcept { return stride_; }
  constexpr bool empty() const noexcept { return size_ == 0; }
  constexpr iterator begin() const noexcept { return {data_, stride_, 0}; }
  constexpr iterator end() const noexcept { return {data_, stride_, static_cast<difference_type>(size_)}; }

 private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t stride_ = 1;
};

}  // namespace lightslab
