// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "wbwam/backend/eigen.hpp"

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

template <ActionRepresentation R>
window_stats compute_window_stats(std::span<const episode> episodes, std::span<const std::size_t> subset,
                                  const window_stats_options& o, const R& rep) {
  window_stats out = compute_window_stats(episodes, subset, o);
  if (rep.relative_ranges().empty()) return out;
  for (const dim_range& r : rep.relative_ranges())
    WBWAM_CHECK(r.first >= 0 && r.first < r.last && r.last <= row_dim, "compute_window_stats: representation '",
                rep.name(), "': relative dims [", r.first, ", ", r.last, ") outside a row of ", row_dim, " dims");
  std::vector<std::size_t> list(subset.begin(), subset.end());
  if (list.empty())
    for (std::size_t i = 0; i < episodes.size(); ++i) list.push_back(i);
  // The bases g = 0, r, 2r, … over the concatenated archive rows (L = N − 1 per episode), as the
  // absolute pooling: (episode, local row i, archive rows left L − i).
  struct base {
    std::size_t episode;
    index_t i, left;
  };
  std::vector<base> bases;
  index_t g = 0, begin = 0;
  for (std::size_t e : list) {
    const index_t L = episodes[e].frames() - 1;
    for (; g < begin + L; g += o.downsample) bases.push_back({e, g - begin, begin + L - g});
    begin += L;
  }
  std::vector<std::uint8_t> relative(static_cast<std::size_t>(o.dim), 0);
  for (const dim_range& r : rep.relative_ranges())
    for (index_t d = r.first; d < std::min(r.last, o.dim); ++d) relative[static_cast<std::size_t>(d)] = 1;
  const auto n = static_cast<index_t>(bases.size());
  std::vector<double> values(static_cast<std::size_t>(n * o.dim)), valid(values.size());
  stats_options so;
  so.mode = o.mode;
  so.dim = o.dim;
  so.layout = o.layout;
  normalization_stats& a = out.action;
  for (index_t s = 0; s < action_horizon; ++s) {
    for (index_t b = 0; b < n; ++b) {
      const base& x = bases[static_cast<std::size_t>(b)];
      const episode& e = episodes[x.episode];
      for (index_t d = 0; d < o.dim; ++d) {
        const auto at = static_cast<std::size_t>(b * o.dim + d);
        const bool inside = s < x.left;  // row i + 1 + s exists
        const index_t row = x.i + 1 + s;
        bool ok = inside && e.mask(row, d) != 0;
        double v = ok ? static_cast<double>(e.rows(row, d)) : 0.0;
        if (ok && relative[static_cast<std::size_t>(d)]) {
          ok = e.mask(x.i, d) != 0;
          v = ok ? v - static_cast<double>(e.rows(x.i, d)) : 0.0;
        }
        values[at] = v;
        valid[at] = ok ? 1.0 : 0.0;
      }
    }
    const shape3 sh{n, 1, o.dim};
    const normalization_stats one = compute_stats<eigen_backend<double>>(
        eigen_backend<double>::map(values.data(), sh), eigen_backend<double>::map(valid.data(), sh), so);
    a.min.row(s) = one.min.row(0);
    a.max.row(s) = one.max.row(0);
    a.mean.row(s) = one.mean.row(0);
    a.std.row(s) = one.std.row(0);
    a.q01.row(s) = one.q01.row(0);
    a.q99.row(s) = one.q99.row(0);
    a.q001.row(s) = one.q001.row(0);
    a.q999.row(s) = one.q999.row(0);
    a.q0001.row(s) = one.q0001.row(0);
    a.q9999.row(s) = one.q9999.row(0);
    a.q00001.row(s) = one.q00001.row(0);
    a.q99999.row(s) = one.q99999.row(0);
  }
  return out;
}

}  // namespace wbwam::data
