// SPDX-License-Identifier: BSD-3-Clause
// The WB-WAM forward-kinematics auxiliary loss (Stage III post-training), exactly the reference's
// (WB-WAM `training/src/wbwam/models/wan22/g1_fk_loss.py`), with its analytic gradient w.r.t. v̂.
// See docs/fk_loss.md for the math, the masking rules and the JSON schema of `wbwam fk-loss`.
#pragma once

#include <array>
#include <concepts>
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

/// The three link groups of the default (G1) loss, in the reference's order.
enum class fk_group : int { upper = 0, lower = 1, torso = 2 };
inline constexpr std::size_t fk_group_count = 3;
inline constexpr std::array<std::string_view, fk_group_count> fk_group_names{"upper", "lower", "torso"};

/// The 13 links of the default (G1) loss, in the pelvis (root) frame, grouped as in the reference:
/// upper = shoulder-roll, elbow, wrist-yaw (left then right); lower = hip-roll, knee, ankle-roll
/// (left then right); torso.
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

namespace detail {
template <std::size_t N>
constexpr std::array<double, N> filled(double v) {
  std::array<double, N> a{};
  a.fill(v);
  return a;
}
template <class S>
constexpr bool fk_link_set_is_consistent() {
  constexpr std::size_t J = S::joints.size(), L = S::links.size(), G = S::group_names.size();
  if (J == 0 || J > 64 || L == 0 || G == 0 || S::link_groups.size() != L || S::default_joint_zero.size() != J)
    return false;
  if (S::root_link.empty()) return false;
  for (std::size_t i = 0; i < J; ++i)
    for (std::size_t k = i + 1; k < J; ++k)
      if (S::joints[i] == S::joints[k]) return false;  // the joint map must be one to one
  for (std::size_t g = 0; g < G; ++g) {
    bool used = false;
    for (std::size_t l = 0; l < L; ++l) used = used || std::size_t(S::link_groups[l]) == g;
    if (!used) return false;  // every group has a link (its valid ratio divides by the link count)
  }
  for (std::size_t l = 0; l < L; ++l)
    if (std::size_t(S::link_groups[l]) >= G) return false;
  return true;
}
}  // namespace detail

/// The robot-specific part of an FK loss, as a compile-time parameter set (so that the FK of a
/// generated model runs over a compile-time frame list). Required constexpr members:
///  - `root_link`: the frame the poses are compared in (the model's root link), e.g. "pelvis";
///  - `joints`: std::array<std::string_view, J>, the joint map: action dim action_offset + i is the
///    model joint called joints[i] (matched by name; the model must have exactly these J joints,
///    1 ≤ J ≤ 64, distinct);
///  - `links`: std::array<std::string_view, L>, the frames whose poses are compared;
///  - `link_groups`: std::array<std::size_t, L>, the group of each link (< G, every group used);
///  - `group_names`: std::array<std::string_view, G> (the metrics' names, fk_<g>_rmse_m);
///  - `default_joint_zero`: std::array<double, J>, the joint zero added after un-normalizing;
///  - `action_offset`: the first action dim of joints[0] (the layout block's offset).
/// g1_fk_loss_links (the reference's loss) is the default; docs/fk_loss.md shows a Wuji hand set.
template <class S>
concept FkLossLinkSet = requires {
  { S::root_link } -> std::convertible_to<std::string_view>;
  { S::joints[0] } -> std::convertible_to<std::string_view>;
  { S::links[0] } -> std::convertible_to<std::string_view>;
  { S::link_groups[0] } -> std::convertible_to<std::size_t>;
  { S::group_names[0] } -> std::convertible_to<std::string_view>;
  { S::default_joint_zero[0] } -> std::convertible_to<double>;
  { S::action_offset } -> std::convertible_to<std::size_t>;
  { S::joints.size() } -> std::convertible_to<std::size_t>;
  requires detail::fk_link_set_is_consistent<S>();
};

/// The reference's G1 loss (`g1_fk_loss.py`): the 29 body joints in IsaacLab order at dims [0, 29)
/// of g1_wuji_layout, the 13 links above in the pelvis frame, groups upper / lower / torso, joint
/// zero = the default standing pose (delta actions).
struct g1_fk_loss_links {
  static constexpr std::string_view root_link = "pelvis";
  static constexpr std::size_t action_offset = g1_wuji_layout::offset<"body">;
  static constexpr std::array<std::string_view, g1::body_dof> joints = g1::isaaclab_joint_names;
  static constexpr std::array<std::string_view, fk_link_count> links = fk_loss_links;
  static constexpr std::array<std::size_t, fk_link_count> link_groups = [] {
    std::array<std::size_t, fk_link_count> g{};
    for (std::size_t l = 0; l < fk_link_count; ++l) g[l] = std::size_t(fk_loss_link_groups[l]);
    return g;
  }();
  static constexpr std::array<std::string_view, fk_group_count> group_names = fk_group_names;
  static constexpr std::array<double, g1::body_dof> default_joint_zero = [] {
    std::array<double, g1::body_dof> z{};
    for (std::size_t i = 0; i < g1::body_dof; ++i) z[i] = g1::default_pose_sdk[std::size_t(g1::isaaclab_from_sdk[i])];
    return z;
  }();
};
static_assert(FkLossLinkSet<g1_fk_loss_links>);

