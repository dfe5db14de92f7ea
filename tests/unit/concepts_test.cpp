// SPDX-License-Identifier: MIT
// The concepts (concepts/*.hpp) accept every shipped model and the archetypes of
// support/archetypes.hpp, and refuse near misses (negative static_asserts). At run time: a
// LightField over the fetch-only archetype backend (the generic reconstruction path) gives results
// bit-identical to Cpu<> (the dense path) for the same samples; and every storage that models
// BackendFor can actually be reconstructed.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include <lightslab/lightslab.hpp>

#include "support/archetypes.hpp"
#include "support/random.hpp"
#include "support/types.hpp"

namespace ls = lightslab;
using lightslab::test::FetchOnlyBackend;
using lightslab::test::MinimalSample;
using lightslab::test::ObjectId;
using lightslab::test::PlanarArchetype;
using lightslab::test::Rng;
using lightslab::test::same_bits;
using lightslab::test::StrictFetchOnlyBackend;

// ============================================================================= shipped models

namespace {

template <class T>
constexpr bool all_samples_of_scalar =
    ls::SampleType<ls::Rgb<T>> && ls::SampleType<ls::TexCoord2<T>> && ls::SampleType<ls::Ray4<T>> &&
    ls::SampleType<ls::Direction3<T>> && ls::SampleType<ls::Covered<ls::Rgb<T>>> &&
    ls::SampleType<ls::Covered<ls::TexCoord2<T>>> && ls::SampleType<ls::Covered<ls::Ray4<T>>> &&
    ls::SampleType<ls::Covered<ls::Direction3<T>>> && ls::InterpolableSample<ls::Rgb<T>> &&
    ls::InterpolableSample<ls::Covered<ls::Direction3<T>>>;

template <class T, std::size_t R>
constexpr bool cpu_holds_all_samples_of_scalar =
    ls::BackendFor<ls::Cpu<>, ls::Rgb<T>, R> && ls::BackendFor<ls::Cpu<>, ls::TexCoord2<T>, R> &&
    ls::BackendFor<ls::Cpu<>, ls::Ray4<T>, R> && ls::BackendFor<ls::Cpu<>, ls::Direction3<T>, R> &&
    ls::BackendFor<ls::Cpu<>, ls::Covered<ls::Rgb<T>>, R> && ls::BackendFor<ls::Cpu<>, ls::Covered<ls::TexCoord2<T>>, R> &&
    ls::BackendFor<ls::Cpu<>, ls::Covered<ls::Ray4<T>>, R> &&
    ls::BackendFor<ls::Cpu<>, ls::Covered<ls::Direction3<T>>, R> &&
    ls::WritableStorage<ls::Cpu<>::storage<ls::Rgb<T>, R>, ls::Rgb<T>, R>;

static_assert(ls::StorageScalar<float> && ls::StorageScalar<ls::Half> && ls::StorageScalar<ls::Unorm8> &&
              ls::StorageScalar<ls::Unorm16>);
static_assert(all_samples_of_scalar<float> && all_samples_of_scalar<ls::Half> && all_samples_of_scalar<ls::Unorm8> &&
              all_samples_of_scalar<ls::Unorm16>);
static_assert(cpu_holds_all_samples_of_scalar<float, 4> && cpu_holds_all_samples_of_scalar<ls::Half, 4> &&
              cpu_holds_all_samples_of_scalar<ls::Unorm8, 4> && cpu_holds_all_samples_of_scalar<ls::Unorm16, 4>);
static_assert(cpu_holds_all_samples_of_scalar<float, 2> && cpu_holds_all_samples_of_scalar<ls::Half, 2> &&
              cpu_holds_all_samples_of_scalar<ls::Unorm8, 2> && cpu_holds_all_samples_of_scalar<ls::Unorm16, 2>);
static_assert(ls::Parameterization<ls::TwoPlane> && ls::TwoPlane::rank == 4);
static_assert(ls::ExecutionPolicy<ls::Serial> && ls::ExecutionPolicy<ls::Parallel> && !ls::ExecutionPolicy<int>);
static_assert(ls::ReconstructionFilter<ls::Nearest> && ls::ReconstructionFilter<ls::Linear> &&
              !ls::ReconstructionFilter<ls::Serial>);

// the aliases name real fields
static_assert(std::is_same_v<ls::RadianceField::value_type, glm::vec3>);
static_assert(std::is_same_v<ls::GeometryField::value_type, ls::CoveredValue<glm::vec2>>);
static_assert(std::is_same_v<ls::DirectionField::value_type, ls::CoveredValue<glm::vec3>>);
static_assert(std::is_same_v<ls::Ray4Field::value_type, ls::CoveredValue<glm::vec4>>);
static_assert(std::is_same_v<ls::EnvironmentMap<PlanarArchetype>::parameterization_type, PlanarArchetype>);
static_assert(ls::RadianceField::rank == 4 && ls::EnvironmentMap<PlanarArchetype>::rank == 2);

// traits facts the rest of the library relies on
static_assert(ls::sample_traits<ls::Rgb<ls::Half>>::channels == 3 && ls::sample_traits<ls::Ray4<float>>::channels == 4);
static_assert(ls::sample_traits<ls::Covered<ls::TexCoord2<ls::Unorm8>>>::channels == 3);
static_assert(ls::sample_traits<ls::Covered<ls::Rgb<float>>>::has_coverage &&
              !ls::sample_traits<ls::Rgb<float>>::has_coverage);
static_assert(sizeof(ls::Rgb<ls::Half>) == 6 && sizeof(ls::Covered<ls::TexCoord2<ls::Unorm8>>) == 3 &&
              sizeof(ls::Ray4<ls::Unorm16>) == 8 && sizeof(ls::Direction3<float>) == 12);

// ============================================================================= archetypes

static_assert(ls::Parameterization<PlanarArchetype> && PlanarArchetype::rank == 2);
static_assert(ls::SampleType<MinimalSample> && ls::InterpolableSample<MinimalSample>);
static_assert(ls::SampleType<ObjectId> && !ls::InterpolableSample<ObjectId>);
static_assert(ls::BackendFor<FetchOnlyBackend, ls::Rgb<ls::Half>, 4> && ls::BackendFor<FetchOnlyBackend, MinimalSample, 2>);
static_assert(!ls::WritableStorage<FetchOnlyBackend::storage<ls::Rgb<float>, 4>, ls::Rgb<float>, 4>);
static_assert(!ls::detail::DenseStorage<FetchOnlyBackend::storage<ls::Rgb<float>, 4>>,
              "the archetype takes the generic fetch path");
static_assert(ls::detail::DenseStorage<ls::Cpu<>::storage<ls::Rgb<float>, 4>>);
static_assert(ls::BackendFor<ls::Cpu<>, MinimalSample, 4> && ls::BackendFor<ls::Cpu<>, ObjectId, 2>);
// LightFields over the archetypes exist (the concept fits a 2D field)
static_assert(sizeof(ls::LightField<MinimalSample, PlanarArchetype>) > 0);
static_assert(sizeof(ls::LightField<ls::Rgb<ls::Unorm8>, PlanarArchetype, FetchOnlyBackend>) > 0);
static_assert(sizeof(ls::LightField<ObjectId, ls::TwoPlane>) > 0);

}  // namespace

