// SPDX-License-Identifier: MIT
// Image metrics against values computed by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include <lightslab/render/metrics.hpp>

#include "random.hpp"

namespace ls = lightslab;

TEST(Metrics, IdenticalImagesAreAPerfectMatch) {
  std::vector<glm::vec3> a(12 * 10);
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = glm::vec3(0.01f * float(i % 37), 0.5f, 0.02f * float(i % 11));
  const auto m = ls::compare_images(a, a, 12, 10);
  EXPECT_EQ(m.rmse, 0.0);
  EXPECT_EQ(m.max_error, 0.0);
  EXPECT_TRUE(std::isinf(m.psnr_linear));
  EXPECT_TRUE(std::isinf(m.psnr_8bit));
  EXPECT_NEAR(m.ssim, 1.0, 1e-12);
}

TEST(Metrics, ConstantOffsetHasTheClosedFormErrors) {
  const std::uint32_t w = 16, h = 16;
  std::vector<glm::vec3> a(w * h, glm::vec3(0.25f)), b(w * h, glm::vec3(0.25f + 0.125f));
  const auto m = ls::compare_images(a, b, w, h, 2.0);
  EXPECT_NEAR(m.rmse, 0.125, 1e-7);
  EXPECT_NEAR(m.max_error, 0.125, 1e-7);
  EXPECT_NEAR(m.psnr_linear, 10.0 * std::log10(4.0 / (0.125 * 0.125)), 1e-6);
  // 8-bit: sRGB(0.25) = 137, sRGB(0.375) = 164 after rounding: 27 levels apart.
  const double d8 = std::round(ls::detail::srgb_encode(0.375) * 255) - std::round(ls::detail::srgb_encode(0.25) * 255);
  EXPECT_NEAR(m.psnr_8bit, 10.0 * std::log10(255.0 * 255.0 / (d8 * d8)), 1e-9);
  // Flat windows: SSIM is the luminance term only, (2 ab + c1) / (a^2 + b^2 + c1), below 1.
  EXPECT_LT(m.ssim, 1.0);
  EXPECT_GT(m.ssim, 0.8);
}

TEST(Metrics, SsimFallsWithNoise) {
  const std::uint32_t w = 64, h = 48;
  ls::test::Rng rng("metrics");
  std::vector<glm::vec3> ref(w * h);
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x) ref[y * w + x] = glm::vec3(0.5f + 0.4f * std::sin(0.3f * float(x)) * std::cos(0.2f * float(y)));
  double previous = 1.0;
  for (float sigma : {0.01f, 0.05f, 0.2f}) {
    auto noisy = ref;
    for (auto& p : noisy) p += glm::vec3(sigma * static_cast<float>(rng.uniform(-1.0, 1.0)));
    const auto m = ls::compare_images(noisy, ref, w, h);
    EXPECT_LT(m.ssim, previous) << sigma;
    previous = m.ssim;
  }
  EXPECT_LT(previous, 0.85);  // measured 0.70 at sigma 0.2
}

TEST(Metrics, SizesMustAgree) {
  std::vector<glm::vec3> a(10), b(12);
  EXPECT_THROW(ls::compare_images(a, b, 5, 2), ls::Error);
  EXPECT_THROW(ls::compare_images(a, a, 5, 2, 0.0), ls::Error);
}

TEST(Metrics, MaskedPsnrCountsOnlyTheMaskedPixels) {
  // Two images that differ in one pixel: masked off, they are equal; masked alone, the PSNR of
  // that pixel's 8-bit error; a mask of all pixels gives compare_images' psnr_8bit.
  std::vector<glm::vec3> a(16, glm::vec3(0.5f)), b = a;
  b[5] = glm::vec3(0.25f, 0.5f, 0.5f);
  std::vector<char> all(16, 1), none_of_5(16, 1), only_5(16, 0);
  none_of_5[5] = 0;
  only_5[5] = 1;
  EXPECT_EQ(lightslab::psnr_8bit_masked(a, b, none_of_5), std::numeric_limits<double>::infinity());
  const double d = lightslab::detail::to_8bit(0.5) - lightslab::detail::to_8bit(0.25);
  EXPECT_NEAR(lightslab::psnr_8bit_masked(a, b, only_5), 10.0 * std::log10(255.0 * 255.0 / (d * d / 3.0)), 1e-9);
  EXPECT_NEAR(lightslab::psnr_8bit_masked(a, b, all), lightslab::compare_images(a, b, 4, 4).psnr_8bit, 1e-9);
  EXPECT_TRUE(std::isnan(lightslab::psnr_8bit_masked(a, b, std::vector<char>(16, 0))));
  EXPECT_THROW(lightslab::psnr_8bit_masked(a, b, std::vector<char>(3, 1)), lightslab::Error);
}
