// SPDX-License-Identifier: MIT
/// @file
/// Environment maps at several resolutions and in other parameterizations: area-correct mip
/// chains (`EnvMipChain`, `build_mips`) with trilinear, seam-aware lookups by solid angle, and
/// `resample`, which converts an environment map in any parameterization (param/lat_long.hpp ...
/// octahedral.hpp) into any other without aliasing.
///
/// Mip levels. Level 0 is the map itself; each level has half the resolution of the one below
/// (`mip_param`: floor(n / 2), at least 1, per dimension, keeping each parameterization's layout:
/// a CubeMap's width stays 6 * height, a DualParaboloid's 2 * height), down to the level that
/// cannot shrink. A coarse texel holds the solid-angle weighted mean of the finer texels it
/// overlaps: weight = (overlapped fraction of the fine texel) * (the fine texel's solid angle),
/// so a lat-long map's tiny polar texels count for what they cover, and texels outside a disk
/// map's domain (jacobian 0) count for nothing. Level 0 texel solid angles integrate the jacobian
/// over each texel (q x q Gauss-Legendre points, MipOptions::quadrature; a finer midpoint rule on
/// a disk's rim); a coarse texel's is the sum of its weights, so every level has the same
/// solid-angle weighted mean radiance, exactly up to float rounding. A coarse texel with no
/// solid angle at all (outside the disk of a SphereMap, Parabolic or DualParaboloid) holds the
/// finer level's bilinear value along the direction its centre decodes to, as LightField::fill
/// would give it (the domain's nearest direction), so bilinear taps on the rim see rim radiance.
///
/// Lookups. `lookup(d, lod)` is trilinear: bilinear within a level through the seam-aware
/// samplers (backend/seam.hpp: across the lat-long seam and poles, the cube's edges, the
/// octahedral folds), linear between levels floor(lod) and floor(lod) + 1. `lod(d, omega)` is the
/// level whose texel at d covers the solid angle omega: the solid angles of d's texel at each
/// level (the larger of the texel's tabulated solid angle and jacobian(d) over the texel count,
/// which matters on a disk's rim) are interpolated in log2. Footprints are isotropic, matched by
/// area: where a map's texels are long and thin (a lat-long map's first rows around the poles,
/// 2 H / pi : 1 in row 0; a sphere map towards -Z) a lookup blurs along their long side more than
/// its footprint asks, and one level of a cube corner has no true fourth bilinear tap
/// (backend/seam.hpp), so lookups there are continuous only to within the corner texels'
/// difference.
///
/// Resampling: the filter. A destination texel's value is the mean radiance over the solid angle
/// it covers. Its square is split into n x n strata (ResampleOptions::samples; at the stratum
/// centres, or jittered in them with a hash of seed and position, deterministic either way); each
/// sub-sample c gets the weight dst.jacobian(c) (steradians per unit texture area), decodes to a
/// direction and reads the source's mip chain trilinearly at the lod whose texel covers the
/// sub-sample's own solid angle, jacobian(c) / (W H n^2), times 4^ResampleOptions::lod_bias (1 by
/// default: one level coarser). So each sub-sample is a bilinear tent spanning two strata, and
/// the texel's filter is the box of the texel convolved with that tent (a tent of half a texel's
/// width for n = 4): no aliasing when a 4k lat-long map shrinks to a 64 x 64 cube face, plain
/// bilinear interpolation when the destination is finer than the source (the footprint is then
/// below level 0's texels and reads level 0). Texels with no solid angle (off a disk) take the
/// value along the direction their centre decodes to. Directions outside the source's domain
/// (the lower hemisphere of a Parabolic source) read its clamped edge, the equator's radiance.
/// Measured (tests/unit/env_resample_test.cpp): the solid-angle weighted mean is preserved to
/// 0.1% between any two parameterizations; a smooth function matches its texel means to 0.2%
/// away from a lat-long source's poles (2% at them).
///
/// @code
///   lightslab::EnvironmentMap<lightslab::LatLong> pano = ...;          // 4096 x 2048
///   auto cube = lightslab::resample(pano, lightslab::CubeMap(6 * 64, 64));
///   auto mips = lightslab::build_mips(pano);
///   glm::vec3 blurred = mips.lookup_solid_angle(direction, 0.01f).value;  // mean over ~0.01 sr
/// @endcode
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "../backend/cpu.hpp"
#include "../backend/filter.hpp"
#include "../backend/seam.hpp"
#include "../concepts/parameterization.hpp"
#include "../concepts/sample.hpp"
#include "../core/error.hpp"
#include "../core/parallel.hpp"
#include "../detail/env_map.hpp"
#include "../detail/log2.hpp"
#include "../field/light_field.hpp"
#include "../param/cube_map.hpp"
#include "../param/dual_paraboloid.hpp"

