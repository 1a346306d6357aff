// SPDX-License-Identifier: BSD-3-Clause
// Frame Jacobians three ways: analytic (frame_jacobian), forward-mode autodiff through the same FK
// templates (Eigen::AutoDiffScalar), and central differences of the double FK.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include "kinematics_test_support.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/robots/wuji_hand_left.hpp"

namespace {

Eigen::Vector3d vee(const Eigen::Matrix3d& S) { return {0.5 * (S(2, 1) - S(1, 2)), 0.5 * (S(0, 2) - S(2, 0)), 0.5 * (S(1, 0) - S(0, 1))}; }

// ω_j from dR/dq_j: [ω]× = (∂R/∂q_j) Rᵀ.
template <class Model>
Eigen::MatrixXd central_difference_jacobian(const Model& model, const Eigen::VectorXd& q, int frame, double h) {
  typename Model::data_type plus(model), minus(model), at(model);
  wbwam::forward_kinematics(model, at, q);
  const Eigen::Matrix3d R = at.X_root_frame[std::size_t(frame)].R;
  Eigen::MatrixXd J(6, model.nq());
  for (int j = 0; j < model.nq(); ++j) {
    Eigen::VectorXd qp = q, qm = q;
    qp(j) += h;
    qm(j) -= h;
    wbwam::forward_kinematics(model, plus, qp);
    wbwam::forward_kinematics(model, minus, qm);
    const auto& Xp = plus.X_root_frame[std::size_t(frame)];
    const auto& Xm = minus.X_root_frame[std::size_t(frame)];
    J.block<3, 1>(0, j) = (Xp.p - Xm.p) / (2 * h);
    J.block<3, 1>(3, j) = vee((Xp.R - Xm.R) / (2 * h) * R.transpose());
  }
  return J;
}

template <class ADModel>
Eigen::MatrixXd autodiff_jacobian(const ADModel& model, const Eigen::VectorXd& q, int frame) {
  using ad = typename ADModel::scalar_type;
  using derivative = typename ad::DerType;
  typename ADModel::data_type data(model);
  Eigen::Matrix<ad, Eigen::Dynamic, 1> qa(q.size());
  for (Eigen::Index j = 0; j < q.size(); ++j) qa(j) = ad(q(j), derivative::Unit(q.size(), j));
  wbwam::forward_kinematics(model, data, qa);
  const auto& X = data.X_root_frame[std::size_t(frame)];
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = X.R(r, c).value();
  // Dynamic-size AD: constants (e.g. the root frame's pose) carry an empty derivative vector.
  const auto d = [](const ad& x, Eigen::Index j) { return x.derivatives().size() == 0 ? 0.0 : x.derivatives()(j); };
  Eigen::MatrixXd J(6, q.size());
  for (Eigen::Index j = 0; j < q.size(); ++j) {
    Eigen::Matrix3d dR;
    for (int r = 0; r < 3; ++r) {
      J(r, j) = d(X.p(r), j);
      for (int c = 0; c < 3; ++c) dR(r, c) = d(X.R(r, c), j);
    }
    J.block<3, 1>(3, j) = vee(dR * R.transpose());
  }
  return J;
}

template <class Model, class ADModel>
void three_ways(const Model& model, const ADModel& ad_model, int trials, std::uint64_t seed) {
  typename Model::data_type data(model);
  wbwam::pcg32 g(seed);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model.nq());
  for (int trial = 0; trial < trials; ++trial) {
    const Eigen::VectorXd q = kin_test::random_configuration(model, g);
    wbwam::forward_kinematics(model, data, q);
    for (int f = 0; f < model.n_frames(); ++f) {
      SCOPED_TRACE(std::string(model.frame_name(f)));
      wbwam::frame_jacobian(model, data, f, J);
      const Eigen::MatrixXd J_ad = autodiff_jacobian(ad_model, q, f);
      const Eigen::MatrixXd J_fd = central_difference_jacobian(model, q, f, 1e-6);
      EXPECT_LT((J - J_ad).cwiseAbs().maxCoeff(), 1e-13);
      EXPECT_LT((J - J_fd).cwiseAbs().maxCoeff(), 1e-8);
    }
  }
}

TEST(KinematicsJacobian, G1ThreeWays) {
  using ad = Eigen::AutoDiffScalar<Eigen::Matrix<double, 29, 1>>;
  three_ways(wbwam::robots::g1<double>(), wbwam::robots::g1<ad>(), 5, 21);
}

