// SPDX-License-Identifier: BSD-3-Clause
// The batched action forward (mot::forward_batch / backward_batch) and the batched training step
// (training_config::batch_tokens): the batch's outputs, parameter gradients and ∂L/∂text against the
// per-sample forward and backward (to 1e-12 in double: the products are only grouped differently),
// with per-sample masks, texts of different lengths and the proprio in the action tokens; the step
// against the per-sample step at 1 and 2 threads; a block with video runs per sample (bit for bit);
// bad inputs; and no allocation after warm-up (operator new, on any thread, and Eigen).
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

mot_config small(bool proprio_to_actions) {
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

double scaled_diff(const matrix<double>& a, const matrix<double>& b) {
  const double s = std::max(1.0, a.cwiseAbs().maxCoeff());
  return (a - b).cwiseAbs().maxCoeff() / s;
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
  explicit net_fixture(bool proprio_to_actions) : cfg(small(proprio_to_actions)), net(reg, cfg) {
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
    EXPECT_LT(scaled_diff(v_ref.middleRows((nb - 1 - b) * ta, ta), v.middleRows(b * ta, ta)), 1e-12);
}

// A batch of 4 samples without video (sample 3 with a masked dim and step) for the training step.
struct step_fixture {
  nn::parameter_registry<double> reg;
  mot_config cfg = small(true);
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
