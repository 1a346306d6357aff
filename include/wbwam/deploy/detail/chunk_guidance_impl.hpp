// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/chunk_guidance.hpp.
#pragma once

#include <algorithm>
#include <cmath>

#include "wbwam/config.hpp"

namespace wbwam::deploy {

inline double pigdm_guidance_weight(double sigma, double beta_max) {
  WBWAM_CHECK(std::isfinite(beta_max) && beta_max > 0, "pigdm_guidance_weight: expected a finite beta_max > 0, got ",
              beta_max);
  WBWAM_CHECK(sigma >= 0 && sigma <= 1, "pigdm_guidance_weight: expected sigma in [0, 1], got ", sigma);
  const double tau = 1.0 - sigma;
  if (sigma == 0.0 || tau == 0.0) return beta_max;  // (1 − τ)/τ · 1/r² → ∞ at both ends
  const double inv_r2 = (tau * tau + sigma * sigma) / (sigma * sigma);  // 1/r_τ², r_τ² = (1−τ)²/(τ² + (1−τ)²)
  return std::min(beta_max, sigma / tau * inv_r2);
}

template <class Field>
  requires DifferentiableVelocityField<Field, eigen_backend<float>>
double pigdm_guide(Field& f, const chunk_buffer& x, double sigma, const chunk_buffer& y,
                   const std::array<double, chunk_horizon>& w, double beta_max, chunk_buffer& v, chunk_buffer& e,
                   chunk_buffer& u, const chunk_buffer* mask) {
  using B = eigen_backend<float>;
  constexpr shape3 shape{1, chunk_horizon, 96};
  const float s = float(sigma);
  // e = W ⊙ (y − x̂₀), x̂₀ = x − σ·v
  for (int i = 0; i < chunk_horizon; ++i) e.row(i) = float(w[std::size_t(i)]) * (y.row(i) - (x.row(i) - s * v.row(i)));
  if (mask) e.array() *= mask->array();
  f.vjp(B::const_view(e.data(), shape), B::map(u.data(), shape));  // u = (∂v/∂x)ᵀ e
  const float lambda = float(pigdm_guidance_weight(sigma, beta_max));
  v -= lambda * (e - s * u);  // ṽ = v − λ·(eᵀ ∂x̂₀/∂x)
  return double(e.cwiseAbs().maxCoeff());
}

template <class Field, class Post>
  requires DifferentiableVelocityField<Field, eigen_backend<float>>
guided_chunk_source<Field, Post>::guided_chunk_source(Field field, const guidance_config& config, Post post,
                                                      std::size_t steps, double shift, std::uint64_t seed)
    : field_(std::move(field)), post_(std::move(post)), config_(config), schedule_(steps, shift), seed_(seed),
      w_(inpainting_weights({config.execute_rows, config.frozen_rows, config.ramp_rows})) {
  (void)pigdm_guidance_weight(0.5, config.beta_max);  // checks β
  for (auto* b : {&eps_, &v_, &prev_, &target_, &e_, &u_}) b->setZero();
  mask_.setOnes();
}

template <class Field, class Post>
  requires DifferentiableVelocityField<Field, eigen_backend<float>>
void guided_chunk_source<Field, Post>::set_mask(const chunk_buffer& mask) {
  WBWAM_CHECK((mask.array() == 0.0f || mask.array() == 1.0f).all(),
              "guided_chunk_source: expected a 0/1 mask, got another value");
  mask_ = mask;
  masked_ = !(mask.array() == 1.0f).all();
}

template <class Field, class Post>
  requires DifferentiableVelocityField<Field, eigen_backend<float>>
void guided_chunk_source<Field, Post>::operator()(std::uint64_t /*request_id*/, chunk_buffer& out) {
  constexpr shape3 shape{1, chunk_horizon, 96};
  fill_standard_normal<B>(B::map(eps_.data(), shape), seed_);
  out = eps_;
  if (masked_) out.array() *= mask_.array();
  if (have_prev_) {
    target_.setZero();
    const int n = chunk_horizon - config_.execute_rows;
    target_.topRows(n) = prev_.bottomRows(n);  // new row i continues previous row i + execute_rows
  }
  last_error_ = 0;
  const std::size_t N = schedule_.steps();
  for (std::size_t k = 0; k < N; ++k) {
    const double s0 = schedule_.sigma(k), s1 = schedule_.sigma(k + 1);
    field_(B::const_view(out.data(), shape), s0, B::map(v_.data(), shape));
    if (have_prev_)
      last_error_ = pigdm_guide(field_, out, s0, target_, w_, config_.beta_max, v_, e_, u_, masked_ ? &mask_ : nullptr);
    out += float(s1 - s0) * v_;
    if (have_prev_ && config_.inpaint) {
      for (int i = 0; i < chunk_horizon; ++i) {
        const float w = float(w_[std::size_t(i)]);
        if (w == 0.0f) continue;
        out.row(i) = w * (float(s1) * eps_.row(i) + float(1.0 - s1) * target_.row(i)) + (1.0f - w) * out.row(i);
      }
    }
    if (masked_) out.array() *= mask_.array();
  }
  WBWAM_CHECK(out.allFinite(), "guided_chunk_source: the sampled chunk is non-finite");
  prev_ = out;
  have_prev_ = true;
  post_(out);
}

}  // namespace wbwam::deploy
