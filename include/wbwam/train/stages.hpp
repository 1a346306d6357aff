// SPDX-License-Identifier: BSD-3-Clause
// Stage chaining (docs/trainer.md "Stage chaining"): WB-WAM's stages run one after the other —
// Stage I heterogeneous pre-training, Stage II task-aligned PICO mid-training, Stage III robot
// post-training with the FK loss (flow-matching.md §b.3, §b.10) — each a trainer (train/trainer.hpp)
// on its own episodes and configuration, and each stage after the first initialised from the final
// checkpoint of the stage before it (trainer::initialize_from: the MoT weights and the frozen text
// embedding; a fresh optimiser, schedule and sampler, and the stats of the stage's own episodes, as
// the reference's stages each compute the stats of their archive).
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "wbwam/data/episode.hpp"
#include "wbwam/model/mot.hpp"
#include "wbwam/train/config.hpp"
#include "wbwam/train/trainer.hpp"

namespace wbwam::train {

/// One stage of a chain: its configuration, its episodes and its output folder (checkpoints,
/// train.csv, loss.svg), and a name for the progress output ("Stage I").
struct stage_plan {
  std::string name;
  stage_config config;
  std::vector<data::episode> episodes;
  std::string out_dir;
};

/// What a stage left behind.
struct stage_outcome {
  std::string name;
  std::string checkpoint;  ///< its final checkpoint (the next stage starts from it)
  std::string initialized_from;  ///< the checkpoint it started from ("" = the seeded initialisation)
  long steps = 0;
  long parameters = 0;
  double seconds = 0;  ///< wall time of the stage (construction, steps, checkpoints, curves)
};

/// Runs `plans` in order with the MoT `model`. The first stage starts from `config.seed`'s
/// initialisation, or from `init_checkpoint` when it is not empty; every later stage from the
/// previous stage's final checkpoint. `options.progress` also gets one header line per stage.
/// Throws wbwam::error for an empty plan list or whatever a stage throws (naming the stage).
template <class Scalar = float>
std::vector<stage_outcome> run_stages(std::vector<stage_plan> plans, const model::mot_config& model,
                                      const trainer_options& options = {}, const std::string& init_checkpoint = {});

}  // namespace wbwam::train

#include "wbwam/train/detail/stages_impl.hpp"
