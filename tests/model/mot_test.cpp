// SPDX-License-Identifier: BSD-3-Clause
// The Mixture-of-Transformers: backward against central differences, mask semantics, and the
// cached action-only fast path against the joint forward.
#include "wbwam/model/mot.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "../nn/gradcheck.hpp"
#include "tiny_mot.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::mat;

namespace {

template <class Scalar>
matrix<Scalar> rnd(pcg32& g, index_t r, index_t c, double s = 1.0) {
  return test::random_matrix(g, r, c, s).cast<Scalar>();
}

template <class Scalar>
struct sample {
  video_grid grid;
  index_t ta;
  matrix<Scalar> video, action, text, proprio;
  mask_matrix mask;
  sample(const mot_config& c, pcg32& g, video_grid gr, index_t t, index_t l, action_video_access access)
      : grid(gr), ta(t) {
    video = rnd<Scalar>(g, gr.tokens(), c.latent_channels);
    action = rnd<Scalar>(g, t, c.action_channels);
    text = rnd<Scalar>(g, l, c.text_dim);
    proprio = rnd<Scalar>(g, 1, c.proprio_dim);
    mask = make_joint_mask(gr, t, access);
  }
  mot_inputs<Scalar> inputs(double tv = 700.0, double tact = 450.0) const {
    return mot_inputs<Scalar>{video, grid, tv, action, tact, text, proprio, &mask};
  }
};

template <class Scalar>
void randomize(nn::parameter_registry<Scalar>& reg, pcg32& g, double s) {
  for (auto& p : reg) p.value += rnd<Scalar>(g, p.value.rows(), p.value.cols(), s);
}

}  // namespace

TEST(JointMask, Structure) {
  const video_grid g{3, 1, 2};  // 6 video tokens, frame 0 = tokens 0, 1
  const auto m = make_joint_mask(g, 2, action_video_access::first_frame);
  ASSERT_EQ(m.rows(), 8);
  EXPECT_TRUE(m(0, 1));
  EXPECT_FALSE(m(0, 2));  // frame 0 does not see frame 1
  EXPECT_TRUE(m(4, 0));   // frame 2 sees frame 0
  EXPECT_TRUE(m(2, 5));   // frame 1 sees frame 2 (all video except frame-0 rows)
  EXPECT_FALSE(m(3, 6));  // video never sees actions
  EXPECT_TRUE(m(6, 1));   // action sees frame 0
  EXPECT_FALSE(m(6, 2));  // ... but not frame 1
  EXPECT_TRUE(m(7, 6));
  const auto all = make_joint_mask(g, 2, action_video_access::all);
  EXPECT_TRUE(all(6, 5));
  const auto none = make_joint_mask(g, 2, action_video_access::none);
  EXPECT_FALSE(none.bottomLeftCorner(2, 6).any());
  EXPECT_TRUE(none.bottomRightCorner(2, 2).all());
  pcg32 rng(1);
  int n_all = 0;
  for (int i = 0; i < 2000; ++i) n_all += sample_action_video_access(rng, true) == action_video_access::all;
  EXPECT_NEAR(n_all / 2000.0, 0.5, 0.05);
  EXPECT_EQ(sample_action_video_access(rng, false), action_video_access::none);
}

TEST(Mot, ParameterNames) {
  nn::parameter_registry<double> reg;
  const auto cfg = test::tiny_mot_config();
  mot<double> net(reg, cfg);
  for (const char* n : {"video.patch_embedding.weight", "video.text_embedding.2.bias", "video.time_embedding.0.weight",
                        "video.time_projection.1.weight", "video.blocks.1.self_attn.norm_q.weight",
                        "video.blocks.0.cross_attn.k.weight", "video.head.modulation", "video.head.head.weight",
                        "action.action_embedding.weight", "action.blocks.1.ffn.0.weight", "action.head.weight",
                        "action.time_projection.1.bias", "proprio_embedding.weight"})
    EXPECT_TRUE(reg.contains(n)) << n;
  // q/k/v of both experts project to the same inner width (one joint attention).
  EXPECT_EQ(reg.get("action.blocks.0.self_attn.q.weight").shape, (std::vector<index_t>{12, 6}));
  EXPECT_EQ(reg.get("video.blocks.0.self_attn.q.weight").shape, (std::vector<index_t>{12, 8}));
}

