// SPDX-License-Identifier: MIT
/// @file
/// Shared by the file-reader fuzz targets: reader settings and the probe of a loaded field.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdlib>

#include <OpenImageIO/imageio.h>

#include <lightslab/io/field_file.hpp>

#include "fuzz_file.hpp"

namespace lightslab_fuzz {

/// One thread in OpenImageIO and OpenEXR (the fuzzer runs one input at a time).
inline bool init_readers() {
  OIIO::attribute("threads", 1);
  OIIO::attribute("exr_threads", 1);
  return true;
}

/// A load may take 256 MiB: far below libFuzzer's 2 GiB malloc limit, so an allocation the
/// limits should have refused shows up as a crash.
inline lightslab::ReadLimits limits() {
  lightslab::ReadLimits l;
  l.max_bytes = std::uint64_t{256} << 20;
  return l;
}

/// Looks each slab up along the rays through its first and last sample and its centre: the
/// parameterization read from the file must give finite rays and finite lookups.
template <class Slabs>
void probe(const Slabs& slabs) {
  for (const auto& f : slabs) {
    auto e = f.extents();
    decltype(e) at[3] = {{}, {}, {}};
    for (std::size_t a = 0; a < 4; ++a) {
      at[1][a] = e[a] - 1;
      at[2][a] = e[a] / 2;
    }
    for (const auto& idx : at) {
      const auto q = f.sample_query(idx);
      if (!(std::isfinite(q.origin.x) && std::isfinite(q.origin.y) && std::isfinite(q.origin.z) &&
            std::isfinite(q.direction.x) && std::isfinite(q.direction.y) && std::isfinite(q.direction.z)))
        std::abort();  // a slab whose samples have no finite ray was accepted
      (void)f.lookup(q);
    }
  }
}

/// Writes the input to this process's file and calls fn(path); lightslab::Error is a refusal,
/// anything else escapes to libFuzzer.
template <class Fn>
int read_input(const std::uint8_t* data, std::size_t size, Fn&& fn) {
  static InputFile file;
  static const bool once = init_readers();
  (void)once;
  const std::filesystem::path& path = file.write(data, size);
  try {
    fn(path);
  } catch (const lightslab::Error&) {
  }
  return 0;
}

}  // namespace lightslab_fuzz
