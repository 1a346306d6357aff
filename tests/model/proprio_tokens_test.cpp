// SPDX-License-Identifier: BSD-3-Clause
// mot_config::proprio_to_actions (the proprio embedding added to every action token besides the
// reference's context token): off, the model is the reference's (same parameters, the config JSON
// without the key); on, the backward matches central differences (with and without video), the
// cached fast path equals the joint forward, the proprio reaches the actions through the new path
// alone, and the option is stored in and checked against a checkpoint's config.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "../nn/gradcheck.hpp"
#include "error_of.hpp"
#include "tiny_mot.hpp"
#include "wbwam/model/checkpoint.hpp"
#include "wbwam/model/mot.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::mat;

namespace {

mot_config on_config() {
  mot_config c = test::tiny_mot_config();
  c.proprio_to_actions = true;
  return c;
}

void randomize(nn::parameter_registry<double>& reg, pcg32& g, double s) {
  for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), s);
}

TEST(ProprioTokens, OffIsTheReferenceModel) {
  nn::parameter_registry<double> off_reg, on_reg;
  const mot<double> off(off_reg, test::tiny_mot_config());
  const mot<double> on(on_reg, on_config());
  ASSERT_EQ(on_reg.size(), off_reg.size() + 2);  // weight and bias of action.proprio_embedding
  for (std::size_t i = 0; i < off_reg.size(); ++i) EXPECT_EQ(off_reg[i].name, on_reg[i].name);
  EXPECT_EQ(on_reg.get("action.proprio_embedding.weight").shape,
            (std::vector<index_t>{on_config().action_dim, on_config().proprio_dim}));
  EXPECT_EQ(mot_config_to_json(test::tiny_mot_config()).find("proprio_to_actions"), std::string::npos);
  // The default init stream is unchanged: the shared parameters get the same values.
  pcg32 g1(5), g2(5);
  off.init_default(g1);
  on.init_default(g2);
  for (std::size_t i = 0; i < off_reg.size(); ++i) EXPECT_EQ(off_reg[i].value, on_reg[i].value) << off_reg[i].name;
  EXPECT_EQ(on.action_parameters().size(), off.action_parameters().size() + 2);
}

TEST(ProprioTokens, StoredInTheConfigAndChecked) {
  const mot_config c = on_config();
  const mot_config back = mot_config_from_json(mot_config_to_json(c));
  EXPECT_TRUE(back.proprio_to_actions);
  EXPECT_FALSE(mot_config_from_json(mot_config_to_json(test::tiny_mot_config())).proprio_to_actions);
  EXPECT_EQ(test::error_of([&] { check_config_matches(test::tiny_mot_config(), c); }),
            "wbwam: checkpoint: model config mismatch in 'proprio_to_actions': the model expects false, the file has "
            "true");
  const std::string good = mot_config_to_json(c);
  const std::size_t at = good.find("true");
  std::string bad;  // by append (GCC 12's false -Wrestrict on string::replace / operator+)
  bad.append(good, 0, at);
  bad.append("1");
  bad.append(good, at + 4, std::string::npos);
  EXPECT_NE(test::error_of([&] { (void)mot_config_from_json(bad); }).find("'proprio_to_actions': expected true or false"),
            std::string::npos);
}

