// SPDX-License-Identifier: BSD-3-Clause
// The whole deployment loop (deploy/closed_loop.hpp) on plants with a known answer: an ideal
// position servo tracks a constant chunk exactly (every chunk succeeds); the same servo with a fixed
// 0.2 rad knee offset gives exactly that joint error and the ankle's FK displacement as the link
// error (every chunk fails the 50 mm rule); a predictor of NaN chunks never reaches the motors; after
// start-up neither the 500 Hz writer thread nor the 50 Hz control thread allocates. Bad
// configurations name the field. Each run takes its simulated seconds in real time.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wbwam/deploy/closed_loop.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using namespace wbwam::deploy;
namespace g1 = wbwam::g1;

// The measured joint positions are the commanded ones (as the motors' float fields carry them) plus
// a fixed offset; zero velocity, upright. Counts non-finite commands.
struct servo_plant {
  body_vector<double> offset = body_vector<double>::Zero();
  robot_state<double> s;
  long non_finite_commands = 0, steps = 0;
  explicit servo_plant(const body_vector<double>& q0) { s.q = q0; }
  robot_state<double> state() const noexcept { return s; }
  int apply(const wbwam::deploy::unitree::low_cmd& cmd) noexcept {
    for (std::size_t k = 0; k < g1::body_dof; ++k) {
      const auto& m = cmd.motor[k];
      if (!std::isfinite(m.q) || !std::isfinite(m.kp)) {
        ++non_finite_commands;
        continue;
      }
      s.q(Eigen::Index(k)) = double(m.q) + offset(Eigen::Index(k));
    }
    return 0;
  }
  void step() noexcept { ++steps; }
};
static_assert(G1Plant<servo_plant>);

// Every chunk is the layout row of one fixed pose (whatever the state): the commanded motion is
// constant.
struct fixed_pose_predictor {
  state_row row;
  int calls = 0;
  void predict(const Eigen::Ref<const Eigen::RowVectorXd>&, std::string_view, std::uint64_t, Eigen::MatrixXd& c) {
    c = row.replicate(32, 1);
    ++calls;
  }
};

struct nan_predictor {
  void predict(const Eigen::Ref<const Eigen::RowVectorXd>&, std::string_view, std::uint64_t, Eigen::MatrixXd& c) {
    c = Eigen::MatrixXd::Constant(32, 96, std::nan(""));
  }
};

body_vector<double> default_pose() {
  body_vector<double> q;
  for (std::size_t k = 0; k < g1::body_dof; ++k) q(Eigen::Index(k)) = g1::default_pose_sdk[k];
  return q;
}

fixed_pose_predictor holding(const body_vector<double>& q) {
  robot_state<double> s;
  s.q = q;
  return {state_row_of(s)};
}

closed_loop_config three_seconds() {
  closed_loop_config c;
  c.seconds_per_task = 3.0;
  return c;
}

TEST(ClosedLoop, AnIdealServoTracksAConstantChunkAndEveryChunkSucceeds) {
  const body_vector<double> q0 = default_pose();
  servo_plant plant(q0);
  fixed_pose_predictor predictor = holding(q0);
  const closed_loop_report r = run_closed_loop(predictor, plant, q0, three_seconds());

  EXPECT_GT(predictor.calls, 1);
  EXPECT_NEAR(double(plant.steps), 1500.0, 1.0);  // 3 s at 500 Hz
  EXPECT_EQ(plant.non_finite_commands, 0);
  EXPECT_GT(r.samples, 1000);
  EXPECT_LT(r.joint_rms_all_rad, 1e-6);  // the motors' float fields round q to 6e-8 rad
  EXPECT_LT(r.link_max_all_m, 1e-6);
  ASSERT_FALSE(r.chunks.empty());
  EXPECT_EQ(r.successes, long(r.chunks.size()));
  for (const auto& c : r.chunks) {
    EXPECT_GT(c.chunk, 1u);  // the start-up chunk is not counted
    EXPECT_EQ(c.task, 0);
    EXPECT_TRUE(c.success);
  }
  ASSERT_EQ(r.tasks.size(), 1u);
  EXPECT_EQ(r.task_chunks[0], long(r.chunks.size()));
  EXPECT_FALSE(r.latched);
  EXPECT_EQ(r.scheduler.bad_chunks, 0u);
  EXPECT_GT(r.scheduler.rows_executed, 10u);  // up to 60 at 20 Hz; fewer when a loaded machine delays the ticks
  EXPECT_GT(r.writer_execution_s.count, 1000u);
}

