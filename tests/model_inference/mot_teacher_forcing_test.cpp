// SPDX-License-Identifier: BSD-3-Clause
// Teacher-forced MoT forward: the mask's block structure, perturbing the noisy branch changes no
// action output, each branch equals the plain MoT on its own latents, and the backward matches
// central differences.
#include <gtest/gtest.h>

#include "../nn/gradcheck.hpp"
#include "wbwam/model/mot.hpp"
#include "tiny_mot.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::mat;

namespace {

struct fixture {
  nn::parameter_registry<double> reg;
  mot_config cfg = test::tiny_mot_config();
  mot<double> net;
  video_grid grid{3, 2, 2};
  index_t sv = 12, ta = 3;
  mat noisy, cond, action, text, proprio;
  fixture() : net(reg, test::tiny_mot_config()) {
    pcg32 g(90);
    net.init_default(g);
    for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3);
    noisy = test::random_matrix(g, sv, 3);
    cond = test::random_matrix(g, sv, 3);
    cond.topRows(4) = noisy.topRows(4);  // the same clean frame 0
    action = test::random_matrix(g, ta, 4);
    text = test::random_matrix(g, 2, 7);
    proprio = test::random_matrix(g, 1, 5);
  }
  void tf(const mask_matrix& m, double t_cond, mat& yv, mat& ya, typename mot<double>::workspace& ws) {
    yv.resize(2 * sv, 3);
    ya.resize(ta, 4);
    net.forward_teacher_forced(ws, mot_inputs<double>{noisy, grid, 700.0, action, 450.0, text, proprio, &m}, cond,
                               t_cond, yv, ya);
  }
  void plain(const mat& video, double tv, action_video_access acc, mat& yv, mat& ya) {
    const auto m = make_joint_mask(grid, ta, acc);
    typename mot<double>::workspace ws;
    yv.resize(sv, 3);
    ya.resize(ta, 4);
    net.forward(ws, mot_inputs<double>{video, grid, tv, action, 450.0, text, proprio, &m}, yv, ya);
  }
};

}  // namespace

TEST(TeacherForcingMask, Structure) {
  const video_grid g{2, 1, 2};  // 4 tokens per branch, frame 0 = 2 tokens
  const auto m = make_teacher_forcing_mask(g, 2, action_video_access::first_frame);
  ASSERT_EQ(m.rows(), 10);
  // Noisy branch [0, 4): first-frame causal within itself, never the conditioning branch.
  EXPECT_TRUE(m(0, 1));
  EXPECT_FALSE(m(0, 2));
  EXPECT_TRUE(m(2, 0));
  EXPECT_TRUE(m(3, 2));
  EXPECT_FALSE(m(2, 4));
  EXPECT_FALSE(m(2, 8));
  // Conditioning branch [4, 8): the same, never the noisy branch or the actions.
  EXPECT_TRUE(m(4, 5));
  EXPECT_FALSE(m(4, 6));
  EXPECT_TRUE(m(7, 4));
  EXPECT_FALSE(m(6, 0));
  EXPECT_FALSE(m(6, 9));
  // Actions [8, 10): actions + conditioning frame 0 only; never the noisy branch.
  EXPECT_TRUE(m(8, 9));
  EXPECT_TRUE(m(8, 4));
  EXPECT_TRUE(m(9, 5));
  EXPECT_FALSE(m(8, 6));
  for (int c = 0; c < 4; ++c) EXPECT_FALSE(m(8, c));
  const auto all = make_teacher_forcing_mask(g, 2, action_video_access::all);
  EXPECT_EQ(all.block(8, 4, 2, 4).count(), 8);
  EXPECT_EQ(all.block(8, 0, 2, 4).count(), 0);
  const auto none = make_teacher_forcing_mask(g, 2, action_video_access::none);
  EXPECT_EQ(none.block(8, 0, 2, 8).count(), 0);
  // Total counts: per branch 2·2 + 2·4 = 12, actions 4 + 2·{2, 4, 0}.
  EXPECT_EQ(m.count(), 12 + 12 + 4 + 4);
  EXPECT_EQ(all.count(), 12 + 12 + 4 + 8);
}

