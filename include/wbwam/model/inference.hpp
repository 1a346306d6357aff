// SPDX-License-Identifier: BSD-3-Clause
// WB-WAM's inference modes behind one call (reference b.1 `infer_joint`, b.3 inference modes):
//  - first_frame:   prefill the video expert once on the clean frame 0 (t = 0), then denoise the
//                   actions alone against the cached K/V (the deployment default);
//  - idm:           denoise the video first with the video expert on its own schedule (frame 0 held
//                   clean), then prefill every layer's K/V of the whole denoised video (t = 0) once and
//                   denoise the actions with the cached action steps attending to all of it;
//  - no_video:      the actions see text and proprio only; the video inputs are not read;
//  - video_rollout: video and actions integrated together on lock-step grids (one joint forward per
//                   evaluation, actions attending to all video), frame 0 re-pinned to the clean latent
//                   after every step; returns the predicted latents (decode them with a LatentEncoder).
// All modes integrate from fixed-seed noise; the ODE solver is the engine's template parameter and
// the schedules are run's arguments (defaults: Euler on Fast-WAM's shifted grid, shift 5, b.1).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/flow/integrate.hpp"
#include "wbwam/flow/schedule.hpp"
#include "wbwam/flow/solver.hpp"
#include "wbwam/model/encoders.hpp"
#include "wbwam/model/masks.hpp"
#include "wbwam/model/mot.hpp"

namespace wbwam::model {

enum class inference_mode { first_frame, idm, no_video, video_rollout };

/// One observation.
template <class Scalar>
struct inference_inputs {
  cref<Scalar> frame0;  ///< [grid.height·grid.width, latent_channels] clean latent of the current frame
  video_grid grid;      ///< latent frames to predict incl. frame 0 (idm, video_rollout); frame size for all
  cref<Scalar> text;    ///< [L, text_dim]
  cref<Scalar> proprio;   ///< [1, proprio_dim]
  index_t action_tokens;  ///< T, the chunk length
  /// Optional [T, action_channels] 0/1 validity mask (e.g. the 24 padding dims of the 96-D action, or
  /// the hands of a robot without them): the chunk is integrated with x ⊙= mask on entry and after
  /// every step (flow/integrate.hpp), so masked dims come out exactly 0. nullptr = every dim valid.
  const matrix<Scalar>* action_mask = nullptr;
};

struct inference_options {
  std::size_t action_steps = 20;  ///< N of the action grid (and of the video grid in video_rollout)
  double action_shift = 5.0;
  std::size_t video_steps = 20;  ///< N of the video grid in idm (video_rollout uses action_steps)
  double video_shift = 5.0;
  /// Action noise ~ pcg32(seed), video noise of frames ≥ 1 ~ pcg32(seed + 1) (fill_standard_normal).
  std::uint64_t seed = 0;
};

template <class Scalar>
struct inference_result {
  matrix<Scalar> action;  ///< [T, action_channels] the denoised chunk
  matrix<Scalar> video;   ///< [grid.tokens(), latent_channels] denoised latents (idm, video_rollout), else empty
};

/// Network calls of the engine's last run (what ran, not what it cost): the IDM action phase makes
/// one prefill and `action_steps` cached steps, not a joint forward per step.
struct inference_calls {
  std::size_t joint_forwards = 0;  ///< mot::forward (IDM video phase, video rollout)
  std::size_t prefills = 0;        ///< mot::prefill / prefill_no_video
  std::size_t action_steps = 0;    ///< mot::action_step
};

/// Runs a MoT in any inference mode with the ODE solver `Solver` (an OdeSolver: euler, heun,
/// midpoint, rk4, or your own; the solver is part of the engine because its register count sizes
/// the workspaces the engine owns) on the schedules given to `run` (any Schedule; the schedule may
/// change from call to call). Owns every workspace: the network's (one set per mode, so alternating
/// modes does not resize them), the action caches, and the ODE registers; after the first call at a
/// shape, a call allocates nothing (tests/model_inference/inference_no_alloc_test.cpp).
template <class Scalar, OdeSolver Solver = euler>
class inference_engine {
 public:
  using backend = eigen_backend<Scalar>;
  using solver_type = Solver;

  explicit inference_engine(const mot<Scalar>& net, Solver solver = {}) : net_(&net), solver_(solver) {}