namespace lightslab {

// ---- the parameterization of the next mip level ----------------------------------------------

/// The parameterization of the next coarser mip level: floor(n / 2), at least 1, per dimension.
/// Environment parameterizations with layout constraints overload it (CubeMap, DualParaboloid
/// below; others may add an overload found by argument-dependent lookup).
template <class P>
  requires std::constructible_from<P, std::uint32_t, std::uint32_t> && requires(const P& p) {
    { p.width() } -> std::convertible_to<std::uint32_t>;
    { p.height() } -> std::convertible_to<std::uint32_t>;
  }
P mip_param(const P& p) {
  return P(std::max<std::uint32_t>(1u, p.width() / 2u), std::max<std::uint32_t>(1u, p.height() / 2u));
}
/// Six faces of floor(n / 2) (at least 1) texels.
inline CubeMap mip_param(const CubeMap& p) {
  const std::uint32_t n = std::max<std::uint32_t>(1u, p.face_size() / 2u);
  return CubeMap(6u * n, n);
}
/// Two disks of floor(h / 2) (at least 1) texels.
inline DualParaboloid mip_param(const DualParaboloid& p) {
  const std::uint32_t h = std::max<std::uint32_t>(1u, p.height() / 2u);
  return DualParaboloid(2u * h, h);
}

/// A rank-2 parameterization of directions that can be filtered across its seams and halved
/// into mip levels (all six environment maps of param/).
template <class P>
concept EnvParameterization = SeamAware<P> && std::same_as<typename P::query_type, glm::vec3> &&
                              requires(const P& p) {
                                { mip_param(p) } -> std::same_as<P>;
                              };

/// A sample that holds radiance: interpolable, no coverage, decoding to linear RGB (Rgb<T>).
template <class S>
concept RadianceSample =
    InterpolableSample<S> && !sample_traits<S>::has_coverage && std::same_as<sample_value_t<S>, glm::vec3>;

// ---- shared helpers ----------------------------------------------------------------------------

namespace detail {

/// splitmix64: a deterministic hash of (seed, position) for jitter and sample rotations.
constexpr std::uint64_t hash64(std::uint64_t z) noexcept {
  z += 0x9e3779b97f4a7c15u;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
  return z ^ (z >> 31);
}
constexpr std::uint64_t hash64(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c = 0) noexcept {
  return hash64(hash64(hash64(seed ^ a) ^ b) ^ c);
}
/// The top 24 bits as a float in [0, 1).
constexpr float unit_float(std::uint64_t h) noexcept { return static_cast<float>(h >> 40) * 0x1p-24f; }
/// x + s modulo 1, for x and s in [0, 1): a Cranley-Patterson rotation, kept below 1.
inline float rotate01(float x, float s) noexcept {
  float r = x + s;
  r = r >= 1.0f ? r - 1.0f : r;
  return r < 1.0f ? r : std::nextafter(1.0f, 0.0f);
}
/// The radical inverse of i in base b (van der Corput), in [0, 1).
inline float radical_inverse(std::uint32_t i, std::uint32_t base) noexcept {
  double inv = 1.0 / base, f = inv, r = 0.0;
  while (i > 0) {
    r += f * static_cast<double>(i % base);
    i /= base;
    f *= inv;
  }
  return std::min(static_cast<float>(r), std::nextafter(1.0f, 0.0f));
}

template <class P>
std::string extents_string(const P& p) {
  const auto e = p.extents();
  return std::to_string(e[0]) + " x " + std::to_string(e[1]);
}

}  // namespace detail

// ---- mip chains ------------------------------------------------------------------------------

/// How a mip chain is built.
struct MipOptions {
  /// Gauss-Legendre points per axis for each level-0 texel's solid angle (1 to 4; texels on a
  /// disk map's rim take a 4q x 4q midpoint rule instead).
  unsigned quadrature = 2;
  /// At most this many levels, level 0 included (0: down to the level that cannot shrink).
  std::size_t max_levels = 0;
};

/// An environment map and its area-correct mip levels (see the file comment), with trilinear,
/// seam-aware lookups by level or by solid angle.
/// @tparam S a radiance sample (Rgb<T>); every level stores S
/// @tparam P an environment parameterization (LatLong, SphereMap, Parabolic, DualParaboloid,
///           CubeMap, Octahedral)
template <RadianceSample S, EnvParameterization P>
class EnvMipChain {
 public:
  using sample_type = S;
  using parameterization_type = P;
  using level_type = LightField<S, P, Cpu<>>;
  using traits_type = sample_traits<S>;

