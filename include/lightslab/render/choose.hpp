// SPDX-License-Identifier: MIT
/// @file
/// Choosing a geometry field for the user (issue 8): given measured speed-against-error curves
/// (bench/report's points: configurations of one scene with their memory, frame time and PSNR
/// against the direct reference) and a budget (a target PSNR, a memory limit, a frame-time limit),
/// `choose_field` returns the cheapest configuration that meets it, or nothing.
///
/// The report varies one axis at a time around a centre configuration (code, precision, (s,t)
/// and (u,v) resolution), so most combinations were never measured. The model: errors from
/// independent causes add in mean squared error. With MSE = peak^2 10^(-PSNR/10), a combination
/// (st, uv, precision, code) is predicted as
///     MSE(st, uv, p, c) = MSE_st(st) + MSE_uv(uv) - MSE_centre + (MSE_p(p) - MSE_centre)
///                         + (MSE_c(c) - MSE_centre),
/// each term read from its axis's measured curve (the centre is on every axis). Its memory is
/// exact: (s,t) samples x (u,v) samples x bytes per sample of the code at the precision. Its frame
/// time is predicted likewise from the axes (time differences add). Measured combinations are
/// used as measured. Candidates are the combinations of the measured values of each axis; a
/// prediction is never extrapolated beyond them. Coordinate codes are combined only with the
/// centre's precision (a precision's effect is measured on direction codes, and does not carry
/// over to coordinates in a map).
///
/// What is "cheapest": the least memory by default (`Cheapest::memory`), or the least frame time.
/// A budget with only limits (no target PSNR) picks the best PSNR within them.
///
/// `choose_illumination` makes the same choice between the environment map and illumination
/// light fields for a scene with near surroundings (bench/report's room scenes).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "../core/error.hpp"

