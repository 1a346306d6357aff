// SPDX-License-Identifier: BSD-3-Clause
// Test helpers: random matrices and central-difference gradients (the independent reference for
// every backward pass).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "wbwam/core/random.hpp"
#include "wbwam/nn/parameters.hpp"

namespace wbwam::test {

using mat = nn::matrix<double>;

inline mat random_matrix(pcg32& g, index_t rows, index_t cols, double scale = 1.0) {
  mat m(rows, cols);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = scale * standard_normal(g);
  return m;
}

/// Central differences (L(θ + h) − L(θ − h)) / 2h of loss() for every entry of m (perturbed in place).
template <class F>
mat numeric_gradient(mat& m, F&& loss, double h = 1e-5) {
  mat g(m.rows(), m.cols());
  for (index_t i = 0; i < m.size(); ++i) {
    const double v = m.data()[i];
    m.data()[i] = v + h;
    const double lp = loss();
    m.data()[i] = v - h;
    const double lm = loss();
    m.data()[i] = v;
    g.data()[i] = (lp - lm) / (2 * h);
  }
  return g;
}

/// max |a − n| / max(max |n|, floor) ≤ rtol.
inline void expect_grad_near(
    const mat& analytic, const mat& numeric, double rtol, const std::string& what, double floor = 1e-8) {
  ASSERT_EQ(analytic.rows(), numeric.rows()) << what;
  ASSERT_EQ(analytic.cols(), numeric.cols()) << what;
  const double scale = std::max(numeric.cwiseAbs().maxCoeff(), floor);
  const double err = (analytic - numeric).cwiseAbs().maxCoeff();
  EXPECT_LE(err / scale, rtol) << what << ": max abs error " << err << " at gradient scale " << scale;
}

/// Compare every parameter gradient of `reg` (already accumulated by a backward of loss()) with
/// central differences. Parameters whose numeric gradient is identically zero are also checked.
template <class F>
void expect_param_grads(nn::parameter_registry<double>& reg, F&& loss, double rtol = 1e-6) {
  for (auto& p : reg) {
    const mat analytic = p.grad;
    const mat numeric = numeric_gradient(p.value, loss);
    expect_grad_near(analytic, numeric, rtol, "parameter " + p.name);
  }
}

/// Σ w ⊙ y, the scalar probe loss whose gradient with respect to y is w.
inline double probe(const mat& y, const mat& w) { return (y.array() * w.array()).sum(); }

}  // namespace wbwam::test
