// SPDX-License-Identifier: MIT
// Whether a benchmark's own ConsoleReporter should colour its output. Google Benchmark applies
// --benchmark_color only to the reporter it makes itself, so a bench that passes a reporter of its
// own (to print ratios at the end) decides here: colour on a terminal, never with
// --benchmark_color=false or =no, never when the output goes to a file (bench/results/).
#pragma once

#include <cstdio>
#include <cstring>

#include <unistd.h>

namespace lightslab_bench {

/// Call before benchmark::Initialize, which removes the flags it knows from argv.
inline bool reporter_color(int argc, char** argv) {
  if (!isatty(fileno(stdout))) return false;
  for (int i = 1; i < argc; ++i)
    if (std::strstr(argv[i], "benchmark_color=false") || std::strstr(argv[i], "benchmark_color=no")) return false;
  return true;
}

}  // namespace lightslab_bench
