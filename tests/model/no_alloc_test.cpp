// SPDX-License-Identifier: BSD-3-Clause
// After warm-up, the MoT training step, the optimiser step and the cached action step make no heap
// allocation through Eigen.
// Eigen's heap guard is active in every build type (see tests/support/eigen_no_malloc.hpp).
#include "eigen_no_malloc.hpp"  // first: it defines eigen_assert for every Eigen header
#include <gtest/gtest.h>

#include "wbwam/model/training_step.hpp"
#include "wbwam/nn/optim.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::eigen_assert_failure;
using test::without_malloc;

namespace {
matrix<float> random(pcg32& g, index_t r, index_t c) {
  matrix<float> m(r, c);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(standard_normal(g));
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
}  // namespace

TEST(MotNoAlloc, GuardIsActive) {
  EXPECT_THROW(without_malloc([] {
                 matrix<float> m(64, 64);
                 m.setZero();
               }),
               eigen_assert_failure);
}

TEST(MotNoAlloc, TrainingStepAndCachedDenoiseAfterWarmup) {
  nn::parameter_registry<float> reg;
  const auto cfg = small();
  mot<float> net(reg, cfg);
  pcg32 g(100);
  net.init_default(g);
  const video_grid grid{2, 2, 3};
  std::vector<matrix<float>> video, action, text, proprio;
  for (int b = 0; b < 2; ++b) {
    video.push_back(random(g, grid.tokens(), cfg.latent_channels));
    action.push_back(random(g, 5, cfg.action_channels));
    text.push_back(random(g, 3, cfg.text_dim));
    proprio.push_back(random(g, 1, cfg.proprio_dim));
  }
  const matrix<float> none(0, cfg.action_channels), no_video(0, cfg.latent_channels);
  std::vector<training_sample<float>> batch{{video[0], grid, true, action[0], none, text[0], proprio[0]},
                                            {no_video, {}, false, action[1], none, text[1], proprio[1]}};
  nn::adamw<float> opt(reg);
  training_workspace<float> ws;
  const shifted_uniform_sampler sampler(5.0);
  const gaussian_bump_weight weight(5.0);
  auto step = [&] {
    reg.zero_grad();
    (void)mot_training_step(net, ws, std::span<const training_sample<float>>(batch), sampler, sampler, weight, g);
    nn::clip_grad_norm(reg, 1.0);
    opt.step(reg, 1e-3);
  };
  step();
  EXPECT_NO_THROW(without_malloc(step));
  // The masked-mean strategy, the text gradient and the plain (legacy) step: no allocation either.
  training_config tc = training_config::legacy_joint();
  tc.text_gradient = true;
  auto step2 = [&] {
    reg.zero_grad();
    (void)mot_training_step(net, ws, std::span<const training_sample<float>>(batch), sampler, sampler, weight, g, tc,
                            default_training_path<float>{}, masked_mean_masking{});
    opt.step(reg, 1e-3);
  };
  step2();
  EXPECT_NO_THROW(without_malloc(step2));

  typename mot<float>::workspace wp, wa;
  action_cache<float> cache;
  matrix<float> v(5, cfg.action_channels);
  net.prefill(wp, cache, video[0].topRows(grid.tokens_per_frame()), grid.height, grid.width, text[0], proprio[0]);
  net.action_step(wa, cache, action[0], 900.0, nullptr, v);
  EXPECT_NO_THROW(without_malloc([&] {
    for (int k = 0; k < 4; ++k) net.action_step(wa, cache, action[0], 900.0 - 100.0 * k, nullptr, v);
  }));
  EXPECT_TRUE(v.allFinite());
}
