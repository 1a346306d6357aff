// SPDX-License-Identifier: BSD-3-Clause
// The SIMD batch path: the polynomial sin/cos against std::sin/std::cos, and batched FK (the same
// templates on simd<W>) against the scalar double FK, including a batch size that is not a
// multiple of the lane count.
#include <gtest/gtest.h>

#include "kinematics_test_support.hpp"
#include "wbwam/kinematics/batch.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

TEST(KinematicsBatch, SimdSinCosMatchesTheStandardLibrary) {
  wbwam::pcg32 g(51);
  double worst = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    wbwam::simd<4> x(0.0), s, c;
    // Inputs as one rounded product each: `lo + (hi − lo)·u` may be contracted to an FMA in one
    // evaluation and not in another (GCC, -march=native), which hands libm a value 1–2 ulp away.
    for (std::size_t i = 0; i < 4; ++i) x.set(i, (wbwam::uniform01(g) - 0.5) * (i == 0 ? 2.0 : 200.0));
    wbwam::sin_cos(x, s, c);
    for (std::size_t i = 0; i < 4; ++i) {
      worst = std::max(worst, std::abs(s[i] - std::sin(x[i])));
      worst = std::max(worst, std::abs(c[i] - std::cos(x[i])));
    }
  }
  EXPECT_LT(worst, 4e-16);
  // Exact quadrant boundaries and zero.
  wbwam::simd<2> x(0.0), s, c;
  x.set(0, 0.0);
  x.set(1, -3.14159265358979323846);
  wbwam::sin_cos(x, s, c);
  EXPECT_EQ(s[0], 0.0);
  EXPECT_EQ(c[0], 1.0);
  EXPECT_NEAR(s[1], std::sin(-3.14159265358979323846), 1e-16);
  EXPECT_NEAR(c[1], -1.0, 1e-16);
}

template <std::size_t W>
void batched_equals_scalar(int B) {
  using frames = wbwam::robots::g1_fk_loss_frames;
  wbwam::batch_kinematics<wbwam::robots::g1_spec, W> batch;
  const wbwam::robots::g1<double> model;
  decltype(model)::data_type data(model);
  wbwam::pcg32 g(52, W);
  Eigen::MatrixXd Q(29, B);
  for (int b = 0; b < B; ++b) Q.col(b) = kin_test::random_configuration(model, g);
  Eigen::MatrixXd out(12 * int(frames::size), B);
  batch.forward_kinematics(Q, frames{}, out);
  double worst = 0;
  for (int b = 0; b < B; ++b) {
    const Eigen::Matrix<double, 29, 1> q = Q.col(b);
    wbwam::forward_kinematics(model, data, q, frames{});
    for (std::size_t k = 0; k < frames::size; ++k) {
      const auto& X = data.X_root_frame[std::size_t(frames::ids[k])];
      for (int r = 0; r < 3; ++r) {
        worst = std::max(worst, std::abs(out(12 * int(k) + r, b) - X.p(r)));
        for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(out(12 * int(k) + 3 + 3 * c + r, b) - X.R(r, c)));
      }
    }
  }
  EXPECT_LT(worst, 1e-14) << "W = " << W << ", B = " << B;
}

TEST(KinematicsBatch, BatchedEqualsScalar) {
  batched_equals_scalar<2>(37);
  batched_equals_scalar<4>(512);
  batched_equals_scalar<4>(13);
  batched_equals_scalar<8>(61);
}

TEST(KinematicsBatch, SameTemplatesOnSimdScalars) {
  // The generic entry point accepts the simd scalar directly: lane i is configuration i.
  const wbwam::robots::g1<wbwam::simd<4>> model;
  decltype(model)::data_type data(model);
  Eigen::Matrix<wbwam::simd<4>, 29, 1> q = Eigen::Matrix<wbwam::simd<4>, 29, 1>::Constant(wbwam::simd<4>(0.0));
  for (int j = 0; j < 29; ++j)
    for (std::size_t i = 0; i < 4; ++i) q(j).set(i, 0.1 * double(i));
  wbwam::forward_kinematics(model, data, q);
  const wbwam::robots::g1<double> md;
  decltype(md)::data_type dd(md);
  wbwam::forward_kinematics(md, dd, Eigen::Matrix<double, 29, 1>::Constant(0.1));
  const int torso = md.frame_id("torso_link");
  for (int r = 0; r < 3; ++r) EXPECT_NEAR(data.X_root_frame[std::size_t(torso)].p(r)[1], dd.X_root_frame[std::size_t(torso)].p(r), 1e-15);
  // robot-models.md §9, rev_1_0 q = 0.1: torso_link at (-0.003944, -0.000396, 0.044000).
  EXPECT_NEAR(data.X_root_frame[std::size_t(torso)].p(0)[1], -0.003944, 1.5e-6);
  EXPECT_NEAR(data.X_root_frame[std::size_t(torso)].p(1)[1], -0.000396, 1.5e-6);
}

TEST(KinematicsBatch, BadShapesAndValues) {
  wbwam::batch_kinematics<wbwam::robots::g1_spec, 4> batch;
  using frames = wbwam::robots::g1_fk_loss_frames;
  Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(29, 8), out(12 * 13, 8);
  EXPECT_THROW(batch.forward_kinematics(Eigen::MatrixXd::Zero(28, 8), frames{}, out), wbwam::error);
  Eigen::MatrixXd small(12 * 13, 7);
  EXPECT_THROW(batch.forward_kinematics(Q, frames{}, small), wbwam::error);
  Q(3, 5) = std::nan("");
  try {
    batch.forward_kinematics(Q, frames{}, out);
    FAIL() << "expected wbwam::error";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("configuration 5, joint 'left_knee_joint'"), std::string::npos) << e.what();
  }
}

}  // namespace
