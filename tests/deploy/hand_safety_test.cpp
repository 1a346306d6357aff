// SPDX-License-Identifier: BSD-3-Clause
// Hand references: Wuji URDF limits and ±0.06 rad per 20 Hz frame (flow-matching.md §b.4 / §b.10).
#include <cmath>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wbwam/deploy/hand_safety.hpp"

namespace {

using namespace wbwam::deploy;
using V20 = Eigen::Matrix<double, 20, 1>;

TEST(HandSafety, LimitsAreTheUrdfs) {
  // left_finger1_joint1: lower 0.0475, upper 1.6033 (data/robots/wuji_hand/left.urdf, robots/wuji_hand_left.hpp).
  EXPECT_DOUBLE_EQ(wuji_left_limits.lower[0], 0.0475);
  EXPECT_DOUBLE_EQ(wuji_left_limits.upper[0], 1.6033);
  EXPECT_DOUBLE_EQ(wuji_left_limits.lower[1], -0.1387);
  EXPECT_DOUBLE_EQ(wuji_left_limits.upper[1], 0.9324);
  for (std::size_t j = 0; j < hand_dof; ++j) EXPECT_LT(wuji_right_limits.lower[j], wuji_right_limits.upper[j]);
}

TEST(HandSafety, RateLimitRelativeToTheLastPublished) {
  const hand_limits& L = wuji_left_limits;
  V20 last, ref, out;
  for (int j = 0; j < 20; ++j) last(j) = 0.5 * (L.lower[std::size_t(j)] + L.upper[std::size_t(j)]);
  ref = last;
  ref(0) += 0.05;   // within the step: passed through
  ref(1) += 0.5;    // cut to +0.06
  ref(2) -= 0.061;  // cut to −0.06
  const hand_limit_report r = limit_hand_qpos(L, ref, last, out);
  EXPECT_TRUE(r.finite);
  EXPECT_EQ(r.rate_limited, 2);
  EXPECT_EQ(r.position_clamped, 0);
  EXPECT_NEAR(out(0), last(0) + 0.05, 1e-15);
  EXPECT_NEAR(out(1), last(1) + 0.06, 1e-15);
  EXPECT_NEAR(out(2), last(2) - 0.06, 1e-15);
  for (int j = 3; j < 20; ++j) EXPECT_EQ(out(j), last(j));
}

TEST(HandSafety, PositionClampedToTheUrdfLimits) {
  const hand_limits& L = wuji_left_limits;
  V20 last, ref, out;
  for (int j = 0; j < 20; ++j) last(j) = L.upper[std::size_t(j)] - 0.01;  // near the upper limit
  ref = last.array() + 0.05;  // 0.04 past the limit: the limit wins over the 0.06 step
  const hand_limit_report r = limit_hand_qpos(L, ref, last, out);
  EXPECT_EQ(r.position_clamped, 20);
  EXPECT_EQ(r.rate_limited, 0);
  for (int j = 0; j < 20; ++j) EXPECT_DOUBLE_EQ(out(j), L.upper[std::size_t(j)]);
  // A measured first frame outside the limits still yields a command inside them.
  last(0) = L.lower[0] - 0.5;
  ref(0) = L.lower[0] - 1.0;
  limit_hand_qpos(L, ref, last, out);
  EXPECT_DOUBLE_EQ(out(0), L.lower[0]);
}

TEST(HandSafety, NonFiniteHoldsTheLastCommand) {
  V20 last = V20::Constant(0.3), ref = V20::Constant(0.31), out;
  ref(7) = NAN;
  const hand_limit_report r = limit_hand_qpos(wuji_right_limits, ref, last, out);
  EXPECT_FALSE(r.finite);
  EXPECT_EQ(out, last);
}

TEST(HandSafety, FilterConvergesAtTheRateLimitAndNeverAllocates) {
  using F = hand_command_filter<double>;
  F::vector measured = F::vector::Zero();
  for (int j = 0; j < 20; ++j) {
    measured(j) = 0.5 * (wuji_left_limits.lower[std::size_t(j)] + wuji_left_limits.upper[std::size_t(j)]);
    measured(20 + j) = 0.5 * (wuji_right_limits.lower[std::size_t(j)] + wuji_right_limits.upper[std::size_t(j)]);
  }
  F filter(measured);
  F::vector target = measured;
  target(3) += 0.3;  // 5 frames at 0.06
  int frames = 0;
  const long n = wbwam::test::allocations_during([&] {
    while (std::abs(filter.last_published()(3) - target(3)) > 1e-12 && frames < 100) {
      filter.publish(target);
      ++frames;
    }
  });
  EXPECT_EQ(frames, 5);
  EXPECT_EQ(n, 0);
  F::vector bad = target;
  bad(25) = INFINITY;
  const F::vector before = filter.last_published();
  EXPECT_FALSE(filter.publish(bad).finite);
  EXPECT_EQ(filter.last_published().tail<20>(), before.tail<20>());
}

}  // namespace
