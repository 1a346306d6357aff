// SPDX-License-Identifier: BSD-3-Clause
// Linear: y = x Wᵀ + b (PyTorch nn.Linear layout, W [out, in]).
#pragma once

#include <string>

#include "wbwam/nn/detail/packed_gemm.hpp"
#include "wbwam/nn/module.hpp"
#include "wbwam/nn/parameters.hpp"

namespace wbwam::nn {

/// y = x Wᵀ + b. Parameters "<name>.weight" {out, in} and, with bias, "<name>.bias" {out}.
/// Backward: ∂W += dyᵀ x, ∂b += Σ_rows dy, dx = dy W.
template <class Scalar>
class linear {
 public:
  using scalar = Scalar;
  struct workspace {
    matrix<Scalar> x;  // the input of the last forward
  };

  linear() = default;
  linear(parameter_registry<Scalar>& reg, const std::string& name, index_t in, index_t out, bool bias = true)
      : in_(in), out_(out) {
    WBWAM_CHECK(in > 0 && out > 0, "linear '", name, "': expected positive in/out features, got ", in, " -> ", out);
    weight_ = &reg.add(name + ".weight", {out, in});
    if (bias) bias_ = &reg.add(name + ".bias", {out});
  }

  index_t input_dim() const { return in_; }
  index_t output_dim() const { return out_; }
  bool has_bias() const { return bias_ != nullptr; }
  parameter<Scalar>& weight() const { return *weight_; }
  parameter<Scalar>& bias() const {
    WBWAM_CHECK(bias_ != nullptr, "linear '", weight_->name, "': has no bias");
    return *bias_;
  }

  /// PyTorch's default init: W, b ~ U(±1/sqrt(in)).
  template <std::uniform_random_bit_generator G>
  void init_default(G& g) const {
    const double bound = 1.0 / std::sqrt(static_cast<double>(in_));
    init_uniform(*weight_, g, bound);
    if (bias_) init_uniform(*bias_, g, bound);
  }
  /// W = 0, b = 0 (adaLN-Zero projections, zero-initialised heads).
  void init_zero() const {
    weight_->value.setZero();
    if (bias_) bias_->value.setZero();
  }

  void apply(cref<Scalar> x, mref<Scalar> y) const {
    check_cols(x, in_, "linear input");
    check_shape(y, x.rows(), out_, "linear output");
    y.noalias() = x * weight_->value.transpose();
    if (bias_) y.rowwise() += bias_->row();
  }

  /// W and b packed once for repeated inference calls (a snapshot: repack after the weights change).
  using packed = detail::packed_weight<Scalar>;
  void pack(packed& p) const { detail::pack_weight(weight_->value, bias_ ? &bias_->value : nullptr, p); }
  /// `apply` with the packed weights of `pack` (no allocation).
  void apply(const packed& p, cref<Scalar> x, mref<Scalar> y) const {
    WBWAM_CHECK(p.out == out_ && p.in == in_, "linear: packed weights of [", p.out, ", ", p.in, "], expected [", out_,
                ", ", in_, "]");
    detail::packed_apply(p, x, y);
  }

  void forward(workspace& ws, cref<Scalar> x, mref<Scalar> y) const {
    apply(x, y);
    ws.x = x;
  }

  void backward(workspace& ws, cref<Scalar> dy, mref<Scalar> dx) const {
    check_shape(dy, ws.x.rows(), out_, "linear backward dy");
    weight_->grad.noalias() += dy.transpose() * ws.x;
    if (bias_) bias_->grad.row(0) += dy.colwise().sum();
    if (dx.size() == 0) return;
    check_shape(dx, ws.x.rows(), in_, "linear backward dx");
    dx.noalias() = dy * weight_->value;
  }

 private:
  index_t in_ = 0, out_ = 0;
  parameter<Scalar>* weight_ = nullptr;
  parameter<Scalar>* bias_ = nullptr;
};

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(linear);

}  // namespace wbwam::nn
