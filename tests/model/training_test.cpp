// SPDX-License-Identifier: BSD-3-Clause
// The MoT training step: loss against an independent recomputation, gradients against central
// differences, and a tiny model overfitting a fixed batch.
#include <gtest/gtest.h>

#include <cmath>

#include "../nn/gradcheck.hpp"
#include "wbwam/model/training_step.hpp"
#include "wbwam/nn/optim.hpp"
#include "tiny_mot.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::mat;

namespace {

template <class Scalar>
struct batch_data {
  std::vector<matrix<Scalar>> video, action, mask, text, proprio;
  std::vector<training_sample<Scalar>> samples;
  batch_data(const mot_config& c, pcg32& g, video_grid grid, index_t ta) {
    for (int b = 0; b < 3; ++b) {
      video.push_back(test::random_matrix(g, grid.tokens(), c.latent_channels).cast<Scalar>());
      action.push_back(test::random_matrix(g, ta, c.action_channels, 0.5).cast<Scalar>());
      mask.push_back(matrix<Scalar>::Ones(ta, c.action_channels));
      text.push_back(test::random_matrix(g, 2, c.text_dim).cast<Scalar>());
      proprio.push_back(test::random_matrix(g, 1, c.proprio_dim).cast<Scalar>());
    }
    mask[2].rightCols(1).setZero();   // a padded action dim
    mask[2].bottomRows(1).setZero();  // a padded time step
    for (int b = 0; b < 3; ++b)  // sample 1 has no video: an empty one, and no grid
      samples.push_back(training_sample<Scalar>{
          b != 1 ? nn::cref<Scalar>(video[b]) : nn::cref<Scalar>(video[b].topRows(0)), b != 1 ? grid : video_grid{},
          b != 1, action[b], b == 2 ? nn::cref<Scalar>(mask[b]) : nn::cref<Scalar>(mask[b].topRows(0)), text[b],
          proprio[b]});
  }
};

}  // namespace

// The plain joint step (training_config::legacy_joint()), replayed by hand; with exact and bf16 timesteps.
TEST(TrainingStep, LossMatchesIndependentRecomputation) {
 for (const auto precision : {timestep_precision::exact, timestep_precision::bfloat16}) {
  nn::parameter_registry<double> reg;
  const auto cfg = test::tiny_mot_config();
  mot<double> net(reg, cfg);
  pcg32 g(90);
  net.init_default(g);
  for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3);
  const video_grid grid{2, 2, 2};
  const batch_data<double> data(cfg, g, grid, 3);
  const shifted_uniform_sampler sampler(5.0);
  const gaussian_bump_weight weight(5.0);
  training_workspace<double> ws;
  pcg32 draws(91);
  reg.zero_grad();
  auto tc = training_config::legacy_joint();
  tc.timesteps = precision;
  const auto loss = mot_training_step(net, ws, std::span<const training_sample<double>>(data.samples), sampler, sampler,
                                      weight, draws, tc);
  auto t_of = [&](double sigma) {
    const double t = 1000 * sigma;
    return precision == timestep_precision::exact ? t : round_to_bfloat16(t);
  };

  // Replay the documented draw order by hand and evaluate the formula with plain forwards.
  pcg32 r(91);
  double lv = 0, la = 0;
  typename mot<double>::workspace fw;
  for (std::size_t b = 0; b < 3; ++b) {
    const auto& s = data.samples[b];
    const double sig_v = sampler.sample(r).value(), sig_a = sampler.sample(r).value();
    auto access = action_video_access::none;
    if (s.has_video) access = uniform01(r) < 0.5 ? action_video_access::all : action_video_access::first_frame;
    mat ev(s.has_video ? 8 : 0, 3), ea(3, 4);  // no ε_v without video
    for (index_t i = 0; i < ev.size(); ++i) ev.data()[i] = standard_normal(r);
    for (index_t i = 0; i < ea.size(); ++i) ea.data()[i] = standard_normal(r);
    mat yv = mat::Zero(0, 3);
    if (s.has_video) {
      yv = (1 - sig_v) * data.video[b] + sig_v * ev;
      yv.topRows(4) = data.video[b].topRows(4);
    }
    mat ya = (1 - sig_a) * data.action[b] + sig_a * ea, ua = ea - data.action[b];
    if (b == 2) {
      ya.array() *= data.mask[b].array();
      ua.array() *= data.mask[b].array();
    }
    const video_grid gb = s.has_video ? grid : video_grid{};  // no video: the actions alone
    const mask_matrix m = make_joint_mask(gb, 3, access);
    mat vv(yv.rows(), 3), va(3, 4);
    net.forward(fw, mot_inputs<double>{yv, gb, t_of(sig_v), ya, t_of(sig_a), data.text[b], data.proprio[b], &m}, vv,
                va);
    if (s.has_video) {
      const mat uv = ev - data.video[b];
      lv += weight(sigma_time(sig_v)) * (vv.bottomRows(4) - uv.bottomRows(4)).squaredNorm() / 12.0 / 3.0;
    }
    la += weight(sigma_time(sig_a)) * (va - ua).squaredNorm() / 12.0 / 3.0;
  }
  EXPECT_NEAR(loss.video, lv, 1e-12 * std::max(1.0, lv));
  EXPECT_NEAR(loss.action, la, 1e-12 * std::max(1.0, la));
  EXPECT_NEAR(loss.total, lv + la, 1e-12 * std::max(1.0, lv + la));
  EXPECT_GT(loss.video, 0.0);
  EXPECT_TRUE(draws == r) << "the documented number of draws";
 }
}