TEST(ClosedLoop, AKneeOffsetIsTheJointErrorAndMovesOnlyTheAnkleLink) {
  const body_vector<double> q0 = default_pose();
  constexpr int knee = 3;  // left_knee_joint, SDK order
  constexpr double delta = 0.2;
  servo_plant plant(q0);
  plant.offset(knee) = delta;
  fixed_pose_predictor predictor = holding(q0);
  const closed_loop_report r = run_closed_loop(predictor, plant, q0, three_seconds());

  // The ankle roll link's displacement when the knee turns by delta, from the library's FK (itself
  // checked against KDL in tests/kinematics).
  using Model = wbwam::robots::g1<double>;
  const Model model;
  Model::data_type a(model), b(model);
  body_vector<double> q1 = q0;
  q1(knee) += delta;
  wbwam::forward_kinematics(model, a, q0, wbwam::robots::g1_fk_loss_frames{});
  wbwam::forward_kinematics(model, b, q1, wbwam::robots::g1_fk_loss_frames{});
  constexpr auto ids = wbwam::robots::g1_fk_loss_frames::ids;
  constexpr std::size_t ankle = 8;  // left_ankle_roll_link in the FK-loss set
  const double moved = (wbwam::frame_pose(model, b, ids[ankle]).p - wbwam::frame_pose(model, a, ids[ankle]).p).norm();
  ASSERT_GT(moved, 0.05);  // beyond the success threshold

  EXPECT_NEAR(r.joint_rms_rad[knee], delta, 1e-6);
  EXPECT_NEAR(r.joint_max_rad[knee], delta, 1e-6);
  EXPECT_NEAR(r.joint_rms_all_rad, delta / std::sqrt(29.0), 1e-6);
  for (std::size_t l = 0; l < ids.size(); ++l) EXPECT_NEAR(r.link_rms_m[l], l == ankle ? moved : 0.0, 1e-6) << l;
  EXPECT_NEAR(r.link_max_all_m, moved, 1e-6);
  ASSERT_FALSE(r.chunks.empty());
  EXPECT_EQ(r.successes, 0);
  for (const auto& c : r.chunks) EXPECT_NEAR(c.max_link_error_m, moved, 1e-6);
}

// What each real-time thread allocated between its 10th cycle and its last.
struct thread_allocations {
  long calls = 0, at_10th = -1, last = -1;
  void record() noexcept {
    const long n = wbwam::test::thread_allocation_count();
    if (++calls == 10) at_10th = n;
    last = n;
  }
};

// The servo plant, recording the writer thread's allocations (apply runs in the 500 Hz body).
struct recording_plant : servo_plant {
  thread_allocations* writer;
  recording_plant(const body_vector<double>& q0, thread_allocations* w) : servo_plant(q0), writer(w) {}
  int apply(const wbwam::deploy::unitree::low_cmd& cmd) noexcept {
    writer->record();
    return servo_plant::apply(cmd);
  }
};

// The reference tracker, recording the control thread's allocations (update runs in the 50 Hz body).
struct recording_tracker {
  joint_pd_tracker<double> pd;
  thread_allocations* control;
  void update(const motion_window<double>& w, const robot_state<double>& s, joint_targets<double>& out) {
    control->record();
    pd.update(w, s, out);
  }
};
static_assert(TrackingController<recording_tracker, double>);

TEST(ClosedLoop, TheWriterAndControlThreadsDoNotAllocateAfterStartUp) {
  const body_vector<double> q0 = default_pose();
  thread_allocations writer, control;
  recording_plant plant(q0, &writer);
  fixed_pose_predictor predictor = holding(q0);  // allocates on the inference thread (Eigen::MatrixXd)
  const closed_loop_report r = run_closed_loop(predictor, plant, q0, three_seconds(), recording_tracker{{}, &control});
  ASSERT_GT(r.chunks.size(), 0u);
  ASSERT_GT(writer.calls, 1000);
  ASSERT_GT(control.calls, 20);  // the tracker runs at 50 Hz once the first chunk is in
  EXPECT_EQ(writer.last, writer.at_10th) << "the 500 Hz writer thread allocated";
  EXPECT_EQ(control.last, control.at_10th) << "the 50 Hz control thread allocated";
  EXPECT_GT(predictor.calls, 2);
}

TEST(ClosedLoop, NonFiniteChunksNeverReachTheMotors) {
  const body_vector<double> q0 = default_pose();
  servo_plant plant(q0);
  nan_predictor predictor;
  closed_loop_config c;
  c.seconds_per_task = 1.0;
  const closed_loop_report r = run_closed_loop(predictor, plant, q0, c);
  EXPECT_GT(r.scheduler.bad_chunks, 0u);
  EXPECT_EQ(r.scheduler.rows_executed, 0u);
  EXPECT_EQ(plant.non_finite_commands, 0);
  EXPECT_TRUE(r.chunks.empty());
  // No target ever arrived: the initial command (q0) was held.
  EXPECT_LT((plant.state().q - q0).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(ClosedLoop, BadConfigurationsNameTheField) {
  const body_vector<double> q0 = default_pose();
  servo_plant plant(q0);
  fixed_pose_predictor predictor = holding(q0);
  auto message = [&](const closed_loop_config& cfg) {
    try {
      run_closed_loop(predictor, plant, q0, cfg);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  closed_loop_config c;
  c.seconds_per_task = 0;
  EXPECT_NE(message(c).find("seconds_per_task: expected a duration in (0, 600] s, got 0"), std::string::npos)
      << message(c);
  c = {};
  c.seconds_per_task = std::nan("");
  EXPECT_NE(message(c).find("seconds_per_task"), std::string::npos);
  c = {};
  c.tasks.assign(33, "wave");
  EXPECT_NE(message(c).find("tasks: expected at most 32 instructions, got 33"), std::string::npos);
  c = {};
  c.spin_us = -1;
  EXPECT_NE(message(c).find("spin_us: expected a spin in [0, 1000] us, got -1"), std::string::npos);
  c = {};
  c.success_threshold_m = 0;
  EXPECT_NE(message(c).find("success_threshold_m"), std::string::npos);
  c = {};
  body_vector<double> bad = q0;
  bad(0) = std::nan("");
  try {
    run_closed_loop(predictor, plant, bad, c);
    ADD_FAILURE() << "a non-finite q0 was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("q0: expected finite joint positions"), std::string::npos);
  }
  EXPECT_EQ(plant.steps, 0);  // nothing ran
}

}  // namespace
