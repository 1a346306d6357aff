// SPDX-License-Identifier: BSD-3-Clause
// A StateChunkPredictor (the trainer's policy) as the scheduler's chunk source
// (deploy/predictor_chunk_source.hpp): the state row it is given against a hand-built pose row, the
// active task's instruction, the fixed seed, the chunk copied, the task of each chunk, bad shapes.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wbwam/deploy/predictor_chunk_source.hpp"

namespace {

using namespace wbwam::deploy;
namespace g1 = wbwam::g1;

struct recording_predictor {
  Eigen::RowVectorXd state;
  std::string text;
  std::uint64_t seed = 0;
  int rows = 32, calls = 0;
  void predict(const Eigen::Ref<const Eigen::RowVectorXd>& s, std::string_view t, std::uint64_t sd, Eigen::MatrixXd& c) {
    state = s;
    text = std::string(t);
    seed = sd;
    c.resize(rows, 96);
    for (int r = 0; r < rows; ++r)
      for (int d = 0; d < 96; ++d) c(r, d) = 0.001 * r + 1e-5 * d + calls;
    ++calls;
  }
};
static_assert(StateChunkPredictor<recording_predictor>);
static_assert(ChunkSource<predictor_chunk_source<recording_predictor>>);

robot_state<double> tilted_state() {
  robot_state<double> s;
  for (std::size_t k = 0; k < g1::body_dof; ++k) s.q(Eigen::Index(k)) = g1::default_pose_sdk[k] + 0.01 * double(k);
  // roll 0.1, pitch −0.2: g = Rᵀ(0, 0, −1) with R = Ry(pitch)·Rx(roll)
  const double r = 0.1, p = -0.2;
  s.gravity = Eigen::Vector3d(std::sin(p), -std::sin(r) * std::cos(p), -std::cos(r) * std::cos(p));
  s.gyro = Eigen::Vector3d(0.3, -0.4, 0.7);
  return s;
}

TEST(PredictorChunkSource, StateRowIsTheLayoutPoseRow) {
  const auto s = tilted_state();
  const state_row row = state_row_of(s);
  for (std::size_t i = 0; i < g1::body_dof; ++i) {  // IsaacLab joint i is SDK joint isaaclab_from_sdk[i]
    const auto k = std::size_t(g1::isaaclab_from_sdk[i]);
    EXPECT_NEAR(row(Eigen::Index(i)), 0.01 * double(k), 1e-12) << "IsaacLab joint " << i;
  }
  EXPECT_NEAR(row(29), 0.1, 1e-12);
  EXPECT_NEAR(row(30), -0.2, 1e-12);
  EXPECT_EQ(row(31), 0.7);
  for (int d = 32; d < 96; ++d) EXPECT_EQ(row(d), 0.0);
  robot_state<double> bad = s;
  bad.q(3) = std::nan("");
  EXPECT_THROW(state_row_of(bad), wbwam::error);
}

TEST(PredictorChunkSource, LiveStateTaskTextSeedAndChunk) {
  recording_predictor p;
  robot_state<double> s0;
  for (std::size_t k = 0; k < g1::body_dof; ++k) s0.q(Eigen::Index(k)) = g1::default_pose_sdk[k];
  predictor_chunk_source src(p, {"walk forward", "wave the right hand"}, s0);
  chunk_buffer out;
  src(1, out);
  EXPECT_EQ(p.text, "walk forward");
  EXPECT_EQ(p.seed, 42u);
  EXPECT_NEAR(p.state.head(29).cwiseAbs().maxCoeff(), 0.0, 1e-12);  // the initial (default) pose
  EXPECT_FLOAT_EQ(out(5, 7), float(0.005 + 7e-5));
  EXPECT_EQ(src.task_of(1), 0);

  const auto s = tilted_state();
  const long n = wbwam::test::allocations_during([&] {
    src.publish_state(s);
    src.set_task(1);
  });
  EXPECT_EQ(n, 0);  // the control side never allocates
  src(2, out);
  EXPECT_EQ(p.text, "wave the right hand");
  EXPECT_EQ(p.state, Eigen::RowVectorXd(state_row_of(s)));
  EXPECT_FLOAT_EQ(out(0, 0), 1.0f);  // the second call's chunk
  EXPECT_EQ(src.task_of(2), 1);
  EXPECT_EQ(src.task_of(3), -1);

  p.rows = 31;  // a predictor of another horizon is refused, not padded
  EXPECT_THROW(src(3, out), wbwam::error);
  EXPECT_THROW(predictor_chunk_source(p, {}, s0), wbwam::error);
}

}  // namespace
