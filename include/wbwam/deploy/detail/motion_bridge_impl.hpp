// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/motion_bridge.hpp.
#pragma once

#include <cmath>

#include "wbwam/config.hpp"

namespace wbwam::deploy {

template <class Scalar>
mat3<Scalar> rotation_zyx(Scalar roll, Scalar pitch, Scalar yaw) {
  using std::cos;
  using std::sin;
  const Scalar cr = cos(roll), sr = sin(roll), cp = cos(pitch), sp = sin(pitch), cy = cos(yaw), sy = sin(yaw);
  mat3<Scalar> R;
  // Rz(y)·Ry(p)·Rx(r), expanded.
  R << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,  //
      sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,   //
      -sp, cp * sr, cp * cr;
  return R;
}

template <class Scalar>
void roll_pitch_from_gravity(const Eigen::Matrix<Scalar, 3, 1>& g, Scalar& roll, Scalar& pitch) {
  using std::abs;
  WBWAM_CHECK(std::isfinite(double(g(0))) && std::isfinite(double(g(1))) && std::isfinite(double(g(2))),
              "roll_pitch_from_gravity: expected a finite gravity vector, got (", g(0), ", ", g(1), ", ", g(2), ")");
  WBWAM_CHECK(abs(g(0)) <= Scalar(1), "roll_pitch_from_gravity: expected a unit gravity direction (|g_x| <= 1), got g_x = ",
              g(0));
  using std::asin;
  using std::atan2;
  roll = atan2(-g(1), -g(2));
  pitch = asin(g(0));
}

template <class Chunk, class Q, class Scalar, int H>
void chunk_to_motion(const Eigen::MatrixBase<Chunk>& chunk,
                     const Eigen::MatrixBase<Q>& q_before_sdk,
                     motion_chunk<Scalar, H>& out,
                     double dt) {
  using L = g1_wuji_layout;
  constexpr int nb = int(g1::body_dof);
  constexpr int body = int(L::offset<"body">);
  constexpr int root = int(L::offset<"root">);
  WBWAM_CHECK(chunk.rows() == H && chunk.cols() >= Eigen::Index(L::semantic_dim),
              "chunk_to_motion: expected a [", H, ", >= ", L::semantic_dim, "] chunk, got [", chunk.rows(), ", ",
              chunk.cols(), "]");
  WBWAM_CHECK_SIZE(q_before_sdk.size(), Eigen::Index(nb), "chunk_to_motion q_before (SDK order)");
  WBWAM_CHECK(std::isfinite(dt) && dt > 0, "chunk_to_motion: expected dt > 0, got ", dt);
  for (Eigen::Index t = 0; t < chunk.rows(); ++t)
    for (Eigen::Index d = 0; d < Eigen::Index(L::semantic_dim); ++d)
      WBWAM_CHECK(std::isfinite(double(chunk(t, d))), "chunk_to_motion: non-finite chunk value at row ", t, ", dim ", d);
  for (Eigen::Index k = 0; k < nb; ++k)
    WBWAM_CHECK(std::isfinite(double(q_before_sdk(k))), "chunk_to_motion: non-finite q_before at SDK joint ", k);

  const Scalar inv_dt = Scalar(1.0 / dt);
  for (int t = 0; t < H; ++t) {
    for (int i = 0; i < nb; ++i)
      out.q(t, i) = Scalar(chunk(t, body + i)) + Scalar(g1::default_pose_sdk[std::size_t(g1::isaaclab_from_sdk[i])]);
    out.roll(t) = Scalar(chunk(t, root + 0));
    out.pitch(t) = Scalar(chunk(t, root + 1));
    out.yaw_rate(t) = Scalar(chunk(t, root + 2));
  }
  // dq[0] against q_before (reordered SDK -> IsaacLab), then backward differences.
  for (int i = 0; i < nb; ++i)
    out.dq(0, i) = (out.q(0, i) - Scalar(q_before_sdk(g1::isaaclab_from_sdk[i]))) * inv_dt;
  for (int t = 1; t < H; ++t)
    for (int i = 0; i < nb; ++i) out.dq(t, i) = (out.q(t, i) - out.q(t - 1, i)) * inv_dt;
  // Trapezoidal yaw, accumulated in double, chunk-local.
  double yaw = 0;
  out.yaw(0) = Scalar(0);
  for (int t = 1; t < H; ++t) {
    yaw += 0.5 * (double(out.yaw_rate(t - 1)) + double(out.yaw_rate(t))) * dt;
    out.yaw(t) = Scalar(yaw);
  }
  for (int t = 0; t < H; ++t) out.R[std::size_t(t)] = rotation_zyx<Scalar>(out.roll(t), out.pitch(t), out.yaw(t));
}

template <class Scalar, int H>
void motion_window_of(const motion_chunk<Scalar, H>& motion, int k, motion_window<Scalar>& out) {
  WBWAM_CHECK(k >= 0 && k < H, "motion_window_of: expected a row in [0, ", H, "), got ", k);
  out.row = k;
  const bool last_row = k == H - 1;
  for (int j = 0; j < window_frames; ++j) {
    const int requested = k + window_stride * j;
    const int idx = requested < H ? requested : H - 1;
    out.index[std::size_t(j)] = idx;
    out.padded[std::size_t(j)] = requested >= H;
    out.q.row(j) = motion.q.row(idx);
    if (last_row || requested >= H) out.dq.row(j).setZero();
    else out.dq.row(j) = motion.dq.row(idx);
    out.R[std::size_t(j)] = motion.R[std::size_t(idx)];
  }
}

}  // namespace wbwam::deploy
