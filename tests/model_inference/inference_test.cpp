// SPDX-License-Identifier: BSD-3-Clause
// Inference modes against hand-written Euler loops over the joint forward: first-frame equals the
// joint forward with the first-frame mask, IDM equals a full joint forward on the denoised video,
// no-video ignores the video inputs, and the rollout keeps frame 0 pinned to the clean latent.
// The default engine against a copy of the engine as it was before the solver became a parameter
// (bit for bit); a non-default solver and schedule against hand-written Heun / RK4 loops; the IDM
// action phase (one whole-video prefill + cached steps) against the per-step joint forward in float
// and double; the packed cached K/V of action_step against the unpacked path.
#include <gtest/gtest.h>

#include "wbwam/model/inference.hpp"
#include "tiny_mot.hpp"

using namespace wbwam;
using namespace wbwam::model;

namespace {

template <class Scalar = double>
matrix<Scalar> rnd(pcg32& g, index_t r, index_t c) {
  matrix<Scalar> m(r, c);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<Scalar>(standard_normal(g));
  return m;
}

template <class Scalar = double>
struct fixture_t {
  nn::parameter_registry<Scalar> reg;
  mot<Scalar> net;
  video_grid grid{3, 2, 2};
  index_t ta = 4;
  matrix<Scalar> frame0, text, proprio;
  explicit fixture_t(mot_config cfg = test::tiny_mot_config()) : net(reg, cfg) {
    pcg32 g(2024);
    for (auto& p : reg) nn::init_normal(p, g, 0.4);  // every gate and head non-zero
    frame0 = rnd<Scalar>(g, grid.tokens_per_frame(), cfg.latent_channels);
    text = rnd<Scalar>(g, 5, cfg.text_dim);
    proprio = rnd<Scalar>(g, 1, cfg.proprio_dim);
  }
  inference_inputs<Scalar> inputs() const { return {frame0, grid, text, proprio, ta}; }
  // v̂ of the joint forward.
  void joint(const matrix<Scalar>& video, double tv, const matrix<Scalar>& action, double ta_, action_video_access acc,
             matrix<Scalar>& vv, matrix<Scalar>& va) {
    const mask_matrix m = make_joint_mask(grid, ta, acc);
    typename mot<Scalar>::workspace ws;
    vv.resize(video.rows(), net.config().latent_channels);
    va.resize(action.rows(), net.config().action_channels);
    net.forward(ws, mot_inputs<Scalar>{video, grid, tv, action, ta_, text, proprio, &m}, vv, va);
  }
  matrix<Scalar> noise(index_t r, index_t c, std::uint64_t seed) const {
    matrix<Scalar> m(r, c);
    fill_standard_normal<eigen_backend<Scalar>>(eigen_backend<Scalar>::map_chunk(m), seed);
    return m;
  }
};
using fixture = fixture_t<double>;

inference_options opts() {
  inference_options o;
  o.action_steps = 3;
  o.video_steps = 4;
  o.seed = 17;
  return o;
}

// The engine as it was before the solver and schedules became parameters (commit 798f6fd), with
// its ODE workspaces made per call; the IDM action phase is the joint forward at every step.
template <class Scalar>
void legacy_run(const mot<Scalar>& net, inference_mode mode, const inference_inputs<Scalar>& in,
                const inference_options& opt, inference_result<Scalar>& out) {
  using backend = eigen_backend<Scalar>;
  const auto& c = net.config();
  const index_t ta = in.action_tokens;
  typename mot<Scalar>::workspace ws_video, ws_action, ws_joint;
  action_cache<Scalar> cache;
  mask_matrix mask;
  out.action.resize(ta, c.action_channels);
  auto xa = backend::map_chunk(out.action);
  fill_standard_normal<backend>(xa, opt.seed);
  const shifted_schedule sched_a(opt.action_steps, opt.action_shift);
  ode_workspace<backend> wa(xa.shape);
  const auto cached = [&](typename backend::const_view x, double sigma, typename backend::view v) {
    net.action_step(ws_action, cache, x.as_matrix(), model_timestep(sigma), nullptr, v.as_matrix());
  };
  if (mode == inference_mode::no_video) {
    net.prefill_no_video(ws_video, cache, in.text, in.proprio);
    integrate(cached, sched_a, euler{}, wa, xa);
    return;
  }
  if (mode == inference_mode::first_frame) {
    net.prefill(ws_video, cache, in.frame0, in.grid.height, in.grid.width, in.text, in.proprio);
    integrate(cached, sched_a, euler{}, wa, xa);
    return;
  }
  const index_t sv = in.grid.tokens(), f0 = in.grid.tokens_per_frame();
  out.video.resize(sv, c.latent_channels);
  out.video.topRows(f0) = in.frame0;
  auto xv_rest = backend::map(out.video.data() + f0 * c.latent_channels, shape3{1, sv - f0, c.latent_channels});
  if (sv > f0) fill_standard_normal<backend>(xv_rest, opt.seed + 1);
  auto xv = backend::map_chunk(out.video);
  ode_workspace<backend> wv(xv.shape);
  matrix<Scalar> scratch_a = matrix<Scalar>::Zero(ta, c.action_channels), scratch_a_out(ta, c.action_channels),
                 scratch_v(sv, c.latent_channels);
  if (mode == inference_mode::idm) {
    make_joint_mask(mask, in.grid, ta, action_video_access::none);
    const auto video_field = [&](typename backend::const_view x, double sigma, typename backend::view v) {
      const mot_inputs<Scalar> mi{x.as_matrix(), in.grid, model_timestep(sigma), scratch_a, 0.0, in.text,
                                  in.proprio,    &mask};
      net.forward(ws_joint, mi, v.as_matrix(), scratch_a_out);
      v.as_matrix().topRows(f0).setZero();
    };
    integrate(video_field, shifted_schedule(opt.video_steps, opt.video_shift), euler{}, wv, xv);
    make_joint_mask(mask, in.grid, ta, action_video_access::all);
    const auto action_field = [&](typename backend::const_view x, double sigma, typename backend::view v) {
      const mot_inputs<Scalar> mi{out.video, in.grid, 0.0, x.as_matrix(), model_timestep(sigma), in.text,
                                  in.proprio, &mask};
      net.forward(ws_joint, mi, scratch_v, v.as_matrix());
    };
    integrate(action_field, sched_a, euler{}, wa, xa);
    return;
  }
  make_joint_mask(mask, in.grid, ta, action_video_access::all);
  const auto joint_field = [&](typename backend::const_view x_v, double s_v, typename backend::const_view x_a,
                               double s_a, typename backend::view v_v, typename backend::view v_a) {
    const mot_inputs<Scalar> mi{x_v.as_matrix(), in.grid, model_timestep(s_v), x_a.as_matrix(), model_timestep(s_a),
                                in.text,         in.proprio, &mask};
    net.forward(ws_joint, mi, v_v.as_matrix(), v_a.as_matrix());
  };
  const auto repin = [&](std::size_t, typename backend::view x_v, typename backend::view) {
    x_v.as_matrix().topRows(f0) = in.frame0;
  };
  integrate_lockstep(joint_field, shifted_schedule(opt.action_steps, opt.video_shift), sched_a, euler{}, wv, wa, xv, xa,
                     std::nullopt, repin);
}

mot_config float_config() {  // a narrower miniature for float (wider than the tiny one)
  mot_config c;
  c.video_dim = 32;
  c.video_ffn = 48;
  c.action_dim = 24;
  c.action_ffn = 40;
  c.heads = 2;
  c.head_dim = 12;
  c.layers = 3;
  c.latent_channels = 6;
  c.action_channels = 10;
  c.proprio_dim = 8;
  c.text_dim = 16;
  c.freq_dim = 16;
  return c;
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

TEST(InferenceModes, Bfloat16TimestepsRoundOnlyTheNetworksTimestep) {
  // §b.10 "Time in bf16": with timestep_precision::bfloat16 the network sees round_to_bfloat16(1000σ);
  // the σ grid and the Euler steps stay exact. Checked against the same hand loop as above.
  fixture f;
  inference_engine<double> eng(f.net);
  eng.set_timestep_precision(timestep_precision::bfloat16);
  inference_result<double> r, exact;
  eng.run(inference_mode::first_frame, f.inputs(), opts(), r);
  matrix<double> video(12, 3);
  video.setZero();
  video.topRows(4) = f.frame0;
  matrix<double> x = f.noise(4, 4, 17), vv, va;
  const shifted_schedule s(3, 5.0);
  for (std::size_t k = 0; k < 3; ++k) {
    f.joint(video, 0.0, x, round_to_bfloat16(1000 * s.sigma(k)), action_video_access::first_frame, vv, va);
    x += (s.sigma(k + 1) - s.sigma(k)) * va;
  }
  EXPECT_LT((r.action - x).cwiseAbs().maxCoeff(), 1e-10);
  // 1000·σ₁ = 1000·5·(2/3)/(5·(2/3) + 1/3) = 909.09…, which bf16 (8 significant bits) rounds to 908.
  EXPECT_EQ(round_to_bfloat16(1000 * s.sigma(1)), 908.0);
  eng.set_timestep_precision(timestep_precision::exact);
  eng.run(inference_mode::first_frame, f.inputs(), opts(), exact);
  EXPECT_GT((r.action - exact.action).cwiseAbs().maxCoeff(), 1e-9);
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
  // The action phase is one prefill of the whole video and cached steps, no joint forward per step.
  EXPECT_EQ(eng.last_calls().joint_forwards, 4u);  // the video's 4 Euler steps only
  EXPECT_EQ(eng.last_calls().prefills, 1u);
  EXPECT_EQ(eng.last_calls().action_steps, 3u);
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

TEST(InferencePolicies, DefaultsEqualTheEngineBeforeTheSolverBecameAParameterBitForBit) {
  fixture f;
  inference_engine<double> eng(f.net);
  for (const auto mode : {inference_mode::first_frame, inference_mode::no_video, inference_mode::video_rollout}) {
    for (int call = 0; call < 2; ++call) {  // the second call reuses every workspace
      inference_result<double> r, old;
      eng.run(mode, f.inputs(), opts(), r);
      legacy_run(f.net, mode, f.inputs(), opts(), old);
      EXPECT_EQ(r.action, old.action) << int(mode);
      if (mode == inference_mode::video_rollout) {
        EXPECT_EQ(r.video, old.video);
      }
    }
  }
  // The explicit-schedule overload with the same grids is the same computation.
  inference_result<double> r1, r2;
  eng.run(inference_mode::first_frame, f.inputs(), opts(), r1);
  eng.run(inference_mode::first_frame, f.inputs(), shifted_schedule(3, 5.0), shifted_schedule(4, 5.0), 17, r2);
  EXPECT_EQ(r1.action, r2.action);
}

template <class Scalar>
double idm_against_per_step_joint_forward(fixture_t<Scalar>& f, double* video_diff) {
  inference_engine<Scalar> eng(f.net);
  inference_result<Scalar> r, old;
  eng.run(inference_mode::idm, f.inputs(), opts(), r);
  legacy_run(f.net, inference_mode::idm, f.inputs(), opts(), old);
  *video_diff = static_cast<double>((r.video - old.video).cwiseAbs().maxCoeff());
  EXPECT_GT(old.action.cwiseAbs().maxCoeff(), Scalar(1e-2));
  return static_cast<double>((r.action - old.action).cwiseAbs().maxCoeff() / old.action.cwiseAbs().maxCoeff());
}

TEST(InferencePolicies, IdmPrefillOfTheWholeVideoEqualsTheJointForwardPerStep) {
  fixture f;
  double dv = 1;
  EXPECT_LT(idm_against_per_step_joint_forward(f, &dv), 1e-10);
  EXPECT_EQ(dv, 0.0);  // the video phase is unchanged
  fixture_t<float> ff(float_config());
  ff.grid = video_grid{3, 3, 2};
  pcg32 g(7);
  ff.frame0 = rnd<float>(g, 6, float_config().latent_channels);
  ff.ta = 6;
  EXPECT_LT(idm_against_per_step_joint_forward(ff, &dv), 1e-5);
  EXPECT_EQ(dv, 0.0);
}

TEST(InferencePolicies, WholeVideoPrefillEqualsTheJointForwardAtAnyVideoTime) {
  // mot::prefill over a multi-frame grid + action_step (mask nullptr) = the action rows of the joint
  // forward with access::all, with frames >= 1 at t = 0 (IDM) or a partly noisy t.
  fixture f;
  pcg32 g(11);
  const matrix<double> video = rnd(g, 12, 3), action = rnd(g, 4, 4);
  typename mot<double>::workspace wp, wa;
  action_cache<double> cache;
  matrix<double> vv, va, v(4, 4);
  for (double tv : {0.0, 370.0}) {
    f.net.prefill(wp, cache, video, f.grid, f.text, f.proprio, tv);
    ASSERT_EQ(cache.layers[0].length(), 12);
    for (double t : {950.0, 40.0}) {
      f.joint(video, tv, action, t, action_video_access::all, vv, va);
      f.net.action_step(wa, cache, action, t, nullptr, v);
      EXPECT_LT((v - va).cwiseAbs().maxCoeff(), 1e-12 * va.cwiseAbs().maxCoeff()) << tv << " " << t;
    }
  }
  // One frame: the frame-0 prefill.
  action_cache<double> c0;
  f.net.prefill(wp, c0, f.frame0, f.grid.height, f.grid.width, f.text, f.proprio);
  f.net.prefill(wp, cache, f.frame0, video_grid{1, 2, 2}, f.text, f.proprio);
  EXPECT_EQ(c0.layers[1].k, cache.layers[1].k);
  EXPECT_EQ(c0.layers[1].v, cache.layers[1].v);
  EXPECT_THROW(f.net.prefill(wp, cache, video, video_grid{2, 2, 2}, f.text, f.proprio), wbwam::error);
}

template <class Scalar>
void packed_against_unpacked(fixture_t<Scalar>& f, double tol) {
  pcg32 g(12);
  const auto& c = f.net.config();
  const matrix<Scalar> video = rnd<Scalar>(g, f.grid.tokens(), c.latent_channels);
  const matrix<Scalar> action = rnd<Scalar>(g, f.ta, c.action_channels);
  typename mot<Scalar>::workspace wp, wa, wb;
  action_cache<Scalar> packed, unpacked;
  matrix<Scalar> v1(f.ta, c.action_channels), v2(f.ta, c.action_channels);
  f.net.prefill(wp, packed, video, f.grid, f.text, f.proprio);
  unpacked = packed;
  unpacked.packed_layers.clear();  // action_step's other path: [cached ; own] K/V concatenated every step
  const mask_matrix m = make_joint_mask(f.grid, f.ta, action_video_access::first_frame)
                            .bottomRows(f.ta);  // a mask that hides part of the cached tokens
  for (const mask_matrix* mk : {static_cast<const mask_matrix*>(nullptr), &m}) {
    f.net.action_step(wa, packed, action, 420.0, mk, v1);
    f.net.action_step(wb, unpacked, action, 420.0, mk, v2);
    EXPECT_LE(static_cast<double>((v1 - v2).cwiseAbs().maxCoeff()), tol * static_cast<double>(v2.cwiseAbs().maxCoeff()));
    EXPECT_GT(v2.cwiseAbs().maxCoeff(), Scalar(1e-3));
  }
}

TEST(InferencePolicies, PackedCachedKeysAndValuesEqualTheConcatenatedPath) {
  fixture f;
  packed_against_unpacked(f, 1e-15);
  fixture_t<float> ff(float_config());
  ff.grid = video_grid{3, 5, 4};  // 60 cached tokens: several panels and a partial one
  ff.ta = 7;
  pcg32 g(3);
  ff.frame0 = rnd<float>(g, 20, float_config().latent_channels);
  packed_against_unpacked(ff, 1e-6);
}

TEST(InferencePolicies, SdpaApplyCachedEqualsApplyOnTheConcatenatedKeys) {
  for (index_t cached : {0, 1, 5, 23, 40}) {
    for (index_t own : {0, 1, 7}) {
      if (cached + own == 0) continue;
      pcg32 g(static_cast<std::uint64_t>(100 + cached * 10 + own));
      const nn::sdpa<float> att(3, 8);
      const matrix<float> q = rnd<float>(g, 5, 24), kc = rnd<float>(g, cached, 24), vc = rnd<float>(g, cached, 24),
                          k = rnd<float>(g, own, 24), v = rnd<float>(g, own, 24);
      matrix<float> kall(cached + own, 24), vall(cached + own, 24), o1(5, 24), o2(5, 24);
      kall << kc, k;
      vall << vc, v;
      mask_matrix m(5, cached + own);
      for (index_t i = 0; i < m.size(); ++i) m.data()[i] = (g() % 3) != 0;
      typename nn::sdpa<float>::packed_kv p;
      typename nn::sdpa<float>::workspace w1, w2;
      att.pack_kv(kc, vc, p);
      for (const mask_matrix* mk : {static_cast<const mask_matrix*>(nullptr), static_cast<const mask_matrix*>(&m)}) {
        att.apply_cached(w1, q, p, k, v, mk, o1);
        att.apply(w2, q, kall, vall, mk, o2);
        EXPECT_LE((o1 - o2).cwiseAbs().maxCoeff(), 1e-6f * (1 + o2.cwiseAbs().maxCoeff())) << cached << " " << own;
      }
    }
  }
}

namespace {
// Hand-written explicit RK4 / Heun steps (Butcher tableaux), independent of flow/solver.hpp.
template <class F>
void rk4_step(F&& v, matrix<double>& x, double s0, double s1) {
  const double h = s1 - s0;
  const matrix<double> k1 = v(x, s0), k2 = v(x + 0.5 * h * k1, s0 + 0.5 * h), k3 = v(x + 0.5 * h * k2, s0 + 0.5 * h),
                       k4 = v(x + h * k3, s1);
  x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}
template <class F>
void heun_step(F&& v, matrix<double>& x, double s0, double s1) {
  const double h = s1 - s0;
  const matrix<double> k1 = v(x, s0), k2 = v(x + h * k1, s1);
  x += 0.5 * h * (k1 + k2);
}
}  // namespace

TEST(InferencePolicies, Rk4OnALinearGridEqualsAHandWrittenLoop) {
  fixture f;
  inference_engine<double, rk4> eng(f.net);
  inference_result<double> r;
  const linear_schedule s(3);
  eng.run(inference_mode::first_frame, f.inputs(), s, s, 17, r);
  EXPECT_EQ(eng.last_calls().action_steps, 12u);  // 4 evaluations x 3 steps
  EXPECT_EQ(eng.last_calls().prefills, 1u);
  EXPECT_EQ(eng.last_calls().joint_forwards, 0u);
  pcg32 g(5);
  matrix<double> video(12, 3);
  video.topRows(4) = f.frame0;
  video.bottomRows(8) = rnd(g, 8, 3);
  const auto field = [&](const matrix<double>& x, double sigma) {
    matrix<double> vv, va;
    f.joint(video, 0.0, x, 1000 * sigma, action_video_access::first_frame, vv, va);
    return va;
  };
  matrix<double> x = f.noise(4, 4, 17);
  for (std::size_t k = 0; k < 3; ++k) rk4_step(field, x, 1.0 - k / 3.0, k == 2 ? 0.0 : 1.0 - (k + 1) / 3.0);
  EXPECT_LT((r.action - x).cwiseAbs().maxCoeff(), 1e-10);
  // And it differs from Euler on the same grid (the solver is really used).
  inference_engine<double, euler> e1(f.net);
  inference_result<double> r1;
  e1.run(inference_mode::first_frame, f.inputs(), s, s, 17, r1);
  EXPECT_GT((r.action - r1.action).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(InferencePolicies, HeunIdmOnLinearGridsEqualsHandWrittenLoops) {
  fixture f;
  inference_engine<double, heun> eng(f.net);
  inference_result<double> r;
  eng.run(inference_mode::idm, f.inputs(), linear_schedule(3), linear_schedule(4), 17, r);
  EXPECT_EQ(eng.last_calls().joint_forwards, 8u);  // the video: 2 evaluations x 4 steps
  EXPECT_EQ(eng.last_calls().prefills, 1u);
  EXPECT_EQ(eng.last_calls().action_steps, 6u);
  matrix<double> video(12, 3), vv, va;
  video.topRows(4) = f.frame0;
  video.bottomRows(8) = f.noise(8, 3, 18);
  const matrix<double> dummy = matrix<double>::Zero(4, 4);
  const auto video_field = [&](const matrix<double>& x, double sigma) {
    matrix<double> xv(12, 3), out;
    xv.topRows(4) = f.frame0;
    xv.bottomRows(8) = x;
    f.joint(xv, 1000 * sigma, dummy, 0.0, action_video_access::none, out, va);
    return matrix<double>(out.bottomRows(8));
  };
  matrix<double> rest = video.bottomRows(8);
  const linear_schedule sv(4), sa(3);
  for (std::size_t k = 0; k < 4; ++k) heun_step(video_field, rest, sv.sigma(k), sv.sigma(k + 1));
  video.bottomRows(8) = rest;
  EXPECT_LT((r.video - video).cwiseAbs().maxCoeff(), 1e-10);
  const auto action_field = [&](const matrix<double>& x, double sigma) {
    f.joint(video, 0.0, x, 1000 * sigma, action_video_access::all, vv, va);
    return va;
  };
  matrix<double> x = f.noise(4, 4, 17);
  for (std::size_t k = 0; k < 3; ++k) heun_step(action_field, x, sa.sigma(k), sa.sigma(k + 1));
  EXPECT_LT((r.action - x).cwiseAbs().maxCoeff(), 1e-10);
  // A rollout needs equal step counts.
  EXPECT_THROW(eng.run(inference_mode::video_rollout, f.inputs(), linear_schedule(3), linear_schedule(4), 17, r),
               wbwam::error);
}

TEST(InferencePolicies, ActionNoiseScaleIntegratesFromTheScaledNoise) {
  // τ·ε as the initial chunk, then the same Euler loop over the cached action steps (written out here).
  fixture f;
  for (const double tau : {0.0, 0.5, 1.0}) {
    inference_engine<double> eng(f.net);
    eng.set_action_noise_scale(tau);
    inference_result<double> r;
    eng.run(inference_mode::no_video, f.inputs(), opts(), r);
    typename mot<double>::workspace ws_v, ws_a;
    action_cache<double> cache;
    f.net.prefill_no_video(ws_v, cache, f.text, f.proprio);
    matrix<double> x = tau * f.noise(f.ta, f.net.config().action_channels, opts().seed), v(x.rows(), x.cols());
    const shifted_schedule s(opts().action_steps, opts().action_shift);
    for (std::size_t i = 0; i < s.steps(); ++i) {
      f.net.action_step(ws_a, cache, x, model_timestep(s.sigma(i)), nullptr, v);
      x += (s.sigma(i + 1) - s.sigma(i)) * v;
    }
    EXPECT_EQ((r.action - x).cwiseAbs().maxCoeff(), 0.0) << "tau " << tau;
  }
  inference_engine<double> eng(f.net);
  EXPECT_THROW(eng.set_action_noise_scale(-0.1), wbwam::error);
  EXPECT_THROW(eng.set_action_noise_scale(std::nan("")), wbwam::error);
  EXPECT_EQ(eng.action_noise_scale(), 1.0);
}
