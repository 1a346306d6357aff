// SPDX-License-Identifier: BSD-3-Clause
// AdamW, the warmup + cosine schedules (HuggingFace shape and the WB-WAM reference trainer's),
// gradient clipping, EMA, the reference trainer preset, and an end-to-end overfit.
#include "wbwam/nn/optim.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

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

// PyTorch's chainable (recursive) LinearLR → CosineAnnealingLR in a SequentialLR with milestone W, as
// the reference trainer builds it (`trainer.py` `_build_scheduler`), stepped once per optimiser step:
// an implementation independent of the closed form in lr_schedule.hpp. Returns lr(k), k = 0 … K−1.
std::vector<double> torch_sequential_lr(double base, long warmup, long total) {
  const double start = 1.0 / static_cast<double>(warmup), end = 1.0, eta_min = 0.01 * base;
  const double t_max = static_cast<double>(total - warmup);
  std::vector<double> lrs;
  double lr = base * start;  // LinearLR's initial step: base · start_factor
  for (long k = 0; k < total; ++k) {
    if (k > 0) {
      if (k < warmup) {  // LinearLR.get_lr at last_epoch = k
        lr *= 1.0 + (end - start) / (static_cast<double>(warmup) * start + static_cast<double>(k - 1) * (end - start));
      } else if (k == warmup) {  // SequentialLR: cosine.step(0) → the closed form at epoch 0 = base
        lr = base;
      } else {  // CosineAnnealingLR.get_lr at last_epoch = e
        const double e = static_cast<double>(k - warmup), pi = std::numbers::pi;
        lr = (1 + std::cos(pi * e / t_max)) / (1 + std::cos(pi * (e - 1) / t_max)) * (lr - eta_min) + eta_min;
      }
    }
    lrs.push_back(lr);
  }
  return lrs;
}

TEST(Schedule, ReferenceWarmupStartsFromLrOverWThenCosineToOnePercent) {
  // K = 200 steps: W = int(0.05·200) = 10, warm-up lr·(1/10 + 0.9·k/10), then cosine over 190 steps.
  EXPECT_EQ(reference_warmup_steps(200), 10);
  EXPECT_EQ(reference_warmup_steps(19), 0);  // int(0.95) = 0: no warm-up
  EXPECT_EQ(reference_warmup_steps(20), 1);
  EXPECT_EQ(reference_warmup_steps(1), 0);
  EXPECT_EQ(reference_warmup_steps(1001), 50);  // int(50.05)
  EXPECT_THROW(reference_warmup_steps(0), wbwam::error);
  const warmup_cosine_schedule s = reference_warmup_cosine(1e-4, 200);
  EXPECT_EQ(s.warmup_steps, 10);
  EXPECT_EQ(s.total_steps, 200);
  EXPECT_DOUBLE_EQ(s.min_lr, 1e-6);
  EXPECT_NEAR(s(0), 1e-5, 1e-20);     // lr / W, not 0
  EXPECT_NEAR(s(5), 5.5e-5, 1e-19);   // 1e-4·(0.1 + 0.9·0.5)
  EXPECT_NEAR(s(9), 9.1e-5, 1e-19);   // 1e-4·(0.1 + 0.9·0.9)
  EXPECT_NEAR(s(10), 1e-4, 1e-19);    // the cosine starts at k = W with the peak
  EXPECT_NEAR(s(105), 1e-6 + 0.5 * 99e-6, 1e-19);  // (105 − 10)/190 = ½: cos(π/2) = 0
  EXPECT_NEAR(s(57), 1e-6 + 0.5 * 99e-6 * (1 + std::cos(std::numbers::pi * 47.0 / 190.0)), 1e-19);
  EXPECT_NEAR(s(200), 1e-6, 1e-20);   // floor 0.01·lr
  // Every step against PyTorch's recursive scheduler formulas.
  const std::vector<double> torch = torch_sequential_lr(1e-4, 10, 200);
  for (long k = 0; k < 200; ++k) EXPECT_NEAR(s(k), torch[static_cast<std::size_t>(k)], 1e-17) << "step " << k;
  const std::vector<double> torch_long = torch_sequential_lr(3e-4, 500, 10000);
  const warmup_cosine_schedule l = reference_warmup_cosine(3e-4, 10000);
  for (long k = 0; k < 10000; k += 37) EXPECT_NEAR(l(k), torch_long[static_cast<std::size_t>(k)], 1e-15) << k;
  // Without a warm-up the cosine starts at k = 0.
  const warmup_cosine_schedule n = reference_warmup_cosine(1e-4, 10);
  EXPECT_NEAR(n(0), 1e-4, 1e-20);
  EXPECT_NEAR(n(5), 1e-6 + 0.5 * 99e-6, 1e-19);
  EXPECT_THROW(reference_warmup_cosine(0.0, 10), wbwam::error);
  warmup_cosine_schedule bad = s;
  bad.warmup_start_factor = 1.5;
  EXPECT_THROW(bad(0), wbwam::error);
}

