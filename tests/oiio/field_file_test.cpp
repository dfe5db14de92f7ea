// SPDX-License-Identifier: MIT
// Light-field files: bit-exact round trips of every code and scalar, the atlas layout read back
// with OpenImageIO directly (an independent reader), FieldInfo and headers, part files and their
// merge (byte-identical to one save), refusal of corrupted and mismatched files with messages
// naming the file and the field, and atomic writes.
#include <lightslab/io/field_file.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include <csignal>

#include <sys/resource.h>

#include <lightslab/io/image.hpp>

#include "support/exr_parts.hpp"
#include "support/random.hpp"
#include "support/slab.hpp"

namespace fs = std::filesystem;
namespace ls = lightslab;
using ::testing::AllOf;
using ::testing::HasSubstr;
using lightslab::test::channel_index;
using lightslab::test::ExrPart;
using lightslab::test::rewrite;

namespace {

template <class S>
using Field = ls::LightField<S, ls::TwoPlane, ls::Cpu<>>;

// ---- random raw samples -----------------------------------------------------------------------

template <class T>
T random_scalar(ls::test::Rng& rng) {
  if constexpr (std::is_same_v<T, float>) {
    switch (rng.integer(0, 7)) {
      case 0: return -0.0f;
      case 1: return 1e-40f;  // subnormal
      case 2: return std::numeric_limits<float>::max();
      default: return rng.uniformf(-1000.0f, 1000.0f);
    }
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
S random_sample(ls::test::Rng& rng) {
  using T = typename ls::sample_traits<S>::scalar_type;
  std::array<T, ls::sample_traits<S>::channels> a;
  for (T& v : a) v = random_scalar<T>(rng);
  return std::bit_cast<S>(a);
}

template <class S>
Field<S> random_field(const ls::TwoPlane& p, ls::test::Rng& rng) {
  Field<S> f(p);
  for (std::size_t i = 0; i < f.size(); ++i) f.storage().data()[i] = random_sample<S>(rng);
  return f;
}

template <class S>
bool same_bytes(const Field<S>& a, const Field<S>& b) {
  return a.param() == b.param() && a.size_bytes() == b.size_bytes() &&
         std::memcmp(a.storage().data(), b.storage().data(), a.size_bytes()) == 0;
}

/// Slabs with different frames, non-square grids and resolution-1 dimensions.
std::vector<ls::TwoPlane> file_slabs(ls::test::Rng& rng) {
  std::vector<ls::TwoPlane> s;
  s.emplace_back(ls::PlaneRect{3.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {3, 4}},
                 ls::PlaneRect{0.0f, {-0.5f, -2.0f}, {0.5f, 2.0f}, {5, 2}});
  s.emplace_back(ls::test::random_frame(rng, {10.0, -3.0, 2.5}), ls::PlaneRect{0.0f, {0.0f, 0.0f}, {2.0f, 1.0f}, {1, 2}},
                 ls::PlaneRect{-1.5f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 1}});
  s.emplace_back(ls::test::random_frame(rng, {0.0, 1.0, 0.0}), ls::PlaneRect{-1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {2, 3}},
                 ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {16, 12}});
  return s;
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

// ---- rewriting an EXR with OpenImageIO directly (support/exr_parts.hpp) ------------------------

/// Removes channel j of a part (its name and its values).
void drop_channel(ExrPart& part, int j) {
  const int n = part.spec.nchannels;
  const std::size_t sz = part.type.size();
  std::vector<unsigned char> px;
  for (std::size_t i = 0; i < part.pixels.size(); i += n * sz)
    for (int c = 0; c < n; ++c)
      if (c != j) px.insert(px.end(), part.pixels.begin() + static_cast<std::ptrdiff_t>(i + c * sz),
                            part.pixels.begin() + static_cast<std::ptrdiff_t>(i + (c + 1) * sz));
  part.pixels = std::move(px);
  part.spec.channelnames.erase(part.spec.channelnames.begin() + j);
  part.spec.nchannels = n - 1;
  part.spec.alpha_channel = -1;
}

class FieldFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("lightslab-field-file-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::vector<std::string> files() const {
    std::vector<std::string> f;
    for (const auto& e : fs::directory_iterator(dir_)) f.push_back(e.path().filename().string());
    std::sort(f.begin(), f.end());
    return f;
  }
  fs::path dir_;
};

template <class S>
class FieldFileTyped : public FieldFile {};

using Samples = ::testing::Types<
    ls::Rgb<float>, ls::Rgb<ls::Half>, ls::Rgb<ls::Unorm8>, ls::Rgb<ls::Unorm16>, ls::Covered<ls::Rgb<ls::Half>>,
    ls::TexCoord2<float>, ls::TexCoord2<ls::Unorm16>, ls::Covered<ls::TexCoord2<ls::Unorm8>>, ls::Direction3<ls::Half>,
    ls::Direction3<ls::Unorm8>, ls::Covered<ls::Direction3<ls::Unorm16>>, ls::Covered<ls::Direction3<float>>,
    ls::Ray4<ls::Unorm8>, ls::Ray4<float>, ls::Covered<ls::Ray4<ls::Half>>, ls::Covered<ls::Ray4<ls::Unorm16>>,
    ls::Reflection<ls::Half>, ls::Covered<ls::Reflection<ls::Unorm8>>, ls::Covered<ls::Reflection<float>>,
    ls::Surface<float>, ls::Covered<ls::Surface<ls::Half>>>;
TYPED_TEST_SUITE(FieldFileTyped, Samples);

// ---- round trips ------------------------------------------------------------------------------

TYPED_TEST(FieldFileTyped, RoundTripIsBitExactOverSeveralSlabs) {
  using S = TypeParam;
  SCOPED_TRACE(ls::test::seed_trace());
  ls::test::Rng rng(std::string("field-file-round-trip-") + typeid(S).name());
  std::vector<Field<S>> slabs;
  for (const ls::TwoPlane& p : file_slabs(rng)) slabs.push_back(random_field<S>(p, rng));
  const fs::path path = this->dir_ / "field.exr";
  ls::save_field(path, slabs);
  EXPECT_EQ(this->files(), std::vector<std::string>{"field.exr"}) << "no temporary file may remain";

  const ls::FieldHeader h = ls::read_field_header(path);
  EXPECT_TRUE(ls::holds_sample_type<S>(h));
  EXPECT_EQ(h.version, 1);
  ASSERT_EQ(h.slabs.size(), slabs.size());
  for (std::size_t k = 0; k < slabs.size(); ++k) EXPECT_TRUE(h.slabs[k] == slabs[k].param()) << k;
  EXPECT_EQ(h.info, ls::FieldInfo{});
  EXPECT_TRUE(ls::visit_field_type(h, []<class V>(std::type_identity<V>) { return std::is_same_v<V, S>; }));

  const ls::FieldFile<S> back = ls::load_field<S>(path);
  ASSERT_EQ(back.slabs.size(), slabs.size());
  for (std::size_t k = 0; k < slabs.size(); ++k) EXPECT_TRUE(same_bytes(back.slabs[k], slabs[k])) << "slab " << k;
  EXPECT_EQ(back.info, ls::FieldInfo{});

  // Saving what was loaded gives the same bytes.
  const fs::path again = this->dir_ / "again.exr";
  ls::save_field(again, back);
  EXPECT_EQ(bytes_of(again), bytes_of(path));
}

TYPED_TEST(FieldFileTyped, TwoPartsMergeToTheBytesOfOneSave) {
  using S = TypeParam;
  SCOPED_TRACE(ls::test::seed_trace());
  ls::test::Rng rng(std::string("field-file-parts-") + typeid(S).name());
  std::vector<Field<S>> slabs;
  for (const ls::TwoPlane& p : file_slabs(rng)) slabs.push_back(random_field<S>(p, rng));
  const fs::path whole = this->dir_ / "whole.exr";
  ls::save_field(whole, slabs);
  std::vector<fs::path> parts;
  for (std::uint32_t i = 0; i < 2; ++i) {
    parts.push_back(this->dir_ / ("part" + std::to_string(i) + ".exr"));
    ls::save_field(parts.back(), slabs, ls::FieldInfo{.part = {i, 2}});
  }
  const fs::path merged = this->dir_ / "merged.exr";
  ls::merge_field_parts(parts, merged);
  EXPECT_EQ(bytes_of(merged), bytes_of(whole));
}

// ---- the layout, read back without the library --------------------------------------------------

TEST_F(FieldFile, AtlasLayoutChannelsAndPixelTypesAsDocumented) {
  const ls::TwoPlane p(ls::PlaneRect{2.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {3, 2}},
                       ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {4, 3}});
  Field<ls::Rgb<float>> rgb(p);
  Field<ls::Covered<ls::Direction3<ls::Unorm8>>> dir(p);
  for (std::uint32_t t = 0; t < 2; ++t)
    for (std::uint32_t s = 0; s < 3; ++s)
      for (std::uint32_t v = 0; v < 3; ++v)
        for (std::uint32_t u = 0; u < 4; ++u) {
          const float id = static_cast<float>(u + 10 * v + 100 * s + 1000 * t);
          rgb.set({u, v, s, t}, {id, id + 0.5f, -id});
          const auto c = [](std::uint32_t x) { return ls::Unorm8::from_code(static_cast<std::uint8_t>(x)); };
          dir.set({u, v, s, t}, {{c(u), c(v), c(s)}, c(t + 7)});
        }
  const fs::path prgb = dir_ / "rgb.exr", pdir = dir_ / "dir.exr";
  ls::save_field(prgb, rgb);
  ls::save_field(pdir, dir);

