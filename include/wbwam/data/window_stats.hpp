// SPDX-License-Identifier: BSD-3-Clause
// Mask-aware normalization statistics over the windows of a set of episodes, pooled as the reference
// does (WB-WaM/WB-WAM-Official training/src/wbwam/datasets/wb_stats.py, `_action_stats_from_arrays`,
// `_state_stats_from_arrays`, `_downsampled_action_indices`, `_masked_stats_2d`; flow-matching.md
// §b.10 "Quantiles"), in wbwam's single pose stream (archive row i = state row i, action row i =
// row i + 1, archive length L = N − 1 per episode):
//
//   bases    g = 0, r, 2r, … over the concatenated archive rows of the listed episodes (r = downsample,
//            reference `stats_downsample_rate`), local index i in its episode;
//   action   chunk index s pools rows[i + 1 + s] of every base with i + s < L (real rows only: tails
//            are not padded into the stats), where the row's mask is 1 → step-wise tables [32, D];
//   state    pools rows[i] of every base (every r-th archive state), where the mask is 1 → [1, D];
//   tables   min, max, mean, population std (ddof 0), and every quantile pair as the order statistic
//            at index ⌊q (n − 1)⌋ of the sorted valid values (np.partition, not interpolated);
//            a column without a valid value gets all-zero stats (it then passes through), as the
//            reference.
#pragma once

#include <span>

#include "wbwam/data/windows.hpp"
#include "wbwam/normalize/compute_stats.hpp"
#include "wbwam/normalize/stats.hpp"

namespace wbwam::data {

struct window_stats_options {
  norm_mode mode = norm_mode::q01_q99;  ///< stored with the stats (reference default)
  index_t dim = 72;                     ///< stats width: the 72 semantic dims (padding passes through)
  index_t downsample = 1;               ///< reference stats_downsample_rate (10 mid-train, 1 post-train)
  std::string layout = "g1_wuji";
};

struct window_stats {
  normalization_stats action;  ///< step-wise [32, dim]
  normalization_stats state;   ///< per-dim [1, dim]
};

/// Statistics of the listed episodes (all when `subset` is empty; e.g. a split's train list).
inline window_stats compute_window_stats(std::span<const episode> episodes, std::span<const std::size_t> subset = {},
                                         const window_stats_options& options = {});

/// The same with the actions in representation `rep` (data/action_representation.hpp): chunk index
/// s of base i pools rows[i + 1 + s] − rows[i] on the relative dims (valid where both rows' masks
/// are 1), the raw row elsewhere — the stats of the windows assemble_batch(…, rep, …) normalizes.
/// The state stats are the representation's too (the raw state rows). `absolute_actions` (and an
/// absolute run-time representation) gives exactly the stats above. The relative pooling uses
/// compute_stats per chunk index, one [bases, 1, dim] table at a time.
template <ActionRepresentation R>
window_stats compute_window_stats(std::span<const episode> episodes, std::span<const std::size_t> subset,
                                  const window_stats_options& options, const R& rep);

}  // namespace wbwam::data

#include "wbwam/data/detail/window_stats_impl.hpp"
