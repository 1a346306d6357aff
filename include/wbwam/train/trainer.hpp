// SPDX-License-Identifier: BSD-3-Clause
// The WB-WAM trainer (docs/trainer.md "The trainer"): one stage of training, composed of the
// library's policies and nothing else —
//   mixture sampler (data/mixture_sampler.hpp, config `sources`, seeded by `seed`)
//   → 33-row windows → assemble_batch with the q01/q99 step-wise action and per-dim state stats of
//     the episodes (data/window_stats.hpp, config `stats`)
//   → mot_training_step (model/training_step.hpp) with the configured time sampler, the linear path,
//     the reference masking, the loss weight, teacher forcing and, with `fk_loss.enabled`, the
//     Stage III FK term on the G1 (robots/g1_29dof_rev_1_0.hpp)
//   → clip_grad_norm (`optimizer.grad_clip`) → AdamW (`optimizer`) at the warm-up + cosine rate
//     (`schedule`; flow-matching.md §b.10)
// with the progress line and the CSV log of train/log.hpp, a checkpoint every `checkpoint_interval`
// steps and at the end (train/checkpoint.hpp), and the loss curves (SVG) at the end of the stage.
// The instruction text goes through a frozen embedding_text_encoder; with trainer_options::video_encoder
// the windows of episodes with frames carry their video latents (train/video_latents.hpp), else no video.
// Every random draw of step s is a pure function of (seed, s), so a resumed run is bit-identical to
// an uninterrupted one.
#pragma once

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "wbwam/data/action_representation.hpp"
#include "wbwam/data/episode.hpp"
#include "wbwam/data/mixture_sampler.hpp"
#include "wbwam/data/window_stats.hpp"
#include "wbwam/data/windows.hpp"
#include "wbwam/model/encoders.hpp"
#include "wbwam/model/mot.hpp"
#include "wbwam/model/training_step.hpp"
#include "wbwam/nn/optim.hpp"
#include "wbwam/normalize/normalizer.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"
#include "wbwam/train/checkpoint.hpp"
#include "wbwam/train/config.hpp"
#include "wbwam/train/data_parallel.hpp"
#include "wbwam/train/detail/trainer_policies.hpp"
#include "wbwam/train/log.hpp"
#include "wbwam/train/video_latents.hpp"

namespace wbwam::train {

struct trainer_options {
  /// The instruction tokenizer and the std of the frozen text embedding (N(0, std²)).
  model::hashing_tokenizer tokenizer{512, 8};
  double text_std = 1.0;
  /// Where the progress line goes every `log_interval` steps (nullptr: nowhere).
  std::FILE* progress = stdout;
  /// Window stride over the episodes (1: every start, as the reference).
  index_t window_stride = 1;
  /// The frozen latent encoder of the episodes' frames (train/video_latents.hpp). Set: every window
  /// of an episode with frames carries its 3-frame latent grid (has_video = true); window_stride
  /// must then be a multiple of every such episode's video.row_stride. Unset: no sample has video.
  std::optional<model::patch_encoder_config> video_encoder;
  /// Data-parallel training (docs/trainer.md "Data-parallel training"): the communicator of the ranks
  /// (e.g. a train::mpi_communicator), each rank running this trainer on the same data and
  /// configuration; `batch_size` stays the global batch. With more than one rank, run, step and
  /// probe_loss are collectives (every rank calls them, in the same order). Empty: one process, which
  /// refuses to start inside a multi-process launch (check_single_process_launch).
  communicator_ref data_parallel;
  /// Threads of the training step (model::training_config::threads; 0: all cores). The run is bit
  /// for bit reproducible for a given thread count; a resumed run matches the uninterrupted one
  /// when both use the same count.
  unsigned threads = 0;
  /// model::training_config::batch_tokens: each thread's samples without video as one batch of
  /// [n·T] rows (the default), or sample by sample (false; the step before the option, bit for bit).
  bool batch_tokens = true;
};

/// What one step gave.
struct step_result {
  double loss = 0, video = 0, action = 0, fk = 0;
  double grad_norm = 0;  ///< before clipping
  double lr = 0;
};

/// One stage of training of a float or double MoT on g1_wuji_layout episodes.
template <class Scalar = float>
class trainer {
 public:
  using robot_type = robots::g1_29dof_rev_1_0<double>;

  /// A fresh run: the model initialised from `config.seed`, the stats computed from the episodes.
  /// `model` must have the layout's widths (96 / 96) and `text_dim` is the text embedding width.
  /// `out_dir` is created; the CSV log (`train.csv`), the checkpoints (`checkpoint_<step>.safetensors`)
  /// and the curves (`loss.svg`) go there. Throws wbwam::error for bad episodes, an empty source,
  /// a source of the data without a weight, an unsupported option.
  trainer(stage_config config, model::mot_config model, std::vector<data::episode> episodes, std::string out_dir,
          trainer_options options = {});

  /// A resumed run: the stage configuration, the model config, the tokenizer and every state come
  /// from the checkpoint (the episodes must give the same sources and window counts, or the sampler
  /// refuses them); `options.tokenizer` is ignored.
  struct resume_from {
    std::string checkpoint;
  };
  trainer(resume_from resume, std::vector<data::episode> episodes, std::string out_dir, trainer_options options = {});

  /// A new stage started from the weights of a previous stage's checkpoint (docs/trainer.md "Stage to
  /// stage"): the MoT weights and the frozen text embedding (and its tokenizer) come from the file;
  /// the optimiser (zero moments, step 0), the step count, the sampler and the configuration are the
  /// new stage's. The stats are recomputed from the new stage's episodes (as the reference, whose
  /// stages each compute the stats of their own archive) unless `keep_stats`. `model` must equal the
  /// checkpoint's model config (else the error names the field); a checkpoint of another layout is
  /// refused naming both layouts; `keep_stats` with another action representation or stats mode is
  /// refused.
  struct initialize_from {
    std::string checkpoint;
    bool keep_stats = false;  ///< keep the checkpoint's action and state stats
  };
  trainer(initialize_from init, stage_config config, model::mot_config model, std::vector<data::episode> episodes,
          std::string out_dir, trainer_options options = {});

