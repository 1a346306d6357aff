// SPDX-License-Identifier: BSD-3-Clause
// Training-time samplers for the flow time. Each is a small value type satisfying TimeSampler;
// every draw is a flow_time in [0, 1] of the sampler's convention, and every sampler exposes its
// exact CDF (used by the Kolmogorov–Smirnov tests).
#pragma once

#include <concepts>
#include <span>

#include "wbwam/core/random.hpp"
#include "wbwam/flow/time.hpp"

namespace wbwam {

/// A time sampler `S`. Required (for a 32-bit generator `G`, e.g. pcg32):
///   - `typename S::convention`          noise_at_one or data_at_one
///   - `s.sample(g)`                     -> flow_time<convention>, always in [0, 1]
///   - `s.fill(g, out)`                  fills a `std::span<flow_time<convention>>` (one draw per entry, in order)
///   - `s.cdf(x)`                        -> double, P(time <= x) for x in R (exact, for tests)
template <class S, class G = pcg32>
concept TimeSampler = requires {
  typename S::convention;
}
&&TimeConvention<typename S::convention>&& std::uniform_random_bit_generator<G>&& requires(
    const S& s, G& g, std::span<flow_time<typename S::convention>> out, double x) {
  { s.sample(g) } -> std::same_as<flow_time<typename S::convention>>;
  s.fill(g, out);
  { s.cdf(x) } -> std::convertible_to<double>;
};

/// Fast-WAM / WB-WAM default (b.1): u ~ U[0, 1), sigma = phi_s(u) = s u / (1 + (s - 1) u), s = 5.
/// CDF: P(sigma <= x) = phi_s^{-1}(x) = x / (s - (s - 1) x).
struct shifted_uniform_sampler {
  using convention = noise_at_one;
  explicit shifted_uniform_sampler(double shift = 5.0);
  double shift() const { return shift_; }
  template <std::uniform_random_bit_generator G>
  sigma_time sample(G& g) const;
  template <std::uniform_random_bit_generator G>
  void fill(G& g, std::span<sigma_time> out) const;
  double cdf(double x) const;

 private:
  double shift_;
};

/// sigma ~ U[0, 1) (shift 1). CDF x.
struct uniform_sampler {
  using convention = noise_at_one;
  template <std::uniform_random_bit_generator G>
  sigma_time sample(G& g) const;
  template <std::uniform_random_bit_generator G>
  void fill(G& g, std::span<sigma_time> out) const;
  double cdf(double x) const;
};

/// Logit-normal (SD3 / DiT4DiT video): sigma = 1 / (1 + exp(-(m + s z))), z ~ N(0, 1).
/// CDF: Phi((logit(x) - m) / s).
struct logit_normal_sampler {
  using convention = noise_at_one;
  explicit logit_normal_sampler(double m = 0.0, double s = 1.0);
  double m() const { return m_; }
  double s() const { return s_; }
  template <std::uniform_random_bit_generator G>
  sigma_time sample(G& g) const;
  template <std::uniform_random_bit_generator G>
  void fill(G& g, std::span<sigma_time> out) const;
  double cdf(double x) const;

 private:
  double m_;
  double s_;
};

/// Scaled Beta: time = offset + scale * X with X = Beta(alpha, beta) (or X = 1 - Beta when `flip`),
/// in convention `Convention`. The constructor requires offset >= 0 and offset + scale <= 1, so
/// draws never leave [0, 1]. See openpi_beta_sampler() and gr00t_n16_beta_sampler().
template <TimeConvention Convention>
struct scaled_beta_sampler {
  using convention = Convention;
  scaled_beta_sampler(double alpha, double beta, double scale, double offset, bool flip = false);
  template <std::uniform_random_bit_generator G>
  flow_time<Convention> sample(G& g) const;
  template <std::uniform_random_bit_generator G>
  void fill(G& g, std::span<flow_time<Convention>> out) const;
  double cdf(double x) const;
  double alpha() const { return alpha_; }
  double beta() const { return beta_; }

 private:
  double alpha_, beta_, scale_, offset_;
  bool flip_;
};

/// openpi / LeRobot (b.5, b.7): tau = Beta(1.5, 1) * 0.999 + 0.001, noise at one.
inline scaled_beta_sampler<noise_at_one> openpi_beta_sampler() { return {1.5, 1.0, 0.999, 0.001}; }

/// GR00T N1.6 (b.6): t = (1 - Beta(1.5, 1)) * 0.999, data at one (convert with with_convention).
/// (N1/N1.5's t = (0.999 - Beta(1.5, 1)) / 0.999 can be negative and is deliberately not offered.)
inline scaled_beta_sampler<data_at_one> gr00t_n16_beta_sampler() { return {1.5, 1.0, 0.999, 0.0, true}; }

/// A sampler viewed in the other convention: draws are 1 - time, CDF x -> 1 - F(1 - x).
template <TimeConvention To, TimeSampler S>
struct converted_sampler {
  using convention = To;
  S inner;
  template <std::uniform_random_bit_generator G>
  flow_time<To> sample(G& g) const {
    return convert<To>(inner.sample(g));
  }
  template <std::uniform_random_bit_generator G>
  void fill(G& g, std::span<flow_time<To>> out) const {
    for (auto& t : out) t = sample(g);
  }
  double cdf(double x) const {
    if constexpr (std::same_as<To, typename S::convention>)
      return inner.cdf(x);
    else
      return 1.0 - inner.cdf(1.0 - x);  // continuous distributions: P(1 - T <= x) = 1 - F(1 - x)
  }
};

/// `with_convention<noise_at_one>(gr00t_n16_beta_sampler())` draws sigma = 1 - t.
template <TimeConvention To, TimeSampler S>
converted_sampler<To, S> with_convention(S s) {
  return converted_sampler<To, S>{s};
}

/// The two flow times of one training sample: video and action noise levels are drawn
/// independently (b.1 "Video and action draw independent sigma per sample").
struct video_action_sigma {
  sigma_time video;
  sigma_time action;
};

/// One independent (video, action) pair: the video draw first, then the action draw.
template <TimeSampler SV, TimeSampler SA, std::uniform_random_bit_generator G>
video_action_sigma sample_video_action(const SV& video, const SA& action, G& g);

/// A batch: video.size() == action.size() == B; entry b is sample b's pair (video draw, then action draw).
template <TimeSampler SV, TimeSampler SA, std::uniform_random_bit_generator G>
void fill_video_action(
    const SV& video_sampler, const SA& action_sampler, G& g, std::span<sigma_time> video, std::span<sigma_time> action);

}  // namespace wbwam

#include "wbwam/flow/detail/time_sampler_impl.hpp"
