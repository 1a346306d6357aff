// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <string>

#include "wbwam/layout/joint_order.hpp"

namespace {
namespace g1 = wbwam::g1;

// The IsaacLab index column of robot-models.md §3 (SDK idx 0..28 -> IsaacLab idx), written out here
// as an independent check of the name-derived permutation.
constexpr int kIsaacLabIndexOfSdk[29] = {0, 3, 6, 9, 13, 17, 1, 4, 7, 10, 14, 18, 2, 5, 8,
                                         11, 15, 19, 21, 23, 25, 27, 12, 16, 20, 22, 24, 26, 28};

TEST(JointOrder, MatchesReferenceTable) {
  for (int k = 0; k < 29; ++k) {
    EXPECT_EQ(g1::sdk_from_isaaclab[std::size_t(k)], kIsaacLabIndexOfSdk[k]) << g1::sdk_joint_names[std::size_t(k)];
    EXPECT_EQ(g1::isaaclab_joint_names[std::size_t(kIsaacLabIndexOfSdk[k])], g1::sdk_joint_names[std::size_t(k)]);
  }
}

TEST(JointOrder, ReorderRoundTripsByName) {
  Eigen::Matrix<double, 29, 1> q_sdk, q_isaac, back;
  for (int k = 0; k < 29; ++k) q_sdk(k) = 0.01 * k + 0.5;
  g1::sdk_to_isaaclab(q_sdk, q_isaac);
  for (int i = 0; i < 29; ++i) {
    // The value at IsaacLab slot i belongs to the joint with the same name in SDK order.
    const auto name = g1::isaaclab_joint_names[std::size_t(i)];
    int k = 0;
    while (g1::sdk_joint_names[std::size_t(k)] != name) ++k;
    EXPECT_EQ(q_isaac(i), q_sdk(k)) << std::string(name);
  }
  g1::isaaclab_to_sdk(q_isaac, back);
  EXPECT_EQ(back, q_sdk);
}

TEST(JointOrder, DefaultPoseDeltaRoundTrip) {
  const Eigen::Matrix<double, 29, 1> d = g1::default_pose_isaaclab_vector<double>();
  // IsaacLab 0/1 are the hip pitches, 9/10 the knees, 13/14 the ankle pitches, 21/22 the elbows.
  EXPECT_DOUBLE_EQ(d(0), -0.312);
  EXPECT_DOUBLE_EQ(d(1), -0.312);
  EXPECT_DOUBLE_EQ(d(9), 0.669);
  EXPECT_DOUBLE_EQ(d(14), -0.363);
  EXPECT_DOUBLE_EQ(d(15), 0.2);   // left shoulder roll
  EXPECT_DOUBLE_EQ(d(16), -0.2);  // right shoulder roll
  EXPECT_DOUBLE_EQ(d(22), 0.6);
  Eigen::Matrix<double, 29, 1> delta = Eigen::Matrix<double, 29, 1>::LinSpaced(-0.3, 0.3);
  Eigen::Matrix<double, 29, 1> q, delta_back;
  g1::delta_to_absolute_isaaclab(delta, q);
  EXPECT_NEAR((q - d - delta).norm(), 0.0, 1e-15);
  g1::absolute_to_delta_isaaclab(q, delta_back);
  EXPECT_NEAR((delta_back - delta).norm(), 0.0, 1e-15);
}

TEST(JointOrder, WrongSizeIsAnError) {
  Eigen::VectorXd q(28), out(29);
  q.setZero();
  try {
    g1::sdk_to_isaaclab(q, out);
    FAIL() << "expected wbwam::error";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("expected 29, got 28"), std::string::npos) << e.what();
  }
}

}  // namespace
