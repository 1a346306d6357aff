// SPDX-License-Identifier: BSD-3-Clause
// The WB-WAM training step of the MoT: joint video + action flow matching (flow-matching.md b.1,
// b.3, b.10), with the teacher-forced conditioning video of the released model on by default
// (model/teacher_forcing.hpp), the probability path and the action mask strategy as policies, the
// optional Stage III FK-loss term, frozen parameters and the gradient with respect to the text.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/core/fork_join_pool.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/flow/loss_weight.hpp"
#include "wbwam/flow/path.hpp"
#include "wbwam/flow/time_sampler.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/masking/concepts.hpp"
#include "wbwam/masking/strategies.hpp"
#include "wbwam/model/mot.hpp"
#include "wbwam/model/teacher_forcing.hpp"

namespace wbwam::model {

/// One clean training sample.
template <class Scalar>
struct training_sample {
  /// [grid.tokens(), latent_channels] clean latents x₀ (frame 0 = the conditioning frame). Without
  /// video: EMPTY (0 rows) — the MoT then runs the actions alone (zero video tokens), no dummy grid.
  cref<Scalar> video;
  video_grid grid;           ///< the latent grid (>= 2 frames); not read without video (video_grid{} will do)
  bool has_video;            ///< false: no video loss, no video tokens, the actions see no video
  cref<Scalar> action;       ///< [T, action_channels] clean normalised actions a₀ (T the same for the batch)
  cref<Scalar> action_mask;  ///< [T, action_channels] 1 = valid, 0 = masked (zero-filled), or empty = all valid
  cref<Scalar> text;         ///< [L, text_dim]
  cref<Scalar> proprio;      ///< [1, proprio_dim]
};

struct training_loss {
  double total = 0, video = 0, action = 0;
  double fk = 0;  ///< the FK-loss term (already including fk_loss_parameters::weight); 0 when off
};

struct training_config {
  double lambda_video = 1.0, lambda_action = 1.0;
  /// Optional-IDM mixing (`action_idm_prob`): P(the actions see all of the (conditioning) video | has_video),
  /// else its frame 0 only.
  double p_all_video = 0.5;
  /// The conditioning-video branch: ON by default (the released `wbwam_optional_idm` configuration,
  /// flow-matching.md §b.10: the actions never attend to noisy video), p_noise_cond 0.5.
  teacher_forcing_config teacher_forcing;
  /// The model timesteps (σ_v, σ_a, σ_c → 1000σ): exact, or rounded to bfloat16 as the reference's
  /// bf16 training does (§b.10 "Time in bf16"; round_to_bfloat16 in flow/time.hpp). Exact by default.
  timestep_precision timesteps = timestep_precision::exact;
  /// Also compute ∂L/∂text of every sample (training_workspace::text_gradient), for a learned text
  /// encoder trained through the step. Off by default (it costs the context MLPs' input gradients).
  bool text_gradient = false;
  /// Threads the step splits the batch over (0: all cores, std::thread::hardware_concurrency(); at
  /// most one per sample). Thread k takes a contiguous block of samples (blocks of about equal
  /// estimated cost, from the draws: tokens per expert, 2·Sv video tokens when teacher-forced) through
  /// their forward and backward passes on its own workspaces and its own gradient accumulator; the
  /// accumulators are added into the registry's gradients in the fixed order k = 1, 2, … after the
  /// backward passes. The random draws, the mask strategy, the losses and the FK term stay on the
  /// calling thread in sample order (with a pcg32 the noise blocks are only skipped there, and each
  /// thread draws its samples' noise from the recorded generator states: the same numbers). So the step is bit for bit deterministic for a given seed and
  /// thread count; different thread counts agree to rounding (the gradient sums are grouped
  /// differently). 1: the single-threaded step, bit for bit the step before this option.
  unsigned threads = 0;
  /// Run each thread's block of samples as one batch when none of them has video
  /// (mot::forward_batch: the token-wise layers over all [n·T] action rows at once, attention per
  /// sample; docs/model.md "The batched training step"). Equal to the per-sample passes up to
  /// rounding (the products and the gradient sums are grouped differently), still bit for bit
  /// deterministic for a seed and thread count. A block with a video sample runs per sample.
  /// false: every sample through mot::forward / backward, bit for bit the step before this option.
  bool batch_tokens = true;

