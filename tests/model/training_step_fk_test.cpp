// SPDX-License-Identifier: BSD-3-Clause
// The Stage III FK-loss term of the MoT training step: the total gradient against central
// differences of the total loss, the term's value against one batch-level FK-loss evaluation on
// replayed predictions, and that with λ_fk = 0 the step is bit-identical to the step without it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "../nn/gradcheck.hpp"
#include "wbwam/model/training_step.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"
#include "error_of.hpp"
#include "random_normalizer.hpp"
#include "tiny_mot.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::mat;

namespace {

using robot = robots::g1_29dof_rev_1_0<double>;
constexpr index_t A = 96, J = 29, T = 3;
const index_t body = index_t(g1_wuji_layout::offset<"body">);

struct fixture {
  pcg32 g{300};
  nn::parameter_registry<double> reg;
  mot_config cfg = test::tiny_mot_config(A);
  mot<double> net{reg, cfg};
  video_grid grid{2, 2, 2};
  std::vector<mat> video, action, mask, text, proprio, target;
  std::vector<training_sample<double>> samples;
  std::vector<nn::cref<double>> targets;
  fk_loss_model<robot> loss{robot{}, test::random_q01_q99_normalizer(g, A)};
  fk_loss_data<robot> data{loss, 3, T};
  training_fk_term<robot, double> fk{loss};  // owns a copy of the loss and its own workspace
  const shifted_uniform_sampler sampler{5.0};
  const gaussian_bump_weight weight{5.0};
  training_workspace<double> ws;

  fixture() {
    net.init_default(g);
    for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3);
    for (int b = 0; b < 3; ++b) {
      video.push_back(test::random_matrix(g, grid.tokens(), cfg.latent_channels));
      action.push_back(test::random_matrix(g, T, A, 0.5));
      mask.push_back(mat::Ones(T, A));
      text.push_back(test::random_matrix(g, 2, cfg.text_dim));
      proprio.push_back(test::random_matrix(g, 1, cfg.proprio_dim));
      target.push_back(test::random_matrix(g, T, J, 0.3));
    }
    mask[2].col(body + 3).setZero();  // a padded body joint
    mask[2].bottomRows(1).setZero();  // a padded time step
    for (int b = 0; b < 3; ++b) {
      samples.push_back(training_sample<double>{
          b != 1 ? nn::cref<double>(video[b]) : nn::cref<double>(video[b].topRows(0)), b != 1 ? grid : video_grid{},
          b != 1, action[b], b == 2 ? nn::cref<double>(mask[b]) : nn::cref<double>(mask[b].topRows(0)), text[b],
          proprio[b]});
      targets.emplace_back(target[b]);
    }
  }
  std::span<const training_sample<double>> batch() const { return samples; }
  training_loss step_fk(const training_config& tc) {
    pcg32 draws(301);  // the same σ, masks and noise on every evaluation
    fk.set_targets(targets);  // every step gets its targets
    return mot_training_step(net, ws, batch(), sampler, sampler, weight, draws, tc, fk);
  }
  training_loss step_plain(const training_config& tc) {
    pcg32 draws(301);
    return mot_training_step(net, ws, batch(), sampler, sampler, weight, draws, tc);
  }
};

}  // namespace

TEST(TrainingStepFk, TotalGradientMatchesCentralDifferences) {
  fixture f;
  training_config tc;
  tc.lambda_video = 0.7;
  tc.lambda_action = 1.3;
  f.fk.set_lambda(40.0);  // large enough that the FK part dominates the action gradient
  f.reg.zero_grad();
  const auto l = f.step_fk(tc);
  ASSERT_GT(f.fk.lambda() * l.fk, 0.1 * tc.lambda_action * l.action) << "the FK term is too small to be tested";
  std::vector<mat> analytic;
  for (const auto& p : f.reg) analytic.push_back(p.grad);
  for (std::size_t i = 0; i < f.reg.size(); ++i) {
    auto& p = f.reg[i];
    const index_t n = p.value.size(), stride = std::max<index_t>(1, n / 5);
    for (index_t j = 0; j < n; j += stride) {
      const double v = p.value.data()[j], h = 1e-5;
      p.value.data()[j] = v + h;
      const double lp = f.step_fk(tc).total;
      p.value.data()[j] = v - h;
      const double lm = f.step_fk(tc).total;
      p.value.data()[j] = v;
      const double num = (lp - lm) / (2 * h), ana = analytic[i].data()[j];
      EXPECT_NEAR(ana, num, 1e-6 * std::max(1e-2, std::abs(num))) << p.name << "[" << j << "]";
    }
  }
}

