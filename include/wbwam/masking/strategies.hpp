// SPDX-License-Identifier: BSD-3-Clause
// Mask strategies for the flow-matching action loss (models of MaskStrategy).
//
// Notation (WB-WAM / Fast-WAM convention): y_σ = (1 − σ)·y0 + σ·ε, target u = ε − y0, prediction v̂,
// mask M ∈ {0, 1}^[B, T, D] (1 = valid), per-sample loss weight w_b = w(σ_b) (flow/ computes it; here it
// is an input span). Every loss also writes its exact gradient ∂L/∂v̂ into `grad`.
#pragma once

#include <span>
#include <string_view>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/masking/concepts.hpp"

namespace wbwam {

/// The WB-WAM reference (`wbwam.py`, `training_loss`): the mask zeroes the clean action y0, the noisy
/// input y_σ and the target u; the loss ignores the mask and is the FULL-tensor mean
///   L = (1/B) Σ_b w_b · (1/(T·D)) Σ_{t,d} (v̂ − u)²,   ∂L/∂v̂_btd = 2·w_b·(v̂ − u)_btd / (B·T·D),
/// so padded dims (u = 0 there) are trained to output zero velocity. The mask is still checked (shape,
/// 0/1 entries), as the reference uses it "for shape validation".
struct reference_masking {
  static constexpr std::string_view name = "reference";

  template <TensorBackend Backend>
  void prepare(typename Backend::view y0,
               typename Backend::view y_sigma,
               typename Backend::view u,
               typename Backend::const_view mask) const;

  template <TensorBackend Backend>
  typename Backend::scalar loss(typename Backend::const_view v_hat,
                                typename Backend::const_view u,
                                typename Backend::const_view mask,
                                std::span<const typename Backend::scalar> w,
                                typename Backend::view grad) const;
};

/// How `masked_mean_masking` averages.
enum class masked_mean_reduction {
  /// GR00T: L = Σ_b w_b Σ_{t,d} M·(v̂ − u)² / (Σ_{b,t,d} M + eps). Σ M = 0 → L = 0, ∂L/∂v̂ = 0.
  whole_batch,
  /// L = (1/B) Σ_b w_b Σ_{t,d} M_b·(v̂ − u)² / (Σ_{t,d} M_b + eps). A sample with Σ M_b = 0 contributes 0
  /// (and a zero gradient) but still counts in the 1/B.
  per_sample,
};

/// Masked mean (GR00T `Σ(mse·action_mask)/Σ mask`): masked entries never enter the loss, so their
/// gradient is exactly zero. `eps` is added to the denominator (GR00T N1.6 uses 1e-6; default 0, and
/// Σ M = 0 is guarded either way). With `zero_inputs` it also zeroes y0, y_σ, u like the reference;
/// GR00T itself does not (default false).
struct masked_mean_masking {
  static constexpr std::string_view name = "masked_mean";
  masked_mean_reduction reduction = masked_mean_reduction::whole_batch;
  double eps = 0.0;
  bool zero_inputs = false;

  template <TensorBackend Backend>
  void prepare(typename Backend::view y0,
               typename Backend::view y_sigma,
               typename Backend::view u,
               typename Backend::const_view mask) const;

  template <TensorBackend Backend>
  typename Backend::scalar loss(typename Backend::const_view v_hat,
                                typename Backend::const_view u,
                                typename Backend::const_view mask,
                                std::span<const typename Backend::scalar> w,
                                typename Backend::view grad) const;
};

/// No masking (openpi style): `prepare` changes nothing, the loss is the plain weighted mean
/// L = (1/B) Σ_b w_b · mean_{t,d} (v̂ − u)². The mask's shape is checked, its values are ignored.
struct no_masking {
  static constexpr std::string_view name = "none";

  template <TensorBackend Backend>
  void prepare(typename Backend::view y0,
               typename Backend::view y_sigma,
               typename Backend::view u,
               typename Backend::const_view mask) const;

  template <TensorBackend Backend>
  typename Backend::scalar loss(typename Backend::const_view v_hat,
                                typename Backend::const_view u,
                                typename Backend::const_view mask,
                                std::span<const typename Backend::scalar> w,
                                typename Backend::view grad) const;
};

/// x ⊙= M in place (inference: re-zero the masked dims after every solver step, reference
/// `_zero_inference_action_padding`). Checks shape and 0/1 entries.
template <TensorBackend Backend>
void zero_masked(typename Backend::view x, typename Backend::const_view mask);

/// Throws wbwam::error unless every entry of `mask` is exactly 0 or 1 (the message names the first
/// offending [b, t, d]). Masks are validity flags; soft weights belong in w(σ).
template <TensorBackend Backend>
void check_binary_mask(typename Backend::const_view mask, const char* what);

}  // namespace wbwam

#include "wbwam/masking/detail/strategies_impl.hpp"
