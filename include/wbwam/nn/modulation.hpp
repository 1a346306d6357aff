// SPDX-License-Identifier: BSD-3-Clause
// adaLN-Zero modulation (Peebles & Xie 2023, DiT §3.2) in Wan's form: a learned per-block base
// plus the time projection e0, split into shift/scale/gate for attention and FFN.
#pragma once

#include <string>

#include "wbwam/nn/parameters.hpp"

namespace wbwam::nn {

/// For every token, the row of the time table it uses (e.g. 0 for the clean conditioning frame,
/// 1 for the noisy tokens). Token s is modulated by row time_index[s] of e0.
using time_index = Eigen::Matrix<index_t, Eigen::Dynamic, 1>;

/// Wan's chunk order of the 6·D modulation: e[0] shift_msa, e[1] scale_msa, e[2] gate_msa,
/// e[3] shift_mlp, e[4] scale_mlp, e[5] gate_mlp.
enum class mod_chunk : index_t {
  shift_msa = 0,
  scale_msa = 1,
  gate_msa = 2,
  shift_mlp = 3,
  scale_mlp = 4,
  gate_mlp = 5
};

/// The block's modulation m = base + e0, "<name>" of shape {1, chunks, D} (Wan's `modulation`).
/// Wan initialises the base ~ N(0, 1/D); adaLN-Zero additionally zeroes the gate chunks so that,
/// with e0 = 0 at init, every gated residual adds 0 and the block is the identity.
template <class Scalar>
class adaln_modulation {
 public:
  using scalar = Scalar;
  adaln_modulation() = default;
  adaln_modulation(parameter_registry<Scalar>& reg, const std::string& name, index_t dim, index_t chunks = 6)
      : dim_(dim), chunks_(chunks) {
    WBWAM_CHECK(dim > 0 && chunks > 0, "adaln_modulation '", name, "': expected dim, chunks > 0, got ", dim, ", ",
                chunks);
    base_ = &reg.add(name, {1, chunks, dim});
  }
  index_t dim() const { return dim_; }
  index_t chunks() const { return chunks_; }
  parameter<Scalar>& base() const { return *base_; }

  /// base ~ N(0, 1/D) except the chunks listed in `zero` (the gates for adaLN-Zero).
  template <std::uniform_random_bit_generator G>
  void init_default(G& g, std::initializer_list<index_t> zero = {2, 5}) const {
    init_normal(*base_, g, 1.0 / std::sqrt(static_cast<double>(dim_)));
    for (index_t c : zero) {
      WBWAM_CHECK(c >= 0 && c < chunks_, "adaln_modulation: chunk ", c, " out of range [0, ", chunks_, ")");
      base_->value.row(c).setZero();
    }
  }

  /// m [N, chunks·D] = e0 [N, chunks·D] + base (flattened), row by row.
  void forward(cref<Scalar> e0, mref<Scalar> m) const {
    check_cols(e0, chunks_ * dim_, "adaln_modulation e0");
    check_shape(m, e0.rows(), chunks_ * dim_, "adaln_modulation output");
    m = e0.rowwise() + flat(base_->value);
  }
  /// ∂base += Σ_n dm[n]; de0 += dm (the time projection is shared by all blocks).
  void backward(cref<Scalar> dm, mref<Scalar> de0) const {
    check_cols(dm, chunks_ * dim_, "adaln_modulation backward dm");
    flat(base_->grad) += dm.colwise().sum();
    if (de0.size() == 0) return;
    check_shape(de0, dm.rows(), chunks_ * dim_, "adaln_modulation backward de0");
    de0 += dm;
  }

