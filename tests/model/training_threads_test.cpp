// SPDX-License-Identifier: BSD-3-Clause
// The multi-core training step (training_config::threads): 1, 2 and 3 threads agree on the loss, the
// draws, every gradient and ∂L/∂text to rounding (the 1-thread step is the one tested against
// central differences and the PyTorch oracle elsewhere); a given thread count gives identical bits
// across runs and across fresh workspaces; after warm-up a 2-thread step allocates nothing (neither
// through operator new, on any thread, nor through Eigen).
#include "eigen_no_malloc.hpp"  // first: it defines eigen_assert for every Eigen header
#include <gtest/gtest.h>

#include <cstring>

#include "alloc_counter.hpp"
#include "wbwam/model/training_step.hpp"
#include "wbwam/nn/optim.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::without_malloc;

namespace {

template <class Scalar>
matrix<Scalar> random(pcg32& g, index_t r, index_t c, double scale = 1.0) {
  matrix<Scalar> m(r, c);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<Scalar>(scale * standard_normal(g));
  return m;
}

mot_config small() {
  mot_config c;
  c.video_dim = 16;
  c.video_ffn = 24;
  c.action_dim = 12;
  c.action_ffn = 16;
  c.heads = 2;
  c.head_dim = 6;
  c.layers = 2;
  c.latent_channels = 4;
  c.action_channels = 6;
  c.proprio_dim = 6;
  c.text_dim = 8;
  c.freq_dim = 8;
  return c;
}

// A network, a batch of 5 (samples 1 and 3 without video, sample 4 with a masked dim and step) and
// its own workspace; `step` runs one step at `threads` from draw seed `seed`.
template <class Scalar>
struct fixture {
  nn::parameter_registry<Scalar> reg;
  mot_config cfg = small();
  mot<Scalar> net;
  video_grid grid{2, 2, 3};
  std::vector<matrix<Scalar>> video, action, mask, text, proprio;
  std::vector<training_sample<Scalar>> batch;
  training_workspace<Scalar> ws;
  shifted_uniform_sampler sampler{5.0};
  gaussian_bump_weight weight{5.0};

  fixture() : net(reg, cfg) {
    pcg32 g(7);
    net.init_default(g);
    for (auto& p : reg) p.value += random<Scalar>(g, p.value.rows(), p.value.cols(), 0.2);  // no zero head
    for (int b = 0; b < 5; ++b) {
      video.push_back(random<Scalar>(g, grid.tokens(), cfg.latent_channels));
      action.push_back(random<Scalar>(g, 5, cfg.action_channels, 0.5));
      mask.push_back(matrix<Scalar>::Ones(5, cfg.action_channels));
      text.push_back(random<Scalar>(g, 3, cfg.text_dim));
      proprio.push_back(random<Scalar>(g, 1, cfg.proprio_dim));
    }
    mask[4].rightCols(1).setZero();
    mask[4].bottomRows(1).setZero();
    for (int b = 0; b < 5; ++b) {
      const bool v = b != 1 && b != 3;
      batch.push_back(training_sample<Scalar>{v ? nn::cref<Scalar>(video[b]) : nn::cref<Scalar>(video[b].topRows(0)),
                                              v ? grid : video_grid{}, v, action[b],
                                              b == 4 ? nn::cref<Scalar>(mask[b]) : nn::cref<Scalar>(mask[b].topRows(0)),
                                              text[b], proprio[b]});
    }
  }

  training_result step(unsigned threads, std::uint64_t seed, training_config tc = {}) {
    tc.threads = threads;
    pcg32 g(seed);
    reg.zero_grad();
    return mot_training_step(net, ws, std::span<const training_sample<Scalar>>(batch), sampler, sampler, weight, g, tc);
  }
  template <class G>
  training_result step_with(G& g, unsigned threads, training_config tc = {}) {
    tc.threads = threads;
    reg.zero_grad();
    return mot_training_step(net, ws, std::span<const training_sample<Scalar>>(batch), sampler, sampler, weight, g, tc);
  }
  std::vector<matrix<Scalar>> grads() const {
    std::vector<matrix<Scalar>> out;
    for (const auto& p : reg) out.push_back(p.grad);
    return out;
  }
  std::vector<matrix<Scalar>> text_grads() const {
    std::vector<matrix<Scalar>> out;
    for (std::size_t b = 0; b < batch.size(); ++b) out.push_back(ws.text_gradient(b));
    return out;
  }
};

template <class Scalar>
bool same_bits(const matrix<Scalar>& a, const matrix<Scalar>& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(Scalar) * static_cast<std::size_t>(a.size())) == 0;
}