  auto in = OIIO::ImageInput::open(prgb.string());
  ASSERT_TRUE(in);
  OIIO::ImageSpec spec = in->spec();
  EXPECT_EQ(spec.width, 12);
  EXPECT_EQ(spec.height, 6);
  EXPECT_EQ(spec.format, OIIO::TypeDesc::FLOAT);
  EXPECT_EQ(spec.tile_width, 64) << "(u,v) images below 8x8 share 64x64 tiles";
  EXPECT_EQ(spec.get_int_attribute("lightslab:version"), 1);
  EXPECT_EQ(spec.get_string_attribute("lightslab:code"), "rgb");
  EXPECT_EQ(spec.get_string_attribute("lightslab:precision"), "f32");
  EXPECT_EQ(spec.get_string_attribute("lightslab:parameterization"), "two_plane");
  const int R = channel_index(spec, "R"), G = channel_index(spec, "G"), B = channel_index(spec, "B");
  ASSERT_TRUE(R >= 0 && G >= 0 && B >= 0 && spec.nchannels == 3);
  std::vector<float> px(12 * 6 * 3);
  ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, px.data()));
  in->close();
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 12; ++x) {
      const int r = 5 - y;  // rows from the bottom
      const float id = static_cast<float>(x % 4 + 10 * (r % 3) + 100 * (x / 4) + 1000 * (r / 3));
      const float* q = &px[static_cast<std::size_t>(y * 12 + x) * 3];
      EXPECT_EQ(q[R], id) << x << "," << y;
      EXPECT_EQ(q[G], id + 0.5f);
      EXPECT_EQ(q[B], -id);
    }

  in = OIIO::ImageInput::open(pdir.string());
  ASSERT_TRUE(in);
  spec = in->spec();
  EXPECT_EQ(spec.format, OIIO::TypeDesc::UINT) << "unorm codes are stored as UINT";
  EXPECT_EQ(spec.get_string_attribute("lightslab:code"), "covered_direction3");
  EXPECT_EQ(spec.get_string_attribute("lightslab:precision"), "unorm8");
  const int ch[4] = {channel_index(spec, "dir.x"), channel_index(spec, "dir.y"), channel_index(spec, "dir.z"),
                     channel_index(spec, "A")};
  ASSERT_TRUE(ch[0] >= 0 && ch[1] >= 0 && ch[2] >= 0 && ch[3] >= 0 && spec.nchannels == 4);
  std::vector<std::uint32_t> codes(12 * 6 * 4);
  ASSERT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT, codes.data()));
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 12; ++x) {
      const int r = 5 - y;
      const std::uint32_t* q = &codes[static_cast<std::size_t>(y * 12 + x) * 4];
      EXPECT_EQ(q[ch[0]], static_cast<std::uint32_t>(x % 4));
      EXPECT_EQ(q[ch[1]], static_cast<std::uint32_t>(r % 3));
      EXPECT_EQ(q[ch[2]], static_cast<std::uint32_t>(x / 4));
      EXPECT_EQ(q[ch[3]], static_cast<std::uint32_t>(r / 3 + 7));
    }
}

