// SPDX-License-Identifier: BSD-3-Clause
// End to end on the shipped G1 motion clips: actions in the WB-WAM layout (body deltas in IsaacLab
// order, root roll/pitch/yaw rate), text+body masks with temporal padding past each clip's end,
// step-wise q01/q99 stats over body + root, normalize and round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/layout/g1_wuji.hpp"
#include "wbwam/layout/joint_order.hpp"
#include "wbwam/masking/mask_builder.hpp"
#include "wbwam/normalize/compute_stats.hpp"
#include "wbwam/normalize/normalizer.hpp"

namespace {
using namespace wbwam;
using EB = eigen_backend<double>;
using L = g1_wuji_layout;
using rows_t = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Reads a clip CSV (header, then t, 29 SDK joints, root roll, pitch, yaw rate, root x, y, z).
rows_t read_clip(const std::string& path) {
  std::ifstream f(path);
  EXPECT_TRUE(f.good()) << path;
  std::string line;
  std::getline(f, line);  // header
  std::vector<std::vector<double>> rows;
  while (std::getline(f, line)) {
    if (line.empty()) continue;
    std::vector<double> r;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) r.push_back(std::strtod(cell.c_str(), nullptr));
    EXPECT_EQ(r.size(), 36u) << path;
    rows.push_back(r);
  }
  rows_t m(static_cast<index_t>(rows.size()), 36);
  for (index_t i = 0; i < m.rows(); ++i)
    for (index_t j = 0; j < 36; ++j) m(i, j) = rows[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
  return m;
}

TEST(MotionStats, StepWiseQuantileStatsOfG1ClipsNormalizeAndRoundTrip) {
  const char* clips[] = {"asap_squat_level1", "asap_kick_level1",      "asap_jump_forward_level1",
                         "kimodo_walk",       "asap_side_jump_level1", "g1moves_B_HandsUp"};
  constexpr index_t T = 32, stride = 4;
  struct window {
    rows_t action;  // [T, 96]
    index_t valid;
  };
  std::vector<window> windows;
  for (const char* name : clips) {
    const rows_t clip = read_clip(std::string(WBWAM_DATA_DIR) + "/g1_motions/" + name + ".csv");
    ASSERT_GT(clip.rows(), T / 2) << name;
    for (index_t start = 0; start < clip.rows(); start += stride) {
      window w{rows_t::Zero(T, 96), std::min<index_t>(T, clip.rows() - start)};
      for (index_t t = 0; t < T; ++t) {
        if (t >= w.valid) {  // past the episode end: garbage that must never reach the stats
          w.action.row(t).setConstant(1e6);
          continue;
        }
        const Eigen::Matrix<double, 29, 1> q_sdk = clip.row(start + t).segment(1, 29).transpose();
        Eigen::Matrix<double, 29, 1> q_lab, dq;
        g1::sdk_to_isaaclab(q_sdk, q_lab);
        g1::absolute_to_delta_isaaclab(q_lab, dq);
        L::view<"body">(w.action.row(t)) = dq.transpose();
        L::view<"root">(w.action.row(t)) = clip.row(start + t).segment(30, 3);
      }
      windows.push_back(std::move(w));
    }
  }
  const auto n = static_cast<index_t>(windows.size());
  ASSERT_GT(n, 100);
  EB::tensor data = EB::make({n, T, 96}), mask = EB::make({n, T, 96});
  std::vector<sample_annotation<L>> ann;
  for (index_t b = 0; b < n; ++b) {
    EB::sample(EB::view_of(data), b).as_matrix() = windows[static_cast<std::size_t>(b)].action;
    ann.push_back(g1_annotation(g1_source::text_body, windows[static_cast<std::size_t>(b)].valid));
  }
  build_action_mask<L, EB>(EB::view_of(mask), ann);

  stats_options opt;
  opt.dim = 32;  // body + root: a text+body data set annotates no hands
  opt.layout = "g1_wuji";
  const normalization_stats s =
      compute_stats<EB>(EB::view_of(std::as_const(data)), EB::view_of(std::as_const(mask)), opt);
  ASSERT_EQ(s.horizon, T);
  // Joint deltas and root rates are radians / rad/s: any 1e6 means a padded row leaked in.
  EXPECT_LT(s.max.maxCoeff(), 20.0);
  EXPECT_GT(s.min.minCoeff(), -20.0);

  const normalizer norm(s);
  index_t inside = 0, valid = 0, degenerate = 0;
  for (index_t r = 0; r < s.rows(); ++r)
    for (index_t d = 0; d < 32; ++d) degenerate += s.q99(r, d) - s.q01(r, d) < 1e-4;
  for (index_t b = 0; b < n; ++b) {
    const index_t v = windows[static_cast<std::size_t>(b)].valid;
    rows_t x = windows[static_cast<std::size_t>(b)].action.topRows(v);
    const rows_t x0 = x;
    norm.normalize(x);
    for (index_t t = 0; t < v; ++t)
      for (index_t d = 0; d < 32; ++d) {
        ++valid;
        inside += std::abs(x(t, d)) <= 1.0 + 1e-12;
        EXPECT_LE(std::abs(x(t, d)), 5.0);
      }
    EXPECT_EQ(x.rightCols(64), x0.rightCols(64)) << "hand and padding dims must pass through";
    norm.unnormalize(x);
    for (index_t i = 0; i < x.size(); ++i) {
      EXPECT_NEAR(x.data()[i], x0.data()[i], 1e-12 * (1 + std::abs(x0.data()[i])));
    }
  }
  // q01/q99 per (t, d): about 98 % of the valid values land in [-1, 1] (plus degenerate dims at 0).
  EXPECT_GT(double(inside) / double(valid), 0.95) << inside << " of " << valid << ", degenerate " << degenerate;
  EXPECT_LT(double(inside) / double(valid), 0.999);
}

}  // namespace
