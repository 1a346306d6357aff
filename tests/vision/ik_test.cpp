// SPDX-License-Identifier: BSD-3-Clause
// kinematics/inverse_kinematics.hpp: the minimum-jerk profile against the quintic solved here from
// its six boundary conditions, and damped least-squares IK on the G1 (reaching a target the arm can
// reach, staying within the joint limits when it cannot, the inactive joints untouched).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "wbwam/core/random.hpp"
#include "wbwam/kinematics/inverse_kinematics.hpp"
#include "wbwam/layout/joint_order.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using namespace wbwam;
using G1 = robots::g1<double>;
using Q = Eigen::Matrix<double, 29, 1>;

Q default_q() {
  Q q;
  for (int j = 0; j < 29; ++j) q(j) = g1::default_pose_sdk[std::size_t(j)];
  return q;
}

TEST(MinimumJerk, MatchesTheQuinticOfItsBoundaryConditions) {
  // s(τ) = Σ c_i τ^i with s(0) = 0, s(1) = 1, s'(0) = s'(1) = s''(0) = s''(1) = 0 (Flash & Hogan 1985).
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
  for (int i = 0; i < 6; ++i) {
    A(0, i) = i == 0 ? 1 : 0;                    // s(0)
    A(1, i) = 1;                                 // s(1)
    A(2, i) = i == 1 ? 1 : 0;                    // s'(0)
    A(3, i) = i;                                 // s'(1)
    A(4, i) = i == 2 ? 2 : 0;                    // s''(0)
    A(5, i) = i * (i - 1);                       // s''(1)
  }
  b(1) = 1;
  const Eigen::Matrix<double, 6, 1> c = A.fullPivLu().solve(b);
  for (double tau = 0; tau <= 1.0 + 1e-12; tau += 0.05) {
    double s = 0, ds = 0, dds = 0;
    for (int i = 0; i < 6; ++i) {
      s += c(i) * std::pow(tau, i);
      if (i >= 1) ds += i * c(i) * std::pow(tau, i - 1);
      if (i >= 2) dds += i * (i - 1) * c(i) * std::pow(tau, i - 2);
    }
    const auto m = minimum_jerk(tau);
    EXPECT_NEAR(m.s, s, 1e-12) << tau;
    if (tau > 1e-9 && tau < 1 - 1e-9) {
      EXPECT_NEAR(m.ds, ds, 1e-10) << tau;
      EXPECT_NEAR(m.dds, dds, 1e-9) << tau;
    }
  }
  EXPECT_EQ(minimum_jerk(-0.5).s, 0.0);
  EXPECT_EQ(minimum_jerk(1.5).s, 1.0);
  EXPECT_DOUBLE_EQ(minimum_jerk(0.5).s, 0.5);
  EXPECT_DOUBLE_EQ(minimum_jerk(0.5).ds, 1.875);  // peak speed 15/8 of the mean
  const Eigen::Vector3d p = minimum_jerk_point({0, 0, 0}, {1, 2, 3}, 0.5);
  EXPECT_TRUE(p.isApprox(Eigen::Vector3d(0.5, 1.0, 1.5)));
  EXPECT_THROW(minimum_jerk(std::nan("")), wbwam::error);
}

TEST(DlsIk, ReachesAReachableTargetWithinLimits) {
  const G1 model{};
  G1::data_type data(model);
  const int hand = model.frame_id("left_rubber_hand");
  std::array<std::uint8_t, 29> active{};
  for (int j = 12; j <= 21; ++j) active[std::size_t(j)] = 1;  // waist + left arm
  pcg32 g(42);
  for (int trial = 0; trial < 10; ++trial) {
    // A target the arm can reach: FK of a random in-limit posture near the default one.
    Q qt = default_q();
    for (int j = 15; j <= 21; ++j) qt(j) = std::clamp(qt(j) + uniform(g, -0.5, 0.5), model.lower(j), model.upper(j));
    forward_kinematics(model, data, qt);
    const Eigen::Vector3d target = frame_pose(model, data, hand).p;
    Q q = default_q();
    const Q start = q;
    const auto r = dls_position_ik(model, data, hand, target, q, {0.05, 300, 1e-4, 0.1}, active);
    EXPECT_TRUE(r.converged) << "trial " << trial << " error " << r.error;
    EXPECT_LE(r.error, 1e-4);
    forward_kinematics(model, data, q);
    EXPECT_LE((frame_pose(model, data, hand).p - target).norm(), 1e-4);
    for (int j = 0; j < 29; ++j) {
      EXPECT_GE(q(j), model.lower(j));
      EXPECT_LE(q(j), model.upper(j));
      if (!active[std::size_t(j)]) {
        EXPECT_EQ(q(j), start(j)) << "inactive joint " << j << " moved";
      }
    }
  }
}

TEST(DlsIk, AnUnreachableTargetStopsAtTheLimitsNotPastThem) {
  const G1 model{};
  G1::data_type data(model);
  const int hand = model.frame_id("right_rubber_hand");
  Q q = default_q();
  // 3 m behind and below: the arm stretches towards it and some joints end on their limits.
  const auto r = dls_position_ik(model, data, hand, Eigen::Vector3d(-3.0, -1.0, -2.0), q, {0.05, 200, 1e-4, 0.1});
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 200);
  EXPECT_GT(r.error, 1.5);
  int at_limit = 0;
  for (int j = 0; j < 29; ++j) {
    EXPECT_GE(q(j), model.lower(j)) << j;
    EXPECT_LE(q(j), model.upper(j)) << j;
    at_limit += (q(j) == model.lower(j) || q(j) == model.upper(j)) ? 1 : 0;
  }
  EXPECT_GT(at_limit, 0);
}

TEST(DlsIk, BadInputIsRefused) {
  const G1 model{};
  G1::data_type data(model);
  Q q = default_q();
  EXPECT_THROW(dls_position_ik(model, data, -1, Eigen::Vector3d::Zero(), q), wbwam::error);
  EXPECT_THROW(dls_position_ik(model, data, 0, Eigen::Vector3d(std::nan(""), 0, 0), q), wbwam::error);
  Q out = q;
  out(3) = model.upper(3) + 0.1;
  try {
    dls_position_ik(model, data, 0, Eigen::Vector3d::Zero(), out);
    ADD_FAILURE();
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("left_knee_joint"), std::string::npos) << e.what();
  }
  const std::array<std::uint8_t, 3> few{1, 1, 1};
  EXPECT_THROW(dls_position_ik(model, data, 0, Eigen::Vector3d::Zero(), q, {}, few), wbwam::error);
  EXPECT_THROW(dls_position_ik(model, data, 0, Eigen::Vector3d::Zero(), q, {0.05, 0, 1e-4, 0.1}), wbwam::error);
}

}  // namespace
