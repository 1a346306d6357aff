// SPDX-License-Identifier: BSD-3-Clause
// Optimisation: AdamW with decoupled weight decay, warmup + cosine learning rate (lr_schedule.hpp),
// gradient clipping by global norm, an exponential moving average of the parameters, and the WB-WAM
// reference trainer's preset of all of them (`reference_trainer_preset`).
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "wbwam/nn/lr_schedule.hpp"
#include "wbwam/nn/parameters.hpp"

namespace wbwam::nn {

/// AdamW hyper-parameters (Loshchilov & Hutter 2019). Defaults: PyTorch's, with WB-WAM's 1e-2 decay.
struct adamw_config {
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 1e-2;
  /// The default of every parameter's decay flag: decay only parameters with ndim >= 2 (WB-WAM: none
  /// on biases, norm weights, other 1-D tensors). Change single flags with adamw::set_decay.
  bool decay_only_matrices = true;
};

/// AdamW (Loshchilov & Hutter 2019, Algorithm 2, PyTorch's ordering). Per parameter θ with gradient g,
/// at step t = 1, 2, …:
///   θ ← θ − lr·λ·θ                     (decoupled decay, only where it applies)
///   m ← β₁m + (1 − β₁)g,  v ← β₂v + (1 − β₂)g²
///   θ ← θ − lr · (m / (1 − β₁ᵗ)) / (sqrt(v / (1 − β₂ᵗ)) + ε)
/// Each parameter has a decay flag (default: ndim >= 2 when `decay_only_matrices`, else true;
/// `set_decay` overrides it).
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
      names_.push_back(p.name);
      decay_.push_back(!cfg.decay_only_matrices || p.ndim() >= 2 ? 1 : 0);
    }
  }

  /// Whether parameter i (registry order) / `name` gets weight decay.
  bool decays(std::size_t i) const { return decay_.at(i) != 0; }
  bool decays(const std::string& name) const { return decays(index_of(name)); }
  /// Override the rank-derived decay flag of `name` (e.g. no decay for an idle expert).
  void set_decay(const std::string& name, bool decay) { decay_[index_of(name)] = decay ? 1 : 0; }

  long steps() const { return t_; }
  const adamw_config& config() const { return cfg_; }
  const matrix<Scalar>& first_moment(std::size_t i) const { return m_[i]; }
  const matrix<Scalar>& second_moment(std::size_t i) const { return v_[i]; }
  /// Restores the moments and the step count (a resume from a training checkpoint,
  /// train/checkpoint.hpp): one m and one v per parameter, in registry order, of the shapes the
  /// optimiser was built with, finite. Nothing changes when a check fails.
  void restore(std::vector<matrix<Scalar>> m, std::vector<matrix<Scalar>> v, long steps) {
    WBWAM_CHECK(m.size() == m_.size() && v.size() == v_.size(), "adamw::restore: expected ", m_.size(),
                " first and second moments, got ", m.size(), " and ", v.size());
    WBWAM_CHECK(steps >= 0, "adamw::restore: expected a step count >= 0, got ", steps);
    for (std::size_t i = 0; i < m_.size(); ++i) {
      WBWAM_CHECK(m[i].rows() == m_[i].rows() && m[i].cols() == m_[i].cols() && v[i].rows() == v_[i].rows() &&
                      v[i].cols() == v_[i].cols(),
                  "adamw::restore: the moments of '", names_[i], "' have the wrong shape");
      WBWAM_CHECK(m[i].allFinite() && v[i].allFinite() && (v[i].array() >= Scalar(0)).all(), "adamw::restore: the moments of '",
                  names_[i], "' hold NaN, inf or a negative second moment");
    }
    m_ = std::move(m);
    v_ = std::move(v);
    t_ = steps;
  }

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
      const bool decay = cfg_.weight_decay > 0 && decay_[i] != 0;
      const auto keep = static_cast<Scalar>(decay ? 1.0 - lr * cfg_.weight_decay : 1.0);
      m_[i] = b1 * m_[i] + (Scalar(1) - b1) * p.grad;
      v_[i] = b2 * v_[i] + (Scalar(1) - b2) * p.grad.cwiseAbs2();
      p.value.array() =
          keep * p.value.array() - step_size * m_[i].array() / (v_[i].array().sqrt() * inv_sqrt_bc2 + eps);
    }
  }

 private:
  std::size_t index_of(const std::string& name) const {
    for (std::size_t i = 0; i < names_.size(); ++i)
      if (names_[i] == name) return i;
    ::wbwam::detail::raise(::wbwam::detail::concat("adamw: unknown parameter name '", name, "' (", names_.size(),
                                                 " parameters registered)"));
  }
  adamw_config cfg_;
  std::vector<matrix<Scalar>> m_, v_;
  std::vector<std::string> names_;
  std::vector<unsigned char> decay_;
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