// ============================================================================= near misses

namespace neg {

struct NoTraits {
  float x = 0;
  friend bool operator==(const NoTraits&, const NoTraits&) = default;
};
struct MissingDecode {
  float x = 0;
  friend bool operator==(const MissingDecode&, const MissingDecode&) = default;
};
struct WrongLoad {
  float x = 0;
  friend bool operator==(const WrongLoad&, const WrongLoad&) = default;
};
struct ZeroChannels {
  float x = 0;
  friend bool operator==(const ZeroChannels&, const ZeroChannels&) = default;
};
struct NineChannels {
  float x[9] = {};
  friend bool operator==(const NineChannels&, const NineChannels&) = default;
};
struct EightChannels {
  float x[8] = {};
  friend bool operator==(const EightChannels&, const EightChannels&) = default;
};
struct DoubleScalar {
  double x = 0;
  friend bool operator==(const DoubleScalar&, const DoubleScalar&) = default;
};
struct NotComparable {
  float x = 0;
};
struct NotTriviallyCopyable {
  float x = 0;
  NotTriviallyCopyable() = default;
  NotTriviallyCopyable(const NotTriviallyCopyable& o) : x(o.x) {}
  NotTriviallyCopyable& operator=(const NotTriviallyCopyable& o) {
    x = o.x;
    return *this;
  }
  friend bool operator==(const NotTriviallyCopyable&, const NotTriviallyCopyable&) = default;
};

/// Traits every near miss starts from: one float channel, correct.
template <class S, std::size_t N = 1, class Scalar = float>
struct BaseTraits {
  using scalar_type = Scalar;
  using value_type = float;
  static constexpr std::size_t channels = N;
  static constexpr bool has_coverage = false;
  static constexpr bool interpolable = true;
  static ls::Accum<N> load(const S&) noexcept { return {}; }
  static S store(const ls::Accum<N>&) noexcept { return {}; }
  static float decode(const ls::Accum<N>&) noexcept { return 0; }
  static S encode(const float&) noexcept { return {}; }
};

}  // namespace neg

