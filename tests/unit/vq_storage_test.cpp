// SPDX-License-Identifier: MIT
// The Vq backend (backend/vq.hpp): parity tables and index array, fetch = decompress, and every
// lookup of a LightField<S, TwoPlane, Vq<>> (nearest, quadrilinear, batch) bit-identical to the
// same lookup in its decompressed Cpu copy, for several sample types, block shapes, index types
// and extents that are not multiples of the block.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <iterator>
#include <limits>
#include <utility>
#include <vector>

#include <lightslab/backend/vq.hpp>
#include <lightslab/lightslab.hpp>

#include "support/random.hpp"

namespace ls = lightslab;
using lightslab::test::Rng;

namespace {

ls::TwoPlane slab(glm::uvec2 st, glm::uvec2 uv) {
  return ls::TwoPlane(ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, st},
                      ls::PlaneRect{2.0f, {-2.0f, -1.5f}, {2.0f, 1.5f}, uv});
}

/// A Vq field over `param` with K random codewords and random indices.
template <class S, class B>
ls::LightField<S, ls::TwoPlane, B> random_vq_field(const ls::TwoPlane& param, std::size_t k, Rng& rng) {
  using St = typename B::template storage<S, 4>;
  using T = ls::sample_traits<S>;
  St st(param.extents(), k);
  std::vector<S> block(St::block_volume);
  for (std::size_t c = 0; c < k; ++c) {
    for (auto& s : block) {
      ls::Accum<T::channels> a;
      for (auto& x : a) x = rng.uniformf(0.0f, 1.0f);
      if constexpr (T::has_coverage) a[T::channels - 1] = rng.coin(0.7) ? 1.0f : rng.uniformf(0.0f, 1.0f);
      s = T::store(a);
    }
    st.set_codeword(c, block);
  }
  for (auto& i : st.indices()) i = static_cast<typename St::index_type>(rng.integer<std::size_t>(0, k - 1));
  return ls::LightField<S, ls::TwoPlane, B>(param, std::move(st));
}

template <class V>
bool same_bits(const V& a, const V& b) {
  return std::memcmp(&a, &b, sizeof(V)) == 0;
}

template <class S, class B>
void expect_lookups_equal_decompressed(const ls::TwoPlane& param, std::size_t k, const char* salt) {
  Rng rng(salt);
  const auto vq = random_vq_field<S, B>(param, k, rng);
  const ls::LightField<S, ls::TwoPlane> dense(param, ls::decompress_storage(vq.storage()));
  // fetch == decompressed sample everywhere (decompress_storage goes through fetch: check the
  // parity tables independently, from block index and parity)
  using St = typename B::template storage<S, 4>;
  const auto e = vq.extents();
  std::size_t checked = 0;
  for (std::uint32_t t = 0; t < e[3]; ++t)
    for (std::uint32_t s = 0; s < e[2]; ++s)
      for (std::uint32_t v = 0; v < e[1]; ++v)
        for (std::uint32_t u = 0; u < e[0]; ++u) {
          const ls::Extents<4> idx{u, v, s, t};
          ls::Extents<4> b, o;
          for (std::size_t d = 0; d < 4; ++d) {
            b[d] = idx[d] / St::block[d];
            o[d] = idx[d] % St::block[d];
          }
          const S want = vq.storage().table(St::parity_of(o))[vq.storage().index(b)];
          ASSERT_TRUE(same_bits(vq.at(idx), want));
          ASSERT_TRUE(same_bits(dense.at(idx), want));
          ++checked;
        }
  EXPECT_EQ(checked, vq.size());
  // rays through the slab, some outside it and some parallel to it
  std::vector<ls::Ray> rays;
  for (int i = 0; i < 3000; ++i) {
    const glm::vec3 a(rng.uniformf(-1.3f, 1.3f), rng.uniformf(-1.3f, 1.3f), 0.0f);
    const glm::vec3 b(rng.uniformf(-2.5f, 2.5f), rng.uniformf(-2.0f, 2.0f), 2.0f);
    rays.push_back({a - (b - a), glm::normalize(b - a)});
  }
  rays.push_back({{0.0f, 0.0f, 1.0f}, {1.0f, 0.0f, 0.0f}});
  using V = typename ls::sample_traits<S>::value_type;
  for (const auto& r : rays) {
    const auto lv = vq.lookup(r, ls::Linear{}), ld = dense.lookup(r, ls::Linear{});
    ASSERT_TRUE(same_bits(lv.value, ld.value));
    ASSERT_EQ(lv.status, ld.status);
    ASSERT_TRUE(same_bits(vq.lookup(r, ls::Nearest{}).value, dense.lookup(r, ls::Nearest{}).value));
  }
  std::vector<V> outv(rays.size()), outd(rays.size());
  vq.lookup(std::span<const ls::Ray>(rays), std::span(outv), {}, ls::Linear{}, ls::Parallel{.threads = 2, .grain = 97});
  dense.lookup(std::span<const ls::Ray>(rays), std::span(outd), {}, ls::Linear{}, ls::Serial{});
  for (std::size_t i = 0; i < rays.size(); ++i) ASSERT_TRUE(same_bits(outv[i], outd[i])) << "ray " << i;
  // the batch lookup at coordinates (blocks of lanes) is at_coord, and the decompressed copy's
  std::vector<glm::vec4> coords(997);
  for (auto& c : coords) c = {rng.uniformf(-0.2f, 1.2f), rng.uniformf(-0.2f, 1.2f), rng.uniformf(-0.2f, 1.2f), rng.uniformf(0.0f, 1.0f)};
  coords[5].x = std::numeric_limits<float>::quiet_NaN();
  std::vector<V> cv(coords.size());
  vq.lookup_coords(std::span<const glm::vec4>(coords), std::span(cv), ls::Linear{}, ls::Parallel{.threads = 2, .grain = 61});
  for (std::size_t i = 0; i < coords.size(); ++i) {
    ASSERT_TRUE(same_bits(cv[i], vq.at_coord(coords[i]))) << "coordinate " << i;
    ASSERT_TRUE(same_bits(cv[i], dense.at_coord(coords[i]))) << "coordinate " << i;
  }
}

}  // namespace

