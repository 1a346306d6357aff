// SPDX-License-Identifier: BSD-3-Clause
// Implementation of train/policy.hpp.
#pragma once

#include <cmath>

#include "wbwam/data/windows.hpp"
#include "wbwam/layout/g1_wuji.hpp"
#include "wbwam/model/layout_config.hpp"

namespace wbwam::train {

namespace detail {

/// 1 where column d < stats.dim has a stats entry that is not zero (a column without valid data has
/// all-zero stats), 0 elsewhere (also the padding beyond the stats width); `rows` copies of the row.
template <class Scalar>
nn::matrix<Scalar> mask_from_stats(const normalization_stats& s, index_t rows, index_t width) {
  nn::matrix<Scalar> m = nn::matrix<Scalar>::Zero(rows, width);
  for (index_t d = 0; d < std::min(s.dim, width); ++d) {
    bool any = false;
    for (index_t r = 0; r < s.rows(); ++r)
      any = any || s.min(r, d) != 0.0 || s.max(r, d) != 0.0 || s.q01(r, d) != 0.0 || s.q99(r, d) != 0.0 ||
            s.mean(r, d) != 0.0 || s.std(r, d) != 0.0;
    if (any) m.col(d).setOnes();
  }
  return m;
}

inline const policy_options& checked(const policy_options& o) {
  WBWAM_CHECK(o.denoise_steps >= 1, "policy: expected denoise_steps >= 1, got ", o.denoise_steps);
  WBWAM_CHECK(std::isfinite(o.shift) && o.shift > 0, "policy: expected a finite shift > 0, got ", o.shift);
  WBWAM_CHECK(std::isfinite(o.noise_scale) && o.noise_scale >= 0, "policy: expected a finite noise_scale >= 0, got ",
              o.noise_scale);
  WBWAM_CHECK(o.samples >= 1, "policy: expected samples >= 1, got ", o.samples);
  return o;
}

}  // namespace detail

template <class Scalar>
policy<Scalar>::policy(const std::string& checkpoint, policy_options options)
    : policy(io::safetensors_file::read(checkpoint), options) {}

template <class Scalar>
policy<Scalar>::policy(const io::safetensors_file& file, policy_options options)
    : info_(read_training_checkpoint_info(file, g1_wuji_layout::name)),
      options_(detail::checked(options)),
      net_((model::check_config_for_layout<g1_wuji_layout>(info_.model, "policy: the checkpoint's model config"), reg_),
           info_.model),
      text_enc_(text_reg_, info_.tokenizer, info_.model.text_dim),
      action_norm_(info_.action_stats),
      state_norm_(info_.state_stats),
      repr_(data::action_representation::from_name(info_.config.actions.representation)),
      engine_(net_),
      horizon_(info_.action_stats.step_wise() ? info_.action_stats.horizon : data::action_horizon) {
  load_training_weights(file, reg_, text_reg_);
  engine_.set_timestep_precision(options_.timesteps);
  engine_.set_action_noise_scale(options_.noise_scale);
  const index_t w = index_t(g1_wuji_layout::dim);
  action_mask_ = detail::mask_from_stats<Scalar>(info_.action_stats, horizon_, w);
  state_mask_ = detail::mask_from_stats<Scalar>(info_.state_stats, 1, w);
  proprio_.resize(1, w);
  frame0_ = nn::matrix<Scalar>::Zero(1, info_.model.latent_channels);  // not read in no_video mode
}

template <class Scalar>
void policy<Scalar>::predict(const Eigen::Ref<const Eigen::RowVectorXd>& state, std::string_view text,
                             std::uint64_t seed, chunk_type& chunk) {
  const index_t w = index_t(g1_wuji_layout::dim);
  WBWAM_CHECK(state.size() == w, "policy: expected a state row of ", w, " dims (g1_wuji_layout), got ", state.size());
  WBWAM_CHECK(state.allFinite(), "policy: the state row holds NaN or inf");
  // The proprio exactly as the trainer assembles it: masked entries zeroed, normalized, zeroed again.
  for (index_t d = 0; d < w; ++d) proprio_(0, d) = state_mask_(0, d) != Scalar(0) ? static_cast<Scalar>(state(d)) : Scalar(0);
  state_norm_.normalize(proprio_);
  proprio_ = (state_mask_.array() != Scalar(0)).select(proprio_.array(), Scalar(0)).matrix();
  if (!has_text_ || text_of_ != text) {
    text_enc_.encode(text, text_);
    text_of_.assign(text);
    has_text_ = true;
  }
  const model::inference_inputs<Scalar> in{frame0_, model::video_grid{2, 1, 1}, text_, proprio_, horizon_,
                                           &action_mask_};
  model::inference_options io;
  io.action_steps = options_.denoise_steps;
  io.action_shift = options_.shift;
  const auto draw = [&](std::uint64_t s, chunk_type& c) {
    io.seed = s;
    engine_.run(model::inference_mode::no_video, in, io, out_);
    action_norm_.unnormalize(out_.action);
    c = out_.action.template cast<double>();
    data::decode_actions(repr_, c, state);
  };
  if (options_.samples == 1) {
    draw(seed, chunk);
    return;
  }
  // The mean of K restored chunks, summed in seed order as eval::evaluator::evaluate_sampled does.
  chunk.setZero(horizon_, w);
  for (std::size_t s = 0; s < options_.samples; ++s) {
    draw(seed + std::uint64_t(s), draw_);
    chunk += draw_;
  }
  chunk /= double(options_.samples);
}

}  // namespace wbwam::train
