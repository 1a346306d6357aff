// SPDX-License-Identifier: BSD-3-Clause
// Mask-aware statistics of a [N, T, W] data set (cold: allocates, sorts).
#pragma once

#include <span>
#include <string>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/normalize/stats.hpp"

namespace wbwam {

/// What `compute_stats` should produce.
struct stats_options {
  norm_mode mode = norm_mode::q01_q99;  ///< stored with the stats (the reference default)
  bool step_wise = true;                ///< [T, D] (reference `use_stepwise_action_norm`) or [D]
  index_t dim = -1;                     ///< stats width D: the first D columns (-1: all W columns)
  std::string layout;                   ///< layout name stored with the stats, e.g. "g1_wuji"
};

/// q-quantile of sorted values, numpy's default ("linear", type 7): h = (n − 1)·q,
/// Q = v[⌊h⌋] + (h − ⌊h⌋)·(v[⌊h⌋ + 1] − v[⌊h⌋]). `sorted` must be non-empty and ascending.
inline double quantile_linear(std::span<const double> sorted, double q);

/// Statistics of `data` ([N, T, W]: N windows of T chunk indices) over the entries where `mask` is 1.
/// Masked entries (mask 0) never enter a quantile, a min/max or a mean. Step-wise stats pool the N
/// windows per (t, d); per-dim stats pool all N·T rows per d. Every table is filled (min, max, mean,
/// population std (ddof 0), and with `quantile_linear` q01/q99, q001/q999, q0001/q9999, q00001/q99999),
/// whatever the mode.
/// Errors: mask shape ≠ data shape, mask entries other than 0/1, non-finite valid data, dim > W, and a
/// (t, d) or d without a single valid entry (the error names it: stats there would be invented).
template <TensorBackend Backend>
normalization_stats compute_stats(typename Backend::const_view data,
                                  typename Backend::const_view mask,
                                  const stats_options& options = {});

/// The same with every entry valid.
template <TensorBackend Backend>
normalization_stats compute_stats(typename Backend::const_view data, const stats_options& options = {});

}  // namespace wbwam

#include "wbwam/normalize/detail/compute_stats_impl.hpp"
