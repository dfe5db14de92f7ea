// SPDX-License-Identifier: MIT
// VQ field files (io/vq_file.hpp): bit-exact round trips of index arrays and parity tables for
// several codes, slabs, odd extents, index types and block shapes, with lookups equal bit for bit
// after loading; the layout read back with OpenImageIO directly (an independent reader);
// read_field_header telling dense and VQ files apart; refusal of corrupted and mismatched files
// with messages naming the file and the field; atomic writes.
#include <lightslab/io/vq_file.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include <unistd.h>

#include <lightslab/io/field_file.hpp>

#include "support/exr_parts.hpp"
#include "support/random.hpp"
#include "support/slab.hpp"

namespace fs = std::filesystem;
namespace ls = lightslab;
using lightslab::test::channel_index;
using lightslab::test::ExrPart;
using lightslab::test::rewrite;
using lightslab::test::Rng;
using ::testing::AllOf;
using ::testing::AnyOf;
using ::testing::HasSubstr;

namespace {

template <class S, class B = ls::PaperVq>
using VqField = ls::LightField<S, ls::TwoPlane, B>;

// ---- random raw codewords ---------------------------------------------------------------------

/// Any finite raw scalar: every Half bit pattern but NaN and infinity, every unorm code.
template <class T>
T random_scalar(Rng& rng) {
  if constexpr (std::is_same_v<T, float>) {
    return rng.uniformf(-1000.0f, 1000.0f);
  } else if constexpr (std::is_same_v<T, ls::Half>) {
    for (;;) {
      const auto b = static_cast<std::uint16_t>(rng.integer(0, 0xffff));
      if ((b & 0x7c00u) != 0x7c00u) return ls::Half::from_bits(b);
    }
  } else {
    return T::from_code(static_cast<typename T::storage_type>(rng.integer<unsigned>(0, T::max_code)));
  }
}

template <class S>
S random_sample(Rng& rng) {
  using T = typename ls::sample_traits<S>::scalar_type;
  std::array<T, ls::sample_traits<S>::channels> a;
  for (T& v : a) v = random_scalar<T>(rng);
  return std::bit_cast<S>(a);
}

/// A VQ field with k random codewords and random indices.
template <class S, class B = ls::PaperVq>
VqField<S, B> random_vq_field(const ls::TwoPlane& p, std::size_t k, Rng& rng) {
  using St = typename B::template storage<S, 4>;
  St st(p.extents(), k);
  std::vector<S> block(St::block_volume);
  for (std::size_t c = 0; c < k; ++c) {
    for (S& s : block) s = random_sample<S>(rng);
    st.set_codeword(c, block);
  }
  for (auto& i : st.indices()) i = static_cast<typename St::index_type>(rng.integer<std::size_t>(0, k - 1));
  return VqField<S, B>(p, std::move(st));
}

template <class V>
bool same_bits(const V& a, const V& b) {
  return std::memcmp(&a, &b, sizeof(V)) == 0;
}

/// Same parameterization, indices and parity tables, bit for bit.
template <class S, class B>
void expect_same_vq(const VqField<S, B>& a, const VqField<S, B>& b, const std::string& what) {
  EXPECT_TRUE(a.param() == b.param()) << what;
  const auto& x = a.storage();
  const auto& y = b.storage();
  ASSERT_EQ(x.codebook_size(), y.codebook_size()) << what;
  ASSERT_EQ(x.block_extents(), y.block_extents()) << what;
  EXPECT_TRUE(std::ranges::equal(x.indices(), y.indices())) << what << ": indices";
  ASSERT_EQ(x.codewords().size(), y.codewords().size()) << what;
  EXPECT_EQ(std::memcmp(x.codewords().data(), y.codewords().data(), x.codewords().size_bytes()), 0)
      << what << ": codebook";
}

/// Every stored sample and lookups along random rays through the slab (some outside it), bit for bit.
template <class S, class B>
void expect_same_lookups(const VqField<S, B>& a, const VqField<S, B>& b, Rng& rng, const std::string& what) {
  const ls::Extents<4> e = a.extents();
  for (std::uint32_t t = 0; t < e[3]; ++t)
    for (std::uint32_t s = 0; s < e[2]; ++s)
      for (std::uint32_t v = 0; v < e[1]; ++v)
        for (std::uint32_t u = 0; u < e[0]; ++u)
          ASSERT_TRUE(same_bits(a.at({u, v, s, t}), b.at({u, v, s, t}))) << what << " (" << u << ", " << v << ", " << s
                                                                         << ", " << t << ")";
  for (int i = 0; i < 400; ++i) {
    const glm::vec4 c(rng.uniformf(-0.1f, 1.1f), rng.uniformf(-0.1f, 1.1f), rng.uniformf(-0.1f, 1.1f),
                      rng.uniformf(-0.1f, 1.1f));
    const ls::Ray r = a.param().decode(c);
    const auto la = a.lookup(r, ls::Linear{}), lb = b.lookup(r, ls::Linear{});
    ASSERT_TRUE(same_bits(la.value, lb.value)) << what << " ray " << i;
    ASSERT_EQ(la.status, lb.status) << what << " ray " << i;
    ASSERT_TRUE(same_bits(a.lookup(r, ls::Nearest{}).value, b.lookup(r, ls::Nearest{}).value)) << what << " ray " << i;
  }
}

/// Two slabs with extents that are not multiples of 2, different frames and codebook sizes
/// (37 and 5); the second's (u,v) index images are 9 x 8 blocks, one tile each.
std::vector<ls::TwoPlane> vq_slabs(Rng& rng) {
  std::vector<ls::TwoPlane> s;
  s.emplace_back(ls::PlaneRect{3.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {3, 5}},
                 ls::PlaneRect{0.0f, {-0.5f, -2.0f}, {0.5f, 2.0f}, {7, 2}});
  s.emplace_back(ls::test::random_frame(rng, {10.0, -3.0, 2.5}), ls::PlaneRect{0.0f, {0.0f, 0.0f}, {2.0f, 1.0f}, {2, 3}},
                 ls::PlaneRect{-1.5f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {17, 16}});
  return s;
}
constexpr std::size_t vq_codebook_sizes[2] = {37, 5};

template <class S, class B = ls::PaperVq>
std::vector<VqField<S, B>> random_vq_slabs(Rng& rng) {
  std::vector<VqField<S, B>> slabs;
  const std::vector<ls::TwoPlane> params = vq_slabs(rng);
  for (std::size_t k = 0; k < params.size(); ++k)
    slabs.push_back(random_vq_field<S, B>(params[k], vq_codebook_sizes[k], rng));
  return slabs;
}

std::vector<char> bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// The message of the lightslab::Error that fn throws ("" and a failure when it throws none).
template <class Fn>
std::string error_of(Fn&& fn) {
  try {
    fn();
  } catch (const ls::Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a lightslab::Error";
  return {};
}

const ls::FieldInfo some_info{.object = "glass",
                              .ior = {1.5f, 1.52f, 1.54f},
                              .mirror = false,
                              .max_bounces = 8,
                              .extra = {{"vq.psnr", "41.5"}, {"trainer", "lbg"}}};

class VqFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("lightslab-vq-file-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::permissions(dir_, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(dir_);
  }
  std::vector<std::string> files() const {
    std::vector<std::string> f;
    for (const auto& e : fs::directory_iterator(dir_)) f.push_back(e.path().filename().string());
    std::sort(f.begin(), f.end());
    return f;
  }
  fs::path dir_;
};

template <class S>
class VqFileTyped : public VqFile {};

using Samples = ::testing::Types<ls::Rgb<ls::Half>, ls::Rgb<ls::Unorm8>, ls::Covered<ls::TexCoord2<ls::Half>>,
                                 ls::Covered<ls::Direction3<ls::Half>>, ls::Covered<ls::Ray4<ls::Half>>>;
TYPED_TEST_SUITE(VqFileTyped, Samples);

// ---- round trips ------------------------------------------------------------------------------

TYPED_TEST(VqFileTyped, RoundTripIsBitExactOverTwoSlabsWithOddExtents) {
  using S = TypeParam;
  SCOPED_TRACE(ls::test::seed_trace());
  Rng rng(std::string("vq-file-round-trip-") + typeid(S).name());
  const std::vector<VqField<S>> slabs = random_vq_slabs<S>(rng);
  const fs::path path = this->dir_ / "vq.exr";
  ls::save_vq_field(path, slabs, some_info);
  EXPECT_EQ(this->files(), std::vector<std::string>{"vq.exr"}) << "no temporary file may remain";
  EXPECT_GT(fs::file_size(path), 0u);

  const ls::FieldHeader h = ls::read_field_header(path);
  EXPECT_EQ(h.storage, ls::FieldStorage::vq);
  EXPECT_TRUE(ls::holds_sample_type<S>(h));
  EXPECT_EQ(h.vq.block, (ls::Extents<4>{2, 2, 2, 2}));
  EXPECT_EQ(h.vq.index_bits, 16u);
  EXPECT_EQ(h.vq.codebook_sizes, (std::vector<std::uint64_t>{37, 5}));
  ASSERT_EQ(h.slabs.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) EXPECT_TRUE(h.slabs[k] == slabs[k].param()) << k;
  EXPECT_EQ(h.info, some_info);
  EXPECT_TRUE(ls::visit_field_type(h, []<class V>(std::type_identity<V>) { return std::is_same_v<V, S>; }));

  const ls::VqFieldFile<S> back = ls::load_vq_field<S>(path);
  EXPECT_EQ(back.info, some_info);
  ASSERT_EQ(back.slabs.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    expect_same_vq(back.slabs[k], slabs[k], "slab " + std::to_string(k));
    expect_same_lookups(back.slabs[k], slabs[k], rng, "slab " + std::to_string(k));
  }

  // Saving what was loaded gives the same bytes; so does saving one slab alone, twice.
  const fs::path again = this->dir_ / "again.exr";
  ls::save_vq_field(again, back);
  EXPECT_EQ(bytes_of(again), bytes_of(path));
  // Every index coding round-trips bit-exactly, and says which it is.
  for (const ls::VqIndexCoding c : {ls::VqIndexCoding::atlas, ls::VqIndexCoding::zstd, ls::VqIndexCoding::zstd_planes}) {
    const std::string name(ls::index_coding_name(c));
    const fs::path coded = this->dir_ / ("coded-" + name + ".exr");
    ls::save_vq_field(coded, slabs, some_info, {.index_coding = c, .zstd_level = 3});
    const ls::FieldHeader hc = ls::read_field_header(coded);
    EXPECT_EQ(hc.vq.index_codings, (std::vector<ls::VqIndexCoding>{c, c})) << name;
    EXPECT_EQ(hc.vq.stream_bytes[0] == 0, c == ls::VqIndexCoding::atlas) << name;
    const ls::VqFieldFile<S> cb = ls::load_vq_field<S>(coded);
    ASSERT_EQ(cb.slabs.size(), 2u) << name;
    for (std::size_t k = 0; k < 2; ++k) expect_same_vq(cb.slabs[k], slabs[k], name + " slab " + std::to_string(k));
  }
  // The default is the smaller zstd stream per slab.
  for (std::size_t k = 0; k < 2; ++k) {
    const auto idx = slabs[k].storage().indices();
    const std::size_t planes = ls::encode_indices(idx, {.byte_planes = true}).size();
    const std::size_t plain = ls::encode_indices(idx, {.byte_planes = false}).size();
    EXPECT_EQ(h.vq.index_codings[k], plain < planes ? ls::VqIndexCoding::zstd : ls::VqIndexCoding::zstd_planes) << k;
    EXPECT_EQ(h.vq.stream_bytes[k], std::min(plain, planes)) << k;
  }
  const fs::path one = this->dir_ / "one.exr", one_again = this->dir_ / "one-again.exr";
  ls::save_vq_field(one, slabs[1]);
  ls::save_vq_field(one_again, back.slabs[1]);
  EXPECT_EQ(bytes_of(one), bytes_of(one_again));
  const ls::VqFieldFile<S> single = ls::load_vq_field<S>(one);
  ASSERT_EQ(single.slabs.size(), 1u);
  expect_same_vq(single.slabs[0], slabs[1], "single slab");
  EXPECT_EQ(single.info, ls::FieldInfo{});
}

TEST_F(VqFile, Uint8IndicesAndAnotherBlockShape) {
  using S = ls::Rgb<ls::Half>;
  using B = ls::Vq<std::uint8_t, ls::BlockShape<2, 2, 1, 1>>;
  SCOPED_TRACE(ls::test::seed_trace());
  Rng rng("vq-file-uint8");
  const ls::TwoPlane p(ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {3, 2}},
                       ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {33, 31}});
  const VqField<S, B> field = random_vq_field<S, B>(p, 256, rng);  // every 8-bit index
  const fs::path path = dir_ / "u8.exr";
  ls::save_vq_field(path, field);

  const ls::FieldHeader h = ls::read_field_header(path);
  EXPECT_EQ(h.storage, ls::FieldStorage::vq);
  EXPECT_EQ(h.vq.block, (ls::Extents<4>{2, 2, 1, 1}));
  EXPECT_EQ(h.vq.index_bits, 8u);
  EXPECT_EQ(h.vq.codebook_sizes, (std::vector<std::uint64_t>{256}));

  const auto back = ls::load_vq_field<S, std::uint8_t, ls::BlockShape<2, 2, 1, 1>>(path);
  ASSERT_EQ(back.slabs.size(), 1u);
  expect_same_vq(back.slabs[0], field, "uint8");
  expect_same_lookups(back.slabs[0], field, rng, "uint8");

  EXPECT_THAT(error_of([&] { (void)ls::load_vq_field<S>(path); }),
              AllOf(HasSubstr("lightslab::load_vq_field: " + path.string()),
                    HasSubstr("lightslab:vq.index_bits: the file holds 8-bit indices, not the requested 16-bit ones")));
  EXPECT_THAT(error_of([&] { (void)ls::load_vq_field<S, std::uint8_t>(path); }),
              AllOf(HasSubstr(path.string()), HasSubstr("lightslab:vq.block.*: the file's blocks are 2 x 2 x 1 x 1 "
                                                        "(u, v, s, t) samples, not the requested 2 x 2 x 2 x 2")));
}