namespace lightslab {
template <>
struct sample_traits<neg::MissingDecode> {
  using scalar_type = float;
  using value_type = float;
  static constexpr std::size_t channels = 1;
  static constexpr bool has_coverage = false;
  static constexpr bool interpolable = true;
  static Accum<1> load(const neg::MissingDecode&) noexcept { return {}; }
  static neg::MissingDecode store(const Accum<1>&) noexcept { return {}; }
  static neg::MissingDecode encode(const float&) noexcept { return {}; }
};
template <>
struct sample_traits<neg::WrongLoad> : neg::BaseTraits<neg::WrongLoad> {
  static Accum<2> load(const neg::WrongLoad&) noexcept { return {}; }  // two floats for one channel
};
template <>
struct sample_traits<neg::ZeroChannels> : neg::BaseTraits<neg::ZeroChannels, 0> {};
template <>
struct sample_traits<neg::NineChannels> : neg::BaseTraits<neg::NineChannels, 9> {};
template <>
struct sample_traits<neg::EightChannels> : neg::BaseTraits<neg::EightChannels, 8> {};
template <>
struct sample_traits<neg::DoubleScalar> : neg::BaseTraits<neg::DoubleScalar, 1, double> {};
template <>
struct sample_traits<neg::NotComparable> : neg::BaseTraits<neg::NotComparable> {};
template <>
struct sample_traits<neg::NotTriviallyCopyable> : neg::BaseTraits<neg::NotTriviallyCopyable> {};
}  // namespace lightslab

