// SPDX-License-Identifier: BSD-3-Clause
// The MaskStrategy concept: how a [B, T, D] validity mask enters the flow-matching action loss.
#pragma once

#include <concepts>
#include <span>
#include <string_view>

#include "wbwam/backend/concepts.hpp"

namespace wbwam {

/// A mask strategy `S` over a TensorBackend `Backend` provides (all hot calls allocation-free):
///
///  - `S::name`                                   a `std::string_view` naming it ("reference", ...)
///  - `s.template prepare<Backend>(y0, y_sigma, u, mask)`
///        views y0, y_sigma, u ([B, T, D], `Backend::view`) and mask (`Backend::const_view`):
///        zero whatever the strategy says must not carry signal where mask = 0.
///  - `s.template loss<Backend>(v_hat, u, mask, w, grad)` -> convertible to `Backend::scalar`
///        v_hat, u, mask: `Backend::const_view` [B, T, D]; w: `std::span<const scalar>` of B per-sample
///        loss weights w(σ_b); grad: `Backend::view` [B, T, D] receiving ∂L/∂v̂. Returns the batch loss L.
///
/// Shapes that do not match, masks with entries other than 0/1 (where the strategy reads the mask's
/// values; `no_masking` ignores them), non-finite inputs and a weight span of the wrong length are
/// wbwam::error. Models: `reference_masking`, `masked_mean_masking`, `no_masking`
/// (masking/strategies.hpp).
template <class S, class Backend>
concept MaskStrategy = TensorBackend<Backend> && requires {
  { S::name } -> std::convertible_to<std::string_view>;
} && requires(const S& s,
              typename Backend::view v,
              typename Backend::const_view cv,
              std::span<const typename Backend::scalar> w) {
  s.template prepare<Backend>(v, v, v, cv);
  { s.template loss<Backend>(cv, cv, cv, w, v) } -> std::convertible_to<typename Backend::scalar>;
};

}  // namespace wbwam
