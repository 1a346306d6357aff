// SPDX-License-Identifier: BSD-3-Clause
// Inference modes against hand-written Euler loops over the joint forward: first-frame equals the
// joint forward with the first-frame mask, IDM equals a full joint forward on the denoised video,
// no-video ignores the video inputs, and the rollout keeps frame 0 pinned to the clean latent.
#include <gtest/gtest.h>

#include "wbwam/model/inference.hpp"
#include "tiny_mot.hpp"

using namespace wbwam;
using namespace wbwam::model;

namespace {

matrix<double> rnd(pcg32& g, index_t r, index_t c) {
  matrix<double> m(r, c);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = standard_normal(g);
  return m;
}

struct fixture {
  nn::parameter_registry<double> reg;
  mot<double> net;
  video_grid grid{3, 2, 2};
  index_t ta = 4;
  matrix<double> frame0, text, proprio;
  fixture() : net(reg, test::tiny_mot_config()) {
    pcg32 g(2024);
    for (auto& p : reg) nn::init_normal(p, g, 0.4);  // every gate and head non-zero
    frame0 = rnd(g, 4, 3);
    text = rnd(g, 5, 7);
    proprio = rnd(g, 1, 5);
  }
  inference_inputs<double> inputs() const { return {frame0, grid, text, proprio, ta}; }
  // v̂ of the joint forward.
  void joint(const matrix<double>& video, double tv, const matrix<double>& action, double ta_, action_video_access acc,
             matrix<double>& vv, matrix<double>& va) {
    const mask_matrix m = make_joint_mask(grid, ta, acc);
    typename mot<double>::workspace ws;
    vv.resize(video.rows(), 3);
    va.resize(action.rows(), 4);
    net.forward(ws, mot_inputs<double>{video, grid, tv, action, ta_, text, proprio, &m}, vv, va);
  }
  matrix<double> noise(index_t r, index_t c, std::uint64_t seed) const {
    matrix<double> m(r, c);
    fill_standard_normal<eigen_backend<double>>(eigen_backend<double>::map_chunk(m), seed);
    return m;
  }
};

inference_options opts() {
  inference_options o;
  o.action_steps = 3;
  o.video_steps = 4;
  o.seed = 17;
  return o;
}

}  // namespace

