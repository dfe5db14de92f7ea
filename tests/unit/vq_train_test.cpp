// SPDX-License-Identifier: MIT
// Vector quantizer training (vq/train.hpp): a field of exactly N distinct blocks comes back
// exactly from N codewords; the Lloyd distortion never increases; the same seed gives the same
// codebook and indices on 1 and 2 threads; the pruned search against exhaustive search; the
// reported encode distortion equals the one measured on the decompressed field; progress reports.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

#include <lightslab/lightslab.hpp>
#include <lightslab/vq/train.hpp>

#include "support/random.hpp"

namespace ls = lightslab;
using lightslab::test::Rng;

namespace {

ls::TwoPlane slab(glm::uvec2 st, glm::uvec2 uv) {
  return ls::TwoPlane(ls::PlaneRect{0.0f, {-1.0f, -1.0f}, {1.0f, 1.0f}, st},
                      ls::PlaneRect{2.0f, {-2.0f, -1.5f}, {2.0f, 1.5f}, uv});
}

/// A smooth RGB field with some noise: the kind of data VQ is for.
ls::LightField<ls::Rgb<ls::Half>, ls::TwoPlane> smooth_field(glm::uvec2 st, glm::uvec2 uv, Rng& rng) {
  ls::LightField<ls::Rgb<ls::Half>, ls::TwoPlane> f(slab(st, uv));
  const float a = rng.uniformf(2.0f, 5.0f), b = rng.uniformf(1.0f, 3.0f);
  std::vector<float> noise(f.size());
  for (auto& n : noise) n = rng.uniformf(-0.02f, 0.02f);
  f.fill_index([&](const ls::Extents<4>& i) {
    const float u = float(i[0]) / 8.0f, v = float(i[1]) / 8.0f, s = float(i[2]) / 4.0f, t = float(i[3]) / 4.0f;
    const std::size_t o = i[0] + f.extents()[0] * (i[1] + f.extents()[1] * (i[2] + f.extents()[2] * std::size_t{i[3]}));
    const float r = 0.5f + 0.4f * std::sin(a * u + s) * std::cos(b * v - t) + noise[o];
    return ls::sample_traits<ls::Rgb<ls::Half>>::encode({r, 0.5f * r + 0.2f * s, 1.0f - r});
  }, ls::Serial{});
  return f;
}

template <class F1, class F2>
bool same_samples(const F1& a, const F2& b) {
  const auto e = a.extents();
  for (std::uint32_t t = 0; t < e[3]; ++t)
    for (std::uint32_t s = 0; s < e[2]; ++s)
      for (std::uint32_t v = 0; v < e[1]; ++v)
        for (std::uint32_t u = 0; u < e[0]; ++u) {
          const auto x = a.at({u, v, s, t}), y = b.at({u, v, s, t});
          if (std::memcmp(&x, &y, sizeof x) != 0) return false;
        }
  return true;
}

}  // namespace

TEST(VqTrain, NDistinctBlocksWithNCodewordsAreExact) {
  Rng rng("vq_exact");
  const auto param = slab({8, 6}, {16, 10});  // 8 x 5 x 4 x 3 = 480 blocks
  constexpr std::size_t n_distinct = 40;
  // N distinct random blocks, each block of the field a copy of one of them
  ls::PaperVq::storage<ls::Rgb<ls::Half>, 4> truth(param.extents(), n_distinct);
  std::vector<ls::Rgb<ls::Half>> block(16);
  for (std::size_t k = 0; k < n_distinct; ++k) {
    for (auto& s : block)
      s = ls::sample_traits<ls::Rgb<ls::Half>>::encode({rng.uniformf(0.0f, 4.0f), rng.uniformf(0.0f, 1.0f), rng.uniformf(0.0f, 1.0f)});
    truth.set_codeword(k, block);
  }
  for (std::size_t i = 0; i < truth.block_count(); ++i)
    truth.indices()[i] = static_cast<std::uint16_t>(i < n_distinct ? i : rng.integer<std::size_t>(0, n_distinct - 1));
  const ls::LightField<ls::Rgb<ls::Half>, ls::TwoPlane> field(param, ls::decompress_storage(truth));
  ls::VqReport rep;
  const auto vq = ls::compress(field, {.codebook_size = n_distinct, .search = ls::VqSearch::exhaustive}, &rep);
  EXPECT_EQ(rep.encode_distortion, 0.0);
  EXPECT_TRUE(same_samples(vq, field));
  EXPECT_TRUE(same_samples(ls::decompress(vq), field));
}

