// SPDX-License-Identifier: BSD-3-Clause
// Probability paths: how a clean sample y0 and noise eps are mixed at flow time sigma, and the
// regression target the network learns.
#pragma once

#include <concepts>
#include <span>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/flow/time.hpp"

namespace wbwam {

/// A probability path `P` over tensors of backend `P::backend`. Required:
///   - `typename P::backend`      a TensorBackend
///   - `typename P::convention`   the time convention of its sigma (noise_at_one or data_at_one)
///   - `p.interpolate(y0, eps, sigma, y_out)`  y_out[b] = path point at sigma[b]
///   - `p.target(y0, eps, sigma, u_out)`       u_out[b] = d y / d sigma at sigma[b]
/// where y0, eps are `const_view` [B, T, D], `sigma` is a `std::span<const flow_time<convention>>`
/// of size B (one time per sample), and the outputs are `view`s of the same shape.
template <class P>
concept ProbabilityPath = requires {
  typename P::backend;
  typename P::convention;
}
&&TensorBackend<typename P::backend>&& TimeConvention<typename P::convention>&& requires(
    const P& p,
    typename P::backend::const_view cv,
    typename P::backend::view v,
    std::span<const flow_time<typename P::convention>> sigma) {
  p.interpolate(cv, cv, sigma, v);
  p.target(cv, cv, sigma, v);
};

/// The linear (rectified-flow) path of Fast-WAM / WB-WAM (flow-matching.md b.1):
///   y_sigma = (1 - sigma) y0 + sigma eps,     u = eps - y0   (independent of sigma),
/// with sigma = 1 at noise. Works for any TensorBackend and any Scalar (double, float, AD).
template <TensorBackend Backend>
struct linear_path {
  using backend = Backend;
  using convention = noise_at_one;
  using scalar = typename Backend::scalar;
  using view = typename Backend::view;
  using const_view = typename Backend::const_view;

  /// y_out[b] = (1 - sigma_b) y0[b] + sigma_b eps[b]. Throws wbwam::error on mismatched shapes,
  /// sigma.size() != B, or non-finite y0 / eps.
  void interpolate(const_view y0, const_view eps, std::span<const sigma_time> sigma, view y_out) const;

  /// u = eps - y0 (d y_sigma / d sigma); `sigma` is only checked for size.
  void target(const_view y0, const_view eps, std::span<const sigma_time> sigma, view u_out) const;

  /// The clean-sample estimate x0_hat = y_sigma - sigma v_hat (b.3, FK loss), exact when v_hat = u.
  void recover_data(const_view y_sigma, const_view v_hat, std::span<const sigma_time> sigma, view x0_hat) const;
};

}  // namespace wbwam

#include "wbwam/flow/detail/path_impl.hpp"