  /// Builds the levels above `base` (which becomes level 0). Runs in parallel by default; the
  /// result does not depend on the policy. @throws Error when opt.quadrature is not in [1, 4].
  template <ExecutionPolicy E = Parallel>
  explicit EnvMipChain(level_type base, const MipOptions& opt = {}, const E& exec = {}) {
    if (opt.quadrature < 1 || opt.quadrature > 4)
      throw Error("lightslab::EnvMipChain: MipOptions::quadrature must be between 1 and 4, got " +
                  std::to_string(opt.quadrature));
    levels_.push_back(std::move(base));
    omega_.push_back(level0_solid_angles(levels_[0].param(), opt.quadrature, exec));
    for (;;) {
      if (opt.max_levels != 0 && levels_.size() >= opt.max_levels) break;
      const P next = mip_param(levels_.back().param());
      if (next.extents() == levels_.back().param().extents()) break;
      add_level(next, exec);
    }
    // lookups use log2 of the solid angles: one log2 per lookup instead of one per level
    for (std::size_t l = 0; l < levels_.size(); ++l) {
      for (float& o : omega_[l]) o = o > 0.0f ? std::log2(o) : -std::numeric_limits<float>::infinity();
      const auto e = levels_[l].extents();
      log2_count_.push_back(std::log2(static_cast<float>(e[0]) * static_cast<float>(e[1])));
    }
  }

  std::size_t levels() const noexcept { return levels_.size(); }
  /// Level l (0: the map itself). @pre l < levels()
  const level_type& level(std::size_t l) const noexcept {
    LIGHTSLAB_ASSERT(l < levels_.size(), "mip level out of range");
    return levels_[l];
  }
  /// The parameterization of level l. @pre l < levels()
  const P& param(std::size_t l = 0) const noexcept { return level(l).param(); }

  /// The solid angle (sr) of texel (x, y) of level l (0 outside a disk map's domain).
  /// @pre l < levels(), (x, y) inside the level
  float texel_solid_angle(std::size_t l, std::uint32_t x, std::uint32_t y) const noexcept {
    LIGHTSLAB_ASSERT(l < levels_.size(), "mip level out of range");
    const auto e = levels_[l].extents();
    LIGHTSLAB_ASSERT(x < e[0] && y < e[1], "texel out of range");
    return std::exp2(omega_[l][std::size_t{y} * e[0] + x]);
  }

  /// The continuous level, in [0, levels() - 1], whose texel along d covers `solid_angle`
  /// steradians (0 for directions without coordinates and for non-positive solid angles).
  float lod(const glm::vec3& d, float solid_angle) const noexcept {
    const Encoded<2> e = param().encode(d);
    if (!has_coordinates(e.status)) return 0.0f;
    return lod_at(e.coord, solid_angle);
  }

  /// Trilinear lookup along d at level `lod` (clamped to [0, levels() - 1]; NaN reads as 0), with
  /// the query's status. Directions without coordinates give 0; `outside` ones the clamped edge.
  Lookup<glm::vec3> lookup(const glm::vec3& d, float lod) const noexcept {
    Lookup<glm::vec3> r;
    const Encoded<2> e = param().encode(d);
    r.status = e.status;
    if (has_coordinates(e.status)) r.value = at_coord(e.coord, lod);
    return r;
  }

  /// Trilinear lookup along d over a footprint of `solid_angle` steradians, the footprint first
  /// scaled by 4^lod_bias: lookup(d, lod(d, solid_angle * 4^lod_bias)). So a bias b reads b
  /// levels coarser where the footprint is above level 0's texels, while a footprint more than
  /// b levels below them still reads level 0.
  Lookup<glm::vec3> lookup_solid_angle(const glm::vec3& d, float solid_angle, float lod_bias = 0.0f) const noexcept {
    Lookup<glm::vec3> r;
    const Encoded<2> e = param().encode(d);
    r.status = e.status;
    if (has_coordinates(e.status)) r.value = at_coord(e.coord, lod_at(e.coord, solid_angle * std::exp2(2.0f * lod_bias)));
    return r;
  }