  /// The released model configuration (`wbwam_optional_idm.yaml`): the defaults, named.
  static training_config wbwam_optional_idm() { return {}; }
  /// The plain joint step of the network issue: no conditioning branch, so a sample's actions attend
  /// to its NOISY video (all of it with p_all_video, else frame 0). No reference class trains this
  /// configuration; kept by name for comparisons and the tests of the plain step.
  static training_config legacy_joint() {
    training_config c;
    c.teacher_forcing.enabled = false;
    return c;
  }
};

/// One sample's random choices in the last step (σ's drawn, mask, conditioning branch).
struct sample_draws {
  double sigma_video = 0, sigma_action = 0;
  action_video_access access = action_video_access::none;  ///< what the actions saw (of the conditioning branch)
  bool teacher_forced = false;  ///< the sample ran with a conditioning branch (teacher forcing on and has_video)
  bool cond_noised = false;     ///< its conditioning branch was noised (else clean)
  double sigma_cond = 0;        ///< σ_c of the conditioning branch (0 when clean or not teacher-forced)
};

/// The step's result: the loss, each sample's draws (a view into the workspace, valid until its next
/// step), and whether the video expert was reached (false: no sample had video; its parameters were
/// marked `idle`, so that adamw::step neither decays nor moves them).
struct training_result : training_loss {
  std::span<const sample_draws> draws;
  bool video_expert_reached = false;
};

/// The step's buffers, reused across steps: no allocation after warm-up at fixed shapes, whatever
/// the per-sample choices. The forward passes of a whole batch are kept (one MoT workspace per sample,
/// as an autograd framework keeps the batch's activations), so that a mask strategy can reduce over
/// the batch before the backward passes.
template <class Scalar>
struct training_workspace {
  struct sample_buffers {
    // The MoT's workspaces: joint forward with video (teacher forcing off), teacher-forced forward
    // ([noisy; conditioning]), and without video (Sv = 0) — apart so that a slot keeps its buffers
    // whether or not its sample has video.
    typename mot<Scalar>::workspace net, net_tf, net_action;
    matrix<Scalar> x0, ev, yv, uv, vv, dv;  ///< [Sv, C]: clean x₀, ε_v, noisy y_v, target u_v, v̂_v, ∂L/∂v̂_v
    matrix<Scalar> cond, eps_cond;      ///< the conditioning branch and its noise ε_c (teacher forcing)
    matrix<Scalar> vv_tf, dv_tf;        ///< [2·Sv, C] teacher-forced video outputs and their gradient
    mask_matrix mask, mask_tf, mask_action;
    matrix<Scalar> d_text;  ///< [L, text_dim] ∂L/∂text (training_config::text_gradient)
  };
  std::vector<sample_buffers> samples;  ///< one per sample of the last batch (never shrinks)
  /// The batch's actions [B·T, A] (sample b = rows b·T ..): clean a₀, ε_a, noisy y_a, target u_a, v̂_a,
  /// ∂L/∂v̂_a and the mask M (ones where a sample gives none).
  matrix<Scalar> a0, ea, ya, ua, va, da, am;
  std::vector<Scalar> w_action;  ///< w(σ_a) per sample
  matrix<Scalar> no_video;       ///< [0, latent_channels]
  std::vector<sample_draws> draws;  ///< per sample, returned as training_result::draws
  /// With a pcg32: per sample the generator's state at the start of its ε_v, ε_a and ε_c (the noise
  /// is drawn from them after the serial draws, in parallel; docs/model.md "Multi-core step").
  std::vector<pcg32> noise_streams;

  /// The multi-core step's state (training_config::threads): per thread k ≥ 1 a copy of the MoT on
  /// its own registry (the weights copied in at every step, its gradients thread k's accumulator)
  /// and the persistent thread pool. Made at the first step with more than one thread (warm-up) and
  /// for the network of that step (another network rebuilds them). A copy of the workspace starts
  /// without them.
  struct thread_replica {
    nn::parameter_registry<Scalar> reg;
    std::optional<mot<Scalar>> net;
    std::vector<nn::parameter<Scalar>*> params;  ///< the copy's MoT parameters, in the order of the source's
  };
  struct thread_state {
    std::vector<std::unique_ptr<thread_replica>> replicas;  ///< replicas[k − 1] is thread k's
    std::unique_ptr<fork_join_pool> pool;
    const mot<Scalar>* of = nullptr;          ///< the network the replicas copy
    std::vector<nn::parameter<Scalar>*> source;  ///< its parameters (video, then action)
    std::vector<index_t> first;                  ///< thread k's samples: [first[k], first[k + 1])
    thread_state() = default;
    thread_state(const thread_state&) {}
    thread_state& operator=(const thread_state& o) {
      if (this != &o) *this = thread_state();
      return *this;
    }
    thread_state(thread_state&&) noexcept = default;
    thread_state& operator=(thread_state&&) noexcept = default;
  };
  thread_state threads;
  /// training_config::batch_tokens: per thread, the batched MoT workspace and its inputs; `batched`
  /// whether the thread's block of the last step ran batched.
  struct block_state {
    typename mot<Scalar>::batch_workspace net;
    std::vector<mot_inputs<Scalar>> inputs;
    bool batched = false;
  };
  std::vector<block_state> blocks;

