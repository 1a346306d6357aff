// SPDX-License-Identifier: BSD-3-Clause
// The Stage III FK term combined with teacher forcing: the FK term leaves the draws and the flow losses
// alone (λ_fk = 0 is bit-identical to the teacher-forced step without it), and the total gradient of
// the teacher-forced step with the FK term matches central differences.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "../nn/gradcheck.hpp"
#include "support.hpp"
#include "random_normalizer.hpp"
#include "tiny_mot.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::mat;

namespace {

using robot = robots::g1_29dof_rev_1_0<double>;
constexpr index_t A = 96, J = 29, T = 3;

struct fixture {
  pcg32 g{400};
  nn::parameter_registry<double> reg;
  mot_config cfg = test::tiny_mot_config(A);
  mot<double> net{reg, cfg};
  video_grid grid{2, 2, 2};
  std::vector<mat> video, action, text, proprio, target;
  std::vector<training_sample<double>> samples;
  std::vector<nn::cref<double>> targets;
  fk_loss_model<robot> loss{robot{}, test::random_q01_q99_normalizer(g, A)};
  training_fk_term<robot, double> fk{loss};
  const shifted_uniform_sampler sampler{5.0};
  const gaussian_bump_weight weight{5.0};
  training_workspace<double> ws;
  std::uint64_t seed = 0;

  fixture() {
    net.init_default(g);
    for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3);
    const mat none(0, A);
    for (int b = 0; b < 3; ++b) {
      video.push_back(test::random_matrix(g, grid.tokens(), cfg.latent_channels));
      action.push_back(test::random_matrix(g, T, A, 0.5));
      text.push_back(test::random_matrix(g, 2, cfg.text_dim));
      proprio.push_back(test::random_matrix(g, 1, cfg.proprio_dim));
      target.push_back(test::random_matrix(g, T, J, 0.3));
    }
    for (int b = 0; b < 3; ++b) {
      samples.push_back(training_sample<double>{b != 1 ? nn::cref<double>(video[b]) : nn::cref<double>(video[b].topRows(0)),
                                                b != 1 ? grid : video_grid{}, b != 1, action[b], action[b].topRows(0),
                                                text[b], proprio[b]});
      targets.emplace_back(target[b]);
    }
  }
  std::span<const training_sample<double>> batch() const { return samples; }
  training_result step_fk(const training_config& tc) {
    pcg32 draws(seed);
    fk.set_targets(targets);
    return mot_training_step(net, ws, batch(), sampler, sampler, weight, draws, tc, fk);
  }
  training_result step_plain(const training_config& tc) {
    pcg32 draws(seed);
    return mot_training_step(net, ws, batch(), sampler, sampler, weight, draws, tc);
  }
  std::vector<mat> grads() const {
    std::vector<mat> out;
    for (const auto& p : reg) out.push_back(p.grad);
    return out;
  }
  /// A seed under which one teacher-forced sample is noised and the other clean.
  void pick_seed(const training_config& tc) {
    for (std::uint64_t k = 1; k < 500; ++k) {
      seed = k;
      const auto r = step_plain(tc);
      if (r.draws[0].cond_noised != r.draws[2].cond_noised) return;
    }
    ADD_FAILURE() << "no seed";
  }
};

}  // namespace

TEST(TeacherForcingFk, FkTermLeavesDrawsAndFlowLossesAlone) {
  fixture f;
  const auto tc = test::tf::tf_on();
  f.pick_seed(tc);
  f.reg.zero_grad();
  const auto plain = f.step_plain(tc);
  const std::vector<sample_draws> d_plain(plain.draws.begin(), plain.draws.end());
  const auto g_plain = f.grads();
  f.fk.set_lambda(0.0);
  f.reg.zero_grad();
  const auto off = f.step_fk(tc);
  EXPECT_EQ(off.total, plain.total);
  EXPECT_GT(off.fk, 0.0);
  const auto g_off = f.grads();
  for (std::size_t i = 0; i < g_off.size(); ++i)
    EXPECT_TRUE(test::tf::bit_equal(g_off[i], g_plain[i])) << f.reg[i].name;
  f.fk.set_lambda(2.0);
  f.reg.zero_grad();
  const auto on = f.step_fk(tc);
  EXPECT_EQ(on.video, plain.video);
  EXPECT_EQ(on.action, plain.action);
  EXPECT_NEAR(on.total, plain.total + 2.0 * on.fk, 1e-12 * on.total);
  for (std::size_t b = 0; b < 3; ++b) {
    EXPECT_EQ(on.draws[b].access, d_plain[b].access);
    EXPECT_EQ(on.draws[b].cond_noised, d_plain[b].cond_noised);
    EXPECT_EQ(on.draws[b].sigma_cond, d_plain[b].sigma_cond);
  }
}

TEST(TeacherForcingFk, TotalGradientMatchesCentralDifferences) {
  fixture f;
  auto tc = test::tf::tf_on();
  tc.lambda_video = 0.7;
  tc.lambda_action = 1.3;
  f.pick_seed(tc);
  f.fk.set_lambda(40.0);  // large enough that the FK part dominates the action gradient
  f.reg.zero_grad();
  const auto l = f.step_fk(tc);
  ASSERT_GT(f.fk.lambda() * l.fk, 0.1 * tc.lambda_action * l.action) << "the FK term is too small to be tested";
  const auto analytic = f.grads();
  pcg32 pick(8);
  for (std::size_t i = 0; i < f.reg.size(); ++i) {
    auto& p = f.reg[i];
    const auto n = static_cast<std::uint64_t>(p.value.size());
    for (int k = 0; k < 2; ++k) {
      const auto j = static_cast<index_t>(next_u64(pick) % n);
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