TEST_F(FieldFile, TilesAreTheUvImagesWhenLargeEnough) {
  const ls::TwoPlane p(ls::PlaneRect{2.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {2, 3}},
                       ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {16, 12}});
  const fs::path path = dir_ / "f.exr";
  ls::save_field(path, Field<ls::TexCoord2<ls::Half>>(p));
  auto in = OIIO::ImageInput::open(path.string());
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().tile_width, 16);
  EXPECT_EQ(in->spec().tile_height, 12);
  EXPECT_EQ(in->spec().format, OIIO::TypeDesc::HALF);
  EXPECT_GE(channel_index(in->spec(), "tex.u"), 0);
  EXPECT_GE(channel_index(in->spec(), "tex.v"), 0);
}

// ---- FieldInfo and headers ----------------------------------------------------------------------

TEST_F(FieldFile, InfoRoundTripsAndTheHeaderReadsWithoutTheSampleType) {
  ls::test::Rng rng("field-file-info");
  const std::vector<ls::TwoPlane> params = file_slabs(rng);
  std::vector<Field<ls::Covered<ls::Ray4<ls::Half>>>> slabs;
  for (const auto& p : params) slabs.push_back(random_field<ls::Covered<ls::Ray4<ls::Half>>>(p, rng));
  ls::FieldInfo info;
  info.object = "glass bunny (Stanford)";
  info.ior = {1.49f, 1.5f, 1.51f};
  info.mirror = true;
  info.max_bounces = 12;
  info.extra = {{"rays", "123456789"}, {"bake ms", "3.25"}, {"key:with:colons", "v"},
                {"unicode \xc3\xbc", "v\xc3\xa4lue"}, {"x", " "}};
  const fs::path path = dir_ / "info.exr";
  ls::save_field(path, slabs, info);

  const ls::FieldHeader h = ls::read_field_header(path);
  EXPECT_EQ(h.code, ls::SampleCode::ray4);
  EXPECT_TRUE(h.covered);
  EXPECT_EQ(h.precision, ls::Precision::f16);
  EXPECT_EQ(ls::code_name(h.code, h.covered), "covered_ray4");
  EXPECT_EQ(ls::precision_name(h.precision), "f16");
  EXPECT_EQ(h.info, info);
  ASSERT_EQ(h.slabs.size(), params.size());
  for (std::size_t k = 0; k < params.size(); ++k) EXPECT_TRUE(h.slabs[k] == params[k]);
  EXPECT_EQ(h.samples(), 3u * 4 * 5 * 2 + 1u * 2 * 4 * 1 + 2u * 3 * 16 * 12);
  EXPECT_EQ(ls::field_channel_names(h.code, h.covered),
            (std::vector<std::string>{"ray.u", "ray.v", "ray.s", "ray.t", "A"}));
  const std::string picked = ls::visit_field_type(h, []<class S>(std::type_identity<S>) {
    return std::is_same_v<S, ls::Covered<ls::Ray4<ls::Half>>> ? std::string("right") : std::string("wrong");
  });
  EXPECT_EQ(picked, "right");
  const auto back = ls::load_field<ls::Covered<ls::Ray4<ls::Half>>>(path);
  EXPECT_EQ(back.info, info);
}

// ---- parts ---------------------------------------------------------------------------------------

class FieldParts : public FieldFile {
 protected:
  using S = ls::Covered<ls::Rgb<ls::Half>>;
  void SetUp() override {
    FieldFile::SetUp();
    ls::test::Rng rng("field-file-parts");
    // Different nt (3 and 5) and frames; the rows of part i follow each slab's own nt.
    slabs_.push_back(random_field<S>(ls::TwoPlane(ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {2, 3}},
                                                  ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {3, 4}}),
                                     rng));
    slabs_.push_back(random_field<S>(ls::TwoPlane(ls::test::random_frame(rng, {1.0, 2.0, 3.0}),
                                                  ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {1, 5}},
                                                  ls::PlaneRect{2.0f, {-2.0f, -1.0f}, {2.0f, 1.0f}, {9, 8}}),
                                     rng));
    info_.object = "sphere";
    info_.extra["stat"] = "42";
  }
  std::vector<fs::path> save_parts(std::uint32_t n, const std::string& stem = "part") {
    std::vector<fs::path> parts;
    for (std::uint32_t i = 0; i < n; ++i) {
      ls::FieldInfo info = info_;
      info.part = {i, n};
      parts.push_back(dir_ / (stem + std::to_string(i) + ".exr"));
      ls::save_field(parts.back(), slabs_, info);
    }
    return parts;
  }
  fs::path save_whole() {
    const fs::path p = dir_ / "whole.exr";
    ls::save_field(p, slabs_, info_);
    return p;
  }
  std::vector<Field<S>> slabs_;
  ls::FieldInfo info_;
};

