// SPDX-License-Identifier: BSD-3-Clause
// What the evaluation feeds a policy and compares it with (docs/eval.md): a demonstration window of
// un-normalized 96-D g1_wuji_layout rows (layout/g1_action.hpp: body deltas from the default pose in
// IsaacLab order, root roll/pitch/yaw rate, hands, padding), the observation a predictor sees, and
// the predictor concepts (deterministic, and seeded like the reference's fixed-noise sampler).
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/layout/g1_wuji.hpp"

namespace wbwam::eval {

/// Width of every row (g1_wuji_layout: 72 semantic dims padded to 96).
inline constexpr index_t row_dim = index_t(g1_wuji_layout::dim);

/// One recorded window of a demonstration, starting at row k of an episode (the reference's window:
/// state row k, actions rows k+1 … k+H, flow-matching.md §b.10 "Data"). All rows un-normalized.
struct demo_window {
  Eigen::RowVectorXd previous;  ///< [96] row k−1 (row k itself when k is the episode's first row)
  Eigen::RowVectorXd state;     ///< [96] row k: the state at the chunk start (the proprio)
  Eigen::MatrixXd future;       ///< [H, 96] rows k+1 … k+H as recorded; H ≥ the executed steps
  std::string text;             ///< the instruction (task label)
};

/// What a predictor is given for one window: the state, the row before it (constant-velocity
/// extrapolation needs two rows), the instruction, and the window's index in the evaluated set (so
/// a caller can look up per-window caches such as text embeddings). Views into the window.
struct observation {
  const Eigen::RowVectorXd& previous;
  const Eigen::RowVectorXd& state;
  std::string_view text;
  std::size_t window;
};

/// A deterministic chunk predictor: observation → [H, 96] un-normalized chunk (rows k+1 … k+H).
template <class P>
concept ChunkPredictor = requires(P& p, const observation& o) {
  { p(o) } -> std::convertible_to<Eigen::MatrixXd>;
};

/// A sampling chunk predictor: (observation, seed) → [H, 96] chunk drawn from the noise of `seed`
/// (the trainer plugs in the MoT's 20-step Euler sampler; the reference deploys seed 42).
template <class P>
concept SeededChunkPredictor = requires(P& p, const observation& o, std::uint64_t seed) {
  { p(o, seed) } -> std::convertible_to<Eigen::MatrixXd>;
};

/// Throws wbwam::error unless `w` has rows of 96 dims, at least `min_future` future rows and only
/// finite numbers; `what` names the window in the message.
inline void check_window(const demo_window& w, index_t min_future, std::string_view what);

}  // namespace wbwam::eval

#include "wbwam/eval/detail/observation_impl.hpp"
