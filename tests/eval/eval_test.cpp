// SPDX-License-Identifier: BSD-3-Clause
// The evaluator on the compile-time G1 (the one translation unit of tests/eval with the FK):
// a perfect predictor scores 0; a known joint offset gives a known RMSE; a rotation of one elbow
// moves exactly one loss link, by the chord 2·r·sin(δ/2) of its circle around the elbow axis; the
// seeded evaluation reports the fixed seed and the mean of K chunks; the baselines are exact on the
// motions they model; bad predictions are errors naming the entry and the window.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "error_of.hpp"
#include "wbwam/eval/baselines.hpp"
#include "wbwam/eval/evaluate.hpp"
#include "wbwam/layout/g1_action.hpp"

namespace {

using namespace wbwam;
using namespace wbwam::eval;
using test::error_of;
using robot = robots::g1_29dof_rev_1_0<double>;

constexpr index_t body = index_t(g1_wuji_layout::offset<"body">);

int isaaclab_index(std::string_view joint) {
  for (std::size_t i = 0; i < g1::body_dof; ++i)
    if (g1::isaaclab_joint_names[i] == joint) return int(i);
  return -1;
}

// A pose with every body joint moved from the default by a small, distinct delta.
Eigen::RowVectorXd pose_row(double scale) {
  Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(row_dim);
  for (index_t i = 0; i < 29; ++i) r(body + i) = scale * std::sin(0.7 * double(i) + 0.3);
  r(29) = 0.02;  // root roll
  return r;
}

// Rows x_t = a + t·v (a linear ramp; v = 0 is a constant motion), window at row k.
demo_window window_at(const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& v, int k) {
  demo_window w;
  w.previous = a + double(k - 1) * v;
  w.state = a + double(k) * v;
  w.future.resize(32, row_dim);
  for (index_t j = 0; j < 32; ++j) w.future.row(j) = a + double(k + 1 + j) * v;
  w.text = "task";
  return w;
}

std::vector<demo_window> ramp_windows(double speed) {
  std::vector<demo_window> ws;
  for (int k = 0; k < 5; ++k) ws.push_back(window_at(pose_row(0.2 + 0.05 * k), speed * pose_row(0.01), 3 * k));
  return ws;
}

struct replay {  // the recording itself (the evaluator hands the window index to the predictor)
  const std::vector<demo_window>* windows;
  Eigen::MatrixXd operator()(const observation& o) const { return (*windows)[o.window].future; }
};

TEST(Evaluator, PerfectPredictionScoresZeroAndAllSucceed) {
  const auto ws = ramp_windows(1.0);
  evaluator<> ev;
  const policy_metrics m = ev.evaluate(ws, replay{&ws}, "replay");
  EXPECT_EQ(m.windows, 5);
  EXPECT_EQ(m.executed_steps, 20);
  EXPECT_EQ(m.joint_rmse_rad, 0.0);
  EXPECT_EQ(m.link_error_mm, 0.0);
  EXPECT_EQ(m.success_rate, 1.0);
  EXPECT_EQ(m.kind, "baseline");
  EXPECT_EQ(ev.make_table("x").fk_model, "g1_29dof_rev_1_0");
}

TEST(Evaluator, KnownJointOffsetGivesKnownRmse) {
  const auto ws = ramp_windows(1.0);
  evaluator<> ev;
  const double delta = 0.03;
  const policy_metrics all = ev.evaluate(
      ws, [&](const observation& o) { return Eigen::MatrixXd(ws[o.window].future.array() + delta); }, "offset");
  EXPECT_NEAR(all.joint_rmse_rad, delta, 1e-12);
  EXPECT_NEAR(all.first_step_joint_rmse_rad, delta, 1e-12);
  EXPECT_GT(all.link_error_mm, 1.0);
  // The last wrist joint: its own link's origin lies on its axis, and no other loss link is below it.
  const int wrist = isaaclab_index("left_wrist_yaw_joint");
  const policy_metrics w = ev.evaluate(
      ws,
      [&](const observation& o) {
        Eigen::MatrixXd c = ws[o.window].future;
        c.col(body + wrist).array() += 0.4;
        return c;
      },
      "wrist");
  EXPECT_NEAR(w.joint_rmse_rad, 0.4 / std::sqrt(29.0), 1e-12);
  EXPECT_LT(w.link_error_mm, 1e-9);
  EXPECT_EQ(w.success_rate, 1.0);
}

TEST(Evaluator, ElbowRotationMovesTheWristByTheChord) {
  const auto ws = ramp_windows(0.0);  // constant motions
  evaluator<> ev;
  const robot g1{};
  const int elbow = isaaclab_index("left_elbow_joint");
  const double delta = 0.3;
  // Independent geometry: the wrist-yaw link turns on a circle around the elbow axis (origin o and
  // direction a of the elbow link frame in the pelvis frame), so it moves by 2·r·sin(δ/2), r its
  // distance from the axis; the other 12 links do not move (the elbow link's origin is on the axis).
  double expected_sum_mm = 0, expected_max_mm = 0;
  for (const demo_window& w : ws) {
    const link_positions p = ev.links_of(w.state);
    robot::data_type d(g1);
    Eigen::Matrix<double, 29, 1> q_sdk;
    g1::body_sdk_from_action(w.state, q_sdk);
    forward_kinematics(g1, d, q_sdk);
    const auto& x_elbow = frame_pose(g1, d, g1.frame_id("left_elbow_link"));
    const Eigen::Vector3d a = (x_elbow.R * g1.joint_axis(robot::joint_index("left_elbow_joint"))).normalized();
    const Eigen::Vector3d rel = p.col(2) - x_elbow.p;  // link 2 = left_wrist_yaw_link
    const double r = (rel - rel.dot(a) * a).norm();
    const double chord_mm = 1000.0 * 2.0 * r * std::sin(delta / 2);
    expected_sum_mm += 20 * chord_mm;
    expected_max_mm = std::max(expected_max_mm, chord_mm);
    EXPECT_LT((p.col(1) - x_elbow.p).norm(), 1e-12);  // link 1 = left_elbow_link: on the axis
  }
  const policy_metrics m = ev.evaluate(
      ws,
      [&](const observation& o) {
        Eigen::MatrixXd c = ws[o.window].future;
        c.col(body + elbow).array() += delta;
        return c;
      },
      "elbow");
  EXPECT_NEAR(m.link_error_mm, expected_sum_mm / (5.0 * 20 * 13), 1e-8);
  EXPECT_NEAR(m.max_link_error_mm, expected_max_mm, 1e-8);
  EXPECT_NEAR(m.joint_rmse_rad, delta / std::sqrt(29.0), 1e-12);
  EXPECT_GT(expected_max_mm, 50.0);  // a 0.3 rad elbow error moves the hand by more than 5 cm
  EXPECT_EQ(m.success_rate, 0.0);
}

TEST(Evaluator, SeededPolicyReportsTheFixedSeedAndTheMeanOfKChunks) {
  const auto ws = ramp_windows(1.0);
  evaluation_options opt;
  opt.samples = 4;
  evaluator<> ev(opt);
  const double delta = 0.02;
  std::vector<std::uint64_t> seeds;
  // Even seeds err by +δ on every joint, odd seeds by −δ: seed 42 alone has RMSE δ; the mean of
  // seeds 42..45 is exact; each seed alone has RMSE δ.
  const auto s = ev.evaluate_sampled(
      ws,
      [&](const observation& o, std::uint64_t seed) {
        seeds.push_back(seed);
        return Eigen::MatrixXd(ws[o.window].future.array() + (seed % 2 == 0 ? delta : -delta));
      },
      "policy");
  ASSERT_EQ(seeds.size(), 20u);
  EXPECT_EQ(seeds[0], 42u);
  EXPECT_EQ(seeds[3], 45u);
  EXPECT_EQ(seeds[4], 42u);
  EXPECT_NEAR(s.single.joint_rmse_rad, delta, 1e-12);
  EXPECT_EQ(s.single.sampling, "seed 42");
  EXPECT_LT(s.chunk_mean.joint_rmse_rad, 1e-12);
  EXPECT_LT(s.chunk_mean.link_error_mm, 1e-8);
  EXPECT_EQ(s.chunk_mean.sampling, "mean of 4 chunks (seeds 42..45)");
  EXPECT_EQ(s.chunk_mean.success_rate, 1.0);
  EXPECT_NEAR(s.seed_mean.joint_rmse_rad, delta, 1e-12);
  EXPECT_EQ(s.seed_mean.sampling, "mean over 4 seeds (42..45)");
  EXPECT_EQ(s.single.kind, "policy");
}

TEST(Evaluator, BaselinesAreExactOnTheirMotions) {
  evaluator<> ev;
  const auto constant = ramp_windows(0.0);
  EXPECT_EQ(ev.evaluate(constant, hold_pose{}, "hold").link_error_mm, 0.0);
  const auto ramp = ramp_windows(1.0);
  const policy_metrics hold = ev.evaluate(ramp, hold_pose{}, "hold");
  const policy_metrics cv = ev.evaluate(ramp, constant_velocity{}, "constant velocity");
  EXPECT_GT(hold.joint_rmse_rad, 1e-3);
  // holding on a ramp of per-step velocity v errs by (j+1)·v at executed step j
  const Eigen::RowVectorXd v = pose_row(0.01).segment(body, 29);
  const double v_rms = std::sqrt(v.squaredNorm() / 29.0);
  ASSERT_EQ(hold.step_joint_rmse_rad.size(), 20u);
  for (std::size_t j = 0; j < 20; ++j) EXPECT_NEAR(hold.step_joint_rmse_rad[j], double(j + 1) * v_rms, 1e-12);
  EXPECT_NEAR(hold.first_step_joint_rmse_rad, v_rms, 1e-12);
  EXPECT_EQ(hold.step_link_error_mm[0] < hold.step_link_error_mm[19], true);
  EXPECT_LT(cv.joint_rmse_rad, 1e-12);
  EXPECT_LT(cv.link_error_mm, 1e-8);
  const nearest_neighbour nn(ramp);
  const policy_metrics n = ev.evaluate(ramp, nn, "nearest neighbour");
  EXPECT_LT(n.joint_rmse_rad, 1e-12);
  EXPECT_EQ(n.success_rate, 1.0);
}

TEST(Evaluator, BadInputIsAnError) {
  const auto ws = ramp_windows(1.0);
  evaluator<> ev;
  EXPECT_NE(error_of([&] {
              (void)ev.evaluate(ws, [&](const observation& o) { return Eigen::MatrixXd(ws[o.window].future.topRows(31)); },
                                "short");
            }).find("evaluate 'short': window 0: expected a [32, 96] chunk, got [31, 96]"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              (void)ev.evaluate(
                  ws,
                  [&](const observation& o) {
                    Eigen::MatrixXd c = ws[o.window].future;
                    if (o.window == 3) c(5, 5) = std::nan("");
                    return c;
                  },
                  "nan");
            }).find("evaluate 'nan': window 3: the predicted chunk has NaN or inf"),
            std::string::npos);
  std::vector<demo_window> short_windows = ws;
  short_windows[2].future.conservativeResize(10, row_dim);
  EXPECT_NE(error_of([&] { (void)ev.evaluate(short_windows, hold_pose{}, "hold"); })
                .find("held-out window 2: expected at least 20 future rows, got 10"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)ev.evaluate(std::span<const demo_window>{}, hold_pose{}, "hold"); })
                .find("at least one held-out window"),
            std::string::npos);
  evaluation_options bad;
  bad.executed_steps = 40;
  EXPECT_NE(error_of([&] { evaluator<> e(bad); }).find("horizon >= executed_steps"), std::string::npos);
  bad = {};
  bad.samples = 0;
  EXPECT_NE(error_of([&] { evaluator<> e(bad); }).find("samples (K) >= 1"), std::string::npos);
}

}  // namespace
