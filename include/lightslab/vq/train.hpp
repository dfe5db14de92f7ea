// SPDX-License-Identifier: MIT
/// @file
/// Training a vector quantizer for a field and compressing it: `compress(field, options)` turns any
/// LightField into a `LightField<S, P, Vq<I, Shape>>` (backend/vq.hpp) of the same samples, blocks
/// replaced by the nearest of K codewords.
///
/// @code
///   lightslab::VqReport report;
///   auto vq = lightslab::compress(field, {.codebook_size = 4096}, &report);   // PaperVq
///   // report.distortion: mean squared error per channel after seeding and each Lloyd iteration
///   auto back = lightslab::decompress(vq);                                    // tests and tools only
/// @endcode
///
/// **Vectors.** A block is the vector of its block_volume samples, parity order (dimension 0
/// fastest), each sample as its float accumulator (sample_traits::load: decoded unorm, coverage-
/// premultiplied codes), so distortion is measured where interpolation works. Samples of blocks
/// that hang over the grid's edge are clamped to the edge. `coverage_weight` scales a coverage
/// channel's share of the distance.
///
/// **Zero blocks.** Blocks whose vector is all zeros (in a geometry field every block where all
/// rays miss the object, most of a field around a small object) share one reserved codeword,
/// exactly zero (`zero_codeword`, on by default when K >= 2 and such blocks exist): the other
/// K - 1 are trained on the remaining blocks, which alone are searched. Trained with the rest, the
/// zero blocks' codeword averaged in nearly empty blocks, so that the bunny's 2^8 codebook had no
/// codeword without coverage and 69% of a frame's pixels got a trace of it (with it: as many
/// as uncompressed).
///
/// **Training** (the generalized Lloyd algorithm, LBG / k-means) runs on a sample of the blocks
/// (`training_blocks`; all of them when there are fewer), drawn without replacement from a
/// generator seeded with `seed`:
///  - *Seeding*: k-means++ (each new codeword drawn with probability proportional to the squared
///    distance to the nearest codeword so far), over at most max(16 K, 8192) evenly spaced
///    training blocks; with no more training blocks than K, every block is a codeword. For large
///    codebooks (the pruned search), where N * K distance updates
///    would dominate, seeding is hierarchical: k-means++ picks sqrt(K) coarse centres, a few
///    coarse Lloyd steps group the sample into cells, each cell gets a share of the K codewords in
///    proportion to its distortion (at most one per member), and k-means++ seeds each cell's share
///    among its members (at most max(4 x share, 256) of them, evenly spaced).
///  - *Iterations*: assign every training block to its nearest codeword (kept on its previous one
///    unless the search finds a closer one, so that the distortion never increases, even with the
///    approximate search), then move each codeword to the mean of its blocks; a codeword left
///    empty moves to the training block farthest from its codeword. Stops after `max_iterations`
///    or when the distortion falls by less than `min_improvement` (relative).
///  - *Encoding*: every block of the field, against the codewords as they are stored (quantized
///    to S and loaded back), so the reported distortion is what rendering sees.
///
/// **Coordinates.** Training and search run in the principal axes of the training blocks (a
/// rotation: distances are unchanged, but the leading coordinates carry most of each distance,
/// so the partial distance search gives up on most codewords after the first 8 floats).
/// Encode and verify distortions are measured in the field's own coordinates.
///
/// **Search.** `VqSearch::exhaustive` compares a block with every codeword (partial distance
/// search: it stops summing a codeword once it is farther than the best so far).
/// `VqSearch::pruned` is an inverted file: the codewords are grouped into sqrt(K) cells around
/// coarse centres (a cell holding more than twice its share of the codewords is split by k-means
/// among them, so that no cell is a large part of the codebook); a block is compared with the
/// centres, then with the codewords of its nearest cells until about `probes` * sqrt(K)
/// codewords have been compared (a budget in codewords, not cells: cells are uneven). Blocks are
/// searched 2048 at a time, cell by cell (each block's nearest cell first, for a tight bound,
/// then the others), so a cell's codewords are read from memory once for all the blocks that
/// visit it: the result is the same as searching block by block, nearest cell first.
/// That is approximate; `verify_blocks` measures how much it costs:
/// the same subset of blocks encoded both ways (VqReport::verify_*). `automatic` picks exhaustive
/// up to 1024 codewords.
///
/// **Determinism.** The output (codebook, indices, report distortions) depends only on the field,
/// the options and the seed, never on the number of threads: every block's search is independent,
/// sums are taken in a fixed order (per fixed chunk, then over chunks), codewords are averaged over
/// their blocks in block order.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <numeric>
#include <random>
#include <span>
#include <sstream>
#include <string_view>
#include <utility>
#include <vector>

#include "../backend/vq.hpp"
#include "../core/error.hpp"
#include "../core/parallel.hpp"
#include "../field/light_field.hpp"

