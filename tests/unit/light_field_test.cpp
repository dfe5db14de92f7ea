// SPDX-License-Identifier: MIT
// LightField and the Cpu backend (field/light_field.hpp, backend/cpu.hpp) as containers: extents,
// zero-initialized and 64-byte aligned storage, deep copies, set/at, fill from a function of rays
// (each sample is encode(fn(sample_query(idx))), sample_query being the ray through the grid point),
// fill_index visiting every index once under any policy, and the errors it must throw.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <lightslab/lightslab.hpp>

#include "support/archetypes.hpp"
#include "support/random.hpp"
#include "support/types.hpp"

namespace ls = lightslab;
using lightslab::test::Rng;

namespace {
ls::TwoPlane slab(glm::uvec2 st = {3, 4}, glm::uvec2 uv = {5, 2}) {
  return ls::TwoPlane(ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, st},
                      ls::PlaneRect{2.0f, {-2.0f, -1.0f}, {2.0f, 1.0f}, uv});
}
}  // namespace

TEST(LightField, ExtentsSizeAndZeroInitializedAlignedStorage) {
  const ls::LightField<ls::Rgb<ls::Half>, ls::TwoPlane> field(slab());
  EXPECT_EQ(field.extents(), (ls::Extents<4>{5, 2, 3, 4}));
  EXPECT_EQ(field.size(), 5u * 2u * 3u * 4u);
  EXPECT_EQ(field.size_bytes(), field.size() * sizeof(ls::Rgb<ls::Half>));
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(field.storage().data()) % 64, 0u);
  for (std::size_t i = 0; i < field.size(); ++i) EXPECT_TRUE(field.storage().data()[i] == ls::Rgb<ls::Half>{});
  // dimension 0 fastest: strides 1, nu, nu nv, nu nv ns
  const auto& st = field.storage().strides();
  EXPECT_EQ(st[0], 1u);
  EXPECT_EQ(st[1], 5u);
  EXPECT_EQ(st[2], 10u);
  EXPECT_EQ(st[3], 30u);
}

TEST(LightField, LargeStorageIsHugePageAlignedAndCopiesDeeply) {
  // 4 MiB and up: aligned to 2 MiB (and advised as huge pages on Linux); below, 64 bytes.
  ls::Cpu<ls::ImageMajor>::storage<ls::TexCoord2<float>, 4> big({64, 64, 8, 17});  // 4.25 MiB
  ASSERT_GE(big.size_bytes(), std::size_t{4} << 20);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % (std::size_t{2} << 20), 0u);
  big.store({63, 63, 7, 16}, {0.5f, 0.25f});
  auto copy = big;
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(copy.data()) % (std::size_t{2} << 20), 0u);
  EXPECT_TRUE((copy.fetch({63, 63, 7, 16}) == ls::TexCoord2<float>{0.5f, 0.25f}));
  EXPECT_TRUE((copy.fetch({0, 0, 0, 0}) == ls::TexCoord2<float>{}));
  auto moved = std::move(copy);
  EXPECT_TRUE((moved.fetch({63, 63, 7, 16}) == ls::TexCoord2<float>{0.5f, 0.25f}));
}

TEST(LightField, SetAtAndDeepCopies) {
  ls::LightField<ls::TexCoord2<float>, ls::TwoPlane> a(slab());
  a.set({4, 1, 2, 3}, {0.25f, 0.75f});
  a.set({0, 0, 0, 0}, {1.0f, 2.0f});
  EXPECT_TRUE((a.at({4, 1, 2, 3}) == ls::TexCoord2<float>{0.25f, 0.75f}));
  EXPECT_TRUE(a.storage().data()[a.storage().offset({4, 1, 2, 3})] == (ls::TexCoord2<float>{0.25f, 0.75f}));
  EXPECT_EQ(a.storage().offset({4, 1, 2, 3}), 4u + 1u * 5u + 2u * 10u + 3u * 30u);
  auto b = a;  // deep copy
  b.set({4, 1, 2, 3}, {0.5f, 0.5f});
  EXPECT_TRUE((a.at({4, 1, 2, 3}) == ls::TexCoord2<float>{0.25f, 0.75f}));
  EXPECT_TRUE((b.at({4, 1, 2, 3}) == ls::TexCoord2<float>{0.5f, 0.5f}));
  EXPECT_NE(a.storage().data(), b.storage().data());
  b = a;  // copy assignment
  EXPECT_TRUE((b.at({4, 1, 2, 3}) == ls::TexCoord2<float>{0.25f, 0.75f}));
  auto c = std::move(b);
  EXPECT_TRUE((c.at({0, 0, 0, 0}) == ls::TexCoord2<float>{1.0f, 2.0f}));
}

TEST(LightField, SampleQueryIsTheRayThroughTheGridPoint) {
  const ls::LightField<ls::Rgb<float>, ls::TwoPlane> field(slab());
  const auto& p = field.param();
  // sample (i, j, k, l): (s,t) point at (k / 2, l / 3) of its rectangle, (u,v) at (i / 4, j / 1)
  const ls::Ray r = field.sample_query({1, 1, 2, 0});
  const glm::dvec3 st{-1.0 + 2.0 * (2.0 / 2.0), -1.0 + 2.0 * 0.0, 0.0};
  const glm::dvec3 uv{-2.0 + 4.0 * (1.0 / 4.0), -1.0 + 2.0 * 1.0, 2.0};
  EXPECT_NEAR(glm::length(glm::dvec3(r.origin) - st), 0.0, 1e-6);
  EXPECT_NEAR(glm::length(glm::dvec3(r.direction) - glm::normalize(uv - st)), 0.0, 1e-6);
  EXPECT_EQ(p.encode(r).status, ls::QueryStatus::ok);
}