TEST(TrainingStepFk, TermEqualsOneBatchEvaluationOnReplayedPredictions) {
  fixture f;
  f.reg.zero_grad();
  const auto l = f.step_fk(training_config::legacy_joint());  // the plain step, replayed below
  // Replay the documented draws, run plain forwards, and evaluate the FK loss once on the batch.
  pcg32 r(301);
  std::vector<double> v_hat, y_sigma, sig, w, tgt;
  std::vector<std::uint8_t> dim_pad, step_pad(3 * T, 0);
  typename mot<double>::workspace fw;
  for (std::size_t b = 0; b < 3; ++b) {
    const auto& s = f.samples[b];
    const double sig_v = f.sampler.sample(r).value(), sig_a = f.sampler.sample(r).value();
    auto access = action_video_access::none;
    if (s.has_video) access = uniform01(r) < 0.5 ? action_video_access::all : action_video_access::first_frame;
    mat ev(s.has_video ? f.grid.tokens() : 0, 3), ea(T, A);  // no ε_v without video
    for (index_t i = 0; i < ev.size(); ++i) ev.data()[i] = standard_normal(r);
    for (index_t i = 0; i < ea.size(); ++i) ea.data()[i] = standard_normal(r);
    mat yv(0, 3);
    if (s.has_video) {
      yv = (1 - sig_v) * f.video[b] + sig_v * ev;
      yv.topRows(f.grid.tokens_per_frame()) = f.video[b].topRows(f.grid.tokens_per_frame());
    }
    mat ya = (1 - sig_a) * f.action[b] + sig_a * ea;
    if (b == 2) ya.array() *= f.mask[b].array();
    const video_grid gb = s.has_video ? f.grid : video_grid{};
    const mask_matrix m = make_joint_mask(gb, T, access);
    mat vv(yv.rows(), 3), va(T, A);
    f.net.forward(fw, mot_inputs<double>{yv, gb, 1000 * sig_v, ya, 1000 * sig_a, f.text[b], f.proprio[b], &m}, vv,
                  va);
    for (index_t i = 0; i < T * A; ++i) {
      v_hat.push_back(va.data()[i]);
      y_sigma.push_back(ya.data()[i]);
      dim_pad.push_back(f.mask[b].data()[i] == 0.0 ? 1 : 0);
    }
    for (index_t i = 0; i < T * J; ++i) tgt.push_back(f.target[b].data()[i]);
    sig.push_back(sig_a);
    w.push_back(f.weight(sigma_time(sig_a)));
  }
  fk_loss_batch<double> fb{
      3,        T,      A, v_hat.data(), y_sigma.data(), sig.data(), tgt.data(), dim_pad.data(), step_pad.data(),
      w.data(), nullptr};
  const double expected = fk_loss_value_and_gradient(f.loss, f.data, fb, nullptr).loss;
  EXPECT_GT(expected, 0.0);
  EXPECT_NEAR(l.fk, expected, 1e-12 * expected);
  EXPECT_NEAR(l.total, l.video + l.action + l.fk, 1e-12 * l.total);
}

TEST(TrainingStepFk, OffChangesNothing) {
  fixture f;
  f.reg.zero_grad();
  const auto plain = f.step_plain({});
  std::vector<mat> g_plain;
  for (const auto& p : f.reg) g_plain.push_back(p.grad);

  f.fk.set_lambda(0.0);
  f.reg.zero_grad();
  const auto off = f.step_fk({});
  EXPECT_EQ(off.total, plain.total);
  EXPECT_EQ(off.video, plain.video);
  EXPECT_EQ(off.action, plain.action);
  EXPECT_GT(off.fk, 0.0);  // evaluated, but weighted by 0
  for (std::size_t i = 0; i < f.reg.size(); ++i) EXPECT_TRUE(f.reg[i].grad == g_plain[i]) << f.reg[i].name;

  f.fk.set_lambda(2.0);
  f.reg.zero_grad();
  const auto on = f.step_fk({});
  EXPECT_EQ(on.video, plain.video);
  EXPECT_EQ(on.action, plain.action);
  EXPECT_NEAR(on.total, plain.total + 2.0 * on.fk, 1e-12 * on.total);
  double diff = 0;
  for (std::size_t i = 0; i < f.reg.size(); ++i) diff += (f.reg[i].grad - g_plain[i]).squaredNorm();
  EXPECT_GT(diff, 0.0);
}

TEST(TrainingStepFk, TargetsAreSetForEveryStep) {
  fixture f;
  pcg32 g(1);
  auto step = [&] { return mot_training_step(f.net, f.ws, f.batch(), f.sampler, f.sampler, f.weight, g, {}, f.fk); };
  EXPECT_EQ(f.fk.pending_targets(), 0u);
  EXPECT_NE(test::error_of(step).find("expected 3 FK targets (one per sample, fk.set_targets before every step), got 0"),
            std::string::npos);
  f.fk.set_targets(std::span<const nn::cref<double>>(f.targets).first(2));
  EXPECT_THROW(step(), error);
  f.fk.set_targets(f.targets);
  EXPECT_EQ(f.fk.pending_targets(), 3u);
  EXPECT_NO_THROW(step());
  EXPECT_EQ(f.fk.pending_targets(), 0u) << "a step consumes its targets";
  EXPECT_THROW(step(), error);
  // The targets are copied: changing the caller's buffer after set_targets changes nothing.
  f.fk.set_targets(f.targets);
  pcg32 g1(5);
  const double a = mot_training_step(f.net, f.ws, f.batch(), f.sampler, f.sampler, f.weight, g1, {}, f.fk).fk;
  f.fk.set_targets(f.targets);
  const mat saved = f.target[0];
  f.target[0].setConstant(0.7);
  pcg32 g2(5);
  const double b = mot_training_step(f.net, f.ws, f.batch(), f.sampler, f.sampler, f.weight, g2, {}, f.fk).fk;
  f.target[0] = saved;
  EXPECT_EQ(a, b);
  // Bad targets.
  const mat wide(T, J + 1), bad = mat::Constant(T, J, std::nan(""));
  const std::vector<nn::cref<double>> w{wide}, n{bad};
  EXPECT_NE(test::error_of([&] { f.fk.set_targets(w); }).find("expected 29 columns"), std::string::npos);
  EXPECT_NE(test::error_of([&] { f.fk.set_targets(n); }).find("target 0 holds NaN or inf"), std::string::npos);
  EXPECT_THROW(f.fk.set_lambda(-1.0), error);
}
