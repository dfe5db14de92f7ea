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
///
/// Rendered radiance: `radiance_image(pixels, w, h, encoding)` makes an RGB Image of linear
/// radiance, either as is or sRGB-encoded for display (clamped to [0, 1], the encoding the 8-bit
/// PSNR of render/metrics.hpp uses); `write_radiance(path, ...)` picks by extension (EXR: linear
/// half floats; PNG/JPEG: sRGB); `side_by_side(a, b, w, h)` is a display image of a | b | 4x
/// their absolute difference.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include <unistd.h>

#include <OpenImageIO/imageio.h>
#include <glm/vec3.hpp>

#include "../core/error.hpp"
#include "../core/texture.hpp"
#include "../render/metrics.hpp"
#include "checked_file.hpp"
#include "exr_check.hpp"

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
  // OpenEXR allocates what a header declares: an EXR file (by its magic number, whatever its
  // name) is checked against its own size first.
  if (detail::starts_with_exr_magic(path))
    if (std::string why = detail::exr_structure_problem(path); !why.empty()) detail::image_error("read_image", path, why);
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
  // Through a CheckedFile where the writer takes one: a write error is never lost.
  std::optional<detail::CheckedFile> file;
  OIIO::ImageSpec spec(static_cast<int>(img.width), static_cast<int>(img.height), static_cast<int>(img.channels), type);
  if (out->supports("ioproxy")) {
    file.emplace(tmp);
    if (!file->error().empty()) detail::image_error("write_image", path, file->error());
    OIIO::Filesystem::IOProxy* proxy = &*file;
    spec.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);  // read by open, not written
  }
  auto fail = [&](std::string why) {
    if (file && !file->error().empty()) why = file->error();
    out.reset();
    file.reset();
    remove_tmp();
    detail::image_error("write_image", path, why.empty() ? "write failed" : why);
  };
  if (!out->open(tmp.string(), spec)) fail(out->geterror());
  const bool ok = out->write_image(OIIO::TypeDesc::FLOAT, img.pixels.data());
  const bool closed = out->close();
  if (!ok || !closed || (file && !file->error().empty())) fail(out->geterror());
  out.reset();
  if (file && !file->finish().empty()) fail(file->error());
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) fail("cannot rename the temporary file into place: " + ec.message());
  detail::sync_folder(path.parent_path());
}

enum class Encoding { linear, srgb };

/// An RGB Image of rendered radiance (row-major, row 0 at the top), linear or sRGB for display.
/// @throws Error when the pixel count is not w * h.
inline Image radiance_image(std::span<const glm::vec3> px, std::uint32_t w, std::uint32_t h, Encoding e) {
  if (px.size() != std::size_t{w} * h)
    throw Error("lightslab::radiance_image: " + std::to_string(px.size()) + " pixels for a " + std::to_string(w) + "x" +
                std::to_string(h) + " image");
  Image img(w, h, 3);
  for (std::size_t i = 0; i < px.size(); ++i)
    for (int c = 0; c < 3; ++c)
      img.pixels[i * 3 + static_cast<std::size_t>(c)] =
          e == Encoding::srgb ? static_cast<float>(detail::srgb_encode(px[i][c])) : px[i][c];
  return img;
}

/// True for the extensions written as 8-bit display images (sRGB).
inline bool is_display_format(const std::filesystem::path& p) {
  const std::string e = detail::lower_extension(p);
  return e == ".png" || e == ".jpg" || e == ".jpeg" || e == ".bmp" || e == ".tga";
}

/// Writes rendered radiance: linear for EXR (and other float formats), sRGB for display formats.
inline void write_radiance(const std::filesystem::path& path, std::span<const glm::vec3> px, std::uint32_t w,
                           std::uint32_t h) {
  write_image(path, radiance_image(px, w, h, is_display_format(path) ? Encoding::srgb : Encoding::linear));
}

/// a | b | 4 |a - b| side by side, sRGB-encoded for display.
inline Image side_by_side(std::span<const glm::vec3> a, std::span<const glm::vec3> b, std::uint32_t w, std::uint32_t h) {
  if (a.size() != std::size_t{w} * h || b.size() != a.size())
    throw Error("lightslab::side_by_side: both images must hold " + std::to_string(w) + "x" + std::to_string(h) + " pixels");
  Image img(3 * w, h, 3);
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        const std::size_t i = std::size_t{y} * w + x;
        const float va = static_cast<float>(detail::srgb_encode(a[i][c]));
        const float vb = static_cast<float>(detail::srgb_encode(b[i][c]));
        img.pixel(x, y)[c] = va;
        img.pixel(w + x, y)[c] = vb;
        img.pixel(2 * w + x, y)[c] = std::min(1.0f, 4.0f * std::abs(va - vb));
      }
  return img;
}

/// Reads an image file as a linear RGB Texture (core/texture.hpp): display formats (PNG, JPEG,
/// BMP, TGA) are decoded from sRGB, others (EXR, HDR) taken as linear; one channel is grey, two
/// are grey and alpha, three or more RGB (alpha ignored).
/// @throws Error naming the file when it cannot be read or holds a value that is not finite.
inline Texture read_texture(const std::filesystem::path& path) {
  const Image img = read_image(path);
  const bool srgb = is_display_format(path);
  auto lin = [srgb](float v) {
    if (!srgb) return v;
    const double x = std::clamp(double(v), 0.0, 1.0);
    return static_cast<float>(x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4));
  };
  std::vector<glm::vec3> t(std::size_t{img.width} * img.height);
  for (std::uint32_t y = 0; y < img.height; ++y)
    for (std::uint32_t x = 0; x < img.width; ++x) {
      const float* p = img.pixel(x, y);
      const glm::vec3 c = img.channels >= 3 ? glm::vec3(p[0], p[1], p[2]) : glm::vec3(p[0]);
      t[std::size_t{y} * img.width + x] = {lin(c.x), lin(c.y), lin(c.z)};
    }
  try {
    return Texture(img.width, img.height, std::move(t));
  } catch (const Error& e) {
    detail::image_error("read_texture", path, e.what());
  }
}

}  // namespace lightslab
