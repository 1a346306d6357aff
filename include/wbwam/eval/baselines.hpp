// SPDX-License-Identifier: BSD-3-Clause
// The baselines of the evaluation (docs/eval.md), as ChunkPredictors: hold the pose,
// constant-velocity extrapolation from the last two observed rows, nearest-neighbour retrieval
// from the training windows, and the mean future per instruction (a blind policy that knows only
// the instruction and the state). All work on whole un-normalized 96-D rows.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "wbwam/eval/observation.hpp"

namespace wbwam::eval {

/// Every row of the chunk is the observed state: x̂_{k+j} = x_k, j = 1 … H.
/// Exact on a constant motion.
struct hold_pose {
  index_t horizon = 32;
  Eigen::MatrixXd operator()(const observation& o) const;
};

/// Constant-velocity extrapolation of every dim from the last two observed rows:
/// x̂_{k+j} = x_k + j·(x_k − x_{k−1}), j = 1 … H (per control step; the root yaw-rate dim is
/// extrapolated like the others). Exact on a linear ramp. At an episode's first row the window's
/// `previous` equals its state, so this is hold_pose there.
struct constant_velocity {
  index_t horizon = 32;
  Eigen::MatrixXd operator()(const observation& o) const;
};

/// Nearest-neighbour retrieval: the training window whose state row is closest to the observed
/// state (Euclidean distance over all 96 dims; the lowest index wins a tie), restricted to windows
/// with the same instruction when `match_text` (the policy sees the instruction too), returns its
/// recorded future, either re-anchored at the query state (`relative`, the default:
/// x̂_{k+j} = x_k + (f_j − s), f the neighbour's future, s its state) or as recorded (`absolute`).
/// Exact on a window of the training set (distance 0) in both modes.
///
/// Holds a view of the training windows (they must outlive it) and a packed copy of their states.
class nearest_neighbour {
 public:
  enum class anchor { relative, absolute };
  struct options {
    anchor mode = anchor::relative;
    bool match_text = true;
    index_t horizon = 32;
  };

  /// Throws wbwam::error for no training window or a malformed one (fewer than `horizon` future rows,
  /// wrong width, non-finite).
  explicit nearest_neighbour(std::span<const demo_window> training, options opt);
  explicit nearest_neighbour(std::span<const demo_window> training) : nearest_neighbour(training, options{}) {}

  /// The index of the neighbour of `o` in the training span. Throws wbwam::error when `match_text`
  /// and no training window has the observation's instruction.
  std::size_t nearest(const observation& o) const;
  Eigen::MatrixXd operator()(const observation& o) const;
  const options& settings() const { return opt_; }

 private:
  std::span<const demo_window> training_;
  options opt_;
  Eigen::MatrixXd states_;  ///< [N, 96], row i = training_[i].state
};

/// The mean recorded future per instruction, re-anchored at the query state:
/// x̂_{k+j} = x_k + mean_i (f_{i,j} − s_i) over the training windows i with the observation's
/// instruction. The best a policy that sees only the instruction and the state can do in the
/// squared error when every window of an instruction starts from the same state (e.g. the vision
/// reach tasks at row 0: "the mean reach per hand", docs/vision.md). Copies what it needs.
class instruction_mean {
 public:
  /// Throws wbwam::error for no training window, a horizon < 1 or a malformed window.
  explicit instruction_mean(std::span<const demo_window> training, index_t horizon = 32);

  /// Throws wbwam::error when no training window has the observation's instruction.
  Eigen::MatrixXd operator()(const observation& o) const;
  /// The instructions seen in training, in first-seen order, and each one's window count.
  const std::vector<std::string>& instructions() const { return texts_; }
  const std::vector<std::size_t>& counts() const { return counts_; }

 private:
  index_t horizon_;
  std::vector<std::string> texts_;
  std::vector<std::size_t> counts_;
  std::vector<Eigen::MatrixXd> mean_offsets_;  ///< per instruction [H, 96] mean of f − s
};

}  // namespace wbwam::eval

#include "wbwam/eval/detail/baselines_impl.hpp"
