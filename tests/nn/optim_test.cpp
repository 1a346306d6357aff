// SPDX-License-Identifier: BSD-3-Clause
// AdamW, the warmup + cosine schedule, gradient clipping, EMA, and an end-to-end overfit.
#include "wbwam/nn/optim.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "gradcheck.hpp"
#include "wbwam/nn/feed_forward.hpp"

using namespace wbwam;
using namespace wbwam::nn;
using test::mat;

TEST(AdamW, OneStepByHand) {
  parameter_registry<double> reg;
  auto& w = reg.add("w", {1, 2});  // 2-D: decayed
  auto& b = reg.add("b", {2});     // 1-D: not decayed
  w.value << 2.0, -1.0;
  b.value << 2.0, -1.0;
  w.grad << 0.5, -0.25;
  b.grad << 0.5, -0.25;
  adamw_config cfg;
  cfg.weight_decay = 0.1;
  adamw<double> opt(reg, cfg);
  opt.step(reg, 0.01);
  // Step 1: m = 0.1 g, v = 0.001 g², m̂ = g, v̂ = g², so the Adam step is lr · g/(|g| + ε) = ±lr(1 − ε/|g|).
  // w: (1 − lr·λ)θ − lr·sign(g)(|g|/(|g| + ε))
  const double lr = 0.01, eps = 1e-8;
  EXPECT_NEAR(w.value(0, 0), 2.0 * (1 - lr * 0.1) - lr * 0.5 / (0.5 + eps), 1e-15);
  EXPECT_NEAR(w.value(0, 1), -1.0 * (1 - lr * 0.1) + lr * 0.25 / (0.25 + eps), 1e-15);
  EXPECT_NEAR(b.value(0, 0), 2.0 - lr * 0.5 / (0.5 + eps), 1e-15);
  EXPECT_NEAR(b.value(0, 1), -1.0 + lr * 0.25 / (0.25 + eps), 1e-15);
  EXPECT_NEAR(opt.first_moment(0)(0, 0), 0.05, 1e-15);
  EXPECT_NEAR(opt.second_moment(0)(0, 1), 0.001 * 0.0625, 1e-17);
  // Step 2 with gradient g₂: m = 0.9·0.1g₁ + 0.1g₂, v = 0.999·0.001g₁² + 0.001g₂², corrections 0.19, 0.001999.
  const double before = b.value(0, 0);
  b.grad << 1.0, 0.0;
  opt.step(reg, lr);
  const double m2 = 0.9 * 0.05 + 0.1 * 1.0, v2 = 0.999 * 0.001 * 0.25 + 0.001 * 1.0;
  const double mhat = m2 / (1 - 0.81), vhat = v2 / (1 - 0.999 * 0.999);
  EXPECT_NEAR(b.value(0, 0), before - lr * mhat / (std::sqrt(vhat) + eps), 1e-14);
  EXPECT_EQ(opt.steps(), 2);
  parameter_registry<double> other;
  EXPECT_THROW(opt.step(other, lr), wbwam::error);
  EXPECT_THROW(opt.step(reg, std::nan("")), wbwam::error);
}

TEST(Schedule, WarmupCosineValues) {
  const warmup_cosine_schedule s{1e-3, 1e-5, 10, 110};
  EXPECT_EQ(s(0), 0.0);
  EXPECT_NEAR(s(5), 5e-4, 1e-18);
  EXPECT_NEAR(s(10), 1e-3, 1e-18);
  EXPECT_NEAR(s(60), 1e-5 + 0.5 * (1e-3 - 1e-5), 1e-18);                         // half way: cos(π/2) = 0
  EXPECT_NEAR(s(35), 1e-5 + 0.5 * (1e-3 - 1e-5) * (1 + std::sqrt(0.5)), 1e-17);  // quarter: cos(π/4)
  EXPECT_NEAR(s(110), 1e-5, 1e-18);
  EXPECT_NEAR(s(1000), 1e-5, 1e-18);
  EXPECT_THROW(s(-1), wbwam::error);
  const warmup_cosine_schedule bad{1e-3, 0.0, 20, 10};
  EXPECT_THROW(bad(0), wbwam::error);
}

