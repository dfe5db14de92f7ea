// SPDX-License-Identifier: MIT
/// @file
/// Shared by the file-reader fuzz targets: the input bytes as a file on disk (the readers take
/// paths, as users call them), one per process, rewritten for every input.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

#include <unistd.h>

namespace lightslab_fuzz {

/// A file in $TMPDIR (or /tmp) named for this process, removed at exit.
class InputFile {
 public:
  InputFile() {
    std::error_code ec;
    std::filesystem::path dir = std::filesystem::temp_directory_path(ec);
    if (ec) dir = "/tmp";
    path_ = dir / ("lightslab-fuzz-" + std::to_string(::getpid()) + ".exr");
  }
  ~InputFile() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  /// Writes the bytes; returns the path, or an empty path when the file could not be written.
  const std::filesystem::path& write(const std::uint8_t* data, std::size_t size) {
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (!f) std::abort();
    if (size && std::fwrite(data, 1, size, f) != size) std::abort();
    if (std::fclose(f) != 0) std::abort();
    return path_;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace lightslab_fuzz