  const Solver& solver() const { return solver_; }
  /// The precision of the model timesteps 1000·σ fed to the network (flow/time.hpp): exact (the
  /// default), or rounded to bfloat16 as the reference's bf16 inference does (§b.10 "Time in bf16";
  /// the σ grid and the solver's steps stay in full precision). Applies to every later run.
  void set_timestep_precision(timestep_precision p) { tp_ = p; }
  timestep_precision timesteps() const { return tp_; }
  /// The scale τ of the initial action noise: the chunk is integrated from τ·ε, ε ~ N(0, I) of the
  /// seed (1, the default: the reference's sampling; 0: the deterministic flow from the prior's
  /// mean; docs/model.md "Noise scale"). Applies to every later run.
  void set_action_noise_scale(double tau) {
    WBWAM_CHECK(std::isfinite(tau) && tau >= 0, "inference: expected a finite action noise scale >= 0, got ", tau);
    noise_scale_ = tau;
  }
  double action_noise_scale() const { return noise_scale_; }
  /// The network calls of the last run.
  const inference_calls& last_calls() const { return calls_; }

  /// Fast-WAM's grids from the options (b.1): actions on shifted_schedule(action_steps, action_shift);
  /// the IDM video on shifted_schedule(video_steps, video_shift), the rollout's video on
  /// shifted_schedule(action_steps, video_shift) (lock-step needs equal step counts). The schedules
  /// are kept between calls and rebuilt only when their N or shift change (no allocation).
  void run(inference_mode mode,
           const inference_inputs<Scalar>& in,
           const inference_options& opt,
           inference_result<Scalar>& out) {
    WBWAM_CHECK(opt.action_steps >= 1, "inference: expected action_steps >= 1, got ", opt.action_steps);
    const auto& sa = cached_schedule(sched_a_, opt.action_steps, opt.action_shift);
    if (mode == inference_mode::idm) {
      WBWAM_CHECK(opt.video_steps >= 1, "inference: expected video_steps >= 1, got ", opt.video_steps);
      run(mode, in, sa, cached_schedule(sched_v_, opt.video_steps, opt.video_shift), opt.seed, out);
    } else if (mode == inference_mode::video_rollout) {
      run(mode, in, sa, cached_schedule(sched_r_, opt.action_steps, opt.video_shift), opt.seed, out);
    } else {
      run(mode, in, sa, sa, opt.seed, out);
    }
  }

  /// Any schedules: `action_schedule` for the chunk; `video_schedule` for the video in idm (any
  /// step count) and video_rollout (the action schedule's step count), not read otherwise. Action
  /// noise ~ pcg32(seed), video noise of frames ≥ 1 ~ pcg32(seed + 1).
  template <Schedule SA, Schedule SV>
  void run(inference_mode mode,
           const inference_inputs<Scalar>& in,
           const SA& action_schedule,
           const SV& video_schedule,
           std::uint64_t seed,
           inference_result<Scalar>& out) {
    const auto& c = net_->config();
    const index_t ta = in.action_tokens;
    calls_ = {};
    WBWAM_CHECK(ta >= 1, "inference: expected at least 1 action token, got ", ta);
    out.action.resize(ta, c.action_channels);
    auto xa = backend::map_chunk(out.action);
    fill_standard_normal<backend>(xa, seed);
    if (noise_scale_ != 1.0) out.action *= static_cast<Scalar>(noise_scale_);
    auto& wa = ode_registers(wa_, xa.shape);
    std::optional<typename backend::const_view> mask_a;
    if (in.action_mask) {
      nn::check_shape(*in.action_mask, ta, c.action_channels, "inference action_mask");
      mask_a = backend::map_chunk(*in.action_mask);
    }
    if (mode == inference_mode::no_video) {
      out.video.resize(0, c.latent_channels);
      net_->prefill_no_video(none_.prefill, none_.cache, in.text, in.proprio);
      ++calls_.prefills;
      integrate_cached(none_, action_schedule, wa, xa, mask_a);
      return;
    }
    WBWAM_CHECK(in.grid.height >= 1 && in.grid.width >= 1,
                "inference: expected a frame grid of at least 1x1, got ", in.grid.height, "x", in.grid.width);
    nn::check_shape(in.frame0, in.grid.tokens_per_frame(), c.latent_channels, "inference frame0");
    if (mode == inference_mode::first_frame) {
      out.video.resize(0, c.latent_channels);
      net_->prefill(first_.prefill, first_.cache, in.frame0, in.grid.height, in.grid.width, in.text, in.proprio);
      ++calls_.prefills;
      integrate_cached(first_, action_schedule, wa, xa, mask_a);
      return;
    }
    WBWAM_CHECK(in.grid.frames >= 1, "inference: expected at least 1 video frame, got ", in.grid.frames);
    if (mode == inference_mode::video_rollout)
      WBWAM_CHECK(video_schedule.steps() == action_schedule.steps(),
                  "inference video_rollout: expected video and action schedules of equal step counts, got ",
                  video_schedule.steps(), " and ", action_schedule.steps());
    const index_t sv = in.grid.tokens(), f0 = in.grid.tokens_per_frame();
    out.video.resize(sv, c.latent_channels);
    out.video.topRows(f0) = in.frame0;
    auto xv_rest = backend::map(out.video.data() + f0 * c.latent_channels, shape3{1, sv - f0, c.latent_channels});
    if (sv > f0) fill_standard_normal<backend>(xv_rest, seed + 1);
    auto xv = backend::map_chunk(out.video);
    auto& wv = ode_registers(wv_, xv.shape);
    if (mode == inference_mode::idm) {
      // 1. The video alone: actions are invisible to video rows, so any action input gives the same
      //    video velocity; frame 0's velocity is zeroed so it stays exactly clean.
      make_joint_mask(mask_, in.grid, ta, action_video_access::none);
      nn::ensure_shape(scratch_a_, ta, c.action_channels);
      nn::ensure_shape(scratch_a_out_, ta, c.action_channels);
      scratch_a_.setZero();
      const auto video_field = [&](typename backend::const_view x, double sigma, typename backend::view v) {
        const mot_inputs<Scalar> mi{x.as_matrix(), in.grid,   model_t(sigma), scratch_a_,
                                    0.0,           in.text, in.proprio,     &mask_};
        net_->forward(ws_joint_, mi, v.as_matrix(), scratch_a_out_);
        ++calls_.joint_forwards;
        v.as_matrix().topRows(f0).setZero();
      };
      integrate(video_field, video_schedule, solver_, wv, xv);
      // 2. Every layer's K/V of the whole denoised (clean, t = 0) video, once; then the actions by
      //    cached steps attending to all of it (= the joint forward with access::all, tested).
      net_->prefill(idm_.prefill, idm_.cache, out.video, in.grid, in.text, in.proprio);
      ++calls_.prefills;
      integrate_cached(idm_, action_schedule, wa, xa, mask_a);
      return;
    }
    // video_rollout
    make_joint_mask(mask_, in.grid, ta, action_video_access::all);
    const auto joint_field = [&](typename backend::const_view x_v, double s_v, typename backend::const_view x_a,
                                 double s_a, typename backend::view v_v, typename backend::view v_a) {
      const mot_inputs<Scalar> mi{x_v.as_matrix(), in.grid,   model_t(s_v), x_a.as_matrix(),
                                  model_t(s_a),        in.text, in.proprio,   &mask_};
      net_->forward(ws_joint_, mi, v_v.as_matrix(), v_a.as_matrix());
      ++calls_.joint_forwards;
    };
    const auto repin = [&](std::size_t, typename backend::view x_v, typename backend::view) {
      x_v.as_matrix().topRows(f0) = in.frame0;
    };
    integrate_lockstep(joint_field, video_schedule, action_schedule, solver_, wv, wa, xv, xa, mask_a, repin);
  }