TEST(VqTrain, DistortionNeverIncreasesAndReportIsWhatRenderingSees) {
  for (auto search : {ls::VqSearch::exhaustive, ls::VqSearch::pruned}) {
    Rng rng("vq_monotone");
    const auto field = smooth_field({8, 8}, {32, 32}, rng);  // 4096 blocks
    ls::VqReport rep;
    const auto vq = ls::compress(field, {.codebook_size = 256, .max_iterations = 10, .min_improvement = 0.0, .search = search}, &rep);
    ASSERT_GE(rep.distortion.size(), 3u);
    for (std::size_t i = 1; i < rep.distortion.size(); ++i)
      EXPECT_LE(rep.distortion[i], rep.distortion[i - 1] * (1.0 + 1e-12)) << "iteration " << i;
    EXPECT_LT(rep.distortion.back(), 0.8 * rep.distortion.front());
    EXPECT_EQ(rep.pruned, search == ls::VqSearch::pruned);
    EXPECT_EQ(rep.blocks, 4096u);
    EXPECT_EQ(rep.dimension, 48u);
    // encode_distortion: the mean squared error per channel of the decompressed field
    const auto back = ls::decompress(vq);
    double se = 0.0;
    for (std::size_t i = 0; i < field.size(); ++i) {
      const auto a = ls::sample_traits<ls::Rgb<ls::Half>>::load(field.storage().data()[i]);
      const auto b = ls::sample_traits<ls::Rgb<ls::Half>>::load(back.storage().data()[i]);
      for (int c = 0; c < 3; ++c) se += double(a[c] - b[c]) * double(a[c] - b[c]);
    }
    EXPECT_NEAR(rep.encode_distortion, se / (3.0 * double(field.size())), 1e-6 * rep.encode_distortion);
    EXPECT_GT(rep.encode_distortion, 0.0);
  }
}

TEST(VqTrain, SameSeedSameOutputOnOneAndTwoThreads) {
  Rng rng("vq_threads");
  const auto field = smooth_field({6, 8}, {20, 24}, rng);
  for (auto search : {ls::VqSearch::exhaustive, ls::VqSearch::pruned}) {
    const ls::VqOptions opt{.codebook_size = 100, .max_iterations = 6, .seed = 7, .search = search};
    ls::VqReport r1, r2, r3;
    const auto a = ls::compress(field, opt, &r1, ls::Parallel{.threads = 1});
    const auto b = ls::compress(field, opt, &r2, ls::Parallel{.threads = 2, .grain = 3});
    const auto c = ls::compress(field, opt, &r3, ls::Serial{});
    ASSERT_TRUE(std::equal(a.storage().indices().begin(), a.storage().indices().end(), b.storage().indices().begin()));
    ASSERT_TRUE(std::equal(a.storage().indices().begin(), a.storage().indices().end(), c.storage().indices().begin()));
    const auto book = a.storage().codewords();
    ASSERT_EQ(book.size(), 100u * 16u);
    ASSERT_EQ(std::memcmp(book.data(), b.storage().codewords().data(), book.size_bytes()), 0);
    ASSERT_EQ(std::memcmp(book.data(), c.storage().codewords().data(), book.size_bytes()), 0);
    EXPECT_EQ(r1.distortion, r2.distortion);
    EXPECT_EQ(r1.encode_distortion, r2.encode_distortion);
    // another seed gives another codebook
    const auto d = ls::compress(field, ls::VqOptions{.codebook_size = 100, .max_iterations = 6, .seed = 8, .search = search});
    EXPECT_FALSE(std::equal(a.storage().indices().begin(), a.storage().indices().end(), d.storage().indices().begin()));
  }
}