  /// lookup_solid_angle of detail::block_lanes directions at once, in structure-of-arrays form:
  /// out[i] and status[i] are lookup_solid_angle((x, y, z)[i], solid_angle[i], lod_bias)'s value
  /// and status, bit for bit (the directions encoded in lanes where the map has them), for the
  /// lanes i whose bit is set in `lanes`; the others are left as they are.
  /// @pre the five arrays hold detail::block_lanes elements
  void lookup_solid_angle_block(const float* x, const float* y, const float* z, const float* solid_angle,
                                float lod_bias, unsigned lanes, glm::vec3* out, QueryStatus* status) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
    float u[W], v[W];
    QueryStatus st[W];
    detail::encode_block(param(), x, y, z, u, v, st);
    float om[W], lod[W];
    const float scale = std::exp2(2.0f * lod_bias);
    for (std::size_t i = 0; i < W; ++i) om[i] = solid_angle[i] * scale;
    lod_block(u, v, om, lod);
    for (; lanes != 0; lanes &= lanes - 1) {
      const unsigned i = static_cast<unsigned>(std::countr_zero(lanes));
      status[i] = st[i];
      out[i] = has_coordinates(st[i]) ? at_coord(glm::vec2(u[i], v[i]), lod[i]) : glm::vec3(0.0f);
    }
  }

  /// lod_at of detail::block_lanes coordinates (u, v)[i] and solid angles at once: lod[i] =
  /// lod_at((u[i], v[i]), solid_angle[i]), bit for bit (in vector lanes where the build has them).
  void lod_block(const float* u, const float* v, const float* solid_angle, float* lod) const noexcept {
    constexpr std::size_t W = detail::block_lanes;
#if defined(LIGHTSLAB_VECTOR_EXT)
    using detail::f32xN;
    using detail::i32xN;
    const f32xN sa = detail::load(solid_angle);
    const i32xN some = sa > 0.0f;
    if (levels_.size() < 2 || detail::mask_bits(some) == 0) {
      detail::store(lod, f32xN{});
      return;
    }
    const f32xN one = detail::splat(1.0f);
    const f32xN target = detail::log2_poly(some ? sa : one);
    float jac[W];
    detail::jacobian_block(param(), u, v, jac);
    const f32xN j = detail::load(jac);
    const f32xN lj = j > 0.0f ? detail::log2_poly(j > 0.0f ? j : one) : detail::splat(-std::numeric_limits<float>::infinity());
    const f32xN cu = detail::load(u), cv = detail::load(v);
    f32xN prev = log2_texel_omega_lanes(0, cu, cv, lj);
    f32xN out{};  // lanes without a solid angle, and those at level 0
    i32xN active = some & !(target <= prev);
    for (std::size_t l = 1; l < levels_.size() && detail::mask_bits(active) != 0; ++l) {
      const f32xN cur = log2_texel_omega_lanes(l, cu, cv, lj);
      const i32xN hit = active & (cur >= target);
      const f32xN between = static_cast<float>(l - 1) + (target - prev) / (cur - prev);
      out = hit ? (cur > prev ? between : detail::splat(static_cast<float>(l))) : out;
      active &= !hit;
      prev = prev < cur ? cur : prev;  // std::max(prev, cur)
    }
    out = active ? detail::splat(static_cast<float>(levels_.size() - 1)) : out;
    detail::store(lod, out);
#else
    for (std::size_t i = 0; i < W; ++i) lod[i] = lod_at(glm::vec2(u[i], v[i]), solid_angle[i]);
#endif
  }

  /// Trilinear value at normalized coordinates c (coordinates do not depend on the resolution,
  /// so c addresses every level).
  glm::vec3 at_coord(const glm::vec2& c, float lod) const noexcept {
    const float top = static_cast<float>(levels_.size() - 1);
    lod = lod > 0.0f ? (lod < top ? lod : top) : 0.0f;  // NaN -> 0
    const float fl = std::floor(lod);
    const std::size_t l0 = static_cast<std::size_t>(fl);
    const float f = lod - fl;
    const glm::vec3 a = levels_[l0].at_coord(c, Linear{});
    if (f <= 0.0f || l0 + 1 >= levels_.size()) return a;
    const glm::vec3 b = levels_[l0 + 1].at_coord(c, Linear{});
    return a + f * (b - a);
  }

