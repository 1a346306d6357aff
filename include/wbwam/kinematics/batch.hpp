// SPDX-License-Identifier: BSD-3-Clause
// Batched forward kinematics over many configurations (e.g. a [B·T] training batch), vectorized
// across the batch: the same templates run on simd<W> lanes, W configurations per step.
#pragma once

#include "wbwam/config.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/kinematics/simd.hpp"

namespace wbwam {

/// Workspace for batched FK of a generated model: the model cast to simd<W> and its data, allocated
/// once. Not thread-safe (one workspace per thread). W = 2 fills one SSE2 register per value and
/// measured fastest on baseline x86-64 (wider packets spill the 16 xmm registers).
template <ModelSpec Spec, std::size_t W = 2>
class batch_kinematics {
 public:
  using lane = simd<W>;
  using model_type = static_model<Spec, lane>;
  static constexpr int nq = model_type::compile_time_nq;
  /// Rows per frame in the output: p (3), then R column-major (9).
  static constexpr int pose_columns = 12;

  batch_kinematics() : data_(model_) { q_.setConstant(lane(0.0)); }

  /// Poses of the frames of `frames` for every column of `Q` (nq × B, one configuration per column,
  /// the model's joint order). `out` must be 12·F × B (one column per configuration, contiguous):
  /// out(12k + i, b) = p_i and out(12k + 3 + 3c + r, b) = R(r, c) of the k-th frame in the root frame.
  /// Throws wbwam::error for wrong shapes or entries that are not finite or exceed 1e5 rad in
  /// magnitude. No allocation.
  template <class QDerived, class OutDerived, fixed_string... Names>
  void forward_kinematics(const Eigen::MatrixBase<QDerived>& Q, frame_set<Spec, Names...> frames,
                          const Eigen::MatrixBase<OutDerived>& out) {
    using set = frame_set<Spec, Names...>;
    constexpr Eigen::Index n_frames = sizeof...(Names);
    WBWAM_CHECK_SIZE(Q.rows(), Eigen::Index(nq), "batched FK: rows of Q (joints)");
    WBWAM_CHECK_SIZE(out.cols(), Q.cols(), "batched FK: columns of out (configurations)");
    WBWAM_CHECK_SIZE(out.rows(), pose_columns * n_frames, "batched FK: rows of out (12 per frame)");
    for (Eigen::Index b = 0; b < Q.cols(); ++b)
      for (Eigen::Index j = 0; j < Q.rows(); ++j)
        WBWAM_CHECK(std::abs(Q.coeff(j, b)) <= 1e5, "batched FK: expected finite joint angles of magnitude <= 1e5, got ",
                    Q.coeff(j, b), " at configuration ", b, ", joint '", model_type::joint_name(int(j)), "'");
    OutDerived& o = out.const_cast_derived();
    const Eigen::Index B = Q.cols();
    for (Eigen::Index b0 = 0; b0 < B; b0 += Eigen::Index(W)) {
      const Eigen::Index n = std::min<Eigen::Index>(Eigen::Index(W), B - b0);
      for (Eigen::Index i = 0; i < Eigen::Index(W); ++i) {
        const Eigen::Index b = b0 + std::min(i, n - 1);  // a short tail repeats its last configuration
        for (int j = 0; j < nq; ++j) q_(j).set(std::size_t(i), Q.coeff(j, b));
      }
      detail::forward_kinematics_frames(model_, data_, q_, frames);
      for (Eigen::Index i = 0; i < n; ++i) {
        for (Eigen::Index k = 0; k < n_frames; ++k) {
          const transform<lane>& X = data_.X_root_frame[std::size_t(set::ids[std::size_t(k)])];
          for (int r = 0; r < 3; ++r) o(pose_columns * k + r, b0 + i) = X.p(r)[std::size_t(i)];
          for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) o(pose_columns * k + 3 + 3 * c + r, b0 + i) = X.R(r, c)[std::size_t(i)];
        }
      }
    }
  }

  const model_type& model() const { return model_; }

 private:
  model_type model_;
  typename model_type::data_type data_;
  Eigen::Matrix<lane, nq, 1> q_;
};

}  // namespace wbwam
