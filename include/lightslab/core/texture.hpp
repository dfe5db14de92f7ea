// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Texture: a linear RGB image in memory, sampled bilinearly with wrap-around, for the
/// diffuse surfaces of near-field surroundings (bake/surroundings.hpp). io/image.hpp's
/// `read_texture` reads one from an image file (display formats decoded from sRGB).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "error.hpp"

namespace lightslab {

/// A linear RGB texture, row 0 at the top (texture v = 0 at the bottom row, as OpenGL).
class Texture {
 public:
  /// @throws Error when the size is zero or the texels do not match it, or a texel is not finite.
  Texture(std::uint32_t width, std::uint32_t height, std::vector<glm::vec3> texels)
      : w_(width), h_(height), texels_(std::move(texels)) {
    if (w_ == 0 || h_ == 0 || texels_.size() != std::size_t{w_} * h_)
      throw Error("Texture: " + std::to_string(texels_.size()) + " texels for " + std::to_string(w_) + " x " +
                  std::to_string(h_));
    for (const auto& t : texels_)
      if (!(std::isfinite(t.x) && std::isfinite(t.y) && std::isfinite(t.z)))
        throw Error("Texture: a texel is not finite");
  }
  /// One colour.
  static Texture constant(const glm::vec3& c) { return Texture(1, 1, {c}); }
  /// texel(x, y) = fn(glm::vec2 uv at the texel's centre).
  template <class Fn>
  static Texture from_function(std::uint32_t width, std::uint32_t height, Fn&& fn) {
    std::vector<glm::vec3> t(std::size_t{width} * height);
    for (std::uint32_t y = 0; y < height; ++y)
      for (std::uint32_t x = 0; x < width; ++x)
        t[std::size_t{y} * width + x] = fn(glm::vec2((x + 0.5f) / float(width), 1.0f - (y + 0.5f) / float(height)));
    return Texture(width, height, std::move(t));
  }

  std::uint32_t width() const noexcept { return w_; }
  std::uint32_t height() const noexcept { return h_; }

  /// Bilinear, repeating. uv = (0, 0) is the bottom left corner. A NaN or infinite coordinate
  /// (or one so large that its texel position overflows) reads as 0.
  glm::vec3 sample(const glm::vec2& uv) const noexcept {
    float x = uv.x * float(w_) - 0.5f, y = (1.0f - uv.y) * float(h_) - 0.5f;
    // converting a NaN or infinite position to a texel index would be undefined behaviour
    if (!std::isfinite(x)) x = -0.5f;
    if (!std::isfinite(y)) y = float(h_) - 0.5f;
    const float fx = std::floor(x), fy = std::floor(y);
    const float ax = x - fx, ay = y - fy;
    const auto wrap = [](float i, std::uint32_t n) {
      // i is a whole number: within int64's range its remainder is exact in integers (fmod's
      // value, a tenth of the time); beyond it, fmod in double
      if (std::abs(i) < 0x1p62f) {
        const std::int64_t m = static_cast<std::int64_t>(i) % std::int64_t{n};
        return static_cast<std::uint32_t>(m < 0 ? m + n : m);
      }
      const double m = std::fmod(double(i), double(n));
      const double r = m < 0.0 ? m + n : m;
      return std::min(static_cast<std::uint32_t>(r), n - 1);
    };
    const std::uint32_t x0 = wrap(fx, w_), x1 = wrap(fx + 1.0f, w_), y0 = wrap(fy, h_), y1 = wrap(fy + 1.0f, h_);
    const auto at = [&](std::uint32_t i, std::uint32_t j) { return texels_[std::size_t{j} * w_ + i]; };
    return (1.0f - ay) * ((1.0f - ax) * at(x0, y0) + ax * at(x1, y0)) + ay * ((1.0f - ax) * at(x0, y1) + ax * at(x1, y1));
  }

 private:
  std::uint32_t w_, h_;
  std::vector<glm::vec3> texels_;
};

}  // namespace lightslab
