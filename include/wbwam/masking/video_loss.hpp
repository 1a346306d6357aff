// SPDX-License-Identifier: BSD-3-Clause
// The video flow-matching loss of WB-WAM / Fast-WAM (frame 0 is the clean conditioning frame).
#pragma once

#include <span>

#include "wbwam/backend/concepts.hpp"

namespace wbwam {

/// Video latents as a backend [B, F, K] tensor (F latent frames, K features per frame, frame 0 = the
/// conditioning frame, always clean). With w_b = w(σ_v,b) and h_b = has_video[b]:
///   L = (1/B) Σ_b h_b · w_b · (1/((F − 1)·K)) Σ_{f ≥ 1, k} (v̂ − u)²_bfk,
///   ∂L/∂v̂_bfk = 2·h_b·w_b·(v̂ − u)_bfk / (B·(F − 1)·K) for f ≥ 1, and 0 for f = 0.
/// Samples without video contribute 0 but count in the 1/B (reference: the per-sample loss is zeroed
/// where `has_video` is false, then averaged over the batch). Writes the gradient into `grad`; no
/// allocation. Errors: F < 2, mismatched shapes, non-finite v̂ or u, spans of the wrong length,
/// non-finite or negative weights.
template <TensorBackend Backend>
typename Backend::scalar video_loss(typename Backend::const_view v_hat,
                                    typename Backend::const_view u,
                                    std::span<const bool> has_video,
                                    std::span<const typename Backend::scalar> w,
                                    typename Backend::view grad);

}  // namespace wbwam

#include "wbwam/masking/detail/video_loss_impl.hpp"
