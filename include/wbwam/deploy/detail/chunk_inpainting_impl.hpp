// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/chunk_inpainting.hpp.
#pragma once

#include <cmath>

#include "wbwam/config.hpp"

namespace wbwam::deploy {

inline std::array<double, chunk_horizon> inpainting_weights(const inpainting_config& c) {
  WBWAM_CHECK(c.execute_rows >= 1 && c.execute_rows < chunk_horizon, "inpainting: expected 1 <= execute_rows < ",
              chunk_horizon, ", got ", c.execute_rows);
  WBWAM_CHECK(c.frozen_rows >= 0 && c.ramp_rows >= 0 && c.frozen_rows + c.ramp_rows <= chunk_horizon - c.execute_rows,
              "inpainting: expected frozen_rows + ramp_rows <= ", chunk_horizon - c.execute_rows,
              " (the previous chunk's unexecuted rows), got ", c.frozen_rows, " + ", c.ramp_rows);
  std::array<double, chunk_horizon> w{};
  for (int i = 0; i < chunk_horizon; ++i) {
    if (i < c.frozen_rows) {
      w[std::size_t(i)] = 1.0;
    } else if (i < c.frozen_rows + c.ramp_rows) {
      const double ci = double(c.frozen_rows + c.ramp_rows - i) / double(c.ramp_rows + 1);
      w[std::size_t(i)] = ci * (std::exp(ci) - 1.0) / (std::exp(1.0) - 1.0);
    }
  }
  return w;
}

template <class Field, class Post>
inpainting_chunk_source<Field, Post>::inpainting_chunk_source(Field field, const inpainting_config& config, Post post,
                                                              std::size_t steps, double shift, std::uint64_t seed)
    : field_(std::move(field)), post_(std::move(post)), config_(config), schedule_(steps, shift), seed_(seed),
      w_(inpainting_weights(config)) {
  eps_.setZero();
  v_.setZero();
  prev_.setZero();
  target_.setZero();
}

template <class Field, class Post>
void inpainting_chunk_source<Field, Post>::operator()(std::uint64_t /*request_id*/, chunk_buffer& out) {
  constexpr shape3 shape{1, chunk_horizon, 96};
  fill_standard_normal<B>(B::map(eps_.data(), shape), seed_);
  out = eps_;
  if (have_prev_) {
    target_.setZero();
    const int n = chunk_horizon - config_.execute_rows;
    target_.topRows(n) = prev_.bottomRows(n);
  }
  const std::size_t N = schedule_.steps();
  for (std::size_t k = 0; k < N; ++k) {
    const double s0 = schedule_.sigma(k), s1 = schedule_.sigma(k + 1);
    field_(B::const_view(out.data(), shape), s0, B::map(v_.data(), shape));
    out += float(s1 - s0) * v_;
    if (have_prev_) {
      for (int i = 0; i < chunk_horizon; ++i) {
        const float w = float(w_[std::size_t(i)]);
        if (w == 0.0f) continue;
        const auto y = float(s1) * eps_.row(i) + float(1.0 - s1) * target_.row(i);
        out.row(i) = w * y + (1.0f - w) * out.row(i);
      }
    }
  }
  WBWAM_CHECK(out.allFinite(), "inpainting_chunk_source: the sampled chunk is non-finite");
  prev_ = out;
  have_prev_ = true;
  post_(out);
}

}  // namespace wbwam::deploy
