// SPDX-License-Identifier: MIT
/// @file
/// Reading and writing images through OpenImageIO (target lightslab::oiio).
///
/// `Image` is a float image, row 0 at the top, channels interleaved. `read_image` converts any
/// format OpenImageIO reads (EXR, HDR, PNG, ...) to float. `write_image` never leaves a
/// half-written file: it writes a temporary file in the destination's folder and renames it over
/// the destination only once complete, so a failure keeps any previous file intact. The pixel
/// format follows the extension: 8-bit for PNG/JPEG/BMP/TGA (values clamped to [0, 1], written as
/// given: apply a display transform first), half float for EXR, float otherwise.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include "../core/error.hpp"

namespace lightslab {

/// A float image: width x height pixels of `channels` interleaved floats, row 0 at the top.
struct Image {
  std::uint32_t width = 0, height = 0, channels = 0;
  std::vector<float> pixels;

  Image() = default;
  Image(std::uint32_t w, std::uint32_t h, std::uint32_t c)
      : width(w), height(h), channels(c), pixels(std::size_t{w} * h * c, 0.0f) {}
  float* pixel(std::uint32_t x, std::uint32_t y) noexcept {
    return pixels.data() + (std::size_t{y} * width + x) * channels;
  }
  const float* pixel(std::uint32_t x, std::uint32_t y) const noexcept {
    return pixels.data() + (std::size_t{y} * width + x) * channels;
  }
};

namespace detail {

[[noreturn]] inline void image_error(const char* who, const std::filesystem::path& p, const std::string& why) {
  throw Error(std::string("lightslab::") + who + ": " + p.string() + ": " + why);
}

inline std::string lower_extension(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  for (char& c : e) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  return e;
}

}  // namespace detail

/// Reads an image as float. @throws Error naming the file when it cannot be read.
inline Image read_image(const std::filesystem::path& path) {
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) detail::image_error("read_image", path, OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.depth != 1)
    detail::image_error("read_image", path, "not a 2D image with at least one channel");
  if (static_cast<std::uint64_t>(spec.width) * static_cast<std::uint64_t>(spec.height) *
          static_cast<std::uint64_t>(spec.nchannels) > (std::uint64_t{1} << 32))
    detail::image_error("read_image", path, "image too large (more than 2^32 values)");
  Image img(static_cast<std::uint32_t>(spec.width), static_cast<std::uint32_t>(spec.height),
            static_cast<std::uint32_t>(spec.nchannels));
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.pixels.data()))
    detail::image_error("read_image", path, in->geterror());
  in->close();
  return img;
}

/// Writes an image atomically (temporary file + rename). @throws Error naming the file.
inline void write_image(const std::filesystem::path& path, const Image& img) {
  if (img.width == 0 || img.height == 0 || img.channels == 0 ||
      img.pixels.size() != std::size_t{img.width} * img.height * img.channels)
    detail::image_error("write_image", path, "image is empty or its pixel count does not match its size");
  const std::string ext = detail::lower_extension(path);
  OIIO::TypeDesc type = OIIO::TypeDesc::FLOAT;
  if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tga") type = OIIO::TypeDesc::UINT8;
  else if (ext == ".exr") type = OIIO::TypeDesc::HALF;

  static std::atomic<unsigned> counter{0};
  std::filesystem::path tmp = path;
  std::string tmp_name(1, '.');
  tmp_name.append(path.stem().string()).append(".tmp").append(std::to_string(::getpid()));
  tmp_name.append(1, '-').append(std::to_string(counter++)).append(path.extension().string());
  tmp.replace_filename(tmp_name);
  auto remove_tmp = [&] {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
  };

  auto out = OIIO::ImageOutput::create(path.string());
  if (!out) detail::image_error("write_image", path, "no writer for this extension: " + OIIO::geterror());
  OIIO::ImageSpec spec(static_cast<int>(img.width), static_cast<int>(img.height), static_cast<int>(img.channels), type);
  if (!out->open(tmp.string(), spec)) {
    const std::string why = out->geterror();
    remove_tmp();
    detail::image_error("write_image", path, why);
  }
  const bool ok = out->write_image(OIIO::TypeDesc::FLOAT, img.pixels.data());
  const bool closed = out->close();
  if (!ok || !closed) {
    const std::string why = out->geterror();
    remove_tmp();
    detail::image_error("write_image", path, why.empty() ? "write failed" : why);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    remove_tmp();
    detail::image_error("write_image", path, "cannot rename the temporary file into place: " + ec.message());
  }
}

}  // namespace lightslab
