// SPDX-License-Identifier: BSD-3-Clause
// The MoT's action velocity as a DifferentiableVelocityField (deploy/chunk_guidance.hpp): the field
// is the action rows of the joint forward (model/mot.hpp) at t = 1000·σ for one observation — no
// video (grid of 0 tokens, the no_video inference mode; equal to action_step after
// prefill_no_video) or the clean frame 0 (first_frame access, equal to action_step after the
// frame-0 prefill) — and its vector–Jacobian product (∂v̂_a/∂x_a)ᵀ e is mot::backward_action_input
// with d_action = e on the same forward's activations (the backward the training step runs, here
// taken to the noisy action input instead of discarded). Needs the model module (not in the deploy
// umbrella header). The backward also accumulates the registry's parameter gradients (never read
// at deployment). After the first call at a shape, no allocation.
#pragma once

#include "wbwam/backend/eigen.hpp"
#include "wbwam/flow/time.hpp"
#include "wbwam/model/masks.hpp"
#include "wbwam/model/mot.hpp"

namespace wbwam::deploy {

template <class Scalar>
class mot_action_field {
 public:
  using backend = eigen_backend<Scalar>;

  explicit mot_action_field(const model::mot<Scalar>& net) : net_(&net) {}

  /// The observation without video (copied): text [L, text_dim], proprio [1, proprio_dim].
  void set_observation(nn::cref<Scalar> text, nn::cref<Scalar> proprio) {
    set_observation(nn::matrix<Scalar>(0, net_->config().latent_channels), model::video_grid{}, text, proprio);
  }
  /// The observation with the clean frame 0 [h·w, latent_channels] (copied).
  void set_observation(nn::cref<Scalar> frame0, model::video_grid grid, nn::cref<Scalar> text,
                       nn::cref<Scalar> proprio) {
    const auto& c = net_->config();
    WBWAM_CHECK(grid.tokens() == 0 || grid.frames == 1, "mot_action_field: expected no video or one frame, got ",
                grid.frames, " frames");
    nn::check_shape(frame0, grid.tokens(), c.latent_channels, "mot_action_field frame0");
    nn::check_cols(text, c.text_dim, "mot_action_field text");
    nn::check_shape(proprio, 1, c.proprio_dim, "mot_action_field proprio");
    nn::ensure_shape(frame0_, frame0.rows(), frame0.cols());
    nn::ensure_shape(text_, text.rows(), text.cols());
    nn::ensure_shape(proprio_, 1, proprio.cols());
    frame0_ = frame0;
    text_ = text;
    proprio_ = proprio;
    grid_ = grid;
    mask_tokens_ = -1;
  }

  /// v = the action velocity at (x, σ); x and v [1, T, action_channels].
  void operator()(typename backend::const_view x, double sigma, typename backend::view v) {
    WBWAM_CHECK(x.shape.batch == 1 && v.shape == x.shape, "mot_action_field: expected x and v of [1, T, A]");
    WBWAM_CHECK(text_.cols() == net_->config().text_dim, "mot_action_field: set_observation first");
    const index_t ta = x.shape.horizon;
    if (mask_tokens_ != ta) {
      model::make_joint_mask(mask_, grid_, ta,
                             grid_.tokens() > 0 ? model::action_video_access::first_frame
                                                : model::action_video_access::none);
      mask_tokens_ = ta;
    }
    nn::ensure_shape(v_video_, grid_.tokens(), net_->config().latent_channels);
    const model::mot_inputs<Scalar> in{frame0_,     grid_, 0.0, x.as_matrix(), model_timestep(sigma), text_,
                                       proprio_,    &mask_};
    net_->forward(ws_, in, v_video_, v.as_matrix());
    have_forward_ = true;
  }

  /// out = (∂v/∂x)ᵀ e at the last call's (x, σ); e and out [1, T, action_channels].
  void vjp(typename backend::const_view e, typename backend::view out) {
    WBWAM_CHECK(have_forward_, "mot_action_field: vjp needs a forward call first");
    WBWAM_CHECK(e.shape == out.shape && e.shape.horizon == ws_.xa[0].rows(),
                "mot_action_field: expected e and out of the last forward's [1, T, A]");
    nn::ensure_shape(d_video_, grid_.tokens(), net_->config().latent_channels);
    d_video_.setZero();  // the guidance is on the actions only (frame 0 is clean and not an input)
    auto d_in = out.as_matrix();
    nn::mref<Scalar> d_ref(d_in);
    net_->backward_action_input(ws_, d_video_, e.as_matrix(), d_ref);
  }

 private:
  const model::mot<Scalar>* net_;
  typename model::mot<Scalar>::workspace ws_;
  nn::matrix<Scalar> frame0_, text_, proprio_, v_video_, d_video_;
  model::video_grid grid_{};
  model::mask_matrix mask_;
  index_t mask_tokens_ = -1;
  bool have_forward_ = false;
};

}  // namespace wbwam::deploy