  /// ∂L_total/∂text of sample b of the last step (training_config::text_gradient), [L, text_dim].
  const matrix<Scalar>& text_gradient(std::size_t b) const;
};

/// The optional Stage III FK-loss term of the step (kinematics/fk_loss.hpp). It owns the FK loss
/// (the kinematic model, the action normalizer and the parameters), its workspace and its buffers.
/// Per step, `set_targets` gives the batch's clean body joints; the step then adds, per sample b, the
/// FK loss on x̂₀ = y_σ − σ_a·v̂_a (σ_a, y_a and w(σ_a) of the step; dims masked by `action_mask`
/// count as padded) against target b. The term added to the loss is λ_fk · the FK loss of the batch
/// (whose own `fk_loss_parameters::weight`, default 0.05, stays inside it); its gradient flows into
/// v̂_a and from there into every parameter. No allocation after warm-up at fixed shapes.
template <KinematicModel Model, class Scalar>
class training_fk_term {
 public:
  using fk_scalar = typename Model::scalar_type;

  explicit training_fk_term(fk_loss_model<Model> loss, double lambda = 1.0);

  const fk_loss_model<Model>& loss() const { return loss_; }
  double lambda() const { return lambda_; }  ///< λ_fk
  void set_lambda(double lambda);

  /// The targets of the NEXT step: one [T, 29] clean body-joint chunk per sample, UN-normalized,
  /// IsaacLab order. Copied (the caller's buffers may change afterwards); the step consumes them, so
  /// every step needs its own call — a step without one throws. Non-finite values throw.
  void set_targets(std::span<const cref<Scalar>> targets);
  /// How many targets wait for the next step (0 after a step).
  std::size_t pending_targets() const { return pending_; }
  /// Per-sample joint offsets of the NEXT step, for actions learned relative to the chunk-start state
  /// (data/action_representation.hpp): one [1, 29] row per sample (the raw chunk-start body state,
  /// IsaacLab order), added to the joint zero before FK, so that q̂ = x̂₀ + s + q_zero and
  /// q = target + s + q_zero are absolute again (the targets then are the relative ones). Copied;
  /// consumed by the step like the targets. Without a call the joint zero alone is used (absolute
  /// actions; exactly the term without this call). Non-finite values throw.
  void set_joint_offsets(std::span<const cref<Scalar>> offsets);

  /// The FK loss of one prediction (a batch of one): adds λ_fk · scale · ∂FK/∂v̂_a into `da` and
  /// returns the FK loss. `va`, `ya`, `mask` (empty = all valid) [T, A]; target `b` of set_targets.
  /// mot_training_step calls it; it is public so that the term can be evaluated on its own.
  double sample_term(std::size_t b,
                     cref<Scalar> mask,
                     cref<Scalar> va,
                     cref<Scalar> ya,
                     double sigma,
                     double w_sigma,
                     mref<Scalar> da,
                     double scale);
  /// Marks the targets (and joint offsets) used (the step calls it at its end).
  void consume_targets() {
    pending_ = 0;
    pending_offsets_ = 0;
  }

