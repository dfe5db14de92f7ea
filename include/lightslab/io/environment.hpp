// SPDX-License-Identifier: MIT
/// @file
/// Environment maps from image files: `load_environment(path)` reads any image OpenImageIO reads
/// (EXR, HDR, PNG, ...) as a lat-long (equirectangular) map, the format HDR environment files
/// come in (+Y up, row 0 at the top; param/lat_long.hpp), into `EnvironmentMap<LatLong>`
/// (RGB half floats). One- and two-channel images are read as grey; a fourth channel is ignored.
/// A lat-long panorama is twice as wide as it is high (360 by 180 degrees); any other shape is
/// refused, since it is not one (a cube cross, a single photograph, a light probe).
#pragma once

#include <cmath>
#include <filesystem>
#include <string>

#include "../field/aliases.hpp"
#include "../param/lat_long.hpp"
#include "image.hpp"

namespace lightslab {

/// @throws Error naming the file when it cannot be read, is not 2:1, or holds NaN, infinite or
///         (beyond half precision) overflowing values.
inline EnvironmentMap<LatLong> load_environment(const std::filesystem::path& path) {
  const Image img = read_image(path);
  if (img.width != 2 * img.height)
    throw Error("lightslab::load_environment: " + path.string() + ": a lat-long environment map must be twice as wide "
                "as high (360 x 180 degrees), this image is " + std::to_string(img.width) + " x " +
                std::to_string(img.height));
  EnvironmentMap<LatLong> env(LatLong(img.width, img.height));
  for (std::uint32_t y = 0; y < img.height; ++y)
    for (std::uint32_t x = 0; x < img.width; ++x) {
      const float* p = img.pixel(x, y);
      const glm::vec3 c = img.channels >= 3 ? glm::vec3(p[0], p[1], p[2]) : glm::vec3(p[0]);
      for (int k = 0; k < 3; ++k)
        if (!std::isfinite(c[k]) || std::abs(c[k]) > 65504.0f)
          throw Error("lightslab::load_environment: " + path.string() + ": pixel (" + std::to_string(x) + ", " +
                      std::to_string(y) + ") is not finite or exceeds half precision");
      env.set({x, y}, sample_traits<Rgb<Half>>::encode(c));
    }
  return env;
}

}  // namespace lightslab