/// Clip gradients by global norm, exactly PyTorch's clip_grad_norm_ (the reference trainer's
/// `accelerator.clip_grad_norm_(params, max_grad_norm)`): with c = max_norm/(‖g‖ + 1e-6), every
/// gradient is multiplied by c when c < 1 (so also when ‖g‖ is within 1e-6 below max_norm), else
/// left alone. Returns ‖g‖ before clipping. A non-finite norm (NaN/inf gradients) throws wbwam::error.
template <class Scalar>
double clip_grad_norm(parameter_registry<Scalar>& reg, double max_norm) {
  WBWAM_CHECK(max_norm > 0, "clip_grad_norm: expected max_norm > 0, got ", max_norm);
  const double norm = grad_global_norm(reg);
  WBWAM_CHECK(std::isfinite(norm), "clip_grad_norm: the global gradient norm is ", norm,
              " (expected finite: a gradient holds NaN or inf)");
  const double c = max_norm / (norm + 1e-6);
  if (c < 1.0) {
    const auto cs = static_cast<Scalar>(c);
    for (auto& p : reg)
      if (!p.frozen) p.grad *= cs;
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

/// Everything the WB-WAM reference trainer fixes about optimisation, as one value
/// (`training/src/wbwam/trainer.py`: `torch.optim.AdamW(param_groups, betas=(0.9, 0.95))`,
/// `_build_scheduler`, `accelerator.clip_grad_norm_(…, max_grad_norm)`; `midtrain.yaml` /
/// `posttrain.yaml`: learning_rate 1e-4, weight_decay 1e-2, max_grad_norm 1.0; no EMA).
/// Use: `adamw<S> opt(reg, p.optimizer)`, each step `clip_grad_norm(reg, p.max_grad_norm)` then
/// `opt.step(reg, p.schedule(k))`; keep an `ema` only if `p.ema_decay > 0`.
struct trainer_preset {
  adamw_config optimizer;           ///< β = (0.9, 0.95), ε = 1e-8, λ = 1e-2 on ≥ 2-D parameters only
  warmup_cosine_schedule schedule;  ///< warm-up from lr/W over 5 % of the steps, cosine to 0.01·lr
  double max_grad_norm = 1.0;       ///< global-norm clipping threshold
  double ema_decay = 0.0;           ///< 0: no EMA (the reference keeps none)
};

/// The reference trainer's preset for `total_steps` optimiser steps at peak learning rate `lr`
/// (default 1e-4): adamw_config{0.9, 0.95, 1e-8, 1e-2, decay_only_matrices = true},
/// reference_warmup_cosine(lr, total_steps), max_grad_norm 1.0, ema_decay 0 (off).
inline trainer_preset reference_trainer_preset(long total_steps, double lr = 1e-4) {
  trainer_preset p;
  p.optimizer.beta1 = 0.9;
  p.optimizer.beta2 = 0.95;
  p.optimizer.eps = 1e-8;
  p.optimizer.weight_decay = 1e-2;
  p.optimizer.decay_only_matrices = true;
  p.schedule = reference_warmup_cosine(lr, total_steps);
  p.max_grad_norm = 1.0;
  p.ema_decay = 0.0;
  return p;
}

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(adamw);

}  // namespace wbwam::nn
