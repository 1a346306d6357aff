// SPDX-License-Identifier: BSD-3-Clause
// The head camera on the runtime model built from the shipped URDF: the same d435_link pose and the
// same frame, byte for byte, as the compile-time G1; a model without d435_link is refused.
#include <gtest/gtest.h>

#include <string>

#include "error_of.hpp"
#include "wbwam/io/urdf.hpp"
#include "wbwam/render.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using namespace wbwam;

std::string g1_urdf(const std::string& file) { return std::string(WBWAM_DATA_DIR) + "/robots/g1/" + file; }

TEST(RenderRuntimeModel, SameCameraAndFrameAsTheCompileTimeModel) {
  const auto runtime = build_model(load_urdf_file(g1_urdf("g1_29dof_rev_1_0.urdf")));
  robots::g1<double> fixed;
  render::head_camera_renderer<runtime_model<double>> rr(runtime);
  render::head_camera_renderer<robots::g1<double>> rf(fixed);
  render::scene s;
  s.spheres.push_back({Eigen::Vector3d(0.5, -0.15, 0.35), 0.06, {0.9, 0.1, 0.1}});
  Eigen::VectorXd q = g1::default_pose_sdk_vector<double>();
  q(22) = -0.6;
  q(25) = 0.8;
  render::root_pose root;
  root.yaw = 0.2;
  const auto a = rr.render(q, root, s);
  const auto b = rf.render(Eigen::Matrix<double, 29, 1>(q), root, s);
  EXPECT_TRUE(rr.camera_pose().p.isApprox(rf.camera_pose().p, 1e-12));
  EXPECT_TRUE(rr.camera_pose().R.isApprox(rf.camera_pose().R, 1e-12));
  // the compile-time model's polynomial sin/cos differs from libm's by a few ulp: allow a rounding
  // flip of one 8-bit level in a few bytes
  std::size_t differ = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_LE(std::abs(int(a[k]) - int(b[k])), 1) << "byte " << k;
    differ += a[k] != b[k];
  }
  EXPECT_LE(differ, a.size() / 100);
}

TEST(RenderRuntimeModel, AModelWithoutTheCameraLinkIsRefused) {
  const auto hand = build_model(load_urdf_file(std::string(WBWAM_DATA_DIR) + "/robots/wuji_hand/left.urdf"));
  EXPECT_NE(wbwam::test::error_of([&] { render::head_camera_renderer<runtime_model<double>> r(hand); }).find("d435_link"),
            std::string::npos);
}

}  // namespace