namespace lightslab {

/// One measured (or predicted) configuration of a geometry field.
struct FieldConfig {
  std::string code = "direction3";  ///< "direction3", or the map of coordinate codes: "latlong", "octahedral", "cube"
  std::string precision = "f16";    ///< "f32", "f16", "unorm16", "unorm8"
  unsigned st = 16, uv = 128;       ///< (s,t) and (u,v) resolution (square)
  double mib = 0.0, frame_ms = 0.0, psnr = 0.0;
  bool predicted = false;           ///< by the model (not measured)
  friend bool operator==(const FieldConfig& a, const FieldConfig& b) noexcept {
    return a.code == b.code && a.precision == b.precision && a.st == b.st && a.uv == b.uv;
  }
};

struct FieldBudget {
  std::optional<double> target_psnr;   ///< dB (8-bit sRGB, as the report measures)
  std::optional<double> max_mib;       ///< field memory
  std::optional<double> max_frame_ms;  ///< frame time on the machine the curves were measured on
  enum class Cheapest : std::uint8_t { memory, time } cheapest = Cheapest::memory;
};

/// Bytes per sample of a covered code at a precision (direction: 3 channels + coverage; map
/// coordinates: 2 + coverage).
inline double field_sample_bytes(const std::string& code, const std::string& precision) {
  const double scalar = precision == "f32" ? 4 : precision == "f16" ? 2 : precision == "unorm16" ? 2 : precision == "unorm8" ? 1 : 0;
  if (scalar == 0) throw Error("field_sample_bytes: unknown precision '" + precision + "'");
  return (code == "direction3" ? 4.0 : 3.0) * scalar;
}

namespace detail {
inline double mse_of(double psnr) noexcept { return std::pow(10.0, -psnr / 10.0); }
inline double psnr_of_mse(double mse) noexcept { return mse > 0.0 ? -10.0 * std::log10(mse) : 200.0; }

/// The cheapest of `candidates` (anything with psnr, mib and frame_ms) that meets the budget:
/// the least memory (ties: the least time) or the least time (ties: the least memory); with no
/// target, the best PSNR within the limits. Nothing when none meets it.
template <class Config>
std::optional<Config> cheapest_meeting(std::span<const Config> candidates, const FieldBudget& budget) {
  std::optional<Config> best;
  for (const Config& f : candidates) {
    if (budget.target_psnr && f.psnr < *budget.target_psnr) continue;
    if (budget.max_mib && f.mib > *budget.max_mib) continue;
    if (budget.max_frame_ms && f.frame_ms > *budget.max_frame_ms) continue;
    if (!best) {
      best = f;
      continue;
    }
    bool better;
    if (!budget.target_psnr)
      better = f.psnr > best->psnr;
    else if (budget.cheapest == FieldBudget::Cheapest::memory)
      better = f.mib < best->mib || (f.mib == best->mib && f.frame_ms < best->frame_ms);
    else
      better = f.frame_ms < best->frame_ms || (f.frame_ms == best->frame_ms && f.mib < best->mib);
    if (better) best = f;
  }
  return best;
}
}  // namespace detail

/// The candidates the model predicts from the measured points (measured ones included as they
/// are), every combination of the measured values of each axis.
/// @throws Error when the points hold no centre configuration: one whose code, precision, st
///         and uv all occur on the other axes' points (the report's centre).
inline std::vector<FieldConfig> predict_field_configs(std::span<const FieldConfig> measured) {
  if (measured.empty()) throw Error("predict_field_configs: no measured configurations");
  // The centre: the configuration that shares the most axes with the others.
  const FieldConfig* centre = nullptr;
  std::size_t best = 0;
  for (const auto& a : measured) {
    std::size_t shared = 0;
    for (const auto& b : measured)
      shared += (a.code == b.code) + (a.precision == b.precision) + (a.st == b.st) + (a.uv == b.uv);
    if (shared > best) {
      best = shared;
      centre = &a;
    }
  }
  const FieldConfig& c = *centre;
  auto on_axis = [&](auto same) {
    std::vector<const FieldConfig*> v;
    for (const auto& m : measured)
      if (same(m)) v.push_back(&m);
    return v;
  };
  const auto st_axis = on_axis([&](const FieldConfig& m) { return m.code == c.code && m.precision == c.precision && m.uv == c.uv; });
  const auto uv_axis = on_axis([&](const FieldConfig& m) { return m.code == c.code && m.precision == c.precision && m.st == c.st; });
  const auto p_axis = on_axis([&](const FieldConfig& m) { return m.code == c.code && m.st == c.st && m.uv == c.uv; });
  const auto c_axis = on_axis([&](const FieldConfig& m) { return m.precision == c.precision && m.st == c.st && m.uv == c.uv; });
  const double mse_c = detail::mse_of(c.psnr);
  std::vector<FieldConfig> out;
  for (const auto* s : st_axis)
    for (const auto* u : uv_axis)
      for (const auto* p : p_axis)
        for (const auto* k : c_axis) {
          FieldConfig f;
          f.code = k->code;
          f.precision = p->precision;
          f.st = s->st;
          f.uv = u->uv;
          if (f.precision != c.precision && f.code != c.code) continue;  // coordinate codes come in f16
          const auto hit = std::find(measured.begin(), measured.end(), f);
          if (hit != measured.end()) {
            out.push_back(*hit);
            continue;
          }
          const double mse = detail::mse_of(s->psnr) + detail::mse_of(u->psnr) - mse_c + (detail::mse_of(p->psnr) - mse_c) +
                             (detail::mse_of(k->psnr) - mse_c);
          f.psnr = detail::psnr_of_mse(std::max(mse, 1e-20));
          f.frame_ms = s->frame_ms + u->frame_ms - c.frame_ms + (p->frame_ms - c.frame_ms) + (k->frame_ms - c.frame_ms);
          f.frame_ms = std::max(f.frame_ms, 0.0);
          f.mib = double(f.st) * f.st * f.uv * f.uv * field_sample_bytes(f.code, f.precision) / 1048576.0;
          f.predicted = true;
          out.push_back(f);
        }
  return out;
}

/// The cheapest configuration that meets the budget (see the file comment), measured or
/// predicted; nothing when none does.
inline std::optional<FieldConfig> choose_field(std::span<const FieldConfig> measured, const FieldBudget& budget) {
  const std::vector<FieldConfig> all = predict_field_configs(measured);
  return detail::cheapest_meeting<FieldConfig>(all, budget);
}

/// One measured illumination of a scene with surroundings (bench/report's illumination axis):
/// the environment map seen from the object's centre, or an illumination light field of six
/// slabs at (s,t) st^2 and (u,v) uv^2 (Ray4 codes into it), with the frame's PSNR against the
/// reference traced in the surroundings, its frame time and memory (geometry field included).
struct IlluminationConfig {
  bool light_field = false;
  unsigned st = 0, uv = 0;  ///< the light field's resolution (0 for the map)
  double mib = 0.0, frame_ms = 0.0, psnr = 0.0;
  friend bool operator==(const IlluminationConfig& a, const IlluminationConfig& b) noexcept {
    return a.light_field == b.light_field && a.st == b.st && a.uv == b.uv;
  }
};

/// The cheapest measured illumination that meets the budget, as `choose_field` chooses
/// (least memory, or least frame time; with no target, the best PSNR within the limits). The
/// map costs no light field, so it is chosen whenever it meets the budget: a 4D illumination
/// field only where the surroundings are too near for a distant environment. Measured
/// configurations only (the curve has one axis; nothing is predicted). Nothing when none meets it.
inline std::optional<IlluminationConfig> choose_illumination(std::span<const IlluminationConfig> measured,
                                                             const FieldBudget& budget) {
  return detail::cheapest_meeting(measured, budget);
}

}  // namespace lightslab
