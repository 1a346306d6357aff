// SPDX-License-Identifier: BSD-3-Clause
// Implementation of model/teacher_forcing.hpp.
#pragma once

#include <cmath>
#include <type_traits>

#include "wbwam/config.hpp"
#include "wbwam/model/teacher_forcing.hpp"

namespace wbwam::model {

template <TimeSampler S, std::uniform_random_bit_generator G>
teacher_forcing_choice sample_teacher_forcing_choice(
    G& g, bool has_video, double p_all_video, double p_noise_cond, const S& cond_sampler) {
  static_assert(std::is_same_v<typename S::convention, noise_at_one>,
                "sample_teacher_forcing_choice: the conditioning sampler must draw σ (noise at one)");
  WBWAM_CHECK(p_noise_cond >= 0 && p_noise_cond <= 1,
              "sample_teacher_forcing_choice: expected p_noise_cond in [0, 1], got ", p_noise_cond);
  teacher_forcing_choice c;
  // flow-matching.md §b.3 "Optional-IDM mixing": one Bernoulli(p_all_video) per sample with video;
  // the draw (and its check of p_all_video) is the plain step's own.
  c.access = sample_action_video_access(g, has_video, p_all_video);
  if (!has_video) return c;  // neither branch: no further draws
  // §b.3 "Teacher forcing": noised with probability video_cond_noise_prob, at an independent σ.
  c.noised = uniform01(g) < p_noise_cond;
  if (c.noised) c.sigma_cond = cond_sampler.sample(g).value();
  return c;
}

template <class Scalar>
void make_conditioning_branch(
    nn::cref<Scalar> clean, const video_grid& grid, double sigma_cond, nn::cref<Scalar> eps, nn::mref<Scalar> out) {
  WBWAM_CHECK(grid.frames >= 1 && grid.height >= 1 && grid.width >= 1,
              "make_conditioning_branch: expected a video grid of at least 1x1x1, got ", grid.frames, "x", grid.height,
              "x", grid.width);
  WBWAM_CHECK(std::isfinite(sigma_cond) && sigma_cond >= 0 && sigma_cond <= 1,
              "make_conditioning_branch: expected sigma_cond in [0, 1], got ", sigma_cond);
  const index_t sv = grid.tokens(), f0 = grid.tokens_per_frame();
  nn::check_shape(clean, sv, clean.cols(), "make_conditioning_branch clean latents");
  nn::check_shape(out, sv, clean.cols(), "make_conditioning_branch out");
  if (eps.size() == 0) {
    WBWAM_CHECK(sigma_cond == 0, "make_conditioning_branch: expected noise eps [", sv, ", ", clean.cols(),
                "] for sigma_cond ", sigma_cond, ", got none");
    out = clean;
    return;
  }
  nn::check_shape(eps, sv, clean.cols(), "make_conditioning_branch eps");
  // The path of flow-matching.md §b.1 (the same expression as the step's noisy branch), frame 0 clean.
  out = static_cast<Scalar>(1 - sigma_cond) * clean + static_cast<Scalar>(sigma_cond) * eps;
  out.topRows(f0) = clean.topRows(f0);
}

}  // namespace wbwam::model