// ---- the layout, read back without the library --------------------------------------------------

TEST_F(VqFile, LayoutAsDocumented) {
  using S = ls::Rgb<ls::Unorm8>;
  using St = ls::PaperVq::storage<S, 4>;
  // (nu, nv, ns, nt) = (5, 4, 3, 2): blocks (3, 2, 2, 1), an index atlas of 6 x 2; K = 7.
  const ls::TwoPlane p(ls::PlaneRect{2.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {3, 2}},
                       ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {5, 4}});
  St st(p.extents(), 7);
  const auto c = [](std::size_t x) { return ls::Unorm8::from_code(static_cast<std::uint8_t>(x)); };
  for (std::size_t k = 0; k < 7; ++k) {
    std::vector<S> block;
    for (std::size_t q = 0; q < 16; ++q) block.push_back({c(k), c(q), c(200)});
    st.set_codeword(k, block);
  }
  const auto want_index = [](std::uint32_t u, std::uint32_t v, std::uint32_t s, std::uint32_t t) {
    return (u + 3 * v + 6 * s + 12 * t + 1) % 7;
  };
  for (std::uint32_t t = 0; t < 1; ++t)
    for (std::uint32_t s = 0; s < 2; ++s)
      for (std::uint32_t v = 0; v < 2; ++v)
        for (std::uint32_t u = 0; u < 3; ++u) st.set_index({u, v, s, t}, static_cast<std::uint16_t>(want_index(u, v, s, t)));
  const fs::path path = dir_ / "layout.exr";
  ls::save_vq_field(path, VqField<S>(p, std::move(st)), some_info, {.index_coding = ls::VqIndexCoding::atlas});

  auto in = OIIO::ImageInput::open(path.string());
  ASSERT_TRUE(in);
  OIIO::ImageSpec spec = in->spec();
  EXPECT_EQ(spec.get_string_attribute("oiio:subimagename"), "slab0.indices");
  EXPECT_EQ(spec.width, 6);
  EXPECT_EQ(spec.height, 2);
  EXPECT_EQ(spec.full_width, 7) << "the display window is the largest part: the codebook's width";
  EXPECT_EQ(spec.full_height, 16);
  EXPECT_EQ(spec.format, OIIO::TypeDesc::UINT);
  EXPECT_EQ(spec.channelnames, std::vector<std::string>{"index"});
  EXPECT_EQ(spec.get_string_attribute("compression"), "zip");
  EXPECT_EQ(spec.get_string_attribute("lightslab:storage"), "vq");
  EXPECT_EQ(spec.get_string_attribute("lightslab:code"), "rgb");
  EXPECT_EQ(spec.get_string_attribute("lightslab:precision"), "unorm8");
  EXPECT_EQ(spec.get_string_attribute("lightslab:object"), "glass");
  EXPECT_EQ(spec.get_int_attribute("lightslab:slab"), 0);
  EXPECT_EQ(spec.get_int_attribute("lightslab:slabs"), 1);
  EXPECT_EQ(spec.get_int_attribute("lightslab:vq.codebook_size"), 7);
  EXPECT_EQ(spec.get_int_attribute("lightslab:vq.index_bits"), 16);
  for (const char* key : {"lightslab:vq.block.uv", "lightslab:vq.block.st"}) {
    const OIIO::ParamValue* b = spec.find_attribute(key);
    ASSERT_TRUE(b) << key;
    EXPECT_EQ(b->type(), OIIO::TypeDesc(OIIO::TypeDesc::INT, OIIO::TypeDesc::VEC2)) << key;
    EXPECT_EQ(static_cast<const int*>(b->data())[0], 2);
    EXPECT_EQ(static_cast<const int*>(b->data())[1], 2);
  }
  std::vector<std::uint32_t> idx(6 * 2);
  ASSERT_TRUE(in->read_image(0, 0, 0, 1, OIIO::TypeDesc::UINT, idx.data()));
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 6; ++x) {
      const auto r = static_cast<std::uint32_t>(1 - y);  // block rows from the bottom
      const auto ux = static_cast<std::uint32_t>(x);
      EXPECT_EQ(idx[static_cast<std::size_t>(y * 6 + x)], want_index(ux % 3, r % 2, ux / 3, r / 2)) << x << "," << y;
    }

  ASSERT_TRUE(in->seek_subimage(1, 0));
  spec = in->spec();
  EXPECT_EQ(spec.get_string_attribute("oiio:subimagename"), "slab0.codebook");
  EXPECT_EQ(spec.width, 7);
  EXPECT_EQ(spec.height, 16);
  EXPECT_EQ(spec.format, OIIO::TypeDesc::UINT) << "unorm codes are stored as UINT";
  EXPECT_EQ(spec.get_string_attribute("compression"), "zip");
  EXPECT_EQ(spec.get_int_attribute("lightslab:slab"), 0);
  EXPECT_EQ(spec.get_int_attribute("lightslab:vq.codebook_size"), 7);
  const int ch[3] = {channel_index(spec, "R"), channel_index(spec, "G"), channel_index(spec, "B")};
  ASSERT_TRUE(ch[0] >= 0 && ch[1] >= 0 && ch[2] >= 0 && spec.nchannels == 3);
  std::vector<std::uint32_t> codes(7 * 16 * 3);
  ASSERT_TRUE(in->read_image(1, 0, 0, 3, OIIO::TypeDesc::UINT, codes.data()));
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 7; ++x) {
      const std::uint32_t* q = &codes[static_cast<std::size_t>(y * 7 + x) * 3];
      EXPECT_EQ(q[ch[0]], static_cast<std::uint32_t>(x)) << "column " << x << " is codeword " << x;
      EXPECT_EQ(q[ch[1]], static_cast<std::uint32_t>(y)) << "row " << y << " is parity table " << y;
      EXPECT_EQ(q[ch[2]], 200u);
    }
  EXPECT_FALSE(in->seek_subimage(2, 0)) << "two parts for one slab";
  in->close();
}

