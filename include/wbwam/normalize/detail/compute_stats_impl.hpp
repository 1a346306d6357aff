// SPDX-License-Identifier: BSD-3-Clause
// Implementation of quantile_linear and compute_stats.
#pragma once

#include <algorithm>
#include <cmath>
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

namespace detail {

/// Fills row r, column d of every table from the values in `v` (sorted in place).
inline void fill_stats_entry(normalization_stats& s, index_t r, index_t d, std::vector<double>& v) {
  std::sort(v.begin(), v.end());
  const auto n = static_cast<double>(v.size());
  double mean = 0.0;
  for (double x : v) mean += x;
  mean /= n;
  double ss = 0.0;
  for (double x : v) ss += (x - mean) * (x - mean);
  s.min(r, d) = v.front();
  s.max(r, d) = v.back();
  s.mean(r, d) = mean;
  s.std(r, d) = std::sqrt(ss / n);
  s.q01(r, d) = quantile_linear(v, 0.01);
  s.q99(r, d) = quantile_linear(v, 0.99);
  s.q001(r, d) = quantile_linear(v, 0.001);
  s.q999(r, d) = quantile_linear(v, 0.999);
  s.q0001(r, d) = quantile_linear(v, 0.0001);
  s.q9999(r, d) = quantile_linear(v, 0.9999);
  s.q00001(r, d) = quantile_linear(v, 0.00001);
  s.q99999(r, d) = quantile_linear(v, 0.99999);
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
  normalization_stats s;
  s.mode = opt.mode;
  s.layout = opt.layout;
  s.horizon = opt.step_wise ? sh.horizon : 0;
  s.dim = dim;
  const index_t rows = s.rows();
  for_each_table(s, [&](const char*, normalization_stats::table& t, bool) { t.setZero(rows, dim); });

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
      WBWAM_CHECK(!values.empty(), "compute_stats: expected at least one valid (unmasked) entry for ",
                  opt.step_wise ? "chunk index " : "", opt.step_wise ? std::to_string(r) : std::string(),
                  opt.step_wise ? ", " : "", "dim ", d, ", got none");
      fill_stats_entry(s, r, d, values);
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

}  // namespace wbwam
