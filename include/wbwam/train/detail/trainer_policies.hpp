// SPDX-License-Identifier: BSD-3-Clause
// The trainer's run-time choice of time sampler and loss weight (config `flow.time_sampler`,
// `flow.loss_weight`) as one TimeSampler / LossWeight each, so that the training step is
// instantiated once.
#pragma once

#include <span>
#include <string>
#include <variant>

#include "wbwam/flow/loss_weight.hpp"
#include "wbwam/flow/time_sampler.hpp"
#include "wbwam/train/config.hpp"

namespace wbwam::train::detail {

struct any_time_sampler {
  using convention = noise_at_one;
  std::variant<shifted_uniform_sampler, uniform_sampler, logit_normal_sampler> s;

  static any_time_sampler from(const flow_config& f) {
    if (f.time_sampler == "shifted") return {shifted_uniform_sampler(f.shift)};
    if (f.time_sampler == "uniform") return {uniform_sampler{}};
    WBWAM_CHECK(f.time_sampler == "logit_normal", "trainer: unknown flow.time_sampler '", f.time_sampler,
                "' (expected shifted, uniform or logit_normal)");
    return {logit_normal_sampler(f.logit_m, f.logit_s)};
  }
  template <std::uniform_random_bit_generator G>
  sigma_time sample(G& g) const {
    return std::visit([&](const auto& x) { return x.sample(g); }, s);
  }
  template <std::uniform_random_bit_generator G>
  void fill(G& g, std::span<sigma_time> out) const {
    std::visit([&](const auto& x) { x.fill(g, out); }, s);
  }
  double cdf(double x) const {
    return std::visit([&](const auto& v) { return v.cdf(x); }, s);
  }
};

struct any_loss_weight {
  std::variant<gaussian_bump_weight, uniform_weight> w;

  static any_loss_weight from(const flow_config& f) {
    if (f.loss_weight == "gaussian_bump") return {gaussian_bump_weight(f.shift)};
    WBWAM_CHECK(f.loss_weight == "uniform", "trainer: unknown flow.loss_weight '", f.loss_weight,
                "' (expected gaussian_bump or uniform)");
    return {uniform_weight{}};
  }
  double operator()(sigma_time sigma) const {
    return std::visit([&](const auto& x) { return static_cast<double>(x(sigma)); }, w);
  }
};

/// SplitMix64 (Steele et al. 2014): the per-step seed of the flow step's generator.
constexpr std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace wbwam::train::detail