// max |a − b| relative to max(1, max |a|), per tensor.
template <class Scalar>
double scaled_diff(const matrix<Scalar>& a, const matrix<Scalar>& b) {
  const double s = std::max(1.0, static_cast<double>(a.cwiseAbs().maxCoeff()));
  return static_cast<double>((a - b).cwiseAbs().maxCoeff()) / s;
}

template <class Scalar>
void expect_threads_agree(double tol, training_config tc) {
  fixture<Scalar> f;
  const auto r1 = f.step(1, 11, tc);
  const auto g1 = f.grads();
  const std::vector<sample_draws> d1(r1.draws.begin(), r1.draws.end());
  const auto t1 = tc.text_gradient ? f.text_grads() : std::vector<matrix<Scalar>>{};
  for (const unsigned n : {2u, 3u}) {
    const auto rn = f.step(n, 11, tc);
    EXPECT_NEAR(rn.total, r1.total, tol * std::abs(r1.total)) << n << " threads";
    EXPECT_NEAR(rn.video, r1.video, tol * std::abs(r1.video)) << n << " threads";
    EXPECT_NEAR(rn.action, r1.action, tol * std::abs(r1.action)) << n << " threads";
    EXPECT_EQ(rn.video_expert_reached, r1.video_expert_reached);
    ASSERT_EQ(rn.draws.size(), d1.size());
    for (std::size_t b = 0; b < d1.size(); ++b) {  // the draws stay on the calling thread: identical
      EXPECT_EQ(rn.draws[b].sigma_video, d1[b].sigma_video);
      EXPECT_EQ(rn.draws[b].sigma_action, d1[b].sigma_action);
      EXPECT_EQ(rn.draws[b].access, d1[b].access);
      EXPECT_EQ(rn.draws[b].cond_noised, d1[b].cond_noised);
    }
    const auto gn = f.grads();
    double worst = 0, largest = 0;
    for (std::size_t i = 0; i < gn.size(); ++i) {
      worst = std::max(worst, scaled_diff(g1[i], gn[i]));
      largest = std::max(largest, static_cast<double>(g1[i].cwiseAbs().maxCoeff()));
    }
    EXPECT_LT(worst, tol) << n << " threads";
    EXPECT_GT(largest, 1e-3);  // the gradients compared are not all zero
    if (tc.text_gradient) {
      const auto tn = f.text_grads();
      for (std::size_t b = 0; b < tn.size(); ++b) EXPECT_LT(scaled_diff(t1[b], tn[b]), tol) << "sample " << b;
    }
  }
}

// pcg32's numbers through another type: the step draws this generator's noise inline, in sample order.
struct inline_pcg32 {
  using result_type = std::uint32_t;
  pcg32 g;
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return 0xffffffffu; }
  result_type operator()() { return g(); }
};

}  // namespace

// With a pcg32 the step records each noise block's generator state, skips it (pcg32::discard) and
// draws the noise later, per thread: the same bits as drawing it inline (another generator type),
// and the generator ends where the inline draws leave it. Teacher forcing on: ε_v, ε_a and ε_c.
TEST(TrainingThreads, DeferredNoiseEqualsInlineDraws) {
  for (const unsigned threads : {1u, 2u}) {
    fixture<float> a;
    training_config tc;
    tc.teacher_forcing.p_noise_cond = 1.0;  // every conditioning branch noised: ε_c drawn
    pcg32 g(61);
    inline_pcg32 h{pcg32(61)};
    const auto ra = a.step_with(g, threads, tc);
    const auto ga = a.grads();
    const auto rb = a.step_with(h, threads, tc);
    const auto gb = a.grads();
    EXPECT_EQ(std::memcmp(&ra.total, &rb.total, sizeof(double)), 0) << threads << " threads";
    EXPECT_TRUE(g == h.g) << "the generators end in another state";
    for (std::size_t i = 0; i < ga.size(); ++i) EXPECT_TRUE(same_bits(ga[i], gb[i])) << a.reg[i].name;
    bool noised = false;
    for (const auto& d : ra.draws) noised = noised || d.cond_noised;
    EXPECT_TRUE(noised);
    EXPECT_GT(ra.video, 0.0);
  }
}

