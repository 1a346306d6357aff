// SPDX-License-Identifier: BSD-3-Clause
// Smooth chunk boundaries by inpainting (beyond the reference, which ships `rtc_mode: 'off'`;
// flow-matching.md §b.4 "RTC plumbing"): the new chunk's first rows are steered toward the
// unexecuted rest of the previous chunk. With the sequential schedule, new row i continues previous
// row i + execute_rows. Rows i < frozen_rows (already committed while the chunk was computed) are
// pinned; the next ramp_rows follow an exponential ramp (the soft mask of real-time chunking,
// Black et al. 2025: w = c·(e^c − 1)/(e − 1), c = (frozen + ramp − i)/(ramp + 1)); the rest are free.
// After every Euler step σ_k → σ_{k+1}, row i is blended x_i ← w_i·y_i + (1 − w_i)·x_i with
// y_i = σ_{k+1}·ε_i + (1 − σ_{k+1})·a_prev,i the point of the linear path at σ_{k+1} (so at σ = 0
// pinned rows equal the previous chunk exactly). Works with any VelocityField; allocation-free after
// construction.
#pragma once

#include <array>
#include <cstdint>

#include "wbwam/deploy/chunk_scheduler.hpp"

namespace wbwam::deploy {

struct inpainting_config {
  int execute_rows = executed_rows;  ///< rows of the previous chunk already executed (20)
  int frozen_rows = 1;               ///< pinned rows (w = 1)
  int ramp_rows = 6;                 ///< exponential-ramp rows after them
};

/// The per-row weights w_i of the blend (0 past frozen_rows + ramp_rows).
std::array<double, chunk_horizon> inpainting_weights(const inpainting_config& c);

/// A flow-matching chunk source that inpaints each chunk's first rows from its previous output
/// (the first chunk is sampled freely). Same noise (fixed seed), schedule and Euler steps as
/// flow_chunk_source. `post(out)` runs after sampling (e.g. un-normalize) and is not applied to the
/// stored previous chunk used for inpainting (that one stays in the model's space).
template <class Field, class Post = void (*)(chunk_buffer&)>
class inpainting_chunk_source {
 public:
  using B = eigen_backend<float>;
  inpainting_chunk_source(Field field, const inpainting_config& config, Post post = [](chunk_buffer&) {},
                          std::size_t steps = 20, double shift = 5.0, std::uint64_t seed = 42);
  void operator()(std::uint64_t request_id, chunk_buffer& out);
  const std::array<double, chunk_horizon>& weights() const { return w_; }

 private:
  Field field_;
  Post post_;
  inpainting_config config_;
  shifted_schedule schedule_;
  std::uint64_t seed_;
  std::array<double, chunk_horizon> w_;
  chunk_buffer eps_, v_, prev_, target_;
  bool have_prev_ = false;
};

}  // namespace wbwam::deploy

#include "wbwam/deploy/detail/chunk_inpainting_impl.hpp"
