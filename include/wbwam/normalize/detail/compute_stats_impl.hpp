// SPDX-License-Identifier: BSD-3-Clause
// Implementation of the quantile estimators, compute_stats and pooled_step_stats.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "wbwam/config.hpp"
#include "wbwam/core/scalar.hpp"

namespace wbwam {

inline double quantile_linear(std::span<const double> sorted, double q) {
  WBWAM_CHECK(!sorted.empty(), "quantile_linear: expected at least one value, got none");
  WBWAM_CHECK(q >= 0.0 && q <= 1.0, "quantile_linear: expected q in [0, 1], got ", q);
  const double h = static_cast<double>(sorted.size() - 1) * q;
  const double lo = std::floor(h);
  const auto i = static_cast<std::size_t>(lo);
  if (i + 1 >= sorted.size()) return sorted.back();
  return sorted[i] + (h - lo) * (sorted[i + 1] - sorted[i]);
}

inline double quantile_order_statistic(std::span<const double> sorted, double q) {
  WBWAM_CHECK(!sorted.empty(), "quantile_order_statistic: expected at least one value, got none");
  WBWAM_CHECK(q >= 0.0 && q <= 1.0, "quantile_order_statistic: expected q in [0, 1], got ", q);
  // int(q * (count - 1)), clamped to [0, count - 1], as `_quantile_indices` computes it.
  const auto k = static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1));
  return sorted[std::min(k, sorted.size() - 1)];
}

inline double quantile_of(std::span<const double> sorted, double q, quantile_method method) {
  return method == quantile_method::linear ? quantile_linear(sorted, q) : quantile_order_statistic(sorted, q);
}

namespace detail {

/// Fills row r, column d of every table from the values in `v` (sorted in place); zeros when `v` is
/// empty and the options allow it (`what` names the entry in the error otherwise).
inline void fill_stats_entry(normalization_stats& s,
                             index_t r,
                             index_t d,
                             std::vector<double>& v,
                             const stats_options& opt,
                             const std::string& what) {
  if (v.empty()) {
    WBWAM_CHECK(opt.zero_when_empty, "compute_stats: expected at least one valid (unmasked) entry for ", what,
                ", got none (stats_options::zero_when_empty = true stores zero stats instead)");
    for_each_table(s, [&](const char*, normalization_stats::table& t, bool) { t(r, d) = 0.0; });
    return;
  }
  std::sort(v.begin(), v.end());
  const auto n = static_cast<double>(v.size());
  double mean = 0.0;
  for (double x : v) mean += x;
  mean /= n;
  double ss = 0.0;
  for (double x : v) ss += (x - mean) * (x - mean);
  const quantile_method m = opt.quantile;
  s.min(r, d) = v.front();
  s.max(r, d) = v.back();
  s.mean(r, d) = mean;
  s.std(r, d) = std::sqrt(ss / n);
  s.q01(r, d) = quantile_of(v, 0.01, m);
  s.q99(r, d) = quantile_of(v, 0.99, m);
  s.q001(r, d) = quantile_of(v, 0.001, m);
  s.q999(r, d) = quantile_of(v, 0.999, m);
  s.q0001(r, d) = quantile_of(v, 0.0001, m);
  s.q9999(r, d) = quantile_of(v, 0.9999, m);
  s.q00001(r, d) = quantile_of(v, 0.00001, m);
  s.q99999(r, d) = quantile_of(v, 0.99999, m);
}

inline normalization_stats empty_stats_of(const stats_options& opt, index_t horizon, index_t dim) {
  normalization_stats s;
  s.mode = opt.mode;
  s.layout = opt.layout;
  s.horizon = horizon;
  s.dim = dim;
  const index_t rows = s.rows();
  for_each_table(s, [&](const char*, normalization_stats::table& t, bool) { t.setZero(rows, dim); });
  return s;
}

inline std::string entry_name(bool step_wise, index_t r, index_t d) {
  return step_wise ? concat("chunk index ", r, ", dim ", d) : concat("dim ", d);
}

template <TensorBackend Backend, bool Masked>
normalization_stats compute_stats_impl(typename Backend::const_view data,
                                       typename Backend::const_view mask,
                                       const stats_options& opt) {
  const shape3 sh = Backend::shape(data);
  if constexpr (Masked) check_shape(Backend::shape(mask), sh, "compute_stats mask");
  const index_t dim = opt.dim < 0 ? sh.dim : opt.dim;
  WBWAM_CHECK(dim <= sh.dim, "compute_stats: expected a stats width of at most the data width ", sh.dim, ", got ", dim);
  WBWAM_CHECK(sh.batch > 0 && sh.horizon > 0 && dim > 0, "compute_stats: expected a non-empty [N, T, D] data set, got ",
              sh);
  if constexpr (Masked) {
    for (index_t b = 0; b < sh.batch; ++b)
      for (index_t t = 0; t < sh.horizon; ++t)
        for (index_t d = 0; d < dim; ++d) {
          const double m = value_of(Backend::at(mask, b, t, d));
          WBWAM_CHECK(m == 0.0 || m == 1.0, "compute_stats mask: expected 0 or 1, got ", m, " at [", b, ", ", t, ", ",
                      d, "]");
        }
  }
  normalization_stats s = empty_stats_of(opt, opt.step_wise ? sh.horizon : 0, dim);
  const index_t rows = s.rows();

  std::vector<double> values;
  values.reserve(static_cast<std::size_t>(opt.step_wise ? sh.batch : sh.batch * sh.horizon));
  auto collect = [&](index_t b, index_t t, index_t d) {
    if constexpr (Masked)
      if (value_of(Backend::at(mask, b, t, d)) == 0.0) return;
    const double x = value_of(Backend::at(data, b, t, d));
    WBWAM_CHECK(std::isfinite(x), "compute_stats: expected finite data, got ", x, " at [", b, ", ", t, ", ", d, "]");
    values.push_back(x);
  };
  for (index_t r = 0; r < rows; ++r) {
    for (index_t d = 0; d < dim; ++d) {
      values.clear();
      for (index_t b = 0; b < sh.batch; ++b) {
        if (opt.step_wise) {
          collect(b, r, d);
        } else {
          for (index_t t = 0; t < sh.horizon; ++t) collect(b, t, d);
        }
      }
      fill_stats_entry(s, r, d, values, opt, entry_name(opt.step_wise, r, d));
    }
  }
  return s;
}

}  // namespace detail