TEST(TrainingThreads, OneTwoThreeThreadsAgreeDouble) {
  expect_threads_agree<double>(1e-12, training_config{});
  auto tc = training_config::legacy_joint();
  tc.text_gradient = true;
  expect_threads_agree<double>(1e-12, tc);
}

TEST(TrainingThreads, OneTwoThreeThreadsAgreeFloat) {
  expect_threads_agree<float>(1e-5, training_config{});
  auto tc = training_config::legacy_joint();
  tc.text_gradient = true;
  expect_threads_agree<float>(1e-5, tc);
}

// Two threads: the same bits on every run, on a reused and on a fresh workspace.
TEST(TrainingThreads, TwoThreadsBitForBitAcrossRuns) {
  fixture<float> a, b;
  const auto ra = a.step(2, 21);
  const auto ga = a.grads();
  for (int run = 0; run < 3; ++run) {
    auto& f = run == 1 ? b : a;  // run 1: another workspace (and network copy) from scratch
    const auto r = f.step(2, 21);
    EXPECT_EQ(std::memcmp(&r.total, &ra.total, sizeof(double)), 0) << "run " << run;
    EXPECT_EQ(std::memcmp(&r.video, &ra.video, sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(&r.action, &ra.action, sizeof(double)), 0);
    const auto g = f.grads();
    for (std::size_t i = 0; i < g.size(); ++i) EXPECT_TRUE(same_bits(ga[i], g[i])) << a.reg[i].name;
  }
  // The other seed gives other gradients (the comparison above can fail).
  a.step(2, 22);
  bool differs = false;
  const auto g = a.grads();
  for (std::size_t i = 0; i < g.size(); ++i) differs = differs || !same_bits(ga[i], g[i]);
  EXPECT_TRUE(differs);
}

// The step follows the weights: after an optimiser step the copies see the new weights.
TEST(TrainingThreads, CopiesFollowTheWeights) {
  fixture<double> f;
  nn::adamw<double> opt(f.reg);
  (void)f.step(2, 31);
  opt.step(f.reg, 1e-2);
  const auto r2 = f.step(2, 32);
  const auto g2 = f.grads();
  const auto r1 = f.step(1, 32);
  EXPECT_NEAR(r2.total, r1.total, 1e-12 * r1.total);
  const auto g1 = f.grads();
  for (std::size_t i = 0; i < g1.size(); ++i) EXPECT_LT(scaled_diff(g1[i], g2[i]), 1e-12) << f.reg[i].name;
}

// Frozen parameters stay at zero gradient and an unreached video expert is idle, with 2 threads too.
TEST(TrainingThreads, FrozenAndIdleWithThreads) {
  fixture<double> f;
  f.batch.clear();  // every sample without video
  for (std::size_t b = 0; b < 5; ++b)
    f.batch.push_back(training_sample<double>{f.video[b].topRows(0), video_grid{}, false, f.action[b],
                                              f.mask[b].topRows(0), f.text[b], f.proprio[b]});
  auto& frozen = f.reg.get("action.head.weight");
  frozen.frozen = true;
  const auto r = f.step(2, 41);
  EXPECT_FALSE(r.video_expert_reached);
  EXPECT_EQ(frozen.grad.cwiseAbs().maxCoeff(), 0.0);
  for (auto* p : f.net.video_parameters()) EXPECT_TRUE(p->idle) << p->name;
  EXPECT_GT(f.reg.get("action.action_embedding.weight").grad.cwiseAbs().maxCoeff(), 0.0);
}

TEST(TrainingThreads, NoAllocationAfterWarmup) {
  fixture<float> f;
  nn::adamw<float> opt(f.reg);
  pcg32 g(51);
  training_config tc;
  tc.threads = 2;
  auto step = [&] {
    f.reg.zero_grad();
    (void)mot_training_step(f.net, f.ws, std::span<const training_sample<float>>(f.batch), f.sampler, f.sampler,
                            f.weight, g, tc);
    nn::clip_grad_norm(f.reg, 1.0);
    opt.step(f.reg, 1e-3);
  };
  step();  // warm-up: the pool, the network copy, every buffer
  step();
  long n = -1;
  EXPECT_NO_THROW(without_malloc([&] { n = test::allocations_during([&] {
                                         for (int k = 0; k < 3; ++k) step();
                                       }); }));
  EXPECT_EQ(n, 0);
}