TEST(Mot, BackwardMatchesCentralDifferences) {
  nn::parameter_registry<double> reg;
  const auto cfg = test::tiny_mot_config();
  mot<double> net(reg, cfg);
  pcg32 g(80);
  net.init_default(g);
  randomize(reg, g, 0.3);  // leave the zero inits so that every path carries gradient
  const sample<double> s(cfg, g, video_grid{2, 2, 2}, 3, 2, action_video_access::all);
  const mat wv = test::random_matrix(g, 8, cfg.latent_channels), wa = test::random_matrix(g, 3, cfg.action_channels);
  typename mot<double>::workspace ws;
  mat yv(8, cfg.latent_channels), ya(3, cfg.action_channels);
  const auto in = s.inputs();
  auto loss = [&] {
    net.forward(ws, in, yv, ya);
    return test::probe(yv, wv) + test::probe(ya, wa);
  };
  reg.zero_grad();
  loss();
  net.backward(ws, wv, wa);
  test::expect_param_grads(reg, loss, 1e-6);
}

TEST(Mot, MaskedTokensDoNotInfluenceWhatTheyAreHiddenFrom) {
  nn::parameter_registry<double> reg;
  const auto cfg = test::tiny_mot_config();
  mot<double> net(reg, cfg);
  pcg32 g(81);
  net.init_default(g);
  randomize(reg, g, 0.3);
  const video_grid grid{3, 2, 2};
  const index_t sv = grid.tokens(), f0 = 4, ta = 3;
  typename mot<double>::workspace ws;
  mat yv(sv, cfg.latent_channels), ya(ta, cfg.action_channels), yv2 = yv, ya2 = ya;
  for (auto access : {action_video_access::first_frame, action_video_access::none, action_video_access::all}) {
    sample<double> s(cfg, g, grid, ta, 2, access);
    net.forward(ws, s.inputs(), yv, ya);
    // Perturb the future frames (≥ 1).
    s.video.bottomRows(sv - f0) += test::random_matrix(g, sv - f0, cfg.latent_channels, 3.0);
    net.forward(ws, s.inputs(), yv2, ya2);
    EXPECT_EQ((yv.topRows(f0) - yv2.topRows(f0)).cwiseAbs().maxCoeff(), 0.0);  // first-frame causal
    if (access == action_video_access::all)
      EXPECT_GT((ya - ya2).cwiseAbs().maxCoeff(), 1e-6);
    else
      EXPECT_EQ((ya - ya2).cwiseAbs().maxCoeff(), 0.0);
    // Perturbing frame 0 reaches the actions only if they may see it.
    s.video.topRows(f0) += test::random_matrix(g, f0, cfg.latent_channels, 3.0);
    net.forward(ws, s.inputs(), yv, ya);
    if (access == action_video_access::none)
      EXPECT_EQ((ya - ya2).cwiseAbs().maxCoeff(), 0.0);
    else
      EXPECT_GT((ya - ya2).cwiseAbs().maxCoeff(), 1e-6);
    // The actions never reach the video.
    s.action += test::random_matrix(g, ta, cfg.action_channels, 3.0);
    net.forward(ws, s.inputs(), yv2, ya2);
    EXPECT_EQ((yv - yv2).cwiseAbs().maxCoeff(), 0.0);
  }
}

