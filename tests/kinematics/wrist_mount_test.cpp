// SPDX-License-Identifier: BSD-3-Clause
// The G1 → Wuji mount parameter: fingertips in the pelvis frame through the default mount (palm on
// the rubber-hand frame) and through a custom offset, against poses composed by hand from the
// §9 reference values.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "kinematics_test_support.hpp"
#include "wbwam/kinematics/wrist_mount.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/robots/wuji_hand_right.hpp"

namespace {

Eigen::Matrix3d from_wxyz(double w, double x, double y, double z) { return Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix(); }

TEST(KinematicsWristMount, DefaultMountIsTheRubberHandFrame) {
  const wbwam::robots::g1<double> g1;
  const wbwam::robots::wuji_hand_right<double> hand;
  decltype(g1)::data_type dg(g1);
  decltype(hand)::data_type dh(hand);
  wbwam::forward_kinematics(g1, dg, Eigen::Matrix<double, 29, 1>::Constant(0.1));
  wbwam::forward_kinematics(hand, dh, Eigen::Matrix<double, 20, 1>::Constant(0.2));
  const auto mount = wbwam::default_wrist_mount(wbwam::hand_side::right);
  EXPECT_EQ(mount.parent_frame, "right_rubber_hand");
  const wbwam::transform<double> X = wbwam::hand_frame_in_root(g1, dg, mount, hand, dh, hand.frame_id("right_finger1_tip_link"));
  // robot-models.md §9: right_rubber_hand at q = 0.1 (G1) and right_finger1_tip_link at q = 0.2 (palm frame).
  const Eigen::Matrix3d R_pelvis_hand = from_wxyz(0.960079, 0.148643, 0.192763, 0.137825);
  const Eigen::Vector3d p_pelvis_hand(0.222381, -0.082396, 0.013140);
  const Eigen::Matrix3d R_palm_tip = from_wxyz(0.823517, -0.349287, 0.002060, -0.447006);
  const Eigen::Vector3d p_palm_tip(0.031986, 0.102167, 0.098943);
  const Eigen::Vector3d p_expected = p_pelvis_hand + R_pelvis_hand * p_palm_tip;
  EXPECT_LT(kin_test::max_abs_diff(X.p, p_expected), 5e-6);
  EXPECT_LT(kin_test::max_abs_diff(X.R, Eigen::Matrix3d(R_pelvis_hand * R_palm_tip)), 5e-6);
}

TEST(KinematicsWristMount, CustomOffsetAndParent) {
  const wbwam::robots::g1<double> g1;
  const wbwam::robots::wuji_hand_right<double> hand;
  decltype(g1)::data_type dg(g1);
  decltype(hand)::data_type dh(hand);
  wbwam::pcg32 g(61);
  wbwam::forward_kinematics(g1, dg, kin_test::random_configuration(g1, g));
  wbwam::forward_kinematics(hand, dh, kin_test::random_configuration(hand, g));
  wbwam::wrist_mount<double> mount{"right_wrist_yaw_link", wbwam::transform<double>::identity()};
  mount.X_parent_palm.R = Eigen::AngleAxisd(0.5, Eigen::Vector3d(0, 0.6, 0.8)).toRotationMatrix();
  mount.X_parent_palm.p = Eigen::Vector3d(0.06, -0.01, 0.0);
  const int tip = hand.frame_id("right_finger3_tip_link");
  const wbwam::transform<double> X = wbwam::hand_frame_in_root(g1, dg, mount, hand, dh, tip);
  const auto& Xw = dg.X_root_frame[std::size_t(g1.frame_id("right_wrist_yaw_link"))];
  const auto& Xt = dh.X_root_frame[std::size_t(tip)];
  const Eigen::Vector3d p_expected = Xw.p + Xw.R * (mount.X_parent_palm.p + mount.X_parent_palm.R * Xt.p);
  EXPECT_LT(kin_test::max_abs_diff(X.p, p_expected), 1e-15);
  EXPECT_LT(kin_test::max_abs_diff(X.R, Eigen::Matrix3d(Xw.R * mount.X_parent_palm.R * Xt.R)), 1e-15);
  mount.parent_frame = "right_hand_link";
  EXPECT_THROW((void)wbwam::hand_frame_in_root(g1, dg, mount, hand, dh, tip), wbwam::error);
}

}  // namespace