TEST(TrainingStep, GradientsMatchCentralDifferences) {
  nn::parameter_registry<double> reg;
  const auto cfg = test::tiny_mot_config();
  mot<double> net(reg, cfg);
  pcg32 g(92);
  net.init_default(g);
  for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3);
  const batch_data<double> data(cfg, g, video_grid{2, 2, 2}, 3);
  const shifted_uniform_sampler sampler(5.0);
  const gaussian_bump_weight weight(5.0);
  training_workspace<double> ws;
  training_config tc = training_config::legacy_joint();  // the plain step (tests/model_teacher_forcing: the default)
  tc.lambda_video = 0.7;
  tc.lambda_action = 1.3;
  auto loss = [&] {
    pcg32 draws(93);  // the same σ, masks and noise on every evaluation
    return mot_training_step(net, ws, std::span<const training_sample<double>>(data.samples), sampler, sampler, weight,
                             draws, tc)
        .total;
  };
  reg.zero_grad();
  loss();
  std::vector<mat> analytic;
  for (const auto& p : reg) analytic.push_back(p.grad);
  // Central differences on up to 5 spread-out entries of every parameter.
  for (std::size_t i = 0; i < reg.size(); ++i) {
    auto& p = reg[i];
    const index_t n = p.value.size(), step = std::max<index_t>(1, n / 5);
    for (index_t j = 0; j < n; j += step) {
      const double v = p.value.data()[j], h = 1e-5;
      p.value.data()[j] = v + h;
      const double lp = loss();
      p.value.data()[j] = v - h;
      const double lm = loss();
      p.value.data()[j] = v;
      const double num = (lp - lm) / (2 * h), ana = analytic[i].data()[j];
      EXPECT_NEAR(ana, num, 1e-6 * std::max(1e-3, std::abs(num))) << p.name << "[" << j << "]";
    }
  }
}

TEST(TrainingStep, TinyMotOverfitsAFixedBatch) {
  nn::parameter_registry<float> reg;
  mot_config cfg = test::tiny_mot_config();
  cfg.video_dim = 16;
  cfg.video_ffn = 32;
  cfg.action_dim = 12;
  cfg.action_ffn = 24;
  cfg.head_dim = 6;
  mot<float> net(reg, cfg);
  pcg32 g(94);
  net.init_default(g);
  const batch_data<float> data(cfg, g, video_grid{2, 2, 2}, 4);
  const shifted_uniform_sampler sampler(5.0);
  const gaussian_bump_weight weight(5.0);
  training_workspace<float> ws;
  nn::adamw<float> opt(reg);
  const nn::warmup_cosine_schedule lr{3e-3, 1e-4, 20, 800};
  double first = 0, last = 0;
  for (long step = 0; step < 800; ++step) {
    pcg32 draws(95);  // a fixed batch: the same σ and noise every step
    reg.zero_grad();
    last = mot_training_step(net, ws, std::span<const training_sample<float>>(data.samples), sampler, sampler, weight,
                             draws)
               .total;
    if (step == 0) first = last;
    nn::clip_grad_norm(reg, 1.0);
    opt.step(reg, lr(step));
  }
  EXPECT_LT(last, first / 100.0) << "first " << first << ", last " << last;
}
