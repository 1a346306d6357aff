// SPDX-License-Identifier: BSD-3-Clause
// The WB-WAM motion bridge: one un-normalized [H, 96] action chunk -> joint positions, joint
// velocities, root yaw and root rotation per row, and the tracker's 10-frame motion windows
// (flow-matching.md §b.10 "Bridge arithmetic, exactly", reference `physical_actions_to_motion` in
// bridge/wbwam/actions/trajectory.py and `_future_index_grid` in bridge/sonic/encoder_input.py).
// Allocation-free: every result has a compile-time size.
#pragma once

#include <array>
#include <cstddef>

#include <Eigen/Core>

#include "wbwam/layout/g1_wuji.hpp"
#include "wbwam/layout/joint_order.hpp"

namespace wbwam::deploy {

/// Reference constants (flow-matching.md §b.4 / §b.10, bridge/configs/deploy.yaml).
inline constexpr int chunk_horizon = 32;         ///< H = num_frames − 1
inline constexpr int executed_rows = 20;         ///< execute_chunk_steps
inline constexpr int window_frames = 10;         ///< SONIC motion window length
inline constexpr int window_stride = 2;          ///< round(future_dt_s / timestep_s) = round(0.1 / 0.05)
inline constexpr double bridge_dt = 0.05;        ///< timestep_s [s] (20 Hz)
/// Rows with a complete (unpadded) window: H − (frames − 1)·stride = 14 for H = 32.
inline constexpr int full_future_action_horizon = chunk_horizon - (window_frames - 1) * window_stride;

template <class Scalar>
using mat3 = Eigen::Matrix<Scalar, 3, 3>;
template <class Scalar>
using body_vector = Eigen::Matrix<Scalar, int(g1::body_dof), 1>;

/// The motion of one chunk, every row. Joint quantities in IsaacLab order (the action's body order).
template <class Scalar, int H = chunk_horizon>
struct motion_chunk {
  static constexpr int horizon = H;
  Eigen::Matrix<Scalar, H, int(g1::body_dof), Eigen::RowMajor> q;   ///< q = Δq + default pose [rad]
  Eigen::Matrix<Scalar, H, int(g1::body_dof), Eigen::RowMajor> dq;  ///< backward differences [rad/s]
  Eigen::Matrix<Scalar, H, 1> roll, pitch;  ///< predicted root roll and pitch [rad] (layout root dims 0, 1)
  Eigen::Matrix<Scalar, H, 1> yaw_rate;     ///< predicted heading rate [rad/s] (root dim 2)
  Eigen::Matrix<Scalar, H, 1> yaw;          ///< chunk-local trapezoidal integral of yaw_rate, yaw[0] = 0
  std::array<mat3<Scalar>, H> R;            ///< Rz(yaw)·Ry(pitch)·Rx(roll)
};

/// The 10-frame motion window of one row k: frame j is row min(k + 2j, H − 1).
template <class Scalar>
struct motion_window {
  int row = 0;                                ///< k
  std::array<int, window_frames> index{};     ///< the clamped row of each frame
  std::array<bool, window_frames> padded{};   ///< k + 2j ≥ H: clamped, dq zeroed
  Eigen::Matrix<Scalar, window_frames, int(g1::body_dof), Eigen::RowMajor> q;   ///< IsaacLab order
  Eigen::Matrix<Scalar, window_frames, int(g1::body_dof), Eigen::RowMajor> dq;  ///< zero where padded / on the last row
  std::array<mat3<Scalar>, window_frames> R;
};

/// R = Rz(yaw)·Ry(pitch)·Rx(roll).
template <class Scalar>
mat3<Scalar> rotation_zyx(Scalar roll, Scalar pitch, Scalar yaw);

/// Live root roll and pitch from the measured unit gravity direction g in the body (pelvis IMU)
/// frame: roll = atan2(−g_y, −g_z), pitch = asin(g_x). Throws wbwam::error for a non-finite g or
/// |g_x| > 1 (g must be a unit vector: normalize the accelerometer's gravity estimate first).
template <class Scalar>
void roll_pitch_from_gravity(const Eigen::Matrix<Scalar, 3, 1>& g, Scalar& roll, Scalar& pitch);

/// One chunk through the bridge. `chunk`: [H, ≥ 72] un-normalized layout rows (g1_wuji_layout:
/// body deltas in IsaacLab order at 0..28, root roll, pitch, yaw rate at 29..31). `q_before_sdk`:
/// the 29 absolute joint angles the first row's velocity is taken against, in SDK order — the
/// previous command if one was published, else the live joint state (§b.10).
///   q[k] = Δq[k] + q_default;  dq[0] = (q[0] − q_before)/dt,  dq[k] = (q[k] − q[k−1])/dt;
///   yaw[0] = 0,  yaw[k] = Σ_{i<k} ½(v_i + v_{i+1})·dt  (accumulated in double);
///   R[k] = Rz(yaw[k])·Ry(pitch[k])·Rx(roll[k]).
/// Throws wbwam::error for a wrong shape or a non-finite input. Allocation-free.
template <class Chunk, class Q, class Scalar, int H>
void chunk_to_motion(const Eigen::MatrixBase<Chunk>& chunk,
                     const Eigen::MatrixBase<Q>& q_before_sdk,
                     motion_chunk<Scalar, H>& out,
                     double dt = bridge_dt);

/// The motion window of row k (0 ≤ k < H): frame j = row min(k + 2j, H − 1); a frame whose
/// requested row k + 2j ≥ H is padding and its dq is zero; on the last row (k = H − 1) every dq
/// of the window is zero. Allocation-free.
template <class Scalar, int H>
void motion_window_of(const motion_chunk<Scalar, H>& motion, int k, motion_window<Scalar>& out);

}  // namespace wbwam::deploy

#include "wbwam/deploy/detail/motion_bridge_impl.hpp"