TEST(GradClip, GlobalNorm) {
  parameter_registry<double> reg;
  auto& a = reg.add("a", {1});
  auto& b = reg.add("b", {2, 1});
  a.grad << 3.0;
  b.grad << 0.0, 4.0;
  EXPECT_DOUBLE_EQ(clip_grad_norm(reg, 10.0), 5.0);  // below the threshold: unchanged
  EXPECT_EQ(a.grad(0, 0), 3.0);
  EXPECT_DOUBLE_EQ(clip_grad_norm(reg, 1.0), 5.0);
  const double c = 1.0 / (5.0 + 1e-6);
  EXPECT_NEAR(a.grad(0, 0), 3.0 * c, 1e-15);
  EXPECT_NEAR(b.grad(1, 0), 4.0 * c, 1e-15);
  EXPECT_NEAR(grad_global_norm(reg), 5.0 * c, 1e-15);
  b.grad(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(clip_grad_norm(reg, 1.0), wbwam::error);
}

TEST(Ema, TwoUpdatesByHand) {
  parameter_registry<double> reg;
  auto& p = reg.add("p", {2});
  p.value << 1.0, 2.0;
  ema<double> avg(reg, 0.9);
  p.value << 3.0, 0.0;
  avg.update(reg);
  p.value << 5.0, 10.0;
  avg.update(reg);
  // θ̄ = 0.9(0.9θ₀ + 0.1θ₁) + 0.1θ₂
  EXPECT_NEAR(avg.average(0)(0, 0), 0.81 * 1 + 0.09 * 3 + 0.1 * 5, 1e-15);
  EXPECT_NEAR(avg.average(0)(0, 1), 0.81 * 2 + 0.09 * 0 + 0.1 * 10, 1e-15);
  avg.copy_to(reg);
  EXPECT_NEAR(p.value(0, 0), 1.58, 1e-15);  // 0.81 + 0.27 + 0.5
  EXPECT_THROW(ema<double>(reg, 1.5), wbwam::error);
}

TEST(Training, TinyMlpOverfitsAFixedBatch) {
  // Linear(4→32) → GELU → Linear(32→3) regressing a fixed nonlinear target, float32, AdamW.
  parameter_registry<float> reg;
  feed_forward<float> mlp(reg, "mlp", 4, 32, 3);
  pcg32 g(50);
  mlp.init_default(g);
  const index_t n = 16;
  matrix<float> x(n, 4), target(n, 3);
  for (index_t i = 0; i < n; ++i) {
    for (index_t j = 0; j < 4; ++j) x(i, j) = static_cast<float>(standard_normal(g));
    target(i, 0) = std::sin(x(i, 0)) + 0.5f * x(i, 1);
    target(i, 1) = x(i, 2) * x(i, 3);
    target(i, 2) = std::tanh(x(i, 0) - x(i, 3));
  }
  adamw<float> opt(reg, adamw_config{});
  const warmup_cosine_schedule lr{1e-2, 1e-4, 20, 1500};
  typename feed_forward<float>::workspace ws;
  matrix<float> y(n, 3), dy(n, 3);
  auto loss_of = [&] { return (y - target).squaredNorm() / static_cast<float>(y.size()); };
  mlp.forward(ws, x, y);
  const float first = loss_of();
  float last = first;
  for (long step = 0; step < 1500; ++step) {
    reg.zero_grad();
    mlp.forward(ws, x, y);
    last = loss_of();
    dy = (y - target) * (2.0f / static_cast<float>(y.size()));
    mlp.backward(ws, dy, no_grad<float>());
    clip_grad_norm(reg, 1.0);
    opt.step(reg, lr(step));
  }
  EXPECT_LT(last, first / 100.0f) << "first " << first << " last " << last;
}