namespace lightslab {

enum class VqSearch { automatic, exhaustive, pruned };

/// What compress reports while it runs (for a progress bar).
struct VqProgress {
  std::string_view stage;  ///< "seeding", "training" or "encoding"
  unsigned iteration = 0;  ///< training iteration (1-based), 0 outside training
  unsigned max_iterations = 0;
  double fraction = 0.0;      ///< of the whole job done, estimated from work counts
  double seconds = 0.0;       ///< since compress started
  double seconds_left = 0.0;  ///< estimate: seconds * (1 - fraction) / fraction
  double distortion = 0.0;    ///< the last distortion measured (0 before the first)
};

struct VqOptions {
  std::size_t codebook_size = 65536;  ///< K, at most the index type's range
  std::size_t training_blocks = 0;    ///< blocks to train on; 0: min(all, max(2^18, 4 K)) (zero blocks aside)
  unsigned max_iterations = 12;
  double min_improvement = 1e-3;  ///< stop when the distortion falls by less (relative)
  std::uint64_t seed = 0x5eed;
  VqSearch search = VqSearch::automatic;
  std::size_t probes = 12;        ///< VqSearch::pruned compares about probes * sqrt(K) codewords
  std::size_t verify_blocks = 0;  ///< blocks encoded both pruned and exhaustively, for the report
  /// Reserve a codeword for blocks whose samples are all zero (where every ray missed the
  /// object: coverage 0; black radiance), exactly zero, when the field has such blocks and K >= 2:
  /// they are then neither trained on nor searched, and decode exactly (a codeword mixing them
  /// with nearly empty blocks gives every pixel around the object a trace of coverage, and the
  /// renderer then looks up both the object and the background there).
  bool zero_codeword = true;
  /// Samples with a coverage flag (Covered<...>): the weight of the coverage channel's squared
  /// error in the distance, against 1 for each code channel.
  float coverage_weight = 1.0f;
  /// Number the trained codewords in the order of their first principal coordinate (the
  /// blocks' largest axis of variation) instead of the seeding's random order, so that blocks
  /// of similar content, which neighbouring blocks of a smooth field are, get nearby codewords:
  /// their samples lie close in memory for the renderer (fewer cache and TLB misses with large
  /// codebooks) and their indices differ little, which the entropy coder of the index array
  /// (io/index_coding.hpp) turns into smaller files. The same codewords and assignment either way.
  bool order_codewords = true;
  std::function<void(const VqProgress&)> progress{};  ///< called from the calling thread
};

struct VqReport {
  std::size_t blocks = 0, training_blocks = 0, codebook_size = 0;
  std::size_t zero_blocks = 0;  ///< blocks on the reserved zero codeword (VqOptions::zero_codeword)
  std::size_t dimension = 0;  ///< floats per block vector
  bool pruned = false;        ///< the search used
  /// The distortions below are in the training's space: a coverage channel's squared error
  /// counts VqOptions::coverage_weight times.
  /// Mean squared error per float of the training blocks: [0] after seeding, [i] after
  /// iteration i's assignment. Never increases (up to the rounding of the sums, about 1e-15
  /// relative: each block's distance can only fall, each codeword's sum too).
  std::vector<double> distortion;
  std::size_t reseeded = 0;       ///< empty codewords moved, over all iterations
  double encode_distortion = 0.0;  ///< mean squared error per float over every sample of the field
  double seed_seconds = 0.0, train_seconds = 0.0, encode_seconds = 0.0;
  /// verify_blocks > 0: the mean squared error per float of that many blocks (evenly spaced)
  /// encoded by the search used and by exhaustive search.
  std::size_t verify_blocks = 0;
  double verify_search_distortion = 0.0, verify_exhaustive_distortion = 0.0;
};

namespace detail::vq {

/// Squared distance of two D-float vectors (D a multiple of 8), giving up once it exceeds
/// `bound` (checked after the first 8 floats, then every 16: in principal-axis coordinates the
/// first carry most of the distance): the result is then some value > bound.
/// (Eight lanes, lane k summing the squares of elements k, k + 8, ...: GCC's and Clang's vector
/// extensions make them one 8-float vector, which the early exit keeps compilers from finding
/// in the scalar loop; the same arithmetic lane by lane elsewhere, and with LIGHTSLAB_NO_VECTOR_EXT.)
inline float dist2(const float* a, const float* b, std::size_t D, float bound) noexcept {
#if defined(__GNUC__) && !defined(LIGHTSLAB_NO_VECTOR_EXT)
  typedef float v8 __attribute__((vector_size(32)));
  v8 acc = {0, 0, 0, 0, 0, 0, 0, 0};
  std::size_t i = 0;
  while (i < D) {
    const std::size_t end = std::min(D, i + (i == 0 ? 8 : 16));
    for (; i < end; i += 8) {
      v8 x, y;
      std::memcpy(&x, a + i, sizeof x);
      std::memcpy(&y, b + i, sizeof y);
      const v8 d = x - y;
      acc += d * d;
    }
    const float s = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
    if (s > bound) return s;
  }
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
#else
  float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  std::size_t i = 0;
  while (i < D) {
    const std::size_t end = std::min(D, i + (i == 0 ? 8 : 16));
    for (; i < end; i += 8)
      for (std::size_t k = 0; k < 8; ++k) {
        const float d = a[i + k] - b[i + k];
        acc[k] += d * d;
      }
    const float s = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
    if (s > bound) return s;
  }
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
#endif
}

/// A set of D-float vectors, row-major, rows padded to a multiple of 8 floats with zeros.
struct Matrix {
  std::size_t rows = 0, dim = 0, stride = 0;
  std::vector<float> data;
  Matrix() = default;
  Matrix(std::size_t n, std::size_t d) : rows(n), dim(d), stride((d + 7) / 8 * 8), data(n * stride, 0.0f) {}
  float* row(std::size_t i) noexcept { return data.data() + i * stride; }
  const float* row(std::size_t i) const noexcept { return data.data() + i * stride; }
};

struct Match {
  std::uint32_t index = 0;
  float d2 = std::numeric_limits<float>::infinity();
};

/// Exhaustive nearest row of `c` to x, ties to the lower index.
inline Match nearest_exhaustive(const Matrix& c, const float* x, Match best = {}) noexcept {
  for (std::size_t k = 0; k < c.rows; ++k) {
    const float d = dist2(x, c.row(k), c.stride, best.d2);
    if (d < best.d2 || (d == best.d2 && k < best.index)) best = {static_cast<std::uint32_t>(k), d};
  }
  return best;
}

/// Items grouped by label, stably: members of group g are order[start[g] .. start[g + 1]), in
/// item order (a counting sort; labels below `groups`).
struct Groups {
  std::vector<std::uint32_t> start, order;
};
inline Groups group_by(std::span<const std::uint32_t> label, std::size_t groups) {
  Groups g;
  g.start.assign(groups + 1, 0);
  g.order.resize(label.size());
  for (auto l : label) ++g.start[l + 1];
  for (std::size_t k = 0; k < groups; ++k) g.start[k + 1] += g.start[k];
  std::vector<std::uint32_t> fill(g.start.begin(), g.start.end() - 1);
  for (std::size_t i = 0; i < label.size(); ++i) g.order[fill[label[i]]++] = static_cast<std::uint32_t>(i);
  return g;
}

/// One Lloyd update: each row q of `centres` to the mean (summed in double, in item order) of the
/// n vectors row(i) whose label(i) is q; a centre that no vector is labelled with stays put.
template <class Row, class Label>
void move_to_means(std::size_t n, const Row& row, const Label& label, Matrix& centres) {
  const std::size_t D = centres.dim;
  std::vector<double> sum(centres.rows * D, 0.0);
  std::vector<std::size_t> count(centres.rows, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t q = label(i);
    ++count[q];
    const float* v = row(i);
    for (std::size_t j = 0; j < D; ++j) sum[q * D + j] += v[j];
  }
  for (std::size_t q = 0; q < centres.rows; ++q)
    if (count[q])
      for (std::size_t j = 0; j < D; ++j) centres.row(q)[j] = static_cast<float>(sum[q * D + j] / double(count[q]));
}

/// The inverted file over a codebook: cells around coarse centres, each listing its codewords.
struct InvertedFile {
  Matrix centres;                                  ///< the coarse centres, then those split off
  std::size_t base = 0;                            ///< coarse centres (set by the first build)
  std::vector<std::uint32_t> cell_start, members;  ///< members of cell c: [cell_start[c], cell_start[c+1])
  Matrix grouped;                                  ///< the codewords, in members order

