// SPDX-License-Identifier: BSD-3-Clause
// Batched forward kinematics over many configurations (e.g. a [B·T] training batch), vectorized
// across the batch: the same templates run on simd<W> lanes, W configurations per step.
#pragma once

#include "wbwam/config.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/kinematics/simd.hpp"
#include "wbwam/kinematics/detail/batch.hpp"

namespace wbwam {

/// Workspace for batched FK of a generated model: the model cast to simd<W> and its data, allocated
/// once. Not thread-safe (one workspace per thread). Choose W = the native vector width of the
/// target (2 on baseline x86-64, 4 with AVX2, 8 with AVX-512: `batch_kinematics<Spec>` does).
template <ModelSpec Spec, std::size_t W = detail::native_lanes>
class batch_kinematics {
 public:
  using lane = simd<W>;
  using model_type = static_model<Spec, lane>;
  static constexpr int nq = model_type::compile_time_nq;
  /// Rows per frame in the output: p (3), then R column-major (9).
  static constexpr int pose_columns = 12;

  batch_kinematics() { q_.setConstant(lane(0.0)); }

  /// Poses of the frames of `frames` for every column of `Q` (nq × B, one configuration per column,
  /// the model's joint order). `out` must be 12·F × B (one column per configuration, contiguous):
  /// out(12k + i, b) = p_i and out(12k + 3 + 3c + r, b) = R(r, c) of the k-th frame in the root frame.
  /// Throws wbwam::error for wrong shapes or entries that are not finite or exceed 1e5 rad in
  /// magnitude (columns before the offending block of W may already be written). No allocation.
  template <class QDerived, class OutDerived, fixed_string... Names>
  void forward_kinematics(const Eigen::MatrixBase<QDerived>& Q, frame_set<Spec, Names...> /*frames*/,
                          const Eigen::MatrixBase<OutDerived>& out) {
    using set = frame_set<Spec, Names...>;
    constexpr Eigen::Index n_frames = sizeof...(Names);
    WBWAM_CHECK_SIZE(Q.rows(), Eigen::Index(nq), "batched FK: rows of Q (joints)");
    WBWAM_CHECK_SIZE(out.cols(), Q.cols(), "batched FK: columns of out (configurations)");
    WBWAM_CHECK_SIZE(out.rows(), pose_columns * n_frames, "batched FK: rows of out (12 per frame)");
    OutDerived& o = out.const_cast_derived();
    const Eigen::Index B = Q.cols();
    for (Eigen::Index b0 = 0; b0 < B; b0 += Eigen::Index(W)) {
      const Eigen::Index n = std::min<Eigen::Index>(Eigen::Index(W), B - b0);  // a short tail repeats its last configuration
      if (!detail::gather_lanes(Q, b0, n, q_)) [[unlikely]]
        check_values(Q);
      detail::ctransform<typename detail::column_ops<lane>::col> T[std::size_t(nq)];
      detail::static_bodies<set, detail::column_ops<lane>>(model_, q_, T);
      detail::scatter_lanes<set, W, model_type>(T, o, b0, n);
    }
  }

  const model_type& model() const { return model_; }

 private:
  template <class QDerived>
  [[gnu::cold, gnu::noinline]] static void check_values(const Eigen::MatrixBase<QDerived>& Q) {
    for (Eigen::Index b = 0; b < Q.cols(); ++b)
      for (Eigen::Index j = 0; j < Q.rows(); ++j)
        WBWAM_CHECK(std::abs(Q.coeff(j, b)) <= 1e5, "batched FK: expected finite joint angles of magnitude <= 1e5, got ",
                    Q.coeff(j, b), " at configuration ", b, ", joint '", model_type::joint_name(int(j)), "'");
  }

  model_type model_;
  Eigen::Matrix<lane, nq, 1> q_;
};

}  // namespace wbwam
