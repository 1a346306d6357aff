// SPDX-License-Identifier: BSD-3-Clause
// The verdict of issue 11 on an evaluation table (docs/eval.md "A policy against the baselines"):
// does a policy entry beat every baseline entry in joint RMSE and FK link error (both lower) with a
// higher success rate. Strict comparisons: a tie is not a win.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "wbwam/eval/metrics.hpp"

namespace wbwam::eval {

/// One policy entry against every baseline entry of a table.
struct baseline_comparison {
  std::string baseline;
  bool joint_rmse = false, link_error = false, success_rate = false;  ///< strictly better on each
};
struct verdict {
  std::vector<baseline_comparison> against;
  bool beats_all = false;  ///< strictly better on all three metrics against every baseline
};

/// Compares the entry at `index` (a policy) with every entry of kind "baseline". Throws wbwam::error
/// for an index out of range or a table without a baseline.
inline verdict compare_with_baselines(const evaluation_table& table, std::size_t index);

/// "beats all three baselines on joint RMSE, FK link error and success rate", or what it does not
/// beat, one clause per baseline (e.g. "nearest neighbour: not on joint RMSE, success rate").
inline std::string describe(const verdict& v);

}  // namespace wbwam::eval

#include "wbwam/eval/detail/verdict_impl.hpp"