namespace neg {

static_assert(!ls::SampleType<NoTraits>, "no sample_traits specialization");
static_assert(!ls::SampleType<MissingDecode>, "traits without decode");
static_assert(!ls::SampleType<WrongLoad>, "load returns the wrong accumulator");
static_assert(!ls::SampleType<ZeroChannels> && !ls::SampleType<NineChannels>, "channels must be 1..8");
static_assert(ls::SampleType<EightChannels>, "8 channels is the limit, inclusive");
static_assert(!ls::SampleType<DoubleScalar>, "double is not a StorageScalar");
static_assert(!ls::SampleType<NotComparable>, "not std::regular");
static_assert(!ls::SampleType<NotTriviallyCopyable>, "not trivially copyable");
static_assert(!ls::StorageScalar<double> && !ls::StorageScalar<int> && !ls::StorageScalar<ls::Rgb<float>>);
static_assert(!ls::InterpolableSample<NoTraits>);

template <class S>
concept Coverable = requires { typename ls::Covered<S>; };
static_assert(Coverable<ls::Rgb<float>> && Coverable<ObjectId>);
static_assert(!Coverable<ls::Covered<ls::Rgb<float>>>, "no coverage of a covered sample");
static_assert(!Coverable<EightChannels>, "no room for a ninth (coverage) channel");
static_assert(!Coverable<NoTraits>);

// ---- parameterizations: PlanarArchetype with one thing wrong each

template <std::size_t R, class Coord = glm::vec<static_cast<int>(R), float>>
struct ParamBase {
  static constexpr std::size_t rank = R;
  using query_type = glm::vec2;
  using coord_type = Coord;
  ls::Extents<R> extents() const noexcept { return {}; }
  ls::Encoded<R> encode(const glm::vec2&) const noexcept { return {}; }
  glm::vec2 decode(const Coord&) const noexcept { return {}; }
  Coord to_grid(const Coord& c) const noexcept { return c; }
  Coord from_grid(const Coord& c) const noexcept { return c; }
  float jacobian(const Coord&) const noexcept { return 1; }
};
static_assert(ls::Parameterization<ParamBase<2>> && ls::Parameterization<ParamBase<4>>, "the base is right");
static_assert(!ls::Parameterization<ParamBase<3>>, "rank 3");
static_assert(!ls::Parameterization<ParamBase<1>>, "rank 1");

struct WrongCoordType {
  static constexpr std::size_t rank = 4;
  using query_type = glm::vec2;
  using coord_type = glm::vec3;  // rank 4 needs vec4
  ls::Extents<4> extents() const noexcept { return {}; }
  ls::Encoded<4> encode(const glm::vec2&) const noexcept { return {}; }
  glm::vec2 decode(const glm::vec3&) const noexcept { return {}; }
  glm::vec3 to_grid(const glm::vec3& c) const noexcept { return c; }
  glm::vec3 from_grid(const glm::vec3& c) const noexcept { return c; }
  float jacobian(const glm::vec3&) const noexcept { return 1; }
};
static_assert(!ls::Parameterization<WrongCoordType>);

struct EncodeReturnsCoordinates : ParamBase<2> {
  glm::vec2 encode(const glm::vec2& q) const noexcept { return q; }  // no status
};
static_assert(!ls::Parameterization<EncodeReturnsCoordinates>);

struct NoJacobian {
  static constexpr std::size_t rank = 2;
  using query_type = glm::vec2;
  using coord_type = glm::vec2;
  ls::Extents<2> extents() const noexcept { return {}; }
  ls::Encoded<2> encode(const glm::vec2&) const noexcept { return {}; }
  glm::vec2 decode(const glm::vec2&) const noexcept { return {}; }
  glm::vec2 to_grid(const glm::vec2& c) const noexcept { return c; }
  glm::vec2 from_grid(const glm::vec2& c) const noexcept { return c; }
};
static_assert(!ls::Parameterization<NoJacobian>);

struct NotCopyableParam : ParamBase<2> {
  std::unique_ptr<int> state;
};
static_assert(!ls::Parameterization<NotCopyableParam>);

// ---- backends

// Every storage below names sample_type and rank (as Cpu's does), so each fails only for its
// stated reason.
template <class S, std::size_t R>
struct StorageBase {
  using sample_type = S;
  static constexpr std::size_t rank = R;
  explicit StorageBase(const ls::Extents<R>&) {}
  ls::Extents<R> extents() const noexcept { return {}; }
  std::size_t size() const noexcept { return 0; }
  std::size_t size_bytes() const noexcept { return 0; }
  S fetch(const ls::Extents<R>&) const noexcept { return {}; }
};
struct GoodBackend {
  template <class S, std::size_t R>
  using storage = StorageBase<S, R>;
};
static_assert(ls::BackendFor<GoodBackend, ls::Rgb<float>, 4>, "the base is right");
static_assert(!ls::BackendFor<GoodBackend, NoTraits, 4>, "only for sample types");

template <class S, std::size_t R>
struct NoFetchStorage {
  using sample_type = S;
  static constexpr std::size_t rank = R;
  explicit NoFetchStorage(const ls::Extents<R>&) {}
  ls::Extents<R> extents() const noexcept { return {}; }
  std::size_t size() const noexcept { return 0; }
  std::size_t size_bytes() const noexcept { return 0; }
};
struct NoFetchBackend {
  template <class S, std::size_t R>
  using storage = NoFetchStorage<S, R>;
};
static_assert(!ls::BackendFor<NoFetchBackend, ls::Rgb<float>, 4>);

template <class S, std::size_t R>
struct FetchIntStorage : StorageBase<S, R> {
  using StorageBase<S, R>::StorageBase;
  int fetch(const ls::Extents<R>&) const noexcept { return 0; }
};
struct FetchIntBackend {
  template <class S, std::size_t R>
  using storage = FetchIntStorage<S, R>;
};
static_assert(!ls::BackendFor<FetchIntBackend, ls::Rgb<float>, 4>);

template <class S, std::size_t R>
struct MoveOnlyStorage : StorageBase<S, R> {
  using StorageBase<S, R>::StorageBase;
  std::unique_ptr<S[]> data;
};
struct MoveOnlyBackend {
  template <class S, std::size_t R>
  using storage = MoveOnlyStorage<S, R>;
};
static_assert(!ls::BackendFor<MoveOnlyBackend, ls::Rgb<float>, 4>, "storage must be copyable");

template <class S, std::size_t R>
struct DefaultOnlyStorage {
  using sample_type = S;
  static constexpr std::size_t rank = R;
  ls::Extents<R> extents() const noexcept { return {}; }
  std::size_t size() const noexcept { return 0; }
  std::size_t size_bytes() const noexcept { return 0; }
  S fetch(const ls::Extents<R>&) const noexcept { return {}; }
};
struct DefaultOnlyBackend {
  template <class S, std::size_t R>
  using storage = DefaultOnlyStorage<S, R>;
};
static_assert(!ls::BackendFor<DefaultOnlyBackend, ls::Rgb<float>, 4>, "must be constructible from extents");

struct NoStorageBackend {};
static_assert(!ls::BackendFor<NoStorageBackend, ls::Rgb<float>, 4>);

}  // namespace neg

