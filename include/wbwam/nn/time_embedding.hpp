// SPDX-License-Identifier: BSD-3-Clause
// The diffusion-time conditioning of Wan / Fast-WAM: the sinusoidal embedding of the model timestep
// t = 1000·σ and the MLP that turns it into the adaLN modulation input.
#pragma once

#include <cmath>
#include <string>

#include "wbwam/flow/time.hpp"
#include "wbwam/nn/activations.hpp"
#include "wbwam/nn/linear.hpp"

namespace wbwam::nn {

/// The model timestep of a noise level: t = 1000·σ (flow/time.hpp, num_train_timesteps = 1000).
using ::wbwam::model_timestep;

namespace detail {
/// The frequencies ω_j = 10000^(−j/h), j < h, of timestep_embedding (computed once per width;
/// the same expression, so the same values).
inline void timestep_frequencies(index_t half, Eigen::VectorXd& w) {
  if (w.size() == half) return;
  w.resize(half);
  for (index_t j = 0; j < half; ++j) w(j) = std::pow(10000.0, -static_cast<double>(j) / static_cast<double>(half));
}
/// timestep_embedding with the frequencies given by `omega(j)` (a table or the expression itself).
template <class Scalar, class Omega>
void timestep_embedding_by(const Eigen::Ref<const Eigen::VectorXd>& t, Omega&& omega, mref<Scalar> out) {
  const index_t dim = out.cols(), half = dim / 2;
  WBWAM_CHECK(dim > 0 && dim % 2 == 0, "timestep_embedding: expected an even dim, got ", dim);
  check_shape(out, t.size(), dim, "timestep_embedding output");
  for (index_t n = 0; n < t.size(); ++n) {
    WBWAM_CHECK(std::isfinite(t(n)), "timestep_embedding: expected finite timesteps, got t[", n, "] = ", t(n));
    for (index_t j = 0; j < half; ++j) {
      const double w = omega(j);
      out(n, j) = static_cast<Scalar>(std::cos(t(n) * w));
      out(n, half + j) = static_cast<Scalar>(std::sin(t(n) * w));
    }
  }
}
template <class Scalar>
void timestep_embedding_with(const Eigen::Ref<const Eigen::VectorXd>& t, const Eigen::VectorXd& w, mref<Scalar> out) {
  timestep_embedding_by<Scalar>(t, [&](index_t j) { return w(j); }, out);
}
}  // namespace detail

/// Wan's `sinusoidal_embedding_1d(dim, t)` (Vaswani et al. 2017 §3.5, cos first):
/// out[n] = [cos(t_n ω_0), …, cos(t_n ω_{h−1}), sin(t_n ω_0), …, sin(t_n ω_{h−1})],
/// h = dim/2, ω_j = 10000^(−j/h). Computed in double. t [N], out [N, dim], dim even.
template <class Scalar>
void timestep_embedding(const Eigen::Ref<const Eigen::VectorXd>& t, mref<Scalar> out) {
  const double half = static_cast<double>(out.cols() / 2);
  detail::timestep_embedding_by<Scalar>(
      t, [half](index_t j) { return std::pow(10000.0, -static_cast<double>(j) / half); }, out);
}

/// Wan's time MLP: e = W₂ silu(W₁ sinusoid(t) + b₁) + b₂  [N, D]  ("<prefix>time_embedding.{0,2}"),
/// e0 = W₃ silu(e) + b₃  [N, 6D]  ("<prefix>time_projection.1"), the adaLN modulation input of
/// every block (added to each block's learned base, see adaln_modulation); e feeds the output head.
/// adaLN-Zero: `init_default` zero-initialises W₃, b₃, so e0 = 0 at init.
template <class Scalar>
class time_embedder {
 public:
  using scalar = Scalar;
  struct workspace {
    typename linear<Scalar>::workspace l1, l2, l3;
    matrix<Scalar> s, h, a, e, b, da, dh, de, db;
    Eigen::VectorXd freqs;  // the sinusoid's frequencies (detail::timestep_frequencies)
  };

  time_embedder() = default;
  time_embedder(
      parameter_registry<Scalar>& reg, const std::string& prefix, index_t freq_dim, index_t dim, index_t chunks = 6)
      : l1_(reg, prefix + "time_embedding.0", freq_dim, dim),
        l2_(reg, prefix + "time_embedding.2", dim, dim),
        l3_(reg, prefix + "time_projection.1", dim, chunks * dim) {}

  index_t freq_dim() const { return l1_.input_dim(); }
  index_t dim() const { return l2_.output_dim(); }
  index_t modulation_dim() const { return l3_.output_dim(); }

  template <std::uniform_random_bit_generator G>
  void init_default(G& g) const {
    l1_.init_default(g);
    l2_.init_default(g);
    l3_.init_zero();
  }
  const linear<Scalar>& projection() const { return l3_; }

  /// t [N] model timesteps → e [N, D], e0 [N, chunks·D].
  void forward(workspace& ws, const Eigen::Ref<const Eigen::VectorXd>& t, mref<Scalar> e, mref<Scalar> e0) const {
    const index_t n = t.size();
    ensure_shape(ws.s, n, freq_dim());
    ensure_shape(ws.h, n, dim());
    ensure_shape(ws.a, n, dim());
    ensure_shape(ws.b, n, dim());
    detail::timestep_frequencies(freq_dim() / 2, ws.freqs);
    detail::timestep_embedding_with<Scalar>(t, ws.freqs, ws.s);
    l1_.forward(ws.l1, ws.s, ws.h);
    ws.a = ws.h.unaryExpr([](Scalar v) { return silu(v); });
    l2_.forward(ws.l2, ws.a, e);
    ws.e = e;
    ws.b = ws.e.unaryExpr([](Scalar v) { return silu(v); });
    l3_.forward(ws.l3, ws.b, e0);
  }

  /// ∂L/∂e (may be empty: e unused) and ∂L/∂e0 → parameter gradients (timesteps are not differentiated).
  void backward(workspace& ws, cref<Scalar> de, cref<Scalar> de0) const {
    const index_t n = ws.e.rows();
    ensure_shape(ws.db, n, dim());
    ensure_shape(ws.de, n, dim());
    ensure_shape(ws.da, n, dim());
    ensure_shape(ws.dh, n, dim());
    l3_.backward(ws.l3, de0, ws.db);
    ws.de = ws.db.cwiseProduct(ws.e.unaryExpr([](Scalar v) { return silu_grad(v); }));
    if (de.size() != 0) {
      check_shape(de, n, dim(), "time_embedder backward de");
      ws.de += de;
    }
    l2_.backward(ws.l2, ws.de, ws.da);
    ws.dh = ws.da.cwiseProduct(ws.h.unaryExpr([](Scalar v) { return silu_grad(v); }));
    l1_.backward(ws.l1, ws.dh, no_grad<Scalar>());
  }

 private:
  linear<Scalar> l1_, l2_, l3_;
};

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(time_embedder);

}  // namespace wbwam::nn
