// SPDX-License-Identifier: BSD-3-Clause
// The frames of a 33-row window: the 9 frame rows, the integrated yaw, roll/pitch from the root
// dims, the pelvis height that puts the lower sole on the floor, and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "error_of.hpp"
#include "wbwam/layout/g1_action.hpp"
#include "wbwam/render/window.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using namespace wbwam;
using wbwam::test::error_of;
using G1 = robots::g1<double>;
using L = g1_wuji_layout;
constexpr Eigen::Index kRoot = Eigen::Index(L::offset<"root">);

// [33, 96] rows at the default pose (body deltas 0), turning at yaw rate 0.5 rad/s, knees bending
// by 0.02 rad per row (a squat), pitch 0.05 rad.
Eigen::MatrixXd turning_squat() {
  Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(33, 96);
  const Eigen::Index lk = Eigen::Index(L::offset<"body">) + g1::isaaclab_from_sdk[3];  // left knee (IsaacLab column)
  const Eigen::Index rk = Eigen::Index(L::offset<"body">) + g1::isaaclab_from_sdk[9];
  for (Eigen::Index r = 0; r < 33; ++r) {
    rows(r, lk) = rows(r, rk) = 0.02 * double(r);
    rows(r, kRoot + 1) = 0.05;
    rows(r, kRoot + 2) = 0.5;
  }
  return rows;
}

TEST(RenderWindow, RootPoseFromTheRootDims) {
  G1 model;
  render::head_camera_renderer<G1> r(model);
  const auto rows = turning_squat();
  render::window_motion m;
  m.x0 = 0.3;
  m.yaw0 = 0.1;
  for (int k : {0, 4, 32}) {
    const auto pose = render::window_root_pose(r, rows, k, m);
    EXPECT_NEAR(pose.yaw, 0.1 + 0.5 * (1.0 / 20.0) * k, 1e-12);  // ψ0 + dt·Σ ψ̇
    EXPECT_DOUBLE_EQ(pose.pitch, 0.05);
    EXPECT_DOUBLE_EQ(pose.roll, 0.0);
    EXPECT_DOUBLE_EQ(pose.position.x(), 0.3);
    // the lower sole is on the floor: FK of the row, placed by the pose
    Eigen::Matrix<double, 29, 1> q;
    g1::body_sdk_from_action(rows.row(k).transpose(), q);
    G1::data_type data(model);
    forward_kinematics(model, data, q);
    const auto X = render::world_from_root(pose);
    double lowest = std::numeric_limits<double>::infinity();
    for (const char* foot : {"left_ankle_roll_link", "right_ankle_roll_link"}) {
      const auto& F = data.X_root_frame[std::size_t(model.frame_id(foot))];
      lowest = std::min(lowest, (X.R * (F.p + F.R * m.sole_in_ankle) + X.p).z());
    }
    EXPECT_NEAR(lowest, 0.0, 1e-12);
  }
  // the squat lowers the pelvis
  EXPECT_LT(render::window_root_pose(r, rows, 32, m).position.z(), render::window_root_pose(r, rows, 0, m).position.z() - 0.05);
}

TEST(RenderWindow, NineFramesAtRowsZeroToThirtyTwo) {
  G1 model;
  render::head_camera_renderer<G1> r(model);
  const auto rows = turning_squat();
  render::scene s;
  std::vector<std::uint8_t> frames(9 * r.raster().frame_bytes());
  render::render_window(r, rows, s, frames);
  const std::size_t b = r.raster().frame_bytes();
  for (int f = 0; f < 9; ++f) {
    Eigen::Matrix<double, 29, 1> q;
    g1::body_sdk_from_action(rows.row(4 * f).transpose(), q);
    const auto one = r.render(q, render::window_root_pose(r, rows, 4 * f), s);
    EXPECT_TRUE(std::equal(one.begin(), one.end(), frames.begin() + std::ptrdiff_t(f * b))) << "frame " << f;
  }
  EXPECT_FALSE(std::equal(frames.begin(), frames.begin() + std::ptrdiff_t(b), frames.begin() + std::ptrdiff_t(8 * b)));
}

TEST(RenderWindow, BadWindowsAreClearErrors) {
  G1 model;
  render::head_camera_renderer<G1> r(model);
  render::scene s;
  std::vector<std::uint8_t> frames(9 * r.raster().frame_bytes());
  Eigen::MatrixXd rows = turning_squat();
  EXPECT_NE(error_of([&] { render::render_window(r, rows.topRows(32), s, frames); }).find("window_rows = 1 + k * 4"),
            std::string::npos);
  EXPECT_NE(error_of([&] { render::render_window(r, rows.leftCols(71), s, frames); }).find(">= 72 g1_wuji dims, got 71"),
            std::string::npos);
  std::vector<std::uint8_t> few(100);
  EXPECT_NE(error_of([&] { render::render_window(r, rows, s, few); }).find("[9, 32, 32, 3] buffer of 27648 bytes, got 100"),
            std::string::npos);
  rows(7, kRoot + 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(error_of([&] { render::render_window(r, rows, s, frames); }).find("at row 7, column 31"), std::string::npos);
}

}  // namespace
