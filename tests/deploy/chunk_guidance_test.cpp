// SPDX-License-Identifier: BSD-3-Clause
// ΠGDM guidance toward the previous chunk (deploy/chunk_guidance.hpp) on a fixed field whose
// posterior mean is known in closed form: the boundary jump with and without inpainting and with
// and without guidance, the guidance weight against the paper's formula, the field's VJP against
// finite differences, and no allocation.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wbwam/deploy/chunk_guidance.hpp"

namespace {

using namespace wbwam::deploy;
using B = wbwam::eigen_backend<float>;
constexpr wbwam::shape3 chunk_shape{1, chunk_horizon, 96};

// The exact flow-matching field of a Gaussian trajectory prior, per action dim d: the clean chunk
// column a[:, d] ~ N(μ[:, d], Σ), Σ = τ²I + s²·11ᵀ (a random level shared by the 32 rows plus small
// per-row noise; actions of a real policy are correlated over the chunk like this). With
// x = (1 − σ)a + σε: Cov(x) = αI + β11ᵀ, α = (1 − σ)²τ² + σ², β = (1 − σ)²s², and by
// Sherman–Morrison the posterior mean x̂₀ = μ + K(x − (1 − σ)μ), K = (1 − σ)/α·(τ²I + γ11ᵀ),
// γ = s² − c(τ² + T·s²), c = β/(α + Tβ). The field is v = (x − x̂₀)/σ (x̂₀ = x − σv), its Jacobian
// (I − K)/σ, so (∂v/∂x)ᵀe = (e − Ke)/σ (K is symmetric).
struct gaussian_trajectory_field {
  const chunk_buffer* mu;
  double s = 1.0, tau = 0.02;  // unit level variance: the normalized action space ΠGDM's r² assumes
  double sigma_last = -1;
  static constexpr int T = chunk_horizon;

