// SPDX-License-Identifier: BSD-3-Clause
// Teacher-forced conditioning video of the WB-WAM training step (flow-matching.md §b.3 "Teacher
// forcing", "Optional-IDM mixing"; WB-WAM `wbwam_idm.py`, `video_cond_noise_prob` = 0.5).
//
// With teacher forcing on, the video expert of a sample WITH video processes two branches of the same
// clip, [noisy; conditioning] (mot::forward_teacher_forced, make_teacher_forcing_mask):
//  - the noisy branch y_v (frames >= 1 at σ_v) carries the video loss, exactly as in the plain step;
//  - the conditioning branch c is what the actions attend to: clean (c = x₀, frames >= 1 at t = 0),
//    or with probability p_noise_cond noised at its own σ_c, drawn from the step's video sampler:
//    c = (1 − σ_c)·x₀ + σ_c·ε_c with its own noise ε_c, frames >= 1 at t = 1000·σ_c. Frame 0 of c is
//    always the clean latent (t = 0). c carries no loss.
//  - the optional-IDM choice (training_config::p_all_video, 0.5) picks whether the actions see all of
//    c or only its frame 0; they never see the noisy branch.
// Samples without video get neither branch and make none of these draws (the actions see no video).
#pragma once

#include <random>

#include "wbwam/flow/time_sampler.hpp"
#include "wbwam/model/masks.hpp"
#include "wbwam/nn/tensor.hpp"

namespace wbwam::model {

/// The teacher-forcing option of the training step (training_config::teacher_forcing).
struct teacher_forcing_config {
  bool enabled = true;        ///< on: the released configuration; off = training_config::legacy_joint()
  double p_noise_cond = 0.5;  ///< P(the conditioning branch is noised | has video), WB-WAM `video_cond_noise_prob`
};

/// One sample's teacher-forcing draws.
struct teacher_forcing_choice {
  action_video_access access = action_video_access::none;  ///< what the actions see of the conditioning branch
  bool noised = false;                                     ///< the conditioning branch is noised (else clean)
  double sigma_cond = 0.0;                                 ///< its σ_c (0 when clean)
  double t_cond() const { return nn::model_timestep(sigma_cond); }    ///< the model timestep of its frames >= 1
};

/// Draws one sample's choice from `g`, in this order: the all / frame-0 access (uniform01 < p_all_video
/// → all), the noise flag (uniform01 < p_noise_cond → noised), σ_c = cond_sampler.sample(g) when noised.
/// Without video: {none, clean} and no draws at all. Throws wbwam::error for a probability outside [0, 1].
template <TimeSampler S, std::uniform_random_bit_generator G>
teacher_forcing_choice sample_teacher_forcing_choice(
    G& g, bool has_video, double p_all_video, double p_noise_cond, const S& cond_sampler);

/// The conditioning branch of a clip: out = (1 − σ_c)·clean + σ_c·eps on frames >= 1, and frame 0
/// (the first grid.tokens_per_frame() rows) copied from `clean` exactly. With σ_c = 0 (a clean branch)
/// pass an empty `eps`: out = clean. Shapes [grid.tokens(), channels]; throws wbwam::error otherwise.
template <class Scalar>
void make_conditioning_branch(
    nn::cref<Scalar> clean, const video_grid& grid, double sigma_cond, nn::cref<Scalar> eps, nn::mref<Scalar> out);

}  // namespace wbwam::model

#include "wbwam/model/detail/teacher_forcing.hpp"