// ============================================================================= run time

TEST(Concepts, CompileTimeChecksHold) {
  // Everything above is a static_assert: reaching this line means they held. A few facts again at
  // run time, so the test also says something when read in a report.
  EXPECT_TRUE(ls::SampleType<ls::Covered<ls::Direction3<ls::Unorm8>>>);
  EXPECT_FALSE(ls::SampleType<neg::NoTraits>);
  EXPECT_FALSE(ls::Parameterization<neg::ParamBase<3>>);
  EXPECT_TRUE(ls::Parameterization<PlanarArchetype>);
}

namespace {
/// What LightField's lookups call on a storage: reconstruct() with both filters.
template <class St, int L>
concept Reconstructible = requires(const St& st, const glm::vec<L, float>& g) {
  ls::reconstruct(st, g, ls::Linear{});
  ls::reconstruct(st, g, ls::Nearest{});
};
}  // namespace

// The contract and its use must agree: a storage that models BackendFor (so LightField<S, P, B> is a
// valid type) must be accepted by reconstruct(), or the first lookup on the field fails to compile.
// reconstruct() reads `St::sample_type` and `St::rank`; the strict archetype has neither, so
// BackendFor must refuse it (it once did not: the concept listed only extents, size, size_bytes,
// fetch, construction from extents and copying).
TEST(Concepts, EveryBackendForStorageCanBeReconstructed) {
  using Strict = StrictFetchOnlyBackend::storage<ls::Rgb<float>, 4>;
  using Named = FetchOnlyBackend::storage<ls::Rgb<float>, 4>;
  constexpr bool models = ls::BackendFor<StrictFetchOnlyBackend, ls::Rgb<float>, 4>;
  constexpr bool reconstructible = Reconstructible<Strict, 4>;
  EXPECT_TRUE((Reconstructible<Named, 4>)) << "the archetype with sample_type/rank works";
  EXPECT_TRUE((Reconstructible<ls::Cpu<>::storage<ls::Rgb<float>, 4>, 4>));
  EXPECT_TRUE(!models || reconstructible)
      << "StrictFetchOnlyBackend models BackendFor<B, Rgb<float>, 4> but reconstruct() rejects its storage "
         "(it needs St::sample_type and St::rank, which BackendFor does not require)";
  EXPECT_FALSE(ls::detail::DenseStorage<Strict>);
}

// ---- the generic fetch path against the dense one

namespace {

template <class S, class P>
struct GenericVsDense {
  using Dense = ls::LightField<S, P>;
  using Generic = ls::LightField<S, P, FetchOnlyBackend>;

