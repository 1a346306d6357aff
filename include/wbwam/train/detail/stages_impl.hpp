// SPDX-License-Identifier: BSD-3-Clause
// Implementation of train/stages.hpp.
#pragma once

#include <chrono>
#include <memory>
#include <utility>

#include "wbwam/train/stages.hpp"

namespace wbwam::train {

template <class Scalar>
std::vector<stage_outcome> run_stages(std::vector<stage_plan> plans, const model::mot_config& model,
                                      const trainer_options& options, const std::string& init_checkpoint) {
  WBWAM_CHECK(!plans.empty(), "run_stages: expected at least one stage, got none");
  std::vector<stage_outcome> out;
  std::string from = init_checkpoint;
  for (auto& plan : plans) {
    const auto t0 = std::chrono::steady_clock::now();
    stage_outcome o;
    o.name = plan.name;
    o.initialized_from = from;
    try {
      std::unique_ptr<trainer<Scalar>> t =
          from.empty()
              ? std::make_unique<trainer<Scalar>>(plan.config, model, std::move(plan.episodes), plan.out_dir, options)
              : std::make_unique<trainer<Scalar>>(typename trainer<Scalar>::initialize_from{from}, plan.config, model,
                                                  std::move(plan.episodes), plan.out_dir, options);
      o.parameters = static_cast<long>(t->parameters().numel());
      if (options.progress != nullptr) {
        std::fprintf(options.progress, "%s (%s): %ld steps, batch %d, %ld parameters, from %s -> %s\n", o.name.c_str(),
                     std::string(to_string(plan.config.stage)).c_str(), t->total_steps(), plan.config.batch_size,
                     o.parameters, from.empty() ? "the seeded initialisation" : from.c_str(), plan.out_dir.c_str());
        std::fflush(options.progress);
      }
      o.steps = t->run(t->total_steps());
      o.checkpoint = t->checkpoint_path(t->step_count());
    } catch (const wbwam::error& e) {
      WBWAM_CHECK(false, "run_stages: ", plan.name, ": ", e.what());
    }
    o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    from = o.checkpoint;
    out.push_back(std::move(o));
  }
  return out;
}

}  // namespace wbwam::train