template <TensorBackend Backend>
normalization_stats compute_stats(typename Backend::const_view data,
                                  typename Backend::const_view mask,
                                  const stats_options& options) {
  return detail::compute_stats_impl<Backend, true>(data, mask, options);
}

template <TensorBackend Backend>
normalization_stats compute_stats(typename Backend::const_view data, const stats_options& options) {
  return detail::compute_stats_impl<Backend, false>(data, data, options);
}

inline normalization_stats pooled_step_stats(const episode_rows& episodes,
                                             index_t horizon,
                                             index_t downsample_rate,
                                             const stats_options& opt) {
  const auto& ep = episodes.values;
  WBWAM_CHECK(!ep.empty(), "pooled_step_stats: expected at least one episode, got none");
  WBWAM_CHECK(horizon >= 1, "pooled_step_stats: expected a window length (horizon) >= 1, got ", horizon);
  WBWAM_CHECK(downsample_rate >= 1, "pooled_step_stats: expected a downsample rate >= 1, got ", downsample_rate);
  const bool masked = !episodes.masks.empty();
  WBWAM_CHECK(!masked || episodes.masks.size() == ep.size(), "pooled_step_stats: expected one mask per episode (",
              ep.size(), "), got ", episodes.masks.size());
  const index_t width = ep.front().cols();
  std::vector<index_t> ends;  // exclusive global end row of each episode
  index_t total = 0;
  for (std::size_t e = 0; e < ep.size(); ++e) {
    WBWAM_CHECK(ep[e].cols() == width, "pooled_step_stats: expected every episode ", width, " columns wide, episode ",
                e, " has ", ep[e].cols());
    if (masked) {
      const auto& m = episodes.masks[e];
      WBWAM_CHECK(m.rows() == ep[e].rows() && m.cols() == width, "pooled_step_stats: mask of episode ", e,
                  ": expected shape [", ep[e].rows(), ", ", width, "], got [", m.rows(), ", ", m.cols(), "]");
      for (index_t i = 0; i < m.size(); ++i)
        WBWAM_CHECK(m.data()[i] == 0.0 || m.data()[i] == 1.0, "pooled_step_stats: mask of episode ", e,
                    ": expected 0 or 1, got ", m.data()[i], " at [", i / width, ", ", i % width, "]");
    }
    total += ep[e].rows();
    ends.push_back(total);
  }
  const index_t dim = opt.dim < 0 ? width : opt.dim;
  WBWAM_CHECK(dim >= 1 && dim <= width, "pooled_step_stats: expected a stats width in [1, ", width, "], got ", dim);

  // Window starts g = 0, r, 2r, … over the concatenated rows, with the episode each lies in.
  struct start {
    std::size_t episode;
    index_t local;  // row inside the episode
    index_t left;   // rows of the episode from this one on (g + s is inside iff s < left)
  };
  std::vector<start> starts;
  std::size_t e = 0;
  index_t begin = 0;
  for (index_t g = 0; g < total; g += downsample_rate) {
    while (g >= ends[e]) begin = ends[e++];
    starts.push_back({e, g - begin, ends[e] - g});
  }

  normalization_stats s = detail::empty_stats_of(opt, opt.step_wise ? horizon : 0, dim);
  std::vector<double> values;
  values.reserve(starts.size());
  for (index_t r = 0; r < s.rows(); ++r) {
    const index_t step = opt.step_wise ? r : 0;
    for (index_t d = 0; d < dim; ++d) {
      values.clear();
      for (const start& st : starts) {
        if (step >= st.left) continue;  // past the end of the start's episode: not pooled
        const index_t row = st.local + step;
        if (masked && episodes.masks[st.episode](row, d) == 0.0) continue;
        const double x = ep[st.episode](row, d);
        WBWAM_CHECK(std::isfinite(x), "pooled_step_stats: expected finite data, got ", x, " in episode ", st.episode,
                    " at [", row, ", ", d, "]");
        values.push_back(x);
      }
      detail::fill_stats_entry(s, r, d, values, opt, detail::entry_name(opt.step_wise, r, d));
    }
  }
  return s;
}

}  // namespace wbwam