TEST(ProprioTokens, BackwardMatchesCentralDifferences) {
  for (const bool video : {true, false}) {
    nn::parameter_registry<double> reg;
    const mot_config cfg = on_config();
    mot<double> net(reg, cfg);
    pcg32 g(90);
    net.init_default(g);
    randomize(reg, g, 0.3);
    const video_grid grid = video ? video_grid{2, 2, 2} : video_grid{};
    const index_t sv = grid.tokens(), ta = 3;
    const mat x = test::random_matrix(g, sv, cfg.latent_channels), a = test::random_matrix(g, ta, cfg.action_channels);
    const mat text = test::random_matrix(g, 2, cfg.text_dim), proprio = test::random_matrix(g, 1, cfg.proprio_dim);
    const mask_matrix mask = make_joint_mask(grid, ta, action_video_access::all);
    const mat wv = test::random_matrix(g, sv, cfg.latent_channels), wa = test::random_matrix(g, ta, cfg.action_channels);
    typename mot<double>::workspace ws;
    mat yv(sv, cfg.latent_channels), ya(ta, cfg.action_channels);
    const mot_inputs<double> in{x, grid, 700.0, a, 450.0, text, proprio, &mask};
    auto loss = [&] {
      net.forward(ws, in, yv, ya);
      return (sv > 0 ? test::probe(yv, wv) : 0.0) + test::probe(ya, wa);
    };
    reg.zero_grad();
    loss();
    net.backward(ws, wv, wa);
    EXPECT_GT(reg.get("action.proprio_embedding.weight").grad.cwiseAbs().maxCoeff(), 0.0);
    if (video) {
      test::expect_param_grads(reg, loss, 1e-6);
    } else {
      const mat analytic = reg.get("action.proprio_embedding.weight").grad;
      const mat numeric = test::numeric_gradient(reg.get("action.proprio_embedding.weight").value, loss);
      test::expect_grad_near(analytic, numeric, 1e-6, "action.proprio_embedding.weight (no video)");
    }
  }
}

TEST(ProprioTokens, CachedPathEqualsTheJointForwardAndTheProprioReachesTheTokens) {
  nn::parameter_registry<double> reg;
  const mot_config cfg = on_config();
  mot<double> net(reg, cfg);
  pcg32 g(91);
  net.init_default(g);
  randomize(reg, g, 0.3);
  const index_t ta = 3;
  const mat a = test::random_matrix(g, ta, cfg.action_channels), text = test::random_matrix(g, 2, cfg.text_dim);
  mat proprio = test::random_matrix(g, 1, cfg.proprio_dim);
  typename mot<double>::workspace ws, wc, wa;
  mat yv(0, cfg.latent_channels), ya(ta, cfg.action_channels), yfast(ta, cfg.action_channels);
  const mat none(0, cfg.latent_channels);
  const mask_matrix mask = make_joint_mask(video_grid{}, ta, action_video_access::none);
  action_cache<double> cache;
  net.prefill_no_video(wc, cache, text, proprio);
  net.forward(ws, mot_inputs<double>{none, video_grid{}, 0.0, a, 310.0, text, proprio, &mask}, yv, ya);
  net.action_step(wa, cache, a, 310.0, nullptr, yfast);
  EXPECT_LT((ya - yfast).cwiseAbs().maxCoeff(), 1e-12 * ya.cwiseAbs().maxCoeff());
  // First-frame prefill: the cached steps against the joint forward with first-frame access.
  const video_grid grid{2, 2, 2};
  const mat x = test::random_matrix(g, grid.tokens(), cfg.latent_channels);
  const mask_matrix ff = make_joint_mask(grid, ta, action_video_access::first_frame);
  mat yv2(grid.tokens(), cfg.latent_channels);
  net.forward(ws, mot_inputs<double>{x, grid, 700.0, a, 310.0, text, proprio, &ff}, yv2, ya);
  net.prefill(wc, cache, x.topRows(grid.tokens_per_frame()), grid.height, grid.width, text, proprio);
  net.action_step(wa, cache, a, 310.0, nullptr, yfast);
  EXPECT_LT((ya - yfast).cwiseAbs().maxCoeff(), 1e-10 * ya.cwiseAbs().maxCoeff());
  // With the context token's proprio weights zeroed, the proprio still moves the actions (the new path).
  reg.get("proprio_embedding.weight").value.setZero();
  reg.get("proprio_embedding.bias").value.setZero();
  net.forward(ws, mot_inputs<double>{none, video_grid{}, 0.0, a, 310.0, text, proprio, &mask}, yv, ya);
  const mat before = ya;
  proprio.array() += 0.5;
  net.forward(ws, mot_inputs<double>{none, video_grid{}, 0.0, a, 310.0, text, proprio, &mask}, yv, ya);
  EXPECT_GT((ya - before).cwiseAbs().maxCoeff(), 1e-6);
  // ... and the cache must have been filled: a hand-made cache without proprio tokens is refused.
  action_cache<double> empty = cache;
  empty.proprio_tokens.resize(0, 0);
  EXPECT_NE(test::error_of([&] { net.action_step(wa, empty, a, 310.0, nullptr, yfast); }).find("proprio tokens"),
            std::string::npos);
}

}  // namespace
