// SPDX-License-Identifier: BSD-3-Clause
// Input checks shared by the mask strategies, the video loss and the mask builder.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <span>
#include <type_traits>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/config.hpp"
#include "wbwam/core/scalar.hpp"

namespace wbwam {

template <TensorBackend Backend>
void check_binary_mask(typename Backend::const_view mask, const char* what) {
  const shape3 s = Backend::shape(mask);
  // Fast pass without early exit (vectorizable); the slow pass only runs to name the bad entry.
  unsigned ok = 1;
  for (index_t b = 0; b < s.batch; ++b)
    for (index_t t = 0; t < s.horizon; ++t)
      for (index_t d = 0; d < s.dim; ++d) {
        const auto m = value_of(Backend::at(mask, b, t, d));
        ok &= static_cast<unsigned>(m == 0) | static_cast<unsigned>(m == 1);
      }
  if (ok != 0) [[likely]]
    return;
  for (index_t b = 0; b < s.batch; ++b)
    for (index_t t = 0; t < s.horizon; ++t)
      for (index_t d = 0; d < s.dim; ++d) {
        const auto m = value_of(Backend::at(mask, b, t, d));
        WBWAM_CHECK(m == 0 || m == 1, what, ": expected mask entries 0 or 1, got ", m, " at [", b, ", ", t, ", ", d,
                    "]");
      }
}

namespace detail {

/// Finite test that vectorizes: exponent bits not all ones (double / float), else is_finite.
template <class Scalar>
bool finite_fast(const Scalar& x) {
  if constexpr (std::is_same_v<Scalar, double>) {
    return (std::bit_cast<std::uint64_t>(x) & 0x7ff0000000000000ULL) != 0x7ff0000000000000ULL;
  } else if constexpr (std::is_same_v<Scalar, float>) {
    return (std::bit_cast<std::uint32_t>(x) & 0x7f800000U) != 0x7f800000U;
  } else {
    return is_finite(x);
  }
}

/// One fused pass over up to four same-shaped tensors: true when `mask` (if check_mask) is 0/1 and every
/// entry of a, b, c is finite. No early exit, so the common (valid) case is a single streaming pass; the
/// callers rerun the precise checks only to word the error.
template <TensorBackend Backend>
bool scan_inputs(typename Backend::const_view mask,
                 bool check_mask,
                 typename Backend::const_view a,
                 typename Backend::const_view b,
                 typename Backend::const_view c) {
  const shape3 s = Backend::shape(mask);
  unsigned ok = 1;  // unsigned, not bool: branch-free accumulation
  const unsigned any_mask = check_mask ? 0U : 1U;
  for (index_t i = 0; i < s.batch; ++i)
    for (index_t t = 0; t < s.horizon; ++t)
      for (index_t d = 0; d < s.dim; ++d) {
        const auto m = value_of(Backend::at(mask, i, t, d));
        const unsigned binary = static_cast<unsigned>(m == 0) | static_cast<unsigned>(m == 1);
        const unsigned fa = static_cast<unsigned>(finite_fast(Backend::at(a, i, t, d)));
        const unsigned fb = static_cast<unsigned>(finite_fast(Backend::at(b, i, t, d)));
        const unsigned fc = static_cast<unsigned>(finite_fast(Backend::at(c, i, t, d)));
        ok &= (any_mask | binary) & fa & fb & fc;
      }
  return ok != 0;
}

template <TensorBackend Backend>
void check_finite(typename Backend::const_view x, const char* what) {
  if (Backend::all_finite(x)) [[likely]]
    return;
  const shape3 s = Backend::shape(x);
  for (index_t b = 0; b < s.batch; ++b)
    for (index_t t = 0; t < s.horizon; ++t)
      for (index_t d = 0; d < s.dim; ++d)
        WBWAM_CHECK(is_finite(Backend::at(x, b, t, d)), what, ": expected finite values, got ",
                    value_of(Backend::at(x, b, t, d)), " at [", b, ", ", t, ", ", d, "]");
}

template <class Scalar>
void check_weights(std::span<const Scalar> w, index_t batch) {
  WBWAM_CHECK_SIZE(static_cast<index_t>(w.size()), batch, "loss weights w(sigma_b) per sample");
  for (std::size_t b = 0; b < w.size(); ++b)
    WBWAM_CHECK(is_finite(w[b]) && value_of(w[b]) >= 0, "loss weight w(sigma_b) of sample ", b,
                ": expected a finite value >= 0, got ", value_of(w[b]));
}

/// Shared checks of every loss: matching non-empty shapes, binary mask (optional), finite v̂ and u,
/// one finite non-negative weight per sample.
template <TensorBackend Backend>
shape3 check_loss_inputs(typename Backend::const_view v_hat,
                         typename Backend::const_view u,
                         typename Backend::const_view mask,
                         std::span<const typename Backend::scalar> w,
                         typename Backend::view grad,
                         bool check_mask_values) {
  const shape3 s = Backend::shape(v_hat);
  WBWAM_CHECK(s.size() > 0, "action loss: expected a non-empty [B, T, D] prediction, got ", s);
  check_shape(Backend::shape(u), s, "action loss target u");
  check_shape(Backend::shape(mask), s, "action loss mask");
  check_shape(Backend::shape(typename Backend::const_view(grad)), s, "action loss gradient");
  if (!scan_inputs<Backend>(mask, check_mask_values, v_hat, u, u)) [[unlikely]] {
    if (check_mask_values) check_binary_mask<Backend>(mask, "action loss mask");
    check_finite<Backend>(v_hat, "action loss prediction v_hat");
    check_finite<Backend>(u, "action loss target u");
  }
  check_weights(w, s.batch);
  return s;
}

template <TensorBackend Backend>
void check_prepare_inputs(typename Backend::view y0,
                          typename Backend::view y_sigma,
                          typename Backend::view u,
                          typename Backend::const_view mask,
                          bool check_mask_values) {
  const shape3 s = Backend::shape(mask);
  check_shape(Backend::shape(typename Backend::const_view(y0)), s, "clean action y0");
  check_shape(Backend::shape(typename Backend::const_view(y_sigma)), s, "noisy action y_sigma");
  check_shape(Backend::shape(typename Backend::const_view(u)), s, "target u");
  if (!scan_inputs<Backend>(mask, check_mask_values, y0, y_sigma, u)) [[unlikely]] {
    if (check_mask_values) check_binary_mask<Backend>(mask, "action mask");
    check_finite<Backend>(y0, "clean action y0");
    check_finite<Backend>(y_sigma, "noisy action y_sigma");
    check_finite<Backend>(u, "target u");
  }
}

}  // namespace detail
}  // namespace wbwam
