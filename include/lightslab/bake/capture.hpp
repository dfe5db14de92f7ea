// SPDX-License-Identifier: MIT
/// @file
/// Capturing the illumination of a near-field scene (the paper's section 4.1): radiance light
/// fields `LightField<Rgb<T>, TwoPlane, Cpu<>>` of a Surroundings (bake/surroundings.hpp) over
/// the slabs of an atlas, and, for comparison or as the fallback of the rays that leave through no
/// slab, an environment map seen from one point.
///
/// A light-field sample is the radiance along its line (from its (s,t) point through its (u,v)
/// point), as seen from inside the *free volume*: a sphere, the object's bound, that the
/// surroundings must not enter. The line is traced from where it enters the sphere (from its
/// point nearest the centre where it passes the sphere by), so a wall behind the slab's (s,t)
/// plane does not hide what the object sees. Every ray that leaves the object starts inside the
/// volume, and light travels unchanged along a line through empty space: the field holds exactly
/// what the object's outgoing rays see, up to its sampling. With `spp` > 1 each sample averages
/// `spp` lines spread over its cell (offsets of up to half a sample spacing in u, v, s and t, a
/// deterministic low-discrepancy set): a box prefilter against aliasing of fine textures.
///
/// `capture_environment` is the usual distant approximation: the radiance arriving at one point
/// (the object's centre) from each direction, as an environment map of any parameterization.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "../core/error.hpp"
#include "../core/mesh.hpp"
#include "../core/parallel.hpp"
#include "../field/light_field.hpp"
#include "../param/two_plane.hpp"
#include "../sample/rgb.hpp"
#include "surroundings.hpp"

namespace lightslab {

struct CaptureOptions {
  Parallel exec{};
  unsigned spp = 1;  ///< lines averaged per sample (1 to 1024)
};

namespace detail {
/// Where a line enters the free volume (or its point nearest the centre when it passes by).
inline Ray entry_into(const Ray& line, const Sphere& volume) noexcept {
  const glm::dvec3 o(line.origin), d(glm::normalize(glm::dvec3(line.direction))), c(volume.center);
  const double tc = glm::dot(c - o, d);
  const glm::dvec3 p = o + tc * d;
  const double h2 = double(volume.radius) * volume.radius - glm::dot(p - c, p - c);
  const glm::dvec3 start = h2 > 0.0 ? p - std::sqrt(h2) * d : p;
  return Ray{glm::vec3(start), glm::vec3(d)};
}
}  // namespace detail

/// The radiance light fields of the surroundings over `slabs` (see the file comment), with
/// `background(unit direction)` where a line hits nothing.
/// @throws Error when there are no slabs, spp is out of range or the volume is not a sphere.
template <class S = Rgb<Half>, class Background>
std::vector<LightField<S, TwoPlane, Cpu<>>> capture(Surroundings& surroundings, std::span<const TwoPlane> slabs,
                                                   const Sphere& volume, const Background& background,
                                                   const CaptureOptions& options = {}) {
  if (slabs.empty()) throw Error("capture: no slabs to capture");
  if (options.spp < 1 || options.spp > 1024)
    throw Error("capture: " + std::to_string(options.spp) + " lines per sample is not in [1, 1024]");
  if (!(volume.radius > 0.0f) || !std::isfinite(volume.radius))
    throw Error("capture: the free volume needs a positive finite radius");
  surroundings.commit();
  // Offsets in [-1/2, 1/2]^4 sample spacings: the R4 sequence (the generalized golden ratio).
  std::vector<glm::vec4> offsets(options.spp, glm::vec4(0.0f));
  if (options.spp > 1) {
    const double g = 1.1673039782614187;  // root of x^5 = x + 1
    const glm::dvec4 a(1.0 / g, 1.0 / (g * g), 1.0 / (g * g * g), 1.0 / (g * g * g * g));
    for (unsigned k = 0; k < options.spp; ++k) {
      const glm::dvec4 x = glm::fract(glm::dvec4(0.5) + a * double(k + 1));
      offsets[k] = glm::vec4(x) - 0.5f;
    }
  }
  std::vector<LightField<S, TwoPlane, Cpu<>>> out;
  out.reserve(slabs.size());
  for (const TwoPlane& p : slabs) {
    auto& f = out.emplace_back(p);
    using tr = sample_traits<S>;
    // One row of u at a time (one (s,t) eye point through a row of the (u,v) plane: coherent
    // lines), its lines for every offset traced as one batch in packets (Surroundings::trace),
    // offset by offset (a packet's lines share their offset); each sample sums its lines in the
    // offsets' order, as one sample at a time did.
    const auto e = f.extents();
    const std::size_t rows = f.size() / e[0], spp = offsets.size();
    parallel_for(options.exec, rows, 16, [&](std::size_t begin, std::size_t end) {
      std::vector<Ray> lines(std::size_t{e[0]} * spp);
      std::vector<SurroundingsHit> hits(lines.size());
      for (std::size_t r = begin; r < end; ++r) {
        Extents<4> idx{0, static_cast<std::uint32_t>(r % e[1]), static_cast<std::uint32_t>(r / e[1] % e[2]),
                       static_cast<std::uint32_t>(r / (std::size_t{e[1]} * e[2]))};
        for (std::uint32_t u = 0; u < e[0]; ++u) {
          const glm::vec4 g{static_cast<float>(u), static_cast<float>(idx[1]), static_cast<float>(idx[2]), static_cast<float>(idx[3])};
          for (std::size_t k = 0; k < spp; ++k) {
            const glm::vec4 c = glm::clamp(p.from_grid(g + offsets[k]), glm::vec4(0.0f), glm::vec4(1.0f));
            lines[k * e[0] + u] = detail::entry_into(p.decode(c), volume);
          }
        }
        surroundings.trace(lines, hits);
        for (std::uint32_t u = 0; u < e[0]; ++u) {
          glm::vec3 L(0.0f);
          for (std::size_t k = 0; k < spp; ++k) {
            const SurroundingsHit& h = hits[k * e[0] + u];
            L += h.hit ? h.radiance : glm::vec3(background(lines[k * e[0] + u].direction));
          }
          idx[0] = u;
          f.set(idx, tr::encode(L / float(spp)));
        }
      }
    });
  }
  return out;
}

/// The environment map of the surroundings seen from `point`: texel = radiance arriving there
/// from its direction (the background where the ray hits nothing).
template <class S = Rgb<Half>, Parameterization P, class Background>
LightField<S, P, Cpu<>> capture_environment(Surroundings& surroundings, const glm::vec3& point, const P& param,
                                            const Background& background, const Parallel& exec = {}) {
  surroundings.commit();
  LightField<S, P, Cpu<>> map(param);
  map.fill(
      [&](const glm::vec3& d) {
        const SurroundingsHit h = surroundings.trace(Ray{point, d});
        return h.hit ? h.radiance : glm::vec3(background(glm::normalize(d)));
      },
      exec);
  return map;
}

}  // namespace lightslab
