// SPDX-License-Identifier: MIT
/// @file
/// Seeded random numbers for the tests. Every random test draws from `lightslab::test::Rng`,
/// whose stream depends only on `lightslab::test::seed()` and a per-test salt string:
///  - seed() is LIGHTSLAB_TEST_SEED from the environment (decimal or 0x-hex), or a fixed default;
///  - it is printed once at start-up (a gtest global environment), recorded as the `seed`
///    property of every test that makes an Rng (so it lands in the XML/JSON report), and tests put
///    `SCOPED_TRACE(lightslab::test::seed_trace())` in scope so that a failure message shows it.
/// Rerun a failure with `LIGHTSLAB_TEST_SEED=<seed> ./lightslab_unit_tests --gtest_filter=...`.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>
#include <string_view>

#include <gtest/gtest.h>

namespace lightslab::test {

/// The default seed: fixed, so runs are reproducible unless LIGHTSLAB_TEST_SEED says otherwise.
inline constexpr std::uint64_t default_seed = 0x5eed2024'11a7u;

namespace detail {
inline std::uint64_t read_seed() {
  const char* s = std::getenv("LIGHTSLAB_TEST_SEED");
  if (s == nullptr || *s == '\0') return default_seed;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(s, &end, 0);
  if (end == s || *end != '\0') {
    std::fprintf(stderr, "lightslab tests: ignoring malformed LIGHTSLAB_TEST_SEED='%s'\n", s);
    return default_seed;
  }
  return static_cast<std::uint64_t>(v);
}

/// FNV-1a, to derive a per-test stream from a salt string.
constexpr std::uint64_t fnv1a(std::string_view s) noexcept {
  std::uint64_t h = 0xcbf29ce484222325u;
  for (const char c : s) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3u;
  }
  return h;
}

/// splitmix64 finalizer: decorrelates seed ^ salt.
constexpr std::uint64_t mix(std::uint64_t z) noexcept {
  z += 0x9e3779b97f4a7c15u;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
  return z ^ (z >> 31);
}
}  // namespace detail

/// The run's seed (LIGHTSLAB_TEST_SEED, or default_seed).
inline std::uint64_t seed() {
  static const std::uint64_t s = detail::read_seed();
  return s;
}

/// "LIGHTSLAB_TEST_SEED=<seed>": what SCOPED_TRACE shows on a failure.
inline std::string seed_trace() { return "LIGHTSLAB_TEST_SEED=" + std::to_string(seed()); }

/// A reproducible random stream: seed() mixed with a salt naming the test (so tests do not
/// share, or depend on the order of, their streams).
class Rng {
 public:
  explicit Rng(std::string_view salt) : engine_(detail::mix(seed() ^ detail::fnv1a(salt))) {
    if (::testing::UnitTest::GetInstance()->current_test_info() != nullptr)
      ::testing::Test::RecordProperty("seed", std::to_string(seed()));
  }

  /// Uniform in [lo, hi).
  double uniform(double lo = 0.0, double hi = 1.0) {
    return std::uniform_real_distribution<double>(lo, hi)(engine_);
  }
  float uniformf(float lo = 0.0f, float hi = 1.0f) {
    // Drawn in double and rounded: may return hi itself, which the tests allow.
    return static_cast<float>(uniform(lo, hi));
  }
  /// Uniform integer in [lo, hi] (inclusive).
  template <class I>
  I integer(I lo, I hi) {
    return std::uniform_int_distribution<I>(lo, hi)(engine_);
  }
  std::uint64_t bits() { return engine_(); }
  bool coin(double p_true = 0.5) { return uniform() < p_true; }
  std::mt19937_64& engine() noexcept { return engine_; }

 private:
  std::mt19937_64 engine_;
};

namespace detail {
class SeedEnvironment final : public ::testing::Environment {
 public:
  void SetUp() override {
    std::printf("lightslab tests: %s (set it in the environment to reproduce a run)\n", seed_trace().c_str());
    std::fflush(stdout);
  }
};
/// Registered before main (gtest_main): the seed is printed once per run.
inline ::testing::Environment* const seed_environment =
    ::testing::AddGlobalTestEnvironment(new SeedEnvironment);
}  // namespace detail

}  // namespace lightslab::test