TEST_F(VqFile, DenseFileHeadersSayDenseAndTheVqFileIsSmaller) {
  using S = ls::Rgb<ls::Unorm8>;
  Rng rng("vq-file-sizes");
  const ls::TwoPlane p(ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {8, 8}},
                       ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {32, 32}});
  const VqField<S> vq = random_vq_field<S>(p, 64, rng);
  const ls::LightField<S, ls::TwoPlane> dense(p, ls::decompress_storage(vq.storage()));
  const fs::path pv = dir_ / "vq.exr", pd = dir_ / "dense.exr";
  ls::save_vq_field(pv, vq);
  ls::save_field(pd, dense);
  const ls::FieldHeader h = ls::read_field_header(pd);
  EXPECT_EQ(h.storage, ls::FieldStorage::dense);
  EXPECT_EQ(h.vq, ls::VqHeader{});
  EXPECT_EQ(ls::storage_name(h.storage), "dense");
  EXPECT_EQ(ls::storage_name(ls::read_field_header(pv).storage), "vq");
  // 65536 samples: 4096 indices of 6 bits' entropy and 64 x 16 codeword samples, against
  // 65536 dense samples of 3 bytes' entropy each.
  EXPECT_LT(fs::file_size(pv) * 8, fs::file_size(pd)) << fs::file_size(pv) << " vs " << fs::file_size(pd) << " bytes";
  const auto back = ls::load_vq_field<S>(pv);
  const ls::LightField<S, ls::TwoPlane> unpacked(p, ls::decompress_storage(back.slabs[0].storage()));
  const auto loaded_dense = ls::load_field<S>(pd);
  EXPECT_EQ(std::memcmp(unpacked.storage().data(), loaded_dense.slabs[0].storage().data(), dense.size_bytes()), 0);
}

