// SPDX-License-Identifier: BSD-3-Clause
// The policy-against-baselines table (eval/benchmark.hpp) and the verdict (eval/verdict.hpp):
// a predictor that replays the recording scores 0 and beats every baseline; one that adds a fixed
// joint offset has the closed-form RMSE; the verdict's strict comparisons on hand-made tables.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "wbwam/eval/benchmark.hpp"
#include "wbwam/eval/verdict.hpp"

namespace {

using namespace wbwam;
using namespace wbwam::eval;

// Windows of a curved motion x_t = a + sin(0.3 t) v, so no baseline is exact.
std::vector<demo_window> curved_windows(int n, double phase) {
  std::vector<demo_window> ws;
  Eigen::RowVectorXd a = Eigen::RowVectorXd::Zero(row_dim), v = Eigen::RowVectorXd::Zero(row_dim);
  for (index_t i = 0; i < 29; ++i) {
    a(i) = 0.1 * std::cos(0.5 * double(i));
    v(i) = 0.4 * std::sin(0.9 * double(i) + 0.2);
  }
  const auto row = [&](double t) -> Eigen::RowVectorXd { return a + std::sin(0.3 * t + phase) * v; };
  for (int w = 0; w < n; ++w) {
    const int k = 1 + 5 * w;
    demo_window d;
    d.previous = row(k - 1);
    d.state = row(k);
    d.future.resize(32, row_dim);
    for (index_t j = 0; j < 32; ++j) d.future.row(j) = row(double(k + 1 + j));
    d.text = "curve";
    ws.push_back(d);
  }
  return ws;
}

TEST(Benchmark, ReplayBeatsEveryBaseline) {
  const auto held = curved_windows(6, 0.0), training = curved_windows(6, 1.3);
  evaluator<> ev;
  const auto replay = [&](const observation& o, std::uint64_t) -> Eigen::MatrixXd { return held[o.window].future; };
  const auto t = evaluate_against_baselines(ev, held, training, replay, "replay", "curve");
  ASSERT_EQ(t.entries.size(), 6u);
  EXPECT_EQ(t.entries[0].sampling, "seed 42");
  EXPECT_EQ(t.entries[3].name, "hold pose");
  EXPECT_EQ(t.entries[4].name, "constant velocity");
  EXPECT_EQ(t.entries[5].name, "nearest neighbour");
  EXPECT_EQ(t.split, "curve");
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(t.entries[std::size_t(i)].kind, "policy");
    EXPECT_NEAR(t.entries[std::size_t(i)].joint_rmse_rad, 0.0, 1e-12);  // the mean of 8 equal chunks rounds
    EXPECT_EQ(t.entries[std::size_t(i)].success_rate, 1.0);
  }
  for (int i = 3; i < 6; ++i) {
    EXPECT_EQ(t.entries[std::size_t(i)].kind, "baseline");
    EXPECT_GT(t.entries[std::size_t(i)].joint_rmse_rad, 1e-3);
    EXPECT_EQ(t.entries[std::size_t(i)].windows, 6);
  }
  const verdict v = compare_with_baselines(t, 0);
  EXPECT_TRUE(v.beats_all);
  EXPECT_EQ(v.against.size(), 3u);
  EXPECT_EQ(describe(v), "beats all 3 baselines on joint RMSE, FK link error and success rate");
  // A constant offset of 0.05 rad on every body joint: RMSE exactly 0.05.
  const auto offset = [&](const observation& o, std::uint64_t) -> Eigen::MatrixXd {
    Eigen::MatrixXd c = held[o.window].future;
    c.leftCols(29).array() += 0.05;
    return c;
  };
  const auto u = evaluate_against_baselines(ev, held, training, offset, "offset", "curve");
  EXPECT_NEAR(u.entries[0].joint_rmse_rad, 0.05, 1e-12);
}

policy_metrics entry(std::string name, std::string kind, double rmse, double mm, double success) {
  policy_metrics m;
  m.name = std::move(name);
  m.kind = std::move(kind);
  m.windows = 10;
  m.joint_rmse_rad = rmse;
  m.link_error_mm = mm;
  m.success_rate = success;
  return m;
}

TEST(Verdict, StrictOnEveryMetric) {
  evaluation_table t;
  t.entries = {entry("p", "policy", 0.10, 20, 0.5), entry("hold", "baseline", 0.20, 30, 0.4),
               entry("nn", "baseline", 0.10, 25, 0.6)};
  const verdict v = compare_with_baselines(t, 0);
  EXPECT_FALSE(v.beats_all);
  ASSERT_EQ(v.against.size(), 2u);
  EXPECT_TRUE(v.against[0].joint_rmse && v.against[0].link_error && v.against[0].success_rate);
  EXPECT_FALSE(v.against[1].joint_rmse);  // a tie is not a win
  EXPECT_TRUE(v.against[1].link_error);
  EXPECT_FALSE(v.against[1].success_rate);
  EXPECT_EQ(describe(v), "does not beat every baseline: nn: not on joint RMSE, success rate");
  t.entries[2] = entry("nn", "baseline", 0.11, 25, 0.4);
  EXPECT_TRUE(compare_with_baselines(t, 0).beats_all);
  EXPECT_THROW(compare_with_baselines(t, 3), wbwam::error);
  t.entries.resize(1);
  EXPECT_THROW(compare_with_baselines(t, 0), wbwam::error);
}

}  // namespace
