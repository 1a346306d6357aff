// SPDX-License-Identifier: BSD-3-Clause
// Demonstration windows (eval/observation.hpp) cut from episodes (data/episode.hpp), for the
// evaluator and the nearest-neighbour baseline (docs/eval.md "Windows from episodes"):
//
//   window at row k of an episode of N rows:  previous = row max(k − 1, 0), state = row k,
//                                             future = rows k+1 … k+H (all real rows: k + H ≤ N − 1),
//                                             text = the episode's text
//
// Rows are the episode's rows as stored (un-normalized, float → double); masks are not applied (the
// evaluator scores the body joints, which every body source annotates).
#pragma once

#include <span>
#include <vector>

#include "wbwam/data/episode.hpp"
#include "wbwam/data/windows.hpp"
#include "wbwam/eval/observation.hpp"

namespace wbwam::eval {

/// The starts k = 0, stride, 2·stride, … with k + future ≤ N − 1 of every episode (in order).
/// Throws wbwam::error for future < 1 or stride < 1.
inline std::vector<data::window_ref> window_starts(std::span<const data::episode> episodes, index_t future,
                                                   index_t stride = 1);

/// The windows of `refs` with `future` recorded rows each. Throws wbwam::error naming the window for
/// an episode index out of range or a start without `future` real rows after it.
inline std::vector<demo_window> demo_windows(std::span<const data::episode> episodes,
                                             std::span<const data::window_ref> refs, index_t future);

/// window_starts then demo_windows.
inline std::vector<demo_window> demo_windows(std::span<const data::episode> episodes, index_t future,
                                             index_t stride = 1) {
  const auto refs = window_starts(episodes, future, stride);
  return demo_windows(episodes, refs, future);
}

}  // namespace wbwam::eval

#include "wbwam/eval/detail/episode_windows_impl.hpp"