// ---- corrupted, foreign and mismatched files ----------------------------------------------------

class VqCorrupt : public VqFile {
 protected:
  using S = ls::Covered<ls::Direction3<ls::Half>>;
  void SetUp() override {
    VqFile::SetUp();
    Rng rng("vq-file-corrupt");
    slabs_ = random_vq_slabs<S>(rng);
    good_ = dir_ / "good.exr";
    ls::save_vq_field(good_, slabs_, ls::FieldInfo{.object = "x"}, {.index_coding = ls::VqIndexCoding::atlas});
    bad_ = dir_ / "bad.exr";
  }
  /// The error of loading `bad_` after rewriting `good_` through `mutate`.
  std::string load_error(const std::function<void(std::vector<ExrPart>&)>& mutate) {
    rewrite(good_, bad_, mutate);
    return error_of([&] { (void)ls::load_vq_field<S>(bad_); });
  }
  std::string who() const { return "lightslab::load_vq_field: " + bad_.string() + ": "; }
  std::vector<VqField<S>> slabs_;
  fs::path good_, bad_;
};

TEST_F(VqCorrupt, AnUnchangedRewriteStillLoads) {
  rewrite(good_, bad_, [](std::vector<ExrPart>&) {});
  const auto back = ls::load_vq_field<S>(bad_);
  ASSERT_EQ(back.slabs.size(), 2u);
  expect_same_vq(back.slabs[1], slabs_[1], "rewritten");
}

TEST_F(VqCorrupt, AnIndexOutOfRangeIsRefused) {
  // Pixel 4 of slab 1's index atlas (9 x 8 blocks a (u,v) image, 1 x 2 of them): x = 4, y = 0,
  // the top row, which is block row r = 15: v = 7, t = 1; u = 4, s = 0.
  const ls::Extents<4> b = slabs_[1].storage().block_extents();
  ASSERT_EQ(b, (ls::Extents<4>{9, 8, 1, 2}));
  for (const std::uint32_t bad : {5u, 0xffffffffu}) {
    EXPECT_EQ(load_error([&](auto& parts) { reinterpret_cast<std::uint32_t*>(parts[2].pixels.data())[4] = bad; }),
              who() + "slab 1 indices: block (u,v,s,t) = (4, 7, 0, 1) has codeword index " + std::to_string(bad) +
                  ", but lightslab:vq.codebook_size is 5");
  }
  // A field holding such an index is not saved.
  std::vector<VqField<S>> wrong = slabs_;
  wrong[0].storage().set_index({1, 0, 1, 0}, 37);  // block 1 + 4 * (0 + 1 * (1 + 2 * 0)) = 5
  const fs::path p = dir_ / "never.exr";
  EXPECT_EQ(error_of([&] { ls::save_vq_field(p, wrong); }),
            "lightslab::save_vq_field: " + p.string() + ": slab 0: block 5 has codeword index 37, but the codebook has "
            "37 entries");
  EXPECT_FALSE(fs::exists(p));
}

