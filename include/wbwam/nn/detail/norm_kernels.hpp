// SPDX-License-Identifier: BSD-3-Clause
// Row-wise normalisation kernels (LayerNorm, RMSNorm) and their backward passes.
#pragma once

#include <cmath>

#include "wbwam/nn/tensor.hpp"

namespace wbwam::nn::detail {

/// LayerNorm statistics: xhat = (x − μ)·r, r = 1/sqrt(var + eps) with the biased variance.
template <class Scalar, class X>
void layer_norm_forward(const X& x, Scalar eps, matrix<Scalar>& xhat, vector<Scalar>& rstd) {
  using std::sqrt;
  ensure_shape(xhat, x.rows(), x.cols());
  ensure_size(rstd, x.rows());
  const Scalar inv_d = Scalar(1) / static_cast<Scalar>(x.cols());
  for (index_t i = 0; i < x.rows(); ++i) {
    const Scalar mu = x.row(i).sum() * inv_d;
    xhat.row(i) = x.row(i).array() - mu;
    const Scalar var = xhat.row(i).squaredNorm() * inv_d;
    rstd(i) = Scalar(1) / sqrt(var + eps);
    xhat.row(i) *= rstd(i);
  }
}

/// dx = r·(g − mean(g) − xhat·mean(g ⊙ xhat)) with g = ∂L/∂xhat (in-place allowed: dx may alias g).
template <class Scalar, class G, class DX>
void layer_norm_backward(const G& g, const matrix<Scalar>& xhat, const vector<Scalar>& rstd, DX& dx) {
  const Scalar inv_d = Scalar(1) / static_cast<Scalar>(xhat.cols());
  for (index_t i = 0; i < xhat.rows(); ++i) {
    const Scalar mg = g.row(i).sum() * inv_d;
    const Scalar mgx = g.row(i).dot(xhat.row(i)) * inv_d;
    dx.row(i) = rstd(i) * (g.row(i).array() - mg - xhat.row(i).array() * mgx);
  }
}

/// RMSNorm statistics: xhat = x·r, r = 1/sqrt(mean(x²) + eps).
template <class Scalar, class X>
void rms_norm_forward(const X& x, Scalar eps, matrix<Scalar>& xhat, vector<Scalar>& rstd) {
  using std::sqrt;
  ensure_shape(xhat, x.rows(), x.cols());
  ensure_size(rstd, x.rows());
  const Scalar inv_d = Scalar(1) / static_cast<Scalar>(x.cols());
  for (index_t i = 0; i < x.rows(); ++i) {
    rstd(i) = Scalar(1) / sqrt(x.row(i).squaredNorm() * inv_d + eps);
    xhat.row(i) = x.row(i) * rstd(i);
  }
}

/// dx = r·(g − xhat·mean(g ⊙ xhat)).
template <class Scalar, class G, class DX>
void rms_norm_backward(const G& g, const matrix<Scalar>& xhat, const vector<Scalar>& rstd, DX& dx) {
  const Scalar inv_d = Scalar(1) / static_cast<Scalar>(xhat.cols());
  for (index_t i = 0; i < xhat.rows(); ++i) {
    const Scalar mgx = g.row(i).dot(xhat.row(i)) * inv_d;
    dx.row(i) = rstd(i) * (g.row(i).array() - xhat.row(i).array() * mgx);
  }
}

}  // namespace wbwam::nn::detail
