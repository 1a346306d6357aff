// SPDX-License-Identifier: BSD-3-Clause
// The WB-WAM forward-kinematics auxiliary loss (Stage III post-training), exactly the reference's
// (WB-WAM `training/src/wbwam/models/wan22/g1_fk_loss.py`), with its analytic gradient w.r.t. v̂.
// See docs/fk_loss.md for the math, the masking rules and the JSON schema of `wbwam fk-loss`.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <type_traits>
#include <vector>

#include <Eigen/Geometry>

#include "wbwam/config.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/kinematics/model.hpp"
#include "wbwam/kinematics/detail/fk_loss_geodesic.hpp"
#include "wbwam/kinematics/detail/fk_loss_lanes.hpp"
#include "wbwam/layout/g1_wuji.hpp"
#include "wbwam/layout/joint_order.hpp"
#include "wbwam/normalize/normalizer.hpp"

namespace wbwam {

/// The three link groups of the loss, in the reference's order.
enum class fk_group : int { upper = 0, lower = 1, torso = 2 };
inline constexpr std::size_t fk_group_count = 3;
inline constexpr std::array<std::string_view, fk_group_count> fk_group_names{"upper", "lower", "torso"};

/// The 13 links, in the pelvis (root) frame, grouped as in the reference: upper = shoulder-roll,
/// elbow, wrist-yaw (left then right); lower = hip-roll, knee, ankle-roll (left then right); torso.
inline constexpr std::size_t fk_link_count = 13;
inline constexpr std::array<std::string_view, fk_link_count> fk_loss_links{
    "left_shoulder_roll_link", "left_elbow_link",     "left_wrist_yaw_link",  "right_shoulder_roll_link",
    "right_elbow_link",        "right_wrist_yaw_link", "left_hip_roll_link",  "left_knee_link",
    "left_ankle_roll_link",    "right_hip_roll_link", "right_knee_link",      "right_ankle_roll_link",
    "torso_link"};
inline constexpr std::array<fk_group, fk_link_count> fk_loss_link_groups{
    fk_group::upper, fk_group::upper, fk_group::upper, fk_group::upper, fk_group::upper, fk_group::upper,
    fk_group::lower, fk_group::lower, fk_group::lower, fk_group::lower, fk_group::lower, fk_group::lower,
    fk_group::torso};

/// Weights and scales; the defaults are the reference's post-training configuration.
struct fk_loss_parameters {
  double weight = 0.05;             ///< overall factor (`fk_loss.weight`)
  double position_scale = 0.3;      ///< [m]
  double orientation_weight = 1.0;  ///< 0 disables the orientation term (and its metrics)
  double orientation_scale = 0.4;   ///< [rad]
  std::array<double, fk_group_count> group_weights{1.0, 1.0, 1.0};  ///< upper, lower, torso
  double clip_threshold = 5.0;      ///< a joint with |normalized clean value| > this is excluded
  /// Joint zero added after un-normalizing, IsaacLab order [rad]: the default standing pose for
  /// WB-WAM's delta actions (reference `isaaclab_delta`); all zeros for absolute actions.
  std::array<double, g1::body_dof> joint_zero = g1_default_pose_isaaclab();

  static constexpr std::array<double, g1::body_dof> g1_default_pose_isaaclab() {
    std::array<double, g1::body_dof> z{};
    for (std::size_t i = 0; i < g1::body_dof; ++i) z[i] = g1::default_pose_sdk[std::size_t(g1::isaaclab_from_sdk[i])];
    return z;
  }
};

/// One batch, all tensors contiguous, batch-major, row-major (any runtime's [B, T, D] buffer).
/// Body joints are dims [body_offset, body_offset + 29) of the action, in IsaacLab order.
template <class Scalar>
struct fk_loss_batch {
  index_t batch = 0, horizon = 0, dim = 96;
  const Scalar* v_hat = nullptr;                    ///< [B, T, dim] predicted velocity v̂
  const Scalar* y_sigma = nullptr;                  ///< [B, T, dim] noisy action y_σ (normalized)
  const Scalar* sigma = nullptr;                    ///< [B] noise level σ of each sample
  const Scalar* target = nullptr;                   ///< [B, T, 29] clean body joints, UN-normalized deltas, IsaacLab order
  const std::uint8_t* action_dim_is_pad = nullptr;  ///< [B, T, dim], nonzero = invalid
  const std::uint8_t* action_is_pad = nullptr;      ///< [B, T], nonzero = padded step
  const Scalar* timestep_weight = nullptr;          ///< [B] flow weight w(σ)
  const Scalar* joint_zero = nullptr;               ///< optional [B, 29] per-sample joint zero (else the parameter)
};

/// The metrics the reference logs (one value per group, then scalars).
struct fk_loss_metrics {
  std::array<double, fk_group_count> rmse_m{};                ///< fk_<g>_rmse_m: mean over samples of the RMSE
  std::array<double, fk_group_count> valid_ratio{};           ///< fk_<g>_valid_ratio
  std::array<double, fk_group_count> orientation_rmse_deg{};  ///< fk_<g>_orientation_rmse_deg
  double loss_fk_position = 0, loss_fk_orientation = 0, loss_fk = 0, loss_fk_weighted = 0;
  double clipped_joint_ratio = 0;  ///< fk_clipped_joint_ratio
};

template <class Scalar>
struct fk_loss_result {
  Scalar loss{};  ///< weight · (position + orientation_weight · orientation) = loss_fk_weighted
  fk_loss_metrics metrics;
};

/// The constant part of the loss (Pinocchio's Model): the kinematic model, the q01/q99 affine of
/// the action normalizer (y = scale·x + offset, per dim or step-wise), the parameters, and the
/// name-resolved maps IsaacLab joint i → model joint, loss link → model frame. Cold: allocates.
template <KinematicModel Model>
class fk_loss_model {
 public:
  using scalar_type = typename Model::scalar_type;