TEST(VqTrain, PrunedSearchAgainstExhaustiveAndProgress) {
  Rng rng("vq_pruned");
  const auto field = smooth_field({8, 8}, {32, 32}, rng);
  std::vector<ls::VqProgress> seen;
  ls::VqReport rep;
  (void)ls::compress(field,
                     {.codebook_size = 1024, .max_iterations = 4, .search = ls::VqSearch::pruned, .probes = 8,
                      .verify_blocks = 2000, .progress = [&](const ls::VqProgress& p) { seen.push_back(p); }},
                     &rep);
  EXPECT_EQ(rep.verify_blocks, 2000u);
  EXPECT_GE(rep.verify_search_distortion, rep.verify_exhaustive_distortion);
  // within 0.2 dB of exhaustive search: MSE ratio below 10^0.02
  EXPECT_LT(rep.verify_search_distortion, rep.verify_exhaustive_distortion * std::pow(10.0, 0.02));
  ASSERT_GE(seen.size(), 4u);
  EXPECT_EQ(seen.front().stage, "seeding");
  EXPECT_EQ(seen.back().stage, "encoding");
  EXPECT_DOUBLE_EQ(seen.back().fraction, 1.0);
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_GE(seen[i].fraction, seen[i - 1].fraction);
}

TEST(VqTrain, EveryCodeCompressesAndRendersLikeItsDecompressedCopy) {
  Rng rng("vq_codes");
  ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane> field(slab({6, 6}, {16, 16}));
  field.fill([&](const ls::Ray& r) {
    const bool hit = r.direction.x > -0.1f;
    return ls::CoveredValue<glm::vec3>{glm::normalize(r.direction + glm::vec3(0.2f, 0.0f, 0.0f)), hit ? 1.0f : 0.0f};
  });
  const auto vq = ls::compress(field, {.codebook_size = 64});
  const auto back = ls::decompress(vq);
  for (int i = 0; i < 500; ++i) {
    const glm::vec3 a(rng.uniformf(-1.0f, 1.0f), rng.uniformf(-1.0f, 1.0f), 0.0f);
    const glm::vec3 b(rng.uniformf(-2.0f, 2.0f), rng.uniformf(-1.5f, 1.5f), 2.0f);
    const ls::Ray r{a, glm::normalize(b - a)};
    const auto x = vq.lookup(r).value, y = back.lookup(r).value;
    ASSERT_EQ(std::memcmp(&x, &y, sizeof x), 0);
  }
}

/// A covered field whose rays miss the object on most of the grid, with a soft edge.
ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane> mostly_missed_field() {
  ls::LightField<ls::Covered<ls::Direction3<ls::Half>>, ls::TwoPlane> field(slab({8, 8}, {32, 32}));
  field.fill([&](const ls::Ray& r) {
    const float c = std::clamp((r.direction.x - 0.1f) * 4.0f, 0.0f, 1.0f);  // 0 for most rays
    return ls::CoveredValue<glm::vec3>{glm::normalize(r.direction + glm::vec3(0.3f, 0.1f, 0.0f)), c};
  });
  return field;
}

