// SPDX-License-Identifier: MIT
// The hard-case suite's one way of saying what was measured (issue 8, item 3): every hard case
// prints its measured error next to the bound it asserts, in one line that scripts/hard-cases
// collects, and records both as test properties (in the XML report).
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace lightslab::test {

/// Prints "[ measure  ] what: measured M (bound B)" and records it; the result is an
/// AssertionResult so that a miss fails the test with the same line:
///     EXPECT_TRUE(within_bound("sphere map, the singular direction: decode error (rad)", worst, 1e-6));
inline ::testing::AssertionResult within_bound(const std::string& what, double measured, double bound) {
  char line[64];
  std::snprintf(line, sizeof line, "measured %.3g (bound %.3g)", measured, bound);
  std::printf("[ measure  ] %s: %s\n", what.c_str(), line);
  std::fflush(stdout);
  ::testing::Test::RecordProperty("measured: " + what, std::to_string(measured));
  ::testing::Test::RecordProperty("bound: " + what, std::to_string(bound));
  if (measured <= bound) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << what << ": " << line;
}

}  // namespace lightslab::test