TEST_F(VqCorrupt, TheCodebookSizeAttributeMustMatch) {
  // Both parts of slab 0 claim 36 codewords: the codebook image is 37 wide.
  EXPECT_THAT(load_error([](auto& parts) {
                parts[0].spec.attribute("lightslab:vq.codebook_size", 36);
                parts[1].spec.attribute("lightslab:vq.codebook_size", 36);
              }),
              AllOf(HasSubstr(who() + "slab 0 codebook: data window 37 x 16 at (0, 0) differs from the codebook of "
                                      "lightslab:vq.codebook_size 36 codewords (columns) by the 16 samples of a block"),
                    HasSubstr(": 36 x 16 at (0, 0)")));
  EXPECT_EQ(load_error([](auto& parts) { parts[0].spec.attribute("lightslab:vq.codebook_size", 36); }),
            who() + "slab 0 codebook: lightslab:vq.codebook_size: 37 differs from the slab's index part (36)");
  EXPECT_EQ(load_error([](auto& parts) { parts[2].spec.attribute("lightslab:vq.codebook_size", 0); }),
            who() + "slab 1 indices: lightslab:vq.codebook_size: 0 codewords (must be 1 to 65536 for "
                    "lightslab:vq.index_bits 16)");
  EXPECT_EQ(load_error([](auto& parts) { parts[2].spec.attribute("lightslab:vq.codebook_size", 65537); }),
            who() + "slab 1 indices: lightslab:vq.codebook_size: 65537 codewords (must be 1 to 65536 for "
                    "lightslab:vq.index_bits 16)");
  EXPECT_EQ(load_error([](auto& parts) { parts[1].spec.erase_attribute("lightslab:vq.codebook_size"); }),
            who() + "slab 0 codebook: lightslab:vq.codebook_size: missing");
  EXPECT_THAT(load_error([](auto& parts) { parts[3].spec.attribute("lightslab:vq.codebook_size", "5"); }),
              HasSubstr(who() + "slab 1 codebook: lightslab:vq.codebook_size: has type string, expected int"));
}

TEST_F(VqCorrupt, TheCodebookHeightMustBeTheBlockVolume) {
  EXPECT_THAT(load_error([](auto& parts) {
                ExrPart& cb = parts[1];  // 37 x 16, 4 half channels: drop the last row
                cb.spec.height = 15;
                cb.pixels.resize(37u * 15u * 4u * 2u);
              }),
              AllOf(HasSubstr(who() + "slab 0 codebook: data window 37 x 15 at (0, 0) differs from the codebook of "
                                      "lightslab:vq.codebook_size 37 codewords (columns) by the 16 samples of a block "
                                      "(rows: the parity tables; lightslab:vq.block.uv (2, 2) and "
                                      "lightslab:vq.block.st (2, 2)): 37 x 16 at (0, 0)")));
}

TEST_F(VqCorrupt, BlockShapeAndIndexWidthAreFileWideAndChecked) {
  const OIIO::TypeDesc v2i(OIIO::TypeDesc::INT, OIIO::TypeDesc::VEC2);
  // Other blocks everywhere: the index atlas no longer fits them.
  EXPECT_THAT(load_error([&](auto& parts) {
                const int st[2] = {1, 1};
                for (auto& part : parts) part.spec.attribute("lightslab:vq.block.st", v2i, st);
              }),
              HasSubstr(who() + "slab 0 indices: data window 8 x 3 at (0, 0) differs from the index atlas of "
                                "lightslab:st.resolution (3, 5) times lightslab:uv.resolution (7, 2) in blocks of "
                                "lightslab:vq.block.uv (2, 2) and lightslab:vq.block.st (1, 1): 12 x 5 at (0, 0)"));
  EXPECT_EQ(load_error([&](auto& parts) {
              const int uv[2] = {2, 1};
              parts[3].spec.attribute("lightslab:vq.block.uv", v2i, uv);
            }),
            who() + "slab 1 codebook: lightslab:vq.block.uv: differs from the first part's (slab 0 indices)");
  EXPECT_EQ(load_error([&](auto& parts) {
              const int uv[2] = {0, 2};
              for (auto& part : parts) part.spec.attribute("lightslab:vq.block.uv", v2i, uv);
            }),
            who() + "lightslab:vq.block.uv: (0, 2) must be at least (1, 1)");
  EXPECT_EQ(load_error([&](auto& parts) {
              const int st[2] = {1024, 512};
              for (auto& part : parts) part.spec.attribute("lightslab:vq.block.st", v2i, st);
            }),
            who() + "lightslab:vq.block.*: blocks of (2, 2, 1024, 512) samples: more than 2^20 samples a block");
  EXPECT_EQ(load_error([](auto& parts) {
              for (auto& part : parts) part.spec.attribute("lightslab:vq.index_bits", 12);
            }),
            who() + "lightslab:vq.index_bits: 12 (must be 8, 16 or 32)");
  EXPECT_EQ(load_error([](auto& parts) { parts[2].spec.attribute("lightslab:vq.index_bits", 32); }),
            who() + "slab 1 indices: lightslab:vq.index_bits: differs from the first part's (slab 0 indices)");
}

TEST_F(VqCorrupt, ChannelsAndPixelTypesAreChecked) {
  EXPECT_EQ(load_error([](auto& parts) { parts[2].spec.channelnames[0] = "idx"; }),
            who() + "slab 1 indices: channels: 'index' is missing (the file has idx); an index part needs channel index");
  EXPECT_EQ(load_error([](auto& parts) {
              ExrPart& ix = parts[0];
              std::vector<float> f(ix.pixels.size() / 4);
              const auto* u = reinterpret_cast<const std::uint32_t*>(ix.pixels.data());
              for (std::size_t i = 0; i < f.size(); ++i) f[i] = static_cast<float>(u[i]);
              std::memcpy(ix.pixels.data(), f.data(), ix.pixels.size());
              ix.type = OIIO::TypeDesc::FLOAT;
              ix.spec.set_format(OIIO::TypeDesc::FLOAT);
            }),
            who() + "slab 0 indices: channel index: pixel type float does not match a VQ index (needs uint)");
  EXPECT_THAT(load_error([](auto& parts) {
                ExrPart& cb = parts[3];
                const int j = channel_index(cb.spec, "dir.y");
                cb.spec.channelnames[static_cast<std::size_t>(j)] = "dir.w";
              }),
              HasSubstr(who() + "slab 1 codebook: channels: 'dir.y' is missing"));
  EXPECT_THAT(load_error([](auto& parts) {
                ExrPart& cb = parts[1];
                std::vector<float> f(cb.pixels.size() / 2);
                const auto* h = reinterpret_cast<const std::uint16_t*>(cb.pixels.data());
                for (std::size_t i = 0; i < f.size(); ++i) f[i] = ls::half_bits_to_float(h[i]);
                cb.pixels.resize(f.size() * 4);
                std::memcpy(cb.pixels.data(), f.data(), cb.pixels.size());
                cb.type = OIIO::TypeDesc::FLOAT;
                cb.spec.set_format(OIIO::TypeDesc::FLOAT);
              }),
              AllOf(HasSubstr(who() + "slab 0 codebook: channel "),
                    HasSubstr(": pixel type float does not match lightslab:precision f16 (needs half)")));
}