  /// Runs min(steps, remaining) optimiser steps; returns the number run.
  long run(long steps);
  /// One step (no logging, no checkpoint).
  step_result step();
  /// The loss of the current weights on the batch and flow draws of step `probe_step` (a fixed
  /// probe, e.g. to compare weights before and after training); nothing is updated and the sampler
  /// does not advance (the gradients are left computed).
  model::training_loss probe_loss(long probe_step);

  /// Writes a checkpoint (atomically) / restores one: refused, with nothing changed, for another
  /// layout, another model size (the error names the config field), another stage configuration, a
  /// truncated or malformed file.
  void save_checkpoint(const std::string& path) const;
  void load_checkpoint(const std::string& path);

  long step_count() const { return step_; }
  long total_steps() const { return config_.steps; }
  const stage_config& config() const { return config_; }
  const model::mot<Scalar>& net() const { return net_; }
  nn::parameter_registry<Scalar>& parameters() { return reg_; }
  const nn::parameter_registry<Scalar>& parameters() const { return reg_; }
  const normalization_stats& action_stats() const { return stats_.action; }
  const normalization_stats& state_stats() const { return stats_.state; }
  /// The frozen text embedding of episode e's instruction ([max_tokens, text_dim]), for inference.
  const nn::matrix<Scalar>& text_embedding(std::size_t e) const { return text_.at(e); }
  /// The frozen latent encoder of options.video_encoder (nullptr without one).
  const model::patch_latent_encoder<Scalar>* video_encoder() const { return video_enc_ ? &*video_enc_ : nullptr; }
  const std::string& out_dir() const { return out_dir_; }
  /// The action representation of the stage (config `actions.representation`).
  const data::action_representation& representation() const { return repr_; }
  /// The path of the checkpoint written at `step`.
  std::string checkpoint_path(long step) const;

  trainer(trainer&&) = delete;  // the modules point into the registries

 private:
  trainer(const training_checkpoint_info& info, std::vector<data::episode> episodes, std::string out_dir,
          trainer_options options);
  void rebuild_normalizers();
  model::training_result forward_backward(long at, bool advance_sampler);
  bool encode_sample_video(std::size_t i);  // video latents of draw i into video_latents_[i]
  void finish_stage();
  void initialize_weights(const initialize_from& init);
  void set_fk_joint_offsets(std::size_t first, std::size_t count);
  // Data-parallel training (train/data_parallel.hpp); with one rank each is the single-process path.
  std::span<const model::training_sample<Scalar>> data_parallel_shard(pcg32& g);
  model::training_loss reduced_forward_backward(long at);
  void data_parallel_start();
  void open_csv_log(const std::string& csv_path);
  void save_checkpoint_agreed(long step);
  void finish_stage_agreed();
  bool writes_files() const { return options_.data_parallel.rank() == 0; }

  stage_config config_;
  trainer_options options_;
  std::vector<data::episode> episodes_;
  std::string out_dir_;
  nn::parameter_registry<Scalar> reg_, text_reg_;
  model::mot<Scalar> net_;
  model::embedding_text_encoder<Scalar> text_enc_;
  std::vector<nn::matrix<Scalar>> text_;  // per episode [max_tokens, text_dim]
  data::weighted_sources windows_;
  data::mixture_sampler sampler_;
  data::window_stats stats_;
  normalizer action_norm_, state_norm_;
  nn::adamw<Scalar> opt_;
  nn::warmup_cosine_schedule schedule_;
  detail::any_time_sampler time_sampler_;
  detail::any_loss_weight weight_;
  model::training_config step_config_;
  std::optional<model::training_fk_term<robot_type, Scalar>> fk_;
  long step_ = 0;
  // Per-step buffers.
  std::vector<data::mixture_draw> draws_;
  std::vector<data::window_ref> refs_;
  data::window_batch<Scalar> batch_, raw_;
  std::vector<model::training_sample<Scalar>> samples_;
  std::vector<nn::cref<Scalar>> targets_;
  nn::matrix<Scalar> no_video_;
  std::optional<model::patch_latent_encoder<Scalar>> video_enc_;  // options.video_encoder
  model::video_grid video_grid_;
  std::vector<nn::matrix<Scalar>> video_latents_;  // per draw of the step
  nn::matrix<Scalar> video_pixels_;
  model::training_workspace<Scalar> ws_;
  std::optional<csv_logger> csv_;
  std::optional<throughput_meter> meter_;
  // Action representation (config `actions.representation`) and the FK term's chunk-start offsets.
  data::action_representation repr_;
  nn::matrix<Scalar> fk_offsets_;
  std::vector<nn::cref<Scalar>> fk_offset_refs_;
  // Data-parallel state.
  bool dp_started_ = false;
  int checkpoint_world_size_ = 0;  // of the checkpoint resumed from (0: a fresh run)
  std::vector<Scalar> fused_;      // [gradients | loss terms, video reached | one failure slot per rank]
};

/// The columns of the CSV log (after `step`).
inline std::vector<std::string> trainer_csv_columns() { return {"loss", "video", "action", "fk", "grad_norm", "lr"}; }

}  // namespace wbwam::train

#include "wbwam/train/detail/trainer_impl.hpp"

namespace wbwam::train {
WBWAM_EXTERN_TEMPLATE_FLOAT(trainer);
}  // namespace wbwam::train