TEST_F(FieldParts, OnePartIsTheWholeField) {
  const fs::path whole = save_whole();
  const std::vector<fs::path> parts = save_parts(1);
  EXPECT_EQ(bytes_of(parts[0]), bytes_of(whole)) << "saving is deterministic, and part 0 of 1 is the whole field";
  const fs::path merged = dir_ / "merged.exr";
  ls::merge_field_parts(parts, merged);
  EXPECT_EQ(bytes_of(merged), bytes_of(whole));
}

TEST_F(FieldParts, ThreePartsInAnyOrderMergeToTheBytesOfOneSave) {
  const fs::path whole = save_whole();
  std::vector<fs::path> parts = save_parts(3);
  std::swap(parts[0], parts[2]);
  const fs::path merged = dir_ / "merged.exr";
  ls::merge_field_parts(parts, merged);
  EXPECT_EQ(bytes_of(merged), bytes_of(whole));

  const ls::FieldFile<S> typed = ls::merge_field_parts<S>(parts);
  ASSERT_EQ(typed.slabs.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) EXPECT_TRUE(same_bytes(typed.slabs[k], slabs_[k])) << k;
  EXPECT_EQ(typed.info, info_);
}

TEST_F(FieldParts, APartHoldsItsRowsOnlyAndLoadsWithZerosElsewhere) {
  const std::vector<fs::path> parts = save_parts(3);
  const ls::FieldHeader h = ls::read_field_header(parts[1]);
  EXPECT_EQ(h.info.part, (ls::PartRange{1, 3}));
  EXPECT_EQ((ls::PartRange{1, 3}.t_rows(3)), (ls::RowRange{1, 2}));
  EXPECT_EQ((ls::PartRange{1, 3}.t_rows(5)), (ls::RowRange{1, 3}));

  // Data windows: slab 0 has nt = 3, nv = 4: t row 1 is atlas rows 4..7; slab 1 (nt = 5, nv = 8):
  // t rows 1, 2 are atlas rows 16..31 of 40.
  auto in = OIIO::ImageInput::open(parts[1].string());
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().y, 4);
  EXPECT_EQ(in->spec().height, 4);
  EXPECT_EQ(in->spec().full_width, 9) << "the display window is the largest atlas of the slabs";
  EXPECT_EQ(in->spec().full_height, 40);
  EXPECT_EQ(in->spec().get_int_attribute("lightslab:part"), 1);
  EXPECT_EQ(in->spec().get_int_attribute("lightslab:parts"), 3);
  ASSERT_TRUE(in->seek_subimage(1, 0));
  EXPECT_EQ(in->spec().y, 16);
  EXPECT_EQ(in->spec().height, 16);
  in->close();

  const ls::FieldFile<S> f = ls::load_field<S>(parts[1]);
  for (std::size_t k = 0; k < 2; ++k) {
    const auto e = slabs_[k].extents();
    const ls::RowRange rows = ls::PartRange{1, 3}.t_rows(e[3]);
    for (std::uint32_t t = 0; t < e[3]; ++t)
      for (std::uint32_t s = 0; s < e[2]; ++s)
        for (std::uint32_t v = 0; v < e[1]; ++v)
          for (std::uint32_t u = 0; u < e[0]; ++u) {
            const bool inside = t >= rows.begin && t < rows.end;
            EXPECT_EQ(f.slabs[k].at({u, v, s, t}), inside ? slabs_[k].at({u, v, s, t}) : S{})
                << "slab " << k << " t " << t;
          }
  }
}

TEST_F(FieldParts, AsManyPartsAsRowsWorkAndMorePartsAreRefused) {
  const fs::path whole = save_whole();
  const std::vector<fs::path> parts = save_parts(3);  // min nt = 3: one row each of slab 0
  const fs::path merged = dir_ / "merged.exr";
  ls::merge_field_parts(parts, merged);
  EXPECT_EQ(bytes_of(merged), bytes_of(whole));

  const fs::path p = dir_ / "too-many.exr";
  const std::string m = error_of([&] { ls::save_field(p, slabs_, ls::FieldInfo{.part = {0, 4}}); });
  EXPECT_THAT(m, AllOf(HasSubstr(p.string()), HasSubstr("FieldInfo::part"), HasSubstr("4 parts exceed slab 0")));
  EXPECT_FALSE(fs::exists(p));
}

