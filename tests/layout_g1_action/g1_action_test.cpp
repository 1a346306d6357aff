// SPDX-License-Identifier: BSD-3-Clause
// layout/g1_action.hpp: the 96-D row from SDK joints + root + hands, and the body joints back.
#include "wbwam/layout/g1_action.hpp"

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "error_of.hpp"

namespace {

using L = wbwam::g1_wuji_layout;
using Vec29 = Eigen::Matrix<double, 29, 1>;

TEST(G1Action, BlocksOrderAndPadding) {
  Vec29 q;
  for (int k = 0; k < 29; ++k) q(k) = 0.1 * k;
  const Eigen::Vector3d root(0.01, -0.02, 0.5);
  Eigen::Matrix<double, 20, 1> lh, rh;
  for (int k = 0; k < 20; ++k) {
    lh(k) = 1 + k;
    rh(k) = -1 - k;
  }
  Eigen::Matrix<double, 96, 1> row = Eigen::Matrix<double, 96, 1>::Constant(7.0);
  wbwam::g1::assemble_action(q, root, lh, rh, row);
  // Body: IsaacLab order, delta from the default pose, checked by joint name.
  for (std::size_t i = 0; i < 29; ++i) {
    std::size_t k = 0;
    while (wbwam::g1::sdk_joint_names[k] != wbwam::g1::isaaclab_joint_names[i]) ++k;
    EXPECT_DOUBLE_EQ(row(Eigen::Index(i)), q(Eigen::Index(k)) - wbwam::g1::default_pose_sdk[k]) << i;
  }
  EXPECT_EQ(L::view<"root">(row), root);
  EXPECT_EQ(L::view<"left_hand">(row), lh);
  EXPECT_EQ(L::view<"right_hand">(row), rh);
  EXPECT_TRUE((row.tail<24>().array() == 0).all());
  // Round trip of the body block.
  Vec29 back;
  wbwam::g1::body_sdk_from_action(row, back);
  EXPECT_LT((back - q).cwiseAbs().maxCoeff(), 1e-15);
  // The default pose is the zero delta.
  wbwam::g1::assemble_action(wbwam::g1::default_pose_sdk_vector(), root, row);
  EXPECT_TRUE((row.head<29>().array() == 0).all());
  EXPECT_TRUE((L::view<"left_hand">(row).array() == 0).all());
  EXPECT_TRUE((L::view<"right_hand">(row).array() == 0).all());
}

TEST(G1Action, RowsOfAChunkAndFloat) {
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> chunk(2, 96);
  chunk.setConstant(3.f);
  const Vec29 q = wbwam::g1::default_pose_sdk_vector();
  wbwam::g1::assemble_action(q, Eigen::Vector3d(1, 2, 3), chunk.row(1));
  EXPECT_EQ(chunk(0, 0), 3.f);
  EXPECT_EQ(chunk(1, 0), 0.f);
  EXPECT_EQ(chunk(1, 29), 1.f);
  EXPECT_EQ(chunk(1, 31), 3.f);
  EXPECT_EQ(chunk(1, 95), 0.f);
  Eigen::Matrix<float, 29, 1> back;
  wbwam::g1::body_sdk_from_action(chunk.row(1), back);
  EXPECT_LT((back.cast<double>() - q).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(G1Action, NoAllocationAndErrors) {
  const Vec29 q = Vec29::Zero();
  const Eigen::Vector3d root = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 96, 1> row;
  Vec29 back;
  EXPECT_EQ(wbwam::test::allocations_during([&] {
              wbwam::g1::assemble_action(q, root, row);
              wbwam::g1::body_sdk_from_action(row, back);
            }),
            0);
  Eigen::VectorXd wrong(95), q28(28);
  EXPECT_NE(wbwam::test::error_of([&] {
              wbwam::g1::assemble_action(q, root, wrong);
            }).find("assemble_action row width: expected 96, got 95"),
            std::string::npos);
  EXPECT_NE(wbwam::test::error_of([&] {
              wbwam::g1::assemble_action(q28, root, row);
            }).find("assemble_action body joints (SDK order): expected 29, got 28"),
            std::string::npos);
  EXPECT_NE(wbwam::test::error_of([&] {
              wbwam::g1::body_sdk_from_action(Eigen::VectorXd(10), back);
            }).find("expected a row of >= 29 dims, got 10"),
            std::string::npos);
}

}  // namespace
