// SPDX-License-Identifier: BSD-3-Clause
// After the first frame, rendering (FK, robot mesh, floor, objects, rasteriser) and the 9 frames of
// a window allocate nothing: every buffer is preallocated or keeps its capacity.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wbwam/render/window.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using namespace wbwam;
using G1 = robots::g1<double>;

TEST(RenderNoMalloc, FramesAndWindowsAfterTheFirst) {
  G1 model;
  render::head_camera_renderer<G1> r(model, render::d435_colour_camera(32, 32));
  render::scene s;
  s.spheres.push_back({Eigen::Vector3d(0.5, -0.15, 0.35), 0.06, {0.9, 0.1, 0.1}});
  s.boxes.push_back({Eigen::Vector3d(0.8, 0.2, 0.1), Eigen::Matrix3d::Identity(), Eigen::Vector3d::Constant(0.1), {}});
  Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(33, 96);
  rows.col(Eigen::Index(g1_wuji_layout::offset<"root">) + 2).setConstant(0.5);
  std::vector<std::uint8_t> frames(9 * r.raster().frame_bytes());
  const Eigen::Matrix<double, 29, 1> q = g1::default_pose_sdk_vector<double>();
  render::root_pose root;
  std::span<std::uint8_t> one(frames.data(), r.raster().frame_bytes());
  r.render(q, root, s, one);  // warm-up: the meshes reach their size
  render::render_window(r, rows, s, frames);
  root.yaw = 0.3;
  EXPECT_EQ(wbwam::test::allocations_during([&] { r.render(q, root, s, one); }), 0);
  EXPECT_EQ(wbwam::test::allocations_during([&] { render::render_window(r, rows, s, frames); }), 0);
}

}  // namespace
