// SPDX-License-Identifier: BSD-3-Clause
// Optimisation: AdamW with decoupled weight decay, warmup + cosine learning rate, gradient
// clipping by global norm, and an exponential moving average of the parameters.
#pragma once

#include <cmath>
#include <numbers>
#include <vector>

#include "wbwam/nn/parameters.hpp"

namespace wbwam::nn {

/// Linear warmup then cosine decay (the HuggingFace `get_cosine_schedule_with_warmup` shape, with
/// a floor): for step k (0-based, the number of optimiser steps already taken)
///   k < W:  lr = peak · k / W
///   k ≥ W:  lr = min + ½(peak − min)(1 + cos(π·p)),  p = min(1, (k − W)/(K − W))
/// so lr(W) = peak and lr(k ≥ K) = min. Requires 0 ≤ W ≤ K (W = K: peak after warmup).
struct warmup_cosine_schedule {
  double peak_lr = 1e-4;
  double min_lr = 0.0;
  long warmup_steps = 0;
  long total_steps = 1;

  double operator()(long step) const {
    WBWAM_CHECK(step >= 0, "warmup_cosine_schedule: expected a step >= 0, got ", step);
    WBWAM_CHECK(warmup_steps >= 0 && total_steps >= warmup_steps && peak_lr >= min_lr && min_lr >= 0,
                "warmup_cosine_schedule: expected 0 <= warmup <= total and 0 <= min_lr <= peak_lr, got warmup ",
                warmup_steps, ", total ", total_steps, ", min_lr ", min_lr, ", peak_lr ", peak_lr);
    if (step < warmup_steps) return peak_lr * static_cast<double>(step) / static_cast<double>(warmup_steps);
    if (total_steps == warmup_steps) return peak_lr;
    const double p =
        std::min(1.0, static_cast<double>(step - warmup_steps) / static_cast<double>(total_steps - warmup_steps));
    return min_lr + 0.5 * (peak_lr - min_lr) * (1.0 + std::cos(std::numbers::pi * p));
  }
};

/// AdamW hyper-parameters (Loshchilov & Hutter 2019). Defaults: PyTorch's, with WB-WAM's 1e-2 decay.
struct adamw_config {
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 1e-2;
  /// Decay only parameters with ndim >= 2 (WB-WAM: none on biases, norm weights, other 1-D tensors).
  bool decay_only_matrices = true;
};

/// AdamW (Loshchilov & Hutter 2019, Algorithm 2, PyTorch's ordering). Per parameter θ with gradient g,
/// at step t = 1, 2, …:
///   θ ← θ − lr·λ·θ                     (decoupled decay, only where it applies)
///   m ← β₁m + (1 − β₁)g,  v ← β₂v + (1 − β₂)g²
///   θ ← θ − lr · (m / (1 − β₁ᵗ)) / (sqrt(v / (1 − β₂ᵗ)) + ε)
/// The moments are allocated at construction (one per registry entry); `step` never allocates.
/// Parameters that are `frozen` or `idle` (nn/parameters.hpp) are skipped entirely — no decay, no
/// moment update — as PyTorch's AdamW skips parameters whose `grad` is None.
template <class Scalar>
class adamw {
 public:
  adamw(const parameter_registry<Scalar>& reg, adamw_config cfg = {}) : cfg_(cfg) {
    WBWAM_CHECK(
        cfg.beta1 >= 0 && cfg.beta1 < 1 && cfg.beta2 >= 0 && cfg.beta2 < 1 && cfg.eps > 0 && cfg.weight_decay >= 0,
        "adamw: expected betas in [0, 1), eps > 0, weight_decay >= 0, got ", cfg.beta1, ", ", cfg.beta2, ", ", cfg.eps,
        ", ", cfg.weight_decay);
    for (const auto& p : reg) {
      m_.push_back(matrix<Scalar>::Zero(p.value.rows(), p.value.cols()));
      v_.push_back(matrix<Scalar>::Zero(p.value.rows(), p.value.cols()));
    }
  }

  long steps() const { return t_; }
  const adamw_config& config() const { return cfg_; }
  const matrix<Scalar>& first_moment(std::size_t i) const { return m_[i]; }
  const matrix<Scalar>& second_moment(std::size_t i) const { return v_[i]; }