  /// lod for normalized coordinates c (see lod()).
  float lod_at(const glm::vec2& c, float solid_angle) const noexcept {
    if (!(solid_angle > 0.0f) || levels_.size() < 2) return 0.0f;
    const float target = detail::log2_poly(solid_angle);
    const float j = param().jacobian(c);
    const float lj = j > 0.0f ? detail::log2_poly(j) : -std::numeric_limits<float>::infinity();
    float prev = log2_texel_omega(0, c, lj);
    if (target <= prev) return 0.0f;
    for (std::size_t l = 1; l < levels_.size(); ++l) {
      const float cur = log2_texel_omega(l, c, lj);
      if (cur >= target) {
        if (!(cur > prev)) return static_cast<float>(l);
        return static_cast<float>(l - 1) + (target - prev) / (cur - prev);
      }
      prev = std::max(prev, cur);
    }
    return static_cast<float>(levels_.size() - 1);
  }

 private:
  /// log2 of the solid angle of the texel of level l holding c: the larger of its tabulated mean
  /// and jacobian(c) / texel count (the local density, which counts on a disk's rim), given
  /// log2_jacobian = log2(jacobian(c)).
  float log2_texel_omega(std::size_t l, const glm::vec2& c, float log2_jacobian) const noexcept {
    const auto e = levels_[l].extents();
    auto index = [](float x, std::uint32_t n) {
      const float g = std::floor((x > 0.0f ? x : 0.0f) * static_cast<float>(n));
      return std::min(static_cast<std::uint32_t>(g), n - 1);
    };
    const float tab = omega_[l][std::size_t{index(c.y, e[1])} * e[0] + index(c.x, e[0])];
    const float om = std::max(tab, log2_jacobian - log2_count_[l]);
    return om > -200.0f ? om : -200.0f;  // no solid angle at all (-inf): below any footprint
  }

#if defined(LIGHTSLAB_VECTOR_EXT)
  /// log2_texel_omega of detail::block_lanes coordinates at once, lane for lane the same bits.
  detail::f32xN log2_texel_omega_lanes(std::size_t l, detail::f32xN u, detail::f32xN v,
                                       detail::f32xN log2_jacobian) const noexcept {
    using detail::f32xN;
    using detail::i32xN;
    const auto e = levels_[l].extents();
    auto index = [](f32xN x, std::uint32_t n) {
      // floor of a non-negative product is its truncation; x clamped to [0, 1] (NaN -> 0) so
      // that it stays in int range: beyond 1 the scalar index is n - 1 too
      const i32xN g = detail::to_int(detail::clamp0(x, detail::splat(1.0f)) * static_cast<float>(n));
      return detail::min(g, i32xN{} + static_cast<std::int32_t>(n - 1));
    };
    const i32xN iy = index(v, e[1]), ix = index(u, e[0]);
    const float* table = omega_[l].data();
    f32xN tab;
    for (std::size_t i = 0; i < detail::block_lanes; ++i)
      tab[i] = table[static_cast<std::size_t>(iy[i]) * e[0] + static_cast<std::size_t>(ix[i])];
    const f32xN d = log2_jacobian - log2_count_[l];
    const f32xN om = tab < d ? d : tab;  // std::max(tab, d)
    return om > -200.0f ? om : detail::splat(-200.0f);
  }
#endif

