// SPDX-License-Identifier: BSD-3-Clause
// The default G1 (rev_1_0, mode 5) as a compile-time model, checked against the SDK joint order,
// and the 13 links of WB-WAM's FK loss (flow-matching reference §b.3) as a compile-time frame set.
#pragma once

#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/layout/joint_order.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"

namespace wbwam::robots {

namespace detail {
template <class Spec>
consteval bool joints_in_sdk_order() {
  if (Spec::joints.size() != g1::sdk_joint_names.size()) return false;
  for (std::size_t j = 0; j < Spec::joints.size(); ++j)
    if (Spec::joints[j].name != g1::sdk_joint_names[j]) return false;
  return true;
}
}  // namespace detail

static_assert(detail::joints_in_sdk_order<g1_29dof_rev_1_0_spec>(),
              "the generated G1 model's joints must be wbwam::g1::sdk_joint_names, in that order");

/// The default G1 model: g1_29dof_rev_1_0 (current hardware, mode_machine 5).
template <class Scalar = double>
using g1 = g1_29dof_rev_1_0<Scalar>;
using g1_spec = g1_29dof_rev_1_0_spec;

/// The 13 FK-loss links in the pelvis frame, grouped as the reference does:
/// upper (shoulder-roll, elbow, wrist-yaw; left, right), lower (hip-roll, knee, ankle-roll; left,
/// right), torso (torso_link).
using g1_fk_loss_frames =
    frame_set<g1_spec, "left_shoulder_roll_link", "left_elbow_link", "left_wrist_yaw_link", "right_shoulder_roll_link",
              "right_elbow_link", "right_wrist_yaw_link", "left_hip_roll_link", "left_knee_link", "left_ankle_roll_link",
              "right_hip_roll_link", "right_knee_link", "right_ankle_roll_link", "torso_link">;

}  // namespace wbwam::robots