TEST(VqTrain, BlocksWhereEveryRayMissedKeepAnExactlyZeroCodeword) {
  using S = ls::Covered<ls::Direction3<ls::Half>>;
  using T = ls::sample_traits<S>;
  const auto field = mostly_missed_field();
  // the field's all-zero blocks, counted independently
  const auto nb = ls::PaperVq::storage<S, 4>(field.extents()).block_extents();
  auto block_is_zero = [&](const ls::Extents<4>& b) {
    for (unsigned p = 0; p < 16; ++p) {
      ls::Extents<4> idx;
      for (std::size_t d = 0; d < 4; ++d) idx[d] = std::min(2 * b[d] + ((p >> d) & 1u), field.extents()[d] - 1);
      if (T::load(field.at(idx))[3] != 0.0f) return false;
    }
    return true;
  };
  std::size_t n_zero = 0;
  for (std::uint32_t t = 0; t < nb[3]; ++t)
    for (std::uint32_t s = 0; s < nb[2]; ++s)
      for (std::uint32_t v = 0; v < nb[1]; ++v)
        for (std::uint32_t u = 0; u < nb[0]; ++u) n_zero += block_is_zero({u, v, s, t});
  ASSERT_GT(n_zero, 0u);
  ASSERT_LT(n_zero, nb[0] * nb[1] * nb[2] * nb[3]);
  for (bool reserve : {true, false}) {
    ls::VqReport rep;
    const auto vq = ls::compress(field, {.codebook_size = 16, .zero_codeword = reserve}, &rep);
    const auto& st = vq.storage();
    EXPECT_EQ(rep.zero_blocks, reserve ? n_zero : 0u);
    // every zero block decodes to coverage exactly 0 with the reserved codeword
    std::size_t exact = 0;
    for (std::uint32_t t = 0; t < nb[3]; ++t)
      for (std::uint32_t s = 0; s < nb[2]; ++s)
        for (std::uint32_t v = 0; v < nb[1]; ++v)
          for (std::uint32_t u = 0; u < nb[0]; ++u) {
            if (!block_is_zero({u, v, s, t})) continue;
            bool all = true;
            for (std::size_t p = 0; p < 16; ++p)
              all = all && T::load(st.codeword_sample(st.index({u, v, s, t}), p))[3] == 0.0f;
            exact += all;
          }
    if (reserve) {
      EXPECT_EQ(exact, n_zero);
      EXPECT_EQ(st.index({0, 0, 0, 0}), 15u) << "the last codeword is the reserved one";
    } else {
      EXPECT_LT(exact, n_zero) << "trained with the rest, the zero blocks' codeword mixes in edge blocks";
    }
  }
  // a field with no ray on the object: every codeword zero, every lookup coverage 0
  ls::LightField<S, ls::TwoPlane> empty(slab({4, 4}, {8, 8}));
  ls::VqReport rep;
  const auto vq = ls::compress(empty, {.codebook_size = 8}, &rep);
  EXPECT_EQ(rep.zero_blocks, vq.storage().block_count());
  EXPECT_EQ(rep.distortion, std::vector<double>{0.0});
  EXPECT_EQ(rep.encode_distortion, 0.0);
  for (const auto& x : vq.storage().codewords()) EXPECT_EQ(T::load(x)[3], 0.0f);
  EXPECT_EQ(vq.lookup(ls::Ray{{0.0f, 0.0f, -1.0f}, {0.0f, 0.0f, 1.0f}}).value.coverage, 0.0f);
}

TEST(VqTrain, CoverageWeightTradesCodeErrorForCoverageError) {
  using S = ls::Covered<ls::Direction3<ls::Half>>;
  using T = ls::sample_traits<S>;
  const auto field = mostly_missed_field();
  // squared error of the coverage channel and of the code channels, over every sample
  auto errors = [&](float w) {
    const auto back = ls::decompress(ls::compress(field, {.codebook_size = 12, .coverage_weight = w}));
    double cov = 0.0, code = 0.0;
    const auto e = field.extents();
    for (std::uint32_t t = 0; t < e[3]; ++t)
      for (std::uint32_t s = 0; s < e[2]; ++s)
        for (std::uint32_t v = 0; v < e[1]; ++v)
          for (std::uint32_t u = 0; u < e[0]; ++u) {
            const auto a = T::load(field.at({u, v, s, t})), b = T::load(back.at({u, v, s, t}));
            cov += double(a[3] - b[3]) * double(a[3] - b[3]);
            for (int c = 0; c < 3; ++c) code += double(a[c] - b[c]) * double(a[c] - b[c]);
          }
    return std::pair{cov, code};
  };
  const auto [cov1, code1] = errors(1.0f);
  const auto [cov100, code100] = errors(100.0f);
  EXPECT_LT(cov100, cov1);
  EXPECT_GT(code100, code1);
  for (float bad : {0.0f, -1.0f, std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN()})
    EXPECT_THROW((void)ls::compress(field, {.codebook_size = 4, .coverage_weight = bad}), ls::Error) << bad;
}

