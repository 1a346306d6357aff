// SPDX-License-Identifier: BSD-3-Clause
// The head camera: D435 intrinsics, the optical-frame convention, the d435_link pose by FK against
// the URDF's numbers, the closed-form pinhole projection, and the frame-index arithmetic.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Geometry>

#include "error_of.hpp"
#include "wbwam/render/camera.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using namespace wbwam;
using wbwam::test::error_of;
constexpr double deg = std::numbers::pi / 180.0;

TEST(RenderCamera, D435IntrinsicsFromTheDatasheetFieldOfView) {
  const auto c = render::d435_colour_camera();
  EXPECT_EQ(c.width, 32);
  EXPECT_EQ(c.height, 32);
  EXPECT_NEAR(c.fx, 16.0 / std::tan(34.5 * deg), 1e-12);
  EXPECT_NEAR(c.fy, 16.0 / std::tan(21.0 * deg), 1e-12);
  EXPECT_DOUBLE_EQ(c.cx, 16.0);
  EXPECT_DOUBLE_EQ(c.cy, 16.0);
  // the edge pixel boundary u = 0 is the ray at −hfov/2
  EXPECT_NEAR(std::atan((0.0 - c.cx) / c.fx), -34.5 * deg, 1e-12);
  const auto crop = render::d435_colour_camera(64, 64, render::d435_square::centre_crop);
  EXPECT_NEAR(crop.fx, crop.fy, 1e-12);
  EXPECT_NEAR(crop.fy, 32.0 / std::tan(21.0 * deg), 1e-12);
  EXPECT_NE(error_of([] { (void)render::d435_colour_camera(0, 32); }).find("positive resolution"), std::string::npos);
  EXPECT_NE(error_of([] { (void)render::d435_colour_camera(32, -1); }).find("got 32x-1"), std::string::npos);
}

TEST(RenderCamera, OpticalFrameIsXRightYDownZForward) {
  const Eigen::Matrix3d R = render::link_from_optical();
  EXPECT_NEAR(R.determinant(), 1.0, 1e-15);
  EXPECT_TRUE((R * Eigen::Vector3d::UnitZ()).isApprox(Eigen::Vector3d::UnitX()));   // forward
  EXPECT_TRUE((R * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitY()));  // right = −left
  EXPECT_TRUE((R * Eigen::Vector3d::UnitY()).isApprox(-Eigen::Vector3d::UnitZ()));  // down = −up
}