  /// Level 0's texel solid angles: q x q Gauss-Legendre points of the jacobian per texel, exact
  /// for a jacobian polynomial of degree 2q - 1 in each coordinate; a texel where some points
  /// see jacobian 0 and some do not (it straddles a disk map's rim) takes a 4q x 4q midpoint rule
  /// instead.
  template <class E>
  static std::vector<float> level0_solid_angles(const P& p, unsigned q, const E& exec) {
    static constexpr double nodes[4][4] = {{0.0}, {-0.5773502691896258}, {-0.7745966692414834, 0.0},
                                           {-0.8611363115940526, -0.3399810435848563}};
    static constexpr double weights[4][4] = {{2.0}, {1.0}, {0.5555555555555556, 0.8888888888888888},
                                             {0.3478548451374538, 0.6521451548625461}};
    double t[4], w[4];  // nodes on [0, 1] and weights summing to 1
    for (unsigned i = 0; i < q; ++i) {
      const unsigned k = i < (q + 1) / 2 ? i : q - 1 - i;
      t[i] = 0.5 + 0.5 * (i < (q + 1) / 2 ? nodes[q - 1][k] : -nodes[q - 1][k]);
      w[i] = 0.5 * weights[q - 1][k];
    }
    const auto e = p.extents();
    const double fw = e[0], fh = e[1];
    std::vector<float> om(std::size_t{e[0]} * e[1]);
    parallel_for(exec, e[1], std::max<std::size_t>(1, 16384 / e[0]), [&](std::size_t y0, std::size_t y1) {
      for (std::size_t y = y0; y < y1; ++y)
        for (std::uint32_t x = 0; x < e[0]; ++x) {
          double s = 0.0;
          unsigned zero = 0;
          for (unsigned j = 0; j < q; ++j)
            for (unsigned i = 0; i < q; ++i) {
              const double jac = p.jacobian({static_cast<float>((x + t[i]) / fw), static_cast<float>((y + t[j]) / fh)});
              s += w[i] * w[j] * jac;
              zero += !(jac > 0.0);
            }
          if (zero != 0 && zero != q * q) {  // on a rim: the midpoint rule, finer
            const unsigned m = 4 * q;
            s = 0.0;
            for (unsigned j = 0; j < m; ++j)
              for (unsigned i = 0; i < m; ++i)
                s += p.jacobian({static_cast<float>((x + (i + 0.5) / m) / fw), static_cast<float>((y + (j + 0.5) / m) / fh)});
            s /= static_cast<double>(m) * m;
          }
          om[y * e[0] + x] = static_cast<float>(s / (fw * fh));
        }
    });
    return om;
  }

  /// One interval of fine texels overlapped by coarse texel k of n (fine count m): indices and
  /// overlapped fractions.
  struct Overlap {
    std::uint32_t first = 0, count = 0;
    double frac[4] = {0, 0, 0, 0};
  };
  static Overlap overlap(std::uint32_t k, std::uint32_t n, std::uint32_t m) noexcept {
    // coarse texel k covers fine [k m / n, (k + 1) m / n]; m / n <= 3 (add_level checks), so at most 4 texels
    const double a = static_cast<double>(k) * m / n, b = static_cast<double>(k + 1) * m / n;
    Overlap o;
    o.first = static_cast<std::uint32_t>(std::floor(a));
    const std::uint32_t last = std::min<std::uint32_t>(m - 1, static_cast<std::uint32_t>(std::ceil(b)) - 1);
    for (std::uint32_t i = o.first; i <= last && o.count < 4; ++i) {
      o.frac[o.count++] = std::min(b, i + 1.0) - std::max(a, static_cast<double>(i));
    }
    return o;
  }

  template <class E>
  void add_level(const P& next, const E& exec) {
    const level_type& fine = levels_.back();
    const std::vector<float>& fom = omega_.back();
    const auto fe = fine.extents();
    const auto ce = next.extents();
    if (ce[0] > fe[0] || ce[1] > fe[1] || fe[0] > 3 * ce[0] || fe[1] > 3 * ce[1])
      throw Error("lightslab::EnvMipChain: mip_param must shrink each dimension by a factor of at most 3 and grow "
                  "none, got " + detail::extents_string(fine.param()) + " -> " + detail::extents_string(next));
    level_type coarse(next);
    std::vector<float> com(std::size_t{ce[0]} * ce[1]);
    parallel_for(exec, ce[1], std::max<std::size_t>(1, 16384 / ce[0]), [&](std::size_t y0, std::size_t y1) {
      for (std::size_t y = y0; y < y1; ++y) {
        const Overlap oy = overlap(static_cast<std::uint32_t>(y), ce[1], fe[1]);
        for (std::uint32_t x = 0; x < ce[0]; ++x) {
          const Overlap ox = overlap(x, ce[0], fe[0]);
          double wsum = 0.0, acc[3] = {0.0, 0.0, 0.0};
          for (std::uint32_t j = 0; j < oy.count; ++j)
            for (std::uint32_t i = 0; i < ox.count; ++i) {
              const std::uint32_t fx = ox.first + i, fy = oy.first + j;
              const double w = ox.frac[i] * oy.frac[j] * fom[std::size_t{fy} * fe[0] + fx];
              if (!(w > 0.0)) continue;
              const glm::vec3 v = traits_type::decode(traits_type::load(fine.at({fx, fy})));
              acc[0] += w * v.x;
              acc[1] += w * v.y;
              acc[2] += w * v.z;
              wsum += w;
            }
          glm::vec3 v;
          if (wsum > 0.0) {
            v = glm::vec3(static_cast<float>(acc[0] / wsum), static_cast<float>(acc[1] / wsum),
                          static_cast<float>(acc[2] / wsum));
          } else {  // no solid angle: the value along the direction the centre decodes to
            v = fine.lookup(coarse.sample_query({x, static_cast<std::uint32_t>(y)})).value;
          }
          coarse.set({x, static_cast<std::uint32_t>(y)}, traits_type::encode(v));
          com[y * ce[0] + x] = static_cast<float>(wsum);
        }
      }
    });
    levels_.push_back(std::move(coarse));
    omega_.push_back(std::move(com));
  }