TEST_F(VqCorrupt, NonFiniteCodebookValuesAreRefused) {
  EXPECT_EQ(load_error([](auto& parts) {
              ExrPart& cb = parts[3];  // 5 x 16, 4 half channels
              const int j = channel_index(cb.spec, "dir.z");
              reinterpret_cast<std::uint16_t*>(cb.pixels.data())[(1 * 5 + 2) * 4 + j] = 0x7c00;  // +inf
            }),
            who() + "slab 1 codebook: codeword 2, sample 1 (parity table 1), channel dir.z: NaN or infinity in half data");
}

TEST_F(VqCorrupt, PartsMustBeCompleteInOrderAndAgree) {
  EXPECT_EQ(load_error([](auto& parts) { parts.pop_back(); }),
            who() + "lightslab:slabs says 2 slabs (4 parts: an index part and a codebook part each) but the file has "
                    "only 3 parts (subimages)");
  EXPECT_EQ(load_error([](auto& parts) {
              for (auto& part : parts) part.spec.attribute("lightslab:slabs", 1);
            }),
            who() + "lightslab:slabs says 1 slabs (2 parts: an index part and a codebook part each) but the file has "
                    "more parts");
  EXPECT_EQ(load_error([](auto& parts) { std::swap(parts[2], parts[3]); }),
            who() + "slab 1 indices: part name 'slab1.codebook' where 'slab1.indices' belongs (a VQ file holds each "
                    "slab's index part, then its codebook part)");
  EXPECT_EQ(load_error([](auto& parts) { parts[3].spec.attribute("lightslab:slab", 0); }),
            who() + "slab 1 codebook: lightslab:slab: 0 in part 3");
  EXPECT_EQ(load_error([](auto& parts) { parts[1].spec.attribute("lightslab:st.z", 2.5f); }),
            who() + "slab 0 codebook: lightslab:frame.*, lightslab:st.*, lightslab:uv.*: differ from the slab's index "
                    "part");
  EXPECT_EQ(load_error([](auto& parts) { parts[1].spec.attribute("lightslab:object", "y"); }),
            who() + "slab 0 codebook: lightslab:object: differs from the first part's (slab 0 indices)");
  EXPECT_EQ(load_error([](auto& parts) { parts[2].spec.attribute("lightslab:storage", "dense"); }),
            who() + "slab 1 indices: lightslab:storage: differs from the first part's (slab 0 indices)");
  EXPECT_EQ(load_error([](auto& parts) {
              for (auto& part : parts) part.spec.attribute("lightslab:storage", "pq");
            }),
            who() + "lightslab:storage: unknown storage 'pq' (expected dense or vq)");
  EXPECT_EQ(load_error([](auto& parts) {
              for (auto& part : parts) part.spec.attribute("lightslab:parts", 2);
            }),
            who() + "lightslab:parts: part 0 of 2: a VQ field file holds a whole field (part 0 of 1)");
  EXPECT_THAT(load_error([](auto& parts) {
                for (auto& part : parts) part.spec.full_width += 1;
              }),
              HasSubstr(who() + "slab 0 indices: display window 38 x 16 at (0, 0) differs from the largest image of "
                                "the parts (index atlases and codebooks), 37 x 16 at (0, 0)"));
}

TEST_F(VqCorrupt, TruncatedFilesAreRefused) {
  const std::vector<char> all = bytes_of(good_);
  for (const std::size_t n : {all.size() / 2, all.size() - 10, std::size_t{100}}) {
    {
      std::ofstream out(bad_, std::ios::binary | std::ios::trunc);
      out.write(all.data(), static_cast<std::streamsize>(n));
    }
    EXPECT_THAT(error_of([&] { (void)ls::load_vq_field<S>(bad_); }), HasSubstr(who())) << n << " bytes";
  }
}

// ---- zstd index parts ---------------------------------------------------------------------------

class VqZstdCorrupt : public VqCorrupt {
 protected:
  void SetUp() override {
    VqCorrupt::SetUp();
    zstd_ = dir_ / "zstd.exr";
    ls::save_vq_field(zstd_, slabs_, ls::FieldInfo{.object = "x"}, {.index_coding = ls::VqIndexCoding::zstd_planes});
  }
  /// The error of loading `bad_` after rewriting the zstd file through `mutate`.
  std::string zstd_error(const std::function<void(std::vector<ExrPart>&)>& mutate) {
    rewrite(zstd_, bad_, mutate);
    return error_of([&] { (void)ls::load_vq_field<S>(bad_); });
  }
  /// Replaces part 0's stream by `bytes` (padded with `pad` bytes of value `pad_value`), as the
  /// writer lays it out, with every part's display window grown or shrunk to match.
  static void set_stream(std::vector<ExrPart>& parts, const std::vector<std::byte>& bytes, std::size_t pad = 0,
                         std::uint8_t pad_value = 0) {
    ExrPart& p = parts[0];
    const glm::ivec2 e = ls::vq_stream_extent(bytes.size());
    p.spec.width = e.x;
    p.spec.height = e.y;
    p.spec.tile_width = e.x;
    p.spec.tile_height = std::min(e.y, 16);
    p.spec.attribute("lightslab:vq.index_stream_bytes", static_cast<int>(bytes.size()));
    p.pixels.assign(static_cast<std::size_t>(e.x) * static_cast<std::size_t>(e.y) * 4u, 0);
    std::memcpy(p.pixels.data(), bytes.data(), bytes.size());
    for (std::size_t i = 0; i < pad; ++i) p.pixels[bytes.size() + i] = pad_value;
    int w = 0, h = 0;
    for (const ExrPart& q : parts) {
      w = std::max(w, q.spec.width);
      h = std::max(h, q.spec.height);
    }
    for (ExrPart& q : parts) {
      q.spec.full_width = w;
      q.spec.full_height = h;
    }
  }
  std::vector<std::uint16_t> indices0() const {
    const auto i = slabs_[0].storage().indices();
    return {i.begin(), i.end()};
  }
  fs::path zstd_;
};