  void apply_k(double sigma, const chunk_buffer& r, chunk_buffer& out) const {
    const double a = (1 - sigma) * (1 - sigma) * tau * tau + sigma * sigma;
    const double b = (1 - sigma) * (1 - sigma) * s * s;
    const double c = b / (a + T * b);
    const double g = s * s - c * (tau * tau + T * s * s);
    const Eigen::Matrix<float, 1, 96> col = r.colwise().sum();
    for (int i = 0; i < T; ++i) out.row(i) = float((1 - sigma) / a) * (float(tau * tau) * r.row(i) + float(g) * col);
  }
  void operator()(B::const_view x, double sigma, B::view v) {
    sigma_last = sigma;
    Eigen::Map<const chunk_buffer> X(x.data);
    Eigen::Map<chunk_buffer> V(v.data);
    r_ = X - float(1 - sigma) * *mu;
    apply_k(sigma, r_, kr_);
    V = (X - (*mu + kr_)) / float(sigma);
  }
  void vjp(B::const_view e, B::view out) {
    Eigen::Map<const chunk_buffer> E(e.data);
    Eigen::Map<chunk_buffer> O(out.data);
    r_ = E;
    apply_k(sigma_last, r_, kr_);
    O = (E - kr_) / float(sigma_last);
  }
  chunk_buffer r_ = chunk_buffer::Zero(), kr_ = chunk_buffer::Zero();
};

// Consecutive chunks disagree: the mean is a 0.01-per-row ramp continuing across chunks plus an
// offset of +0.2 / −0.2 alternating per request (the policy changing its mind between observations).
void mean_for(std::uint64_t id, chunk_buffer& mu) {
  const double start = double(id - 1) * 20;  // chunk n starts where chunk n−1's row 20 is
  const double offset = (id % 2 ? 0.2 : -0.2);
  for (int t = 0; t < chunk_horizon; ++t)
    for (int d = 0; d < 96; ++d) mu(t, d) = float(0.01 * (start + t) + offset);
}

struct boundary {
  double jump_rms = 0;  // RMS over the 96 dims of (new row 0 − previous row 19)
  double step_rms = 0;  // the largest per-row RMS step in new rows 1..11 (the disagreement moved there?)
};

template <class Source>
boundary measure(Source& src, chunk_buffer& mu) {
  chunk_buffer c1, c2;
  mean_for(1, mu);
  src(1, c1);
  mean_for(2, mu);
  src(2, c2);
  boundary b;
  b.jump_rms = std::sqrt((c2.row(0) - c1.row(19)).squaredNorm() / 96.0);
  for (int t = 1; t < 12; ++t) b.step_rms = std::max(b.step_rms, std::sqrt((c2.row(t) - c2.row(t - 1)).squaredNorm() / 96.0));
  return b;
}

TEST(ChunkGuidance, WeightIsTheCappedPigdmFormula) {
  // (1 − τ)/τ · 1/r², r² = (1 − τ)²/(τ² + (1 − τ)²), τ = 1 − σ, by hand at σ = 0.5: 1 · 2 = 2
  EXPECT_DOUBLE_EQ(pigdm_guidance_weight(0.5, 5.0), 2.0);
  for (double sigma : {0.1, 0.3, 0.7, 0.9}) {
    const double tau = 1 - sigma, r2 = (1 - tau) * (1 - tau) / (tau * tau + (1 - tau) * (1 - tau));
    EXPECT_NEAR(pigdm_guidance_weight(sigma, 100.0), (1 - tau) / tau / r2, 1e-12);
  }
  EXPECT_DOUBLE_EQ(pigdm_guidance_weight(0.1, 5.0), 5.0);  // 9.1 capped
  EXPECT_DOUBLE_EQ(pigdm_guidance_weight(1.0, 5.0), 5.0);  // ∞ at the noise end
  EXPECT_DOUBLE_EQ(pigdm_guidance_weight(0.0, 5.0), 5.0);  // and at the data end
  EXPECT_THROW(pigdm_guidance_weight(1.5, 5.0), wbwam::error);
  EXPECT_THROW(pigdm_guidance_weight(0.5, 0.0), wbwam::error);
  EXPECT_THROW(pigdm_guidance_weight(0.5, std::nan("")), wbwam::error);
}

TEST(ChunkGuidance, AnalyticFieldVjpAgainstFiniteDifferences) {
  chunk_buffer mu, x, e, d, v1, v2, u;
  mean_for(1, mu);
  gaussian_trajectory_field f{&mu};
  wbwam::pcg32 g(7);
  for (auto* m : {&x, &e, &d})
    for (int i = 0; i < m->size(); ++i) m->data()[i] = float(wbwam::standard_normal(g));
  const double h = 1e-2, sigma = 0.4;
  chunk_buffer xp = x + float(h) * d, xm = x - float(h) * d;
  f(B::const_view(xp.data(), chunk_shape), sigma, B::map(v1.data(), chunk_shape));
  f(B::const_view(xm.data(), chunk_shape), sigma, B::map(v2.data(), chunk_shape));
  const double fd = double((e.cwiseProduct(v1 - v2)).sum()) / (2 * h);  // eᵀ (∂v/∂x) d
  f(B::const_view(x.data(), chunk_shape), sigma, B::map(v1.data(), chunk_shape));
  f.vjp(B::const_view(e.data(), chunk_shape), B::map(u.data(), chunk_shape));
  const double vjp = double(u.cwiseProduct(d).sum());  // ((∂v/∂x)ᵀ e)ᵀ d
  EXPECT_NEAR(vjp, fd, 2e-3 * std::abs(fd) + 1e-2);
}

TEST(ChunkGuidance, BoundaryJumpWithAndWithoutInpaintingAndGuidance) {
  chunk_buffer mu;
  flow_chunk_source plain(gaussian_trajectory_field{&mu});
  const boundary none = measure(plain, mu);
  inpainting_chunk_source inp(gaussian_trajectory_field{&mu}, inpainting_config{20, 1, 6});
  const boundary inpainted = measure(inp, mu);
  guided_chunk_source gd(gaussian_trajectory_field{&mu}, guidance_config{20, 1, 6, 5.0, false});
  const boundary guided = measure(gd, mu);
  guided_chunk_source both(gaussian_trajectory_field{&mu}, guidance_config{20, 1, 6, 5.0, true});
  const boundary guided_inpainted = measure(both, mu);
  std::printf("boundary jump RMS [largest step in rows 1..11]: none %.4f [%.4f], inpainting %.4f [%.4f], "
              "guidance %.4f [%.4f], guidance + inpainting %.4f [%.4f]\n",
              none.jump_rms, none.step_rms, inpainted.jump_rms, inpainted.step_rms, guided.jump_rms, guided.step_rms,
              guided_inpainted.jump_rms, guided_inpainted.step_rms);
  // Without either: the ±0.2 disagreement plus the level noise, about 0.39.
  EXPECT_GT(none.jump_rms, 0.3);
  // Guidance alone pulls the new chunk's estimate toward the previous rows: measured 0.39 → 0.16. It
  // is a soft pull (the weight is capped at β = 5), not a pin: the jump does not go to one step.
  EXPECT_LT(guided.jump_rms, 0.5 * none.jump_rms);
  EXPECT_GT(guided.jump_rms, inpainted.jump_rms);
  // Guidance moves the chunk as a whole (through the prior's correlation, K's 11ᵀ part) instead of
  // bending its first rows: no step after the boundary is larger than inpainting's ramp makes them.
  EXPECT_LT(guided.step_rms, inpainted.step_rms);
  // Inpainting pins row 0 to the previous row 20: the jump is an ordinary step either way.
  EXPECT_LT(inpainted.jump_rms, 0.1 * none.jump_rms);
  EXPECT_LT(guided_inpainted.jump_rms, 0.1 * none.jump_rms);
  // Together: the pin at row 0 and a smaller kink over the ramp than inpainting alone (0.046 vs 0.083).
  EXPECT_LT(guided_inpainted.step_rms, 0.75 * inpainted.step_rms);
}

TEST(ChunkGuidance, FirstChunkIsTheFreeSampleAndNoAllocation) {
  chunk_buffer mu;
  mean_for(1, mu);
  flow_chunk_source plain(gaussian_trajectory_field{&mu});
  guided_chunk_source gd(gaussian_trajectory_field{&mu}, guidance_config{});
  chunk_buffer c_plain, c1, c2;
  plain(1, c_plain);
  long n = wbwam::test::allocations_during([&] { gd(1, c1); });
  EXPECT_EQ(n, 0);
  EXPECT_LT((c_plain - c1).cwiseAbs().maxCoeff(), 1e-5f);
  mean_for(2, mu);
  n = wbwam::test::allocations_during([&] { gd(2, c2); });  // a guided chunk
  EXPECT_EQ(n, 0);
  EXPECT_GT(gd.last_error(), 0.0);
  // A validity mask (the 24 padding dims): they come out exactly 0, guided or not; 0.5 is refused.
  chunk_buffer mask = chunk_buffer::Ones();
  mask.rightCols(24).setZero();
  gd.set_mask(mask);
  gd(3, c2);
  EXPECT_EQ(c2.rightCols(24).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_GT(c2.leftCols(72).cwiseAbs().maxCoeff(), 0.0f);
  mask(0, 0) = 0.5f;
  EXPECT_THROW(gd.set_mask(mask), wbwam::error);
  EXPECT_THROW(guided_chunk_source(gaussian_trajectory_field{&mu}, guidance_config{20, 8, 5}), wbwam::error);
  EXPECT_THROW(guided_chunk_source(gaussian_trajectory_field{&mu}, guidance_config{20, 1, 6, -1.0}), wbwam::error);
}

}  // namespace
