// SPDX-License-Identifier: MIT
/// @file
/// libFuzzer target: the dense field-file reader (lightslab/io/field_file.hpp).
///
/// Contract under test: for any bytes, read_field_header and load_field either succeed or throw
/// lightslab::Error (one message naming the file and what is wrong). Anything else, a crash, a
/// sanitizer report, another exception type, an allocation beyond the fuzzer's limit (a header
/// that is believed before it is checked) or a hang, is a bug. A field that loads is looked up
/// along the ray through each of a few of its samples, which must be a finite ray when the
/// sample is (every loaded sample is finite: the reader refuses NaN and infinity).
#include <cstddef>
#include <cstdint>
#include <exception>

#include <lightslab/io/field_file.hpp>

#include "fuzz_limits.hpp"

namespace ls = lightslab;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return lightslab_fuzz::read_input(data, size, [](const std::filesystem::path& path) {
    const ls::FieldHeader h = ls::read_field_header(path);
    if (h.storage != ls::FieldStorage::dense) return;
    ls::visit_field_type(h, [&]<class S>(std::type_identity<S>) {
      const auto loaded = ls::load_field<S>(path, lightslab_fuzz::limits());
      lightslab_fuzz::probe(loaded.slabs);
    });
  });
}