TEST(LightField, FillEncodesTheFunctionOfEachSampleRay) {
  ls::LightField<ls::Rgb<ls::Unorm16>, ls::TwoPlane> field(slab());
  // radiance = |direction|, a function of the ray the test can evaluate on its own
  auto fn = [](const ls::Ray& r) { return glm::abs(r.direction); };
  field.fill(fn);
  const auto e = field.extents();
  const double tol = ls::scalar_traits<ls::Unorm16>::max_error(0.5f) + 1e-6;
  for (std::uint32_t l = 0; l < e[3]; ++l)
    for (std::uint32_t k = 0; k < e[2]; ++k)
      for (std::uint32_t j = 0; j < e[1]; ++j)
        for (std::uint32_t i = 0; i < e[0]; ++i) {
          // the sample's ray, rebuilt from the slab's description
          const glm::dvec3 st{-1.0 + 2.0 * k / 2.0, -1.0 + 2.0 * l / 3.0, 0.0};
          const glm::dvec3 uv{-2.0 + 4.0 * i / 4.0, -1.0 + 2.0 * j / 1.0, 2.0};
          const glm::dvec3 want = glm::abs(glm::normalize(uv - st));
          const ls::Rgb<ls::Unorm16> s = field.at({i, j, k, l});
          EXPECT_NEAR(static_cast<float>(s.r), want.x, tol);
          EXPECT_NEAR(static_cast<float>(s.g), want.y, tol);
          EXPECT_NEAR(static_cast<float>(s.b), want.z, tol);
        }
}

TEST(LightField, FillIndexVisitsEveryIndexOnceUnderEveryPolicy) {
  ls::LightField<lightslab::test::ObjectId, ls::TwoPlane> field(slab({7, 3}, {9, 5}));
  const auto e = field.extents();
  auto flat = [&](const ls::Extents<4>& idx) {
    return static_cast<std::uint32_t>(idx[0] + e[0] * (idx[1] + e[1] * (idx[2] + e[2] * idx[3])));
  };
  for (int policy = 0; policy < 3; ++policy) {
    std::vector<std::atomic<int>> visits(field.size());
    auto fn = [&](const ls::Extents<4>& idx) {
      visits[flat(idx)].fetch_add(1);
      return lightslab::test::ObjectId{flat(idx) * 3u + static_cast<std::uint32_t>(policy)};
    };
    if (policy == 0) field.fill_index(fn, ls::Serial{});
    if (policy == 1) field.fill_index(fn);
    if (policy == 2) field.fill_index(fn, ls::Parallel{.threads = 2, .grain = 1});
    std::size_t wrong = 0;
    for (auto& v : visits) wrong += v.load() != 1;
    EXPECT_EQ(wrong, 0u) << "policy " << policy;
    for (std::size_t i = 0; i < field.size(); ++i)
      ASSERT_EQ(field.storage().data()[i].id, static_cast<std::uint32_t>(i) * 3u + static_cast<std::uint32_t>(policy))
          << "the sample fn returned for idx sits at idx";
  }
}

TEST(LightField, RejectsStorageOfOtherExtents) {
  using Field = ls::LightField<ls::Rgb<float>, ls::TwoPlane>;
  Field::storage_type wrong(ls::Extents<4>{5, 2, 3, 5});
  try {
    Field f(slab(), wrong);
    ADD_FAILURE() << "no lightslab::Error";
  } catch (const ls::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("5 x 2 x 3 x 5"), std::string::npos) << what;
    EXPECT_NE(what.find("5 x 2 x 3 x 4"), std::string::npos) << what;
  }
  Field::storage_type right(ls::Extents<4>{5, 2, 3, 4});
  right.store({1, 1, 1, 1}, {1.0f, 2.0f, 3.0f});
  const Field g(slab(), right);
  EXPECT_TRUE((g.at({1, 1, 1, 1}) == ls::Rgb<float>{1.0f, 2.0f, 3.0f})) << "adopts the samples";
}

TEST(CpuStorage, ThrowsOnZeroExtentAndOverflow) {
  using St = ls::Cpu<>::storage<ls::Rgb<float>, 4>;
  EXPECT_THROW(St(ls::Extents<4>{4, 0, 4, 4}), ls::Error);
  try {
    St(ls::Extents<4>{4, 0, 4, 4});
  } catch (const ls::Error& e) {
    EXPECT_NE(std::string(e.what()).find("extent 1 is zero"), std::string::npos) << e.what();
  }
  const std::uint32_t big = std::numeric_limits<std::uint32_t>::max();
  try {
    St(ls::Extents<4>{big, big, big, 2});
    ADD_FAILURE() << "no lightslab::Error";
  } catch (const ls::Error& e) {
    EXPECT_NE(std::string(e.what()).find("overflow"), std::string::npos) << e.what();
  }
}

TEST(Faults, AnAllocationThatFailsIsAnErrorSayingHowMuch) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "the sanitizers' allocators abort on a failed allocation instead of throwing std::bad_alloc";
#else
  // 2^46 samples of 12 bytes: no allocator gives 768 TiB, but the count itself is valid.
  const ls::TwoPlane p(ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4096, 4096}},
                       ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {2048, 2048}});
  std::string error;
  try {
    ls::LightField<ls::Rgb<float>, ls::TwoPlane, ls::Cpu<>> f(p);
  } catch (const ls::Error& e) {
    error = e.what();
  }
  EXPECT_NE(error.find("cannot allocate 844424930131968 bytes"), std::string::npos) << error;
#endif
}