template <class Scalar>
double fast_path_error(std::uint64_t seed, const mot_config& cfg, video_grid grid, index_t ta) {
  nn::parameter_registry<Scalar> reg;
  mot<Scalar> net(reg, cfg);
  pcg32 g(seed);
  net.init_default(g);
  randomize(reg, g, 0.2);
  const sample<Scalar> s(cfg, g, grid, ta, 5, action_video_access::first_frame);
  typename mot<Scalar>::workspace ws, wp, wa;
  matrix<Scalar> yv(grid.tokens(), cfg.latent_channels), ya(ta, cfg.action_channels), yfast(ta, cfg.action_channels);
  action_cache<Scalar> cache;
  net.prefill(wp, cache, s.video.topRows(grid.tokens_per_frame()), grid.height, grid.width, s.text, s.proprio);
  double worst = 0;
  for (double t_action : {999.0, 600.0, 20.0}) {
    net.forward(ws, s.inputs(850.0, t_action), yv, ya);
    net.action_step(wa, cache, s.action, t_action, nullptr, yfast);
    worst = std::max(worst, static_cast<double>((ya - yfast).cwiseAbs().maxCoeff() / ya.cwiseAbs().maxCoeff()));
  }
  return worst;
}

TEST(Mot, CachedFastPathEqualsJointForward) {
  EXPECT_LT(fast_path_error<double>(82, test::tiny_mot_config(), video_grid{3, 2, 2}, 4), 1e-12);
  mot_config c;  // a narrower miniature in float
  c.video_dim = 64;
  c.video_ffn = 128;
  c.action_dim = 32;
  c.action_ffn = 64;
  c.heads = 2;
  c.head_dim = 16;
  c.layers = 3;
  c.latent_channels = 12;
  c.action_channels = 10;
  c.proprio_dim = 10;
  c.text_dim = 24;
  c.freq_dim = 32;
  EXPECT_LT(fast_path_error<float>(83, c, video_grid{3, 3, 3}, 8), 1e-5);
}

TEST(Mot, NoVideoModeIgnoresTheVideo) {
  nn::parameter_registry<double> reg;
  const auto cfg = test::tiny_mot_config();
  mot<double> net(reg, cfg);
  pcg32 g(85);
  net.init_default(g);
  randomize(reg, g, 0.3);
  sample<double> s(cfg, g, video_grid{2, 2, 2}, 3, 2, action_video_access::none);
  typename mot<double>::workspace ws, wc, wa;
  mat yv(8, cfg.latent_channels), ya(3, cfg.action_channels), yfast(3, cfg.action_channels);
  action_cache<double> cache;
  net.prefill_no_video(wc, cache, s.text, s.proprio);
  EXPECT_EQ(cache.layers[0].length(), 0);
  for (int trial = 0; trial < 2; ++trial) {
    net.forward(ws, s.inputs(640.0, 310.0), yv, ya);
    net.action_step(wa, cache, s.action, 310.0, nullptr, yfast);
    EXPECT_LT((ya - yfast).cwiseAbs().maxCoeff(), 1e-12 * ya.cwiseAbs().maxCoeff());
    s.video = test::random_matrix(g, 8, cfg.latent_channels, 4.0);  // a different video: same actions
  }
}

TEST(Mot, RejectsBadInputs) {
  nn::parameter_registry<double> reg;
  const auto cfg = test::tiny_mot_config();
  mot<double> net(reg, cfg);
  pcg32 g(84);
  net.init_default(g);
  sample<double> s(cfg, g, video_grid{2, 2, 2}, 3, 2, action_video_access::all);
  typename mot<double>::workspace ws;
  mat yv(8, cfg.latent_channels), ya(3, cfg.action_channels);
  EXPECT_NO_THROW(net.forward(ws, s.inputs(), yv, ya));
  auto bad_grid = s.inputs();
  bad_grid.grid = video_grid{3, 2, 2};
  EXPECT_THROW(net.forward(ws, bad_grid, yv, ya), wbwam::error);
  const mask_matrix small = make_joint_mask(s.grid, 2, action_video_access::all);
  auto bad_mask = s.inputs();
  bad_mask.mask = &small;
  EXPECT_THROW(net.forward(ws, bad_mask, yv, ya), wbwam::error);
  s.action(1, 2) = std::nan("");
  EXPECT_THROW(net.forward(ws, s.inputs(), yv, ya), wbwam::error);
  action_cache<double> empty;
  EXPECT_THROW(net.action_step(ws, empty, s.action, 10.0, nullptr, ya), wbwam::error);
}
