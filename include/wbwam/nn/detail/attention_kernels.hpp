// SPDX-License-Identifier: BSD-3-Clause
// Scaled dot-product attention kernels over [S, heads·head_dim] row-major q, k, v.
#pragma once

#include <cmath>
#include <limits>
#include <utility>

#include "wbwam/nn/detail/packed_gemm.hpp"
#include "wbwam/nn/tensor.hpp"

namespace wbwam::nn::detail {

/// Row softmax in place over a contiguous row-major block p [rows, cols] (row i uses mask row
/// `mask_row0 + i`; mask nullptr = all allowed): entries with mask false get probability 0, and a
/// row with no allowed entry becomes all zeros (the query attends to nothing, its output is 0).
/// The exponentials run over the whole block as one flat array, so they are vectorised even when
/// cols is not a multiple of the packet size (masked entries are exponentiated at 0, then zeroed).
template <class Scalar>
void masked_softmax_rows(Scalar* p, index_t rows, index_t cols, const mask_matrix* mask, index_t mask_row0) {
  constexpr Scalar neg_inf = -std::numeric_limits<Scalar>::infinity();
  Eigen::Map<matrix<Scalar>> pm(p, rows, cols);
  for (index_t i = 0; i < rows; ++i) {
    Scalar* r = p + i * cols;
    if (mask == nullptr) {
      pm.row(i).array() -= pm.row(i).maxCoeff();
      continue;
    }
    const bool* m = mask->row(mask_row0 + i).data();
    Scalar mx = neg_inf;
    for (index_t j = 0; j < cols; ++j) mx = m[j] && r[j] > mx ? r[j] : mx;
    if (mx == neg_inf) {
      pm.row(i).setZero();
      continue;
    }
    for (index_t j = 0; j < cols; ++j) r[j] = m[j] ? r[j] - mx : Scalar(0);
  }
  Eigen::Map<Eigen::Array<Scalar, Eigen::Dynamic, 1>> flat(p, rows * cols);
  flat = flat.exp();
  for (index_t i = 0; i < rows; ++i) {
    if (mask != nullptr) {
      Scalar* r = p + i * cols;
      const bool* m = mask->row(mask_row0 + i).data();
      bool any = false;
      for (index_t j = 0; j < cols; ++j) {
        any = any || m[j];
        r[j] = m[j] ? r[j] : Scalar(0);
      }
      if (!any) continue;  // a fully masked row stays all zeros
    }
    pm.row(i) /= pm.row(i).sum();
  }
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
    masked_softmax_rows(p.data(), sq, sk, mask, 0);
    out.middleCols(h * head_dim, head_dim).noalias() = p * v.middleCols(h * head_dim, head_dim);
  }
}

/// Inference sdpa_forward (float and double): the same softmax(scale · q_h k_hᵀ, mask) v_h, with
/// both products through the packed kernel. scale · k_h [Sk, d] is packed as the weight of
/// S_h = q_h (scale · k_h)ᵀ, and v_hᵀ [d, Sk] as the weight of O_h = P_h v_h; `kh`, `vh` are the
/// packing buffers (sized on first use). Equal to sdpa_forward up to rounding.
template <class Scalar>
void sdpa_apply(const cref<Scalar>& q,
                const cref<Scalar>& k,
                const cref<Scalar>& v,
                const mask_matrix* mask,
                index_t heads,
                index_t head_dim,
                Scalar scale,
                matrix<Scalar>& probs,
                packed_weight<Scalar>& kh,
                packed_weight<Scalar>& vh,
                mref<Scalar>& out) {
  const index_t sq = q.rows(), sk = k.rows(), d = head_dim;
  ensure_shape(probs, heads * sq, sk);
  for (index_t h = 0; h < heads; ++h) {
    const index_t c0 = h * d;
    pack_rows(k.data() + c0, k.outerStride(), sk, d, scale, kh);
    pack_transposed(v.data() + c0, v.outerStride(), d, sk, vh);
    mref<Scalar> p = probs.middleRows(h * sq, sq);
    packed_apply(kh, cref<Scalar>(q.middleCols(c0, d)), p);
    masked_softmax_rows(p.data(), sq, sk, mask, 0);
    mref<Scalar> o = out.middleCols(c0, d);
    packed_apply(vh, cref<Scalar>(p), o);
  }
}

/// Pack one head's cached keys and values for sdpa_apply_cached: kh = scale · k_h [C, d] as the
/// weight of q_h k_hᵀ, vh = v_hᵀ [d, C] as the weight of P_h v_h (the packing sdpa_apply does per call).
template <class Scalar>
void pack_head_kv(const cref<Scalar>& k,
                  const cref<Scalar>& v,
                  index_t head,
                  index_t head_dim,
                  Scalar scale,
                  packed_weight<Scalar>& kh,
                  packed_weight<Scalar>& vh) {
  const index_t c0 = head * head_dim, c = k.rows();
  pack_rows(k.data() + c0, k.outerStride(), c, head_dim, scale, kh);
  pack_transposed(v.data() + c0, v.outerStride(), head_dim, c, vh);
  kh.bias.resize(0);
  vh.bias.resize(0);
}

/// sdpa_apply over the keys [cached ; new] with the cached part packed once (pack_head_kv, per head
/// in kc[h], vc[h], C keys) and only the Sk new keys k, v packed per call: per head
/// S_h = [q_h K_cᵀ | q_h k_hᵀ] (two products into the column blocks of the probabilities), the
/// masked softmax over all C + Sk columns (mask [Sq, C + Sk]), and O_h = P_c V_c + P_new v_h (the
/// second product continuing the first's sums). Each score and each output is the same sequential
/// sum as in sdpa_apply over the concatenated keys, so the two agree bit for bit.
template <class Scalar>
void sdpa_apply_cached(const cref<Scalar>& q,
                       const packed_weight<Scalar>* kc,
                       const packed_weight<Scalar>* vc,
                       index_t cached,
                       const cref<Scalar>& k,
                       const cref<Scalar>& v,
                       const mask_matrix* mask,
                       index_t heads,
                       index_t head_dim,
                       Scalar scale,
                       matrix<Scalar>& probs,
                       packed_weight<Scalar>& kh,
                       packed_weight<Scalar>& vh,
                       mref<Scalar>& out) {
  const index_t sq = q.rows(), sn = k.rows(), sk = cached + sn, d = head_dim;
  ensure_shape(probs, heads * sq, sk);
  for (index_t h = 0; h < heads; ++h) {
    const index_t c0 = h * d;
    const cref<Scalar> qh = q.middleCols(c0, d);
    mref<Scalar> p = probs.middleRows(h * sq, sq);
    if (cached > 0) {
      mref<Scalar> pc = p.leftCols(cached);
      packed_apply(kc[h], qh, pc);
    }
    if (sn > 0) {
      pack_rows(k.data() + c0, k.outerStride(), sn, d, scale, kh);
      pack_transposed(v.data() + c0, v.outerStride(), d, sn, vh);
      mref<Scalar> pn = p.rightCols(sn);
      packed_apply(kh, qh, pn);
    }
    masked_softmax_rows(p.data(), sq, sk, mask, 0);
    mref<Scalar> o = out.middleCols(c0, d);
    if (cached > 0) {
      packed_apply(vc[h], cref<Scalar>(p.leftCols(cached)), o);
      if (sn > 0) packed_apply_add(vh, cref<Scalar>(p.rightCols(sn)), o);
    } else if (sn > 0) {
      packed_apply(vh, cref<Scalar>(p), o);
    } else {
      o.setZero();
    }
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