 private:
  static auto flat(matrix<Scalar>& m) { return Eigen::Map<row_vector<Scalar>>(m.data(), m.size()); }
  index_t dim_ = 0, chunks_ = 6;
  parameter<Scalar>* base_ = nullptr;
};

namespace detail {
inline void check_time_index(const time_index& tt, index_t tokens, index_t rows) {
  WBWAM_CHECK(tt.size() == tokens, "time_index: expected one entry per token (", tokens, "), got ", tt.size());
  for (index_t s = 0; s < tt.size(); ++s)
    WBWAM_CHECK(tt(s) >= 0 && tt(s) < rows, "time_index[", s, "] = ", tt(s), ": expected a row in [0, ", rows, ")");
}
}  // namespace detail

/// out[s] = xn[s] ⊙ (1 + scale[τ(s)]) + shift[τ(s)], shift/scale the chunks `shift`, `shift + 1` of m.
template <class Scalar>
void modulate(cref<Scalar> xn, cref<Scalar> m, index_t shift, const time_index& tt, mref<Scalar> out) {
  const index_t d = xn.cols();
  detail::check_time_index(tt, xn.rows(), m.rows());
  WBWAM_CHECK(m.cols() >= (shift + 2) * d, "modulate: m has ", m.cols(), " columns, expected >= ", (shift + 2) * d);
  check_shape(out, xn.rows(), d, "modulate output");
  for (index_t s = 0; s < xn.rows(); ++s) {
    const auto row = m.row(tt(s));
    out.row(s) = xn.row(s).cwiseProduct(row.segment((shift + 1) * d, d)) + xn.row(s) + row.segment(shift * d, d);
  }
}
/// Backward of modulate: dxn = dout ⊙ (1 + scale), dm[τ(s)] += (dout, dout ⊙ xn) on the shift/scale chunks.
template <class Scalar>
void modulate_backward(cref<Scalar> xn,
                       cref<Scalar> m,
                       index_t shift,
                       const time_index& tt,
                       cref<Scalar> dout,
                       mref<Scalar> dxn,
                       mref<Scalar> dm) {
  const index_t d = xn.cols();
  check_shape(dm, m.rows(), m.cols(), "modulate backward dm");
  check_shape(dxn, xn.rows(), d, "modulate backward dxn");
  for (index_t s = 0; s < xn.rows(); ++s) {
    const auto row = m.row(tt(s));
    dxn.row(s) = dout.row(s).cwiseProduct(row.segment((shift + 1) * d, d)) + dout.row(s);
    dm.row(tt(s)).segment(shift * d, d) += dout.row(s);
    dm.row(tt(s)).segment((shift + 1) * d, d) += dout.row(s).cwiseProduct(xn.row(s));
  }
}

/// Gated residual x += y ⊙ gate[τ(s)], gate the chunk `gate` of m (in place on x).
template <class Scalar>
void gated_residual(cref<Scalar> y, cref<Scalar> m, index_t gate, const time_index& tt, mref<Scalar> x) {
  const index_t d = y.cols();
  detail::check_time_index(tt, y.rows(), m.rows());
  WBWAM_CHECK(m.cols() >= (gate + 1) * d, "gated_residual: m has ", m.cols(), " columns, expected >= ", (gate + 1) * d);
  check_shape(x, y.rows(), d, "gated_residual x");
  for (index_t s = 0; s < y.rows(); ++s) x.row(s) += y.row(s).cwiseProduct(m.row(tt(s)).segment(gate * d, d));
}
/// Backward of gated_residual (the identity path passes dout through unchanged):
/// dy = dout ⊙ gate, dm[τ(s)] += dout ⊙ y on the gate chunk.
template <class Scalar>
void gated_residual_backward(cref<Scalar> y,
                             cref<Scalar> m,
                             index_t gate,
                             const time_index& tt,
                             cref<Scalar> dout,
                             mref<Scalar> dy,
                             mref<Scalar> dm) {
  const index_t d = y.cols();
  check_shape(dy, y.rows(), d, "gated_residual backward dy");
  check_shape(dm, m.rows(), m.cols(), "gated_residual backward dm");
  for (index_t s = 0; s < y.rows(); ++s) {
    dy.row(s) = dout.row(s).cwiseProduct(m.row(tt(s)).segment(gate * d, d));
    dm.row(tt(s)).segment(gate * d, d) += dout.row(s).cwiseProduct(y.row(s));
  }
}

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(adaln_modulation);

}  // namespace wbwam::nn