TEST(InferenceModes, FirstFrameEqualsTheJointForwardWithTheFirstFrameMask) {
  fixture f;
  inference_engine<double> eng(f.net);
  inference_result<double> r;
  eng.run(inference_mode::first_frame, f.inputs(), opts(), r);
  // Hand-written Euler over the joint forward; frames ≥ 1 are arbitrary (hidden by the mask).
  pcg32 g(5);
  matrix<double> video(12, 3);
  video.topRows(4) = f.frame0;
  video.bottomRows(8) = rnd(g, 8, 3);
  matrix<double> x = f.noise(4, 4, 17), vv, va;
  const shifted_schedule s(3, 5.0);
  for (std::size_t k = 0; k < 3; ++k) {
    f.joint(video, 0.0, x, 1000 * s.sigma(k), action_video_access::first_frame, vv, va);
    x += (s.sigma(k + 1) - s.sigma(k)) * va;
  }
  EXPECT_LT((r.action - x).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_GT(r.action.cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_EQ(r.video.rows(), 0);
}

TEST(InferenceModes, IdmEqualsAFullJointForwardOnTheDenoisedVideo) {
  fixture f;
  inference_engine<double> eng(f.net);
  inference_result<double> r, rf;
  eng.run(inference_mode::idm, f.inputs(), opts(), r);
  // 1. Video alone, frame 0 clean.
  matrix<double> video(12, 3), vv, va;
  video.topRows(4) = f.frame0;
  video.bottomRows(8) = f.noise(8, 3, 18);
  const matrix<double> dummy = matrix<double>::Constant(4, 4, 3.0);  // any actions: video never sees them
  const shifted_schedule sv(4, 5.0), sa(3, 5.0);
  for (std::size_t k = 0; k < 4; ++k) {
    f.joint(video, 1000 * sv.sigma(k), dummy, 500.0, action_video_access::all, vv, va);
    video.bottomRows(8) += (sv.sigma(k + 1) - sv.sigma(k)) * vv.bottomRows(8);
  }
  ASSERT_EQ(r.video.rows(), 12);
  EXPECT_LT((r.video - video).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_EQ(r.video.topRows(4), f.frame0);
  // 2. Actions against all of it at t = 0.
  matrix<double> x = f.noise(4, 4, 17);
  for (std::size_t k = 0; k < 3; ++k) {
    f.joint(video, 0.0, x, 1000 * sa.sigma(k), action_video_access::all, vv, va);
    x += (sa.sigma(k + 1) - sa.sigma(k)) * va;
  }
  EXPECT_LT((r.action - x).cwiseAbs().maxCoeff(), 1e-10);
  eng.run(inference_mode::first_frame, f.inputs(), opts(), rf);
  EXPECT_GT((r.action - rf.action).cwiseAbs().maxCoeff(), 1e-6);  // the future video matters
}

TEST(InferenceModes, NoVideoIgnoresTheVideoInputs) {
  fixture f;
  inference_engine<double> eng(f.net);
  inference_result<double> r1, r2;
  eng.run(inference_mode::no_video, f.inputs(), opts(), r1);
  pcg32 g(8);
  const matrix<double> other = rnd(g, 9, 3);
  eng.run(inference_mode::no_video, {other, video_grid{1, 3, 3}, f.text, f.proprio, 4}, opts(), r2);
  EXPECT_EQ(r1.action, r2.action);
  // And it equals the joint forward with action_video_access::none.
  matrix<double> video(12, 3), vv, va, x = f.noise(4, 4, 17);
  video.setOnes();
  const shifted_schedule s(3, 5.0);
  for (std::size_t k = 0; k < 3; ++k) {
    f.joint(video, 0.0, x, 1000 * s.sigma(k), action_video_access::none, vv, va);
    x += (s.sigma(k + 1) - s.sigma(k)) * va;
  }
  EXPECT_LT((r1.action - x).cwiseAbs().maxCoeff(), 1e-10);
  // Changing the text does change it.
  matrix<double> text2 = f.text;
  text2(0, 0) += 1.0;
  eng.run(inference_mode::no_video, {f.frame0, f.grid, text2, f.proprio, 4}, opts(), r2);
  EXPECT_GT((r1.action - r2.action).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(InferenceModes, VideoRolloutIsLockStepWithFrameZeroRepinned) {
  fixture f;
  inference_engine<double> eng(f.net);
  inference_result<double> r;
  eng.run(inference_mode::video_rollout, f.inputs(), opts(), r);
  matrix<double> video(12, 3), vv, va, x = f.noise(4, 4, 17);
  video.topRows(4) = f.frame0;
  video.bottomRows(8) = f.noise(8, 3, 18);
  const shifted_schedule s(3, 5.0);
  for (std::size_t k = 0; k < 3; ++k) {
    f.joint(video, 1000 * s.sigma(k), x, 1000 * s.sigma(k), action_video_access::all, vv, va);
    video += (s.sigma(k + 1) - s.sigma(k)) * vv;
    x += (s.sigma(k + 1) - s.sigma(k)) * va;
    video.topRows(4) = f.frame0;
  }
  EXPECT_LT((r.video - video).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((r.action - x).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_EQ(r.video.topRows(4), f.frame0);
}

TEST(InferenceModes, BadInputsNameExpectedAndGot) {
  fixture f;
  inference_engine<double> eng(f.net);
  inference_result<double> r;
  const matrix<double> bad(3, 3);
  EXPECT_THROW(eng.run(inference_mode::first_frame, {bad, f.grid, f.text, f.proprio, 4}, opts(), r), wbwam::error);
  EXPECT_THROW(eng.run(inference_mode::idm, {f.frame0, f.grid, f.text, f.proprio, 0}, opts(), r), wbwam::error);
}

TEST(InferenceModes, ActionMaskKeepsMaskedDimsExactlyZeroInEveryMode) {
  fixture f;
  inference_engine<double> eng(f.net);
  matrix<double> m = matrix<double>::Ones(4, 4);
  m.col(3).setZero();  // a padding dim
  m(2, 1) = 0;         // and one invalid step of a valid dim
  inference_inputs<double> in = f.inputs();
  in.action_mask = &m;
  for (const auto mode :
       {inference_mode::first_frame, inference_mode::idm, inference_mode::no_video, inference_mode::video_rollout}) {
    inference_result<double> r, unmasked;
    eng.run(mode, in, opts(), r);
    eng.run(mode, f.inputs(), opts(), unmasked);
    EXPECT_EQ(r.action.col(3), matrix<double>::Zero(4, 1)) << int(mode);
    EXPECT_EQ(r.action(2, 1), 0.0) << int(mode);
    EXPECT_GT((r.action - unmasked.action).cwiseAbs().maxCoeff(), 1e-6) << int(mode);  // masked dims feed back
  }
  // first_frame against a hand-written masked Euler loop: x ⊙= m on entry and after every step.
  inference_result<double> r;
  eng.run(inference_mode::first_frame, in, opts(), r);
  pcg32 g(5);
  matrix<double> video(12, 3), vv, va;
  video.topRows(4) = f.frame0;
  video.bottomRows(8) = rnd(g, 8, 3);
  matrix<double> x = f.noise(4, 4, 17).cwiseProduct(m);
  const shifted_schedule s(3, 5.0);
  for (std::size_t k = 0; k < 3; ++k) {
    f.joint(video, 0.0, x, 1000 * s.sigma(k), action_video_access::first_frame, vv, va);
    x = (x + (s.sigma(k + 1) - s.sigma(k)) * va).cwiseProduct(m);
  }
  EXPECT_LT((r.action - x).cwiseAbs().maxCoeff(), 1e-10);
  // A mask of the wrong shape, or not 0/1, is an error.
  const matrix<double> wrong = matrix<double>::Ones(4, 3);
  in.action_mask = &wrong;
  EXPECT_THROW(eng.run(inference_mode::first_frame, in, opts(), r), wbwam::error);
  matrix<double> half = m;
  half(0, 0) = 0.5;
  in.action_mask = &half;
  EXPECT_THROW(eng.run(inference_mode::no_video, in, opts(), r), wbwam::error);
}
