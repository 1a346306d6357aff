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
  return Scalar(0.5) * (Scalar(1) + t) +
         Scalar(0.5) * x * (Scalar(1) - t * t) * c * (Scalar(1) + Scalar(3) * k * x * x);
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

/// GELU(tanh) as a Module over rows of width `dim` (vectorised: Eigen's packet tanh).
template <class Scalar>
class gelu {
 public:
  using scalar = Scalar;
  struct workspace {
    matrix<Scalar> x, t;  // input and tanh(c(x + kx³)) of the last forward
  };
  gelu() = default;
  explicit gelu(index_t dim) : dim_(dim) {}
  index_t input_dim() const { return dim_; }
  index_t output_dim() const { return dim_; }

  void apply(cref<Scalar> x, mref<Scalar> y) const {
    check_cols(x, dim_, "gelu input");
    check_shape(y, x.rows(), dim_, "gelu output");
    y.array() = Scalar(0.5) * x.array() * (Scalar(1) + (c() * (x.array() + k() * x.array().cube())).tanh());
  }
  void forward(workspace& ws, cref<Scalar> x, mref<Scalar> y) const {
    check_cols(x, dim_, "gelu input");
    check_shape(y, x.rows(), dim_, "gelu output");
    ws.x = x;
    ensure_shape(ws.t, x.rows(), dim_);
    ws.t.array() = (c() * (x.array() + k() * x.array().cube())).tanh();
    y.array() = Scalar(0.5) * x.array() * (Scalar(1) + ws.t.array());
  }
  void backward(workspace& ws, cref<Scalar> dy, mref<Scalar> dx) const {
    check_shape(dy, ws.x.rows(), dim_, "gelu backward dy");
    if (dx.size() == 0) return;
    check_shape(dx, ws.x.rows(), dim_, "gelu backward dx");
    const auto x = ws.x.array();
    const auto t = ws.t.array();
    dx.array() = dy.array() * (Scalar(0.5) * (Scalar(1) + t) + Scalar(0.5) * c() * x * (Scalar(1) - t.square()) *
                                                                   (Scalar(1) + Scalar(3) * k() * x.square()));
  }

 private:
  static Scalar c() { return static_cast<Scalar>(0.79788456080286535588); }
  static Scalar k() { return static_cast<Scalar>(0.044715); }
  index_t dim_ = 0;
};

/// SiLU as a Module over rows of width `dim` (vectorised: Eigen's packet exp).
template <class Scalar>
class silu_module {
 public:
  using scalar = Scalar;
  struct workspace {
    matrix<Scalar> x, s;  // input and sigmoid(x) of the last forward
  };
  silu_module() = default;
  explicit silu_module(index_t dim) : dim_(dim) {}
  index_t input_dim() const { return dim_; }
  index_t output_dim() const { return dim_; }

  void apply(cref<Scalar> x, mref<Scalar> y) const {
    check_cols(x, dim_, "silu input");
    check_shape(y, x.rows(), dim_, "silu output");
    y.array() = x.array() / (Scalar(1) + (-x.array()).exp());
  }
  void forward(workspace& ws, cref<Scalar> x, mref<Scalar> y) const {
    check_cols(x, dim_, "silu input");
    check_shape(y, x.rows(), dim_, "silu output");
    ws.x = x;
    ensure_shape(ws.s, x.rows(), dim_);
    ws.s.array() = Scalar(1) / (Scalar(1) + (-x.array()).exp());
    y.array() = x.array() * ws.s.array();
  }
  void backward(workspace& ws, cref<Scalar> dy, mref<Scalar> dx) const {
    check_shape(dy, ws.x.rows(), dim_, "silu backward dy");
    if (dx.size() == 0) return;
    check_shape(dx, ws.x.rows(), dim_, "silu backward dx");
    const auto s = ws.s.array();
    dx.array() = dy.array() * s * (Scalar(1) + ws.x.array() * (Scalar(1) - s));
  }

 private:
  index_t dim_ = 0;
};

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(gelu);
WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(silu_module);

}  // namespace wbwam::nn