TEST_F(FieldParts, MergeRefusesMissingDuplicateAndMismatchedParts) {
  const std::vector<fs::path> parts = save_parts(3);
  const fs::path out = dir_ / "merged.exr";

  const std::vector<fs::path> missing{parts[0], parts[2]};
  EXPECT_THAT(error_of([&] { ls::merge_field_parts(missing, out); }),
              AllOf(HasSubstr(parts[0].string()), HasSubstr("lightslab:part 1 of 3 is missing")));

  const std::vector<fs::path> twice{parts[0], parts[1], parts[2], parts[1]};
  EXPECT_THAT(error_of([&] { ls::merge_field_parts(twice, out); }),
              AllOf(HasSubstr(parts[1].string()), HasSubstr("lightslab:part 1 of 3 is also in")));

  ls::FieldInfo other = info_;
  other.object = "cube";
  other.part = {1, 3};
  const fs::path odd = dir_ / "odd.exr";
  ls::save_field(odd, slabs_, other);
  const std::vector<fs::path> object{parts[0], odd, parts[2]};
  EXPECT_THAT(error_of([&] { ls::merge_field_parts(object, out); }),
              AllOf(HasSubstr(odd.string()), HasSubstr("lightslab:object differs")));

  const std::vector<fs::path> halves = save_parts(2, "half");
  const std::vector<fs::path> counts{parts[0], halves[1], parts[2]};
  EXPECT_THAT(error_of([&] { ls::merge_field_parts(counts, out); }),
              AllOf(HasSubstr(halves[1].string()), HasSubstr("lightslab:parts differs")));

  std::vector<Field<S>> moved = slabs_;
  moved[1] = Field<S>(ls::TwoPlane(ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {1, 5}},
                                   ls::PlaneRect{2.0f, {-2.0f, -1.0f}, {2.0f, 1.0f}, {9, 8}}));
  const fs::path frame = dir_ / "frame.exr";
  ls::save_field(frame, moved, ls::FieldInfo{.object = info_.object, .extra = info_.extra, .part = {2, 3}});
  const std::vector<fs::path> frames{parts[0], parts[1], frame};
  EXPECT_THAT(error_of([&] { ls::merge_field_parts(frames, out); }),
              AllOf(HasSubstr(frame.string()), HasSubstr("slab 1 lightslab:frame.* differs")));

  std::vector<Field<ls::Rgb<ls::Half>>> rgb;
  for (const auto& f : slabs_) rgb.emplace_back(f.param());
  const fs::path code = dir_ / "code.exr";
  ls::save_field(code, rgb, ls::FieldInfo{.object = info_.object, .extra = info_.extra, .part = {1, 3}});
  const std::vector<fs::path> codes{parts[0], code, parts[2]};
  EXPECT_THAT(error_of([&] { ls::merge_field_parts(codes, out); }),
              AllOf(HasSubstr(code.string()), HasSubstr("lightslab:code differs")));
  EXPECT_THAT(error_of([&] { (void)ls::merge_field_parts<S>(codes); }),
              AllOf(HasSubstr(code.string()), HasSubstr("lightslab:code differs")));
  const std::vector<fs::path> rgb_first{code, parts[0], parts[2]};
  EXPECT_THAT(error_of([&] { (void)ls::merge_field_parts<S>(rgb_first); }),
              AllOf(HasSubstr(code.string()), HasSubstr("lightslab:code: the file holds rgb samples")));

  EXPECT_THAT(error_of([&] { ls::merge_field_parts(std::span<const fs::path>(), out); }),
              HasSubstr("no part files"));
  EXPECT_FALSE(fs::exists(out));
}

// ---- corrupted and foreign files ---------------------------------------------------------------

class FieldCorrupt : public FieldFile {
 protected:
  using S = ls::Covered<ls::Direction3<ls::Half>>;
  void SetUp() override {
    FieldFile::SetUp();
    ls::test::Rng rng("field-file-corrupt");
    std::vector<Field<S>> slabs;
    for (const ls::TwoPlane& p : file_slabs(rng)) slabs.push_back(random_field<S>(p, rng));
    good_ = dir_ / "good.exr";
    ls::save_field(good_, slabs, ls::FieldInfo{.object = "x"});
    bad_ = dir_ / "bad.exr";
  }
  /// The error of loading `bad_` after rewriting `good_` through `mutate`.
  std::string load_error(const std::function<void(std::vector<ExrPart>&)>& mutate) {
    rewrite(good_, bad_, mutate);
    return error_of([&] { (void)ls::load_field<S>(bad_); });
  }
  fs::path good_, bad_;
};

TEST_F(FieldCorrupt, AnUnchangedRewriteStillLoads) {
  rewrite(good_, bad_, [](std::vector<ExrPart>&) {});
  EXPECT_NO_THROW((void)ls::load_field<S>(bad_)) << "the corruptions below are the only change";
}

TEST_F(FieldCorrupt, TruncatedFilesAreRefused) {
  const std::vector<char> all = bytes_of(good_);
  for (const std::size_t n : {all.size() / 2, std::size_t{100}}) {
    {
      std::ofstream out(bad_, std::ios::binary | std::ios::trunc);
      out.write(all.data(), static_cast<std::streamsize>(n));
    }
    EXPECT_THAT(error_of([&] { (void)ls::load_field<S>(bad_); }),
                AllOf(HasSubstr("lightslab::load_field"), HasSubstr(bad_.string())))
        << n << " bytes";
  }
}

TEST_F(FieldCorrupt, TheWrongSampleTypeIsRefused) {
  EXPECT_THAT(error_of([&] { (void)ls::load_field<ls::Rgb<float>>(good_); }),
              AllOf(HasSubstr(good_.string()), HasSubstr("lightslab:code"), HasSubstr("covered_direction3")));
  EXPECT_THAT(error_of([&] { (void)ls::load_field<ls::Covered<ls::Direction3<float>>>(good_); }),
              AllOf(HasSubstr(good_.string()), HasSubstr("lightslab:precision"), HasSubstr("f16")));
}

