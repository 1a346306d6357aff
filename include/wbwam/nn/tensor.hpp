// SPDX-License-Identifier: BSD-3-Clause
// The tensor conventions of wbwam::nn: activations are row-major Eigen matrices [tokens, features].
//
// Batching: token-wise modules (Linear, norms, activations, FFN, modulation) take any number of
// rows, so a batch is B sequences stacked along rows ([B·S, D]). Sequence-mixing modules
// (attention, cross-attention, RoPE tables) take one sequence per call; a batch loops over samples
// with one workspace per sample and writes into row blocks of the stacked buffers.
//
// Calls take inputs as Eigen::Ref<const matrix> and outputs as Eigen::Ref<matrix> of the exact
// shape (checked, never resized or broadcast), so row blocks of larger buffers can be passed with
// no copy. Workspaces are sized on the first call (warm-up) and reused without allocation as long
// as the shapes stay the same.
#pragma once

#include <Eigen/Core>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/config.hpp"
#include "wbwam/core/scalar.hpp"

namespace wbwam::nn {

using wbwam::index_t;

/// [rows, cols] row-major activations / parameters.
template <class Scalar>
using matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
/// A column vector (per-row statistics).
template <class Scalar>
using vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
/// A row vector (per-feature quantities: biases, norm weights).
template <class Scalar>
using row_vector = Eigen::Matrix<Scalar, 1, Eigen::Dynamic>;
/// Read-only and writable references to (blocks of) row-major matrices.
template <class Scalar>
using cref = Eigen::Ref<const matrix<Scalar>>;
template <class Scalar>
using mref = Eigen::Ref<matrix<Scalar>>;
/// Boolean attention mask [queries, keys]; true = the query may attend to the key.
using mask_matrix = Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// An empty gradient output: passed as a module's dx it skips that input gradient.
template <class Scalar>
mref<Scalar> no_grad() {
  static matrix<Scalar> empty;
  return mref<Scalar>(empty);
}

// Workspace and argument helpers, public so that modules built on nn (model/, downstream code)
// size their buffers and check their arguments the way nn does.

/// Resize a workspace buffer only when its shape changes (allocation happens at warm-up only).
template <class M>
inline void ensure_shape(M& m, index_t rows, index_t cols) {
  if (m.rows() != rows || m.cols() != cols) m.resize(rows, cols);
}
template <class V>
inline void ensure_size(V& v, index_t n) {
  if (v.size() != n) v.resize(n);
}

/// Shape check of a [rows, cols] argument with a message naming it.
template <class M>
inline void check_shape(const M& m, index_t rows, index_t cols, const char* what) {
  WBWAM_CHECK(m.rows() == rows && m.cols() == cols, what, ": expected [", rows, ", ", cols, "], got [", m.rows(), ", ",
              m.cols(), "]");
}
template <class M>
inline void check_cols(const M& m, index_t cols, const char* what) {
  WBWAM_CHECK(m.cols() == cols, what, ": expected ", cols, " columns, got [", m.rows(), ", ", m.cols(), "]");
}

}  // namespace wbwam::nn
