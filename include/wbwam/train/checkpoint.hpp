// SPDX-License-Identifier: BSD-3-Clause
// Training checkpoints (docs/trainer.md "Training checkpoints"): everything a resume needs, in one
// safetensors file (io/safetensors.hpp) written to a temporary file and renamed
// (io::write_file_atomically, io/file.hpp), so a reader never sees a partial checkpoint.
//
//   tensors    the MoT weights under their registry names (as model/checkpoint.hpp), the frozen text
//              embedding under its own names, and AdamW's moments as `adamw.m.<name>`, `adamw.v.<name>`;
//   metadata   the format, the action layout name, the model config (mot_config_to_json), the stage
//              configuration (to_yaml), the step, AdamW's step count, the RNG seed (every random draw
//              of step s is a pure function of (seed, s): the sampler's and the flow step's), the
//              mixture sampler's state (data::to_json), the action and state normalization stats and
//              the text tokenizer.
//
// Reading validates every field before anything is changed, and refuses a checkpoint of another
// layout or model size naming the layout or the config field.
#pragma once

#include <cstdint>
#include <string>

#include "wbwam/data/mixture_sampler.hpp"
#include "wbwam/io/safetensors.hpp"
#include "wbwam/model/encoders.hpp"
#include "wbwam/model/mot.hpp"
#include "wbwam/nn/optim.hpp"
#include "wbwam/normalize/stats.hpp"
#include "wbwam/train/config.hpp"

namespace wbwam::train {

inline constexpr const char* training_checkpoint_format = "wbwam-train-1";

/// The metadata keys of a training checkpoint (values are strings, as safetensors requires).
namespace training_checkpoint_keys {
inline constexpr const char* format = "wbwam.format";            ///< training_checkpoint_format
inline constexpr const char* layout = "wbwam.layout";            ///< e.g. "g1_wuji"
inline constexpr const char* model = "wbwam.mot_config";         ///< model::mot_config_to_json
inline constexpr const char* config = "wbwam.train.config";      ///< train::to_yaml
inline constexpr const char* step = "wbwam.train.step";          ///< optimiser steps done
inline constexpr const char* adamw_steps = "wbwam.train.adamw_steps";
inline constexpr const char* seed = "wbwam.train.rng_seed";      ///< seed of the per-step flow generators
inline constexpr const char* sampler = "wbwam.train.sampler";    ///< data::to_json(sampler_state)
inline constexpr const char* action_stats = "wbwam.normalizer.stats";  ///< action stats (stats_to_json)
inline constexpr const char* state_stats = "wbwam.train.state_stats";  ///< proprio stats
inline constexpr const char* text_vocab = "wbwam.train.text_vocab";
inline constexpr const char* text_tokens = "wbwam.train.text_max_tokens";
}  // namespace training_checkpoint_keys

/// Everything of a training checkpoint but its tensors.
struct training_checkpoint_info {
  std::string layout;
  model::mot_config model;
  stage_config config;
  long step = 0;
  long adamw_steps = 0;
  std::uint64_t seed = 0;
  data::sampler_state sampler;
  normalization_stats action_stats, state_stats;
  model::hashing_tokenizer tokenizer;
};

/// Writes the checkpoint to `path` atomically. Throws wbwam::error (nothing written, an existing
/// file untouched) for NaN/inf values, a missing directory or a failed write.
template <class Scalar>
void save_training_checkpoint(const std::string& path, const training_checkpoint_info& info,
                              const nn::parameter_registry<Scalar>& weights, const nn::parameter_registry<Scalar>& text,
                              const nn::adamw<Scalar>& opt);

/// Parses and validates the metadata of a checkpoint: format, layout (must be `expected_layout`;
/// the error names both), model config, stage configuration, step counts, sampler state and stats.
inline training_checkpoint_info read_training_checkpoint_info(const io::safetensors_file& file,
                                                              std::string_view expected_layout);

/// Loads the weights, the text embedding and AdamW's moments and step count (`info.adamw_steps`).
/// Every tensor is checked (present, shape, finite) before anything is overwritten.
template <class Scalar>
void load_training_tensors(const io::safetensors_file& file, const training_checkpoint_info& info,
                           nn::parameter_registry<Scalar>& weights, nn::parameter_registry<Scalar>& text,
                           nn::adamw<Scalar>& opt);

/// Loads the weights and the text embedding only (AdamW's moments are read and checked, not kept):
/// the start of a new stage from a previous stage's checkpoint, or a trained policy. Every tensor is
/// checked (present, shape, finite) before anything is overwritten.
template <class Scalar>
void load_training_weights(const io::safetensors_file& file, nn::parameter_registry<Scalar>& weights,
                           nn::parameter_registry<Scalar>& text);

}  // namespace wbwam::train

#include "wbwam/train/detail/checkpoint_impl.hpp"
