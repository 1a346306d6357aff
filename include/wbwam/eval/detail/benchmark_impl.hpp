// SPDX-License-Identifier: BSD-3-Clause
// Implementation of eval/benchmark.hpp.
#pragma once

#include <utility>

#include "wbwam/eval/benchmark.hpp"

namespace wbwam::eval {

template <SeededChunkPredictor P, KinematicModel Model>
evaluation_table evaluate_against_baselines(evaluator<Model>& ev, std::span<const demo_window> held_out,
                                            std::span<const demo_window> training, P&& policy,
                                            std::string policy_name, std::string split) {
  evaluation_table t = ev.make_table(std::move(split));
  const sampled_metrics p = ev.evaluate_sampled(held_out, policy, std::move(policy_name));
  t.entries.insert(t.entries.end(), {p.single, p.chunk_mean, p.seed_mean});
  const index_t h = ev.options().horizon;
  t.entries.push_back(ev.evaluate(held_out, hold_pose{h}, "hold pose"));
  t.entries.push_back(ev.evaluate(held_out, constant_velocity{h}, "constant velocity"));
  nearest_neighbour::options nn;
  nn.horizon = h;
  t.entries.push_back(ev.evaluate(held_out, nearest_neighbour(training, nn), "nearest neighbour"));
  return t;
}

}  // namespace wbwam::eval
