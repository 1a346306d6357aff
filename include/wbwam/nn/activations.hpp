// SPDX-License-Identifier: BSD-3-Clause
// Elementwise activations: GELU (tanh approximation) and SiLU, with derivatives.
#pragma once

#include <cmath>
#include <numbers>

#include "wbwam/nn/module.hpp"

namespace wbwam::nn {

/// GELU, tanh approximation (Hendrycks & Gimpel 2016, PyTorch approximate="tanh"):
/// gelu(x) = ½x(1 + tanh(c(x + 0.044715x³))), c = sqrt(2/π).
template <class Scalar>
Scalar gelu_tanh(Scalar x) {
  using std::tanh;
  const Scalar c = static_cast<Scalar>(0.79788456080286535588);  // sqrt(2/pi)
  const Scalar k = static_cast<Scalar>(0.044715);
  return Scalar(0.5) * x * (Scalar(1) + tanh(c * (x + k * x * x * x)));
}
/// d gelu/dx = ½(1 + t) + ½x(1 − t²)·c(1 + 3·0.044715x²), t = tanh(c(x + 0.044715x³)).
template <class Scalar>
Scalar gelu_tanh_grad(Scalar x) {
  using std::tanh;
  const Scalar c = static_cast<Scalar>(0.79788456080286535588);
  const Scalar k = static_cast<Scalar>(0.044715);
  const Scalar t = tanh(c * (x + k * x * x * x));
  return Scalar(0.5) * (Scalar(1) + t) + Scalar(0.5) * x * (Scalar(1) - t * t) * c * (Scalar(1) + Scalar(3) * k * x * x);
}
/// SiLU (swish): silu(x) = x·s(x), s the logistic sigmoid.
template <class Scalar>
Scalar silu(Scalar x) {
  using std::exp;
  return x / (Scalar(1) + exp(-x));
}
/// d silu/dx = s(x)(1 + x(1 − s(x))).
template <class Scalar>
Scalar silu_grad(Scalar x) {
  using std::exp;
  const Scalar s = Scalar(1) / (Scalar(1) + exp(-x));
  return s * (Scalar(1) + x * (Scalar(1) - s));
}

namespace detail {
template <class Scalar, Scalar (*F)(Scalar), Scalar (*DF)(Scalar)>
class activation {
 public:
  using scalar = Scalar;
  struct workspace {
    matrix<Scalar> x;
  };
  activation() = default;
  explicit activation(index_t dim) : dim_(dim) {}
  index_t input_dim() const { return dim_; }
  index_t output_dim() const { return dim_; }

  void apply(cref<Scalar> x, mref<Scalar> y) const {
    check_cols(x, dim_, "activation input");
    check_shape(y, x.rows(), dim_, "activation output");
    y = x.unaryExpr([](Scalar v) { return F(v); });
  }
  void forward(workspace& ws, cref<Scalar> x, mref<Scalar> y) const {
    apply(x, y);
    ws.x = x;
  }
  void backward(workspace& ws, cref<Scalar> dy, mref<Scalar> dx) const {
    check_shape(dy, ws.x.rows(), dim_, "activation backward dy");
    if (dx.size() == 0) return;
    check_shape(dx, ws.x.rows(), dim_, "activation backward dx");
    dx = dy.cwiseProduct(ws.x.unaryExpr([](Scalar v) { return DF(v); }));
  }

 private:
  index_t dim_ = 0;
};
}  // namespace detail

/// GELU(tanh) as a Module over rows of width `dim`.
template <class Scalar>
using gelu = detail::activation<Scalar, &gelu_tanh<Scalar>, &gelu_tanh_grad<Scalar>>;
/// SiLU as a Module over rows of width `dim`.
template <class Scalar>
using silu_module = detail::activation<Scalar, &silu<Scalar>, &silu_grad<Scalar>>;

}  // namespace wbwam::nn