TEST(VqTrain, RefusesBadCodebookSizes) {
  Rng rng("vq_bad");
  const auto field = smooth_field({4, 4}, {8, 8}, rng);
  EXPECT_THROW((void)ls::compress(field, {.codebook_size = 0}), ls::Error);
  EXPECT_THROW((void)ls::compress<std::uint8_t>(field, {.codebook_size = 257}), ls::Error);
  EXPECT_NO_THROW((void)ls::compress<std::uint8_t>(field, {.codebook_size = 256}));
}

TEST(VqTrain, ACodebookAsLargeAsTheFieldIsLosslessForFloatCodes) {
  // float samples, coverage 0 and 1: codewords are the means of their blocks in the field's own
  // coordinates, so equal blocks come back bit for bit (no rounding through the principal axes)
  // as the renderer reads them: the loaded (coverage-premultiplied) accumulators. A sample of
  // coverage 0 loads as zeros whatever direction it stores, and comes back storing zeros.
  Rng rng("vq_lossless_float");
  ls::LightField<ls::Covered<ls::Direction3<float>>, ls::TwoPlane> field(slab({4, 4}, {8, 8}));
  field.fill([&](const ls::Ray& r) {
    const bool hit = r.direction.y > 0.0f;
    return ls::CoveredValue<glm::vec3>{glm::normalize(r.direction + glm::vec3(0.3f, rng.uniformf(-0.1f, 0.1f), 0.0f)),
                                       hit ? 1.0f : 0.0f};
  }, ls::Serial{});
  for (auto search : {ls::VqSearch::exhaustive, ls::VqSearch::pruned}) {
    ls::VqReport rep;
    const auto vq = ls::compress(field, {.codebook_size = 256, .search = search}, &rep);  // 256 blocks
    EXPECT_EQ(rep.encode_distortion, 0.0);
    using T = ls::sample_traits<ls::Covered<ls::Direction3<float>>>;
    const auto e = field.extents();
    std::size_t differing = 0;
    for (std::uint32_t t = 0; t < e[3]; ++t)
      for (std::uint32_t s = 0; s < e[2]; ++s)
        for (std::uint32_t v = 0; v < e[1]; ++v)
          for (std::uint32_t u = 0; u < e[0]; ++u) {
            const auto a = T::load(vq.at({u, v, s, t})), b = T::load(field.at({u, v, s, t}));
            if (a != b && differing++ == 0)  // == on floats: -0 (a negative value times coverage 0) equals +0
              ADD_FAILURE() << "first at " << u << "," << v << "," << s << "," << t << ": " << a[0] << " " << a[1] << " "
                            << a[2] << " " << a[3] << " vs " << b[0] << " " << b[1] << " " << b[2] << " " << b[3];
          }
    EXPECT_EQ(differing, 0u);
  }
}

