// SPDX-License-Identifier: BSD-3-Clause
// Mask-aware statistics of a [N, T, W] data set, and step-wise statistics pooled directly from
// episodes the way the WB-WAM reference does (`training/src/wbwam/datasets/wb_stats.py`).
// Cold code: allocates, sorts.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/normalize/stats.hpp"

namespace wbwam {

/// How the q-quantile of n valid values v₍₀₎ ≤ … ≤ v₍ₙ₋₁₎ is estimated.
enum class quantile_method {
  /// The reference's (`wb_stats.py` `_quantile_indices` + `np.partition`): the order statistic
  /// v₍ₖ₎, k = min(⌊q·(n − 1)⌋, n − 1) (q·(n − 1) in double, truncated like Python's int()).
  order_statistic,
  /// numpy's default `np.quantile` ("linear", type 7): h = (n − 1)·q, v₍⌊h⌋₎ + (h − ⌊h⌋)(v₍⌊h⌋+1₎ − v₍⌊h⌋₎).
  linear,
};

/// What `compute_stats` / `pooled_step_stats` should produce.
struct stats_options {
  norm_mode mode = norm_mode::q01_q99;  ///< stored with the stats (the reference default)
  bool step_wise = true;                ///< [T, D] (reference `use_stepwise_action_norm`) or [D]
  index_t dim = -1;                     ///< stats width D: the first D columns (-1: all W columns)
  std::string layout;                   ///< layout name stored with the stats, e.g. "g1_wuji"
  quantile_method quantile = quantile_method::order_statistic;  ///< the reference's by default
  /// A (t, d) or d without a single valid entry: true (default, the reference's `_masked_stats_2d`)
  /// gives it all-zero stats — every mode then passes it through (a degenerate range maps
  /// y = x − 0) — so a body-only source can store [T, 72]-wide stats; false makes it an error.
  bool zero_when_empty = true;
};

/// q-quantile of sorted values by `quantile_method::linear`. `sorted` must be non-empty and ascending.
inline double quantile_linear(std::span<const double> sorted, double q);

/// q-quantile of sorted values by `quantile_method::order_statistic`: sorted[min(⌊q·(n−1)⌋, n−1)].
inline double quantile_order_statistic(std::span<const double> sorted, double q);

/// Dispatch on `method`.
inline double quantile_of(std::span<const double> sorted, double q, quantile_method method);

/// Statistics of `data` ([N, T, W]: N windows of T chunk indices) over the entries where `mask` is 1.
/// Masked entries (mask 0) never enter a quantile, a min/max or a mean. Step-wise stats pool the N
/// windows per (t, d); per-dim stats pool all N·T rows per d. Every table is filled (min, max, mean,
/// population std (ddof 0), and by `options.quantile` q01/q99, q001/q999, q0001/q9999,
/// q00001/q99999), whatever the mode. A (t, d) or d with no valid entry: see `zero_when_empty`.
/// Errors: mask shape ≠ data shape, mask entries other than 0/1, non-finite valid data, dim > W.
template <TensorBackend Backend>
normalization_stats compute_stats(typename Backend::const_view data,
                                  typename Backend::const_view mask,
                                  const stats_options& options = {});

/// The same with every entry valid.
template <TensorBackend Backend>
normalization_stats compute_stats(typename Backend::const_view data, const stats_options& options = {});

/// One data set's rows for `pooled_step_stats`: the episodes' rows [N_e, W] in order, and optionally
/// one 0/1 validity mask per episode of the same shape (1 = valid; empty: every entry valid).
struct episode_rows {
  std::vector<normalization_stats::table> values;
  std::vector<normalization_stats::table> masks;
};

/// Step-wise stats [T, D] pooled from episodes exactly as the reference pools them
/// (`wb_stats.py` `_action_stats_from_arrays`, `_downsampled_action_indices`, `_downsampled_action_step`):
/// the episodes' rows are concatenated (row g = global index), window starts are g = 0, r, 2r, … over
/// the concatenation (r = `downsample_rate`, the reference's `stats_downsample_rate`; r = 1: every row),
/// and chunk index s pools row g + s of every start g whose episode still has that row
/// (g + s < end of g's episode) — rows past an episode's end are left out, not clamped.
/// With `options.step_wise = false` the per-dim [D] stats pool the start rows g themselves (the
/// reference's `global_*` stats). Masked entries, empty (t, d), quantiles: as in `compute_stats`.
/// Errors: no episodes, horizon < 1, rate < 1, widths that differ, a mask of another shape, mask
/// entries other than 0/1, non-finite valid data, dim > W.
inline normalization_stats pooled_step_stats(const episode_rows& episodes,
                                             index_t horizon,
                                             index_t downsample_rate = 1,
                                             const stats_options& options = {});

}  // namespace wbwam

#include "wbwam/normalize/detail/compute_stats_impl.hpp"
