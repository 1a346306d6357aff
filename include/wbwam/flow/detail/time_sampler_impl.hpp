// SPDX-License-Identifier: BSD-3-Clause
// Implementation of the time samplers (flow/time_sampler.hpp).
#pragma once

#include <cmath>

#include "wbwam/config.hpp"
#include "wbwam/flow/detail/special_functions.hpp"
#include "wbwam/flow/time_sampler.hpp"

namespace wbwam {

// --- shifted uniform ---------------------------------------------------------------------------
inline shifted_uniform_sampler::shifted_uniform_sampler(double shift) : shift_(shift) {
  WBWAM_CHECK(std::isfinite(shift) && shift > 0.0, "shifted_uniform_sampler: expected a finite shift > 0, got ", shift);
}
template <std::uniform_random_bit_generator G>
sigma_time shifted_uniform_sampler::sample(G& g) const {
  return sigma_time(detail::shift_map_unchecked(uniform01(g), shift_));
}
template <std::uniform_random_bit_generator G>
void shifted_uniform_sampler::fill(G& g, std::span<sigma_time> out) const {
  for (auto& s : out) s = sample(g);
}
inline double shifted_uniform_sampler::cdf(double x) const {
  if (!(x > 0.0)) return 0.0;
  if (x >= 1.0) return 1.0;
  return x / (shift_ - (shift_ - 1.0) * x);
}

// --- uniform -----------------------------------------------------------------------------------
template <std::uniform_random_bit_generator G>
sigma_time uniform_sampler::sample(G& g) const {
  return sigma_time(uniform01(g));
}
template <std::uniform_random_bit_generator G>
void uniform_sampler::fill(G& g, std::span<sigma_time> out) const {
  for (auto& s : out) s = sample(g);
}
inline double uniform_sampler::cdf(double x) const { return x <= 0.0 ? 0.0 : (x >= 1.0 ? 1.0 : x); }

// --- logit-normal ------------------------------------------------------------------------------
inline logit_normal_sampler::logit_normal_sampler(double m, double s) : m_(m), s_(s) {
  WBWAM_CHECK(std::isfinite(m), "logit_normal_sampler: expected a finite location m, got ", m);
  WBWAM_CHECK(std::isfinite(s) && s > 0.0, "logit_normal_sampler: expected a finite scale s > 0, got ", s);
}
template <std::uniform_random_bit_generator G>
sigma_time logit_normal_sampler::sample(G& g) const {
  // 1 / (1 + e^{-x}) is in [0, 1] for every x (e^{-x} may overflow to inf, giving exactly 0).
  return sigma_time(1.0 / (1.0 + std::exp(-(m_ + s_ * standard_normal(g)))));
}
template <std::uniform_random_bit_generator G>
void logit_normal_sampler::fill(G& g, std::span<sigma_time> out) const {
  for (auto& s : out) s = sample(g);
}
inline double logit_normal_sampler::cdf(double x) const {
  if (!(x > 0.0)) return 0.0;
  if (x >= 1.0) return 1.0;
  return detail::standard_normal_cdf((std::log(x / (1.0 - x)) - m_) / s_);
}

// --- scaled beta -------------------------------------------------------------------------------
template <TimeConvention C>
scaled_beta_sampler<C>::scaled_beta_sampler(double alpha, double beta, double scale, double offset, bool flip)
    : alpha_(alpha), beta_(beta), scale_(scale), offset_(offset), flip_(flip) {
  WBWAM_CHECK(std::isfinite(alpha) && alpha > 0.0 && std::isfinite(beta) && beta > 0.0,
              "scaled_beta_sampler: expected finite shapes alpha, beta > 0, got alpha = ", alpha, ", beta = ", beta);
  WBWAM_CHECK(std::isfinite(scale) && scale > 0.0, "scaled_beta_sampler: expected a finite scale > 0, got ", scale);
  // offset + scale * x is monotone in x after rounding, so checking x = 0 and x = 1 bounds every draw.
  WBWAM_CHECK(offset >= 0.0 && offset + scale * 1.0 <= 1.0,
              "scaled_beta_sampler: expected offset >= 0 and offset + scale <= 1 (times in [0, 1]), got offset = ",
              offset, ", scale = ", scale);
}
template <TimeConvention C>
template <std::uniform_random_bit_generator G>
flow_time<C> scaled_beta_sampler<C>::sample(G& g) const {
  const double x = ::wbwam::beta(g, alpha_, beta_);
  return flow_time<C>(offset_ + scale_ * (flip_ ? 1.0 - x : x));
}
template <TimeConvention C>
template <std::uniform_random_bit_generator G>
void scaled_beta_sampler<C>::fill(G& g, std::span<flow_time<C>> out) const {
  for (auto& t : out) t = sample(g);
}
template <TimeConvention C>
double scaled_beta_sampler<C>::cdf(double x) const {
  const double y = (x - offset_) / scale_;
  if (!(y > 0.0)) return 0.0;
  if (y >= 1.0) return 1.0;
  // flip: P(1 - X <= y) = 1 - I_{1-y}(alpha, beta).
  return flip_ ? 1.0 - detail::regularized_incomplete_beta(alpha_, beta_, 1.0 - y)
               : detail::regularized_incomplete_beta(alpha_, beta_, y);
}

// --- video / action pairs ----------------------------------------------------------------------
namespace detail {
template <class SV, class SA>
constexpr void require_sigma_samplers() {
  static_assert(std::same_as<typename SV::convention, noise_at_one>,
                "the video sampler draws data_at_one times; wrap it with with_convention<noise_at_one>(...)");
  static_assert(std::same_as<typename SA::convention, noise_at_one>,
                "the action sampler draws data_at_one times; wrap it with with_convention<noise_at_one>(...)");
}
}  // namespace detail

template <TimeSampler SV, TimeSampler SA, std::uniform_random_bit_generator G>
video_action_sigma sample_video_action(const SV& video, const SA& action, G& g) {
  detail::require_sigma_samplers<SV, SA>();
  video_action_sigma out;
  out.video = video.sample(g);
  out.action = action.sample(g);
  return out;
}

template <TimeSampler SV, TimeSampler SA, std::uniform_random_bit_generator G>
void fill_video_action(const SV& video_sampler,
                       const SA& action_sampler,
                       G& g,
                       std::span<sigma_time> video,
                       std::span<sigma_time> action) {
  detail::require_sigma_samplers<SV, SA>();
  WBWAM_CHECK_SIZE(action.size(), video.size(), "fill_video_action: action times (one per video time)");
  for (std::size_t b = 0; b < video.size(); ++b) {
    video[b] = video_sampler.sample(g);
    action[b] = action_sampler.sample(g);
  }
}

}  // namespace wbwam
