// SPDX-License-Identifier: MIT
/// @file
/// lightslab::detail::CheckedFile: the file OpenImageIO writes an image or field into, through
/// its IOProxy interface, so that no write error is lost.
///
/// Written by name, OpenImageIO's writers go through buffered streams whose last flush happens
/// in a destructor: a disk that fills up in that flush gives a truncated file and no error
/// (found by tests/tool/faults_test.sh: a small VQ file cut at 2048 bytes, exit 0). write_image
/// writes through this proxy; the multi-part field writers, whose OpenEXR writer takes no
/// proxy, instead check the finished file's every chunk (exr_check.hpp) and sync it (sync_file).
/// CheckedFile writes with POSIX pwrite (joining consecutive small writes in a 64 KiB buffer),
/// keeps the first error (errno's message), and finish()
/// syncs the data to the disk (fsync) and closes, reporting any error of those too, so the
/// caller renames the temporary into place only once the bytes are known to be there.
#pragma once

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <fcntl.h>
#include <unistd.h>

#include <OpenImageIO/filesystem.h>

namespace lightslab::detail {

class CheckedFile final : public OIIO::Filesystem::IOProxy {
 public:
  /// Creates (or truncates) the file. A failure is kept: see error().
  explicit CheckedFile(const std::filesystem::path& path) : IOProxy(path.string(), Write) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd_ < 0) {
      m_mode = Closed;
      keep_error("cannot create");
    }
  }
  CheckedFile(const CheckedFile&) = delete;
  CheckedFile& operator=(const CheckedFile&) = delete;
  ~CheckedFile() override {
    if (fd_ >= 0) ::close(fd_);
  }

  const char* proxytype() const override { return "lightslab_checked_file"; }
  void close() override { (void)finish(); }
  int64_t tell() override { return m_pos; }
  bool seek(int64_t offset) override {
    if (offset < 0) return false;
    m_pos = offset;
    return true;
  }
  size_t read(void*, size_t) override { return 0; }
  size_t pread(void*, size_t, int64_t) override { return 0; }
  size_t write(const void* buf, size_t size) override {
    const size_t n = pwrite(buf, size, m_pos);
    m_pos += static_cast<int64_t>(n);
    return n;
  }
  size_t pwrite(const void* buf, size_t size, int64_t offset) override {
    if (fd_ < 0 || offset < 0 || !error_.empty()) return 0;
    // Writes that continue the buffered run join it (OpenEXR writes its header a byte at a time).
    if (std::uint64_t(offset) != buf_offset_ + buf_.size() || buf_.size() + size > buffer_bytes) {
      if (!drain()) return 0;
      buf_offset_ = std::uint64_t(offset);
    }
    if (size >= buffer_bytes) {
      const size_t n = write_through(static_cast<const char*>(buf), size, buf_offset_);
      buf_offset_ += n;
      return n;
    }
    const char* p = static_cast<const char*>(buf);
    buf_.insert(buf_.end(), p, p + size);
    end_ = std::max<std::uint64_t>(end_, std::uint64_t(offset) + size);
    return size;
  }
  size_t size() const override { return static_cast<size_t>(end_); }
  void flush() const override {}

  /// Syncs the file to the disk and closes it. @returns the first error of any write, the sync
  /// or the close, or an empty string when every byte was written.
  const std::string& finish() {
    if (fd_ >= 0) {
      (void)drain();
      if (::fsync(fd_) != 0) keep_error("cannot sync to the disk");
      if (::close(fd_) != 0) keep_error("cannot close");
      fd_ = -1;
      m_mode = Closed;
    }
    return error_;
  }
  const std::string& error() const noexcept { return error_; }

 private:
  static constexpr size_t buffer_bytes = size_t{1} << 16;

  /// Writes the buffered run. @returns false after an error.
  bool drain() {
    const size_t n = buf_.size();
    const bool ok = n == 0 || write_through(buf_.data(), n, buf_offset_) == n;
    buf_offset_ += n;
    buf_.clear();
    return ok;
  }
  size_t write_through(const char* p, size_t size, std::uint64_t offset) {
    size_t done = 0;
    while (done < size) {
      const ssize_t w = ::pwrite(fd_, p + done, size - done, static_cast<off_t>(offset + done));
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) {
        if (w == 0) errno = ENOSPC;
        keep_error("cannot write");
        break;
      }
      done += static_cast<size_t>(w);
    }
    end_ = std::max<std::uint64_t>(end_, offset + done);
    return done;
  }
  void keep_error(const char* what) {
    if (error_.empty()) error_ = std::string(what) + ": " + std::strerror(errno);
  }
  int fd_ = -1;
  std::uint64_t end_ = 0, buf_offset_ = 0;
  std::vector<char> buf_;
  std::string error_;
};

/// Syncs a closed file's data to the disk. @returns errno's message on failure, else empty.
inline std::string sync_file(const std::filesystem::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::string("cannot reopen to sync: ") + std::strerror(errno);
  std::string e;
  if (::fsync(fd) != 0) e = std::string("cannot sync to the disk: ") + std::strerror(errno);
  ::close(fd);
  return e;
}

/// Makes a rename into `dir` durable (fsync of the folder); failures change nothing but that.
inline void sync_folder(const std::filesystem::path& dir) noexcept {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

}  // namespace lightslab::detail
