// SPDX-License-Identifier: BSD-3-Clause
// WB-WAM's inference modes behind one call (reference b.1 `infer_joint`, b.3 inference modes):
//  - first_frame:   prefill the video expert once on the clean frame 0 (t = 0), then denoise the
//                   actions alone against the cached K/V (the deployment default);
//  - idm:           denoise the video first with the video expert on its own schedule (frame 0 held
//                   clean), then denoise the actions attending to the whole denoised video (t = 0);
//  - no_video:      the actions see text and proprio only; the video inputs are not read;
//  - video_rollout: video and actions integrated together on lock-step grids (one joint forward per
//                   evaluation, actions attending to all video), frame 0 re-pinned to the clean latent
//                   after every step; returns the predicted latents (decode them with a LatentEncoder).
// All modes integrate from fixed-seed noise with the Euler solver on Fast-WAM's shifted schedule.
#pragma once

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

/// Runs a MoT in any inference mode. Holds the workspaces between calls (the first call of a shape
/// allocates; the ODE workspaces are made per call).
template <class Scalar>
class inference_engine {
 public:
  using backend = eigen_backend<Scalar>;

  explicit inference_engine(const mot<Scalar>& net) : net_(&net) {}

  void run(inference_mode mode,
           const inference_inputs<Scalar>& in,
           const inference_options& opt,
           inference_result<Scalar>& out) {
    const auto& c = net_->config();
    const index_t ta = in.action_tokens;
    WBWAM_CHECK(ta >= 1, "inference: expected at least 1 action token, got ", ta);
    WBWAM_CHECK(opt.action_steps >= 1, "inference: expected action_steps >= 1, got ", opt.action_steps);
    out.action.resize(ta, c.action_channels);
    auto xa = backend::map_chunk(out.action);
    fill_standard_normal<backend>(xa, opt.seed);
    const shifted_schedule sched_a(opt.action_steps, opt.action_shift);
    ode_workspace<backend> wa(xa.shape);
    std::optional<typename backend::const_view> mask_a;
    if (in.action_mask) {
      nn::check_shape(*in.action_mask, ta, c.action_channels, "inference action_mask");
      mask_a = backend::map_chunk(*in.action_mask);
    }
    if (mode == inference_mode::no_video) {
      out.video.resize(0, c.latent_channels);
      net_->prefill_no_video(ws_video_, cache_, in.text, in.proprio);
      integrate_cached(sched_a, wa, xa, mask_a);
      return;
    }
    WBWAM_CHECK(in.grid.height >= 1 && in.grid.width >= 1,
                "inference: expected a frame grid of at least 1x1, got ", in.grid.height, "x", in.grid.width);
    nn::check_shape(in.frame0, in.grid.tokens_per_frame(), c.latent_channels, "inference frame0");
    if (mode == inference_mode::first_frame) {
      out.video.resize(0, c.latent_channels);
      net_->prefill(ws_video_, cache_, in.frame0, in.grid.height, in.grid.width, in.text, in.proprio);
      integrate_cached(sched_a, wa, xa, mask_a);
      return;
    }
    WBWAM_CHECK(in.grid.frames >= 1, "inference: expected at least 1 video frame, got ", in.grid.frames);
    const index_t sv = in.grid.tokens(), f0 = in.grid.tokens_per_frame();
    out.video.resize(sv, c.latent_channels);
    out.video.topRows(f0) = in.frame0;
    auto xv_rest = backend::map(out.video.data() + f0 * c.latent_channels, shape3{1, sv - f0, c.latent_channels});
    if (sv > f0) fill_standard_normal<backend>(xv_rest, opt.seed + 1);
    auto xv = backend::map_chunk(out.video);
    ode_workspace<backend> wv(xv.shape);
    scratch_a_.resize(ta, c.action_channels);
    scratch_a_out_.resize(ta, c.action_channels);
    scratch_v_.resize(sv, c.latent_channels);
    if (mode == inference_mode::idm) {
      WBWAM_CHECK(opt.video_steps >= 1, "inference: expected video_steps >= 1, got ", opt.video_steps);
      // 1. The video alone: actions are invisible to video rows, so any action input gives the same
      //    video velocity; frame 0's velocity is zeroed so it stays exactly clean.
      make_joint_mask(mask_, in.grid, ta, action_video_access::none);
      scratch_a_.setZero();
      const auto video_field = [&](typename backend::const_view x, double sigma, typename backend::view v) {
        const mot_inputs<Scalar> mi{x.as_matrix(), in.grid,   nn::model_timestep(sigma), scratch_a_,
                                    0.0,           in.text, in.proprio,     &mask_};
        net_->forward(ws_joint_, mi, v.as_matrix(), scratch_a_out_);
        v.as_matrix().topRows(f0).setZero();
      };
      integrate(video_field, shifted_schedule(opt.video_steps, opt.video_shift), euler{}, wv, xv);
      // 2. The actions, attending to the whole denoised (clean, t = 0) video.
      make_joint_mask(mask_, in.grid, ta, action_video_access::all);
      const auto action_field = [&](typename backend::const_view x, double sigma, typename backend::view v) {
        const mot_inputs<Scalar> mi{out.video, in.grid,   0.0,         x.as_matrix(),
                                    nn::model_timestep(sigma), in.text, in.proprio, &mask_};
        net_->forward(ws_joint_, mi, scratch_v_, v.as_matrix());
      };
      integrate_actions(action_field, sched_a, wa, xa, mask_a);
      return;
    }
    // video_rollout
    make_joint_mask(mask_, in.grid, ta, action_video_access::all);
    const auto joint_field = [&](typename backend::const_view x_v, double s_v, typename backend::const_view x_a,
                                 double s_a, typename backend::view v_v, typename backend::view v_a) {
      const mot_inputs<Scalar> mi{x_v.as_matrix(), in.grid,   nn::model_timestep(s_v), x_a.as_matrix(),
                                  nn::model_timestep(s_a),    in.text, in.proprio,   &mask_};
      net_->forward(ws_joint_, mi, v_v.as_matrix(), v_a.as_matrix());
    };
    const auto repin = [&](std::size_t, typename backend::view x_v, typename backend::view) {
      x_v.as_matrix().topRows(f0) = in.frame0;
    };
    integrate_lockstep(joint_field, shifted_schedule(opt.action_steps, opt.video_shift), sched_a, euler{}, wv, wa,
                       xv, xa, mask_a, repin);
  }

 private:
  // The first-frame and no-video modes: the action expert alone against cache_.
  void integrate_cached(const shifted_schedule& sched,
                        ode_workspace<backend>& wa,
                        typename backend::view xa,
                        const std::optional<typename backend::const_view>& mask) {
    const auto field = [&](typename backend::const_view x, double sigma, typename backend::view v) {
      net_->action_step(ws_action_, cache_, x.as_matrix(), nn::model_timestep(sigma), nullptr, v.as_matrix());
    };
    integrate_actions(field, sched, wa, xa, mask);
  }
  template <class Field>
  static void integrate_actions(Field&& field,
                                const shifted_schedule& sched,
                                ode_workspace<backend>& wa,
                                typename backend::view xa,
                                const std::optional<typename backend::const_view>& mask) {
    if (mask) integrate(field, sched, euler{}, wa, xa, *mask);
    else integrate(field, sched, euler{}, wa, xa);
  }

  const mot<Scalar>* net_;
  typename mot<Scalar>::workspace ws_video_, ws_action_, ws_joint_;
  action_cache<Scalar> cache_;
  mask_matrix mask_;
  matrix<Scalar> scratch_a_, scratch_v_, scratch_a_out_;
};

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(inference_engine);

}  // namespace wbwam::model
