// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "wbwam/data/window_stats.hpp"

namespace wbwam::data {

inline double order_statistic(std::span<const double> sorted, double q) {
  WBWAM_CHECK(!sorted.empty(), "order_statistic: expected a non-empty sample");
  const auto k = static_cast<std::size_t>(std::floor(q * static_cast<double>(sorted.size() - 1)));
  return sorted[std::min(k, sorted.size() - 1)];
}

namespace detail {

/// Fills row `r` of every table of `s` from the valid values of each column (`cols[d]`).
inline void fill_stats_row(normalization_stats& s, index_t r, std::vector<std::vector<double>>& cols) {
  struct q_table {
    normalization_stats::table* t;
    double q;
  };
  const q_table qs[] = {{&s.q01, 0.01},    {&s.q99, 0.99},      {&s.q001, 0.001},     {&s.q999, 0.999},
                        {&s.q0001, 0.0001}, {&s.q9999, 0.9999}, {&s.q00001, 0.00001}, {&s.q99999, 0.99999}};
  for (index_t d = 0; d < s.dim; ++d) {
    auto& v = cols[static_cast<std::size_t>(d)];
    if (v.empty()) continue;  // zero stats (tables were zero-initialised)
    std::sort(v.begin(), v.end());
    double sum = 0;
    for (double x : v) sum += x;
    const double mean = sum / static_cast<double>(v.size());
    double ss = 0;
    for (double x : v) ss += (x - mean) * (x - mean);
    s.min(r, d) = v.front();
    s.max(r, d) = v.back();
    s.mean(r, d) = mean;
    s.std(r, d) = std::sqrt(ss / static_cast<double>(v.size()));
    for (const auto& q : qs) (*q.t)(r, d) = order_statistic(v, q.q);
    v.clear();
  }
}

inline normalization_stats zero_stats(const window_stats_options& o, index_t rows) {
  normalization_stats s;
  s.mode = o.mode;
  s.layout = o.layout;
  s.dim = o.dim;
  s.horizon = rows > 1 ? rows : 0;
  for_each_table(s, [&](const char*, normalization_stats::table& t, bool) { t.setZero(rows, o.dim); });
  return s;
}

}  // namespace detail

inline window_stats compute_window_stats(std::span<const episode> episodes, std::span<const std::size_t> subset,
                                         const window_stats_options& o) {
  WBWAM_CHECK(o.dim >= 1 && o.dim <= row_dim, "compute_window_stats: dim: expected 1 ..= ", row_dim, ", got ", o.dim);
  WBWAM_CHECK(o.downsample >= 1, "compute_window_stats: downsample: expected >= 1, got ", o.downsample);
  std::vector<std::size_t> list(subset.begin(), subset.end());
  if (list.empty())
    for (std::size_t i = 0; i < episodes.size(); ++i) list.push_back(i);
  for (std::size_t i : list)
    WBWAM_CHECK(i < episodes.size(), "compute_window_stats: episode ", i, " out of range (", episodes.size(), ")");
  window_stats out{detail::zero_stats(o, action_horizon), detail::zero_stats(o, 1)};
  std::vector<std::vector<double>> cols(static_cast<std::size_t>(o.dim));
  // Bases: every r-th archive row of the concatenation (archive length N − 1 per episode).
  auto for_each_base = [&](auto&& f) {
    index_t g = 0;  // global archive index of the episode's first row
    for (std::size_t i : list) {
      const index_t L = episodes[i].frames() - 1;
      const index_t first = (o.downsample - g % o.downsample) % o.downsample;  // first local i with g + i ≡ 0 (mod r)
      for (index_t loc = first; loc < L; loc += o.downsample) f(episodes[i], loc, L);
      g += L;
    }
  };
  auto pool = [&](const episode& e, index_t row) {
    for (index_t d = 0; d < o.dim; ++d)
      if (e.mask(row, d) != 0) cols[static_cast<std::size_t>(d)].push_back(static_cast<double>(e.rows(row, d)));
  };
  for_each_base([&](const episode& e, index_t i, index_t) { pool(e, i); });
  detail::fill_stats_row(out.state, 0, cols);
  for (index_t s = 0; s < action_horizon; ++s) {
    for_each_base([&](const episode& e, index_t i, index_t L) {
      if (i + s < L) pool(e, i + 1 + s);
    });
    detail::fill_stats_row(out.action, s, cols);
  }
  validate(out.action);
  validate(out.state);
  return out;
}

}  // namespace wbwam::data
