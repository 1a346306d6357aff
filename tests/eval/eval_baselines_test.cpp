// SPDX-License-Identifier: BSD-3-Clause
// The evaluation without kinematics: the metric accumulator on hand-computed cases (a known joint
// offset, a pure translation of the links, the success threshold), each baseline on a synthetic
// motion where it is exact, and evaluation.json written, read back and rejected when malformed.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "error_of.hpp"
#include "wbwam/eval/baselines.hpp"
#include "wbwam/eval/evaluation_json.hpp"
#include "wbwam/eval/metrics.hpp"

namespace {

using namespace wbwam;
using namespace wbwam::eval;
using test::error_of;

Eigen::RowVectorXd row_of(double base, double slope_scale = 1.0) {
  Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(row_dim);
  for (index_t d = 0; d < 72; ++d) r(d) = slope_scale * (base + 0.01 * double(d));
  return r;
}

// A window at row k of the motion x_t = a + t v (per dim), horizon H.
demo_window ramp_window(const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& v, int k, index_t h, std::string text) {
  demo_window w;
  w.previous = a + double(k - 1) * v;
  w.state = a + double(k) * v;
  w.future.resize(h, row_dim);
  for (index_t j = 0; j < h; ++j) w.future.row(j) = a + double(k + 1 + j) * v;
  w.text = std::move(text);
  return w;
}

observation observe(const demo_window& w, std::size_t i = 0) { return {w.previous, w.state, w.text, i}; }

TEST(EvalMetrics, KnownJointOffsetGivesKnownRmse) {
  // delta on one of the 29 joints at every step: RMSE = delta / sqrt(29); on all joints: delta.
  metrics_accumulator one(4, 50.0), all(4, 50.0);
  const link_positions p = link_positions::Random();
  for (int window = 0; window < 3; ++window) {
    for (index_t j = 0; j < 4; ++j) {
      body_joints q = body_joints::Random();
      body_joints q1 = q, qa = q;
      q1(7) += 0.2;
      qa.array() += 0.05;
      one.add_step(j, q1, q, p, p);
      all.add_step(j, qa, q, p, p);
    }
    one.end_window();
    all.end_window();
  }
  const policy_metrics m1 = one.result("one", "baseline", "deterministic");
  const policy_metrics ma = all.result("all", "baseline", "deterministic");
  EXPECT_NEAR(m1.joint_rmse_rad, 0.2 / std::sqrt(29.0), 1e-12);
  EXPECT_NEAR(m1.first_step_joint_rmse_rad, 0.2 / std::sqrt(29.0), 1e-12);
  EXPECT_NEAR(ma.joint_rmse_rad, 0.05, 1e-12);
  ASSERT_EQ(m1.step_joint_rmse_rad.size(), 4u);
  for (double r : m1.step_joint_rmse_rad) EXPECT_NEAR(r, 0.2 / std::sqrt(29.0), 1e-12);
  EXPECT_EQ(m1.link_error_mm, 0.0);
  EXPECT_EQ(m1.windows, 3);
  EXPECT_EQ(m1.success_rate, 1.0);
}

TEST(EvalMetrics, PureTranslationGivesKnownLinkErrorAndThreshold) {
  // Every link shifted by t = (3, 4, 12) mm → ‖t‖ = 13 mm for every link and step. Window 2 is
  // shifted by 40 mm on one link at one step only: within 50 mm; window 3 by 50.5 mm: a failure.
  metrics_accumulator acc(5, 50.0);
  const body_joints q = body_joints::Zero();
  const link_positions p = link_positions::Random();
  const Eigen::Vector3d t(0.003, 0.004, 0.012);
  for (int window = 0; window < 3; ++window) {
    for (index_t j = 0; j < 5; ++j) {
      link_positions p_hat = p.colwise() + t;
      if (window == 1 && j == 3) p_hat.col(12) = p.col(12) + Eigen::Vector3d(0.040, 0, 0);
      if (window == 2 && j == 4) p_hat.col(0) = p.col(0) + Eigen::Vector3d(0, 0, -0.0505);
      acc.add_step(j, q, q, p_hat, p);
    }
    acc.end_window();
  }
  const policy_metrics m = acc.result("shift", "baseline", "deterministic");
  const double n = 3 * 5 * 13;
  EXPECT_NEAR(m.link_error_mm, (13.0 * (n - 2) + 40.0 + 50.5) / n, 1e-9);
  EXPECT_NEAR(m.link_rms_error_mm, std::sqrt((169.0 * (n - 2) + 1600.0 + 50.5 * 50.5) / n), 1e-9);
  EXPECT_NEAR(m.max_link_error_mm, 50.5, 1e-9);
  ASSERT_EQ(m.step_link_error_mm.size(), 5u);
  EXPECT_NEAR(m.step_link_error_mm[0], 13.0, 1e-9);
  EXPECT_NEAR(m.step_link_error_mm[3], (13.0 * (3 * 13 - 1) + 40.0) / (3 * 13), 1e-9);
  EXPECT_NEAR(m.step_link_error_mm[4], (13.0 * (3 * 13 - 1) + 50.5) / (3 * 13), 1e-9);
  EXPECT_EQ(m.successes, 2);
  EXPECT_NEAR(m.success_rate, 2.0 / 3.0, 1e-15);
  EXPECT_EQ(m.joint_rmse_rad, 0.0);
}

TEST(EvalMetrics, BadUseIsAnError) {
  metrics_accumulator acc(2, 50.0);
  const body_joints q = body_joints::Zero();
  const link_positions p = link_positions::Zero();
  EXPECT_NE(error_of([&] { acc.add_step(1, q, q, p, p); }).find("expected step 0 of 2, got 1"), std::string::npos);
  acc.add_step(0, q, q, p, p);
  EXPECT_NE(error_of([&] { acc.end_window(); }).find("a window needs 2 steps, got 1"), std::string::npos);
  body_joints bad = q;
  bad(3) = std::nan("");
  EXPECT_NE(error_of([&] { acc.add_step(1, bad, q, p, p); }).find("non-finite joint angle"), std::string::npos);
  EXPECT_NE(error_of([&] { (void)metrics_accumulator(2, 50.0).result("x", "policy", ""); }).find("no window"),
            std::string::npos);
  EXPECT_NE(error_of([] { metrics_accumulator(0, 50.0); }).find("executed_steps >= 1"), std::string::npos);
  EXPECT_NE(error_of([] { metrics_accumulator(3, 0.0); }).find("threshold > 0"), std::string::npos);
}

TEST(EvalBaselines, HoldIsExactOnAConstantMotion) {
  const demo_window w = ramp_window(row_of(0.3), Eigen::RowVectorXd::Zero(row_dim), 5, 32, "stand");
  const Eigen::MatrixXd chunk = hold_pose{}(observe(w));
  ASSERT_EQ(chunk.rows(), 32);
  ASSERT_EQ(chunk.cols(), row_dim);
  EXPECT_EQ((chunk - w.future).cwiseAbs().maxCoeff(), 0.0);
  // and is wrong by j·v on a ramp (so the test can fail)
  const demo_window r = ramp_window(row_of(0.3), row_of(0.001, 0.1), 5, 32, "walk");
  EXPECT_GT((hold_pose{}(observe(r)) - r.future).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(EvalBaselines, ConstantVelocityIsExactOnALinearRamp) {
  const Eigen::RowVectorXd v = row_of(0.002, 0.5);
  const demo_window w = ramp_window(row_of(-0.2), v, 7, 32, "ramp");
  const Eigen::MatrixXd chunk = constant_velocity{}(observe(w));
  EXPECT_LT((chunk - w.future).cwiseAbs().maxCoeff(), 1e-12);
  // the padding dims stay 0
  EXPECT_EQ(chunk.rightCols(row_dim - 72).cwiseAbs().maxCoeff(), 0.0);
  // on a constant motion it is the hold
  const demo_window c = ramp_window(row_of(0.1), Eigen::RowVectorXd::Zero(row_dim), 0, 16, "c");
  EXPECT_EQ((constant_velocity{16}(observe(c)) - c.future).cwiseAbs().maxCoeff(), 0.0);
  // a curved motion is not extrapolated exactly
  demo_window q = w;
  for (index_t j = 0; j < 32; ++j) q.future.row(j).array() += 1e-3 * double(j * j);
  EXPECT_GT((constant_velocity{}(observe(q)) - q.future).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(EvalBaselines, NearestNeighbourIsExactOnATrainingWindow) {
  std::vector<demo_window> train;
  for (int k = 0; k < 12; ++k) train.push_back(ramp_window(row_of(0.1 * k), row_of(0.003 * (k % 3), 0.2), k, 32, k < 6 ? "wave" : "squat"));
  const nearest_neighbour rel(train);
  const nearest_neighbour abs(train, {nearest_neighbour::anchor::absolute, true, 32});
  for (std::size_t i = 0; i < train.size(); ++i) {
    EXPECT_EQ(rel.nearest(observe(train[i])), i);
    EXPECT_LT((rel(observe(train[i])) - train[i].future).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_EQ((abs(observe(train[i])) - train[i].future).cwiseAbs().maxCoeff(), 0.0);
  }
  // A query offset from window 3 by c: relative returns window 3's future + c, absolute its future.
  demo_window q = train[3];
  const Eigen::RowVectorXd c = Eigen::RowVectorXd::Constant(row_dim, 0.001);
  q.state += c;
  q.previous += c;
  EXPECT_EQ(rel.nearest(observe(q)), 3u);
  EXPECT_LT(((rel(observe(q)) - train[3].future).rowwise() - c).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ((abs(observe(q)) - train[3].future).cwiseAbs().maxCoeff(), 0.0);
  // match_text: the state of a "squat" window asked with "wave" finds a wave window instead
  demo_window asked = train[8];
  asked.text = "wave";
  EXPECT_LT(rel.nearest(observe(asked)), 6u);
  const nearest_neighbour any(train, {nearest_neighbour::anchor::relative, false, 32});
  EXPECT_EQ(any.nearest(observe(asked)), 8u);
  asked.text = "jump";
  EXPECT_NE(error_of([&] { (void)rel(observe(asked)); }).find("no training window has the instruction 'jump'"),
            std::string::npos);
}

TEST(EvalBaselines, InstructionMeanIsTheMeanRampPerInstruction) {
  // Ramps from one state a with slopes v_i: the mean future of an instruction is a + (j + 1)·mean(v_i)
  // (closed form), whatever the order of the windows; a query state b shifts it by b − a.
  const Eigen::RowVectorXd a = row_of(0.2);
  std::vector<demo_window> train;
  Eigen::RowVectorXd v_left = Eigen::RowVectorXd::Zero(row_dim), v_right = v_left;
  for (int i = 0; i < 10; ++i) {
    const Eigen::RowVectorXd v = row_of(0.01 * (i + 1), i % 2 ? -0.3 : 0.5);
    (i % 2 ? v_right : v_left) += v / 5.0;
    demo_window w = ramp_window(a, v, 0, 40, i % 2 ? "right" : "left");
    w.previous = w.state;  // windows at an episode's first row
    train.push_back(std::move(w));
  }
  const instruction_mean blind(train);
  ASSERT_EQ(blind.instructions().size(), 2u);
  EXPECT_EQ(blind.instructions()[0], "left");
  EXPECT_EQ(blind.counts()[1], 5u);
  for (const auto& [text, v] : {std::pair{"left", v_left}, std::pair{"right", v_right}}) {
    demo_window q = train[0];
    q.text = text;
    const Eigen::MatrixXd chunk = blind(observe(q));
    ASSERT_EQ(chunk.rows(), 32);
    for (index_t j = 0; j < 32; ++j)
      EXPECT_LT((chunk.row(j) - (a + double(j + 1) * v)).cwiseAbs().maxCoeff(), 1e-13) << text << " row " << j;
    const Eigen::RowVectorXd c = Eigen::RowVectorXd::Constant(row_dim, -0.02);
    q.state += c;
    q.previous += c;
    EXPECT_LT(((blind(observe(q)) - chunk).rowwise() - c).cwiseAbs().maxCoeff(), 1e-14);
  }
  // With one window per instruction it returns that window's future (exact on a training window).
  const std::vector<demo_window> one{train[0], train[1]};
  EXPECT_LT((instruction_mean(one)(observe(train[1])) - train[1].future.topRows(32)).cwiseAbs().maxCoeff(), 1e-15);
  demo_window asked = train[0];
  asked.text = "jump";
  EXPECT_NE(error_of([&] { (void)blind(observe(asked)); }).find("no training window has the instruction 'jump'"),
            std::string::npos);
  std::vector<demo_window> none;
  EXPECT_NE(error_of([&] { instruction_mean m(none); }).find("at least one training window"), std::string::npos);
  std::vector<demo_window> short_future{ramp_window(a, a, 1, 10, "x")};
  EXPECT_NE(error_of([&] { instruction_mean m(short_future); }).find("at least 32 future rows, got 10"),
            std::string::npos);
}

TEST(EvalBaselines, BadInputIsAnError) {
  std::vector<demo_window> none;
  EXPECT_NE(error_of([&] { nearest_neighbour n(none); }).find("at least one training window"), std::string::npos);
  std::vector<demo_window> short_future{ramp_window(row_of(0), row_of(0), 1, 10, "x")};
  EXPECT_NE(error_of([&] { nearest_neighbour n(short_future); }).find("at least 32 future rows, got 10"),
            std::string::npos);
  demo_window nan_window = ramp_window(row_of(0), row_of(0), 1, 32, "x");
  nan_window.future(4, 2) = std::nan("");
  std::vector<demo_window> bad{nan_window};
  EXPECT_NE(error_of([&] { nearest_neighbour n(bad); }).find("NaN or inf"), std::string::npos);
  const Eigen::RowVectorXd short_row = Eigen::RowVectorXd::Zero(72);
  const observation o{short_row, short_row, "x", 0};
  EXPECT_NE(error_of([&] { (void)hold_pose{}(o); }).find("rows of 96 dims, got 72 and 72"), std::string::npos);
}

evaluation_table sample_table() {
  evaluation_table t;
  t.split = "held-out demonstrations (seeds 1000-1009)";
  t.fk_model = "g1_29dof_rev_1_0";
  t.options.samples = 4;
  policy_metrics a;
  a.name = "stage III policy";
  a.kind = "policy";
  a.sampling = "seed 42";
  a.windows = 40;
  a.executed_steps = 20;
  a.joint_rmse_rad = 0.1234567890123;
  a.first_step_joint_rmse_rad = 0.05;
  a.link_error_mm = 31.25;
  a.link_rms_error_mm = 40.0 / 3.0;
  a.max_link_error_mm = 88.8;
  a.successes = 25;
  a.success_rate = 25.0 / 40.0;
  for (int j = 0; j < 20; ++j) {
    a.step_joint_rmse_rad.push_back(0.01 * (j + 1));
    a.step_link_error_mm.push_back(2.5 * (j + 1) + 1.0 / 3.0);
  }
  policy_metrics b = a;
  b.name = "hold pose";
  b.kind = "baseline";
  b.sampling = "deterministic";
  b.successes = 0;
  b.success_rate = 0;
  t.entries = {a, b};
  return t;
}

TEST(EvalJson, WrittenAtomicallyAndReadBack) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("wbwam_eval_json_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "evaluation.json").string();
  const evaluation_table t = sample_table();
  write_evaluation_json(path, t);
  write_evaluation_json(path, t);  // replacing an existing file
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1u);  // no temporary left behind
  const evaluation_table r = read_evaluation_json(path);
  EXPECT_EQ(r.split, t.split);
  EXPECT_EQ(r.fk_model, t.fk_model);
  EXPECT_EQ(r.options.samples, 4);
  EXPECT_EQ(r.options.executed_steps, 20);
  EXPECT_EQ(r.options.success_threshold_mm, 50.0);
  ASSERT_EQ(r.entries.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const policy_metrics& x = r.entries[i];
    const policy_metrics& y = t.entries[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.kind, y.kind);
    EXPECT_EQ(x.sampling, y.sampling);
    EXPECT_EQ(x.windows, y.windows);
    EXPECT_EQ(x.joint_rmse_rad, y.joint_rmse_rad);  // bit-exact doubles
    EXPECT_EQ(x.link_rms_error_mm, y.link_rms_error_mm);
    EXPECT_EQ(x.success_rate, y.success_rate);
    EXPECT_EQ(x.successes, y.successes);
    EXPECT_EQ(x.step_joint_rmse_rad, y.step_joint_rmse_rad);
    EXPECT_EQ(x.step_link_error_mm, y.step_link_error_mm);
  }
  EXPECT_EQ(r.at("hold pose").kind, "baseline");
  EXPECT_NE(error_of([&] { (void)r.at("nope"); }).find("entries: 'stage III policy', 'hold pose'"), std::string::npos);
  // A failed write (missing directory) names the file and leaves the old one intact.
  EXPECT_NE(error_of([&] { write_evaluation_json((dir / "missing" / "e.json").string(), t); }).find("does not exist"),
            std::string::npos);
  EXPECT_NE(error_of([&] { write_evaluation_json(dir.string(), t); }).find("is a directory"), std::string::npos);
  EXPECT_EQ(read_evaluation_json(path).entries.size(), 2u);
  fs::remove_all(dir);
}

TEST(EvalJson, MalformedIsAnError) {
  const std::string good = evaluation_to_json(sample_table());
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const auto at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  };
  EXPECT_NE(error_of([&] { (void)evaluation_from_json(with("\"successes\": 25", "\"successes\": 25, \"extra\": 1")); })
                .find("unknown key 'extra'"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)evaluation_from_json(with("\"success_rate\": 0.625", "\"success_rate\": 1.5")); })
                .find("success_rate: expected a number in [0, 1], got 1.5"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)evaluation_from_json(with("\"windows\": 40", "\"windows\": \"40\"")); })
                .find("windows: expected an integer, got string"),
            std::string::npos);
  evaluation_table short_steps = sample_table();
  short_steps.entries[1].step_link_error_mm.pop_back();
  EXPECT_NE(error_of([&] { (void)evaluation_to_json(short_steps); }).find("expected per-step tables of 20 steps, got 20 and 19"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)evaluation_from_json(good.substr(0, good.size() / 2)); }).find("malformed JSON"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)read_evaluation_json("/nonexistent/evaluation.json"); }).find("could not open"),
            std::string::npos);
  evaluation_table t = sample_table();
  t.entries[0].joint_rmse_rad = std::nan("");
  EXPECT_NE(error_of([&] { (void)evaluation_to_json(t); }).find("joint_rmse_rad is not finite"), std::string::npos);
}

TEST(EvalTable, FormatsEveryEntry) {
  const std::string s = format_table(sample_table());
  EXPECT_NE(s.find("stage III policy (seed 42)"), std::string::npos);
  EXPECT_NE(s.find("| hold pose "), std::string::npos);
  EXPECT_NE(s.find("62.5%"), std::string::npos);
  EXPECT_NE(s.find("within 50 mm"), std::string::npos);
  // steps 1-5 of the policy: joint RMSE sqrt(mean((0.01 j)^2), j = 1..5) = 0.01 sqrt(11), link 2.5·3 + 1/3 mm
  const std::string t = format_step_table(sample_table());
  EXPECT_NE(t.find("steps 1-5"), std::string::npos);
  EXPECT_NE(t.find("steps 16-20"), std::string::npos);
  char row[160];
  std::snprintf(row, sizeof row, "| %-40s | %8.4f / %8.1f |", "stage III policy (seed 42)", 0.01 * std::sqrt(11.0),
                2.5 * 3 + 1.0 / 3.0);
  EXPECT_NE(t.find(row), std::string::npos) << t;
}

}  // namespace