  /// One update of every parameter of `reg` (the registry it was built for) with learning rate lr.
  void step(parameter_registry<Scalar>& reg, double lr) {
    WBWAM_CHECK(reg.size() == m_.size(), "adamw::step: expected the registry of ", m_.size(),
                " parameters it was built for, got ", reg.size());
    WBWAM_CHECK(std::isfinite(lr) && lr >= 0, "adamw::step: expected a finite lr >= 0, got ", lr);
    ++t_;
    const double bc1 = 1.0 - std::pow(cfg_.beta1, static_cast<double>(t_));
    const double bc2 = 1.0 - std::pow(cfg_.beta2, static_cast<double>(t_));
    const auto b1 = static_cast<Scalar>(cfg_.beta1), b2 = static_cast<Scalar>(cfg_.beta2);
    const auto step_size = static_cast<Scalar>(lr / bc1);
    const auto inv_sqrt_bc2 = static_cast<Scalar>(1.0 / std::sqrt(bc2));
    const auto eps = static_cast<Scalar>(cfg_.eps);
    for (std::size_t i = 0; i < m_.size(); ++i) {
      auto& p = reg[i];
      WBWAM_CHECK(p.value.rows() == m_[i].rows() && p.value.cols() == m_[i].cols(), "adamw::step: parameter '", p.name,
                  "' changed shape");
      if (p.frozen || p.idle) continue;
      const bool decay = cfg_.weight_decay > 0 && (!cfg_.decay_only_matrices || p.ndim() >= 2);
      const auto keep = static_cast<Scalar>(decay ? 1.0 - lr * cfg_.weight_decay : 1.0);
      m_[i] = b1 * m_[i] + (Scalar(1) - b1) * p.grad;
      v_[i] = b2 * v_[i] + (Scalar(1) - b2) * p.grad.cwiseAbs2();
      p.value.array() =
          keep * p.value.array() - step_size * m_[i].array() / (v_[i].array().sqrt() * inv_sqrt_bc2 + eps);
    }
  }

 private:
  adamw_config cfg_;
  std::vector<matrix<Scalar>> m_, v_;
  long t_ = 0;
};

/// The global gradient norm ‖g‖ = sqrt(Σ_params Σ g²) (accumulated in double; frozen parameters excluded).
template <class Scalar>
double grad_global_norm(const parameter_registry<Scalar>& reg) {
  double sq = 0;
  for (const auto& p : reg)
    if (!p.frozen) sq += static_cast<double>(p.grad.squaredNorm());
  return std::sqrt(sq);
}

/// Clip gradients by global norm (PyTorch clip_grad_norm_): if ‖g‖ > max_norm, g ← g · max_norm/(‖g‖ + 1e-6).
/// Returns ‖g‖ before clipping. A non-finite norm (NaN/inf gradients) throws wbwam::error.
template <class Scalar>
double clip_grad_norm(parameter_registry<Scalar>& reg, double max_norm) {
  WBWAM_CHECK(max_norm > 0, "clip_grad_norm: expected max_norm > 0, got ", max_norm);
  const double norm = grad_global_norm(reg);
  WBWAM_CHECK(std::isfinite(norm), "clip_grad_norm: the global gradient norm is ", norm,
              " (expected finite: a gradient holds NaN or inf)");
  if (norm > max_norm) {
    const auto c = static_cast<Scalar>(max_norm / (norm + 1e-6));
    for (auto& p : reg)
      if (!p.frozen) p.grad *= c;
  }
  return norm;
}

/// Exponential moving average of the parameters: θ̄ ← d·θ̄ + (1 − d)·θ after each step, θ̄₀ = θ₀.
template <class Scalar>
class ema {
 public:
  ema(const parameter_registry<Scalar>& reg, double decay) : decay_(decay) {
    WBWAM_CHECK(decay >= 0 && decay <= 1, "ema: expected a decay in [0, 1], got ", decay);
    for (const auto& p : reg) shadow_.push_back(p.value);
  }
  double decay() const { return decay_; }
  void update(const parameter_registry<Scalar>& reg) {
    WBWAM_CHECK(reg.size() == shadow_.size(), "ema::update: expected the registry of ", shadow_.size(),
                " parameters it was built for, got ", reg.size());
    const auto d = static_cast<Scalar>(decay_);
    for (std::size_t i = 0; i < shadow_.size(); ++i) shadow_[i] = d * shadow_[i] + (Scalar(1) - d) * reg[i].value;
  }
  const matrix<Scalar>& average(std::size_t i) const { return shadow_[i]; }
  /// Write the averages into the registry's values (e.g. before saving or evaluating).
  void copy_to(parameter_registry<Scalar>& reg) const {
    WBWAM_CHECK(reg.size() == shadow_.size(), "ema::copy_to: expected the registry of ", shadow_.size(),
                " parameters it was built for, got ", reg.size());
    for (std::size_t i = 0; i < shadow_.size(); ++i) reg[i].value = shadow_[i];
  }

 private:
  double decay_;
  std::vector<matrix<Scalar>> shadow_;
};

}  // namespace wbwam::nn