  /// The same samples in both: the dense field filled at random, the fetch-only storage adopting
  /// a copy laid out dimension 0 fastest.
  static std::pair<Dense, Generic> make(const P& param, Rng& rng) {
    Dense dense(param);
    dense.fill_index([&](const auto&) {
      if constexpr (std::is_same_v<S, MinimalSample>) return S{rng.uniformf(-4.0f, 4.0f)};
      else return lightslab::test::random_sample<S>(rng);
    }, ls::Serial{});
    const auto e = dense.extents();
    std::vector<S> samples(dense.size());
    for (std::size_t flat = 0; flat < samples.size(); ++flat) {
      typename Dense::index_type idx;
      std::size_t rest = flat;
      for (std::size_t d = 0; d < P::rank; ++d) {
        idx[d] = static_cast<std::uint32_t>(rest % e[d]);
        rest /= e[d];
      }
      samples[flat] = dense.at(idx);
    }
    Generic generic(param, typename Generic::storage_type(e, std::move(samples)));
    return {std::move(dense), std::move(generic)};
  }
};

template <class S>
class GenericFetchPath : public ::testing::Test {};
using GenericSamples = ::testing::Types<ls::Rgb<ls::Half>, ls::Rgb<ls::Unorm8>, ls::Covered<ls::TexCoord2<ls::Unorm8>>,
                                        ls::Direction3<ls::Unorm16>, ls::Ray4<float>, MinimalSample>;

}  // namespace

TYPED_TEST_SUITE(GenericFetchPath, GenericSamples, lightslab::test::TypeNames);

TYPED_TEST(GenericFetchPath, Rank4MatchesCpuBitForBit) {
  using S = TypeParam;
  Rng rng("GenericFetchPath.Rank4." + lightslab::test::TypeName<S>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  const ls::TwoPlane slab(ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 1}},
                          ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {5, 3}});
  auto [dense, generic] = GenericVsDense<S, ls::TwoPlane>::make(slab, rng);
  ASSERT_EQ(generic.extents(), dense.extents());
  ASSERT_EQ(generic.size(), dense.size());
  ASSERT_EQ(generic.size_bytes(), dense.size_bytes());
  for (int i = 0; i < 2000; ++i) {
    const glm::vec4 c{rng.uniformf(-0.2f, 1.2f), rng.uniformf(-0.2f, 1.2f), rng.uniformf(-0.2f, 1.2f),
                      rng.uniformf(-0.2f, 1.2f)};
    ASSERT_TRUE(same_bits(generic.at_coord(c), dense.at_coord(c))) << "Linear, sample " << i;
    ASSERT_TRUE(same_bits(generic.at_coord(c, ls::Nearest{}), dense.at_coord(c, ls::Nearest{}))) << "Nearest";
    const ls::Ray r = slab.decode(c);
    const auto a = generic.lookup(r), b = dense.lookup(r);
    ASSERT_EQ(a.status, b.status);
    ASSERT_TRUE(same_bits(a.value, b.value));
    ASSERT_TRUE(same_bits(generic.nearest_sample(r).value, dense.nearest_sample(r).value));
  }
}

TYPED_TEST(GenericFetchPath, Rank2MatchesCpuBitForBit) {
  using S = TypeParam;
  Rng rng("GenericFetchPath.Rank2." + lightslab::test::TypeName<S>::get());
  SCOPED_TRACE(lightslab::test::seed_trace());
  auto [dense, generic] = GenericVsDense<S, PlanarArchetype>::make(PlanarArchetype(6, 7), rng);
  std::vector<glm::vec2> coords(500);
  for (auto& c : coords) c = {rng.uniformf(-0.2f, 1.2f), rng.uniformf(-0.2f, 1.2f)};
  using V = typename decltype(dense)::value_type;
  std::vector<V> a(coords.size()), b(coords.size());
  generic.lookup(std::span<const glm::vec2>(coords), std::span<V>(a), {}, ls::Linear{}, ls::Parallel{.threads = 2, .grain = 7});
  dense.lookup(std::span<const glm::vec2>(coords), std::span<V>(b), {}, ls::Linear{}, ls::Serial{});
  for (std::size_t i = 0; i < coords.size(); ++i) {
    ASSERT_TRUE(same_bits(a[i], b[i])) << "coordinate " << i;
    ASSERT_TRUE(same_bits(generic.at_coord(coords[i], ls::Nearest{}), dense.at_coord(coords[i], ls::Nearest{})));
  }
}
