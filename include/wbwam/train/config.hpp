// SPDX-License-Identifier: BSD-3-Clause
// Stage configurations of the WB-WAM trainer as YAML files (docs/trainer.md), parsed strictly with
// yaml-cpp (link wbwam::yaml): every key is known, typed and range-checked, and an error names the
// key, the file, the line and the column. Keys that a file leaves out take the reference's value for
// its stage (flow-matching.md §b.3, §b.10; WB-WAM `training/configs/train.yaml`,
// `wb_task/_base/{midtrain,posttrain}.yaml`, `model/wbwam_optional_idm.yaml`); only `stage` and
// `steps` are required. Single keys can be overridden with `key=value` strings (the command line),
// validated the same way.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace wbwam::train {

/// The three WB-WAM training stages.
enum class stage_kind {
  pretrain,   ///< Stage I: heterogeneous pre-training (no released preset; paper 3:1:1 mixture)
  midtrain,   ///< Stage II: task-aligned human "PICO" mid-training (`_base/midtrain.yaml`)
  posttrain,  ///< Stage III: robot post-training with the FK loss (`_base/posttrain.yaml`)
};
inline std::string_view to_string(stage_kind s);

struct optimizer_config {        // AdamW (trainer.py; §b.10)
  double lr = 1e-4;              ///< peak learning rate (`learning_rate`)
  double beta1 = 0.9, beta2 = 0.95;
  double eps = 1e-8;             ///< PyTorch's AdamW default
  double weight_decay = 1e-2;    ///< (`weight_decay`)
  bool decay_only_matrices = true;  ///< no decay on 1-D parameters (WB-WAM)
  double grad_clip = 1.0;        ///< global-norm clip (`max_grad_norm`); 0 = off
  friend bool operator==(const optimizer_config&, const optimizer_config&) = default;
};

struct schedule_config {         // warm-up then cosine (_build_scheduler; §b.10)
  double warmup_fraction = 0.05;  ///< warm-up over this fraction of the steps
  double lr_floor = 0.01;         ///< the cosine decays to lr_floor · lr
  friend bool operator==(const schedule_config&, const schedule_config&) = default;
};

struct flow_config {             // §b.1
  std::string time_sampler = "shifted";      ///< "shifted" (σ = φ_s(u)), "uniform" or "logit_normal"
  double shift = 5.0;                        ///< s of the shifted sampler (`train_shift`)
  double logit_m = 0.0, logit_s = 1.0;       ///< m, s of the logit-normal sampler (not the reference's)
  std::string loss_weight = "gaussian_bump";  ///< "gaussian_bump" (the reference) or "uniform"
  friend bool operator==(const flow_config&, const flow_config&) = default;
};

struct loss_config {             // §b.1, §b.3, §b.10
  double lambda_video = 1.0, lambda_action = 1.0;
  double p_all_video = 0.5;      ///< optional-IDM mixing (`action_idm_prob`)
  bool teacher_forcing = true;   ///< the conditioning-video branch (released config: always on)
  double p_noise_cond = 0.5;     ///< P(conditioning branch noised) (`video_cond_noise_prob`)
  friend bool operator==(const loss_config&, const loss_config&) = default;
};

struct fk_loss_config {          // `fk_link_loss` of posttrain.yaml; docs/fk_loss.md
  bool enabled = false;
  double lambda = 1.0;           ///< λ_fk, the training step's multiplier of the term
  double weight = 0.05, position_scale = 0.3, orientation_weight = 1.0, orientation_scale = 0.4;
  std::array<double, 3> group_weights{1.0, 1.0, 1.0};  ///< upper, lower, torso (`group_weights`)
  friend bool operator==(const fk_loss_config&, const fk_loss_config&) = default;
};

struct stats_config {            // wb.yaml; §b.3, §b.10
  std::string mode = "q01/q99";  ///< a normalize/stats.hpp norm_mode name (`norm_default_mode`)
  bool stepwise = true;          ///< `use_stepwise_action_norm`
  int downsample_rate = 10;      ///< `stats_downsample_rate`: every n-th window start
  friend bool operator==(const stats_config&, const stats_config&) = default;
};

struct eval_config {             // docs/eval.md
  int denoise_steps = 20;        ///< Euler steps at deployment (training-time eval uses 10)
  int samples = 8;               ///< K seeds of the mean-of-K row
  std::uint64_t seed = 42;       ///< the fixed deployment seed
  double success_threshold_mm = 50.0;
  int executed_steps = 20;
  long interval = 0;             ///< evaluate every n steps (0 = at the end only; `eval_every`)
  double noise_scale = 1.0;      ///< τ of the policy's initial noise τ·ε (train::policy_options::noise_scale)
  friend bool operator==(const eval_config&, const eval_config&) = default;
};

struct actions_config {           // §b.10 "Action representations"; data/action_representation.hpp
  /// absolute (the reference default), relative, relative_with_absolute_vyaw or
  /// absolute_with_relative_vyaw (data::action_representation_names)
  std::string representation = "absolute";
  friend bool operator==(const actions_config&, const actions_config&) = default;
};

/// One stage. `sources` maps a source name to its mixture weight (> 0; normalised by the sampler,
/// `use_weight_normalization`).
struct stage_config {
  stage_kind stage = stage_kind::posttrain;
  long steps = 0;
  int batch_size = 16;
  std::uint64_t seed = 42;
  long checkpoint_interval = 1000;  ///< `save_every`; 0 = only the final checkpoint
  long log_interval = 10;           ///< `log_every`
  optimizer_config optimizer;
  schedule_config schedule;
  flow_config flow;
  loss_config loss;
  fk_loss_config fk_loss;
  stats_config stats;
  eval_config eval;
  std::map<std::string, double> sources;
  actions_config actions;
  friend bool operator==(const stage_config&, const stage_config&) = default;
};

/// The reference's values for `stage` (steps = 0: the reference counts epochs, so a file must set it).
inline stage_config reference_stage_config(stage_kind stage);

/// Parses a whole configuration. `origin` names the text in errors (a file name). Throws
/// wbwam::error "config ORIGIN:LINE:COL: key 'K': ..." for malformed YAML, an unknown or duplicate
/// key, a wrong type (a quoted number, a list where a number belongs, ...), an out-of-range value, or
/// a missing `stage` / `steps`.
inline stage_config parse_stage_config(std::string_view yaml, std::string_view origin = "<string>");

/// Reads and parses a file; a missing file, a directory or an unreadable file is a wbwam::error
/// naming the path.
inline stage_config load_stage_config(const std::string& path);

/// Applies one `key=value` override (dotted key, value in YAML flow syntax: `optimizer.lr=2e-4`,
/// `optimizer.betas=[0.9, 0.99]`, `sources.pico=2`, `fk_loss.enabled=false`), with the checks of
/// the file parser; `stage` cannot be overridden. Throws wbwam::error naming the override.
inline void apply_override(stage_config& config, std::string_view assignment);
inline void apply_overrides(stage_config& config, std::span<const std::string> assignments);

/// The checks that involve several keys (at least one source, executed steps ≤ 32, …); run by the
/// parser and by apply_override.
inline void validate(const stage_config& config, std::string_view origin = "<config>");

/// The configuration as YAML that parses back to an equal stage_config (numbers in shortest
/// round-trip form), e.g. to store in a checkpoint.
inline std::string to_yaml(const stage_config& config);

/// Every leaf key (dotted), with `sources.<name>` for the sources, in file order (for --help).
inline std::vector<std::string> config_keys();

}  // namespace wbwam::train

#include "wbwam/train/detail/config_impl.hpp"