TEST(VqStorage, LookupsEqualDecompressedRgbHalf) {
  expect_lookups_equal_decompressed<ls::Rgb<ls::Half>, ls::PaperVq>(slab({6, 4}, {10, 8}), 37, "vq_rgb_half");
}
TEST(VqStorage, LookupsEqualDecompressedOddExtents) {
  // 5 x 3 (s,t), 7 x 9 (u,v): the last blocks hang over every edge
  expect_lookups_equal_decompressed<ls::Rgb<ls::Unorm8>, ls::PaperVq>(slab({5, 3}, {7, 9}), 12, "vq_odd");
}
TEST(VqStorage, LookupsEqualDecompressedEveryCode) {
  const auto p = slab({4, 5}, {9, 6});
  expect_lookups_equal_decompressed<ls::Covered<ls::TexCoord2<ls::Half>>, ls::PaperVq>(p, 50, "vq_tex");
  expect_lookups_equal_decompressed<ls::Covered<ls::Direction3<ls::Half>>, ls::PaperVq>(p, 50, "vq_dir");
  expect_lookups_equal_decompressed<ls::Covered<ls::Ray4<ls::Half>>, ls::PaperVq>(p, 50, "vq_ray4");
  expect_lookups_equal_decompressed<ls::TexCoord2<float>, ls::PaperVq>(p, 50, "vq_tex_f");
}
TEST(VqStorage, LookupsEqualDecompressedSingleSampleAxes) {
  // an axis of one sample has no upper tap (next = 0): its lower and upper corners coincide
  expect_lookups_equal_decompressed<ls::Rgb<ls::Half>, ls::PaperVq>(slab({1, 3}, {6, 1}), 20, "vq_single");
  expect_lookups_equal_decompressed<ls::Covered<ls::Direction3<ls::Half>>, ls::PaperVq>(slab({1, 1}, {1, 1}), 3, "vq_one");
}
TEST(VqStorage, ParityTablesAreViewsOfTheCodewords) {
  using St = ls::PaperVq::storage<ls::Rgb<float>, 4>;
  St st({4, 4, 2, 2}, 5);
  std::vector<ls::Rgb<float>> block(St::block_volume);
  for (std::size_t k = 0; k < 5; ++k) {
    for (std::size_t p = 0; p < block.size(); ++p) block[p] = ls::Rgb<float>{float(k), float(p), 0.5f};
    st.set_codeword(k, block);
  }
  ASSERT_EQ(st.codewords().size(), 5u * 16u);
  for (std::size_t p = 0; p < St::block_volume; ++p) {
    const auto t = std::as_const(st).table(p);
    ASSERT_EQ(t.size(), 5u);
    std::size_t k = 0;
    for (const auto& x : t) {  // the iterator walks the codewords
      EXPECT_EQ(x.r, float(k));
      EXPECT_EQ(x.g, float(p));
      EXPECT_TRUE(same_bits(x, st.codeword(k)[p]));
      EXPECT_TRUE(same_bits(x, st.codeword_sample(k, p)));
      ++k;
    }
    EXPECT_EQ(k, 5u);
    EXPECT_EQ(t.end() - t.begin(), 5);
    EXPECT_EQ(t.begin()[4].r, 4.0f);
  }
  st.table(3)[2].b = 7.0f;  // a writable view writes the codeword
  EXPECT_EQ(st.codeword(2)[3].b, 7.0f);
  EXPECT_EQ(st.codeword(2)[4].b, 0.5f);
}
TEST(StridedSpan, IteratesEveryStrideThElement) {
  std::array<int, 10> a{0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  const ls::StridedSpan<int> s(a.data() + 1, 4, 3);  // 1 4 7 (10 would be past the array)
  static_assert(std::random_access_iterator<ls::StridedSpan<int>::iterator>);
  const ls::StridedSpan<const int> c = s;
  EXPECT_EQ(c.size(), 4u);
  EXPECT_EQ(c.stride(), 3u);
  EXPECT_EQ(s[2], 7);
  std::vector<int> seen(c.begin(), std::next(c.begin(), 3));
  EXPECT_EQ(seen, (std::vector<int>{1, 4, 7}));
  EXPECT_EQ(std::distance(c.begin(), c.end()), 4);
  EXPECT_TRUE(c.begin() < c.end());
  auto it = c.end();
  --it;
  --it;
  EXPECT_EQ(*it, 7);
  EXPECT_EQ(it[-2], 1);
  std::fill(s.begin(), std::next(s.begin(), 3), -1);
  EXPECT_EQ(a, (std::array<int, 10>{0, -1, 2, 3, -1, 5, 6, -1, 8, 9}));
  EXPECT_TRUE(ls::StridedSpan<int>().empty());
}
TEST(VqStorage, LookupsEqualDecompressedOtherShapesAndIndices) {
  const auto p = slab({4, 5}, {9, 6});
  expect_lookups_equal_decompressed<ls::Rgb<ls::Half>, ls::Vq<std::uint8_t, ls::BlockShape<2, 2, 1, 1>>>(p, 200, "vq_uv");
  expect_lookups_equal_decompressed<ls::Rgb<ls::Half>, ls::Vq<std::uint32_t, ls::CubicBlock<3>>>(p, 9, "vq_cubic3");
  expect_lookups_equal_decompressed<ls::Rgb<float>, ls::Vq<std::uint16_t, ls::CubicBlock<1>>>(p, 300, "vq_scalar");
}

TEST(VqStorage, SizesAndZeroField) {
  using St = ls::PaperVq::storage<ls::Rgb<ls::Unorm8>, 4>;
  static_assert(St::block_volume == 16 && St::max_codebook_size == 65536);
  static_assert(ls::BackendFor<ls::PaperVq, ls::Rgb<ls::Unorm8>, 4>);
  static_assert(!ls::WritableStorage<St, ls::Rgb<ls::Unorm8>, 4>, "samples of a Vq field are not written one by one");
  const St st({32, 32, 256, 256}, 65536);
  EXPECT_EQ(st.block_extents(), (ls::Extents<4>{16, 16, 128, 128}));
  EXPECT_EQ(st.size(), 32u * 32u * 256u * 256u);
  EXPECT_EQ(st.index_bytes(), 16u * 16u * 128u * 128u * 2u);
  EXPECT_EQ(st.codebook_bytes(), 65536u * 16u * 3u);
  // the paper's ratio for RGB8 without the codebook: 16 samples x 3 bytes per 2-byte index
  EXPECT_EQ(st.size() * 3 / st.index_bytes(), 24u);
  const St zero({3, 3, 3, 3});
  EXPECT_EQ(zero.codebook_size(), 1u);
  EXPECT_TRUE(zero.fetch({2, 1, 0, 2}) == ls::Rgb<ls::Unorm8>{});
}

TEST(VqStorage, RefusesBadCodebookSizesAndIndices) {
  using St = ls::PaperVq::storage<ls::Rgb<ls::Half>, 4>;
  EXPECT_THROW(St({4, 4, 4, 4}, 0), ls::Error);
  EXPECT_THROW(St({4, 4, 4, 4}, 65537), ls::Error);
  EXPECT_THROW(St({4, 0, 4, 4}, 1), ls::Error);
  St st({4, 4, 4, 4}, 10);
  EXPECT_NO_THROW(st.validate());
  st.set_index({1, 0, 1, 1}, 10);
  try {
    st.validate("vq.exr");
    FAIL() << "index 10 of a 10-entry codebook accepted";
  } catch (const ls::Error& e) {
    EXPECT_NE(std::string(e.what()).find("vq.exr: block 13 has codeword index 10, but the codebook has 10 entries"),
              std::string::npos)
        << e.what();
  }
}
