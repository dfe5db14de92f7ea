// SPDX-License-Identifier: MIT
/// @file
/// Reconstruction filters, as tag types: `Nearest` (the closest grid sample, bit-exact) and
/// `Linear` (bilinear in rank 2, quadrilinear in rank 4: the 2^rank samples around the point,
/// weighted by the products of the per-dimension linear weights). Both clamp to the edge: a
/// grid position below 0 or above n - 1 is moved onto the border, and NaN positions go to 0.
#pragma once

#include <concepts>

namespace lightslab {

struct Nearest {};
struct Linear {};

template <class F>
concept ReconstructionFilter = std::same_as<F, Nearest> || std::same_as<F, Linear>;

}  // namespace lightslab
