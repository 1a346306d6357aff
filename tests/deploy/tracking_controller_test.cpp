// SPDX-License-Identifier: BSD-3-Clause
// The PD reference tracker: the window's frame 0 in SDK order, Unitree's example gains.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wbwam/deploy/tracking_controller.hpp"
#include "wbwam/layout/g1_action.hpp"

namespace {

using namespace wbwam::deploy;
namespace g1 = wbwam::g1;

struct not_a_tracker {
  void update(int) {}
};
static_assert(!TrackingController<not_a_tracker, double>);

TEST(TrackingController, PdTrackerFollowsFrameZeroInSdkOrder) {
  Eigen::Matrix<double, chunk_horizon, 96, Eigen::RowMajor> chunk;
  chunk.setZero();
  for (int t = 0; t < chunk_horizon; ++t)
    for (int i = 0; i < 29; ++i) chunk(t, i) = 0.001 * (i + 1) * (t + 1);
  motion_chunk<double> m;
  chunk_to_motion(chunk, g1::default_pose_sdk_vector<double>(), m);
  motion_window<double> w;
  motion_window_of(m, 3, w);
  joint_pd_tracker<double> tracker;
  joint_targets<double> out;
  robot_state<double> state;
  const long n = wbwam::test::allocations_during([&] { tracker.update(w, state, out); });
  EXPECT_EQ(n, 0);
  // The absolute SDK pose of row 3, computed through the layout module's own reorder.
  Eigen::Matrix<double, 29, 1> q_sdk;
  g1::body_sdk_from_action(chunk.row(3), q_sdk);
  EXPECT_LT((out.q - q_sdk).cwiseAbs().maxCoeff(), 1e-15);
  // dq of row 3 = (row3 − row2)/0.05 = 0.001·(i+1)/0.05 for IsaacLab joint i.
  for (int k = 0; k < 29; ++k) EXPECT_NEAR(out.dq(k), 0.02 * (g1::sdk_from_isaaclab[std::size_t(k)] + 1), 1e-12);
  EXPECT_EQ(out.kp(3), 100.0);  // left knee
  EXPECT_EQ(out.kd(3), 2.0);
  EXPECT_EQ(out.kp(12), 60.0);  // waist yaw
  EXPECT_EQ(out.kp(28), 40.0);
  EXPECT_TRUE((out.tau.array() == 0).all());
}

TEST(TrackingController, GainsMustBeFiniteAndNonNegative) {
  body_vector<double> kp = body_vector<double>::Constant(10), kd = body_vector<double>::Constant(1);
  kd(4) = -1;
  EXPECT_THROW(joint_pd_tracker<double>(kp, kd), wbwam::error);
  kd(4) = 1;
  kp(0) = NAN;
  EXPECT_THROW(joint_pd_tracker<double>(kp, kd), wbwam::error);
}

}  // namespace