  /// Throws wbwam::error unless the normalizer is q01/q99 with at least body_offset + 29 dims, the
  /// model has the 29 G1 body joints (by name) and the 13 loss links, with `pelvis` as its root,
  /// and every parameter is finite (scales > 0, weights >= 0).
  fk_loss_model(const Model& model, const normalizer& action_normalizer, const fk_loss_parameters& parameters = {},
                index_t body_offset = index_t(g1_wuji_layout::offset<"body">));

  const Model& model() const { return model_; }
  const fk_loss_parameters& parameters() const { return parameters_; }
  const normalizer& action_normalizer() const { return normalizer_; }
  index_t body_offset() const { return body_offset_; }
  /// model_joint(i): the model's joint index of IsaacLab joint i.
  int model_joint(std::size_t isaaclab_index) const { return model_joint_[isaaclab_index]; }
  /// link_frame(l): the model's frame id of fk_loss_links[l].
  int link_frame(std::size_t l) const { return link_frame_[l]; }
  /// depends(l, i): fk_loss_links[l]'s chain contains IsaacLab joint i.
  bool depends(std::size_t l, std::size_t i) const { return (chain_mask_[l] >> i) & 1u; }
  /// Bit i set: fk_loss_links[l]'s chain contains IsaacLab joint i.
  std::uint32_t chain_mask(std::size_t l) const { return chain_mask_[l]; }
  const frame_selection& frames() const { return frames_; }

 private:
  Model model_;
  normalizer normalizer_;
  fk_loss_parameters parameters_;
  index_t body_offset_;
  std::array<int, g1::body_dof> model_joint_{};
  std::array<int, fk_link_count> link_frame_{};
  std::array<std::uint32_t, fk_link_count> chain_mask_{};
  frame_selection frames_;
};

/// The workspace (Pinocchio's Data): sized for up to `max_batch` × `max_horizon`; every
/// fk_loss_value_and_gradient call afterwards is allocation-free.
template <KinematicModel Model>
struct fk_loss_data {
  using Scalar = typename Model::scalar_type;
  fk_loss_data(const fk_loss_model<Model>& loss, index_t max_batch, index_t max_horizon);

  index_t max_batch, max_horizon;
  using configuration = std::conditional_t<CompileTimeKinematicModel<Model>, typename Model::configuration_type,
                                           Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;
  typename Model::data_type predicted, target;  ///< FK of q̂ and of the clean q
  configuration q_hat, q;                       ///< model order
  std::vector<vector3<Scalar>> force, moment;         ///< per body: subtree sums (reverse pass)
  std::vector<std::uint8_t> valid_joint;              ///< [T, 29] for the current sample
  std::vector<std::uint8_t> valid_link;               ///< [T, 13]
  detail::fk_loss_lanes<Model> lanes;                 ///< simd<4> workspace (generated double models)
};

/// Loss and gradient (reference `G1LinkPositionLoss.forward` with orientation):
///
///   x̂0 = y_σ − σ·v̂ (body dims);  q̂ = (x̂0 − offset)/scale + q_zero;  q = target + q_zero;
///   per sample b:  P_b = Σ_g w_g · mean_{t, l∈g, valid} ‖p̂_l − p_l‖² / s_p²,
///                  O_b = Σ_g w_g · mean_{t, l∈g, valid} θ_l² / s_o²,
///                  θ = atan2(‖vee(R̂ᵀR − RᵀR̂)‖/2, (tr(R̂ᵀR) − 1)/2);
///   loss = weight · ( mean_b w(σ_b) P_b + w_o · mean_b w(σ_b) O_b ).
///
/// A joint is invalid when its dim or its step is padded, or clipped when |scale·target + offset|
/// > clip_threshold; both are set to 0 in q̂ and q, and every link whose chain contains one is
/// excluded (a mean over no links is 0). The FK of the targets carries no gradient.
/// If `grad_v_hat` is not null it receives dloss/dv̂ [B, T, dim]: zero outside the body dims and at
/// excluded joints. Throws wbwam::error for wrong shapes, a workspace that is too small, a horizon
/// longer than step-wise stats, or non-finite values that are used.
template <KinematicModel Model>
fk_loss_result<typename Model::scalar_type> fk_loss_value_and_gradient(
    const fk_loss_model<Model>& loss, fk_loss_data<Model>& data,
    const fk_loss_batch<typename Model::scalar_type>& batch, typename Model::scalar_type* grad_v_hat);

/// θ² of the rotation between R̂ and R: atan2(‖vee(M − Mᵀ)‖/2, (tr M − 1)/2)² with M = R̂ᵀR
/// (finite at identity, 0 there).
template <class Scalar>
Scalar rotation_angle_squared(const matrix3<Scalar>& R_hat, const matrix3<Scalar>& R) {
  const matrix3<Scalar> M = R_hat.transpose() * R;
  vector3<Scalar> k;
  Scalar k_norm;
  const Scalar theta = detail::geodesic_angle(M, k, k_norm);
  return theta * theta;
}

/// d θ²/dδ for R̂ ← exp([δ]×)·R̂ (a rotation of R̂ in the root frame): −2·Log(R R̂ᵀ) = −2θ·axis.
/// Smooth at identity (0 there).
template <class Scalar>
vector3<Scalar> rotation_angle_squared_gradient(const matrix3<Scalar>& R_hat, const matrix3<Scalar>& R) {
  vector3<Scalar> gradient;
  (void)detail::geodesic_squared_and_gradient(R_hat, R, gradient);
  return gradient;
}

}  // namespace wbwam

#include "wbwam/kinematics/detail/fk_loss_impl.hpp"
