// SPDX-License-Identifier: BSD-3-Clause
// LayerNorm (with or without affine) and RMSNorm over the feature dimension of each row.
#pragma once

#include <string>

#include "wbwam/nn/detail/norm_kernels.hpp"
#include "wbwam/nn/module.hpp"
#include "wbwam/nn/parameters.hpp"

namespace wbwam::nn {

/// LayerNorm (Ba et al. 2016): y = (x − μ)/sqrt(σ² + eps) ⊙ γ + β per row, σ² the biased variance.
/// With `affine`, parameters "<name>.weight" {d} (init 1) and "<name>.bias" {d} (init 0); without,
/// y = x̂ (Wan's norm1/norm2 before adaLN modulation). Wan uses eps = 1e-6.
template <class Scalar>
class layer_norm {
 public:
  using scalar = Scalar;
  struct workspace {
    matrix<Scalar> xhat, g;
    vector<Scalar> rstd;
  };

  layer_norm() = default;
  layer_norm(parameter_registry<Scalar>& reg, const std::string& name, index_t dim, bool affine, double eps = 1e-6)
      : dim_(dim), eps_(static_cast<Scalar>(eps)) {
    WBWAM_CHECK(dim > 0 && eps > 0, "layer_norm '", name, "': expected dim > 0 and eps > 0, got ", dim, ", ", eps);
    if (affine) {
      weight_ = &reg.add(name + ".weight", {dim});
      bias_ = &reg.add(name + ".bias", {dim});
      weight_->value.setOnes();
    }
  }

  index_t input_dim() const { return dim_; }
  index_t output_dim() const { return dim_; }
  bool affine() const { return weight_ != nullptr; }

  /// Inference forward (no workspace, no allocation).
  void apply(cref<Scalar> x, mref<Scalar> y) const {
    using std::sqrt;
    check_cols(x, dim_, "layer_norm input");
    check_shape(y, x.rows(), dim_, "layer_norm output");
    const Scalar inv_d = Scalar(1) / static_cast<Scalar>(dim_);
    for (index_t i = 0; i < x.rows(); ++i) {
      const Scalar mu = x.row(i).sum() * inv_d;
      y.row(i) = x.row(i).array() - mu;
      y.row(i) *= Scalar(1) / sqrt(y.row(i).squaredNorm() * inv_d + eps_);
    }
    if (affine()) y = (y.array().rowwise() * weight_->row().array()).rowwise() + bias_->row().array();
  }

  void forward(workspace& ws, cref<Scalar> x, mref<Scalar> y) const {
    check_cols(x, dim_, "layer_norm input");
    check_shape(y, x.rows(), dim_, "layer_norm output");
    detail::layer_norm_forward(x, eps_, ws.xhat, ws.rstd);
    if (affine())
      y = (ws.xhat.array().rowwise() * weight_->row().array()).rowwise() + bias_->row().array();
    else
      y = ws.xhat;
  }

  void backward(workspace& ws, cref<Scalar> dy, mref<Scalar> dx) const {
    check_shape(dy, ws.xhat.rows(), dim_, "layer_norm backward dy");
    if (affine()) {
      weight_->grad.row(0) += (dy.array() * ws.xhat.array()).colwise().sum().matrix();
      bias_->grad.row(0) += dy.colwise().sum();
    }
    if (dx.size() == 0) return;
    check_shape(dx, ws.xhat.rows(), dim_, "layer_norm backward dx");
    if (affine()) {
      ensure_shape(ws.g, dy.rows(), dim_);
      ws.g = dy.array().rowwise() * weight_->row().array();
      detail::layer_norm_backward(ws.g, ws.xhat, ws.rstd, dx);
    } else {
      detail::layer_norm_backward(dy, ws.xhat, ws.rstd, dx);
    }
  }

 private:
  index_t dim_ = 0;
  Scalar eps_ = Scalar(1e-6);
  parameter<Scalar>* weight_ = nullptr;
  parameter<Scalar>* bias_ = nullptr;
};

/// RMSNorm (Zhang & Sennrich 2019): y = x / sqrt(mean(x²) + eps) ⊙ γ per row, "<name>.weight" {d}
/// (init 1). Wan's q/k norm normalises over the whole inner dimension (all heads together), so
/// it is applied to the [S, heads·head_dim] projection, before RoPE.
template <class Scalar>
class rms_norm {
 public:
  using scalar = Scalar;
  struct workspace {
    matrix<Scalar> xhat, g;
    vector<Scalar> rstd;
  };

  rms_norm() = default;
  rms_norm(parameter_registry<Scalar>& reg, const std::string& name, index_t dim, double eps = 1e-6)
      : dim_(dim), eps_(static_cast<Scalar>(eps)) {
    WBWAM_CHECK(dim > 0 && eps > 0, "rms_norm '", name, "': expected dim > 0 and eps > 0, got ", dim, ", ", eps);
    weight_ = &reg.add(name + ".weight", {dim});
    weight_->value.setOnes();
  }

  index_t input_dim() const { return dim_; }
  index_t output_dim() const { return dim_; }

  /// Inference forward (no workspace, no allocation).
  void apply(cref<Scalar> x, mref<Scalar> y) const {
    using std::sqrt;
    check_cols(x, dim_, "rms_norm input");
    check_shape(y, x.rows(), dim_, "rms_norm output");
    const Scalar inv_d = Scalar(1) / static_cast<Scalar>(dim_);
    for (index_t i = 0; i < x.rows(); ++i)
      y.row(i) = x.row(i).cwiseProduct(weight_->row()) * (Scalar(1) / sqrt(x.row(i).squaredNorm() * inv_d + eps_));
  }

  void forward(workspace& ws, cref<Scalar> x, mref<Scalar> y) const {
    check_cols(x, dim_, "rms_norm input");
    check_shape(y, x.rows(), dim_, "rms_norm output");
    detail::rms_norm_forward(x, eps_, ws.xhat, ws.rstd);
    y = ws.xhat.array().rowwise() * weight_->row().array();
  }

  void backward(workspace& ws, cref<Scalar> dy, mref<Scalar> dx) const {
    check_shape(dy, ws.xhat.rows(), dim_, "rms_norm backward dy");
    weight_->grad.row(0) += (dy.array() * ws.xhat.array()).colwise().sum().matrix();
    if (dx.size() == 0) return;
    check_shape(dx, ws.xhat.rows(), dim_, "rms_norm backward dx");
    ensure_shape(ws.g, dy.rows(), dim_);
    ws.g = dy.array().rowwise() * weight_->row().array();
    detail::rms_norm_backward(ws.g, ws.xhat, ws.rstd, dx);
  }

 private:
  index_t dim_ = 0;
  Scalar eps_ = Scalar(1e-6);
  parameter<Scalar>* weight_ = nullptr;
};

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(layer_norm);
WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(rms_norm);

}  // namespace wbwam::nn
