// SPDX-License-Identifier: BSD-3-Clause
// CDFs the time samplers expose: the standard normal CDF and the regularized incomplete beta
// function I_x(a, b) (continued fraction, modified Lentz evaluation; DLMF 8.17.22).
#pragma once

#include <cmath>
#include <limits>
#include <numbers>

#include "wbwam/config.hpp"

namespace wbwam::detail {

/// Phi(z) = erfc(-z / sqrt 2) / 2.
inline double standard_normal_cdf(double z) { return 0.5 * std::erfc(-z / std::numbers::sqrt2); }

/// The continued fraction of I_x(a, b) (DLMF 8.17.22): I = prefactor / (1 + d1 / (1 + d2 / (1 + ...))),
/// d_{2m+1} = -(a + m)(a + b + m) x / ((a + 2m)(a + 2m + 1)), d_{2m} = m (b - m) x / ((a + 2m - 1)(a + 2m)).
/// Converges fast for x < (a + 1) / (a + b + 2).
inline double incomplete_beta_fraction(double a, double b, double x) {
  constexpr double tiny = 1e-300;
  constexpr double tol = 1e-15;
  // Modified Lentz for f = 1 / (1 + d1 / (1 + d2 / ...)): track C_n = 1 + d_n / C_{n-1}, D_n = 1 / (1 + d_n D_{n-1}).
  double c = 1.0;
  double d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::fabs(d) < tiny) d = tiny;
  d = 1.0 / d;
  double f = d;
  for (int m = 1; m <= 1000; ++m) {
    const double dm = m;
    const double even = dm * (b - dm) * x / ((a + 2.0 * dm - 1.0) * (a + 2.0 * dm));
    d = 1.0 + even * d;
    if (std::fabs(d) < tiny) d = tiny;
    c = 1.0 + even / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1.0 / d;
    f *= d * c;
    const double odd = -(a + dm) * (a + b + dm) * x / ((a + 2.0 * dm) * (a + 2.0 * dm + 1.0));
    d = 1.0 + odd * d;
    if (std::fabs(d) < tiny) d = tiny;
    c = 1.0 + odd / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = d * c;
    f *= delta;
    if (std::fabs(delta - 1.0) < tol) return f;
  }
  return f;  // 1000 terms is far beyond what a, b <= 1e3 need; the value is then accurate to ~1e-12
}

/// Regularized incomplete beta I_x(a, b) = P(Beta(a, b) <= x), for a, b > 0.
inline double regularized_incomplete_beta(double a, double b, double x) {
  WBWAM_CHECK(a > 0.0 && b > 0.0 && std::isfinite(a) && std::isfinite(b),
              "incomplete beta: expected finite shapes a, b > 0, got a = ", a, ", b = ", b);
  if (!(x > 0.0)) return 0.0;
  if (x >= 1.0) return 1.0;
  const double log_prefactor =
      std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  if (x < (a + 1.0) / (a + b + 2.0)) return std::exp(log_prefactor) * incomplete_beta_fraction(a, b, x) / a;
  // Symmetry I_x(a, b) = 1 - I_{1-x}(b, a) where the fraction for (b, a, 1 - x) converges fast.
  return 1.0 - std::exp(log_prefactor) * incomplete_beta_fraction(b, a, 1.0 - x) / b;
}

}  // namespace wbwam::detail