// The inverted file's batched search (search_batch: cell by cell for 2048 blocks at a time) is
// the per-block search (nearest cell first) over the same cells: the same codeword for every
// query, and the same distance, bit for bit, whatever the start; and a cell crowded with
// codewords (half the codebook in one tight cluster) is split, so that no cell keeps most of it.
TEST(VqTrain, BatchedInvertedFileSearchEqualsPerQuerySearchAndCrowdedCellsSplit) {
  namespace vq = ls::detail::vq;
  Rng rng("vq_ivf_batch");
  constexpr std::size_t K = 1024, D = 12, n_cells = 32, n_queries = 3000;
  vq::Matrix c(K, D);
  for (std::size_t k = 0; k < K; ++k)
    for (std::size_t j = 0; j < D; ++j)  // codewords 0..511 in a tight cluster, the rest spread out
      c.row(k)[j] = k < K / 2 ? 0.3f + rng.uniformf(-0.01f, 0.01f) : rng.uniformf(-1.0f, 1.0f);
  vq::InvertedFile ivf;
  ivf.centres = vq::Matrix(n_cells, D);
  for (std::size_t q = 0; q < n_cells; ++q) std::copy_n(c.row(K / 2 + q * (K / 2) / n_cells), c.stride, ivf.centres.row(q));
  ivf.build(c, ls::Serial{});
  EXPECT_GT(ivf.centres.rows, n_cells) << "the cluster's cell was not split";
  std::size_t largest = 0;
  for (std::size_t q = 0; q + 1 < ivf.cell_start.size(); ++q)
    largest = std::max<std::size_t>(largest, ivf.cell_start[q + 1] - ivf.cell_start[q]);
  EXPECT_LT(largest, K / 4) << "a cell still holds a large part of the codebook";
  // building again (warm-started) starts from the coarse centres, not from the split ones
  const std::size_t split = ivf.centres.rows;
  ivf.build(c, ls::Serial{});
  EXPECT_EQ(ivf.base, n_cells);
  EXPECT_LE(ivf.centres.rows, 2 * split);

  vq::Matrix x(n_queries, D);
  for (std::size_t i = 0; i < n_queries; ++i)
    for (std::size_t j = 0; j < D; ++j)
      x.row(i)[j] = i % 3 == 0 ? 0.3f + rng.uniformf(-0.02f, 0.02f) : rng.uniformf(-1.2f, 1.2f);
  for (const std::size_t budget : {std::size_t{1}, std::size_t{64}, std::size_t{400}}) {
    std::vector<vq::Match> batch(n_queries), single(n_queries);
    for (std::size_t i = 0; i < n_queries; ++i) {  // some queries start from a match, as in training
      if (i % 2) batch[i] = {static_cast<std::uint32_t>(i % K), vq::dist2(x.row(i), c.row(i % K), c.stride, INFINITY)};
      single[i] = ivf.search(x.row(i), budget, batch[i]);
    }
    ivf.search_batch(n_queries, [&](std::size_t j) { return static_cast<const float*>(x.row(j)); }, budget,
                     batch.data());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < n_queries; ++i)
      differ += batch[i].index != single[i].index || std::memcmp(&batch[i].d2, &single[i].d2, sizeof(float)) != 0;
    EXPECT_EQ(differ, 0u) << "budget " << budget;
  }
}

TEST(VqTrain, OrderedCodewordsAreARenumberingOfTheSameCodebook) {
  // order_codewords renumbers the trained codewords by their first principal coordinate: the
  // same codewords (as a set) and, with the exhaustive search, the same block -> codeword
  // assignment, so the decompressed fields agree bit for bit; neighbouring blocks of a smooth
  // field then get nearby numbers (smaller index differences than in the seeding's order).
  Rng rng("vq_order");
  const auto field = smooth_field({8, 8}, {24, 24}, rng);
  const ls::VqOptions on{.codebook_size = 64, .max_iterations = 6, .seed = 3, .search = ls::VqSearch::exhaustive};
  ls::VqOptions off = on;
  off.order_codewords = false;
  const auto a = ls::compress(field, on, nullptr, ls::Serial{});
  const auto b = ls::compress(field, off, nullptr, ls::Serial{});
  EXPECT_TRUE(same_samples(ls::decompress(a), ls::decompress(b)));
  // a permutation: every codeword of one is a codeword of the other
  const auto& sa = a.storage();
  const auto& sb = b.storage();
  ASSERT_EQ(sa.codebook_size(), sb.codebook_size());
  std::vector<bool> used(sb.codebook_size(), false);
  for (std::size_t k = 0; k < sa.codebook_size(); ++k) {
    const auto wa = sa.codeword(k);
    bool found = false;
    for (std::size_t j = 0; j < sb.codebook_size() && !found; ++j) {
      if (used[j]) continue;
      const auto wb = sb.codeword(j);
      if (std::memcmp(wa.data(), wb.data(), wa.size_bytes()) == 0) used[j] = found = true;
    }
    ASSERT_TRUE(found) << "codeword " << k;
  }
  EXPECT_NE(std::memcmp(sa.codewords().data(), sb.codewords().data(), sa.codewords().size_bytes()), 0);
  // index differences between dimension-0 neighbour blocks: smaller when ordered
  auto mean_step = [](const auto& st) {
    const auto idx = st.indices();
    const std::size_t n0 = st.block_extents()[0];
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t i = 0; i + 1 < idx.size(); ++i)
      if ((i + 1) % n0 != 0) {
        sum += std::abs(double(idx[i + 1]) - double(idx[i]));
        ++n;
      }
    return sum / double(n);
  };
  EXPECT_LT(mean_step(sa), 0.85 * mean_step(sb));  // measured: 11.8 against 17.4
}
