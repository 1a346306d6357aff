// SPDX-License-Identifier: BSD-3-Clause
// The WB-WAM training step of the MoT: joint video + action flow matching (b.1, b.3), optionally
// with the teacher-forced conditioning video (model/teacher_forcing.hpp).
#pragma once

#include <cstdint>
#include <span>
#include <type_traits>
#include <vector>

#include "wbwam/core/random.hpp"
#include "wbwam/flow/loss_weight.hpp"
#include "wbwam/flow/time_sampler.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/model/mot.hpp"
#include "wbwam/model/teacher_forcing.hpp"

namespace wbwam::model {

/// One clean training sample.
template <class Scalar>
struct training_sample {
  cref<Scalar> video;  ///< [grid.tokens(), latent_channels] clean latents x₀ (frame 0 = conditioning frame)
  video_grid grid;
  bool has_video;            ///< false: no video loss and the actions see no video
  cref<Scalar> action;       ///< [T, action_channels] clean normalised actions a₀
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
  /// Optional-IDM mixing: P(actions see all video | has_video), else frame 0 only; with teacher forcing
  /// the same draw chooses all of the conditioning branch vs its frame 0.
  double p_all_video = 0.5;
  teacher_forcing_config teacher_forcing;  ///< the conditioning-video branch (off by default)
};

/// One sample's random choices in the last step (σ's drawn, mask, conditioning branch).
struct sample_draws {
  double sigma_video = 0, sigma_action = 0;
  action_video_access access = action_video_access::none;  ///< what the actions saw (of the conditioning branch)
  bool teacher_forced = false;  ///< the sample ran with a conditioning branch (teacher forcing on and has_video)
  bool cond_noised = false;     ///< its conditioning branch was noised (else clean)
  double sigma_cond = 0;        ///< σ_c of the conditioning branch (0 when clean or not teacher-forced)
};

/// The step's result: the loss, and each sample's draws (a view into the workspace, valid until its
/// next step).
struct training_result : training_loss {
  std::span<const sample_draws> draws;
};

/// Per-sample buffers of the step (reused across steps; no allocation after warm-up at fixed shapes).
template <class Scalar>
struct training_workspace {
  typename mot<Scalar>::workspace net;
  matrix<Scalar> yv, ya, uv, ua, vv, va, dv, da;
  mask_matrix mask;
  // Teacher forcing: the MoT's own workspace for [noisy; conditioning] (so that samples with and
  // without video keep their buffers), the last teacher-forced sample's conditioning branch `cond`
  // and its noise, the [2·Sv] video outputs / gradients and the [2·Sv + T]² mask.
  typename mot<Scalar>::workspace net_tf;
  matrix<Scalar> cond, eps_cond, vv_tf, dv_tf;
  mask_matrix mask_tf;
  std::vector<sample_draws> draws;  ///< per sample, returned as training_result::draws
};

/// The optional Stage III FK-loss term of the step (kinematics/fk_loss.hpp). Per sample b it evaluates
/// the FK loss on x̂₀ = y_σ − σ_a·v̂_a (σ_a, y_a and w(σ_a) of the step; dims masked by
/// `action_mask` count as padded) against `targets[b]`, the clean body joints [T, 29], UN-normalized,
/// IsaacLab order. The term added to the loss is λ_fk · FK loss of the batch (whose own
/// `fk_loss_parameters::weight`, default 0.05, stays inside it); its gradient flows into v̂_a and from
/// there into every parameter. The buffers are reused (no allocation after warm-up at fixed shapes).
template <KinematicModel Model, class Scalar>
struct training_fk_term {
  using fk_scalar = typename Model::scalar_type;
  const fk_loss_model<Model>* loss = nullptr;  ///< the constant part (model, normalizer, parameters)
  fk_loss_data<Model>* data = nullptr;         ///< its workspace, sized for batch >= 1 and horizon >= T
  std::span<const cref<Scalar>> targets;       ///< one [T, 29] per training sample
  double lambda = 1.0;                         ///< λ_fk
  std::vector<fk_scalar> v_hat, y_sigma, target, grad;
  std::vector<std::uint8_t> dim_pad, step_pad;
};

namespace detail {

/// No FK term.
struct no_fk_term {};

template <class T>
inline constexpr bool is_fk_term = !std::is_same_v<T, no_fk_term>;

/// FK loss of one sample (a batch of 1); adds λ_fk · scale · ∂FK/∂v̂ into `da`. Returns the FK loss.
template <KinematicModel Model, class Scalar>
double fk_sample_term(training_fk_term<Model, Scalar>& fk,
                      const training_sample<Scalar>& s,
                      const cref<Scalar>& target,
                      const matrix<Scalar>& va,
                      const matrix<Scalar>& ya,
                      double sigma,
                      double w_sigma,
                      matrix<Scalar>& da,
                      double scale) {
  using F = typename Model::scalar_type;
  const index_t t = va.rows(), d = va.cols();
  nn::check_shape(target, t, index_t(g1::body_dof), "mot_training_step fk target");
  const auto n = static_cast<std::size_t>(t * d);
  fk.v_hat.resize(n);
  fk.y_sigma.resize(n);
  fk.grad.resize(n);
  fk.dim_pad.resize(n);
  fk.step_pad.assign(static_cast<std::size_t>(t), 0);
  fk.target.resize(static_cast<std::size_t>(t * index_t(g1::body_dof)));
  for (index_t r = 0; r < t; ++r) {
    for (index_t c = 0; c < d; ++c) {
      const auto i = static_cast<std::size_t>(r * d + c);
      fk.v_hat[i] = static_cast<F>(va(r, c));
      fk.y_sigma[i] = static_cast<F>(ya(r, c));
      fk.dim_pad[i] = (s.action_mask.size() != 0 && s.action_mask(r, c) == Scalar(0)) ? 1 : 0;
    }
    for (index_t j = 0; j < index_t(g1::body_dof); ++j)
      fk.target[static_cast<std::size_t>(r * index_t(g1::body_dof) + j)] = static_cast<F>(target(r, j));
  }
  const F sig = static_cast<F>(sigma), w = static_cast<F>(w_sigma);
  fk_loss_batch<F> fb;
  fb.batch = 1;
  fb.horizon = t;
  fb.dim = d;
  fb.v_hat = fk.v_hat.data();
  fb.y_sigma = fk.y_sigma.data();
  fb.sigma = &sig;
  fb.target = fk.target.data();
  fb.action_dim_is_pad = fk.dim_pad.data();
  fb.action_is_pad = fk.step_pad.data();
  fb.timestep_weight = &w;
  const auto r = fk_loss_value_and_gradient(*fk.loss, *fk.data, fb, fk.grad.data());
  const double k = fk.lambda * scale;
  for (index_t i = 0; i < da.size(); ++i)
    da.data()[i] += static_cast<Scalar>(k * static_cast<double>(fk.grad[static_cast<std::size_t>(i)]));
  return static_cast<double>(r.loss);
}

template <class Scalar, TimeSampler SV, TimeSampler SA, LossWeight W, std::uniform_random_bit_generator G, class Fk>
training_result mot_training_step_impl(const mot<Scalar>& net,
                                       training_workspace<Scalar>& ws,
                                       std::span<const training_sample<Scalar>> batch,
                                       const SV& video_sampler,
                                       const SA& action_sampler,
                                       const W& weight,
                                       G& g,
                                       const training_config& cfg,
                                       Fk& fk) {
  WBWAM_CHECK(!batch.empty(), "mot_training_step: expected a non-empty batch");
  const auto& tfc = cfg.teacher_forcing;
  WBWAM_CHECK(tfc.p_noise_cond >= 0 && tfc.p_noise_cond <= 1,
              "mot_training_step: expected teacher_forcing.p_noise_cond in [0, 1], got ", tfc.p_noise_cond);
  WBWAM_CHECK(cfg.p_all_video >= 0 && cfg.p_all_video <= 1, "mot_training_step: expected p_all_video in [0, 1], got ",
              cfg.p_all_video);
  const auto& c = net.config();
  const double inv_b = 1.0 / static_cast<double>(batch.size());
  training_result out;
  ws.draws.resize(batch.size());
  for (const auto& s : batch) {
    auto& rec = ws.draws[static_cast<std::size_t>(&s - batch.data())];
    const index_t sv = s.grid.tokens(), f0 = s.grid.tokens_per_frame(), ta = s.action.rows();
    WBWAM_CHECK(s.grid.frames >= 2, "mot_training_step: expected >= 2 latent frames (frame 0 conditions), got ",
                s.grid.frames);
    nn::check_shape(s.video, sv, c.latent_channels, "mot_training_step video");
    nn::check_cols(s.action, c.action_channels, "mot_training_step action");
    if (s.action_mask.size() != 0)
      nn::check_shape(s.action_mask, ta, c.action_channels, "mot_training_step action_mask");
    const auto sig = sample_video_action(video_sampler, action_sampler, g);
    const double sv_sigma = sig.video.value(), sa_sigma = sig.action.value();
    // Teacher forcing (flow-matching.md §b.3) only for samples with video: the others get neither
    // branch and run the plain MoT (their actions see no video), with the plain step's draws.
    const bool tf = tfc.enabled && s.has_video;
    rec = sample_draws{sv_sigma, sa_sigma, action_video_access::none, tf, false, 0.0};
    if (tf) {
      const auto choice = sample_teacher_forcing_choice(g, true, cfg.p_all_video, tfc.p_noise_cond, video_sampler);
      rec.access = choice.access;
      rec.cond_noised = choice.noised;
      rec.sigma_cond = choice.sigma_cond;
      make_teacher_forcing_mask(ws.mask_tf, s.grid, ta, choice.access);
    } else {
      rec.access = sample_action_video_access(g, s.has_video, cfg.p_all_video);
      make_joint_mask(ws.mask, s.grid, ta, rec.access);
    }
    for (auto* m : {&ws.yv, &ws.uv, &ws.vv, &ws.dv}) nn::ensure_shape(*m, sv, c.latent_channels);
    for (auto* m : {&ws.ya, &ws.ua, &ws.va, &ws.da}) nn::ensure_shape(*m, ta, c.action_channels);
    for (index_t i = 0; i < ws.uv.size(); ++i) ws.uv.data()[i] = static_cast<Scalar>(standard_normal(g));
    for (index_t i = 0; i < ws.ua.size(); ++i) ws.ua.data()[i] = static_cast<Scalar>(standard_normal(g));
    if (tf) {
      // The conditioning branch of the same clip: its own noise ε_c (drawn after ε_a, row-major, frame-0
      // rows drawn but unused) when noised; frame 0 always the clean latent.
      nn::ensure_shape(ws.cond, sv, c.latent_channels);
      nn::ensure_shape(ws.eps_cond, sv, c.latent_channels);  // sized either way: no allocation later
      if (rec.cond_noised) {
        for (index_t i = 0; i < ws.eps_cond.size(); ++i)
          ws.eps_cond.data()[i] = static_cast<Scalar>(standard_normal(g));
        make_conditioning_branch<Scalar>(s.video, s.grid, rec.sigma_cond, ws.eps_cond, ws.cond);
      } else {
        make_conditioning_branch<Scalar>(s.video, s.grid, 0.0, ws.eps_cond.topRows(0), ws.cond);
      }
    }
    // Noisy inputs, then targets u = ε − x₀ (ws.uv / ws.ua hold ε until here).
    ws.yv = static_cast<Scalar>(1 - sv_sigma) * s.video + static_cast<Scalar>(sv_sigma) * ws.uv;
    ws.yv.topRows(f0) = s.video.topRows(f0);
    ws.uv -= s.video;
    ws.ya = static_cast<Scalar>(1 - sa_sigma) * s.action + static_cast<Scalar>(sa_sigma) * ws.ua;
    ws.ua -= s.action;
    if (s.action_mask.size() != 0) {
      ws.ya.array() *= s.action_mask.array();
      ws.ua.array() *= s.action_mask.array();
    }
    const mot_inputs<Scalar> in{ws.yv,  s.grid,    nn::model_timestep(sv_sigma),          ws.ya, nn::model_timestep(sa_sigma),
                                s.text, s.proprio, tf ? &ws.mask_tf : &ws.mask};
    if (tf) {
      // [noisy; conditioning] → v̂ for 2·Sv rows; the loss reads the noisy rows only.
      nn::ensure_shape(ws.vv_tf, 2 * sv, c.latent_channels);
      net.forward_teacher_forced(ws.net_tf, in, ws.cond, nn::model_timestep(rec.sigma_cond), ws.vv_tf, ws.va);
      ws.vv = ws.vv_tf.topRows(sv);
    } else {
      net.forward(ws.net, in, ws.vv, ws.va);
    }
    // Video: frames ≥ 1 only, zero without video. ws.dv / ws.da first hold v̂ − u, then ∂L/∂v̂.
    ws.dv.setZero();
    if (s.has_video) {
      const index_t n = (sv - f0) * c.latent_channels;
      const double wv = weight(sig.video);
      ws.dv.bottomRows(sv - f0) = ws.vv.bottomRows(sv - f0) - ws.uv.bottomRows(sv - f0);
      out.video += inv_b * wv * static_cast<double>(ws.dv.squaredNorm()) / static_cast<double>(n);
      ws.dv *= static_cast<Scalar>(cfg.lambda_video * inv_b * wv * 2.0 / static_cast<double>(n));
    }
    const double wa = weight(sig.action);
    const auto na = static_cast<double>(ws.va.size());
    ws.da = ws.va - ws.ua;
    out.action += inv_b * wa * static_cast<double>(ws.da.squaredNorm()) / na;
    ws.da *= static_cast<Scalar>(cfg.lambda_action * inv_b * wa * 2.0 / na);
    if constexpr (is_fk_term<Fk>) {
      const std::size_t b = static_cast<std::size_t>(&s - batch.data());
      out.fk += inv_b * fk_sample_term(fk, s, fk.targets[b], ws.va, ws.ya, sa_sigma, wa, ws.da, inv_b);
    }
    if (tf) {
      // The conditioning branch carries no loss: zero gradient into its output rows.
      nn::ensure_shape(ws.dv_tf, 2 * sv, c.latent_channels);
      ws.dv_tf.topRows(sv) = ws.dv;
      ws.dv_tf.bottomRows(sv).setZero();
      net.backward(ws.net_tf, ws.dv_tf, ws.da);
    } else {
      net.backward(ws.net, ws.dv, ws.da);
    }
  }
  out.draws = std::span<const sample_draws>(ws.draws.data(), batch.size());
  out.total = cfg.lambda_video * out.video + cfg.lambda_action * out.action;
  if constexpr (is_fk_term<Fk>) out.total += fk.lambda * out.fk;
  return out;
}

}  // namespace detail

/// The reference loss (Fast-WAM `training_loss`, WB-WAM `wbwam.py`), per sample b, in this draw order
/// from `g`: σ_v, σ_a (the samplers), the mask choice (only when has_video), ε_v (row-major), ε_a.
///   y_v = (1 − σ_v) x₀ + σ_v ε_v with frame 0 kept clean (t = 0 there),  u_v = ε_v − x₀
///   y_a = (1 − σ_a) a₀ + σ_a ε_a,  u_a = ε_a − a₀, with y_a, a₀ (so u_a) zero-filled where masked
///   L_v(b) = w(σ_v) · mean over frames ≥ 1 of (v̂_v − u_v)²   (0 without video)
///   L_a(b) = w(σ_a) · mean over the full [T, A] tensor of (v̂_a − u_a)²
///   L = λ_v · mean_b L_v(b) + λ_a · mean_b L_a(b)
/// With cfg.teacher_forcing.enabled (model/teacher_forcing.hpp, flow-matching.md §b.3), a sample with
/// video runs mot::forward_teacher_forced on [y_v; c]: the same L_v on the noisy branch y_v, the
/// actions attending to the conditioning branch c only (all of it or its frame 0), c clean or — with
/// probability p_noise_cond — c = (1 − σ_c) x₀ + σ_c ε_c (frame 0 clean, t = 1000·σ_c on frames ≥ 1),
/// no loss on c. Its draws: σ_v, σ_a, the mask choice, the noise flag, σ_c (video sampler, when
/// noised), ε_v, ε_a, ε_c (row-major, when noised). Samples without video are unchanged. Off: this
/// function is the plain step, bit for bit.
/// Runs forward and backward per sample, ADDING ∂L/∂θ into the registry's gradients (call
/// zero_grad before). Returns the loss and every sample's draws.
template <class Scalar, TimeSampler SV, TimeSampler SA, LossWeight W, std::uniform_random_bit_generator G>
training_result mot_training_step(const mot<Scalar>& net,
                                  training_workspace<Scalar>& ws,
                                  std::span<const training_sample<Scalar>> batch,
                                  const SV& video_sampler,
                                  const SA& action_sampler,
                                  const W& weight,
                                  G& g,
                                  const training_config& cfg = {}) {
  detail::no_fk_term none;
  return detail::mot_training_step_impl(net, ws, batch, video_sampler, action_sampler, weight, g, cfg, none);
}

/// The same step plus the FK-loss term (Stage III): L += λ_fk · FK(x̂₀ of the action prediction).
/// The random draws are the same as without it. Throws wbwam::error unless `fk` has a loss, a
/// workspace and one [T, 29] target per sample.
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
                                  training_fk_term<Model, Scalar>& fk) {
  WBWAM_CHECK(fk.loss != nullptr && fk.data != nullptr, "mot_training_step: the FK term needs a loss and a workspace");
  WBWAM_CHECK(fk.targets.size() == batch.size(), "mot_training_step: expected ", batch.size(),
              " FK targets (one per sample), got ", fk.targets.size());
  return detail::mot_training_step_impl(net, ws, batch, video_sampler, action_sampler, weight, g, cfg, fk);
}

}  // namespace wbwam::model