  std::vector<level_type> levels_;
  /// Texel solid angles per level, row-major: while building, then their log2 (-inf for 0).
  std::vector<std::vector<float>> omega_;
  std::vector<float> log2_count_;  ///< log2 of each level's texel count
};

/// The mip chain of an environment map (a copy of `env` is its level 0; move a map into the
/// EnvMipChain constructor to avoid the copy).
template <RadianceSample S, EnvParameterization P, ExecutionPolicy E = Parallel>
EnvMipChain<S, P> build_mips(const LightField<S, P, Cpu<>>& env, const MipOptions& opt = {}, const E& exec = {}) {
  return EnvMipChain<S, P>(env, opt, exec);
}

// ---- resampling ------------------------------------------------------------------------------

/// How resample integrates a destination texel (see the file comment).
struct ResampleOptions {
  /// n: the texel is integrated over n x n strata (1 to 64).
  unsigned samples = 4;
  /// Jitter each sub-sample inside its stratum (deterministic: a hash of seed and position)
  /// instead of taking its centre.
  bool jitter = false;
  std::uint64_t seed = 0x6c696768'74736c62u;
  /// Each sub-sample's footprint is its solid angle times 4^lod_bias. The default 1 reads each
  /// sub-sample one level coarser than its own solid angle, so its tent spans two sub-sample
  /// spacings and the n x n quadrature of the texel's box does not alias (0: sharper, aliases
  /// patterns near the source's Nyquist rate; a 1-texel checker shrunk to 16-texel cube faces
  /// deviates by up to 14% at 0, not at 1).
  float lod_bias = 1.0f;
  /// false: bilinear lookups in the source itself, level 0 only (aliases when shrinking).
  bool mips = true;
  /// How the source's mip chain is built (when resample is given a map rather than a chain).
  MipOptions mip{};
};

namespace detail {

template <class SOut, class S>
using resample_out_t = std::conditional_t<std::is_void_v<SOut>, S, SOut>;

/// What resample and the prefilters can write: any rank-2 parameterization of directions.
template <class PDst>
concept EnvDestination =
    Parameterization<PDst> && (PDst::rank == 2) && std::same_as<typename PDst::query_type, glm::vec3>;

inline void check(const ResampleOptions& opt, const char* who) {
  if (opt.samples < 1 || opt.samples > 64)
    throw Error(std::string(who) + ": ResampleOptions::samples must be between 1 and 64, got " +
                std::to_string(opt.samples));
  if (!std::isfinite(opt.lod_bias))
    throw Error(std::string(who) + ": ResampleOptions::lod_bias must be finite");
}

}  // namespace detail

/// Area-correct conversion of an environment map (given with its mip chain) into the
/// parameterization `dst`: each texel is the mean radiance over the solid angle it covers (see
/// the file comment for the filter). Parallel over destination rows by default; the result does
/// not depend on the policy.
/// @tparam SOut the destination's sample type (void: the source's)
/// @throws Error on bad options
template <class SOut = void, RadianceSample S, EnvParameterization PSrc, detail::EnvDestination PDst,
          ExecutionPolicy E = Parallel>
  requires RadianceSample<detail::resample_out_t<SOut, S>>