 private:
  double model_t(double sigma) const { return model_timestep(sigma, tp_); }

  // A cached mode's state: the prefill's and the steps' network workspaces and the action cache.
  struct cached_mode {
    typename mot<Scalar>::workspace prefill, step;
    action_cache<Scalar> cache;
  };

  // The action expert alone against the mode's cache (first_frame, no_video, idm's action phase);
  // every action token sees every cached token and every action token (mask nullptr).
  template <Schedule S>
  void integrate_cached(cached_mode& m,
                        const S& sched,
                        ode_workspace<backend>& wa,
                        typename backend::view xa,
                        const std::optional<typename backend::const_view>& mask) {
    const auto field = [&](typename backend::const_view x, double sigma, typename backend::view v) {
      net_->action_step(m.step, m.cache, x.as_matrix(), model_t(sigma), nullptr, v.as_matrix());
      ++calls_.action_steps;
    };
    if (mask) integrate(field, sched, solver_, wa, xa, *mask);
    else integrate(field, sched, solver_, wa, xa);
  }

  // The ODE registers of a state shape: made on the first call at that shape, then reused.
  static ode_workspace<backend>& ode_registers(std::optional<ode_workspace<backend>>& w, shape3 shape) {
    if (!w || !(w->shape() == shape)) w.emplace(shape, std::max<std::size_t>(Solver::buffers, 1));
    return *w;
  }
  static const shifted_schedule& cached_schedule(std::optional<shifted_schedule>& s, std::size_t steps, double shift) {
    if (!s || s->steps() != steps || s->shift() != shift) s.emplace(steps, shift);
    return *s;
  }

  const mot<Scalar>* net_;
  Solver solver_;
  cached_mode first_, none_, idm_;
  typename mot<Scalar>::workspace ws_joint_;
  mask_matrix mask_;
  matrix<Scalar> scratch_a_, scratch_a_out_;
  std::optional<ode_workspace<backend>> wa_, wv_;
  std::optional<shifted_schedule> sched_a_, sched_v_, sched_r_;
  inference_calls calls_;
  timestep_precision tp_ = timestep_precision::exact;
  double noise_scale_ = 1.0;
};

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(inference_engine);

}  // namespace wbwam::model