  /// Groups codebook `c` around `centres`: one coarse Lloyd step (warm-started across calls),
  /// cells of more than twice the mean number of codewords split (k-means on their codewords),
  /// then each codeword into the cell of its nearest centre.
  template <class E>
  void build(const Matrix& c, const E& exec) {
    if (base == 0) base = centres.rows;
    if (centres.rows != base) {  // drop the last call's split centres
      centres.rows = base;
      centres.data.resize(base * centres.stride);
    }
    std::size_t nc = centres.rows;
    std::vector<std::uint32_t> cell(c.rows);
    auto assign = [&] {
      parallel_for(exec, c.rows, 256, [&](std::size_t b, std::size_t e) {
        for (std::size_t k = b; k < e; ++k) cell[k] = nearest_exhaustive(centres, c.row(k)).index;
      });
    };
    // one coarse Lloyd step (centres to the mean of their codewords), then the final grouping:
    // every codeword lies in the cell of its nearest centre, so a block equal to a codeword
    // always finds it in the first cell it visits
    assign();
    move_to_means(c.rows, [&](std::size_t k) { return c.row(k); }, [&](std::size_t k) { return cell[k]; }, centres);
    assign();
    // Split crowded cells: the coarse centres follow the training blocks, the codewords the
    // distortion, so one cell can hold thousands of codewords (an eighth of the codebook in a
    // radiance field), each of which a query landing there would compare.
    {
      const std::size_t target = std::max<std::size_t>(8, (c.rows + nc - 1) / nc);
      const Groups by = group_by(cell, nc);
      std::vector<float> extra;  // rows of the new centres
      for (std::size_t q = 0; q < nc; ++q) {
        const std::size_t n = by.start[q + 1] - by.start[q];
        if (n <= 2 * target) continue;
        const std::size_t m = (n + target - 1) / target;
        Matrix sub(m, c.dim);
        for (std::size_t j = 0; j < m; ++j) std::copy_n(c.row(by.order[by.start[q] + j * n / m]), c.stride, sub.row(j));
        std::vector<std::uint32_t> own(n);
        const auto member = [&](std::size_t i) { return c.row(by.order[by.start[q] + i]); };
        for (int step = 0; step < 4; ++step) {
          for (std::size_t i = 0; i < n; ++i) own[i] = nearest_exhaustive(sub, member(i)).index;
          move_to_means(n, member, [&](std::size_t i) { return own[i]; }, sub);
        }
        std::copy_n(sub.row(0), c.stride, centres.row(q));
        for (std::size_t j = 1; j < m; ++j) extra.insert(extra.end(), sub.row(j), sub.row(j) + c.stride);
      }
      if (!extra.empty()) {
        centres.data.insert(centres.data.end(), extra.begin(), extra.end());
        centres.rows += extra.size() / centres.stride;
        nc = centres.rows;
        assign();
      }
    }
    Groups byc = group_by(cell, nc);
    cell_start = std::move(byc.start);
    const std::vector<std::uint32_t> all = std::move(byc.order);
    // Drop exact duplicates of a lower-numbered codeword: they never win (ties go to the lower
    // index), and a codebook larger than the data's distinct blocks holds many of them, which
    // would make one cell huge.
    auto hash = [&](std::uint32_t k) {
      std::uint64_t h = 1469598103934665603ull;
      const auto* b = reinterpret_cast<const unsigned char*>(c.row(k));
      for (std::size_t i = 0; i < c.stride * sizeof(float); ++i) h = (h ^ b[i]) * 1099511628211ull;
      return h;
    };
    std::vector<std::uint64_t> hashes(c.rows);
    parallel_for(exec, c.rows, 1024, [&](std::size_t b, std::size_t e) {
      for (std::size_t k = b; k < e; ++k) hashes[k] = hash(static_cast<std::uint32_t>(k));
    });
    members.clear();
    members.reserve(c.rows);
    std::vector<std::uint32_t> new_start(nc + 1, 0), run;
    for (std::size_t q = 0; q < nc; ++q) {
      run.assign(all.begin() + cell_start[q], all.begin() + cell_start[q + 1]);
      std::sort(run.begin(), run.end(), [&](std::uint32_t a, std::uint32_t b) {
        return hashes[a] < hashes[b] || (hashes[a] == hashes[b] && a < b);
      });
      const std::size_t first = members.size();
      for (std::size_t i = 0; i < run.size(); ++i) {
        bool dup = false;
        for (std::size_t j = i; j-- > 0 && hashes[run[j]] == hashes[run[i]];)
          if (std::memcmp(c.row(run[j]), c.row(run[i]), c.stride * sizeof(float)) == 0) {
            dup = true;
            break;
          }
        if (!dup) members.push_back(run[i]);
      }
      std::sort(members.begin() + static_cast<std::ptrdiff_t>(first), members.end());
      new_start[q + 1] = static_cast<std::uint32_t>(members.size());
    }
    grouped = Matrix(members.size(), c.dim);
    for (std::size_t i = 0; i < members.size(); ++i) std::copy_n(c.row(members[i]), c.stride, grouped.row(i));
    cell_start = std::move(new_start);
  }

  static constexpr std::size_t max_cells = 64;

  /// The cells search() visits for x, nearest first, into cells[0, n) (n returned, at most
  /// max_cells): the cells nearest to x until `budget` codewords are in them (whole cells; at
  /// least 2). A budget in codewords rather than a number of cells bounds the work when cells
  /// are uneven.
  std::size_t probe_cells(const float* x, std::size_t budget, std::uint32_t* cells) const noexcept {
    const std::size_t keep = std::min(centres.rows, max_cells);
    std::pair<float, std::uint32_t> near[max_cells];
    std::size_t have = 0;
    for (std::size_t q = 0; q < centres.rows; ++q) {
      if (cell_start[q + 1] == cell_start[q]) continue;  // empty cell
      const float bound = have == keep ? near[have - 1].first : std::numeric_limits<float>::infinity();
      const float d = dist2(x, centres.row(q), centres.stride, bound);
      if (have == keep && !(d < bound)) continue;
      std::size_t i = have == keep ? have - 1 : have++;
      while (i > 0 && near[i - 1].first > d) {
        near[i] = near[i - 1];
        --i;
      }
      near[i] = {d, static_cast<std::uint32_t>(q)};
    }
    std::size_t visited = 0, n = 0;
    for (std::size_t p = 0; p < have && (visited < budget || p < 2); ++p) {
      cells[n++] = near[p].second;
      visited += cell_start[near[p].second + 1] - cell_start[near[p].second];
    }
    return n;
  }

  /// Compares x with the codewords of cell q, keeping the nearest in best (ties: lower index).
  void scan(std::uint32_t q, const float* x, Match& best) const noexcept {
    for (std::size_t i = cell_start[q]; i < cell_start[q + 1]; ++i) {
      const float d = dist2(x, grouped.row(i), grouped.stride, best.d2);
      const std::uint32_t k = members[i];
      if (d < best.d2 || (d == best.d2 && k < best.index)) best = {k, d};
    }
  }

  /// The nearest codeword among x's probe cells, or `best` if none is closer.
  Match search(const float* x, std::size_t budget, Match best) const noexcept {
    std::uint32_t cells[max_cells];
    const std::size_t n = probe_cells(x, budget, cells);
    for (std::size_t p = 0; p < n; ++p) scan(cells[p], x, best);
    return best;
  }

