// SPDX-License-Identifier: BSD-3-Clause
// Chunk-boundary inpainting: the jump between the last executed row of one chunk and the first row of
// the next, with and without inpainting, on a policy whose chunks disagree at the boundary.
#include <cmath>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wbwam/deploy/chunk_inpainting.hpp"

namespace {

using namespace wbwam::deploy;
using B = wbwam::eigen_backend<float>;

// The exact field toward a_n: a smooth ramp in time plus a per-request offset of ±0.2 (the policy
// changing its mind between observations), so consecutive chunks disagree at the boundary.
struct disagreeing_policy {
  chunk_buffer* a;
  void operator()(B::const_view x, double sigma, B::view v) const {
    const float s = float(std::max(sigma, 1e-6));
    for (int i = 0; i < chunk_horizon * 96; ++i) v.data[i] = (x.data[i] - a->data()[i]) / s;
  }
};

void target_for(std::uint64_t id, chunk_buffer& a) {
  const double start = double(id - 1) * 20;  // chunk n starts where chunk n−1's row 20 is
  const double offset = (id % 2 ? 0.2 : -0.2);
  for (int t = 0; t < chunk_horizon; ++t)
    for (int d = 0; d < 96; ++d) a(t, d) = float(0.01 * (start + t) + offset);
}

template <class Source>
double boundary_jump(Source& src, chunk_buffer& a, double* max_step_after = nullptr) {
  chunk_buffer c1, c2;
  target_for(1, a);
  src(1, c1);
  target_for(2, a);
  src(2, c2);
  // executed sequence: c1 rows 0..19, then c2 rows 0..
  const double jump = (c2.row(0) - c1.row(19)).cwiseAbs().maxCoeff();
  if (max_step_after) {
    double m = 0;
    for (int t = 1; t < 12; ++t) m = std::max(m, double((c2.row(t) - c2.row(t - 1)).cwiseAbs().maxCoeff()));
    *max_step_after = m;
  }
  return jump;
}

TEST(ChunkInpainting, WeightsFrozenThenExponentialRamp) {
  const auto w = inpainting_weights({20, 2, 4});
  EXPECT_EQ(w[0], 1.0);
  EXPECT_EQ(w[1], 1.0);
  // c = (6 − i)/5 for i = 2..5: w = c(e^c − 1)/(e − 1)
  for (int i = 2; i < 6; ++i) {
    const double c = (6.0 - i) / 5.0;
    EXPECT_NEAR(w[std::size_t(i)], c * (std::exp(c) - 1) / (std::exp(1.0) - 1), 1e-15);
    EXPECT_LT(w[std::size_t(i)], w[std::size_t(i - 1)]);
  }
  for (int i = 6; i < chunk_horizon; ++i) EXPECT_EQ(w[std::size_t(i)], 0.0);
  EXPECT_THROW(inpainting_weights({20, 8, 5}), wbwam::error);  // only 12 unexecuted rows
}

TEST(ChunkInpainting, BoundaryJumpWithAndWithout) {
  chunk_buffer a;
  flow_chunk_source plain(disagreeing_policy{&a});
  const double without = boundary_jump(plain, a);
  // Without inpainting: row 19 of chunk 1 is 0.19 + 0.2, row 0 of chunk 2 is 0.20 − 0.2: a jump of 0.39.
  EXPECT_NEAR(without, 0.39, 1e-4);

  inpainting_chunk_source pinned(disagreeing_policy{&a}, inpainting_config{20, 1, 6});
  double step_after = 0;
  const double with = boundary_jump(pinned, a, &step_after);
  // Row 0 is pinned to the previous chunk's row 20: the jump is one ordinary 0.01 step.
  EXPECT_NEAR(with, 0.01, 1e-4);
  // The disagreement is spread over the ramp instead: no step in the first 12 rows exceeds 0.4/7·2.
  EXPECT_LT(step_after, 0.12);

  inpainting_chunk_source ramp_only(disagreeing_policy{&a}, inpainting_config{20, 0, 8});
  const double with_ramp = boundary_jump(ramp_only, a);
  EXPECT_LT(with_ramp, 0.5 * without);
  std::printf("boundary jump: %.4f without, %.4f pinned + ramp, %.4f ramp only\n", without, with, with_ramp);
}

TEST(ChunkInpainting, FirstChunkIsTheFreeSampleAndNoAllocation) {
  chunk_buffer a;
  target_for(1, a);
  flow_chunk_source plain(disagreeing_policy{&a});
  inpainting_chunk_source inp(disagreeing_policy{&a}, inpainting_config{});
  chunk_buffer c_plain, c_inp;
  plain(1, c_plain);
  const long n = wbwam::test::allocations_during([&] { inp(1, c_inp); });
  EXPECT_EQ(n, 0);
  EXPECT_LT((c_plain - c_inp).cwiseAbs().maxCoeff(), 1e-5f);
}

}  // namespace