TEST_F(VqZstdCorrupt, TheLayoutIsAsDocumented) {
  const std::vector<ExrPart> parts = ls::test::read_exr(zstd_);
  ASSERT_EQ(parts.size(), 4u);
  for (const std::size_t k : {0u, 1u}) {
    const ExrPart& p = parts[2 * k];
    EXPECT_EQ(p.spec.get_string_attribute("lightslab:vq.index_coding"), "zstd-planes");
    EXPECT_EQ(p.spec.get_string_attribute("compression"), "none");
    ASSERT_EQ(p.spec.nchannels, 1);
    EXPECT_EQ(p.spec.channelnames[0], "zstd");
    EXPECT_EQ(p.type, OIIO::TypeDesc::UINT);
    const int n = p.spec.get_int_attribute("lightslab:vq.index_stream_bytes");
    const glm::ivec2 e = ls::vq_stream_extent(static_cast<std::uint64_t>(n));
    EXPECT_EQ(p.spec.width, e.x);
    EXPECT_EQ(p.spec.height, e.y);
    // The pixels' bytes are the stream (little-endian words), then zeros: decoded independently.
    const auto idx = slabs_[k].storage().indices();
    const std::vector<std::byte> want = ls::encode_indices(idx, {.level = 12, .byte_planes = true});
    ASSERT_EQ(static_cast<std::size_t>(n), want.size());
    ASSERT_TRUE(std::endian::native == std::endian::little);
    EXPECT_EQ(std::memcmp(p.pixels.data(), want.data(), want.size()), 0);
    for (std::size_t b = want.size(); b < p.pixels.size(); ++b) EXPECT_EQ(p.pixels[b], 0u) << b;
    std::vector<std::uint16_t> got(idx.size());
    ls::decode_indices(std::span<const std::byte>(want), std::span(got), "test");
    EXPECT_TRUE(std::equal(got.begin(), got.end(), idx.begin(), idx.end()));
  }
}

TEST_F(VqZstdCorrupt, DamagedStreamsAreRefused) {
  const std::string at = who() + "slab 0 indices: ";
  const std::vector<std::uint16_t> idx = indices0();
  const std::vector<std::byte> good = ls::encode_indices(std::span<const std::uint16_t>(idx));
  EXPECT_NO_THROW(rewrite(zstd_, bad_, [&](auto& parts) { set_stream(parts, good); }));
  EXPECT_NO_THROW((void)ls::load_vq_field<S>(bad_));
  // not zstd at all
  EXPECT_EQ(zstd_error([&](auto& parts) { set_stream(parts, std::vector<std::byte>(13, std::byte{0xab})); }),
            at + "not a zstd frame");
  // a frame of another size
  const std::vector<std::uint16_t> ten(10, 1);
  EXPECT_EQ(zstd_error([&](auto& parts) { set_stream(parts, ls::encode_indices(std::span<const std::uint16_t>(ten))); }),
            at + "the zstd frame holds 20 bytes, not the " + std::to_string(2 * idx.size()) + " of " +
                std::to_string(idx.size()) + " 16-bit indices");
  // trailing bytes after the frame
  std::vector<std::byte> longer = good;
  longer.insert(longer.end(), 3, std::byte{7});
  EXPECT_EQ(zstd_error([&](auto& parts) { set_stream(parts, longer); }), at + "3 bytes after the zstd frame (the stream is one frame)");
  // the frame cut short
  std::vector<std::byte> shorter(good.begin(), good.end() - 5);
  EXPECT_THAT(zstd_error([&](auto& parts) { set_stream(parts, shorter); }), HasSubstr(at + "zstd: "));
  // a byte changed inside the frame: the checksum (or the decoder) catches it
  for (const std::size_t where : {good.size() / 2, good.size() - 2}) {
    std::vector<std::byte> flipped = good;
    flipped[where] ^= std::byte{0x5a};
    EXPECT_THAT(zstd_error([&](auto& parts) { set_stream(parts, flipped); }), HasSubstr(at + "zstd: ")) << where;
  }
  // nonzero padding after the stream
  if (good.size() % 4 != 0) {
    EXPECT_EQ(zstd_error([&](auto& parts) { set_stream(parts, good, 1, 9); }),
              at + "nonzero padding after the " + std::to_string(good.size()) +
                  " bytes of the zstd stream (lightslab:vq.index_stream_bytes)");
  }
  // a well-formed stream with an index at K
  std::vector<std::uint16_t> wrong = idx;
  ASSERT_EQ(slabs_[0].storage().block_extents(), (ls::Extents<4>{4, 1, 2, 3}));
  wrong[1 + 4 * (0 + 1 * (1 + 2 * 0))] = 37;  // block (1, 0, 1, 0), dimension 0 fastest
  EXPECT_EQ(zstd_error([&](auto& parts) { set_stream(parts, ls::encode_indices(std::span<const std::uint16_t>(wrong))); }),
            at + "block (u,v,s,t) = (1, 0, 1, 0) has codeword index 37, but lightslab:vq.codebook_size is 37");
}

TEST_F(VqZstdCorrupt, TheCodingAttributesAreChecked) {
  const std::string at = who() + "slab 0 indices: ";
  EXPECT_EQ(zstd_error([](auto& parts) { parts[0].spec.attribute("lightslab:vq.index_coding", "lz4"); }),
            at + "lightslab:vq.index_coding: unknown index coding 'lz4' (expected atlas, zstd or zstd-planes)");
  EXPECT_EQ(zstd_error([](auto& parts) { parts[0].spec.erase_attribute("lightslab:vq.index_stream_bytes"); }),
            at + "lightslab:vq.index_stream_bytes: missing");
  EXPECT_EQ(zstd_error([](auto& parts) { parts[0].spec.attribute("lightslab:vq.index_stream_bytes", 0); }),
            at + "lightslab:vq.index_stream_bytes: 0 (must be at least 1)");
  EXPECT_THAT(zstd_error([](auto& parts) {
                const int n = parts[0].spec.get_int_attribute("lightslab:vq.index_stream_bytes");
                parts[0].spec.attribute("lightslab:vq.index_stream_bytes", n + 4);
              }),
              HasSubstr(at + "data window "));
  // the plain-bytes stream read as byte planes (the coding attribute is what says how)
  EXPECT_THAT(zstd_error([](auto& parts) { parts[0].spec.attribute("lightslab:vq.index_coding", "zstd"); }),
              AnyOf(HasSubstr("has codeword index"), HasSubstr(at)));
  // an atlas part must not claim a stream, and a stream part is not an atlas
  EXPECT_EQ(load_error([](auto& parts) { parts[0].spec.attribute("lightslab:vq.index_stream_bytes", 12); }),
            who() + "slab 0 indices: lightslab:vq.index_stream_bytes: set, but the index coding is atlas (no stream)");
  EXPECT_THAT(zstd_error([](auto& parts) { parts[0].spec.attribute("lightslab:vq.index_coding", "atlas"); }),
              HasSubstr(at + "lightslab:vq.index_stream_bytes: set, but the index coding is atlas"));
  EXPECT_THAT(zstd_error([](auto& parts) { parts[0].spec.channelnames[0] = "index"; }),
              HasSubstr(at + "channels: 'zstd' is missing"));
}

