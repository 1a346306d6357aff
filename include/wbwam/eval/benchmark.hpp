// SPDX-License-Identifier: BSD-3-Clause
// The whole comparison of issue 11 as one call (docs/eval.md "A policy against the baselines"): a
// sampling policy (the reference's seed-42 chunk, the mean of K chunks, the mean over K seeds) and
// the three baselines (hold pose, constant velocity, nearest neighbour over the training windows,
// re-anchored, same instruction) on the same held-out windows, into one evaluation table. The
// verdict on such a table is eval/verdict.hpp.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "wbwam/eval/baselines.hpp"
#include "wbwam/eval/evaluate.hpp"
#include "wbwam/eval/verdict.hpp"

namespace wbwam::eval {

/// The table: policy rows first (`policy_name` with sampling "seed 42", "mean of K chunks …",
/// "mean over K seeds …"), then "hold pose", "constant velocity", "nearest neighbour". `training`
/// windows need `options.horizon` future rows (the nearest neighbour returns a whole chunk).
template <SeededChunkPredictor P, KinematicModel Model>
evaluation_table evaluate_against_baselines(evaluator<Model>& ev, std::span<const demo_window> held_out,
                                            std::span<const demo_window> training, P&& policy,
                                            std::string policy_name, std::string split);

}  // namespace wbwam::eval

#include "wbwam/eval/detail/benchmark_impl.hpp"
