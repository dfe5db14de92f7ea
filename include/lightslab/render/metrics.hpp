// SPDX-License-Identifier: MIT
/// @file
/// Error metrics of a rendering against a reference of the same size (linear RGB radiance,
/// row-major, row 0 at the top):
///  - `rmse`: root mean square error over all channels, linear;
///  - `psnr_linear(peak)`: 10 log10(peak^2 / MSE) on linear values with a stated peak;
///  - `psnr_8bit`: PSNR of the tone-mapped 8-bit images (each channel clamped to [0, 1], sRGB
///    encoded and rounded to 8 bits: what a PNG of either shows), peak 255;
///  - `max_error`: the largest absolute channel difference, linear;
///  - `ssim`: the mean structural similarity (Wang et al. 2004: 8x8 windows with stride 4,
///    K1 = 0.01, K2 = 0.03) of the tone-mapped 8-bit luma (Rec. 709 weights), in [-1, 1].
/// Identical images give rmse 0, PSNR +infinity and SSIM 1. A NaN channel in either image (a
/// broken rendering) makes every metric NaN, which fails every threshold: never a PSNR of
/// +infinity or a max error of 0. Infinite channels give rmse and max error +infinity and
/// linear PSNR -infinity (the 8-bit metrics see them clamped, as a PNG shows them).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "../core/error.hpp"

namespace lightslab {

struct ImageMetrics {
  double rmse = 0.0;
  double psnr_linear = 0.0;  ///< with `peak`
  double peak = 1.0;
  double psnr_8bit = 0.0;
  double max_error = 0.0;
  double ssim = 1.0;
};

namespace detail {

inline double srgb_encode(double x) noexcept {
  x = std::clamp(x, 0.0, 1.0);
  return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
}
inline double to_8bit(double x) noexcept { return std::round(srgb_encode(x) * 255.0); }

inline double psnr_of(double mse, double peak) noexcept {
  if (std::isnan(mse)) return mse;  // a NaN pixel: no match, not a perfect one
  return mse > 0.0 ? 10.0 * std::log10(peak * peak / mse) : std::numeric_limits<double>::infinity();
}

}  // namespace detail

/// All the metrics. @throws Error when the sizes differ or an image is empty.
inline ImageMetrics compare_images(std::span<const glm::vec3> image, std::span<const glm::vec3> reference,
                                   std::uint32_t width, std::uint32_t height, double peak = 1.0) {
  const std::size_t n = std::size_t{width} * height;
  if (n == 0 || image.size() != n || reference.size() != n)
    throw Error("compare_images: both images must hold width x height = " + std::to_string(n) + " pixels (got " +
                std::to_string(image.size()) + " and " + std::to_string(reference.size()) + ")");
  if (!(peak > 0.0)) throw Error("compare_images: the peak must be positive");
  ImageMetrics m;
  m.peak = peak;
  double se = 0.0, se8 = 0.0;
  std::vector<double> la(n), lb(n);
  for (std::size_t i = 0; i < n; ++i) {
    double ya = 0.0, yb = 0.0;
    for (int c = 0; c < 3; ++c) {
      const double a = image[i][c], b = reference[i][c];
      se += (a - b) * (a - b);
      const double e = std::abs(a - b);
      m.max_error = std::isnan(e) || std::isnan(m.max_error) ? std::numeric_limits<double>::quiet_NaN()
                                                              : std::max(m.max_error, e);  // std::max drops NaN
      const double a8 = detail::to_8bit(a), b8 = detail::to_8bit(b);
      se8 += (a8 - b8) * (a8 - b8);
      constexpr double w[3] = {0.2126, 0.7152, 0.0722};
      ya += w[c] * a8;
      yb += w[c] * b8;
    }
    la[i] = ya;
    lb[i] = yb;
  }
  const double mse = se / (3.0 * static_cast<double>(n)), mse8 = se8 / (3.0 * static_cast<double>(n));
  m.rmse = std::sqrt(mse);
  m.psnr_linear = detail::psnr_of(mse, peak);
  m.psnr_8bit = detail::psnr_of(mse8, 255.0);

  // SSIM over 8x8 windows (the whole image when it is smaller), stride 4.
  const double c1 = (0.01 * 255.0) * (0.01 * 255.0), c2 = (0.03 * 255.0) * (0.03 * 255.0);
  const std::uint32_t win_w = std::min<std::uint32_t>(8, width), win_h = std::min<std::uint32_t>(8, height);
  double sum = 0.0;
  std::size_t windows = 0;
  for (std::uint32_t y0 = 0; y0 + win_h <= height; y0 += 4) {
    for (std::uint32_t x0 = 0; x0 + win_w <= width; x0 += 4) {
      double ma = 0, mb = 0;
      for (std::uint32_t y = y0; y < y0 + win_h; ++y)
        for (std::uint32_t x = x0; x < x0 + win_w; ++x) {
          ma += la[std::size_t{y} * width + x];
          mb += lb[std::size_t{y} * width + x];
        }
      const double k = static_cast<double>(win_w * win_h);
      ma /= k;
      mb /= k;
      double va = 0, vb = 0, cov = 0;
      for (std::uint32_t y = y0; y < y0 + win_h; ++y)
        for (std::uint32_t x = x0; x < x0 + win_w; ++x) {
          const double da = la[std::size_t{y} * width + x] - ma, db = lb[std::size_t{y} * width + x] - mb;
          va += da * da;
          vb += db * db;
          cov += da * db;
        }
      const double d = k > 1 ? k - 1 : 1;
      va /= d;
      vb /= d;
      cov /= d;
      sum += ((2 * ma * mb + c1) * (2 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2));
      ++windows;
    }
  }
  m.ssim = windows ? sum / static_cast<double>(windows) : 1.0;
  return m;
}

/// PSNR of the 8-bit sRGB images (as ImageMetrics::psnr_8bit) over the pixels where `mask` is
/// nonzero only: the object's pixels of a frame, say, so a background drawn otherwise does not
/// count. Infinite for identical pixels; NaN when the mask selects none or a selected pixel is NaN.
/// @throws Error when the sizes differ.
inline double psnr_8bit_masked(std::span<const glm::vec3> image, std::span<const glm::vec3> reference,
                               std::span<const char> mask) {
  if (image.size() != reference.size() || mask.size() != image.size())
    throw Error("psnr_8bit_masked: the images and the mask must hold the same number of pixels (got " +
                std::to_string(image.size()) + ", " + std::to_string(reference.size()) + " and " +
                std::to_string(mask.size()) + ")");
  double se = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < image.size(); ++i) {
    if (!mask[i]) continue;
    for (int c = 0; c < 3; ++c) {
      const double d = detail::to_8bit(image[i][c]) - detail::to_8bit(reference[i][c]);
      se += d * d;
    }
    n += 3;
  }
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  return detail::psnr_of(se / double(n), 255.0);
}

}  // namespace lightslab
