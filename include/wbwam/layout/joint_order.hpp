// SPDX-License-Identifier: BSD-3-Clause
// G1 body-joint orders (Unitree SDK / MuJoCo / URDF vs IsaacLab) and the default standing pose.
#pragma once

#include <array>
#include <cstddef>
#include <string_view>

#include <Eigen/Core>

#include "wbwam/config.hpp"

namespace wbwam::g1 {

inline constexpr std::size_t body_dof = 29;

/// The 29 joints in Unitree SDK motor order (= URDF document order = MuJoCo qpos[7:] order).
inline constexpr std::array<std::string_view, body_dof> sdk_joint_names{
    "left_hip_pitch_joint",      "left_hip_roll_joint",       "left_hip_yaw_joint",
    "left_knee_joint",           "left_ankle_pitch_joint",    "left_ankle_roll_joint",
    "right_hip_pitch_joint",     "right_hip_roll_joint",      "right_hip_yaw_joint",
    "right_knee_joint",          "right_ankle_pitch_joint",   "right_ankle_roll_joint",
    "waist_yaw_joint",           "waist_roll_joint",          "waist_pitch_joint",
    "left_shoulder_pitch_joint", "left_shoulder_roll_joint",  "left_shoulder_yaw_joint",
    "left_elbow_joint",          "left_wrist_roll_joint",     "left_wrist_pitch_joint",
    "left_wrist_yaw_joint",      "right_shoulder_pitch_joint", "right_shoulder_roll_joint",
    "right_shoulder_yaw_joint",  "right_elbow_joint",         "right_wrist_roll_joint",
    "right_wrist_pitch_joint",   "right_wrist_yaw_joint"};

/// The 29 joints in the breadth-first order IsaacLab assigns when it loads the G1 URDF
/// (SONIC's G1_MUJOCO_TO_ISAACLAB_DOF). WB-WAM's action body block uses this order.
inline constexpr std::array<std::string_view, body_dof> isaaclab_joint_names{
    "left_hip_pitch_joint",      "right_hip_pitch_joint",     "waist_yaw_joint",
    "left_hip_roll_joint",       "right_hip_roll_joint",      "waist_roll_joint",
    "left_hip_yaw_joint",        "right_hip_yaw_joint",       "waist_pitch_joint",
    "left_knee_joint",           "right_knee_joint",          "left_shoulder_pitch_joint",
    "right_shoulder_pitch_joint", "left_ankle_pitch_joint",   "right_ankle_pitch_joint",
    "left_shoulder_roll_joint",  "right_shoulder_roll_joint", "left_ankle_roll_joint",
    "right_ankle_roll_joint",    "left_shoulder_yaw_joint",   "right_shoulder_yaw_joint",
    "left_elbow_joint",          "right_elbow_joint",         "left_wrist_roll_joint",
    "right_wrist_roll_joint",    "left_wrist_pitch_joint",    "right_wrist_pitch_joint",
    "left_wrist_yaw_joint",      "right_wrist_yaw_joint"};

namespace detail {
template <std::size_t N>
consteval std::array<int, N> permutation_by_name(const std::array<std::string_view, N>& to,
                                                 const std::array<std::string_view, N>& from) {
  std::array<int, N> p{};
  for (std::size_t i = 0; i < N; ++i) {
    int found = -1;
    for (std::size_t j = 0; j < N; ++j)
      if (from[j] == to[i]) found = found < 0 ? static_cast<int>(j) : -2;  // -2: duplicate name
    if (found < 0) throw "joint name missing or duplicated";              // not a constant expression
    p[i] = found;
  }
  return p;
}
}  // namespace detail

/// `isaaclab_from_sdk[i]` is the SDK index of IsaacLab joint i:  q_isaaclab[i] = q_sdk[isaaclab_from_sdk[i]].
/// Derived from the two name lists at compile time, so the maps are checked by joint name.
inline constexpr std::array<int, body_dof> isaaclab_from_sdk =
    detail::permutation_by_name(isaaclab_joint_names, sdk_joint_names);
/// `sdk_from_isaaclab[k]` is the IsaacLab index of SDK joint k:  q_sdk[k] = q_isaaclab[sdk_from_isaaclab[k]].
inline constexpr std::array<int, body_dof> sdk_from_isaaclab =
    detail::permutation_by_name(sdk_joint_names, isaaclab_joint_names);

/// Default standing pose in SDK order [rad] (the bridge's DEFAULT_ANGLES_MUJOCO): knees bent,
/// arms slightly out. WB-WAM body actions are deltas from this pose.
inline constexpr std::array<double, body_dof> default_pose_sdk{
    -0.312, 0.0, 0.0, 0.669, -0.363, 0.0,   // left leg
    -0.312, 0.0, 0.0, 0.669, -0.363, 0.0,   // right leg
    0.0,    0.0, 0.0,                       // waist
    0.2,    0.2, 0.0, 0.6,   0.0,    0.0, 0.0,   // left arm
    0.2,   -0.2, 0.0, 0.6,   0.0,    0.0, 0.0};  // right arm

/// Reorders a 29-vector from SDK to IsaacLab order. `out` must not alias `in`.
template <class In, class Out>
void sdk_to_isaaclab(const Eigen::MatrixBase<In>& in, Eigen::MatrixBase<Out>& out) {
  WBWAM_CHECK_SIZE(in.size(), static_cast<Eigen::Index>(body_dof), "sdk_to_isaaclab input size");
  WBWAM_CHECK_SIZE(out.size(), static_cast<Eigen::Index>(body_dof), "sdk_to_isaaclab output size");
  for (std::size_t i = 0; i < body_dof; ++i) out.derived()(Eigen::Index(i)) = in.derived()(isaaclab_from_sdk[i]);
}

/// Reorders a 29-vector from IsaacLab to SDK order. `out` must not alias `in`.
template <class In, class Out>
void isaaclab_to_sdk(const Eigen::MatrixBase<In>& in, Eigen::MatrixBase<Out>& out) {
  WBWAM_CHECK_SIZE(in.size(), static_cast<Eigen::Index>(body_dof), "isaaclab_to_sdk input size");
  WBWAM_CHECK_SIZE(out.size(), static_cast<Eigen::Index>(body_dof), "isaaclab_to_sdk output size");
  for (std::size_t k = 0; k < body_dof; ++k) out.derived()(Eigen::Index(k)) = in.derived()(sdk_from_isaaclab[k]);
}

/// The default pose as a vector in SDK order, cast to Scalar.
template <class Scalar = double>
Eigen::Matrix<Scalar, 29, 1> default_pose_sdk_vector() {
  Eigen::Matrix<Scalar, 29, 1> q;
  for (std::size_t k = 0; k < body_dof; ++k) q(Eigen::Index(k)) = Scalar(default_pose_sdk[k]);
  return q;
}

/// The default pose in IsaacLab order, cast to Scalar.
template <class Scalar = double>
Eigen::Matrix<Scalar, 29, 1> default_pose_isaaclab_vector() {
  Eigen::Matrix<Scalar, 29, 1> q;
  for (std::size_t i = 0; i < body_dof; ++i) q(Eigen::Index(i)) = Scalar(default_pose_sdk[std::size_t(isaaclab_from_sdk[i])]);
  return q;
}

/// Absolute joint angles from WB-WAM body deltas (both in IsaacLab order): q = Δq + q_default.
template <class Delta, class Out>
void delta_to_absolute_isaaclab(const Eigen::MatrixBase<Delta>& dq, Eigen::MatrixBase<Out>& q) {
  using Scalar = typename Out::Scalar;
  WBWAM_CHECK_SIZE(dq.size(), static_cast<Eigen::Index>(body_dof), "body delta size");
  q.derived() = dq.derived() + default_pose_isaaclab_vector<Scalar>();
}

/// WB-WAM body deltas from absolute joint angles (both in IsaacLab order): Δq = q − q_default.
template <class Abs, class Out>
void absolute_to_delta_isaaclab(const Eigen::MatrixBase<Abs>& q, Eigen::MatrixBase<Out>& dq) {
  using Scalar = typename Out::Scalar;
  WBWAM_CHECK_SIZE(q.size(), static_cast<Eigen::Index>(body_dof), "body joint vector size");
  dq.derived() = q.derived() - default_pose_isaaclab_vector<Scalar>();
}

}  // namespace wbwam::g1