  /// search() for n queries at once, row(j) the j-th, best[j] its start and then its result:
  /// the same results (the nearest over the same cells, ties to the lower index, whatever the
  /// order of the comparisons), computed cell by cell: every query's nearest cell first (a tight
  /// bound for the partial distances), then the rest, each cell's codewords read once for all
  /// the queries that probe it rather than once per query (the codebook outgrows the caches).
  template <class Row>
  void search_batch(std::size_t n, const Row& row, std::size_t budget, Match* best) const {
    const std::size_t nc = centres.rows;
    std::vector<std::uint32_t> cells(n * max_cells), count(n);
    for (std::size_t j = 0; j < n; ++j) count[j] = static_cast<std::uint32_t>(probe_cells(row(j), budget, &cells[j * max_cells]));
    std::vector<std::uint32_t> who, cell;  // (query, cell) pairs of a phase, grouped by cell
    for (const bool first : {true, false}) {
      who.clear();
      cell.clear();
      for (std::size_t j = 0; j < n; ++j)
        for (std::size_t p = first ? 0 : 1; p < (first ? std::min<std::size_t>(1, count[j]) : count[j]); ++p) {
          who.push_back(static_cast<std::uint32_t>(j));
          cell.push_back(cells[j * max_cells + p]);
        }
      const Groups by = group_by(cell, nc);
      for (std::size_t q = 0; q < nc; ++q)
        for (std::size_t m = by.start[q]; m < by.start[q + 1]; ++m) {
          const std::uint32_t j = who[by.order[m]];
          scan(static_cast<std::uint32_t>(q), row(j), best[j]);
        }
    }
  }
};

/// The principal axes of a set of vectors: training and search run in these coordinates
/// (x' = R (x - mean), R orthonormal, rows by decreasing variance), where distances are the same
/// but the leading coordinates carry most of them, so the partial distance search gives up after
/// the first 16 on most codewords.
struct Pca {
  std::size_t dim = 0, stride = 0;
  std::vector<double> mean;
  std::vector<float> r;  ///< dim x dim, row i = axis i
  void rotate(const float* v, float* out) const noexcept {
    for (std::size_t i = 0; i < dim; ++i) {
      double a = 0.0;
      for (std::size_t j = 0; j < dim; ++j) a += double(r[i * dim + j]) * (double(v[j]) - mean[j]);
      out[i] = static_cast<float>(a);
    }
    for (std::size_t i = dim; i < stride; ++i) out[i] = 0.0f;
  }
  void unrotate(const float* v, float* out) const noexcept {
    for (std::size_t j = 0; j < dim; ++j) {
      double a = mean[j];
      for (std::size_t i = 0; i < dim; ++i) a += double(r[i * dim + j]) * double(v[i]);
      out[j] = static_cast<float>(a);
    }
    for (std::size_t j = dim; j < stride; ++j) out[j] = 0.0f;
  }
};

/// Mean and principal axes of the rows of x (covariance summed per fixed chunk, then over
/// chunks in order: independent of threads; eigenvectors by cyclic Jacobi rotations).
template <class E>
Pca fit_pca(const Matrix& x, const E& exec) {
  const std::size_t D = x.dim, n = x.rows;
  Pca p;
  p.dim = D;
  p.stride = x.stride;
  p.mean.assign(D, 0.0);
  constexpr std::size_t chunk = 4096;
  const std::size_t n_chunks = (n + chunk - 1) / chunk;
  std::vector<double> part_mean(n_chunks * D, 0.0), part_cov(n_chunks * D * D, 0.0);
  parallel_for(exec, n_chunks, 1, [&](std::size_t cb, std::size_t ce) {
    for (std::size_t ch = cb; ch < ce; ++ch)
      for (std::size_t i = ch * chunk; i < std::min(n, (ch + 1) * chunk); ++i)
        for (std::size_t a = 0; a < D; ++a) part_mean[ch * D + a] += x.row(i)[a];
  });
  for (std::size_t ch = 0; ch < n_chunks; ++ch)
    for (std::size_t a = 0; a < D; ++a) p.mean[a] += part_mean[ch * D + a];
  for (auto& m : p.mean) m /= double(std::max<std::size_t>(n, 1));
  parallel_for(exec, n_chunks, 1, [&](std::size_t cb, std::size_t ce) {
    std::vector<double> v(D);
    for (std::size_t ch = cb; ch < ce; ++ch)
      for (std::size_t i = ch * chunk; i < std::min(n, (ch + 1) * chunk); ++i) {
        for (std::size_t a = 0; a < D; ++a) v[a] = x.row(i)[a] - p.mean[a];
        double* c = part_cov.data() + ch * D * D;
        for (std::size_t a = 0; a < D; ++a)
          for (std::size_t b = a; b < D; ++b) c[a * D + b] += v[a] * v[b];
      }
  });
  std::vector<double> A(D * D, 0.0), V(D * D, 0.0);
  for (std::size_t ch = 0; ch < n_chunks; ++ch)
    for (std::size_t a = 0; a < D; ++a)
      for (std::size_t b = a; b < D; ++b) A[a * D + b] += part_cov[ch * D * D + a * D + b];
  for (std::size_t a = 0; a < D; ++a)
    for (std::size_t b = 0; b < a; ++b) A[a * D + b] = A[b * D + a];
  for (std::size_t a = 0; a < D; ++a) V[a * D + a] = 1.0;
  for (int sweep = 0; sweep < 60; ++sweep) {
    double off = 0.0, diag = 0.0;
    for (std::size_t a = 0; a < D; ++a) {
      diag += A[a * D + a] * A[a * D + a];
      for (std::size_t b = a + 1; b < D; ++b) off += A[a * D + b] * A[a * D + b];
    }
    if (!(off > 1e-24 * diag)) break;
    for (std::size_t a = 0; a < D; ++a)
      for (std::size_t b = a + 1; b < D; ++b) {
        const double apq = A[a * D + b];
        if (std::abs(apq) < 1e-300) continue;
        const double theta = (A[b * D + b] - A[a * D + a]) / (2.0 * apq);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double cs = 1.0 / std::sqrt(t * t + 1.0), sn = t * cs;
        for (std::size_t k = 0; k < D; ++k) {  // columns a, b
          const double ka = A[k * D + a], kb = A[k * D + b];
          A[k * D + a] = cs * ka - sn * kb;
          A[k * D + b] = sn * ka + cs * kb;
        }
        for (std::size_t k = 0; k < D; ++k) {  // rows a, b
          const double ak = A[a * D + k], bk = A[b * D + k];
          A[a * D + k] = cs * ak - sn * bk;
          A[b * D + k] = sn * ak + cs * bk;
        }
        for (std::size_t k = 0; k < D; ++k) {
          const double ka = V[k * D + a], kb = V[k * D + b];
          V[k * D + a] = cs * ka - sn * kb;
          V[k * D + b] = sn * ka + cs * kb;
        }
      }
  }
  std::vector<std::size_t> order(D);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return A[a * D + a] > A[b * D + b]; });
  p.r.assign(D * D, 0.0f);
  for (std::size_t i = 0; i < D; ++i)
    for (std::size_t j = 0; j < D; ++j) p.r[i * D + j] = static_cast<float>(V[j * D + order[i]]);
  return p;
}

