// SPDX-License-Identifier: BSD-3-Clause
// The runtime model (urdfdom loader -> robot_description -> build_model) is accepted by the same
// algorithms, matches the compile-time model, and is checked against it by joint name and order.
#include <gtest/gtest.h>

#include <string>

#include "kinematics_test_support.hpp"
#include "wbwam/io/urdf.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

std::string g1_urdf(const std::string& file) { return std::string(WBWAM_DATA_DIR) + "/robots/g1/" + file; }

TEST(KinematicsRuntimeModel, MatchesTheGeneratedModel) {
  const auto runtime = wbwam::build_model(wbwam::load_urdf_file(g1_urdf("g1_29dof_rev_1_0.urdf")));
  const wbwam::robots::g1<double> generated;
  static_assert(wbwam::KinematicModel<decltype(runtime)> && !wbwam::CompileTimeKinematicModel<decltype(runtime)>);
  EXPECT_NO_THROW(wbwam::check_joint_order(runtime, generated));
  ASSERT_EQ(runtime.n_frames(), generated.n_frames());
  for (int f = 0; f < runtime.n_frames(); ++f) {
    EXPECT_EQ(runtime.frame_name(f), generated.frame_name(f));
    EXPECT_EQ(runtime.frame_body(f), generated.frame_body(f));
  }
  decltype(runtime)::data_type dr(runtime);
  decltype(generated)::data_type dg(generated);
  wbwam::pcg32 g(41);
  Eigen::MatrixXd Jr(6, 29), Jg(6, 29);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd q = kin_test::random_configuration(generated, g);
    wbwam::forward_kinematics(runtime, dr, q);
    wbwam::forward_kinematics(generated, dg, q);
    for (int f = 0; f < runtime.n_frames(); ++f) {
      EXPECT_LT(kin_test::max_abs_diff(dr.X_root_frame[std::size_t(f)].p, dg.X_root_frame[std::size_t(f)].p), 1e-15);
      EXPECT_LT(kin_test::max_abs_diff(dr.X_root_frame[std::size_t(f)].R, dg.X_root_frame[std::size_t(f)].R), 1e-15);
      wbwam::frame_jacobian(runtime, dr, f, Jr);
      wbwam::frame_jacobian(generated, dg, f, Jg);
      EXPECT_LT((Jr - Jg).cwiseAbs().maxCoeff(), 1e-15);
    }
  }
}

TEST(KinematicsRuntimeModel, SelectionEvaluatesOnlyTheChains) {
  const auto model = wbwam::build_model(wbwam::load_urdf_file(g1_urdf("g1_29dof_rev_1_0.urdf")));
  const std::string_view names[] = {"left_knee_link", "imu_in_torso"};
  const wbwam::frame_selection sel(model, names);
  int needed = 0;
  for (char b : sel.bodies()) needed += b;
  EXPECT_EQ(needed, 4 + 3);  // hip pitch/roll/yaw + knee; waist yaw/roll/pitch
  decltype(model)::data_type full(model), part(model);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(29, 0.3);
  wbwam::forward_kinematics(model, full, q);
  // Poison the bodies, then the selection must recompute exactly those it needs.
  for (auto& X : part.X_root_body) X.p.setConstant(std::nan(""));
  wbwam::forward_kinematics(model, part, q, sel);
  for (int f : sel.ids()) EXPECT_EQ(part.X_root_frame[std::size_t(f)].p, full.X_root_frame[std::size_t(f)].p);
  EXPECT_TRUE(std::isnan(part.X_root_body[std::size_t(model.joint_index("right_knee_joint"))].p(0)));
}

TEST(KinematicsRuntimeModel, JointOrderCheckNamesTheFirstMismatch) {
  const auto locked = wbwam::build_model(wbwam::load_urdf_file(g1_urdf("g1_29dof_lock_waist_rev_1_0.urdf")));
  try {
    wbwam::check_joint_order(locked, wbwam::robots::g1<double>());
    FAIL() << "expected a wbwam::error";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("at position 13 expected joint 'waist_roll_joint', got 'left_shoulder_pitch_joint'"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
