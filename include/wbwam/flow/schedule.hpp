// SPDX-License-Identifier: BSD-3-Clause
// Inference schedules: the decreasing sigma grid 1 = sigma_0 > ... > sigma_N = 0 an ODE solver
// walks from noise to data.
#pragma once

#include <concepts>
#include <cstddef>
#include <optional>
#include <vector>

#include "wbwam/flow/time.hpp"

namespace wbwam {

/// A schedule `S` (noise at one). Required:
///   - `typename S::convention`   noise_at_one
///   - `s.steps()`                -> std::size_t N >= 1
///   - `s.sigma(k)`               -> double for k = 0..N: sigma_0 = 1, strictly decreasing, sigma_N = 0
/// integrate() checks these properties once per call.
template <class S>
concept Schedule = std::same_as<typename S::convention, noise_at_one> && requires(const S& s, std::size_t k) {
  { s.steps() } -> std::convertible_to<std::size_t>;
  { s.sigma(k) } -> std::convertible_to<double>;
};

/// Fast-WAM `build_inference_schedule` (b.1): u = linspace(1, 0, N + 1), sigma_k = phi_s(u_k).
/// Defaults N = 20, s = 5 (WB-WAM deploy config). `sigma_shift`, when given, overrides `shift`
/// (the reference's optional argument). N = 20: 1, .990, .978, ..., .357, .208, 0.
class shifted_schedule {
 public:
  using convention = noise_at_one;
  explicit shifted_schedule(std::size_t steps = 20, double shift = 5.0, std::optional<double> sigma_shift = {});
  std::size_t steps() const { return sigmas_.size() - 1; }
  double sigma(std::size_t k) const { return sigmas_[k]; }
  double shift() const { return shift_; }
  /// Model timestep of step k < N: 1000 sigma_k.
  double timestep(std::size_t k) const { return num_train_timesteps * sigmas_[k]; }
  const std::vector<double>& sigmas() const { return sigmas_; }

 private:
  double shift_;
  std::vector<double> sigmas_;
};

/// Plain linear grid sigma_k = 1 - k / N (openpi's dt = -1/N; GR00T's t_k = k / N after sigma = 1 - t).
class linear_schedule {
 public:
  using convention = noise_at_one;
  explicit linear_schedule(std::size_t steps = 10);
  std::size_t steps() const { return steps_; }
  double sigma(std::size_t k) const {
    return k >= steps_ ? 0.0 : 1.0 - static_cast<double>(k) / static_cast<double>(steps_);
  }
  double timestep(std::size_t k) const { return num_train_timesteps * sigma(k); }

 private:
  std::size_t steps_;
};

}  // namespace wbwam

#include "wbwam/flow/detail/schedule_impl.hpp"
