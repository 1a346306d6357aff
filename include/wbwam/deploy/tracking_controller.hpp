// SPDX-License-Identifier: BSD-3-Clause
// The tracking-controller extension point (50 Hz): a motion window from the bridge plus the robot
// state in, joint targets for the 500 Hz command writer out. WB-WAM deploys the learned SONIC
// tracker here (flow-matching.md §b.4); its reference model in wbwam is a joint-space PD tracker
// with the gains of Unitree's G1 low-level example (docs/deploy.md has the table and its source).
#pragma once

#include <array>
#include <concepts>
#include <cstdint>

#include <Eigen/Core>

#include "wbwam/deploy/motion_bridge.hpp"

namespace wbwam::deploy {

/// The measured robot state, SDK joint order.
template <class Scalar>
struct robot_state {
  body_vector<Scalar> q = body_vector<Scalar>::Zero();   ///< joint positions [rad]
  body_vector<Scalar> dq = body_vector<Scalar>::Zero();  ///< joint velocities [rad/s]
  Eigen::Matrix<Scalar, 3, 1> gravity{0, 0, -1};         ///< unit gravity direction in the pelvis frame
  Eigen::Matrix<Scalar, 3, 1> gyro = Eigen::Matrix<Scalar, 3, 1>::Zero();  ///< pelvis angular velocity [rad/s]
  std::uint8_t mode_machine = 5;  ///< LowState_.mode_machine, echoed in LowCmd_ (5 = G1 rev_1_0)
};

/// One 50 Hz joint command, SDK joint order: the motor law is τ = kp·(q − q_m) + kd·(dq − dq_m) + tau.
template <class Scalar>
struct joint_targets {
  body_vector<Scalar> q = body_vector<Scalar>::Zero();
  body_vector<Scalar> dq = body_vector<Scalar>::Zero();
  body_vector<Scalar> kp = body_vector<Scalar>::Zero();   ///< [N·m/rad]
  body_vector<Scalar> kd = body_vector<Scalar>::Zero();   ///< [N·m·s/rad]
  body_vector<Scalar> tau = body_vector<Scalar>::Zero();  ///< feed-forward torque [N·m]
};

/// A tracker: `c.update(window, state, targets)` at 50 Hz, writing the joint targets. It must not
/// allocate or lock (it runs in the 50 Hz path).
template <class C, class Scalar>
concept TrackingController =
    requires(C& c, const motion_window<Scalar>& w, const robot_state<Scalar>& s, joint_targets<Scalar>& out) {
      { c.update(w, s, out) } -> std::same_as<void>;
    };

/// Unitree's G1 example gains, SDK order (unitree_sdk2 `example/g1/low_level/g1_ankle_swing_example.cpp`,
/// arrays `Kp` and `Kd`): legs 60, 60, 60, 100, 40, 40 / 1, 1, 1, 2, 1, 1; waist 60, 40, 40 / 1;
/// arms 40 / 1.
inline constexpr std::array<double, 29> unitree_g1_example_kp{
    60, 60, 60, 100, 40, 40,  60, 60, 60, 100, 40, 40,  60, 40, 40,
    40, 40, 40, 40,  40, 40, 40,  40, 40, 40, 40,  40, 40, 40};
inline constexpr std::array<double, 29> unitree_g1_example_kd{
    1, 1, 1, 2, 1, 1,  1, 1, 1, 2, 1, 1,  1, 1, 1,
    1, 1, 1, 1, 1, 1, 1,  1, 1, 1, 1, 1, 1, 1};

/// The reference tracker: joint-space PD on the window's current frame (frame 0), reordered from
/// IsaacLab to SDK order: q* = q_window[0], dq* = dq_window[0] (the bridge's velocity as
/// feed-forward, zero on the chunk's last row), kp/kd per joint, no feed-forward torque. The robot
/// state is not needed by this law (the motors close the loop); a learned tracker would use it.
template <class Scalar>
class joint_pd_tracker {
 public:
  joint_pd_tracker();
  joint_pd_tracker(const body_vector<Scalar>& kp, const body_vector<Scalar>& kd);
  void update(const motion_window<Scalar>& window, const robot_state<Scalar>& state, joint_targets<Scalar>& out);
  const body_vector<Scalar>& kp() const { return kp_; }
  const body_vector<Scalar>& kd() const { return kd_; }

 private:
  body_vector<Scalar> kp_, kd_;
};

}  // namespace wbwam::deploy

#include "wbwam/deploy/detail/tracking_controller_impl.hpp"
