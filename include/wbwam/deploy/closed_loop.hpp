// SPDX-License-Identifier: BSD-3-Clause
// The whole deployment loop on a G1 plant (docs/deploy.md "The closed loop"), with real threads on
// the monotonic clock:
//   inference thread  the chunk scheduler's source: a StateChunkPredictor fed the live state row and
//                     the active task's instruction, seed 42 (deploy/predictor_chunk_source.hpp)
//   control thread    50 Hz: scheduler tick at 20 Hz, the bridge to 10-frame motion windows, the
//                     tracking controller → SPSC ring → writer
//   writer thread     500 Hz (the calling thread): command_writer → LowCmd_ → the plant's motor law,
//                     one plant step, the measured state → SPSC ring → control
// and what it measured: the tracking error against the commanded motion (joints, and the 13 FK-loss
// links in the pelvis frame), the task success per executed chunk, the smoothness at chunk
// boundaries, the loops' timing, the scheduler's and the writer's events. After start-up the 50 Hz
// and 500 Hz bodies neither allocate nor lock (every buffer is reserved before the threads start).
#pragma once

#include <array>
#include <concepts>
#include <cstdint>
#include <string>
#include <vector>

#include "wbwam/deploy/chunk_scheduler.hpp"
#include "wbwam/deploy/command_writer.hpp"
#include "wbwam/deploy/predictor_chunk_source.hpp"
#include "wbwam/deploy/realtime.hpp"
#include "wbwam/deploy/timing_stats.hpp"
#include "wbwam/deploy/tracking_controller.hpp"
#include "wbwam/deploy/unitree_low_cmd.hpp"

namespace wbwam::deploy {

/// The robot the writer drives at 500 Hz, simulated (deploy/mujoco_g1.hpp) or not: its measured
/// state, one motor command (returns how many torques it clamped) and one 2 ms step. All three run
/// in the 500 Hz path: they must not allocate or lock.
template <class P>
concept G1Plant = requires(P& p, const unitree::low_cmd& cmd) {
  { p.state() } -> std::convertible_to<robot_state<double>>;
  { p.apply(cmd) } -> std::convertible_to<int>;
  p.step();
};

struct closed_loop_config {
  double seconds_per_task = 5.0;   ///< each task runs this long, one after the other
  std::vector<std::string> tasks;  ///< the instructions (at most 32); empty: one task ""
  bool realtime = false;           ///< SCHED_FIFO and CPU pinning for the threads (reported if refused)
  double spin_us = 100;            ///< the clock's final spin before each deadline [µs], in [0, 1000]
  /// Task success (docs/eval.md, 50 mm): an executed chunk succeeds when every FK-loss link stays
  /// within this distance [m] of its commanded position at every writer sample of the chunk.
  double success_threshold_m = 0.050;
  double settle_s = 0.5;  ///< the tracking statistics start this long after the start
};

/// One executed chunk (the first, the start-up transition, and chunks that ran less than 0.9 s are
/// not counted).
struct chunk_outcome {
  std::uint64_t chunk = 0;
  int task = -1;                ///< index into the tasks (−1: unknown)
  double max_link_error_m = 0;  ///< the largest FK-loss link error over the chunk
  bool success = false;
};

struct closed_loop_report {
  static constexpr std::size_t links = 13;  ///< robots::g1_fk_loss_frames

  double wall_seconds = 0;
  // Tracking, measured against the commanded joint positions of the executed row, from settle_s on.
  long samples = 0;  ///< writer samples in the statistics
  std::array<double, 29> joint_rms_rad{}, joint_max_rad{};  ///< per joint, SDK order
  double joint_rms_all_rad = 0, joint_max_all_rad = 0;
  std::array<double, links> link_rms_m{}, link_max_m{};  ///< per FK-loss link
  double link_rms_all_m = 0, link_max_all_m = 0;
  // Task success.
  std::vector<chunk_outcome> chunks;
  long successes = 0;
  std::vector<std::string> tasks;
  std::vector<long> task_chunks, task_successes;  ///< per task
  // The commanded motion's smoothness: the RMS (over the 29 joints) change of the command from one
  // executed row to the next, at chunk boundaries and inside chunks [rad].
  percentiles boundary_jump_rad, row_step_rad;
  // The loops.
  percentiles writer_period_error_s, writer_execution_s, control_period_error_s, control_execution_s;
  std::size_t writer_overruns = 0, control_overruns = 0;
  realtime_request writer_request, control_request, inference_request;
  realtime_status writer_realtime, control_realtime, inference_realtime;
  scheduler_report scheduler;
  writer_events events;
  bool latched = false;
  std::uint32_t fault_bits = 0;
  long torque_clamps = 0;
};

/// Runs the loop for seconds_per_task × max(1, tasks) seconds from the plant's current state, with
/// `q0` (SDK order) as the command until the first chunk arrives. Throws wbwam::error for a bad
/// configuration (naming the field); a fault inside the loop is not thrown but latched by the writer
/// (safe stop) and reported.
template <StateChunkPredictor Predictor, G1Plant Plant, TrackingController<double> Tracker = joint_pd_tracker<double>>
closed_loop_report run_closed_loop(Predictor& predictor, Plant& plant, const body_vector<double>& q0,
                                   const closed_loop_config& config, Tracker tracker = {});

}  // namespace wbwam::deploy

#include "wbwam/deploy/detail/closed_loop_impl.hpp"
