// SPDX-License-Identifier: MIT
/// @file
/// Rewriting an EXR with OpenImageIO directly, for the file-format tests: read every part's spec
/// and native pixels, change them, write them back (an independent writer, to corrupt files).
#pragma once

#include <OpenImageIO/imageio.h>

#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace lightslab::test {

/// One part of an EXR: its spec and its pixels.
struct ExrPart {
  OIIO::ImageSpec spec;
  std::vector<unsigned char> pixels;  ///< native data, of type `type`
  OIIO::TypeDesc type;
};

inline std::vector<ExrPart> read_exr(const std::filesystem::path& p) {
  auto in = OIIO::ImageInput::open(p.string());
  if (!in) throw std::runtime_error("test: cannot open " + p.string());
  std::vector<ExrPart> parts;
  for (int k = 0; in->seek_subimage(k, 0); ++k) {
    ExrPart part{in->spec(), {}, in->spec().format};
    part.pixels.resize(part.spec.image_bytes(true));
    if (!in->read_image(k, 0, 0, part.spec.nchannels, part.type, part.pixels.data()))
      throw std::runtime_error("test: cannot read " + p.string() + ": " + in->geterror());
    part.spec.erase_attribute("openexr:chunkCount");
    part.spec.erase_attribute("oiio:subimages");
    parts.push_back(std::move(part));
  }
  (void)in->geterror();
  return parts;
}

inline void write_exr(const std::filesystem::path& p, std::vector<ExrPart>& parts) {
  auto out = OIIO::ImageOutput::create("openexr");
  std::vector<OIIO::ImageSpec> specs;
  for (const ExrPart& part : parts) specs.push_back(part.spec);
  if (!out->open(p.string(), static_cast<int>(specs.size()), specs.data()))
    throw std::runtime_error("test: cannot create " + p.string() + ": " + out->geterror());
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (k > 0 && !out->open(p.string(), specs[k], OIIO::ImageOutput::AppendSubimage))
      throw std::runtime_error("test: cannot append: " + out->geterror());
    if (!out->write_image(parts[k].type, parts[k].pixels.data()))
      throw std::runtime_error("test: cannot write: " + out->geterror());
  }
  out->close();
}

/// Copies src to dst, changing what `mutate` changes on the way.
inline void rewrite(const std::filesystem::path& src, const std::filesystem::path& dst,
                    const std::function<void(std::vector<ExrPart>&)>& mutate) {
  std::vector<ExrPart> parts = read_exr(src);
  mutate(parts);
  write_exr(dst, parts);
}

/// The index of a channel by name, or -1.
inline int channel_index(const OIIO::ImageSpec& s, const std::string& name) {
  for (int j = 0; j < s.nchannels; ++j)
    if (s.channelnames[static_cast<std::size_t>(j)] == name) return j;
  return -1;
}

}  // namespace lightslab::test