/// k-means++ seeding of k rows of `c` from the rows `pool` of `x` (indices into x), drawing with
/// `rng`. Returns how many distinct codewords it could seed (fewer than k when the pool has
/// fewer distinct vectors; the rest are copies of the first).
inline std::size_t kmeanspp(const Matrix& x, std::span<const std::uint32_t> pool, Matrix& c, std::size_t first_row,
                            std::size_t k, std::mt19937_64& rng) {
  if (k == 0 || pool.empty()) return 0;
  std::vector<float> d2(pool.size(), std::numeric_limits<float>::infinity());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::size_t pick = std::uniform_int_distribution<std::size_t>(0, pool.size() - 1)(rng);
  std::size_t seeded = 0;
  for (; seeded < k; ++seeded) {
    const float* chosen = x.row(pool[pick]);
    std::copy_n(chosen, x.stride, c.row(first_row + seeded));
    double total = 0.0;
    for (std::size_t i = 0; i < pool.size(); ++i) {
      const float d = dist2(x.row(pool[i]), chosen, x.stride, d2[i]);
      if (d < d2[i]) d2[i] = d;
      total += d2[i];
    }
    if (seeded + 1 == k) {
      ++seeded;
      break;
    }
    if (!(total > 0.0)) {  // every pool vector is a codeword already
      ++seeded;
      break;
    }
    double r = unit(rng) * total;
    pick = pool.size() - 1;
    for (std::size_t i = 0; i < pool.size(); ++i) {
      r -= d2[i];
      if (r < 0.0 && d2[i] > 0.0f) {
        pick = i;
        break;
      }
    }
    while (pick > 0 && !(d2[pick] > 0.0f)) --pick;  // rounding at the end: never re-pick a codeword
  }
  for (std::size_t i = seeded; i < k; ++i) std::copy_n(c.row(first_row), c.stride, c.row(first_row + i));
  return seeded;
}

}  // namespace detail::vq

/// Compresses a field into a Vq field (see the file comment). @throws Error when the codebook
/// size is 0 or beyond the index type.
template <std::unsigned_integral I = std::uint16_t, class Shape = CubicBlock<2>, SampleType S, Parameterization P,
          class B, ExecutionPolicy E = Parallel>
