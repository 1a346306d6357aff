// SPDX-License-Identifier: BSD-3-Clause
// The multi-core training step (training_config::threads): 1, 2 and 3 threads agree on the loss, the
// draws, every gradient and ∂L/∂text to rounding (the 1-thread step is the one tested against
// central differences and the PyTorch oracle elsewhere); a given thread count gives identical bits
// across runs and across fresh workspaces; the noise drawn per thread equals the inline draws; after
// warm-up a 2-thread step allocates nothing (neither through operator new, on any thread, nor
// through Eigen).
// The batched action forward (mot::forward_batch / backward_batch) and the batched step
// (training_config::batch_tokens): outputs, parameter gradients and ∂L/∂text against the per-sample
// forward and backward (to 1e-12 in double: the products are only grouped differently), with
// per-sample masks, texts of different lengths and the proprio in the action tokens; the step
// against the per-sample step at 1 and 2 threads; a block with video runs per sample (bit for bit);
// bad inputs; no allocation after warm-up.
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

// --- the batched action forward and step (training_config::batch_tokens) ---------------------------

mot_config batch_config(bool proprio_to_actions) {
  mot_config c;
  c.video_dim = 16;
  c.video_ffn = 24;
  c.action_dim = 12;
  c.action_ffn = 20;
  c.heads = 2;
  c.head_dim = 6;
  c.layers = 2;
  c.latent_channels = 4;
  c.action_channels = 7;
  c.proprio_dim = 5;
  c.text_dim = 8;
  c.freq_dim = 8;
  c.proprio_to_actions = proprio_to_actions;
  return c;
}

// A network with every weight non-zero and 4 samples without video: texts of 2..5 tokens, their own
// timesteps, sample 2 with a causal mask (the others may attend to the whole chunk).
struct net_fixture {
  nn::parameter_registry<double> reg;
  mot_config cfg;
  mot<double> net;
  index_t ta = 5;
  std::vector<matrix<double>> action, text, proprio;
  std::vector<mask_matrix> masks;
  std::vector<double> t{900.0, 31.0, 500.0, 0.0};
  matrix<double> no_video;
  explicit net_fixture(bool proprio_to_actions) : cfg(batch_config(proprio_to_actions)), net(reg, cfg) {
    pcg32 g(3);
    net.init_default(g);
    for (auto& p : reg) p.value += random<double>(g, p.value.rows(), p.value.cols(), 0.2);
    no_video = matrix<double>(0, cfg.latent_channels);
    for (int b = 0; b < 4; ++b) {
      action.push_back(random<double>(g, ta, cfg.action_channels));
      text.push_back(random<double>(g, 2 + b, cfg.text_dim));
      proprio.push_back(random<double>(g, 1, cfg.proprio_dim));
      masks.push_back(make_joint_mask(video_grid{}, ta, action_video_access::none));
    }
    for (index_t i = 0; i < ta; ++i)
      for (index_t j = i + 1; j < ta; ++j) masks[2](i, j) = false;
  }
  std::vector<mot_inputs<double>> inputs() const {
    std::vector<mot_inputs<double>> in;
    for (std::size_t b = 0; b < action.size(); ++b)
      in.push_back({no_video, video_grid{}, 0.0, action[b], t[b], text[b], proprio[b], &masks[b]});
    return in;
  }
  std::vector<matrix<double>> grads() const {
    std::vector<matrix<double>> out;
    for (const auto& p : reg) out.push_back(p.grad);
    return out;
  }
};

void expect_batch_equals_per_sample(bool proprio_to_actions) {
  net_fixture f(proprio_to_actions);
  const auto in = f.inputs();
  const index_t nb = static_cast<index_t>(in.size()), ta = f.ta, c = f.cfg.action_channels;
  pcg32 g(5);
  const matrix<double> dv = random<double>(g, nb * ta, c);
  // Per sample: forward, backward with d_text, gradients summed by the registry.
  matrix<double> v_ref(nb * ta, c);
  std::vector<matrix<double>> dtext_ref;
  f.reg.zero_grad();
  for (index_t b = 0; b < nb; ++b) {
    typename mot<double>::workspace ws;
    matrix<double> vv(0, f.cfg.latent_channels), va(ta, c), dt(f.text[b].rows(), f.cfg.text_dim);
    f.net.forward(ws, in[static_cast<std::size_t>(b)], vv, va);
    v_ref.middleRows(b * ta, ta) = va;
    f.net.backward(ws, vv, dv.middleRows(b * ta, ta), dt);
    dtext_ref.push_back(dt);
  }
  const auto g_ref = f.grads();
  // The batch.
  f.reg.zero_grad();
  typename mot<double>::batch_workspace bw;
  matrix<double> v(nb * ta, c);
  f.net.forward_batch(bw, in, v);
  EXPECT_LT(scaled_diff(v_ref, v), 1e-12);
  f.net.backward_batch(bw, dv);
  const auto gb = f.grads();
  double largest = 0;
  for (std::size_t i = 0; i < gb.size(); ++i) {
    if (f.reg[i].name.rfind("video.", 0) == 0) {  // the video expert is not reached
      EXPECT_EQ(gb[i].cwiseAbs().maxCoeff(), 0.0) << f.reg[i].name;
      continue;
    }
    EXPECT_LT(scaled_diff(g_ref[i], gb[i]), 1e-12) << f.reg[i].name;
    EXPECT_GT(gb[i].cwiseAbs().maxCoeff(), 0.0) << f.reg[i].name;  // every action parameter is reached
    largest = std::max(largest, gb[i].cwiseAbs().maxCoeff());
  }
  EXPECT_GT(largest, 1e-2);
  for (index_t b = 0; b < nb; ++b) {
    matrix<double> dt(f.text[b].rows(), f.cfg.text_dim);
    f.net.batch_text_gradient(bw, b, dt);
    EXPECT_LT(scaled_diff(dtext_ref[static_cast<std::size_t>(b)], dt), 1e-12) << "sample " << b;
  }
  // A second batch on the same workspace (another order, so other text lengths per slot).
  std::vector<mot_inputs<double>> rev(in.rbegin(), in.rend());
  f.net.forward_batch(bw, rev, v);
  for (index_t b = 0; b < nb; ++b)
    EXPECT_LT(scaled_diff<double>(v_ref.middleRows((nb - 1 - b) * ta, ta), v.middleRows(b * ta, ta)), 1e-12);
}

