// SPDX-License-Identifier: MIT
/// @file
/// libFuzzer target: the VQ field-file reader (lightslab/io/vq_file.hpp).
///
/// Contract under test: for any bytes, read_field_header and load_vq_field (8-, 16- and 32-bit
/// indices, the paper's 2x2x2x2 blocks) either succeed or throw lightslab::Error. Anything else
/// is a bug (see field_file_fuzz.cpp). A field that loads is validated (every index names a
/// codeword) and looked up along the rays through a few of its samples.
#include <cstddef>
#include <cstdint>
#include <exception>

#include <lightslab/io/vq_file.hpp>

#include "fuzz_limits.hpp"

namespace ls = lightslab;

namespace {
template <class Index>
void load_as(const std::filesystem::path& path, const ls::FieldHeader& h) {
  ls::visit_field_type(h, [&]<class S>(std::type_identity<S>) {
    const auto loaded = ls::load_vq_field<S, Index>(path, lightslab_fuzz::limits());
    for (const auto& f : loaded.slabs) f.storage().validate("fuzz");
    lightslab_fuzz::probe(loaded.slabs);
  });
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return lightslab_fuzz::read_input(data, size, [](const std::filesystem::path& path) {
    const ls::FieldHeader h = ls::read_field_header(path);
    if (h.storage != ls::FieldStorage::vq) return;
    switch (h.vq.index_bits) {
      case 8: load_as<std::uint8_t>(path, h); break;
      case 16: load_as<std::uint16_t>(path, h); break;
      default: load_as<std::uint32_t>(path, h); break;
    }
  });
}
