// SPDX-License-Identifier: MIT
// Image IO through OpenImageIO: round trips per format, clear errors naming the file, and
// writes that never leave a partial file or damage the previous one.
#include <lightslab/io/environment.hpp>
#include <lightslab/io/image.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

namespace fs = std::filesystem;
namespace ls = lightslab;

namespace {

class ImageIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("lightslab-image-io-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  static ls::Image gradient(std::uint32_t w, std::uint32_t h) {
    ls::Image img(w, h, 3);
    for (std::uint32_t y = 0; y < h; ++y)
      for (std::uint32_t x = 0; x < w; ++x) {
        float* p = img.pixel(x, y);
        p[0] = (x + 0.5f) / w;
        p[1] = (y + 0.5f) / h;
        p[2] = 0.25f;
      }
    return img;
  }
  std::size_t files_in_dir() const {
    return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()));
  }
  fs::path dir_;
};

TEST_F(ImageIo, ExrRoundTripWithinHalfPrecision) {
  ls::Image img = gradient(17, 9);
  img.pixel(3, 4)[0] = 1000.0f;  // HDR values survive
  const fs::path p = dir_ / "a.exr";
  ls::write_image(p, img);
  const ls::Image back = ls::read_image(p);
  ASSERT_EQ(back.width, 17u);
  ASSERT_EQ(back.height, 9u);
  ASSERT_EQ(back.channels, 3u);
  for (std::size_t i = 0; i < img.pixels.size(); ++i)
    EXPECT_NEAR(back.pixels[i], img.pixels[i], std::abs(img.pixels[i]) * 0.00049f) << i;
  EXPECT_EQ(files_in_dir(), 1u) << "the temporary file must be gone";
}

TEST_F(ImageIo, PngRoundTripWithin8BitStep) {
  const ls::Image img = gradient(8, 5);
  const fs::path p = dir_ / "a.png";
  ls::write_image(p, img);
  const ls::Image back = ls::read_image(p);
  ASSERT_EQ(back.pixels.size(), img.pixels.size());
  for (std::size_t i = 0; i < img.pixels.size(); ++i) EXPECT_NEAR(back.pixels[i], img.pixels[i], 0.5f / 255 + 1e-6f);
}

TEST_F(ImageIo, ShippedHdriReadsAsLatLong) {
  const ls::Image img = ls::read_image(fs::path(LIGHTSLAB_TEST_DATA) / "studio.exr");
  EXPECT_EQ(img.width, 2 * img.height);
  EXPECT_GE(img.channels, 3u);
  float max = 0;
  for (float v : img.pixels) {
    ASSERT_TRUE(std::isfinite(v));
    max = std::max(max, v);
  }
  EXPECT_GT(max, 1.0f) << "an HDR map has values above 1";
}

TEST_F(ImageIo, EnvironmentsMustBeLatLongAndFinite) {
  // The shipped maps load; a square image is no panorama, and a NaN texel is refused, each with a
  // message naming the file and what is wrong.
  const auto env = ls::load_environment(fs::path(LIGHTSLAB_TEST_DATA) / "studio.exr");
  EXPECT_EQ(env.param().width(), 2 * env.param().height());
  auto refused = [&](const ls::Image& img, const char* name, const char* why) {
    const fs::path p = dir_ / name;
    ls::write_image(p, img);
    try {
      (void)ls::load_environment(p);
      ADD_FAILURE() << "expected lightslab::Error for " << name;
    } catch (const ls::Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  refused(gradient(16, 16), "square.exr", "twice as wide");
  ls::Image nan = gradient(16, 8);
  nan.pixel(3, 2)[1] = std::numeric_limits<float>::quiet_NaN();
  refused(nan, "nan.exr", "pixel (3, 2)");
  ls::write_image(dir_ / "ok.png", gradient(16, 8));  // PNG works too (as stored: 8-bit values)
  EXPECT_EQ(ls::load_environment(dir_ / "ok.png").param().height(), 8u);
}

TEST_F(ImageIo, MissingFileErrorNamesTheFile) {
  const fs::path p = dir_ / "does-not-exist.exr";
  try {
    (void)ls::read_image(p);
    FAIL() << "expected lightslab::Error";
  } catch (const ls::Error& e) {
    EXPECT_NE(std::string(e.what()).find("does-not-exist.exr"), std::string::npos) << e.what();
  }
}

TEST_F(ImageIo, GarbageFileIsRefused) {
  const fs::path p = dir_ / "garbage.exr";
  std::ofstream(p) << "this is not an OpenEXR file";
  EXPECT_THROW((void)ls::read_image(p), ls::Error);
}

TEST_F(ImageIo, AnExrWhoseHeaderClaimsMoreThanTheFileHoldsIsRefusedBeforeOpenExrReadsIt) {
  const fs::path good = dir_ / "good.exr", bad = dir_ / "bad.png";  // an EXR by content, whatever the name
  ls::write_image(good, gradient(8, 8));
  std::ifstream in(good, std::ios::binary);
  std::string b{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  const std::string key = std::string("dataWindow") + '\0' + "box2i" + '\0';
  const std::size_t at = b.find(key);
  ASSERT_NE(at, std::string::npos);
  const std::int32_t huge = 1 << 30;
  std::memcpy(b.data() + at + key.size() + 4 + 12, &huge, 4);  // ymax
  std::ofstream(bad, std::ios::binary) << b;
  try {
    (void)ls::read_image(bad);
    FAIL() << "expected lightslab::Error";
  } catch (const ls::Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.png: OpenEXR part 0: the data window is 8 x 1073741825 pixels"), std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW((void)ls::read_image(good));
}

TEST_F(ImageIo, FailedWriteKeepsThePreviousFileAndLeavesNoTemporary) {
  const fs::path p = dir_ / "keep.exr";
  ls::write_image(p, gradient(4, 4));
  const auto before = fs::file_size(p);
  ls::Image bad = gradient(4, 4);
  bad.pixels.resize(5);  // inconsistent with its size: refused before anything is written
  EXPECT_THROW(ls::write_image(p, bad), ls::Error);
  EXPECT_EQ(fs::file_size(p), before);
  EXPECT_EQ(files_in_dir(), 1u);
  // A destination whose folder does not exist fails cleanly too.
  EXPECT_THROW(ls::write_image(dir_ / "no-such-folder" / "x.exr", gradient(2, 2)), ls::Error);
  EXPECT_EQ(files_in_dir(), 1u);
}

TEST_F(ImageIo, UnknownExtensionIsRefused) {
  EXPECT_THROW(ls::write_image(dir_ / "x.not-an-image-format", gradient(2, 2)), ls::Error);
  EXPECT_EQ(files_in_dir(), 0u);
}

}  // namespace