// A batch of 4 samples without video (sample 3 with a masked dim and step) for the training step.
struct step_fixture {
  nn::parameter_registry<double> reg;
  mot_config cfg = batch_config(true);
  mot<double> net;
  video_grid grid{2, 2, 3};
  std::vector<matrix<double>> video, action, mask, text, proprio;
  std::vector<training_sample<double>> batch;
  training_workspace<double> ws;
  shifted_uniform_sampler sampler{5.0};
  gaussian_bump_weight weight{5.0};
  explicit step_fixture(bool with_video = false) : net(reg, cfg) {
    pcg32 g(7);
    net.init_default(g);
    for (auto& p : reg) p.value += random<double>(g, p.value.rows(), p.value.cols(), 0.2);
    for (int b = 0; b < 4; ++b) {
      video.push_back(random<double>(g, grid.tokens(), cfg.latent_channels));
      action.push_back(random<double>(g, 6, cfg.action_channels, 0.5));
      mask.push_back(matrix<double>::Ones(6, cfg.action_channels));
      text.push_back(random<double>(g, 2 + b % 2, cfg.text_dim));
      proprio.push_back(random<double>(g, 1, cfg.proprio_dim));
    }
    mask[3].rightCols(1).setZero();
    mask[3].bottomRows(1).setZero();
    for (int b = 0; b < 4; ++b) {
      const bool v = with_video && b == 1;
      batch.push_back(training_sample<double>{v ? nn::cref<double>(video[b]) : nn::cref<double>(video[b].topRows(0)),
                                              v ? grid : video_grid{}, v, action[b],
                                              b == 3 ? nn::cref<double>(mask[b]) : nn::cref<double>(mask[b].topRows(0)),
                                              text[b], proprio[b]});
    }
  }
  training_result step(training_config tc, std::uint64_t seed) {
    pcg32 g(seed);
    reg.zero_grad();
    return mot_training_step(net, ws, std::span<const training_sample<double>>(batch), sampler, sampler, weight, g, tc);
  }
  std::vector<matrix<double>> grads() const {
    std::vector<matrix<double>> out;
    for (const auto& p : reg) out.push_back(p.grad);
    return out;
  }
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

TEST(MotBatch, ForwardAndBackwardEqualThePerSamplePasses) { expect_batch_equals_per_sample(false); }

TEST(MotBatch, WithTheProprioInTheActionTokens) { expect_batch_equals_per_sample(true); }

TEST(MotBatch, BadInputsNameExpectedAndGot) {
  net_fixture f(false);
  const auto in = f.inputs();
  typename mot<double>::batch_workspace bw;
  matrix<double> v(4 * f.ta, f.cfg.action_channels);
  auto message = [&](auto&& call) {
    try {
      call();
    } catch (const wbwam::error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(message([&] { f.net.forward_batch(bw, std::span<const mot_inputs<double>>(), v); })
                .find("expected at least one sample"),
            std::string::npos);
  const matrix<double> video(6, f.cfg.latent_channels);
  const mask_matrix joint = make_joint_mask(video_grid{1, 2, 3}, f.ta, action_video_access::all);
  // `in` with sample `b` replaced (mot_inputs holds references: not assignable).
  auto replaced = [&](std::size_t b, const mot_inputs<double>& x) {
    std::vector<mot_inputs<double>> out;
    for (std::size_t i = 0; i < in.size(); ++i) out.push_back(i == b ? x : in[i]);
    return out;
  };
  const auto with_video =
      replaced(1, {video, video_grid{1, 2, 3}, 0.0, f.action[1], 10.0, f.text[1], f.proprio[1], &joint});
  EXPECT_NE(message([&] { f.net.forward_batch(bw, with_video, v); })
                .find("expected samples without video, sample 1 has 6 video tokens"),
            std::string::npos);
  const matrix<double> longer(f.ta + 1, f.cfg.action_channels);
  const mask_matrix m6 = make_joint_mask(video_grid{}, f.ta + 1, action_video_access::none);
  const auto ragged = replaced(2, {f.no_video, video_grid{}, 0.0, longer, 10.0, f.text[2], f.proprio[2], &m6});
  EXPECT_NE(message([&] { f.net.forward_batch(bw, ragged, v); }).find("expected every chunk of 5 rows (sample 0), sample 2 has 6"),
            std::string::npos);
  matrix<double> small_out(3 * f.ta, f.cfg.action_channels);
  EXPECT_NE(message([&] { f.net.forward_batch(bw, in, small_out); }).find("mot forward_batch v_action"), std::string::npos);
  typename mot<double>::batch_workspace fresh;
  EXPECT_NE(message([&] { f.net.backward_batch(fresh, v); }).find("expected a forward_batch on this workspace first"),
            std::string::npos);
  f.net.forward_batch(bw, in, v);
  matrix<double> dt(1, f.cfg.text_dim);
  EXPECT_NE(message([&] { f.net.batch_text_gradient(bw, 4, dt); }).find("expected a sample < 4, got 4"), std::string::npos);
}

// The batched step against the per-sample one, at 1 and 2 threads, with ∂L/∂text.
TEST(TrainingBatch, StepEqualsThePerSampleStep) {
  for (const unsigned threads : {1u, 2u}) {
    step_fixture f;
    training_config per_sample;
    per_sample.threads = threads;
    per_sample.batch_tokens = false;
    per_sample.text_gradient = true;
    training_config batched = per_sample;
    batched.batch_tokens = true;
    const auto r0 = f.step(per_sample, 11);
    const auto g0 = f.grads();
    std::vector<matrix<double>> t0;
    for (std::size_t b = 0; b < 4; ++b) t0.push_back(f.ws.text_gradient(b));
    const auto r1 = f.step(batched, 11);
    ASSERT_TRUE(f.ws.blocks[0].batched);
    EXPECT_NEAR(r1.total, r0.total, 1e-12 * r0.total) << threads << " threads";
    EXPECT_NEAR(r1.action, r0.action, 1e-12 * r0.action);
    const auto g1 = f.grads();
    double largest = 0;
    for (std::size_t i = 0; i < g1.size(); ++i) {
      EXPECT_LT(scaled_diff(g0[i], g1[i]), 1e-12) << f.reg[i].name << ", " << threads << " threads";
      largest = std::max(largest, g1[i].cwiseAbs().maxCoeff());
    }
    EXPECT_GT(largest, 1e-3);
    for (std::size_t b = 0; b < 4; ++b) EXPECT_LT(scaled_diff(t0[b], f.ws.text_gradient(b)), 1e-12) << "sample " << b;
    // Bit for bit deterministic: the same step again.
    const auto r2 = f.step(batched, 11);
    EXPECT_EQ(std::memcmp(&r2.total, &r1.total, sizeof(double)), 0);
    const auto g2 = f.grads();
    for (std::size_t i = 0; i < g2.size(); ++i) EXPECT_EQ((g2[i] - g1[i]).cwiseAbs().maxCoeff(), 0.0) << f.reg[i].name;
  }
}

// One thread, a batch with a video sample: the block runs per sample, bit for bit the per-sample step.
TEST(TrainingBatch, ABlockWithVideoRunsPerSample) {
  step_fixture f(true);
  training_config tc;
  tc.threads = 1;
  tc.batch_tokens = false;
  const auto r0 = f.step(tc, 13);
  const auto g0 = f.grads();
  tc.batch_tokens = true;
  const auto r1 = f.step(tc, 13);
  EXPECT_FALSE(f.ws.blocks[0].batched);
  EXPECT_TRUE(r1.video_expert_reached);
  EXPECT_EQ(std::memcmp(&r0.total, &r1.total, sizeof(double)), 0);
  const auto g1 = f.grads();
  for (std::size_t i = 0; i < g1.size(); ++i) EXPECT_EQ((g1[i] - g0[i]).cwiseAbs().maxCoeff(), 0.0) << f.reg[i].name;
}

TEST(TrainingBatch, NoAllocationAfterWarmup) {
  for (const unsigned threads : {1u, 2u}) {
    step_fixture f;
    nn::adamw<double> opt(f.reg);
    pcg32 g(51);
    training_config tc;
    tc.threads = threads;
    tc.text_gradient = threads == 2;
    auto step = [&] {
      f.reg.zero_grad();
      (void)mot_training_step(f.net, f.ws, std::span<const training_sample<double>>(f.batch), f.sampler, f.sampler,
                              f.weight, g, tc);
      nn::clip_grad_norm(f.reg, 1.0);
      opt.step(f.reg, 1e-3);
    };
    step();  // warm-up
    step();
    ASSERT_TRUE(f.ws.blocks[0].batched);
    long n = -1;
    EXPECT_NO_THROW(without_malloc([&] { n = test::allocations_during([&] {
                                           for (int k = 0; k < 3; ++k) step();
                                         }); }));
    EXPECT_EQ(n, 0) << threads << " threads";
  }
}
