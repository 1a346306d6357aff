// SPDX-License-Identifier: BSD-3-Clause
// The evaluation metrics (docs/eval.md), independent of the kinematics: per executed step, the 29
// body-joint errors and the 13 FK-loss links' positions (kinematics/fk_loss.hpp, pelvis frame) of
// the prediction and of the recording; per policy, the pooled joint RMSE [rad], the mean link
// position error [mm] and the success rate (every loss link within the threshold at every executed
// step of the window). The evaluation table and its text form.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/layout/joint_order.hpp"

namespace wbwam::eval {

/// Number of links scored: the FK-loss set (kinematics/fk_loss.hpp `fk_loss_links`, same order;
/// evaluate.hpp checks the two lists are equal at compile time).
inline constexpr index_t link_count = 13;
inline constexpr std::array<std::string_view, std::size_t(link_count)> scored_links{
    "left_shoulder_roll_link", "left_elbow_link",     "left_wrist_yaw_link",  "right_shoulder_roll_link",
    "right_elbow_link",        "right_wrist_yaw_link", "left_hip_roll_link",  "left_knee_link",
    "left_ankle_roll_link",    "right_hip_roll_link", "right_knee_link",      "right_ankle_roll_link",
    "torso_link"};
/// Link positions of one step in the pelvis frame [m], one column per link.
using link_positions = Eigen::Matrix<double, 3, link_count>;
/// The 29 absolute body-joint angles of one step [rad], IsaacLab order.
using body_joints = Eigen::Matrix<double, 29, 1>;

/// The protocol every entry of a table was measured with.
struct evaluation_options {
  index_t horizon = 32;                ///< rows of a predicted chunk (the reference's 32)
  index_t executed_steps = 20;         ///< rows of it that are executed and scored (20 Hz: 1 s)
  double success_threshold_mm = 50.0;  ///< a window succeeds when every link stays within this
  int samples = 8;                     ///< K, the number of seeds of a sampling predictor
  std::uint64_t seed = 42;             ///< the fixed seed of the single sample; the K seeds are seed … seed+K−1
};

/// One row of the table. `kind` is "policy" or "baseline"; `sampling` says how the chunks were made
/// ("deterministic", "seed 42", "mean of 8 chunks (seeds 42..49)", "mean over 8 seeds (42..49)").
struct policy_metrics {
  std::string name, kind, sampling;
  index_t windows = 0;                    ///< held-out windows evaluated
  index_t executed_steps = 0;             ///< steps scored per window
  double joint_rmse_rad = 0;              ///< sqrt(mean over windows, steps, 29 joints of (q̂ − q)²)
  double first_step_joint_rmse_rad = 0;   ///< the same over the first executed step only
  double link_error_mm = 0;               ///< mean over windows, steps, 13 links of ‖p̂ − p‖
  double link_rms_error_mm = 0;           ///< sqrt(mean ‖p̂ − p‖²) over the same
  double max_link_error_mm = 0;           ///< the largest single ‖p̂ − p‖
  double success_rate = 0;                ///< successes / windows
  index_t successes = 0;                  ///< windows whose every link stayed within the threshold at every step
  std::vector<double> step_joint_rmse_rad;  ///< [executed_steps]: the joint RMSE at each executed step
  std::vector<double> step_link_error_mm;   ///< [executed_steps]: the mean link error at each executed step
};

/// One inference mode on the vision reach tasks (docs/vision.md "Evaluation"): the distance of the
/// touching hand's frame to the ball centre at the end of the chunk (its last row), over held-out
/// ball placements, and the success rate at `threshold_mm`.
struct reach_metrics {
  std::string mode;                 ///< "first_frame", "no_video", "idm", or a baseline's name
  std::string task;                 ///< what was evaluated (free text)
  index_t windows = 0;              ///< held-out windows (one per placement)
  double threshold_mm = 50.0;       ///< success: distance <= threshold
  double mean_distance_mm = 0, median_distance_mm = 0, max_distance_mm = 0;
  double success_rate = 0;          ///< successes / windows
  index_t successes = 0;
};

/// Summarises hand-to-ball distances [m] as reach_metrics. Throws wbwam::error for no distance, a
/// non-finite or negative one, or a non-positive threshold.
inline reach_metrics summarize_reach(std::string mode, std::string task, std::span<const double> distances_m,
                                     double threshold_mm = 50.0);

/// The evaluation table (`evaluation.json`, docs/eval.md).
struct evaluation_table {
  evaluation_options options;
  std::string fk_model;   ///< name of the kinematic model the link errors were computed on
  std::string split;      ///< what was held out (free text, e.g. "held-out demonstrations (seeds 1000+)")
  std::vector<policy_metrics> entries;
  std::vector<reach_metrics> reach;  ///< vision reach tasks per inference mode (optional "reach" key)

  /// The entry called `name`; throws wbwam::error listing the names when there is none.
  const policy_metrics& at(std::string_view name) const;
};

/// Accumulates one policy's errors window by window. Allocation-free after construction.
class metrics_accumulator {
 public:
  /// Throws wbwam::error unless executed_steps >= 1 and the threshold is finite and > 0.
  metrics_accumulator(index_t executed_steps, double success_threshold_mm);

  /// Adds step `step` (0-based, in order, executed_steps per window) of the current window.
  /// Throws wbwam::error for a step out of order or non-finite input.
  void add_step(index_t step, const body_joints& q_hat, const body_joints& q, const link_positions& p_hat,
                const link_positions& p);

  /// Closes the current window (all its steps must have been added): it succeeds when every link
  /// error of every step was <= the threshold.
  void end_window();

  /// The metrics so far (name, kind and sampling copied in). Throws wbwam::error with no window.
  policy_metrics result(std::string name, std::string kind, std::string sampling) const;

 private:
  index_t executed_steps_;
  double threshold_mm_;
  index_t next_step_ = 0;
  double window_max_mm_ = 0;
  double joint_sq_ = 0, first_joint_sq_ = 0, link_mm_ = 0, link_sq_mm_ = 0, max_mm_ = 0;
  std::vector<double> step_joint_sq_, step_link_mm_;
  index_t joint_n_ = 0, first_joint_n_ = 0, link_n_ = 0, windows_ = 0, successes_ = 0;
};

/// The element-wise mean of several entries (the "mean over K seeds" row). Throws wbwam::error for
/// an empty list or entries of different window counts.
inline policy_metrics mean_of(const std::vector<policy_metrics>& entries, std::string name, std::string kind,
                       std::string sampling);

/// The table as Markdown, one line per entry (joint RMSE, first-step RMSE, link error, RMS, success).
inline std::string format_table(const evaluation_table& table);

/// The per-step tables as Markdown: the executed steps cut into `bins` equal groups (the last one
/// takes the remainder), each cell "joint RMSE [rad] / mean link error [mm]" over its steps.
inline std::string format_step_table(const evaluation_table& table, int bins = 4);

}  // namespace wbwam::eval

#include "wbwam/eval/detail/metrics_impl.hpp"
