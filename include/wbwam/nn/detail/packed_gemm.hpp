// SPDX-License-Identifier: BSD-3-Clause
// y = x Wᵀ + b with W packed once into Eigen's GEBP panel layout, for inference loops that apply
// the same weights many times (the cached action steps of a denoising chunk). Eigen's GEMM packs
// W on every call; at a few dozen tokens that repacking costs about as much as a third of the
// product. The micro-kernel is Eigen's own (`gebp_kernel`), so results equal `linear::apply` up to
// the summation order of blocks along the depth.
#pragma once

#include <Eigen/Core>

#include "wbwam/nn/tensor.hpp"

namespace wbwam::nn::detail {

/// A weight W [out, in] (PyTorch layout) packed as the left operand of yᵀ = W xᵀ, plus a copy
/// of the bias (empty: none). A snapshot: repack after the weights change.
template <class Scalar>
struct packed_weight {
  vector<Scalar> panels;  // Eigen's packed-LHS layout of W (whole depth in one block)
  row_vector<Scalar> bias;
  index_t out = 0, in = 0;
  bool empty() const { return out == 0; }
};

template <class Scalar>
struct gebp_types {
  using traits = Eigen::internal::gebp_traits<Scalar, Scalar>;
  using lhs_mapper = Eigen::internal::const_blas_data_mapper<Scalar, index_t, Eigen::RowMajor>;
  using rhs_mapper = Eigen::internal::const_blas_data_mapper<Scalar, index_t, Eigen::ColMajor>;
  using res_mapper = Eigen::internal::blas_data_mapper<Scalar, index_t, Eigen::ColMajor, Eigen::Unaligned, 1>;
  using pack_lhs = Eigen::internal::gemm_pack_lhs<Scalar,
                                                  index_t,
                                                  lhs_mapper,
                                                  traits::mr,
                                                  traits::LhsProgress,
                                                  typename traits::LhsPacket4Packing,
                                                  Eigen::RowMajor>;
  using pack_rhs = Eigen::internal::gemm_pack_rhs<Scalar, index_t, rhs_mapper, traits::nr, Eigen::ColMajor>;
  using kernel = Eigen::internal::gebp_kernel<Scalar, Scalar, index_t, res_mapper, traits::mr, traits::nr, false, false>;
  static constexpr index_t pad = 64;  // slack after packed buffers (the kernel's loads stay inside, this is a margin)
};

/// Pack W [out, in] (row-major, contiguous rows) and its bias [1, out] (nullptr: none) into `p`.
template <class Scalar>
void pack_weight(const matrix<Scalar>& w, const matrix<Scalar>* bias, packed_weight<Scalar>& p) {
  using T = gebp_types<Scalar>;
  p.out = w.rows();
  p.in = w.cols();
  ensure_size(p.panels, p.out * p.in + T::pad);
  const typename T::lhs_mapper lhs(w.data(), w.cols());
  typename T::pack_lhs pack;
  pack(p.panels.data(), lhs, p.in, p.out);
  if (bias)
    p.bias = bias->row(0);
  else
    p.bias.resize(0);
}

/// Pack the input x [n, in] (row-major) as the right operand of yᵀ = W xᵀ into `rhs` (sized on
/// first use). One packed input serves every weight of the same input width (q, k and v).
template <class Scalar>
void pack_input(const cref<Scalar>& x, vector<Scalar>& rhs) {
  using T = gebp_types<Scalar>;
  const index_t n = x.rows(), in = x.cols();
  if (rhs.size() < in * n + T::pad) rhs.resize(in * n + T::pad);
  if (n == 0 || in == 0) return;
  // xᵀ [in, n] is x's memory read column-major.
  const typename T::rhs_mapper rmap(x.data(), x.outerStride());
  typename T::pack_rhs pack;
  pack(rhs.data(), rmap, in, n);
}

/// y [n, out] = x Wᵀ + b with W from `pack_weight` and x [n, in] from `pack_input`.
template <class Scalar>
void packed_apply_packed_input(const packed_weight<Scalar>& p, const vector<Scalar>& rhs, mref<Scalar>& y) {
  using T = gebp_types<Scalar>;
  const index_t n = y.rows();
  check_shape(y, n, p.out, "packed linear output");
  WBWAM_ASSERT(rhs.size() >= p.in * n);
  if (p.bias.size() != 0)
    y.rowwise() = p.bias;
  else
    y.setZero();
  if (n == 0 || p.in == 0) return;
  // yᵀ [out, n] is y's memory read column-major.
  const typename T::res_mapper res(y.data(), y.outerStride());
  typename T::kernel gebp;
  gebp(res, p.panels.data(), rhs.data(), p.out, p.in, n, Scalar(1));
}

/// y [n, out] = x [n, in] Wᵀ + b with W from `pack_weight`. `rhs` is scratch for the packed x
/// (sized on first use). x and y are row-major with unit inner stride and must not overlap.
template <class Scalar>
void packed_apply(const packed_weight<Scalar>& p, const cref<Scalar>& x, mref<Scalar>& y, vector<Scalar>& rhs) {
  check_shape(x, x.rows(), p.in, "packed linear input");
  check_shape(y, x.rows(), p.out, "packed linear output");
  pack_input(x, rhs);
  packed_apply_packed_input(p, rhs, y);
}

}  // namespace wbwam::nn::detail
