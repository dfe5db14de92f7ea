// SPDX-License-Identifier: MIT
/// @file
/// `lat_long_environment(width, height, texel, where)`: an `EnvironmentMap<LatLong>` from radiance
/// texels a caller already has (an image it read, a raw dump), with the checks every lat-long
/// map gets: twice as wide as high (360 by 180 degrees), every channel finite and within half
/// precision. texel(x, y) gives the RGB radiance at column x, row y (row 0 at the top). No file
/// and no OpenImageIO: io/environment.hpp's `load_environment` reads image files into it.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include <glm/vec3.hpp>

#include "../core/error.hpp"
#include "../param/lat_long.hpp"
#include "aliases.hpp"

namespace lightslab {

/// @throws Error, its message starting with `where` (e.g. "lightslab::load_environment: FILE"),
///         when the shape is not 2:1 or a texel is NaN, infinite or beyond half precision.
template <class Texel>
  requires requires(const Texel& t, std::uint32_t x) {
    { t(x, x) } -> std::convertible_to<glm::vec3>;
  }
EnvironmentMap<LatLong> lat_long_environment(std::uint32_t width, std::uint32_t height, const Texel& texel,
                                             const std::string& where) {
  if (width == 0 || width != 2 * height)
    throw Error(where + ": a lat-long environment map must be twice as wide as high (360 x 180 degrees), this image is " +
                std::to_string(width) + " x " + std::to_string(height));
  EnvironmentMap<LatLong> env(LatLong(width, height));
  for (std::uint32_t y = 0; y < height; ++y)
    for (std::uint32_t x = 0; x < width; ++x) {
      const glm::vec3 c = texel(x, y);
      for (int k = 0; k < 3; ++k)
        if (!std::isfinite(c[k]) || std::abs(c[k]) > 65504.0f)
          throw Error(where + ": pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                      ") is not finite or exceeds half precision");
      env.set({x, y}, sample_traits<Rgb<Half>>::encode(c));
    }
  return env;
}

}  // namespace lightslab
