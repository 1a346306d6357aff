// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <vector>

#include "wbwam/data/window_stats.hpp"

namespace wbwam::data {

// Both tables are normalize/'s pooled_step_stats (the reference's pooling, order-statistic
// quantiles, zero stats for empty columns) over the episodes' archive streams: the actions are rows
// 1 … N − 1 of each episode (action row i = row i + 1), the states rows 0 … N − 2, so that start g of
// the concatenation pools action row i + 1 + s while i + s < L and state row i, with L = N − 1.
inline window_stats compute_window_stats(std::span<const episode> episodes, std::span<const std::size_t> subset,
                                         const window_stats_options& o) {
  WBWAM_CHECK(o.dim >= 1 && o.dim <= row_dim, "compute_window_stats: dim: expected 1 ..= ", row_dim, ", got ", o.dim);
  WBWAM_CHECK(o.downsample >= 1, "compute_window_stats: downsample: expected >= 1, got ", o.downsample);
  std::vector<std::size_t> list(subset.begin(), subset.end());
  if (list.empty())
    for (std::size_t i = 0; i < episodes.size(); ++i) list.push_back(i);
  episode_rows actions, states;
  for (std::size_t i : list) {
    WBWAM_CHECK(i < episodes.size(), "compute_window_stats: episode ", i, " out of range (", episodes.size(), ")");
    const episode& e = episodes[i];
    const index_t L = e.frames() - 1;
    actions.values.push_back(e.rows.bottomRows(L).cast<double>());
    actions.masks.push_back(e.mask.bottomRows(L).cast<double>());
    states.values.push_back(e.rows.topRows(L).cast<double>());
    states.masks.push_back(e.mask.topRows(L).cast<double>());
  }
  stats_options so;
  so.mode = o.mode;
  so.dim = o.dim;
  so.layout = o.layout;
  window_stats out{pooled_step_stats(actions, action_horizon, o.downsample, so), {}};
  so.step_wise = false;
  out.state = pooled_step_stats(states, 1, o.downsample, so);
  return out;
}

}  // namespace wbwam::data