/// Weights and scales; the defaults are the reference's post-training configuration. One group
/// weight per group and one joint zero per joint of the link set.
template <FkLossLinkSet Links>
struct basic_fk_loss_parameters {
  static constexpr std::size_t joint_count = Links::joints.size();
  static constexpr std::size_t group_count = Links::group_names.size();
  double weight = 0.05;             ///< overall factor (`fk_loss.weight`)
  double position_scale = 0.3;      ///< [m]
  double orientation_weight = 1.0;  ///< 0 disables the orientation term (and its metrics)
  double orientation_scale = 0.4;   ///< [rad]
  std::array<double, group_count> group_weights = detail::filled<group_count>(1.0);  ///< per group (G1: upper, lower, torso)
  double clip_threshold = 5.0;      ///< a joint with |normalized clean value| > this is excluded
  /// Joint zero added after un-normalizing, in the link set's joint order [rad]: for G1 the default
  /// standing pose for WB-WAM's delta actions (reference `isaaclab_delta`); all zeros for absolute actions.
  std::array<double, joint_count> joint_zero = Links::default_joint_zero;

  static constexpr std::array<double, g1::body_dof> g1_default_pose_isaaclab() {
    return g1_fk_loss_links::default_joint_zero;
  }
};
/// The parameters of the default (G1) loss.
using fk_loss_parameters = basic_fk_loss_parameters<g1_fk_loss_links>;

/// One batch, all tensors contiguous, batch-major, row-major (any runtime's [B, T, D] buffer).
/// The loss's J joints are dims [body_offset, body_offset + J) of the action, in the link set's
/// joint order (G1: the 29 body joints in IsaacLab order).
template <class Scalar>
struct fk_loss_batch {
  index_t batch = 0, horizon = 0, dim = 96;
  const Scalar* v_hat = nullptr;                    ///< [B, T, dim] predicted velocity v̂
  const Scalar* y_sigma = nullptr;                  ///< [B, T, dim] noisy action y_σ (normalized)
  const Scalar* sigma = nullptr;                    ///< [B] noise level σ of each sample
  const Scalar* target = nullptr;                   ///< [B, T, J] clean joints, UN-normalized (G1: deltas, IsaacLab order)
  const std::uint8_t* action_dim_is_pad = nullptr;  ///< [B, T, dim], nonzero = invalid
  const std::uint8_t* action_is_pad = nullptr;      ///< [B, T], nonzero = padded step
  const Scalar* timestep_weight = nullptr;          ///< [B] flow weight w(σ)
  const Scalar* joint_zero = nullptr;               ///< optional [B, J] per-sample joint zero (else the parameter)
};

/// The metrics the reference logs (one value per group, then scalars).
template <std::size_t Groups>
struct basic_fk_loss_metrics {
  std::array<double, Groups> rmse_m{};                ///< fk_<g>_rmse_m: mean over samples of the RMSE
  std::array<double, Groups> valid_ratio{};           ///< fk_<g>_valid_ratio
  std::array<double, Groups> orientation_rmse_deg{};  ///< fk_<g>_orientation_rmse_deg
  double loss_fk_position = 0, loss_fk_orientation = 0, loss_fk = 0, loss_fk_weighted = 0;
  double clipped_joint_ratio = 0;  ///< fk_clipped_joint_ratio
};
/// The metrics of the default (G1) loss: groups upper, lower, torso.
using fk_loss_metrics = basic_fk_loss_metrics<fk_group_count>;

template <class Scalar, std::size_t Groups = fk_group_count>
struct fk_loss_result {
  Scalar loss{};  ///< weight · (position + orientation_weight · orientation) = loss_fk_weighted
  basic_fk_loss_metrics<Groups> metrics;
};

