// SPDX-License-Identifier: BSD-3-Clause
// The transformer feed-forward network Linear → GELU(tanh) → Linear (Wan's `ffn`, also the
// text-context MLP of the action expert).
#pragma once

#include <string>

#include "wbwam/nn/activations.hpp"
#include "wbwam/nn/linear.hpp"

namespace wbwam::nn {

/// y = W₂ gelu_tanh(W₁x + b₁) + b₂. Parameters "<name>.0.{weight,bias}" {hidden, in} and
/// "<name>.2.{weight,bias}" {out, hidden} (the indices of Wan's nn.Sequential).
template <class Scalar>
class feed_forward {
 public:
  using scalar = Scalar;
  struct workspace {
    typename linear<Scalar>::workspace l1, l2;
    typename gelu<Scalar>::workspace act;
    matrix<Scalar> h, a, dh, da;
  };

  feed_forward() = default;
  feed_forward(parameter_registry<Scalar>& reg, const std::string& name, index_t in, index_t hidden, index_t out)
      : fc1_(reg, name + ".0", in, hidden), act_(hidden), fc2_(reg, name + ".2", hidden, out) {}

  index_t input_dim() const { return fc1_.input_dim(); }
  index_t output_dim() const { return fc2_.output_dim(); }
  index_t hidden_dim() const { return fc1_.output_dim(); }
  const linear<Scalar>& fc1() const { return fc1_; }
  const linear<Scalar>& fc2() const { return fc2_; }

  template <std::uniform_random_bit_generator G>
  void init_default(G& g) const {
    fc1_.init_default(g);
    fc2_.init_default(g);
  }

  void apply(cref<Scalar> x, mref<Scalar> y, matrix<Scalar>& scratch) const {
    ensure_shape(scratch, x.rows(), hidden_dim());
    fc1_.apply(x, scratch);
    act_.apply(scratch, scratch);
    fc2_.apply(scratch, y);
  }
  /// Both layers packed for repeated inference (linear::pack).
  struct packed {
    typename linear<Scalar>::packed fc1, fc2;
  };
  void pack(packed& p) const {
    fc1_.pack(p.fc1);
    fc2_.pack(p.fc2);
  }
  /// `apply` with packed layers; `hidden` [S, hidden] is a scratch buffer.
  void apply(const packed& p, cref<Scalar> x, mref<Scalar> y, matrix<Scalar>& hidden) const {
    ensure_shape(hidden, x.rows(), hidden_dim());
    fc1_.apply(p.fc1, x, hidden);
    act_.apply(hidden, hidden);
    fc2_.apply(p.fc2, hidden, y);
  }
  /// Inference forward with a local scratch buffer (allocates); hot loops use the 3-argument overload.
  void apply(cref<Scalar> x, mref<Scalar> y) const {
    matrix<Scalar> scratch;
    apply(x, y, scratch);
  }

  void forward(workspace& ws, cref<Scalar> x, mref<Scalar> y) const {
    ensure_shape(ws.h, x.rows(), hidden_dim());
    ensure_shape(ws.a, x.rows(), hidden_dim());
    fc1_.forward(ws.l1, x, ws.h);
    act_.forward(ws.act, ws.h, ws.a);
    fc2_.forward(ws.l2, ws.a, y);
  }

  void backward(workspace& ws, cref<Scalar> dy, mref<Scalar> dx) const {
    ensure_shape(ws.da, dy.rows(), hidden_dim());
    ensure_shape(ws.dh, dy.rows(), hidden_dim());
    fc2_.backward(ws.l2, dy, ws.da);
    act_.backward(ws.act, ws.da, ws.dh);
    fc1_.backward(ws.l1, ws.dh, dx);
  }

 private:
  linear<Scalar> fc1_;
  gelu<Scalar> act_;
  linear<Scalar> fc2_;
};

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(feed_forward);

}  // namespace wbwam::nn
