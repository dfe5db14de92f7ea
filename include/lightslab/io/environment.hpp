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
#include "../field/lat_long_texels.hpp"
#include "../param/lat_long.hpp"
#include "image.hpp"

namespace lightslab {

/// @throws Error naming the file when it cannot be read, is not 2:1, or holds NaN, infinite or
///         (beyond half precision) overflowing values.
inline EnvironmentMap<LatLong> load_environment(const std::filesystem::path& path) {
  const Image img = read_image(path);
  return lat_long_environment(
      img.width, img.height,
      [&](std::uint32_t x, std::uint32_t y) {
        const float* p = img.pixel(x, y);
        return img.channels >= 3 ? glm::vec3(p[0], p[1], p[2]) : glm::vec3(p[0]);
      },
      "lightslab::load_environment: " + path.string());
}

}  // namespace lightslab