TEST(RenderCamera, RootPoseIsZyxEuler) {
  render::root_pose r;
  r.position = Eigen::Vector3d(1, 2, 3);
  r.yaw = std::numbers::pi / 2;
  const auto X = render::world_from_root(r);
  EXPECT_TRUE((X.R * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  EXPECT_TRUE(X.p.isApprox(Eigen::Vector3d(1, 2, 3)));
  r.yaw = 0;
  r.pitch = 0.3;  // nose down: x tilts towards −z
  EXPECT_NEAR((render::world_from_root(r).R * Eigen::Vector3d::UnitX()).z(), -std::sin(0.3), 1e-12);
  r.roll = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(error_of([&] { (void)render::world_from_root(r); }).find("expected finite position, roll"),
            std::string::npos);
}

// URDF (data/robots/g1/g1_29dof_rev_1_0.urdf): waist_roll_joint origin (−0.0039635, 0, 0.044),
// waist yaw/pitch at the origin, d435_joint xyz (0.0576235, 0.01753, 0.42987) rpy (0, 0.8307767, 0).
TEST(RenderCamera, HeadCameraPoseAtZeroJointsMatchesTheUrdf) {
  robots::g1<double> model;
  robots::g1<double>::data_type data(model);
  render::root_pose root;
  root.position = Eigen::Vector3d(0.5, -0.2, 0.8);
  const auto X = render::head_camera_pose(model, data, Eigen::Matrix<double, 29, 1>::Zero(), root);
  EXPECT_TRUE(X.p.isApprox(Eigen::Vector3d(0.5 - 0.0039635 + 0.0576235, -0.2 + 0.01753, 0.8 + 0.044 + 0.42987), 1e-12));
  const double th = 0.8307767239493009, c = std::cos(th), s = std::sin(th);
  Eigen::Matrix3d Ry;
  Ry << c, 0, s, 0, 1, 0, -s, 0, c;
  EXPECT_TRUE(X.R.isApprox(Ry, 1e-12));
  // the camera looks down by th: its forward axis has z = −sin th
  EXPECT_NEAR(X.R.col(0).z(), -s, 1e-12);

  // a yaw of the root turns the camera about the world z axis through the pelvis
  root.yaw = 0.4;
  const auto Xy = render::head_camera_pose(model, data, Eigen::Matrix<double, 29, 1>::Zero(), root);
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_TRUE(Xy.R.isApprox(Rz * Ry, 1e-12));
  EXPECT_TRUE(Xy.p.isApprox(root.position + Rz * (X.p - root.position), 1e-12));

  Eigen::Matrix<double, 29, 1> q = Eigen::Matrix<double, 29, 1>::Zero();
  q(3) = std::numeric_limits<double>::infinity();
  EXPECT_NE(error_of([&] { (void)render::head_camera_pose(model, data, q, root); }).find("expected finite values"),
            std::string::npos);
}

TEST(RenderCamera, ProjectionIsTheClosedFormPinhole) {
  const auto cam = render::d435_colour_camera(32, 32);
  robots::g1<double> model;
  robots::g1<double>::data_type data(model);
  const auto X = render::head_camera_pose(model, data, g1::default_pose_sdk_vector<double>(), render::root_pose{});
  // a point d ahead, a to the left and b above in the link frame
  const double d = 1.3, a = 0.2, b = -0.1;
  const Eigen::Vector3d p = X.p + X.R * Eigen::Vector3d(d, a, b);
  const auto pr = render::project(cam, X, p);
  EXPECT_NEAR(pr.depth, d, 1e-12);
  EXPECT_NEAR(pr.u, 16.0 - cam.fx * a / d, 1e-10);  // left of centre
  EXPECT_NEAR(pr.v, 16.0 - cam.fy * b / d, 1e-10);  // below the centre (b < 0)
  EXPECT_TRUE(pr.in_front);
  EXPECT_TRUE(pr.in_image);
  // straight ahead: the principal point
  const auto c = render::project(cam, X, X.p + X.R * Eigen::Vector3d(2, 0, 0));
  EXPECT_NEAR(c.u, 16.0, 1e-12);
  EXPECT_NEAR(c.v, 16.0, 1e-12);
  // behind the camera
  const auto back = render::project(cam, X, X.p + X.R * Eigen::Vector3d(-1, 0, 0));
  EXPECT_FALSE(back.in_front);
  EXPECT_FALSE(back.in_image);
  // in front but outside the field of view (60° to the left > 34.5°)
  const auto side = render::project(cam, X, X.p + X.R * Eigen::Vector3d(1, std::tan(60 * deg), 0));
  EXPECT_TRUE(side.in_front);
  EXPECT_FALSE(side.in_image);
}

TEST(RenderCamera, FrameIndexArithmeticOfTheReference) {
  EXPECT_EQ(render::video_frame_count(), 9);
  EXPECT_EQ(render::video_frame_rows(), (std::vector<int>{0, 4, 8, 12, 16, 20, 24, 28, 32}));
  EXPECT_EQ(render::video_frame_row(8), 32);
  EXPECT_EQ(render::latent_frame_count(render::video_frame_count()), 3);
  EXPECT_EQ(render::video_frame_count(17, 4), 5);
  EXPECT_EQ(render::video_frame_count(1, 4), 1);
  EXPECT_EQ(render::video_frame_count(33, 1), 33);
  EXPECT_NE(error_of([] { (void)render::video_frame_count(34, 4); }).find("window_rows = 1 + k * 4"), std::string::npos);
  EXPECT_NE(error_of([] { (void)render::video_frame_count(33, 0); }).find("positive action/video ratio"),
            std::string::npos);
  EXPECT_NE(error_of([] { (void)render::video_frame_row(9); }).find("expected 0 <= k < 9, got 9"), std::string::npos);
  EXPECT_NE(error_of([] { (void)render::latent_frame_count(8); }).find("n_frames = 1 + k * 4"), std::string::npos);
}

}  // namespace