TEST_F(FieldCorrupt, ChannelsMustMatchTheCode) {
  EXPECT_THAT(load_error([](auto& parts) { drop_channel(parts[0], channel_index(parts[0].spec, "dir.y")); }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 0: channels"), HasSubstr("dir.y")));
  EXPECT_THAT(load_error([](auto& parts) {
                const auto j = static_cast<std::size_t>(channel_index(parts[1].spec, "A"));
                parts[1].spec.channelnames[j] = "alpha";
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 1: channels: 'A' is missing")));
}

TEST_F(FieldCorrupt, PixelTypesMustMatchThePrecision) {
  EXPECT_THAT(load_error([](auto& parts) {
                auto& p = parts[2];
                std::vector<float> f(p.pixels.size() / 2);
                const auto* h = reinterpret_cast<const std::uint16_t*>(p.pixels.data());
                for (std::size_t i = 0; i < f.size(); ++i) f[i] = ls::half_bits_to_float(h[i]);
                p.pixels.resize(f.size() * 4);
                std::memcpy(p.pixels.data(), f.data(), p.pixels.size());
                p.type = OIIO::TypeDesc::FLOAT;
                p.spec.set_format(OIIO::TypeDesc::FLOAT);
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 2: channel"), HasSubstr("lightslab:precision f16")));
}

TEST_F(FieldCorrupt, ResolutionsMustMatchTheImageAndBeSane) {
  const OIIO::TypeDesc v2i(OIIO::TypeDesc::INT, OIIO::TypeDesc::VEC2);
  EXPECT_THAT(load_error([&](auto& parts) {
                const int r[2] = {4, 4};  // the image is 3 x 4 (s,t) images wide and high
                parts[0].spec.attribute("lightslab:st.resolution", v2i, r);
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 0: data window"), HasSubstr("lightslab:st.resolution (4, 4)")));
  EXPECT_THAT(load_error([&](auto& parts) {
                for (auto& p : parts) p.spec.full_height += 1;
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 0: display window"), HasSubstr("largest atlas")));
  EXPECT_THAT(load_error([&](auto& parts) {
                const int r[2] = {1 << 20, 1 << 20};
                parts[1].spec.attribute("lightslab:uv.resolution", v2i, r);
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 1: lightslab:st.resolution"), HasSubstr("too large")));
  EXPECT_THAT(load_error([&](auto& parts) {
                const int r[2] = {0, 3};
                parts[2].spec.attribute("lightslab:st.resolution", v2i, r);
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 2: lightslab:st.resolution: (0, 3) must be at least")));
  EXPECT_THAT(load_error([&](auto& parts) { parts[0].spec.attribute("lightslab:uv.resolution", "5 2"); }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 0: lightslab:uv.resolution: has type string")));
}

TEST_F(FieldCorrupt, VersionCodeAndPartsMustBeKnownAndConsistent) {
  EXPECT_THAT(load_error([](auto& parts) {
                for (auto& p : parts) p.spec.attribute("lightslab:version", 2);
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("lightslab:version: unknown format version 2")));
  EXPECT_THAT(load_error([](auto& parts) {
                for (auto& p : parts) p.spec.erase_attribute("lightslab:version");
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("lightslab:version: missing")));
  EXPECT_THAT(load_error([](auto& parts) {
                for (auto& p : parts) p.spec.attribute("lightslab:code", "normal3");
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("lightslab:code: unknown code 'normal3'")));
  // Surface samples hold a distance, which no normalized code can: a file that says so is refused.
  EXPECT_THAT(load_error([](auto& parts) {
                for (auto& p : parts) {
                  p.spec.attribute("lightslab:code", "covered_surface");
                  p.spec.attribute("lightslab:precision", "unorm8");
                }
              }),
              AllOf(HasSubstr(bad_.string()),
                    HasSubstr("lightslab:precision: 'unorm8' for covered_surface samples (a surface's distance has no fixed range")));
  EXPECT_THAT(load_error([](auto& parts) {
                for (auto& p : parts) p.spec.attribute("lightslab:part", 3);
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("lightslab:part: part index 3 is not below")));
  EXPECT_THAT(load_error([](auto& parts) { parts[1].spec.attribute("lightslab:object", "y"); }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 1: lightslab:object: differs from slab 0")));
  EXPECT_THAT(load_error([](auto& parts) { parts[2].spec.attribute("lightslab:slab", 1); }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 2: lightslab:slab: 1 in part 2")));
  const OIIO::TypeDesc v3f(OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::VEC3, OIIO::TypeDesc::VECTOR);
  EXPECT_THAT(load_error([&](auto& parts) {
                const float x[3] = {2.0f, 0.0f, 0.0f};
                parts[0].spec.attribute("lightslab:frame.x", v3f, x);
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 0: lightslab:frame.*"), HasSubstr("orthonormal")));
}

TEST_F(FieldCorrupt, SlabCountMustMatchTheParts) {
  EXPECT_THAT(load_error([](auto& parts) { parts.pop_back(); }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("lightslab:slabs says 3 slabs but the file has only 2 parts")));
  EXPECT_THAT(load_error([](auto& parts) {
                for (auto& p : parts) p.spec.attribute("lightslab:slabs", 2);
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("lightslab:slabs says 2 slabs but the file has more parts")));
}

TEST_F(FieldCorrupt, NonFiniteFloatsAndOutOfRangeCodesAreRefused) {
  EXPECT_THAT(load_error([](auto& parts) {
                auto* h = reinterpret_cast<std::uint16_t*>(parts[1].pixels.data());
                h[5] = 0x7e00;  // a half NaN
              }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 1, sample"), HasSubstr("NaN or infinity in half data")));

  ls::test::Rng rng("field-file-unorm");
  const fs::path u8 = dir_ / "u8.exr";
  ls::save_field(u8, random_field<ls::Rgb<ls::Unorm8>>(file_slabs(rng)[0], rng));
  rewrite(u8, bad_, [](auto& parts) { reinterpret_cast<std::uint32_t*>(parts[0].pixels.data())[7] = 256; });
  EXPECT_THAT(error_of([&] { (void)ls::load_field<ls::Rgb<ls::Unorm8>>(bad_); }),
              AllOf(HasSubstr(bad_.string()), HasSubstr("slab 0, sample"), HasSubstr("unorm8 code above 255")));
}

TEST_F(FieldCorrupt, ForeignFilesAreRefused) {
  const fs::path plain = dir_ / "plain.exr";
  ls::write_image(plain, ls::Image(4, 4, 3));
  EXPECT_THAT(error_of([&] { (void)ls::read_field_header(plain); }),
              AllOf(HasSubstr("lightslab::read_field_header"), HasSubstr(plain.string()),
                    HasSubstr("lightslab:version: missing (not a lightslab field file?)")));
  const fs::path png = dir_ / "image.exr";
  ls::write_image(dir_ / "image.png", ls::Image(4, 4, 3));
  fs::rename(dir_ / "image.png", png);
  EXPECT_THAT(error_of([&] { (void)ls::read_field_header(png); }),
              AllOf(HasSubstr(png.string()), HasSubstr("not an OpenEXR file (wrong magic number)")));
  const fs::path none = dir_ / "none.exr";
  EXPECT_THAT(error_of([&] { (void)ls::load_field<S>(none); }), HasSubstr(none.string()));
}

// ---- writing -----------------------------------------------------------------------------------

TEST_F(FieldFile, WritingIntoAMissingFolderThrowsAndLeavesNothing) {
  const ls::TwoPlane p(ls::PlaneRect{1.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {2, 2}},
                       ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, {2, 2}});
  const fs::path path = dir_ / "no" / "such" / "f.exr";
  EXPECT_THAT(error_of([&] { ls::save_field(path, Field<ls::Rgb<float>>(p)); }),
              AllOf(HasSubstr("lightslab::save_field"), HasSubstr(path.string())));
  EXPECT_FALSE(fs::exists(dir_ / "no"));
  EXPECT_TRUE(files().empty());
}

TEST_F(FieldFile, AFailedWriteKeepsTheOldFile) {
  ls::test::Rng rng("field-file-atomic");
  const std::vector<ls::TwoPlane> params = file_slabs(rng);
  std::vector<Field<ls::Rgb<float>>> slabs;
  for (const auto& p : params) slabs.push_back(random_field<ls::Rgb<float>>(p, rng));
  const fs::path path = dir_ / "f.exr";
  ls::save_field(path, slabs);
  const std::vector<char> before = bytes_of(path);

  // A NaN in slab 1 is found while writing, after slab 0 went to the temporary file.
  std::vector<Field<ls::Rgb<float>>> nan = slabs;
  nan[0].set({0, 0, 0, 0}, {1.0f, 2.0f, 3.0f});
  nan[1].set({1, 0, 0, 1}, {0.0f, std::numeric_limits<float>::quiet_NaN(), 0.0f});
  EXPECT_THAT(error_of([&] { ls::save_field(path, nan); }),
              AllOf(HasSubstr(path.string()), HasSubstr("slab 1, sample (u,v,s,t) = (1, 0, 0, 1), channel G"),
                    HasSubstr("NaN or infinity")));
  EXPECT_EQ(bytes_of(path), before);
  EXPECT_EQ(files(), std::vector<std::string>{"f.exr"});

  // Invalid inputs found before writing.
  const auto refused = [&](const ls::FieldInfo& info, const char* what) {
    EXPECT_THAT(error_of([&] { ls::save_field(path, slabs, info); }), AllOf(HasSubstr(path.string()), HasSubstr(what)));
  };
  refused(ls::FieldInfo{.extra = {{"", "v"}}}, "FieldInfo::extra: key ''");
  refused(ls::FieldInfo{.extra = {{"Rays", "1"}, {"rays", "2"}}}, "differ only in case");
  refused(ls::FieldInfo{.extra = {{"empty", ""}}}, "FieldInfo::extra: value of 'empty' must be non-empty");
  refused(ls::FieldInfo{.ior = glm::vec3(std::numeric_limits<float>::quiet_NaN())}, "FieldInfo::ior");
  refused(ls::FieldInfo{.part = {2, 2}}, "FieldInfo::part: part index 2");
  EXPECT_THAT(error_of([&] { ls::save_field(path, std::span<const Field<ls::Rgb<float>>>()); }),
              AllOf(HasSubstr(path.string()), HasSubstr("no slabs")));
  EXPECT_EQ(bytes_of(path), before);

  // The destination is a folder: renaming fails, the folder stays, the temporary goes.
  const fs::path folder = dir_ / "folder.exr";
  fs::create_directory(folder);
  EXPECT_THAT(error_of([&] { ls::save_field(folder, slabs); }),
              AllOf(HasSubstr(folder.string()), HasSubstr("cannot rename")));
  EXPECT_TRUE(fs::is_directory(folder));
  EXPECT_EQ(files(), (std::vector<std::string>{"f.exr", "folder.exr"}));
}

// ---- what a reader believes before it allocates ----------------------------------------------

/// `good` with the 4 bytes at `at` replaced by `value` (little endian), written to `bad`.
void patch_i32(const fs::path& good, const fs::path& bad, std::size_t at, std::int32_t value) {
  std::vector<char> b = bytes_of(good);
  ASSERT_LE(at + 4, b.size());
  std::memcpy(b.data() + at, &value, 4);
  std::ofstream(bad, std::ios::binary | std::ios::trunc).write(b.data(), static_cast<std::streamsize>(b.size()));
}

/// The offset of the size field of the first attribute `name` of type `type` in the file.
std::size_t attribute_size_at(const fs::path& p, const std::string& name, const std::string& type) {
  const std::vector<char> b = bytes_of(p);
  const std::string key = name + std::string(1, '\0') + type + std::string(1, '\0');
  const auto it = std::search(b.begin(), b.end(), key.begin(), key.end());
  EXPECT_NE(it, b.end()) << name;
  return static_cast<std::size_t>(it - b.begin()) + key.size();
}

TEST_F(FieldCorrupt, ReadLimitsRefuseAFieldBeforeAllocatingIt) {
  const auto loaded = ls::load_field<S>(good_);
  std::uint64_t bytes = 0;
  for (const auto& f : loaded.slabs) bytes += f.size() * sizeof(S);
  ls::ReadLimits tight;
  tight.max_bytes = bytes - 1;
  EXPECT_THAT(error_of([&] { (void)ls::load_field<S>(good_, tight); }),
              AllOf(HasSubstr(good_.string()), HasSubstr("ReadLimits::max_bytes"), HasSubstr("of memory")));
  tight.max_bytes = bytes;
  EXPECT_NO_THROW((void)ls::load_field<S>(good_, tight));
  // The default allows this machine's memory.
  EXPECT_EQ(ls::ReadLimits{}.max_bytes, ls::physical_memory_bytes());
  EXPECT_GT(ls::physical_memory_bytes(), std::uint64_t{1} << 26);
}

TEST_F(FieldCorrupt, HeadersOpenExrWouldBelieveAreRefusedBeforeItReadsThem) {
  auto header_error = [&] { return error_of([&] { (void)ls::read_field_header(bad_); }); };
  const std::size_t window = attribute_size_at(good_, "dataWindow", "box2i");

  // An attribute claiming more bytes than the file has (OpenEXR would allocate them).
  patch_i32(good_, bad_, window, 900'000'000);
  EXPECT_THAT(header_error(), AllOf(HasSubstr(bad_.string()), HasSubstr("attribute 'dataWindow' (box2i) claims 900000000 bytes")));
  // A fixed-size type whose declared size differs (OpenEXR would read on from the wrong place).
  patch_i32(good_, bad_, window, 17);
  EXPECT_THAT(header_error(), HasSubstr("attribute 'dataWindow' of type box2i declares 17 bytes, not 16"));
  // A data window far larger than the file could hold, and an inverted one.
  patch_i32(good_, bad_, window + 4 + 12, 1 << 30);  // ymax
  EXPECT_THAT(header_error(), AllOf(HasSubstr("OpenEXR part 0: the data window is"), HasSubstr("a corrupt header")));
  patch_i32(good_, bad_, window + 4 + 12, -5);
  EXPECT_THAT(header_error(), HasSubstr("OpenEXR part 0: the data window is empty or inverted"));
  // Not an OpenEXR file at all.
  patch_i32(good_, bad_, 0, 0x12345678);
  EXPECT_THAT(header_error(), HasSubstr("not an OpenEXR file (wrong magic number)"));
  // The untouched file passes the same check.
  EXPECT_EQ(ls::detail::exr_structure_problem(good_), "");
}

// ---- faults while writing ----------------------------------------------------------------------

/// Makes writes beyond `bytes` fail (RLIMIT_FSIZE: write() returns EFBIG, SIGXFSZ ignored) for
/// its lifetime: a disk that fills up half-way through a file.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &old_);
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit l = old_;
    l.rlim_cur = bytes;
    ok_ = setrlimit(RLIMIT_FSIZE, &l) == 0;
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, old_handler_);
  }
  bool ok() const { return ok_; }

 private:
  rlimit old_{};
  void (*old_handler_)(int) = nullptr;
  bool ok_ = false;
};

TEST_F(FieldFile, AWriteThatFailsHalfWayKeepsTheOldFileAndLeavesNoTemporary) {
  ls::test::Rng rng("field-file-disk-full");
  std::vector<Field<ls::Rgb<float>>> slabs;
  for (const auto& p : file_slabs(rng)) slabs.push_back(random_field<ls::Rgb<float>>(p, rng));
  const fs::path path = dir_ / "f.exr";
  ls::save_field(path, std::vector<Field<ls::Rgb<float>>>(slabs.begin(), slabs.begin() + 1));
  const std::vector<char> before = bytes_of(path);
  std::string error;
  {
    const std::uintmax_t full = 4096;  // the new file is larger: random floats do not compress
    FileSizeLimit limit(full);
    ASSERT_TRUE(limit.ok());
    error = error_of([&] { ls::save_field(path, slabs); });
  }
  EXPECT_THAT(error, AllOf(HasSubstr("lightslab::save_field"), HasSubstr(path.string())));
  EXPECT_EQ(bytes_of(path), before);
  EXPECT_EQ(files(), std::vector<std::string>{"f.exr"});
  // And with room again, the same save succeeds.
  ls::save_field(path, slabs);
  EXPECT_GT(fs::file_size(path), 4096u);

  // A file small enough to sit in the writer's buffer until it is closed: the failure comes in
  // the last flush, which OpenImageIO does not report; the written file is checked instead.
  const fs::path small = dir_ / "small.exr";
  const std::vector<Field<ls::Rgb<float>>> one(slabs.begin(), slabs.begin() + 1);
  ls::save_field(small, one);
  const auto small_size = fs::file_size(small);
  fs::remove(small);
  {
    FileSizeLimit limit(small_size / 2);
    ASSERT_TRUE(limit.ok());
    error = error_of([&] { ls::save_field(small, one); });
  }
  EXPECT_THAT(error, AllOf(HasSubstr(small.string()), HasSubstr("not completely written")));
  EXPECT_FALSE(fs::exists(small));
  EXPECT_EQ(files(), std::vector<std::string>{"f.exr"});
}

}  // namespace
