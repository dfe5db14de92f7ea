// SPDX-License-Identifier: MIT
/// @file
/// libFuzzer target: the command line's parser (tools/cli.hpp): every subcommand and option of
/// `lightslab`, and every check of the arguments that needs no file.
///
/// The input is an argument vector: arguments separated by NUL bytes (at most 64 of them), after
/// the program name. Contract under test: CLI11's parse either succeeds or throws
/// CLI::ParseError, and CommandLine::check() either succeeds or throws UsageError. Any other
/// exception (std::out_of_range from a number conversion, say), a crash or a sanitizer report
/// is a bug. Nothing is run: no file is read or written.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "../tools/cli.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> args{"lightslab"};
  std::string cur;
  for (std::size_t i = 0; i < size; ++i) {
    if (data[i] == 0) {
      args.push_back(cur);
      cur.clear();
      if (args.size() > 64) return 0;
    } else {
      cur.push_back(static_cast<char>(data[i]));
    }
  }
  if (!cur.empty()) args.push_back(cur);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  lightslab_tool::CommandLine cl;
  try {
    cl.app.parse(static_cast<int>(args.size()), argv.data());
  } catch (const CLI::ParseError&) {
    return 0;
  }
  try {
    cl.check();
  } catch (const lightslab_tool::UsageError&) {
  }
  return 0;
}