TEST(KinematicsJacobian, WujiLeftThreeWays) {  // includes the −y axis of left_finger1_joint2
  using ad = Eigen::AutoDiffScalar<Eigen::Matrix<double, 20, 1>>;
  three_ways(wbwam::robots::wuji_hand_left<double>(), wbwam::robots::wuji_hand_left<ad>(), 5, 22);
}

TEST(KinematicsJacobian, RuntimeModelWithGeneralAxis) {
  wbwam::robot_description d;
  d.name = "skew_arm";
  d.root_link = "base";
  const double s = 1 / std::sqrt(3.0);
  const std::array<std::array<double, 3>, 4> axes{{{s, s, s}, {0, -1, 0}, {0.6, 0, -0.8}, {0, 0, 1}}};
  std::string parent = "base";
  for (int i = 0; i < 4; ++i) {
    wbwam::joint_description j;
    j.name = "j" + std::to_string(i);
    j.kind = i == 3 ? wbwam::joint_kind::continuous : wbwam::joint_kind::revolute;
    j.parent_link = parent;
    j.child_link = "l" + std::to_string(i);
    j.origin_xyz = {0.1 * i, 0.2, -0.05 * i};
    j.origin_rpy = {0.3, -0.2 * i, 0.1};
    j.axis = axes[std::size_t(i)];
    j.lower = -2;
    j.upper = 2;
    d.joints.push_back(j);
    parent = j.child_link;
  }
  wbwam::joint_description tip;
  tip.name = "tip_joint";
  tip.parent_link = parent;
  tip.child_link = "tip";
  tip.origin_xyz = {0.05, 0.02, 0.3};
  tip.origin_rpy = {0.1, 0.2, 0.3};
  d.joints.push_back(tip);
  using ad = Eigen::AutoDiffScalar<Eigen::VectorXd>;
  const auto model = wbwam::build_model(d);
  EXPECT_EQ(model.joint_axis_kind(0), wbwam::axis_kind::general);
  EXPECT_EQ(model.joint_axis_kind(1), wbwam::axis_kind::neg_y);
  three_ways(model, model.cast<ad>(), 10, 23);
}

// The compile-time-named Jacobian of the 13 FK-loss links equals the run-time-id one, after an FK
// restricted to those links.
template <wbwam::fixed_string Name>
void named_equals_runtime(const wbwam::robots::g1<double>& model, const wbwam::robots::g1<double>::data_type& data) {
  // NaN-filled: a coefficient the call does not write fails the comparison.
  Eigen::Matrix<double, 6, 29> J_named = Eigen::Matrix<double, 6, 29>::Constant(std::nan("")), J_id = J_named;
  wbwam::frame_jacobian<Name>(model, data, J_named);
  wbwam::frame_jacobian(model, data, model.frame_id(Name.view()), J_id);
  EXPECT_EQ(J_named, J_id) << Name.view();
}

TEST(KinematicsJacobian, CompileTimeNamedFrames) {
  const wbwam::robots::g1<double> model;
  decltype(model)::data_type data(model);
  wbwam::pcg32 g(24);
  const Eigen::VectorXd q = kin_test::random_configuration(model, g);
  wbwam::forward_kinematics(model, data, q, wbwam::robots::g1_fk_loss_frames{});
  named_equals_runtime<"left_shoulder_roll_link">(model, data);
  named_equals_runtime<"left_elbow_link">(model, data);
  named_equals_runtime<"left_wrist_yaw_link">(model, data);
  named_equals_runtime<"right_shoulder_roll_link">(model, data);
  named_equals_runtime<"right_elbow_link">(model, data);
  named_equals_runtime<"right_wrist_yaw_link">(model, data);
  named_equals_runtime<"left_hip_roll_link">(model, data);
  named_equals_runtime<"left_knee_link">(model, data);
  named_equals_runtime<"left_ankle_roll_link">(model, data);
  named_equals_runtime<"right_hip_roll_link">(model, data);
  named_equals_runtime<"right_knee_link">(model, data);
  named_equals_runtime<"right_ankle_roll_link">(model, data);
  named_equals_runtime<"torso_link">(model, data);
  // A leg link's Jacobian has zeros outside its 4-joint chain (hip pitch, roll, yaw, knee).
  Eigen::Matrix<double, 6, 29> J = Eigen::Matrix<double, 6, 29>::Constant(std::nan(""));  // every entry must be written
  wbwam::frame_jacobian<"left_knee_link">(model, data, J);
  for (int j = 4; j < 29; ++j) EXPECT_EQ(J.col(j).norm(), 0.0) << j;
  for (int j = 0; j < 4; ++j) EXPECT_GT(J.col(j).norm(), 0.0) << j;
}

}  // namespace