TEST_F(VqCorrupt, DenseAndVqFilesAreToldApart) {
  // A VQ file given to the dense readers...
  EXPECT_EQ(error_of([&] { (void)ls::load_field<S>(good_); }),
            "lightslab::load_field: " + good_.string() +
                ": lightslab:storage: the file holds a vector-quantized (VQ) field, not a dense one; load it with "
                "load_vq_field (lightslab/io/vq_file.hpp)");
  const std::vector<fs::path> parts{good_};
  EXPECT_THAT(error_of([&] { ls::merge_field_parts(parts, dir_ / "merged.exr"); }),
              AllOf(HasSubstr("lightslab::merge_field_parts: " + good_.string()), HasSubstr("load_vq_field")));
  EXPECT_FALSE(fs::exists(dir_ / "merged.exr"));
  // ...and a dense file to load_vq_field.
  ls::LightField<S, ls::TwoPlane> dense(slabs_[0].param());
  const fs::path plain = dir_ / "dense.exr";
  ls::save_field(plain, dense);
  EXPECT_EQ(error_of([&] { (void)ls::load_vq_field<S>(plain); }),
            "lightslab::load_vq_field: " + plain.string() +
                ": lightslab:storage: the file holds a dense field, not a vector-quantized (VQ) one; load it with "
                "load_field");
  // The wrong sample type.
  EXPECT_THAT(error_of([&] { (void)ls::load_vq_field<ls::Rgb<ls::Half>>(good_); }),
              HasSubstr(good_.string() + ": lightslab:code: the file holds covered_direction3 samples, not the "
                                         "requested rgb"));
}

// ---- writing -----------------------------------------------------------------------------------

TEST_F(VqFile, WritingIntoAMissingFolderThrowsAndLeavesNothing) {
  Rng rng("vq-file-missing-folder");
  const auto slabs = random_vq_slabs<ls::Rgb<ls::Half>>(rng);
  const fs::path path = dir_ / "no" / "such" / "f.exr";
  EXPECT_THAT(error_of([&] { ls::save_vq_field(path, slabs); }),
              AllOf(HasSubstr("lightslab::save_vq_field: " + path.string() + ": cannot create")));
  EXPECT_FALSE(fs::exists(dir_ / "no"));
  EXPECT_TRUE(files().empty());
}

TEST_F(VqFile, AFailedWriteKeepsTheOldFile) {
  using S = ls::Covered<ls::Direction3<ls::Half>>;
  Rng rng("vq-file-atomic");
  const std::vector<VqField<S>> slabs = random_vq_slabs<S>(rng);
  const fs::path path = dir_ / "f.exr";
  ls::save_vq_field(path, slabs);
  const std::vector<char> before = bytes_of(path);

  // An infinity in slab 1's codebook is found while writing, after slab 0 went to the temporary file.
  std::vector<VqField<S>> inf = slabs;
  auto ch = std::bit_cast<std::array<ls::Half, 4>>(inf[1].storage().table(2)[3]);
  ch[1] = ls::Half::from_bits(0xfc00);  // -inf in dir.y
  inf[1].storage().table(2)[3] = std::bit_cast<S>(ch);
  EXPECT_EQ(error_of([&] { ls::save_vq_field(path, inf); }),
            "lightslab::save_vq_field: " + path.string() +
                ": slab 1 codebook: codeword 3, sample 2 (parity table 2), channel dir.y: NaN or infinity in half data "
                "(a field file holds finite values only)");
  EXPECT_EQ(bytes_of(path), before);
  EXPECT_EQ(files(), std::vector<std::string>{"f.exr"});

  // Refused before writing.
  EXPECT_EQ(error_of([&] { ls::save_vq_field(path, slabs, ls::FieldInfo{.part = {1, 2}}); }),
            "lightslab::save_vq_field: " + path.string() +
                ": FieldInfo::part: part 1 of 2: a VQ field file holds a whole field (part 0 of 1)");
  EXPECT_THAT(error_of([&] { ls::save_vq_field(path, slabs, ls::FieldInfo{.extra = {{"", "v"}}}); }),
              HasSubstr(path.string() + ": FieldInfo::extra: key ''"));
  EXPECT_EQ(error_of([&] { ls::save_vq_field(path, std::span<const VqField<S>>()); }),
            "lightslab::save_vq_field: " + path.string() + ": no slabs to save");
  EXPECT_EQ(bytes_of(path), before);

  // The destination is a folder: renaming fails, the folder stays, the temporary goes.
  const fs::path folder = dir_ / "folder.exr";
  fs::create_directory(folder);
  EXPECT_THAT(error_of([&] { ls::save_vq_field(folder, slabs); }),
              AllOf(HasSubstr("lightslab::save_vq_field: " + folder.string()), HasSubstr("cannot rename")));
  EXPECT_TRUE(fs::is_directory(folder));
  EXPECT_EQ(files(), (std::vector<std::string>{"f.exr", "folder.exr"}));

  // A read-only folder (permissions bind only those who are not root).
  if (::geteuid() != 0) {
    fs::permissions(dir_, fs::perms::owner_write | fs::perms::group_write | fs::perms::others_write,
                    fs::perm_options::remove);
    EXPECT_THAT(error_of([&] { ls::save_vq_field(path, slabs); }),
                AllOf(HasSubstr("lightslab::save_vq_field: " + path.string()), HasSubstr("cannot create")));
    fs::permissions(dir_, fs::perms::owner_write, fs::perm_options::add);
    EXPECT_EQ(bytes_of(path), before);
    EXPECT_EQ(files(), (std::vector<std::string>{"f.exr", "folder.exr"}));
  }
}

}  // namespace
