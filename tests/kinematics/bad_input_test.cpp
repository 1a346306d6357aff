// SPDX-License-Identifier: BSD-3-Clause
// Bad input gives a wbwam::error that says what was expected and what came.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "error_of.hpp"
#include "kinematics_test_support.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/robots/wuji_hand_right.hpp"

namespace {

using wbwam::test::error_of;

// The message contains `part`; on failure the whole message is printed.
#define EXPECT_MESSAGE(message, part)                                                \
  do {                                                                               \
    const std::string m_ = (message);                                                \
    EXPECT_NE(m_.find(part), std::string::npos) << "message: " << m_ << "\nexpected to contain: " << (part); \
  } while (false)

TEST(KinematicsBadInput, WrongConfigurationSize) {
  const wbwam::robots::g1<double> model;
  decltype(model)::data_type data(model);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(28);
  const std::string msg = error_of([&] { wbwam::forward_kinematics(model, data, q); });
  EXPECT_MESSAGE(msg, "joint configuration q size: expected 29, got 28");
}

TEST(KinematicsBadInput, NonFiniteConfiguration) {
  const wbwam::robots::g1<double> model;
  decltype(model)::data_type data(model);
  Eigen::Matrix<double, 29, 1> q = Eigen::Matrix<double, 29, 1>::Zero();
  q(3) = std::numeric_limits<double>::quiet_NaN();
  std::string msg = error_of([&] { wbwam::forward_kinematics(model, data, q); });
  EXPECT_MESSAGE(msg, "expected finite values");
  EXPECT_MESSAGE(msg, "left_knee_joint");
  q(3) = 0;
  q(28) = std::numeric_limits<double>::infinity();
  msg = error_of([&] { wbwam::forward_kinematics(model, data, q, wbwam::robots::g1_fk_loss_frames{}); });
  EXPECT_MESSAGE(msg, "right_wrist_yaw_joint");
}

TEST(KinematicsBadInput, UnknownFrameNames) {
  const wbwam::robots::g1<double> model;
  std::string msg = error_of([&] { (void)model.frame_id("left_hand_link"); });
  EXPECT_MESSAGE(msg, "unknown frame 'left_hand_link'");
  EXPECT_MESSAGE(msg, "g1_29dof_rev_1_0");
  const std::string_view names[] = {"torso_link", "nose_link"};
  msg = error_of([&] { wbwam::frame_selection sel(model, names); });
  EXPECT_MESSAGE(msg, "unknown frame 'nose_link'");
  const std::vector<std::string> owned{"torso_link", "left_hand_palm_link"};
  EXPECT_MESSAGE(error_of([&] { wbwam::frame_selection sel(model, owned); }), "unknown frame 'left_hand_palm_link'");
  const std::vector<std::string> good{"left_knee_link"};
  EXPECT_EQ(wbwam::frame_selection(model, good).ids()[0], model.frame_id("left_knee_link"));
  static_assert(wbwam::robots::g1<double>::frame_index("nose_link") == -1);
}

TEST(KinematicsBadInput, FrameIdsOutOfRange) {
  const wbwam::robots::wuji_hand_right<double> model;
  decltype(model)::data_type data(model);
  Eigen::Matrix<double, 6, 20> J = Eigen::Matrix<double, 6, 20>::Constant(std::nan(""));  // every entry must be written
  EXPECT_MESSAGE(error_of([&] { wbwam::frame_jacobian(model, data, 26, J); }), "expected a frame id in [0, 26), got 26");
  EXPECT_MESSAGE(error_of([&] { (void)wbwam::frame_pose(model, data, -1); }), "got -1");
  const int ids[] = {3, 99};
  EXPECT_MESSAGE(error_of([&] { wbwam::frame_selection sel(model, ids); }), "got 99");
}

TEST(KinematicsBadInput, WrongJacobianShape) {
  const wbwam::robots::g1<double> model;
  decltype(model)::data_type data(model);
  Eigen::MatrixXd J(6, 28);
  EXPECT_MESSAGE(error_of([&] { wbwam::frame_jacobian(model, data, 1, J); }), "expected J of 6 x 29, got 6 x 28");
}

wbwam::robot_description chain(std::initializer_list<const char*> joint_names) {
  wbwam::robot_description d;
  d.name = "chain";
  d.root_link = "pelvis";
  std::string parent = "pelvis";
  for (const char* n : joint_names) {
    wbwam::joint_description j;
    j.name = n;
    j.kind = wbwam::joint_kind::revolute;
    j.parent_link = parent;
    j.child_link = std::string(n) + "_link";
    j.axis = {0, 1, 0};
    j.lower = -1;
    j.upper = 1;
    parent = j.child_link;
    d.joints.push_back(j);
  }
  return d;
}

TEST(KinematicsBadInput, JointOrderMismatchNamesTheJoint) {
  const wbwam::robots::g1<double> g1;
  const auto swapped = wbwam::build_model(chain({"left_hip_pitch_joint", "left_hip_yaw_joint", "left_hip_roll_joint"}));
  EXPECT_MESSAGE(error_of([&] { wbwam::check_joint_order(swapped, g1); }), "at position 1 expected joint 'left_hip_roll_joint', got 'left_hip_yaw_joint'");
  const auto short_chain = wbwam::build_model(chain({"left_hip_pitch_joint", "left_hip_roll_joint"}));
  EXPECT_MESSAGE(error_of([&] { wbwam::check_joint_order(short_chain, g1); }), "expected 29 moving joints, got 2 (first missing joint 'left_hip_yaw_joint')");
}

TEST(KinematicsBadInput, InvalidDescriptions) {
  auto d = chain({"a", "b"});
  d.joints[1].axis = {0, 0.5, 0};
  EXPECT_MESSAGE(error_of([&] { (void)wbwam::build_model(d); }), "joint 'b': expected a unit axis");
  d = chain({"a", "b"});
  d.joints[0].lower = 2;
  EXPECT_MESSAGE(error_of([&] { (void)wbwam::build_model(d); }), "joint 'a': expected lower <= upper");
  d = chain({"a", "b"});
  d.joints[1].parent_link = "nowhere";
  EXPECT_MESSAGE(error_of([&] { (void)wbwam::build_model(d); }), "joint 'b': its parent link 'nowhere' is not connected");
  d = chain({"a", "b"});
  d.joints[0].origin_rpy[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_MESSAGE(error_of([&] { (void)wbwam::build_model(d); }), "joint 'a': expected a finite origin rpy");
  d = chain({"a", "b"});
  d.joints[1].child_link = "a_link";
  EXPECT_MESSAGE(error_of([&] { (void)wbwam::build_model(d); }), "already has a parent");
}

}  // namespace