 private:
  fk_loss_model<Model> loss_;
  std::optional<fk_loss_data<Model>> data_;  // sized for batch 1 and the longest chunk seen
  double lambda_;
  std::size_t pending_ = 0;
  std::vector<matrix<Scalar>> targets_;
  std::vector<fk_scalar> v_hat_, y_sigma_, target_, grad_;
  std::vector<std::uint8_t> dim_pad_, step_pad_;
  std::size_t pending_offsets_ = 0;
  std::vector<matrix<Scalar>> offsets_;
  std::vector<fk_scalar> joint_zero_;
};

/// The backend the step's policies run on (each sample's [1, T, A] / [1, Sv, C] tensors, and the
/// batch's [B, T, A] actions, are views of the workspace's row-major matrices).
template <class Scalar>
using training_backend = eigen_backend<Scalar>;

/// The step's default policies: the linear path of Fast-WAM / WB-WAM and the reference masking.
template <class Scalar>
using default_training_path = linear_path<training_backend<Scalar>>;
using default_mask_strategy = reference_masking;

/// A probability path the step can use: a ProbabilityPath on the step's backend.
template <class P, class Scalar>
concept TrainingPath = ProbabilityPath<P> && std::same_as<typename P::backend, training_backend<Scalar>>;

/// One training step (forward and backward of every sample), ADDING ∂L/∂θ into the registry's
/// gradients (call zero_grad before). Per sample b, in this draw order from `g`: σ_v, σ_a (the
/// samplers; σ_v drawn for every sample), then with video the all / frame-0 choice (p_all_video) and,
/// with teacher forcing, the noise flag (p_noise_cond) and σ_c (the video sampler, when noised); then
/// ε_v (only with video, row-major, frame-0 rows drawn and unused), ε_a, ε_c (teacher-forced and noised).
///   y_v = path(x₀, ε_v, σ_v) with frame 0 kept clean (t = 0 there), u_v = path target;
///   y_a = path(a₀, ε_a, σ_a), u_a = path target, then mask.prepare(a₀, y_a, u_a, M) (the reference
///     zero-fills all three where M = 0);
///   L_v = mean_b w(σ_v) · mean over frames ≥ 1 of (v̂_v − u_v)²  (0 without video);
///   L_a = mask.loss(v̂_a, u_a, M, w(σ_a))  (reference: mean_b w(σ_a,b) · mean over [T, A] of (v̂_a − u_a)²);
///   L = λ_v · L_v + λ_a · L_a (+ λ_fk · FK with the FK term).
/// Teacher forcing (on by default; flow-matching.md §b.3, §b.10): a sample with video runs
/// mot::forward_teacher_forced on [y_v; c] — the same L_v on the noisy branch, the actions attending to
/// the conditioning branch c only (all of it or its frame 0), c = x₀ or, with probability
/// p_noise_cond, path(x₀, ε_c, σ_c) (frame 0 clean, t = 1000·σ_c on frames ≥ 1), no loss on c. Off
/// (training_config::legacy_joint()): the plain joint forward with the sample's mask.
/// A sample without video runs the MoT with zero video tokens. After the backward passes: the
/// gradients of `frozen` parameters are zeroed; if no sample had video, every video-expert parameter
/// whose gradient is still zero is marked `idle` (else all are marked not idle).
/// With the defaults (linear path, reference masking) this is bit for bit the step before the
/// policies became parameters. The time convention of the path may differ from σ's: the path gets
/// convert<P::convention>(σ); the network always sees 1000·σ.
/// Throws wbwam::error for an empty batch, chunks of different lengths, a sample with video and fewer
/// than 2 latent frames, a sample without video that carries latents, wrong shapes, probabilities
/// outside [0, 1], and whatever the policies reject (e.g. a mask with entries other than 0 and 1).
template <class Scalar,
          TimeSampler SV,
          TimeSampler SA,
          LossWeight W,
          std::uniform_random_bit_generator G,
          TrainingPath<Scalar> Path,
          class Mask>
  requires MaskStrategy<Mask, training_backend<Scalar>>
training_result mot_training_step(const mot<Scalar>& net,
                                  training_workspace<Scalar>& ws,
                                  std::span<const training_sample<Scalar>> batch,
                                  const SV& video_sampler,
                                  const SA& action_sampler,
                                  const W& weight,
                                  G& g,
                                  const training_config& cfg,
                                  const Path& path,
                                  const Mask& mask);

/// The step with the default policies (linear path, reference masking).
template <class Scalar, TimeSampler SV, TimeSampler SA, LossWeight W, std::uniform_random_bit_generator G>
training_result mot_training_step(const mot<Scalar>& net,
                                  training_workspace<Scalar>& ws,
                                  std::span<const training_sample<Scalar>> batch,
                                  const SV& video_sampler,
                                  const SA& action_sampler,
                                  const W& weight,
                                  G& g,
                                  const training_config& cfg = {});

/// The step plus the FK-loss term (Stage III): L += λ_fk · FK(x̂₀ of the action prediction), the
/// random draws unchanged. Needs the linear path (the FK loss recovers x̂₀ = y_σ − σ·v̂). Throws
/// wbwam::error unless `fk.set_targets` gave one target per sample since the last step.
template <class Scalar,
          TimeSampler SV,
          TimeSampler SA,
          LossWeight W,
          std::uniform_random_bit_generator G,
          TrainingPath<Scalar> Path,
          class Mask,
          KinematicModel Model>
  requires MaskStrategy<Mask, training_backend<Scalar>>
training_result mot_training_step(const mot<Scalar>& net,
                                  training_workspace<Scalar>& ws,
                                  std::span<const training_sample<Scalar>> batch,
                                  const SV& video_sampler,
                                  const SA& action_sampler,
                                  const W& weight,
                                  G& g,
                                  const training_config& cfg,
                                  const Path& path,
                                  const Mask& mask,
                                  training_fk_term<Model, Scalar>& fk);

/// The FK step with the default policies.
template <class Scalar,
          TimeSampler SV,
          TimeSampler SA,
          LossWeight W,
          std::uniform_random_bit_generator G,
          KinematicModel Model>
training_result mot_training_step(const mot<Scalar>& net,
                                  training_workspace<Scalar>& ws,
                                  std::span<const training_sample<Scalar>> batch,
                                  const SV& video_sampler,
                                  const SA& action_sampler,
                                  const W& weight,
                                  G& g,
                                  const training_config& cfg,
                                  training_fk_term<Model, Scalar>& fk);

}  // namespace wbwam::model

#include "wbwam/model/detail/training_step.hpp"
