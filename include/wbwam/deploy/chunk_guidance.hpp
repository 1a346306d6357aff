// SPDX-License-Identifier: BSD-3-Clause
// Guidance toward the previous chunk in the ΠGDM form (pseudoinverse-guided diffusion, Song et al.
// 2023; its use for real-time chunking: Black et al. 2025, "Real-Time Execution of Action Chunking
// Flow Policies", Algorithm 1) — beyond the reference, which ships `rtc_mode: 'off'`
// (flow-matching.md §b.4 "RTC plumbing"). At every denoising step, in the library's convention
// (σ = 1 noise → 0 data, y_σ = (1 − σ)a + σε, v = dy/dσ = ε − a; flow-matching.md §b.1, docs/flow.md):
//   x̂₀ = x − σ·v(x)                                   (the clean-sample estimate, §b.3)
//   e  = W ⊙ (y_prev − x̂₀)                             (rows of the previous chunk's unexecuted rest)
//   g  = eᵀ ∂x̂₀/∂x = e − σ·(∂v/∂x)ᵀ e                  (the network's backward: a vector–Jacobian product)
//   ṽ  = v − λ(σ)·g,  λ(σ) = min(β, (1 − τ)/τ · 1/r_τ²), τ = 1 − σ, r_τ² = (1 − τ)²/(τ² + (1 − τ)²)
// i.e. λ(σ) = min(β, (σ² + (1 − σ)²)/(σ(1 − σ))) (∞ at σ ∈ {0, 1}, so β there), β = 5 (the paper's
// value). The sign: the paper integrates τ: 0 → 1 with v_τ = −v, so its "+λ·g" is "−λ·g" here.
// W is the inpainting soft mask (frozen rows 1, then the exponential ramp, then 0;
// inpainting_weights). Optionally the inpainting blend of chunk_inpainting.hpp runs after each step
// too (`inpaint`). The field must give the vector–Jacobian product (DifferentiableVelocityField;
// for the MoT: deploy/mot_action_field.hpp, the action expert's backward).
#pragma once

#include <array>
#include <concepts>
#include <cstdint>

#include "wbwam/deploy/chunk_inpainting.hpp"

namespace wbwam::deploy {

/// A velocity field over backend B that also gives its vector–Jacobian product: after `f(x, σ, v)`,
/// `f.vjp(e, out)` sets out = (∂v/∂x)ᵀ e at that same (x, σ) (the network's backward pass).
template <class F, class B>
concept DifferentiableVelocityField =
    VelocityField<F, B> && requires(F& f, typename B::const_view e, typename B::view out) { f.vjp(e, out); };

struct guidance_config {
  int execute_rows = executed_rows;  ///< rows of the previous chunk already executed (20)
  int frozen_rows = 1;               ///< W = 1 rows
  int ramp_rows = 6;                 ///< exponential-ramp rows of W after them
  double beta_max = 5.0;             ///< β, the cap of the guidance weight (Black et al. 2025: 5)
  bool inpaint = false;              ///< also the inpainting blend after each step (chunk_inpainting.hpp)
};

/// λ(σ) = min(β, (σ² + (1 − σ)²)/(σ(1 − σ))), β at σ = 0 and σ = 1. Throws for σ outside [0, 1]
/// or β ≤ 0 / non-finite.
double pigdm_guidance_weight(double sigma, double beta_max);

/// One guided Euler step's ingredients, for a test or another solver: given v = f(x, σ) just
/// computed, the target y [32, 96] and the weights W, overwrites v with ṽ = v − λ(σ)·g and returns
/// ‖e‖∞. `e`, `u` are scratch chunks. Calls f.vjp once. With `mask` (0/1), e ⊙= mask: masked dims
/// (padding, a robot's missing hands) neither pull nor are pulled.
template <class Field>
  requires DifferentiableVelocityField<Field, eigen_backend<float>>
double pigdm_guide(Field& f, const chunk_buffer& x, double sigma, const chunk_buffer& y,
                   const std::array<double, chunk_horizon>& w, double beta_max, chunk_buffer& v, chunk_buffer& e,
                   chunk_buffer& u, const chunk_buffer* mask = nullptr);

/// A flow-matching chunk source with ΠGDM guidance of each chunk's first rows toward the previous
/// output's unexecuted rows (the first chunk is sampled freely: equal to flow_chunk_source's).
/// Same noise (fixed seed), schedule and Euler steps as flow_chunk_source; `post(out)` after
/// sampling, not applied to the stored previous chunk. Allocation-free after construction when the
/// field's calls are.
template <class Field, class Post = void (*)(chunk_buffer&)>
  requires DifferentiableVelocityField<Field, eigen_backend<float>>
class guided_chunk_source {
 public:
  using B = eigen_backend<float>;
  guided_chunk_source(Field field, const guidance_config& config, Post post = [](chunk_buffer&) {},
                      std::size_t steps = 20, double shift = 5.0, std::uint64_t seed = 42);
  void operator()(std::uint64_t request_id, chunk_buffer& out);
  /// A 0/1 validity mask of the chunk (as inference_inputs::action_mask): x ⊙= mask on entry and
  /// after every step, and the guidance error is masked, so masked dims come out exactly 0. Throws
  /// for a value other than 0 and 1. Default: every dim valid.
  void set_mask(const chunk_buffer& mask);
  /// Forget the previous chunk: the next one is sampled freely (e.g. after a re-arm).
  void reset() { have_prev_ = false; }
  const std::array<double, chunk_horizon>& weights() const { return w_; }
  Field& field() { return field_; }
  /// ‖e‖∞ of the last call's last guided step (0 for the first chunk, which is not guided).
  double last_error() const { return last_error_; }

 private:
  Field field_;
  Post post_;
  guidance_config config_;
  shifted_schedule schedule_;
  std::uint64_t seed_;
  std::array<double, chunk_horizon> w_;
  chunk_buffer eps_, v_, prev_, target_, e_, u_, mask_;
  bool have_prev_ = false, masked_ = false;
  double last_error_ = 0;
};

}  // namespace wbwam::deploy

#include "wbwam/deploy/detail/chunk_guidance_impl.hpp"