/// The constant part of the loss (Pinocchio's Model): the kinematic model, the q01/q99 affine of
/// the action normalizer (y = scale·x + offset, per dim or step-wise), the parameters, and the
/// name-resolved maps link-set joint i → model joint, loss link → model frame. Cold: allocates.
/// `Links` (FkLossLinkSet) names the joints, links and groups: G1's 13 links by default.
template <KinematicModel Model, FkLossLinkSet Links = g1_fk_loss_links>
class fk_loss_model {
 public:
  using scalar_type = typename Model::scalar_type;
  using link_set = Links;
  using parameters_type = basic_fk_loss_parameters<Links>;
  static constexpr std::size_t joint_count = Links::joints.size();
  static constexpr std::size_t link_count = Links::links.size();
  static constexpr std::size_t group_count = Links::group_names.size();

  /// Throws wbwam::error unless the normalizer is q01/q99 with at least body_offset + J dims, the
  /// model has exactly the link set's J joints (by name) and its links, with `Links::root_link`
  /// (G1: `pelvis`) as its root, and every parameter is finite (scales > 0, weights >= 0).
  fk_loss_model(const Model& model, const normalizer& action_normalizer, const parameters_type& parameters = {},
                index_t body_offset = index_t(Links::action_offset));

  const Model& model() const { return model_; }
  const parameters_type& parameters() const { return parameters_; }
  const normalizer& action_normalizer() const { return normalizer_; }
  index_t body_offset() const { return body_offset_; }
  /// model_joint(i): the model's joint index of link-set joint i (G1: IsaacLab joint i).
  int model_joint(std::size_t joint_index) const { return model_joint_[joint_index]; }
  /// link_frame(l): the model's frame id of Links::links[l].
  int link_frame(std::size_t l) const { return link_frame_[l]; }
  /// depends(l, i): Links::links[l]'s chain contains link-set joint i.
  bool depends(std::size_t l, std::size_t i) const { return (chain_mask_[l] >> i) & 1u; }
  /// Bit i set: Links::links[l]'s chain contains link-set joint i.
  std::uint64_t chain_mask(std::size_t l) const { return chain_mask_[l]; }
  const frame_selection& frames() const { return frames_; }

 private:
  Model model_;
  normalizer normalizer_;
  parameters_type parameters_;
  index_t body_offset_;
  std::array<int, joint_count> model_joint_{};
  std::array<int, link_count> link_frame_{};
  std::array<std::uint64_t, link_count> chain_mask_{};
  frame_selection frames_;
};

/// The workspace (Pinocchio's Data): sized for up to `max_batch` × `max_horizon`; every
/// fk_loss_value_and_gradient call afterwards is allocation-free.
template <KinematicModel Model, FkLossLinkSet Links = g1_fk_loss_links>
struct fk_loss_data {
  using Scalar = typename Model::scalar_type;
  fk_loss_data(const fk_loss_model<Model, Links>& loss, index_t max_batch, index_t max_horizon);

  index_t max_batch, max_horizon;
  using configuration = std::conditional_t<CompileTimeKinematicModel<Model>, typename Model::configuration_type,
                                           Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;
  typename Model::data_type predicted, target;  ///< FK of q̂ and of the clean q
  configuration q_hat, q;                       ///< model order
  std::vector<vector3<Scalar>> force, moment;         ///< per body: subtree sums (reverse pass)
  std::vector<std::uint8_t> valid_joint;              ///< [T, J] for the current sample
  std::vector<std::uint8_t> valid_link;               ///< [T, L]
  detail::fk_loss_lanes<Model> lanes;                 ///< simd<4> workspace (generated double models)
};

/// Loss and gradient (reference `G1LinkPositionLoss.forward` with orientation):
///
///   x̂0 = y_σ − σ·v̂ (the J dims of the link set's joints);  q̂ = (x̂0 − offset)/scale + q_zero;  q = target + q_zero;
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
template <KinematicModel Model, FkLossLinkSet Links>
fk_loss_result<typename Model::scalar_type, Links::group_names.size()> fk_loss_value_and_gradient(
    const fk_loss_model<Model, Links>& loss, fk_loss_data<Model, Links>& data,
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

#ifdef WBWAM_EXTERN_TEMPLATES
#include "wbwam/robots/g1.hpp"
namespace wbwam {
// G1's FK loss (the default model, double) is compiled once in wbwam::instances
// (src/instances/fk_loss_g1.cpp; config.hpp, docs/build.md): its unrolled kernels are the most
// expensive code a training-step translation unit would otherwise instantiate.
extern template class fk_loss_model<robots::g1<double>>;
extern template struct fk_loss_data<robots::g1<double>>;
extern template fk_loss_result<double, fk_group_count> fk_loss_value_and_gradient(
    const fk_loss_model<robots::g1<double>>&, fk_loss_data<robots::g1<double>>&, const fk_loss_batch<double>&, double*);
}  // namespace wbwam
#endif