LightField<detail::resample_out_t<SOut, S>, PDst, Cpu<>> resample(const EnvMipChain<S, PSrc>& src, const PDst& dst,
                                                                  const ResampleOptions& opt = {}, const E& exec = {}) {
  using Out = detail::resample_out_t<SOut, S>;
  using OT = sample_traits<Out>;
  detail::check(opt, "lightslab::resample");
  LightField<Out, PDst, Cpu<>> out(dst);
  const auto e = dst.extents();
  const unsigned n = opt.samples;
  const float fw = static_cast<float>(e[0]), fh = static_cast<float>(e[1]);
  const float per_sample = 1.0f / (fw * fh * static_cast<float>(n * n));
  const float nominal = 4.0f * std::numbers::pi_v<float> / (fw * fh);
  parallel_for(exec, e[1], std::max<std::size_t>(1, 4096 / (std::size_t{e[0]} * n * n)), [&](std::size_t y0, std::size_t y1) {
    for (std::size_t y = y0; y < y1; ++y)
      for (std::uint32_t x = 0; x < e[0]; ++x) {
        glm::vec3 acc;
        double wsum = 0.0;
        glm::dvec3 dacc(0.0);
        // the n x n sub-samples (row j, column i: k = j n + i) block_lanes at a time, summed in
        // k's order
        constexpr std::size_t W = detail::block_lanes;
        alignas(64) float cu[W], cv[W], jac[W], dx[W], dy[W], dz[W], om[W];
        glm::vec3 v[W];
        QueryStatus st[W];
        for (unsigned k0 = 0; k0 < n * n; k0 += static_cast<unsigned>(W)) {
          unsigned lanes = 0;
          for (unsigned l = 0; l < W; ++l) {
            const unsigned k = k0 + l < n * n ? k0 + l : k0, i = k % n, j = k / n;
            float jx = 0.5f, jy = 0.5f;
            if (opt.jitter) {
              const std::uint64_t h = detail::hash64(opt.seed, std::uint64_t{x} | (std::uint64_t{y} << 32), i, j);
              jx = detail::unit_float(h);
              jy = detail::unit_float(detail::hash64(h));
            }
            cu[l] = (static_cast<float>(x) + (static_cast<float>(i) + jx) / static_cast<float>(n)) / fw;
            cv[l] = (static_cast<float>(y) + (static_cast<float>(j) + jy) / static_cast<float>(n)) / fh;
            lanes |= (k0 + l < n * n ? 1u : 0u) << l;
          }
          detail::jacobian_block(dst, cu, cv, jac);
          for (unsigned l = 0; l < W; ++l)
            if (!(jac[l] > 0.0f)) lanes &= ~(1u << l);
          if (lanes == 0) continue;
          detail::decode_any_block(dst, cu, cv, dx, dy, dz);
          if (opt.mips) {
            for (unsigned l = 0; l < W; ++l) om[l] = jac[l] * per_sample;
            src.lookup_solid_angle_block(dx, dy, dz, om, opt.lod_bias, lanes, v, st);
          } else {
            for (unsigned m = lanes; m != 0; m &= m - 1) {
              const unsigned l = static_cast<unsigned>(std::countr_zero(m));
              v[l] = src.lookup(glm::vec3(dx[l], dy[l], dz[l]), 0.0f).value;
            }
          }
          for (; lanes != 0; lanes &= lanes - 1) {
            const unsigned l = static_cast<unsigned>(std::countr_zero(lanes));
            dacc += static_cast<double>(jac[l]) * glm::dvec3(v[l]);
            wsum += jac[l];
          }
        }
        if (wsum > 0.0) {
          acc = glm::vec3(dacc / wsum);
        } else {  // no solid angle (off a disk): the value along the centre's direction
          const glm::vec3 d = out.sample_query({x, static_cast<std::uint32_t>(y)});
          acc = (opt.mips ? src.lookup_solid_angle(d, nominal, opt.lod_bias) : src.lookup(d, 0.0f)).value;
        }
        out.set({x, static_cast<std::uint32_t>(y)}, OT::encode(acc));
      }
  });
  return out;
}

/// resample of a map: builds its mip chain first (opt.mip; a single level when opt.mips is false).
template <class SOut = void, RadianceSample S, EnvParameterization PSrc, detail::EnvDestination PDst,
          ExecutionPolicy E = Parallel>
  requires RadianceSample<detail::resample_out_t<SOut, S>>
LightField<detail::resample_out_t<SOut, S>, PDst, Cpu<>> resample(const LightField<S, PSrc, Cpu<>>& src, const PDst& dst,
                                                                  const ResampleOptions& opt = {}, const E& exec = {}) {
  detail::check(opt, "lightslab::resample");
  MipOptions mo = opt.mip;
  if (!opt.mips) mo.max_levels = 1;
  return resample<SOut>(EnvMipChain<S, PSrc>(src, mo, exec), dst, opt, exec);
}

}  // namespace lightslab
