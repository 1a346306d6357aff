// SPDX-License-Identifier: BSD-3-Clause
// Implementation of flow/analytic_fields.hpp.
#pragma once

#include <algorithm>
#include <limits>
#include <utility>

#include "wbwam/flow/analytic_fields.hpp"

namespace wbwam {

inline gaussian_mixture_1d::gaussian_mixture_1d(std::vector<double> weights,
                                                std::vector<double> means,
                                                std::vector<double> stddevs)
    : weight(std::move(weights)), mean(std::move(means)), stddev(std::move(stddevs)) {
  WBWAM_CHECK(!weight.empty(), "gaussian_mixture_1d: expected at least one component, got none");
  WBWAM_CHECK_SIZE(mean.size(), weight.size(), "gaussian_mixture_1d: means (one per weight)");
  WBWAM_CHECK_SIZE(stddev.size(), weight.size(), "gaussian_mixture_1d: stddevs (one per weight)");
  double total = 0.0;
  for (std::size_t i = 0; i < weight.size(); ++i) {
    WBWAM_CHECK(std::isfinite(weight[i]) && weight[i] > 0.0, "gaussian_mixture_1d: expected weight ", i,
                " finite and > 0, got ", weight[i]);
    WBWAM_CHECK(std::isfinite(mean[i]), "gaussian_mixture_1d: expected mean ", i, " finite, got ", mean[i]);
    WBWAM_CHECK(std::isfinite(stddev[i]) && stddev[i] > 0.0, "gaussian_mixture_1d: expected stddev ", i,
                " finite and > 0, got ", stddev[i]);
    total += weight[i];
  }
  for (double& w : weight) w /= total;
}

inline double gaussian_mixture_1d::data_mean() const {
  double m = 0.0;
  for (std::size_t i = 0; i < size(); ++i) m += weight[i] * mean[i];
  return m;
}

inline double gaussian_mixture_1d::data_variance() const {
  double second = 0.0;
  for (std::size_t i = 0; i < size(); ++i) second += weight[i] * (stddev[i] * stddev[i] + mean[i] * mean[i]);
  const double m = data_mean();
  return second - m * m;
}

template <TensorBackend Backend>
template <class Scalar>
Scalar gaussian_mixture_field<Backend>::velocity(const Scalar& y, double sigma) const {
  using std::exp;
  using std::log;
  const auto& mx = mixture_;
  const double a = 1.0 - sigma;
  // log r_i up to a constant: log pi_i - log v_i - (y - m_i)^2 / (2 v_i^2); subtract the max before exp.
  Scalar best(-std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < mx.size(); ++i) {
    const double var = a * a * mx.stddev[i] * mx.stddev[i] + sigma * sigma;
    const Scalar r = y - Scalar(a * mx.mean[i]);
    const Scalar logit = Scalar(log(mx.weight[i]) - 0.5 * log(var)) - r * r / Scalar(2.0 * var);
    if (logit > best) best = logit;
  }
  Scalar num(0), den(0);
  for (std::size_t i = 0; i < mx.size(); ++i) {
    const double var = a * a * mx.stddev[i] * mx.stddev[i] + sigma * sigma;
    const double c = (sigma - a * mx.stddev[i] * mx.stddev[i]) / var;
    const Scalar r = y - Scalar(a * mx.mean[i]);
    const Scalar logit = Scalar(log(mx.weight[i]) - 0.5 * log(var)) - r * r / Scalar(2.0 * var);
    const Scalar p = exp(logit - best);
    num += p * (Scalar(-mx.mean[i]) + Scalar(c) * r);
    den += p;
  }
  return num / den;
}

template <TensorBackend Backend>
void gaussian_mixture_field<Backend>::operator()(typename Backend::const_view x,
                                                 double sigma,
                                                 typename Backend::view v) const {
  const shape3 s = Backend::shape(x);
  for (index_t b = 0; b < s.batch; ++b)
    for (index_t t = 0; t < s.horizon; ++t)
      for (index_t d = 0; d < s.dim; ++d) Backend::at(v, b, t, d) = velocity(Backend::at(x, b, t, d), sigma);
}

}  // namespace wbwam
