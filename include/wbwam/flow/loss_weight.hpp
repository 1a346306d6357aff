// SPDX-License-Identifier: BSD-3-Clause
// Per-sample loss weights over flow time. The training loss of one modality is
// mean_b( w(sigma_b) * MSE_b ) (flow-matching.md b.1).
#pragma once

#include <concepts>

#include "wbwam/flow/time.hpp"

namespace wbwam {

/// A loss weight `W`. Required:
///   - `w(sigma)` -> double for a `sigma_time` sigma; O(1), no allocation (any normalisation grid is
///     computed once in the constructor).
template <class W>
concept LossWeight = std::copy_constructible<W> && requires(const W& w, sigma_time sigma) {
  { w(sigma) } -> std::convertible_to<double>;
};

/// The Fast-WAM / WB-WAM Gaussian bump (b.1, `scheduler_continuous.py`, origin DiffSynth-Studio):
///   g(t) = exp(-2 ((t - 500) / 1000)^2),  t = 1000 sigma,
///   grid u_k = 1 - k / 1000 (k = 0..999), t_k = 1000 phi_s(u_k),
///   y_min = min_k g(t_k),  Z = mean_k (g(t_k) - y_min),
///   w(sigma) = (g(1000 sigma) - y_min) / (Z + 1e-10).
/// With s = 5: y_min = exp(-1/2), Z ~ 0.1895, w(0) = w(1) = 0, w(0.5) ~ 2.08, w(sigma) = w(1 - sigma).
class gaussian_bump_weight {
 public:
  explicit gaussian_bump_weight(double shift = 5.0, int grid_size = 1000);
  double operator()(sigma_time sigma) const;
  double g(double timestep) const;  ///< the unnormalised bump g(t), t in [0, 1000]
  double y_min() const { return y_min_; }
  double normalizer() const { return z_; }  ///< Z
  double shift() const { return shift_; }

 private:
  double shift_;
  double y_min_;
  double z_;
};

/// w(sigma) = 1 (openpi, GR00T, LeRobot: plain MSE).
struct uniform_weight {
  double operator()(sigma_time) const { return 1.0; }
};

}  // namespace wbwam

#include "wbwam/flow/detail/loss_weight_impl.hpp"
