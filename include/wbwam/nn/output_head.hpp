// SPDX-License-Identifier: BSD-3-Clause
// Wan's modulated output head: y = Linear(LN(x) ⊙ (1 + scale) + shift), (shift, scale) = base + e.
#pragma once

#include <string>

#include "wbwam/nn/linear.hpp"
#include "wbwam/nn/modulation.hpp"
#include "wbwam/nn/norm.hpp"

namespace wbwam::nn {

/// Wan's `Head`: with (shift, scale) = "<name>.modulation" {1, 2, D} + e[τ(s)] (e the time
/// embedding [N, D], not its 6·D projection), y = W(LN(x) ⊙ (1 + scale) + shift) + b,
/// LN without affine; W "<name>.head" {out, D}. Wan zero-initialises W (init_default does too),
/// so the network's first prediction is 0.
template <class Scalar>
class output_head {
 public:
  using scalar = Scalar;
  struct workspace {
    typename layer_norm<Scalar>::workspace n;
    typename linear<Scalar>::workspace l;
    matrix<Scalar> m, dm, h, u, du, dh;
  };

  output_head() = default;
  output_head(parameter_registry<Scalar>& reg, const std::string& name, index_t dim, index_t out, double eps = 1e-6)
      : norm_(reg, name + ".norm", dim, false, eps), head_(reg, name + ".head", dim, out), dim_(dim) {
    base_ = &reg.add(name + ".modulation", {1, 2, dim});
  }

  index_t dim() const { return dim_; }
  index_t output_dim() const { return head_.output_dim(); }

  template <std::uniform_random_bit_generator G>
  void init_default(G& g) const {
    init_normal(*base_, g, 1.0 / std::sqrt(static_cast<double>(dim_)));
    head_.init_zero();
  }

  void forward(workspace& ws, cref<Scalar> x, cref<Scalar> e, const time_index& tt, mref<Scalar> y) const {
    check_cols(e, dim_, "output_head e");
    ensure_shape(ws.m, e.rows(), 2 * dim_);
    ws.m.leftCols(dim_) = e.rowwise() + base_->value.row(0);
    ws.m.rightCols(dim_) = e.rowwise() + base_->value.row(1);
    ensure_shape(ws.h, x.rows(), dim_);
    ensure_shape(ws.u, x.rows(), dim_);
    norm_.forward(ws.n, x, ws.h);
    modulate<Scalar>(ws.h, ws.m, 0, tt, ws.u);
    head_.forward(ws.l, ws.u, y);
  }

  /// dy → dx (overwritten), de += ∂L/∂e.
  void backward(workspace& ws, const time_index& tt, cref<Scalar> dy, mref<Scalar> dx, mref<Scalar> de) const {
    const index_t s = ws.h.rows();
    ensure_shape(ws.du, s, dim_);
    ensure_shape(ws.dh, s, dim_);
    ensure_shape(ws.dm, ws.m.rows(), 2 * dim_);
    ws.dm.setZero();
    head_.backward(ws.l, dy, ws.du);
    modulate_backward<Scalar>(ws.h, ws.m, 0, tt, ws.du, ws.dh, ws.dm);
    norm_.backward(ws.n, ws.dh, dx);
    base_->grad.row(0) += ws.dm.leftCols(dim_).colwise().sum();
    base_->grad.row(1) += ws.dm.rightCols(dim_).colwise().sum();
    if (de.size() == 0) return;
    check_shape(de, ws.m.rows(), dim_, "output_head backward de");
    de += ws.dm.leftCols(dim_) + ws.dm.rightCols(dim_);
  }

 private:
  layer_norm<Scalar> norm_;
  linear<Scalar> head_;
  parameter<Scalar>* base_ = nullptr;
  index_t dim_ = 0;
};

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(output_head);

}  // namespace wbwam::nn
