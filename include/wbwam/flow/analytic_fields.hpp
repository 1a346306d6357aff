// SPDX-License-Identifier: BSD-3-Clause
// Velocity fields with closed forms, for testing solvers and for the flow_sampling example.
// The data is one-dimensional (every tensor element independent): y0 ~ sum_i pi_i N(mu_i, s_i^2),
// eps ~ N(0, 1), y_sigma = (1 - sigma) y0 + sigma eps. Given component i, y_sigma is Gaussian with
//   m_i(sigma) = (1 - sigma) mu_i,   v_i(sigma)^2 = (1 - sigma)^2 s_i^2 + sigma^2,
// and the exact marginal velocity E[eps - y0 | y_sigma = y] of the linear path is
//   u(y, sigma) = sum_i r_i(y, sigma) ( -mu_i + c_i(sigma) (y - m_i(sigma)) ),
//   c_i(sigma) = (sigma - (1 - sigma) s_i^2) / v_i(sigma)^2,
//   r_i(y, sigma) proportional to pi_i N(y; m_i(sigma), v_i(sigma)^2)     (posterior of component i).
// For one component the flow is affine: x(sigma) = m(sigma) + v(sigma) x(1), so x(0) = mu + s x(1).
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/config.hpp"

namespace wbwam {

/// A 1-D Gaussian mixture: weights (positive, normalised on construction), means, standard deviations (> 0).
struct gaussian_mixture_1d {
  std::vector<double> weight, mean, stddev;
  gaussian_mixture_1d(std::vector<double> weights, std::vector<double> means, std::vector<double> stddevs);
  std::size_t size() const { return weight.size(); }
  double data_mean() const;      ///< sum_i pi_i mu_i
  double data_variance() const;  ///< sum_i pi_i (s_i^2 + mu_i^2) - mean^2
};

/// The exact marginal velocity u(y, sigma) of the linear path for Gaussian-mixture data, applied
/// elementwise; satisfies VelocityField<gaussian_mixture_field<B>, B>. Generic over B's Scalar.
template <TensorBackend Backend>
class gaussian_mixture_field {
 public:
  explicit gaussian_mixture_field(gaussian_mixture_1d mixture) : mixture_(std::move(mixture)) {}
  void operator()(typename Backend::const_view x, double sigma, typename Backend::view v) const;
  /// u(y, sigma) for one value.
  template <class Scalar>
  Scalar velocity(const Scalar& y, double sigma) const;
  const gaussian_mixture_1d& mixture() const { return mixture_; }

 private:
  gaussian_mixture_1d mixture_;
};

/// The exact flow for a single Gaussian N(mu, s^2): the solution at sigma of the ODE started at
/// x(1) = x1, x(sigma) = (1 - sigma) mu + sqrt((1 - sigma)^2 s^2 + sigma^2) x1.
template <class Scalar>
Scalar gaussian_flow(const Scalar& x1, double sigma, double mu, double s) {
  using std::sqrt;
  return Scalar((1.0 - sigma) * mu) + Scalar(sqrt((1.0 - sigma) * (1.0 - sigma) * s * s + sigma * sigma)) * x1;
}

}  // namespace wbwam

#include "wbwam/flow/detail/analytic_fields_impl.hpp"
