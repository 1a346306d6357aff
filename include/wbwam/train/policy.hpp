// SPDX-License-Identifier: BSD-3-Clause
// The trained policy (docs/trainer.md "The trained policy"): a trainer checkpoint
// (train/checkpoint.hpp — weights, text embedding and tokenizer, action and state stats, the stage
// configuration with its action representation, the layout) turned into a chunk predictor:
//
//   proprio  p = normalize_state(s ⊙ m_s), masked entries zeroed   (as data::assemble_batch)
//   text     the frozen embedding of the instruction               (as the trainer)
//   chunk    x = the cached inference engine (model/inference.hpp) in no_video mode: N Euler steps
//            (default 20) on Fast-WAM's shifted grid (shift 5, flow-matching.md b.1) from the noise
//            of `seed`, masked dims held at exactly 0 (mask m_a)
//   restore  a = decode(unnormalize(x), s): the action stats' inverse, then the representation's
//            relative dims plus the chunk-start state (data/action_representation.hpp; the
//            reference's `restore_physical_actions`)
//
// The masks come from the stats: a dim is valid when its stats are not all zero (the trainer's
// stats give a column without any valid entry all-zero stats, §b.10 "Quantiles"), and dims at or
// beyond the stats width (the layout's padding) are masked. The policy is an
// eval::SeededChunkPredictor (hand it to eval::evaluator::evaluate_sampled) and has a deployment
// call taking a state row, a text and a seed; after the first call with a given text, a call with
// the same text allocates only its returned chunk (the `chunk&` overload: nothing).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "wbwam/data/action_representation.hpp"
#include "wbwam/eval/observation.hpp"
#include "wbwam/model/encoders.hpp"
#include "wbwam/model/inference.hpp"
#include "wbwam/model/mot.hpp"
#include "wbwam/normalize/normalizer.hpp"
#include "wbwam/train/checkpoint.hpp"

namespace wbwam::train {

struct policy_options {
  std::size_t denoise_steps = 20;  ///< Euler steps (the reference deploys 20)
  double shift = 5.0;              ///< shift of the action grid (Fast-WAM b.1)
  /// exact, or bfloat16 model timesteps as the reference's bf16 inference (§b.10 "Time in bf16")
  timestep_precision timesteps = timestep_precision::exact;
  /// τ: the chunk is integrated from τ·ε (1: the reference's sampling; inference_engine::set_action_noise_scale)
  double noise_scale = 1.0;
  /// K: the chunk is the element-wise mean of the K restored chunks of seeds seed … seed+K−1 (the
  /// evaluation's "mean of K chunks", eval/evaluate.hpp); 1: the reference's single draw. Costs K×
  /// the denoising (docs/trainer.md "The trained policy").
  std::size_t samples = 1;
};

/// A trained g1_wuji_layout policy of a float or double MoT.
template <class Scalar = float>
class policy {
 public:
  using chunk_type = Eigen::MatrixXd;

  /// Loads a trainer checkpoint. Throws wbwam::error for a file that is not a training checkpoint,
  /// another layout (naming both), a model config without the layout's widths, missing or
  /// malformed tensors, bad options.
  explicit policy(const std::string& checkpoint, policy_options options = {});

  /// The deployment call: the [32, 96] un-normalized chunk (rows k+1 … k+32, absolute: relative
  /// dims restored) for the raw [96] state row at the chunk start, the instruction and the noise seed
  /// (with options().samples = K > 1, the mean of the chunks of seeds seed … seed+K−1).
  /// Throws wbwam::error for a state of another size or with NaN/inf.
  void predict(const Eigen::Ref<const Eigen::RowVectorXd>& state, std::string_view text, std::uint64_t seed,
               chunk_type& chunk);
  chunk_type predict(const Eigen::Ref<const Eigen::RowVectorXd>& state, std::string_view text, std::uint64_t seed) {
    chunk_type c;
    predict(state, text, seed, c);
    return c;
  }
  /// eval::SeededChunkPredictor: the observation's state and instruction.
  chunk_type operator()(const eval::observation& o, std::uint64_t seed) { return predict(o.state, o.text, seed); }

  index_t horizon() const { return horizon_; }
  const training_checkpoint_info& checkpoint() const { return info_; }
  const model::mot_config& model_config() const { return info_.model; }
  const data::action_representation& representation() const { return repr_; }
  const policy_options& options() const { return options_; }
  const normalizer& action_normalizer() const { return action_norm_; }
  const normalizer& state_normalizer() const { return state_norm_; }
  /// [horizon, 96] / [1, 96] 0/1 masks of the predicted dims and of the proprio dims.
  const nn::matrix<Scalar>& action_mask() const { return action_mask_; }
  const nn::matrix<Scalar>& state_mask() const { return state_mask_; }
  const model::mot<Scalar>& net() const { return net_; }
  const nn::parameter_registry<Scalar>& parameters() const { return reg_; }
  /// The normalized proprio and the text embedding of the last call (what the network saw).
  const nn::matrix<Scalar>& last_proprio() const { return proprio_; }
  const nn::matrix<Scalar>& last_text() const { return text_; }

  policy(policy&&) = delete;  // the modules point into the registries

 private:
  policy(const io::safetensors_file& file, policy_options options);

  training_checkpoint_info info_;
  policy_options options_;
  nn::parameter_registry<Scalar> reg_, text_reg_;
  model::mot<Scalar> net_;
  model::embedding_text_encoder<Scalar> text_enc_;
  normalizer action_norm_, state_norm_;
  data::action_representation repr_;
  model::inference_engine<Scalar> engine_;
  index_t horizon_;
  nn::matrix<Scalar> action_mask_, state_mask_, proprio_, text_, frame0_;
  std::string text_of_;
  bool has_text_ = false;
  model::inference_result<Scalar> out_;
  chunk_type draw_;  // one draw of a K-sample mean
};

}  // namespace wbwam::train

#include "wbwam/train/detail/policy_impl.hpp"

namespace wbwam::train {
WBWAM_EXTERN_TEMPLATE_FLOAT(policy);
}  // namespace wbwam::train