TEST(Preset, ReferenceTrainer) {
  const trainer_preset p = reference_trainer_preset(2000);
  EXPECT_EQ(p.optimizer.beta1, 0.9);
  EXPECT_EQ(p.optimizer.beta2, 0.95);
  EXPECT_EQ(p.optimizer.eps, 1e-8);
  EXPECT_EQ(p.optimizer.weight_decay, 1e-2);
  EXPECT_TRUE(p.optimizer.decay_only_matrices);
  EXPECT_EQ(p.max_grad_norm, 1.0);
  EXPECT_EQ(p.ema_decay, 0.0);  // no EMA in the reference
  EXPECT_EQ(p.schedule.peak_lr, 1e-4);
  EXPECT_EQ(p.schedule.warmup_steps, 100);
  EXPECT_NEAR(p.schedule(0), 1e-6, 1e-21);  // 1e-4 / 100
  EXPECT_NEAR(p.schedule(2000), 1e-6, 1e-21);

  // One AdamW step of the preset by hand: a [1, 2] weight is decayed, a [2] bias is not.
  parameter_registry<double> reg;
  auto& w = reg.add("w", {1, 2});
  auto& b = reg.add("b", {2});
  auto& f = reg.add("f", {2, 1});
  w.value << 2.0, -1.0;
  b.value << 2.0, -1.0;
  f.value << 2.0, -1.0;
  w.grad << 0.5, -0.25;
  b.grad << 0.5, -0.25;
  f.grad << 0.5, -0.25;
  adamw<double> opt(reg, p.optimizer);
  EXPECT_TRUE(opt.decays("w"));
  EXPECT_FALSE(opt.decays("b"));
  const std::vector<std::string> frozen{"f"};
  freeze(reg, std::span<const std::string>(frozen));  // the registry flag (nn/parameters.hpp) AdamW honours
  const double lr = p.schedule(0), eps = 1e-8;
  opt.step(reg, lr);
  // Step 1: m̂ = g, v̂ = g² (for any β), so the Adam step is lr·g/(|g| + ε).
  EXPECT_NEAR(w.value(0, 0), 2.0 * (1 - lr * 1e-2) - lr * 0.5 / (0.5 + eps), 1e-16);
  EXPECT_NEAR(w.value(0, 1), -1.0 * (1 - lr * 1e-2) + lr * 0.25 / (0.25 + eps), 1e-16);
  EXPECT_NEAR(b.value(0, 0), 2.0 - lr * 0.5 / (0.5 + eps), 1e-16);
  EXPECT_NEAR(b.value(0, 1), -1.0 + lr * 0.25 / (0.25 + eps), 1e-16);
  EXPECT_EQ(f.value(0, 0), 2.0);  // frozen: untouched, moments untouched
  EXPECT_EQ(f.value(1, 0), -1.0);
  EXPECT_EQ(opt.first_moment(2).cwiseAbs().maxCoeff(), 0.0);
  // Step 2 checks β₂ = 0.95: v = 0.95·0.05g₁² + 0.05g₂², bias corrections 1 − 0.81, 1 − 0.9025.
  const double before = b.value(0, 0);
  b.grad << 1.0, 0.0;
  opt.step(reg, lr);
  const double m2 = 0.9 * 0.05 + 0.1 * 1.0, v2 = 0.95 * 0.05 * 0.25 + 0.05 * 1.0;
  EXPECT_NEAR(b.value(0, 0), before - lr * (m2 / 0.19) / (std::sqrt(v2 / 0.0975) + eps), 1e-17);
  // A decay flag can be overridden by name; the bias is now decayed too.
  opt.set_decay("b", true);
  EXPECT_TRUE(opt.decays("b"));
  b.grad.setZero();
  const double b1 = b.value(0, 1), m_b1 = opt.first_moment(1)(0, 1), v_b1 = opt.second_moment(1)(0, 1);
  opt.step(reg, lr);
  const double m3 = 0.9 * m_b1, v3 = 0.95 * v_b1;
  const double bc1 = 1 - std::pow(0.9, 3), bc2 = 1 - std::pow(0.95, 3);
  EXPECT_NEAR(b.value(0, 1), b1 * (1 - lr * 1e-2) - lr * (m3 / bc1) / (std::sqrt(v3 / bc2) + eps), 1e-17);
  EXPECT_THROW(opt.set_decay("nope", true), wbwam::error);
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
  // PyTorch's rule: scale whenever c = max/(‖g‖ + 1e-6) < 1, also for ‖g‖ a hair below max_norm.
  a.grad << 3.0;
  b.grad << 0.0, 4.0;
  const double max_norm = 5.0 + 5e-7;  // ‖g‖ = 5 < max, but 5 + 1e-6 > max: c = (5 + 5e-7)/(5 + 1e-6)
  EXPECT_DOUBLE_EQ(clip_grad_norm(reg, max_norm), 5.0);
  EXPECT_NEAR(a.grad(0, 0), 3.0 * max_norm / (5.0 + 1e-6), 1e-15);
  EXPECT_LT(a.grad(0, 0), 3.0);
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
