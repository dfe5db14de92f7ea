// SPDX-License-Identifier: MIT
/// @file
/// Random multilinear polynomials of R variables, the functions a linear (bilinear, quadrilinear)
/// filter must reproduce exactly: f(x) = sum over the 2^R monomials prod_{d in m} x_d of c_m.
/// Evaluated in double, independently of the library.
///
/// A multilinear function takes its extremes over a box at the box's vertices, and its partial
/// derivative along x_d is f(.., x_d = 1, ..) - f(.., x_d = 0, ..), again multilinear; so the
/// range and the Lipschitz constants over [0, 1]^R below are exact.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "random.hpp"

namespace lightslab::test {

template <std::size_t R>
struct Multilinear {
  static constexpr std::size_t terms = std::size_t{1} << R;
  using Point = std::array<double, R>;

  std::array<double, terms> coef{};  ///< coef[m]: coefficient of prod over the set bits d of m of x_d

  double operator()(const Point& x) const noexcept {
    double sum = 0.0;
    for (std::size_t m = 0; m < terms; ++m) {
      double p = coef[m];
      for (std::size_t d = 0; d < R; ++d)
        if (m >> d & 1u) p *= x[d];
      sum += p;
    }
    return sum;
  }

  /// Value at vertex v of [0, 1]^R (bit d of v is x_d).
  double vertex(std::size_t v) const noexcept {
    Point x{};
    for (std::size_t d = 0; d < R; ++d) x[d] = static_cast<double>(v >> d & 1u);
    return (*this)(x);
  }
  double min() const noexcept {
    double r = vertex(0);
    for (std::size_t v = 1; v < terms; ++v) r = std::min(r, vertex(v));
    return r;
  }
  double max() const noexcept {
    double r = vertex(0);
    for (std::size_t v = 1; v < terms; ++v) r = std::max(r, vertex(v));
    return r;
  }
  /// max over [0, 1]^R of |f|.
  double max_abs() const noexcept { return std::max(std::abs(min()), std::abs(max())); }
  /// sup over [0, 1]^R of |df/dx_d|.
  double lipschitz(std::size_t d) const noexcept {
    double r = 0.0;
    for (std::size_t v = 0; v < terms; ++v)
      if (!(v >> d & 1u)) r = std::max(r, std::abs(vertex(v | (std::size_t{1} << d)) - vertex(v)));
    return r;
  }
  /// sum over d of lipschitz(d): |f(x) - f(y)| <= lipschitz_sum() * max_d |x_d - y_d|.
  double lipschitz_sum() const noexcept {
    double r = 0.0;
    for (std::size_t d = 0; d < R; ++d) r += lipschitz(d);
    return r;
  }

  /// Random coefficients, then rescaled affinely so that f maps [0, 1]^R exactly onto [lo, hi].
  static Multilinear random(Rng& rng, double lo, double hi) {
    Multilinear f;
    for (;;) {
      for (auto& c : f.coef) c = rng.uniform(-1.0, 1.0);
      const double mn = f.min(), mx = f.max();
      if (!(mx - mn > 1e-3)) continue;  // (nearly) constant: draw again
      const double k = (hi - lo) / (mx - mn);
      for (auto& c : f.coef) c *= k;
      f.coef[0] += lo - mn * k;
      return f;
    }
  }
};

}  // namespace lightslab::test
