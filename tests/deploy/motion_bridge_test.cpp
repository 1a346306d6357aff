// SPDX-License-Identifier: BSD-3-Clause
// The motion bridge against hand-computed cases (flow-matching.md §b.10 "Bridge arithmetic, exactly").
#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wbwam/deploy/motion_bridge.hpp"

namespace {

using namespace wbwam::deploy;
namespace g1 = wbwam::g1;
using Chunk = Eigen::Matrix<double, chunk_horizon, 96, Eigen::RowMajor>;

int isaaclab_index(std::string_view name) {
  for (std::size_t i = 0; i < g1::body_dof; ++i)
    if (g1::isaaclab_joint_names[i] == name) return int(i);
  return -1;
}

TEST(MotionBridge, ZeroDeltasGiveTheDefaultPoseAndFirstVelocityAgainstQBefore) {
  Chunk chunk = Chunk::Zero();
  Eigen::Matrix<double, 29, 1> q_before = g1::default_pose_sdk_vector<double>();
  q_before(3) += 0.1;  // SDK joint 3 = left_knee_joint
  motion_chunk<double> m;
  chunk_to_motion(chunk, q_before, m);
  const int knee = isaaclab_index("left_knee_joint");
  ASSERT_EQ(knee, 9);
  for (int t = 0; t < chunk_horizon; ++t) EXPECT_DOUBLE_EQ(m.q(t, knee), 0.669);
  EXPECT_DOUBLE_EQ(m.q(0, isaaclab_index("right_shoulder_roll_joint")), -0.2);
  EXPECT_NEAR(m.dq(0, knee), -0.1 / 0.05, 1e-12);   // (0.669 − 0.769) / 0.05
  for (int i = 0; i < 29; ++i) {
    if (i != knee) {
      EXPECT_NEAR(m.dq(0, i), 0.0, 1e-12) << i;
    }
  }
  EXPECT_TRUE((m.dq.bottomRows(chunk_horizon - 1).array() == 0).all());
}

TEST(MotionBridge, BackwardDifferencesAndTrapezoidalYaw) {
  Chunk chunk = Chunk::Zero();
  for (int t = 0; t < chunk_horizon; ++t) {
    chunk(t, 0) = 0.01 * t * t;  // IsaacLab joint 0 delta
    chunk(t, 31) = double(t);    // yaw rate v_t = t
  }
  motion_chunk<double> m;
  chunk_to_motion(chunk, g1::default_pose_sdk_vector<double>(), m);
  EXPECT_NEAR(m.dq(0, 0), 0.0, 1e-12);                     // q0 = default
  for (int t = 1; t < chunk_horizon; ++t) {
    EXPECT_NEAR(m.dq(t, 0), 0.2 * (2 * t - 1), 1e-9) << t;  // 0.01·(t² − (t−1)²)/0.05
    EXPECT_NEAR(m.yaw(t), 0.025 * t * t, 1e-12) << t;       // Σ_{i<t} ½(i + i + 1)·0.05 = 0.025 t²
  }
  EXPECT_EQ(m.yaw(0), 0.0);
}

TEST(MotionBridge, RotationIsRzRyRx) {
  Chunk chunk = Chunk::Zero();
  chunk.col(29).setConstant(0.3);   // roll
  chunk.col(30).setConstant(-0.2);  // pitch
  chunk.col(31).setConstant(0.5);   // yaw rate: yaw[k] = 0.025·k
  motion_chunk<double> m;
  chunk_to_motion(chunk, g1::default_pose_sdk_vector<double>(), m);
  for (int t : {0, 1, 17, 31}) {
    const double yaw = 0.025 * t;
    const Eigen::Matrix3d expected = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
                                      Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX())).toRotationMatrix();
    EXPECT_LT((m.R[std::size_t(t)] - expected).norm(), 1e-12) << t;
  }
  // A hand case: roll = π/2 alone maps y to z.
  const Eigen::Matrix3d Rx = rotation_zyx(M_PI / 2, 0.0, 0.0);
  EXPECT_LT((Rx * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
}

TEST(MotionBridge, RollPitchFromGravity) {
  double roll = 1, pitch = 1;
  roll_pitch_from_gravity(Eigen::Vector3d(0, 0, -1), roll, pitch);
  EXPECT_EQ(roll, 0.0);
  EXPECT_EQ(pitch, 0.0);
  // A body at R = Ry(p)·Rx(r) sees gravity g = Rᵀ·(0, 0, −1); the bridge must return r and p.
  for (auto [r, p] : {std::pair{0.3, -0.2}, std::pair{-1.0, 0.7}, std::pair{0.0, 1.2}}) {
    const Eigen::Matrix3d R = rotation_zyx(r, p, 0.0);
    const Eigen::Vector3d g = R.transpose() * Eigen::Vector3d(0, 0, -1);
    roll_pitch_from_gravity(g, roll, pitch);
    EXPECT_NEAR(roll, r, 1e-12);
    EXPECT_NEAR(pitch, p, 1e-12);
  }
  EXPECT_THROW(roll_pitch_from_gravity(Eigen::Vector3d(1.5, 0, 0), roll, pitch), wbwam::error);
  EXPECT_THROW(roll_pitch_from_gravity(Eigen::Vector3d(NAN, 0, -1), roll, pitch), wbwam::error);
}

TEST(MotionBridge, WindowsStrideTwoClampedAtTheChunkEnd) {
  Chunk chunk = Chunk::Zero();
  for (int t = 0; t < chunk_horizon; ++t) chunk(t, 5) = 0.01 * t;  // dq = 0.2 on every row ≥ 1
  motion_chunk<double> m;
  chunk_to_motion(chunk, g1::default_pose_sdk_vector<double>(), m);
  motion_window<double> w;

  motion_window_of(m, 0, w);
  for (int j = 0; j < window_frames; ++j) {
    EXPECT_EQ(w.index[std::size_t(j)], 2 * j);
    EXPECT_FALSE(w.padded[std::size_t(j)]);
  }
  EXPECT_NEAR(w.dq(1, 5), 0.2, 1e-12);
  EXPECT_NEAR(w.q(9, 5) - m.q(18, 5), 0.0, 0.0);

  motion_window_of(m, 13, w);  // the last row with a full window: 13 + 18 = 31
  EXPECT_EQ(w.index[9], 31);
  EXPECT_FALSE(w.padded[9]);
  EXPECT_EQ(full_future_action_horizon, 14);

  motion_window_of(m, 19, w);  // the last executed row: 19, 21, ..., 31, then 33, 35, 37 clamped
  const std::array<int, 10> expected{19, 21, 23, 25, 27, 29, 31, 31, 31, 31};
  for (int j = 0; j < window_frames; ++j) {
    EXPECT_EQ(w.index[std::size_t(j)], expected[std::size_t(j)]) << j;
    EXPECT_EQ(w.padded[std::size_t(j)], j >= 7) << j;
    EXPECT_NEAR(w.dq(j, 5), j >= 7 ? 0.0 : 0.2, 1e-12) << j;
    EXPECT_DOUBLE_EQ(w.q(j, 5), m.q(expected[std::size_t(j)], 5));
  }
  EXPECT_LT((w.R[9] - m.R[31]).norm(), 1e-15);

  motion_window_of(m, 30, w);
  EXPECT_FALSE(w.padded[0]);
  EXPECT_NEAR(w.dq(0, 5), 0.2, 1e-12);
  EXPECT_TRUE((w.dq.bottomRows(9).array() == 0).all());

  motion_window_of(m, 31, w);  // the last row zeroes every dq, even frame 0
  EXPECT_TRUE((w.dq.array() == 0).all());
  for (int j = 0; j < window_frames; ++j) EXPECT_EQ(w.index[std::size_t(j)], 31);

  EXPECT_THROW(motion_window_of(m, 32, w), wbwam::error);
  EXPECT_THROW(motion_window_of(m, -1, w), wbwam::error);
}

TEST(MotionBridge, FloatChunkMatchesDouble) {
  Chunk chunk = Chunk::Random() * 0.3;
  const Eigen::Matrix<float, chunk_horizon, 96, Eigen::RowMajor> chunk_f = chunk.cast<float>();
  motion_chunk<double> md;
  motion_chunk<float> mf;
  chunk_to_motion(chunk_f.cast<double>(), g1::default_pose_sdk_vector<double>(), md);
  chunk_to_motion(chunk_f, g1::default_pose_sdk_vector<float>(), mf);
  EXPECT_LT((mf.q.cast<double>() - md.q).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((mf.dq.cast<double>() - md.dq).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT((mf.yaw.cast<double>() - md.yaw).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(MotionBridge, BadInputIsAnError) {
  motion_chunk<double> m;
  const Eigen::MatrixXd short_chunk = Eigen::MatrixXd::Zero(31, 96);
  EXPECT_THROW(chunk_to_motion(short_chunk, g1::default_pose_sdk_vector<double>(), m), wbwam::error);
  const Eigen::MatrixXd narrow = Eigen::MatrixXd::Zero(32, 60);
  EXPECT_THROW(chunk_to_motion(narrow, g1::default_pose_sdk_vector<double>(), m), wbwam::error);
  Chunk chunk = Chunk::Zero();
  chunk(4, 30) = NAN;
  EXPECT_THROW(chunk_to_motion(chunk, g1::default_pose_sdk_vector<double>(), m), wbwam::error);
  chunk(4, 30) = 0;
  chunk(4, 80) = NAN;  // padding is not read
  EXPECT_NO_THROW(chunk_to_motion(chunk, g1::default_pose_sdk_vector<double>(), m));
  const Eigen::VectorXd q28 = Eigen::VectorXd::Zero(28);
  EXPECT_THROW(chunk_to_motion(Chunk::Zero(), q28, m), wbwam::error);
}

TEST(MotionBridge, AllocationFree) {
  Chunk chunk = Chunk::Random() * 0.1;
  const Eigen::Matrix<double, 29, 1> q = g1::default_pose_sdk_vector<double>();
  motion_chunk<double> m;
  motion_window<double> w;
  const long n = wbwam::test::allocations_during([&] {
    chunk_to_motion(chunk, q, m);
    for (int k = 0; k < chunk_horizon; ++k) motion_window_of(m, k, w);
  });
  EXPECT_EQ(n, 0);
}

}  // namespace
