// SPDX-License-Identifier: BSD-3-Clause
// Implementation of video_loss.
#pragma once

#include "wbwam/masking/detail/checks.hpp"

namespace wbwam {

template <TensorBackend Backend>
typename Backend::scalar video_loss(typename Backend::const_view v_hat,
                                    typename Backend::const_view u,
                                    std::span<const bool> has_video,
                                    std::span<const typename Backend::scalar> w,
                                    typename Backend::view grad) {
  using Scalar = typename Backend::scalar;
  const shape3 s = Backend::shape(v_hat);
  WBWAM_CHECK(s.batch > 0 && s.horizon >= 2 && s.dim > 0,
              "video loss: expected [B, F, K] latents with B >= 1, F >= 2 (frame 0 is the conditioning frame), "
              "K >= 1, got ",
              s);
  check_shape(Backend::shape(u), s, "video loss target u");
  check_shape(Backend::shape(typename Backend::const_view(grad)), s, "video loss gradient");
  WBWAM_CHECK_SIZE(static_cast<index_t>(has_video.size()), s.batch, "video loss has_video flags");
  detail::check_finite<Backend>(v_hat, "video loss prediction v_hat");
  detail::check_finite<Backend>(u, "video loss target u");
  detail::check_weights(w, s.batch);

  // Counts as plain Scalars, never as products of Scalars: with Eigen's AutoDiffScalar a product of two
  // derivative-free constants is an expression whose empty derivative vector cannot be made coherent.
  const Scalar n = Scalar(static_cast<double>((s.horizon - 1) * s.dim));
  const Scalar batch = Scalar(static_cast<double>(s.batch));
  const Scalar n_batch = Scalar(static_cast<double>((s.horizon - 1) * s.dim) * static_cast<double>(s.batch));
  Scalar total(0);
  for (index_t b = 0; b < s.batch; ++b) {
    const bool h = has_video[static_cast<std::size_t>(b)];
    const Scalar wb = w[static_cast<std::size_t>(b)];
    const Scalar c = h ? Scalar(2) * wb / n_batch : Scalar(0);
    for (index_t k = 0; k < s.dim; ++k) Backend::at(grad, b, 0, k) = Scalar(0);
    Scalar sum(0);
    for (index_t f = 1; f < s.horizon; ++f) {
      for (index_t k = 0; k < s.dim; ++k) {
        const Scalar diff = Backend::at(v_hat, b, f, k) - Backend::at(u, b, f, k);
        sum += diff * diff;
        Backend::at(grad, b, f, k) = c * diff;
      }
    }
    if (h) total += wb * sum / n;
  }
  return total / batch;
}

}  // namespace wbwam
