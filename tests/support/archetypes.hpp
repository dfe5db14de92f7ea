// SPDX-License-Identifier: MIT
/// @file
/// Archetypes: the smallest types that model lightslab's concepts, written from the concepts'
/// contracts alone (mp-units' min_impl). If the library leans on anything a contract does not
/// promise, a test instantiating these stops compiling or gives a different answer.
///  - `PlanarArchetype`: a rank-2 Parameterization whose query is a point of [0, 1]^2 itself.
///  - `MinimalSample`: one float channel with its own sample_traits specialization; its value_type
///    is a plain struct, not a GLM vector.
///  - `ObjectId`: a non-interpolable sample (an integer id, Nearest lookups only).
///  - `FetchOnlyBackend`: a backend whose storage offers fetch/extents/size/size_bytes and no
///    data()/strides()/store(), so reconstruction takes the generic fetch path. Its storage names
///    `sample_type` and `rank`, which reconstruct() reads; `StrictFetchOnlyBackend` is the same
///    without them, to check that BackendFor and reconstruct() agree (see concepts_test.cpp).
#pragma once

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <glm/vec2.hpp>

#include <lightslab/concepts/backend.hpp>
#include <lightslab/concepts/parameterization.hpp>
#include <lightslab/concepts/sample.hpp>

namespace lightslab::test {

// ---- parameterization -------------------------------------------------------------------------

/// Rank 2: query = coordinates = a point of [0, 1]^2. Samples at k / (n - 1) (0.5 when n = 1),
/// like TwoPlane, so to_grid(c) = c * (n - 1).
class PlanarArchetype {
 public:
  static constexpr std::size_t rank = 2;
  using query_type = glm::vec2;
  using coord_type = glm::vec2;

  explicit PlanarArchetype(std::uint32_t nx, std::uint32_t ny) : n_{nx, ny} {}

  Extents<2> extents() const noexcept { return n_; }

  Encoded<2> encode(const glm::vec2& q) const noexcept {
    Encoded<2> e;
    if (!std::isfinite(q.x) || !std::isfinite(q.y)) return e;  // invalid, coord 0
    e.coord = q;
    const bool inside = q.x >= 0.0f && q.x <= 1.0f && q.y >= 0.0f && q.y <= 1.0f;
    e.status = inside ? QueryStatus::ok : QueryStatus::outside;
    return e;
  }
  glm::vec2 decode(const glm::vec2& c) const noexcept { return c; }
  glm::vec2 to_grid(const glm::vec2& c) const noexcept { return {c.x * scale(n_[0]), c.y * scale(n_[1])}; }
  glm::vec2 from_grid(const glm::vec2& g) const noexcept {
    return {n_[0] > 1 ? g.x / scale(n_[0]) : 0.5f, n_[1] > 1 ? g.y / scale(n_[1]) : 0.5f};
  }
  float jacobian(const glm::vec2&) const noexcept { return 1.0f; }

  friend bool operator==(const PlanarArchetype&, const PlanarArchetype&) = default;

 private:
  static float scale(std::uint32_t n) noexcept { return n > 1 ? static_cast<float>(n - 1) : 0.0f; }
  Extents<2> n_;
};

// ---- samples ----------------------------------------------------------------------------------

/// One float channel.
struct MinimalSample {
  float level = 0.0f;
  friend bool operator==(const MinimalSample&, const MinimalSample&) = default;
};

/// MinimalSample's user-facing value: deliberately not a GLM type.
struct MinimalValue {
  float level = 0.0f;
  friend bool operator==(const MinimalValue&, const MinimalValue&) = default;
};

/// An object id: meaningful only as a whole, so never interpolated.
struct ObjectId {
  std::uint32_t id = 0;
  friend bool operator==(const ObjectId&, const ObjectId&) = default;
};

}  // namespace lightslab::test

namespace lightslab {

template <>
struct sample_traits<test::MinimalSample> {
  using scalar_type = float;
  using value_type = test::MinimalValue;
  static constexpr std::size_t channels = 1;
  static constexpr bool has_coverage = false;
  static constexpr bool interpolable = true;
  static Accum<1> load(const test::MinimalSample& s) noexcept { return {s.level}; }
  static test::MinimalSample store(const Accum<1>& a) noexcept { return {a[0]}; }
  static test::MinimalValue decode(const Accum<1>& a) noexcept { return {a[0]}; }
  static test::MinimalSample encode(const test::MinimalValue& v) noexcept { return {v.level}; }
};

/// The id's bits travel through the float accumulator untouched (a bit_cast, never arithmetic).
template <>
struct sample_traits<test::ObjectId> {
  using scalar_type = float;
  using value_type = std::uint32_t;
  static constexpr std::size_t channels = 1;
  static constexpr bool has_coverage = false;
  static constexpr bool interpolable = false;
  static Accum<1> load(const test::ObjectId& s) noexcept { return {std::bit_cast<float>(s.id)}; }
  static test::ObjectId store(const Accum<1>& a) noexcept { return {std::bit_cast<std::uint32_t>(a[0])}; }
  static std::uint32_t decode(const Accum<1>& a) noexcept { return std::bit_cast<std::uint32_t>(a[0]); }
  static test::ObjectId encode(const std::uint32_t& v) noexcept { return {v}; }
};

}  // namespace lightslab

namespace lightslab::test {

// ---- backends ---------------------------------------------------------------------------------

namespace detail {
/// The samples of a rank-R grid in a std::vector, dimension 0 fastest. Only what BackendFor asks
/// for is public, plus a constructor that adopts samples (the way to fill a read-only storage).
template <class S, std::size_t R>
class FetchOnlyStorage {
 public:
  explicit FetchOnlyStorage(const Extents<R>& e) : extents_(e), samples_(count(e)) {}
  FetchOnlyStorage(const Extents<R>& e, std::vector<S> samples) : extents_(e), samples_(std::move(samples)) {
    if (samples_.size() != count(e)) samples_.resize(count(e));
  }

  Extents<R> extents() const noexcept { return extents_; }
  std::size_t size() const noexcept { return samples_.size(); }
  std::size_t size_bytes() const noexcept { return samples_.size() * sizeof(S); }
  S fetch(const Extents<R>& idx) const noexcept {
    std::size_t offset = 0;
    for (std::size_t d = R; d-- > 0;) offset = offset * extents_[d] + idx[d];
    return samples_[offset];
  }

 private:
  static std::size_t count(const Extents<R>& e) noexcept {
    std::size_t n = 1;
    for (const auto k : e) n *= k;
    return n;
  }
  Extents<R> extents_;
  std::vector<S> samples_;
};

/// FetchOnlyStorage plus the two member names reconstruct() reads (`sample_type`, `rank`).
template <class S, std::size_t R>
class NamedFetchOnlyStorage : public FetchOnlyStorage<S, R> {
 public:
  using sample_type = S;
  static constexpr std::size_t rank = R;
  using FetchOnlyStorage<S, R>::FetchOnlyStorage;
};
}  // namespace detail

/// Read-only, non-dense storage: reconstruction must go through fetch(index).
struct FetchOnlyBackend {
  template <class S, std::size_t R>
  using storage = detail::NamedFetchOnlyStorage<S, R>;
};

/// fetch/extents/size/size_bytes and nothing else: no `sample_type`, no `rank`.
struct StrictFetchOnlyBackend {
  template <class S, std::size_t R>
  using storage = detail::FetchOnlyStorage<S, R>;
};

}  // namespace lightslab::test
