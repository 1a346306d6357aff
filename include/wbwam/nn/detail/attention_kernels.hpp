// SPDX-License-Identifier: BSD-3-Clause
// Scaled dot-product attention kernels over [S, heads·head_dim] row-major q, k, v.
#pragma once

#include <cmath>
#include <limits>
#include <utility>

#include "wbwam/nn/tensor.hpp"

namespace wbwam::nn::detail {

using mask_row_t = decltype(std::declval<const mask_matrix&>().row(0));

/// Masked row softmax in place: entries with mask false get probability 0; a row with no allowed
/// entry becomes all zeros (the query attends to nothing, its output is 0). The exponentials run
/// vectorised over the whole row (masked entries are exponentiated at 0 and then zeroed), so a mask
/// costs a select, not a scalar exp per entry.
template <class Row, class MaskRow>
void masked_softmax_row(Row row, const MaskRow* mask_row) {
  using Scalar = typename Row::Scalar;
  static_assert(Row::InnerStrideAtCompileTime == 1, "masked_softmax_row: expected a contiguous row");
  constexpr Scalar neg_inf = -std::numeric_limits<Scalar>::infinity();
  if (mask_row == nullptr) {
    const Scalar mx = row.maxCoeff();
    row = (row.array() - mx).exp();
    row /= row.sum();
    return;
  }
  const index_t n = row.size();
  Scalar* r = row.data();
  const bool* m = mask_row->data();
  Scalar mx = neg_inf;
  for (index_t j = 0; j < n; ++j) mx = m[j] && r[j] > mx ? r[j] : mx;
  if (mx == neg_inf) {
    row.setZero();
    return;
  }
  for (index_t j = 0; j < n; ++j) r[j] = m[j] ? r[j] - mx : Scalar(0);
  row = row.array().exp();
  for (index_t j = 0; j < n; ++j) r[j] = m[j] ? r[j] : Scalar(0);
  row /= row.sum();
}

/// out_h = softmax(scale · q_h k_hᵀ, mask) v_h for every head h. `probs` [heads·Sq, Sk] receives
/// the attention probabilities (head h in rows [h·Sq, (h+1)·Sq)).
template <class Scalar>
void sdpa_forward(const cref<Scalar>& q,
                  const cref<Scalar>& k,
                  const cref<Scalar>& v,
                  const mask_matrix* mask,
                  index_t heads,
                  index_t head_dim,
                  Scalar scale,
                  matrix<Scalar>& probs,
                  mref<Scalar>& out) {
  const index_t sq = q.rows(), sk = k.rows();
  ensure_shape(probs, heads * sq, sk);
  for (index_t h = 0; h < heads; ++h) {
    auto p = probs.middleRows(h * sq, sq);
    p.noalias() = scale * q.middleCols(h * head_dim, head_dim) * k.middleCols(h * head_dim, head_dim).transpose();
    for (index_t i = 0; i < sq; ++i) {
      if (mask) {
        const mask_row_t mrow = mask->row(i);
        masked_softmax_row(p.row(i), &mrow);
      } else {
        masked_softmax_row(p.row(i), static_cast<const mask_row_t*>(nullptr));
      }
    }
    out.middleCols(h * head_dim, head_dim).noalias() = p * v.middleCols(h * head_dim, head_dim);
  }
}

/// Backward of sdpa_forward: with P the probabilities and dO = ∂L/∂out,
/// dV_h = P_hᵀ dO_h, dP_h = dO_h V_hᵀ, dS_h = P_h ⊙ (dP_h − rowsum(dP_h ⊙ P_h)),
/// dQ_h = scale · dS_h K_h, dK_h = scale · dS_hᵀ Q_h. Masked entries have P = 0 and so get no gradient.
template <class Scalar>
void sdpa_backward(const cref<Scalar>& q,
                   const cref<Scalar>& k,
                   const cref<Scalar>& v,
                   const matrix<Scalar>& probs,
                   const cref<Scalar>& dout,
                   index_t heads,
                   index_t head_dim,
                   Scalar scale,
                   matrix<Scalar>& dp,
                   vector<Scalar>& rowdot,
                   mref<Scalar>& dq,
                   mref<Scalar>& dk,
                   mref<Scalar>& dv) {
  const index_t sq = q.rows(), sk = k.rows();
  ensure_shape(dp, sq, sk);
  ensure_size(rowdot, sq);
  for (index_t h = 0; h < heads; ++h) {
    const auto p = probs.middleRows(h * sq, sq);
    const auto doh = dout.middleCols(h * head_dim, head_dim);
    dv.middleCols(h * head_dim, head_dim).noalias() = p.transpose() * doh;
    dp.noalias() = doh * v.middleCols(h * head_dim, head_dim).transpose();
    rowdot = (dp.array() * p.array()).rowwise().sum().matrix();
    dp = p.array() * (dp.array().colwise() - rowdot.array());
    dq.middleCols(h * head_dim, head_dim).noalias() = scale * dp * k.middleCols(h * head_dim, head_dim);
    dk.middleCols(h * head_dim, head_dim).noalias() = scale * dp.transpose() * q.middleCols(h * head_dim, head_dim);
  }
}

}  // namespace wbwam::nn::detail