TEST(TeacherForcing, PerturbingTheNoisyBranchChangesNoActionOutput) {
  fixture f;
  typename mot<double>::workspace ws;
  for (auto acc : {action_video_access::all, action_video_access::first_frame, action_video_access::none}) {
    const auto m = make_teacher_forcing_mask(f.grid, f.ta, acc);
    mat yv, ya, yv2, ya2;
    f.tf(m, 300.0, yv, ya, ws);
    pcg32 g(5);
    const mat saved = f.noisy;
    f.noisy += test::random_matrix(g, f.sv, 3, 3.0);  // every noisy token, frame 0 included
    f.tf(m, 300.0, yv2, ya2, ws);
    EXPECT_EQ((ya - ya2).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((yv.bottomRows(f.sv) - yv2.bottomRows(f.sv)).cwiseAbs().maxCoeff(), 0.0);  // nor the cond branch
    EXPECT_GT((yv.topRows(f.sv) - yv2.topRows(f.sv)).cwiseAbs().maxCoeff(), 1e-6);
    f.noisy = saved;
    // The conditioning branch's future frames reach the actions only under `all`.
    f.cond.bottomRows(8) += test::random_matrix(g, 8, 3, 3.0);
    f.tf(m, 300.0, yv2, ya2, ws);
    if (acc == action_video_access::all)
      EXPECT_GT((ya - ya2).cwiseAbs().maxCoeff(), 1e-6);
    else
      EXPECT_EQ((ya - ya2).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((yv.topRows(f.sv) - yv2.topRows(f.sv)).cwiseAbs().maxCoeff(), 0.0);  // branches are separate
  }
}

TEST(TeacherForcing, EachBranchEqualsThePlainMotOnItsOwnLatents) {
  fixture f;
  typename mot<double>::workspace ws;
  for (double t_cond : {0.0, 300.0}) {
    const auto m = make_teacher_forcing_mask(f.grid, f.ta, action_video_access::all);
    mat yv, ya, pv, pa, cv, ca;
    f.tf(m, t_cond, yv, ya, ws);
    f.plain(f.noisy, 700.0, action_video_access::none, pv, pa);  // the noisy branch at t_video
    f.plain(f.cond, t_cond, action_video_access::all, cv, ca);   // the conditioning branch at t_cond
    EXPECT_LT((yv.topRows(f.sv) - pv).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((yv.bottomRows(f.sv) - cv).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((ya - ca).cwiseAbs().maxCoeff(), 1e-12);  // actions act on the conditioning video
  }
  // The plain forward still works on the same workspace afterwards (RoPE table rebuilt).
  mat pv, pa, yv(f.sv, 3), ya(f.ta, 4);
  f.plain(f.noisy, 700.0, action_video_access::first_frame, pv, pa);
  const auto m = make_joint_mask(f.grid, f.ta, action_video_access::first_frame);
  f.net.forward(ws, mot_inputs<double>{f.noisy, f.grid, 700.0, f.action, 450.0, f.text, f.proprio, &m}, yv, ya);
  EXPECT_LT((yv - pv).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((ya - pa).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(TeacherForcing, BackwardMatchesCentralDifferences) {
  fixture f;
  f.grid = video_grid{2, 2, 2};
  f.sv = 8;
  pcg32 g(91);
  f.noisy = test::random_matrix(g, 8, 3);
  f.cond = test::random_matrix(g, 8, 3);
  f.cond.topRows(4) = f.noisy.topRows(4);
  const auto m = make_teacher_forcing_mask(f.grid, f.ta, action_video_access::all);
  mat wv = test::random_matrix(g, 16, 3);
  wv.bottomRows(8).setZero();  // the reference loss reads only the noisy rows
  const mat wa = test::random_matrix(g, f.ta, 4);
  typename mot<double>::workspace ws;
  mat yv, ya;
  auto loss = [&] {
    f.tf(m, 250.0, yv, ya, ws);
    return test::probe(yv, wv) + test::probe(ya, wa);
  };
  f.reg.zero_grad();
  loss();
  f.net.backward(ws, wv, wa);
  test::expect_param_grads(f.reg, loss, 1e-6);
  EXPECT_THROW(f.net.forward_teacher_forced(
                   ws, mot_inputs<double>{f.noisy, f.grid, 700.0, f.action, 450.0, f.text, f.proprio, &m},
                   f.cond.topRows(4), 0.0, yv, ya),
               wbwam::error);
}
