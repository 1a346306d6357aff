// SPDX-License-Identifier: BSD-3-Clause
// Implementation of the mask strategies. Everything is written against the TensorBackend primitives
// (per-sample views, axpby, squared distances), so the Eigen backend runs vectorized expressions and no
// call allocates.
#pragma once

#include <cmath>

#include "wbwam/config.hpp"
#include "wbwam/core/scalar.hpp"
#include "wbwam/masking/detail/checks.hpp"

namespace wbwam {

namespace detail {

/// Full-tensor weighted mean (reference and none): L = (1/(B·T·D)) Σ_b w_b Σ (v̂ − u)².
template <TensorBackend Backend>
typename Backend::scalar full_mean_loss(typename Backend::const_view v_hat,
                                        typename Backend::const_view u,
                                        std::span<const typename Backend::scalar> w,
                                        typename Backend::view grad,
                                        const shape3& s) {
  using Scalar = typename Backend::scalar;
  const Scalar n = Scalar(static_cast<double>(s.size()));
  Scalar total(0);
  for (index_t b = 0; b < s.batch; ++b) {
    const auto vb = Backend::sample(v_hat, b);
    const auto ub = Backend::sample(u, b);
    const Scalar wb = w[static_cast<std::size_t>(b)];
    const Scalar sd = Backend::squared_distance(vb, ub);
    total += wb * sd;
    const Scalar c = Scalar(2) * wb / n;
    Backend::axpby(Backend::sample(grad, b), c, vb, -c, ub);
  }
  return total / n;
}

}  // namespace detail

// --- reference ----------------------------------------------------------------------------------------
template <TensorBackend Backend>
void reference_masking::prepare(typename Backend::view y0,
                                typename Backend::view y_sigma,
                                typename Backend::view u,
                                typename Backend::const_view mask) const {
  detail::check_prepare_inputs<Backend>(y0, y_sigma, u, mask, true);
  Backend::multiply(y0, mask);
  Backend::multiply(y_sigma, mask);
  Backend::multiply(u, mask);
}

template <TensorBackend Backend>
typename Backend::scalar reference_masking::loss(typename Backend::const_view v_hat,
                                                 typename Backend::const_view u,
                                                 typename Backend::const_view mask,
                                                 std::span<const typename Backend::scalar> w,
                                                 typename Backend::view grad) const {
  const shape3 s = detail::check_loss_inputs<Backend>(v_hat, u, mask, w, grad, true);
  return detail::full_mean_loss<Backend>(v_hat, u, w, grad, s);
}

// --- masked mean --------------------------------------------------------------------------------------
template <TensorBackend Backend>
void masked_mean_masking::prepare(typename Backend::view y0,
                                  typename Backend::view y_sigma,
                                  typename Backend::view u,
                                  typename Backend::const_view mask) const {
  detail::check_prepare_inputs<Backend>(y0, y_sigma, u, mask, true);
  if (!zero_inputs) return;
  Backend::multiply(y0, mask);
  Backend::multiply(y_sigma, mask);
  Backend::multiply(u, mask);
}

template <TensorBackend Backend>
typename Backend::scalar masked_mean_masking::loss(typename Backend::const_view v_hat,
                                                   typename Backend::const_view u,
                                                   typename Backend::const_view mask,
                                                   std::span<const typename Backend::scalar> w,
                                                   typename Backend::view grad) const {
  using Scalar = typename Backend::scalar;
  WBWAM_CHECK(std::isfinite(eps) && eps >= 0.0, "masked_mean_masking eps: expected a finite value >= 0, got ", eps);
  const shape3 s = detail::check_loss_inputs<Backend>(v_hat, u, mask, w, grad, true);
  Scalar total(0);
  if (reduction == masked_mean_reduction::whole_batch) {
    const Scalar count = Backend::sum(mask);
    if (value_of(count) == 0) {  // nothing valid: no loss, no gradient
      Backend::fill(grad, Scalar(0));
      return Scalar(0);
    }
    const Scalar denom = count + Scalar(eps);
    for (index_t b = 0; b < s.batch; ++b) {
      const auto vb = Backend::sample(v_hat, b);
      const auto ub = Backend::sample(u, b);
      const auto mb = Backend::sample(mask, b);
      const auto gb = Backend::sample(grad, b);
      const Scalar wb = w[static_cast<std::size_t>(b)];
      const Scalar sd = Backend::masked_squared_distance(vb, ub, mb);
      total += wb * sd;
      const Scalar c = Scalar(2) * wb / denom;
      Backend::axpby(gb, c, vb, -c, ub);
      Backend::multiply(gb, mb);
    }
    return total / denom;
  }
  const Scalar batch = Scalar(static_cast<double>(s.batch));
  for (index_t b = 0; b < s.batch; ++b) {
    const auto vb = Backend::sample(v_hat, b);
    const auto ub = Backend::sample(u, b);
    const auto mb = Backend::sample(mask, b);
    const auto gb = Backend::sample(grad, b);
    const Scalar count = Backend::sum(mb);
    if (value_of(count) == 0) {
      Backend::fill(gb, Scalar(0));
      continue;
    }
    const Scalar denom = count + Scalar(eps);
    const Scalar wb = w[static_cast<std::size_t>(b)];
    const Scalar sd = Backend::masked_squared_distance(vb, ub, mb);
    total += wb * sd / denom;
    const Scalar c = Scalar(2) * wb / (denom * batch);
    Backend::axpby(gb, c, vb, -c, ub);
    Backend::multiply(gb, mb);
  }
  return total / batch;
}

// --- none ---------------------------------------------------------------------------------------------
template <TensorBackend Backend>
void no_masking::prepare(typename Backend::view y0,
                         typename Backend::view y_sigma,
                         typename Backend::view u,
                         typename Backend::const_view mask) const {
  detail::check_prepare_inputs<Backend>(y0, y_sigma, u, mask, false);
}

template <TensorBackend Backend>
typename Backend::scalar no_masking::loss(typename Backend::const_view v_hat,
                                          typename Backend::const_view u,
                                          typename Backend::const_view mask,
                                          std::span<const typename Backend::scalar> w,
                                          typename Backend::view grad) const {
  const shape3 s = detail::check_loss_inputs<Backend>(v_hat, u, mask, w, grad, false);
  return detail::full_mean_loss<Backend>(v_hat, u, w, grad, s);
}

template <TensorBackend Backend>
void zero_masked(typename Backend::view x, typename Backend::const_view mask) {
  check_shape(Backend::shape(typename Backend::const_view(x)), Backend::shape(mask), "zero_masked input");
  check_binary_mask<Backend>(mask, "zero_masked mask");
  Backend::multiply(x, mask);
}

}  // namespace wbwam