LightField<S, P, Vq<I, Shape>> compress(const LightField<S, P, B>& field, const VqOptions& opt = {},
                                        VqReport* report = nullptr, const E& exec = {}) {
  using namespace detail::vq;
  using Out = typename Vq<I, Shape>::template storage<S, P::rank>;
  using T = sample_traits<S>;
  constexpr std::size_t R = P::rank;
  constexpr std::size_t N = T::channels;
  constexpr std::size_t V = Out::block_volume;
  const auto clock_start = std::chrono::steady_clock::now();
  auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start).count(); };

  Out out(field.extents(), opt.codebook_size);  // throws on a bad codebook size
  const Extents<R> e = field.extents();
  const Extents<R> nb = out.block_extents();
  const std::size_t n_blocks = out.block_count();
  const std::size_t D = V * N;
  // the coverage channel scaled by sqrt(weight) in every vector (blocks, codewords), so squared
  // distances weight its error; unscaled when a codeword is stored
  if (!(opt.coverage_weight > 0.0f) || !std::isfinite(opt.coverage_weight)) {
    std::ostringstream m;
    m << "lightslab::compress: coverage_weight must be a positive finite number, not " << opt.coverage_weight;
    throw Error(m.str());
  }
  constexpr std::size_t cov_ch = T::has_coverage ? N - 1 : N;  // N: no coverage channel
  const float cov_scale = std::sqrt(opt.coverage_weight);

  // block b's vector: its samples' accumulators in parity order, clamped to the grid
  auto block_vector = [&](std::size_t b, float* dst) {
    Extents<R> bi;
    std::size_t rest = b;
    for (std::size_t d = 0; d < R; ++d) {
      bi[d] = static_cast<std::uint32_t>(rest % nb[d]);
      rest /= nb[d];
    }
    Extents<R> o{};
    for (std::size_t p = 0; p < V; ++p) {
      Extents<R> idx;
      for (std::size_t d = 0; d < R; ++d) idx[d] = std::min(bi[d] * Out::block[d] + o[d], e[d] - 1);
      const auto a = T::load(field.storage().fetch(idx));
      for (std::size_t c = 0; c < N; ++c) dst[p * N + c] = a[c];
      if constexpr (cov_ch < N) dst[p * N + cov_ch] *= cov_scale;
      for (std::size_t d = 0; d < R; ++d) {
        if (++o[d] < Out::block[d]) break;
        o[d] = 0;
      }
    }
  };

  // ---- zero blocks --------------------------------------------------------------------------
  // blocks whose vector is all zeros (every ray missed: coverage 0; black radiance) get a
  // codeword of their own, exactly zero, kept out of training and search
  std::vector<std::uint8_t> zero(opt.zero_codeword && opt.codebook_size >= 2 ? n_blocks : 0, 0);
  if (!zero.empty()) {
    parallel_for(exec, n_blocks, 4096, [&](std::size_t b0, std::size_t b1) {
      std::vector<float> v(D);
      for (std::size_t b = b0; b < b1; ++b) {
        block_vector(b, v.data());
        zero[b] = std::all_of(v.begin(), v.end(), [](float f) { return f == 0.0f; }) ? 1 : 0;
      }
    });
  }
  const std::size_t n_zero = static_cast<std::size_t>(std::count(zero.begin(), zero.end(), std::uint8_t{1}));
  if (n_zero == 0) zero.clear();
  const std::size_t reserved = n_zero > 0 ? 1 : 0;
  const std::size_t K = opt.codebook_size - reserved;  // trained codewords 0..K-1; K: the zero one
  const std::size_t n_cand = n_blocks - n_zero;       // blocks to train on and search for
  std::vector<std::uint32_t> cand;                     // their ids, where some blocks are zero
  if (reserved) {
    cand.reserve(n_cand);
    for (std::size_t b = 0; b < n_blocks; ++b)
      if (!zero[b]) cand.push_back(static_cast<std::uint32_t>(b));
  }
  auto cand_id = [&](std::size_t i) { return reserved ? cand[i] : static_cast<std::uint32_t>(i); };
  if (reserved) {
    std::vector<S> z(V, T::store(Accum<N>{}));
    out.set_codeword(K, z);
  }
  if (n_cand == 0) {  // a zero field: every block on the zero codeword (every codeword is zero)
    for (auto& i : out.indices()) i = static_cast<I>(K);
    if (report) {
      *report = VqReport{};
      report->blocks = n_blocks;
      report->zero_blocks = n_zero;
      report->codebook_size = opt.codebook_size;
      report->dimension = D;
      report->distortion = {0.0};  // exact
    }
    return LightField<S, P, Vq<I, Shape>>(field.param(), std::move(out));
  }

  // ---- the training sample -------------------------------------------------------------------
  std::mt19937_64 rng(opt.seed);
  const std::size_t n_train =
      std::min(n_cand, opt.training_blocks ? opt.training_blocks : std::max<std::size_t>(std::size_t{1} << 18, 4 * K));
  std::vector<std::uint32_t> train_ids(n_train);
  if (n_train == n_cand) {
    for (std::size_t i = 0; i < n_train; ++i) train_ids[i] = cand_id(i);
  } else {  // Floyd's sampling without replacement, then sorted (block order: coherent reads)
    std::vector<bool> taken(n_cand, false);
    for (std::size_t j = n_cand - n_train; j < n_cand; ++j) {
      std::size_t t = std::uniform_int_distribution<std::size_t>(0, j)(rng);
      if (taken[t]) t = j;
      taken[t] = true;
    }
    std::size_t w = 0;
    for (std::size_t i = 0; i < n_cand; ++i)
      if (taken[i]) train_ids[w++] = cand_id(i);
  }
  Matrix x(n_train, D);
  parallel_for(exec, n_train, 1024, [&](std::size_t b, std::size_t end) {
    for (std::size_t i = b; i < end; ++i) block_vector(train_ids[i], x.row(i));
  });
  // training and search in principal coordinates (distances unchanged, partial sums decisive early);
  // the blocks in the field's own coordinates are kept for the final codewords
  const Matrix x0 = x;
  const Pca pca = fit_pca(x, exec);
  parallel_for(exec, n_train, 1024, [&](std::size_t b, std::size_t end) {
    std::vector<float> t(x.stride);
    for (std::size_t i = b; i < end; ++i) {
      pca.rotate(x.row(i), t.data());
      std::copy_n(t.data(), x.stride, x.row(i));
    }
  });

  const bool pruned = opt.search == VqSearch::pruned || (opt.search == VqSearch::automatic && K > 1024);
  const std::size_t n_cells = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(std::sqrt(double(K)))));
  const unsigned total_iterations = std::max(1u, opt.max_iterations);
  // work estimate for progress: seeding ~ 1 iteration, each iteration 1, encoding n_blocks / n_train
  const double work_total = 2.0 + total_iterations + static_cast<double>(n_blocks) / static_cast<double>(n_train);
  VqReport rep;
  rep.blocks = n_blocks;
  rep.training_blocks = n_train;
  rep.codebook_size = opt.codebook_size;
  rep.zero_blocks = n_zero;
  rep.dimension = D;
  rep.pruned = pruned;
  auto tell = [&](std::string_view stage, unsigned it, double work_done) {
    if (!opt.progress) return;
    VqProgress p;
    p.stage = stage;
    p.iteration = it;
    p.max_iterations = total_iterations;
    p.fraction = std::clamp(work_done / work_total, 0.0, 1.0);
    p.seconds = seconds();
    p.seconds_left = p.fraction > 0.0 ? p.seconds * (1.0 - p.fraction) / p.fraction : 0.0;
    p.distortion = rep.distortion.empty() ? 0.0 : rep.distortion.back();
    opt.progress(p);
  };
  tell("seeding", 0, 0.0);

  // ---- seeding ----------------------------------------------------------------------------------
  Matrix c(K, D);
  InvertedFile ivf;
  if (n_train <= K) {  // every training block can be a codeword of its own
    for (std::size_t k = 0; k < K; ++k) std::copy_n(x.row(k < n_train ? k : 0), x.stride, c.row(k));
  } else if (!pruned || n_cells < 2) {
    // k-means++ over an evenly spaced pool of at most max(16 K, 8192) training blocks
    const std::size_t n_pool = std::min(n_train, std::max<std::size_t>(16 * K, 8192));
    std::vector<std::uint32_t> pool(n_pool);
    for (std::size_t i = 0; i < n_pool; ++i) pool[i] = static_cast<std::uint32_t>(i * n_train / n_pool);
    kmeanspp(x, pool, c, 0, K, rng);
  } else {
    // coarse centres by k-means++ over every training block and a few Lloyd steps (seeding
    // them from a pool of 64 blocks a cell instead was faster, but the cells were worse: the
    // pruned search's encoding lost 0.27 dB against exhaustive search, bench/vq_bench K = 2^16)
    ivf.centres = Matrix(n_cells, D);
    {
      std::vector<std::uint32_t> all(n_train);
      std::iota(all.begin(), all.end(), 0u);
      kmeanspp(x, all, ivf.centres, 0, n_cells, rng);
    }
    std::vector<std::uint32_t> cell(n_train);
    for (int step = 0; step < 4; ++step) {
      parallel_for(exec, n_train, 1024, [&](std::size_t b, std::size_t end) {
        for (std::size_t i = b; i < end; ++i) cell[i] = nearest_exhaustive(ivf.centres, x.row(i)).index;
      });
      move_to_means(n_train, [&](std::size_t i) { return x.row(i); }, [&](std::size_t i) { return cell[i]; },
                    ivf.centres);
    }
    // members and distortion of each cell
    std::vector<std::vector<std::uint32_t>> pools(n_cells);
    std::vector<double> cell_d(n_cells, 0.0);
    for (std::size_t i = 0; i < n_train; ++i) {
      pools[cell[i]].push_back(static_cast<std::uint32_t>(i));
      cell_d[cell[i]] += dist2(x.row(i), ivf.centres.row(cell[i]), D, std::numeric_limits<float>::infinity());
    }
    // shares of K in proportion to distortion (largest remainder), at least 1 for a non-empty
    // cell, at most its member count; what cannot be placed goes to the cells with room
    std::vector<std::size_t> share(n_cells, 0);
    const double dtot = std::accumulate(cell_d.begin(), cell_d.end(), 0.0);
    std::size_t placed = 0;
    std::vector<std::pair<double, std::size_t>> rem;
    for (std::size_t q = 0; q < n_cells; ++q) {
      if (pools[q].empty()) continue;
      const double want = dtot > 0.0 ? double(K) * cell_d[q] / dtot : double(K) / double(n_cells);
      share[q] = std::clamp<std::size_t>(static_cast<std::size_t>(want), 1, pools[q].size());
      placed += share[q];
      rem.push_back({want - std::floor(want), q});
    }
    std::stable_sort(rem.begin(), rem.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    while (placed > K) {  // too many minimum shares: trim the largest
      const auto q = static_cast<std::size_t>(std::max_element(share.begin(), share.end()) - share.begin());
      --share[q];
      --placed;
    }
    for (bool progress_made = true; placed < K && progress_made;) {
      progress_made = false;
      for (const auto& [r, q] : rem) {
        if (placed == K) break;
        if (share[q] < pools[q].size()) {
          ++share[q];
          ++placed;
          progress_made = true;
        }
      }
    }
    // each cell seeds its share from its own generator (seed, cell): in parallel, deterministic
    std::vector<std::size_t> first(n_cells + 1, 0);
    for (std::size_t q = 0; q < n_cells; ++q) first[q + 1] = first[q] + share[q];
    const std::uint64_t cell_seed = rng();
    parallel_for(exec, n_cells, 4, [&](std::size_t qb, std::size_t qe) {
      for (std::size_t q = qb; q < qe; ++q) {
        if (!share[q]) continue;
        std::mt19937_64 cell_rng(cell_seed + 0x9e3779b97f4a7c15ull * (q + 1));
        // k-means++ costs pool x share distances: seed from at most max(4 share, 256) of the
        // cell's blocks, evenly spaced, so that one big cell cannot dominate
        const std::size_t cap = std::max<std::size_t>(4 * share[q], 256);
        if (pools[q].size() > cap) {
          std::vector<std::uint32_t> sub(cap);
          for (std::size_t i = 0; i < cap; ++i) sub[i] = pools[q][i * pools[q].size() / cap];
          kmeanspp(x, sub, c, first[q], share[q], cell_rng);
        } else {
          kmeanspp(x, pools[q], c, first[q], share[q], cell_rng);
        }
      }
    });
    for (std::size_t row = first[n_cells]; row < K; ++row) std::copy_n(c.row(0), c.stride, c.row(row));
  }
  if (pruned && ivf.centres.rows == 0) {
    ivf.centres = Matrix(n_cells, D);
    for (std::size_t q = 0; q < n_cells; ++q) std::copy_n(c.row(q * K / n_cells), c.stride, ivf.centres.row(q));
  }
  rep.seed_seconds = seconds();

  // ---- Lloyd iterations -----------------------------------------------------------------------
  const std::size_t budget = std::max<std::size_t>(1, opt.probes * ((K + n_cells - 1) / n_cells));
  auto search = [&](const float* v, Match start) {
    return pruned ? ivf.search(v, budget, start) : nearest_exhaustive(c, v, start);
  };
  constexpr std::size_t chunk = 2048;  // fixed chunks: sums in an order independent of threads
  const std::size_t n_chunks = (n_train + chunk - 1) / chunk;
  std::vector<std::uint32_t> assign(n_train, 0);
  std::vector<float> dist(n_train, 0.0f);
  bool have_assignment = false;
  double previous = std::numeric_limits<double>::infinity();
  for (unsigned it = 0; it <= total_iterations; ++it) {
    if (pruned) ivf.build(c, exec);
    std::vector<double> partial(n_chunks, 0.0);
    parallel_for(exec, n_chunks, 1, [&](std::size_t cb, std::size_t ce) {
      std::vector<Match> found(chunk);
      for (std::size_t ch = cb; ch < ce; ++ch) {
        const std::size_t i0 = ch * chunk, i1 = std::min(n_train, (ch + 1) * chunk);
        for (std::size_t i = i0; i < i1; ++i)
          found[i - i0] = have_assignment ? Match{assign[i], dist2(x.row(i), c.row(assign[i]), c.stride,
                                                                   std::numeric_limits<float>::infinity())}
                                          : Match{};
        if (pruned)
          ivf.search_batch(i1 - i0, [&](std::size_t j) { return x.row(i0 + j); }, budget, found.data());
        else
          for (std::size_t i = i0; i < i1; ++i) found[i - i0] = nearest_exhaustive(c, x.row(i), found[i - i0]);
        double s = 0.0;
        for (std::size_t i = i0; i < i1; ++i) {
          assign[i] = found[i - i0].index;
          dist[i] = found[i - i0].d2;
          s += found[i - i0].d2;
        }
        partial[ch] = s;
      }
    });
    have_assignment = true;
    const double d = std::accumulate(partial.begin(), partial.end(), 0.0) / (double(n_train) * double(D));
    rep.distortion.push_back(d);
    tell("training", it, 1.0 + it);
    if (it == total_iterations) break;
    if (it > 0 && previous - d <= opt.min_improvement * previous) break;
    previous = d;
    // update: each codeword to the mean of its blocks, in block order
    const Groups by_codeword = group_by(assign, K);
    const std::vector<std::uint32_t>& start = by_codeword.start;
    const std::vector<std::uint32_t>& order = by_codeword.order;
    parallel_for(exec, K, 256, [&](std::size_t kb, std::size_t ke) {
      std::vector<double> sum(D);
      std::vector<float> mean(c.stride, 0.0f);
      for (std::size_t k = kb; k < ke; ++k) {
        const std::size_t n = start[k + 1] - start[k];
        if (n == 0) continue;
        std::fill(sum.begin(), sum.end(), 0.0);
        for (std::size_t m = start[k]; m < start[k + 1]; ++m)
          for (std::size_t j = 0; j < D; ++j) sum[j] += x.row(order[m])[j];
        for (std::size_t j = 0; j < D; ++j) mean[j] = static_cast<float>(sum[j] / double(n));
        // the mean is optimal in exact arithmetic; keep the old codeword where float rounding
        // would make the members' distortion grow
        double before = 0.0, after = 0.0;
        for (std::size_t m = start[k]; m < start[k + 1]; ++m) {
          before += dist[order[m]];
          after += dist2(x.row(order[m]), mean.data(), c.stride, std::numeric_limits<float>::infinity());
        }
        if (after <= before) std::copy_n(mean.data(), c.stride, c.row(k));
      }
    });
    // empty codewords: to the blocks farthest from their codewords (distinct ones, ties by index)
    std::vector<std::uint32_t> empty;
    for (std::size_t k = 0; k < K; ++k)
      if (start[k + 1] == start[k]) empty.push_back(static_cast<std::uint32_t>(k));
    if (!empty.empty()) {
      std::vector<std::uint32_t> far(n_train);
      std::iota(far.begin(), far.end(), 0u);
      const std::size_t m = std::min(empty.size(), n_train);
      std::partial_sort(far.begin(), far.begin() + static_cast<std::ptrdiff_t>(m), far.end(),
                        [&](std::uint32_t a, std::uint32_t b) { return dist[a] > dist[b] || (dist[a] == dist[b] && a < b); });
      for (std::size_t j = 0; j < m; ++j) {
        if (!(dist[far[j]] > 0.0f)) break;  // nothing left to improve
        std::copy_n(x.row(far[j]), x.stride, c.row(empty[j]));
        ++rep.reseeded;
      }
    }
  }
  rep.train_seconds = seconds() - rep.seed_seconds;

  // ---- encoding, against the codewords as stored --------------------------------------------------
  Matrix cq(K, D);  // the codewords as stored, in the field's own coordinates
  {
    // each codeword: the mean of its training blocks in the field's own coordinates (exact where
    // they are all equal, which rotating back would not be); unused ones rotated back
    const Groups by_codeword = group_by(assign, K);
    const std::vector<std::uint32_t>& start = by_codeword.start;
    const std::vector<std::uint32_t>& order = by_codeword.order;
    std::vector<S> samples(V);
    std::vector<float> orig(c.stride);
    std::vector<double> sum(D);
    for (std::size_t k = 0; k < K; ++k) {
      const std::size_t n = start[k + 1] - start[k];
      if (n == 0) {
        pca.unrotate(c.row(k), orig.data());
      } else {
        std::fill(sum.begin(), sum.end(), 0.0);
        for (std::size_t m = start[k]; m < start[k + 1]; ++m)
          for (std::size_t j = 0; j < D; ++j) sum[j] += x0.row(order[m])[j];
        for (std::size_t j = 0; j < D; ++j) orig[j] = static_cast<float>(sum[j] / double(n));
      }
      for (std::size_t p = 0; p < V; ++p) {
        Accum<N> a;
        for (std::size_t ch = 0; ch < N; ++ch) a[ch] = orig[p * N + ch];
        if constexpr (cov_ch < N) a[cov_ch] /= cov_scale;
        samples[p] = T::store(a);
        const auto back = T::load(samples[p]);
        for (std::size_t ch = 0; ch < N; ++ch) cq.row(k)[p * N + ch] = back[ch];
        if constexpr (cov_ch < N) cq.row(k)[p * N + cov_ch] *= cov_scale;
      }
      out.set_codeword(k, samples);
      pca.rotate(cq.row(k), c.row(k));
    }
  }
  if (opt.order_codewords && K > 1) {
    // renumber: codeword j becomes the one of rank j in the first principal coordinate (the
    // rotated c's coordinate 0; ties in the trained order), the stored codewords and both
    // matrices alike; the encoding below then assigns the new numbers
    std::vector<std::uint32_t> rank(K);
    std::iota(rank.begin(), rank.end(), std::uint32_t{0});
    std::stable_sort(rank.begin(), rank.end(), [&](std::uint32_t a, std::uint32_t b) { return c.row(a)[0] < c.row(b)[0]; });
    Matrix c2(K, D), cq2(K, D);
    std::vector<S> stored(std::size_t{K} * V);
    for (std::size_t k = 0; k < K; ++k) {
      const auto w = out.codeword(k);
      std::copy(w.begin(), w.end(), stored.begin() + static_cast<std::ptrdiff_t>(k * V));
    }
    for (std::size_t j = 0; j < K; ++j) {
      std::copy_n(c.row(rank[j]), c.stride, c2.row(j));
      std::copy_n(cq.row(rank[j]), cq.stride, cq2.row(j));
      out.set_codeword(j, std::span<const S>(stored.data() + std::size_t{rank[j]} * V, V));
    }
    std::copy_n(c2.data.data(), std::size_t{K} * c.stride, c.data.data());
    cq = std::move(cq2);
  }
  if (pruned) ivf.build(c, exec);
  const double encode_start = seconds();
  tell("encoding", 0, 2.0 + total_iterations);
  const std::size_t n_enc_chunks = (n_blocks + chunk - 1) / chunk;
  std::vector<double> partial(n_enc_chunks, 0.0);
  auto indices = out.indices();
  const std::size_t report_every = std::max<std::size_t>(1, n_enc_chunks / 100);
  for (std::size_t cb = 0; cb < n_enc_chunks; cb += report_every) {  // slices between progress reports
    const std::size_t ce = std::min(n_enc_chunks, cb + report_every);
    parallel_for(exec, ce - cb, 1, [&](std::size_t b0, std::size_t b1) {
      Matrix v(chunk, D), vr(chunk, D);
      std::vector<Match> found(chunk);
      std::vector<std::uint32_t> ids(chunk);  // the chunk's blocks to search (not the zero ones)
      for (std::size_t ch = cb + b0; ch < cb + b1; ++ch) {
        const std::size_t i0 = ch * chunk, i1 = std::min(n_blocks, (ch + 1) * chunk);
        std::size_t m = 0;
        for (std::size_t b = i0; b < i1; ++b) {
          if (reserved && zero[b]) {
            indices[b] = static_cast<I>(K);  // exact: distortion 0
            continue;
          }
          block_vector(b, v.row(m));
          pca.rotate(v.row(m), vr.row(m));
          found[m] = Match{};
          ids[m++] = static_cast<std::uint32_t>(b);
        }
        if (pruned)
          ivf.search_batch(m, [&](std::size_t j) { return static_cast<const float*>(vr.row(j)); }, budget, found.data());
        else
          for (std::size_t j = 0; j < m; ++j) found[j] = nearest_exhaustive(c, vr.row(j));
        double s = 0.0;
        for (std::size_t j = 0; j < m; ++j) {
          const std::uint32_t k = found[j].index;
          indices[ids[j]] = static_cast<I>(k);
          s += dist2(v.row(j), cq.row(k), cq.stride, std::numeric_limits<float>::infinity());
        }
        partial[ch] = s;
      }
    });
    tell("encoding", 0, 2.0 + total_iterations + double(ce) * chunk / double(n_train));
  }
  rep.encode_distortion = std::accumulate(partial.begin(), partial.end(), 0.0) / (double(n_blocks) * double(D));
  rep.encode_seconds = seconds() - encode_start;

  if (opt.verify_blocks > 0) {
    const std::size_t m = std::min(opt.verify_blocks, n_cand);
    std::vector<double> ds(m, 0.0), de(m, 0.0);
    parallel_for(exec, m, 64, [&](std::size_t b0, std::size_t b1) {
      std::vector<float> v(c.stride, 0.0f), vr(c.stride, 0.0f);
      constexpr float inf = std::numeric_limits<float>::infinity();
      for (std::size_t j = b0; j < b1; ++j) {
        const std::size_t b = cand_id(j * n_cand / m);
        block_vector(b, v.data());
        pca.rotate(v.data(), vr.data());
        ds[j] = dist2(v.data(), cq.row(search(vr.data(), Match{}).index), cq.stride, inf);
        de[j] = dist2(v.data(), cq.row(nearest_exhaustive(c, vr.data()).index), cq.stride, inf);
      }
    });
    rep.verify_blocks = m;
    rep.verify_search_distortion = std::accumulate(ds.begin(), ds.end(), 0.0) / (double(m) * double(D));
    rep.verify_exhaustive_distortion = std::accumulate(de.begin(), de.end(), 0.0) / (double(m) * double(D));
  }
  tell("encoding", 0, work_total);
  if (report) *report = std::move(rep);
  return LightField<S, P, Vq<I, Shape>>(field.param(), std::move(out));
}

/// A dense Cpu copy of a Vq field (tests and tools; rendering samples the Vq field directly).
template <SampleType S, Parameterization P, std::unsigned_integral I, class Shape>
LightField<S, P, Cpu<>> decompress(const LightField<S, P, Vq<I, Shape>>& field) {
  return LightField<S, P, Cpu<>>(field.param(), decompress_storage(field.storage()));
}

}  // namespace lightslab
