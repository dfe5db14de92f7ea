// SPDX-License-Identifier: MIT
/// @file
/// lightslab::PartRange: one part of a field split over its (s,t) grid, shared by the bakers
/// (bake/bake.hpp: bake part i of n anywhere) and the field files (io/field_file.hpp: save a
/// part, merge the parts). Part i of n holds the t rows [floor(i nt / n), floor((i+1) nt / n)) of
/// every slab.
#pragma once

#include <cstdint>

namespace lightslab {

/// Rows [begin, end) of a grid dimension.
struct RowRange {
  std::uint32_t begin = 0, end = 0;
  friend constexpr bool operator==(const RowRange&, const RowRange&) noexcept = default;
};

/// Part `index` of `count` of a field split over its t rows; {0, 1} is the whole field.
struct PartRange {
  std::uint32_t index = 0;
  std::uint32_t count = 1;
  /// The t rows of this part in a slab of nt rows: [floor(index*nt/count), floor((index+1)*nt/count)).
  constexpr RowRange t_rows(std::uint32_t nt) const noexcept {
    const std::uint64_t n = count ? count : 1;
    return {static_cast<std::uint32_t>(std::uint64_t{index} * nt / n),
            static_cast<std::uint32_t>((std::uint64_t{index} + 1) * nt / n)};
  }
  constexpr bool whole() const noexcept { return index == 0 && count == 1; }
  friend constexpr bool operator==(const PartRange&, const PartRange&) noexcept = default;
};

}  // namespace lightslab
