// SPDX-License-Identifier: BSD-3-Clause
// The teacher-forced training step (flow-matching.md §b.3): off is the previous step bit for bit;
// on, the loss equals an independent recomputation with plain MoT forwards, the gradients match
// central differences, the noisy branch never reaches the actions, the conditioning branch's frame 0
// is the clean latent, frame-0-only samples ignore later conditioning frames, samples without video
// get neither branch, the per-sample choices have the right frequencies, and a tiny model overfits.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "error_of.hpp"
#include "legacy_step.hpp"
#include "support.hpp"
#include "wbwam/nn/optim.hpp"

using namespace wbwam;
using namespace wbwam::model;
using namespace wbwam::test::tf;
using test::mat;

namespace {

// Teacher forcing off (training_config::legacy_joint(), the linear path and the reference masking)
// is the step before teacher forcing, bit for bit. (A batch with video: a sample without video no
// longer draws ε_v nor runs video tokens, so the frozen step's draws differ there; those samples are
// checked against a recomputation below.)
template <class Scalar>
void expect_off_equals_previous_step() {
  setup<Scalar> s({true, true, true, true});
  test::legacy::workspace<Scalar> legacy_ws;
  training_config off_explicit;
  off_explicit.lambda_video = 0.7;
  off_explicit.lambda_action = 1.3;
  off_explicit.teacher_forcing.enabled = false;
  off_explicit.teacher_forcing.p_noise_cond = 0.9;  // ignored when off
  off_explicit.threads = 1;  // the previous step was single-threaded (threads = 1 is it bit for bit)
  training_config legacy_cfg = off_explicit;
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    s.reg.zero_grad();
    pcg32 g_old(seed);
    const auto old = test::legacy::mot_training_step(s.net, legacy_ws, std::span<const training_sample<Scalar>>(s.samples),
                                                     s.sampler, s.sampler, s.weight, g_old, legacy_cfg);
    const auto old_grads = s.grads();
    {
      s.reg.zero_grad();
      pcg32 g(seed);
      const auto now = s.step(g, off_explicit);
      EXPECT_EQ(now.total, old.total);
      EXPECT_EQ(now.video, old.video);
      EXPECT_EQ(now.action, old.action);
      EXPECT_TRUE(g == g_old) << "the same number of draws";
      const auto grads = s.grads();
      for (std::size_t i = 0; i < grads.size(); ++i) EXPECT_TRUE(bit_equal(grads[i], old_grads[i])) << s.reg[i].name;
      ASSERT_EQ(now.draws.size(), 4u);
      pcg32 r(seed);  // the σ's are the first two draws of sample 0
      EXPECT_EQ(now.draws[0].sigma_video, s.sampler.sample(r).value());
      EXPECT_EQ(now.draws[0].sigma_action, s.sampler.sample(r).value());
      for (const auto& d : now.draws) {
        EXPECT_FALSE(d.teacher_forced);
        EXPECT_FALSE(d.cond_noised);
        EXPECT_EQ(d.sigma_cond, 0.0);
      }
    }
    // The named preset with λ = 1, with the default policies and with them spelt out.
    s.reg.zero_grad();
    pcg32 g1(seed), g2(seed), g3(seed);
    const auto a = test::legacy::mot_training_step(s.net, legacy_ws, std::span<const training_sample<Scalar>>(s.samples),
                                                   s.sampler, s.sampler, s.weight, g1);
    const auto ga = s.grads();
    s.reg.zero_grad();
    auto one_thread = training_config::legacy_joint();
    one_thread.threads = 1;
    const auto b = mot_training_step(s.net, s.ws, std::span<const training_sample<Scalar>>(s.samples), s.sampler,
                                     s.sampler, s.weight, g2, one_thread);
    EXPECT_EQ(a.total, b.total);
    const auto gb = s.grads();
    for (std::size_t i = 0; i < ga.size(); ++i) EXPECT_TRUE(bit_equal(ga[i], gb[i])) << s.reg[i].name;
    s.reg.zero_grad();
    const auto c = mot_training_step(s.net, s.ws, std::span<const training_sample<Scalar>>(s.samples), s.sampler,
                                     s.sampler, s.weight, g3, one_thread, linear_path<eigen_backend<Scalar>>{},
                                     reference_masking{});
    EXPECT_EQ(a.total, c.total);
    const auto gc = s.grads();
    for (std::size_t i = 0; i < ga.size(); ++i) EXPECT_TRUE(bit_equal(ga[i], gc[i])) << s.reg[i].name;
  }
  // The defaults are the released configuration: teacher forcing on, p_noise_cond 0.5, p_all_video 0.5.
  const training_config d;
  EXPECT_TRUE(d.teacher_forcing.enabled);
  EXPECT_EQ(d.teacher_forcing.p_noise_cond, 0.5);
  EXPECT_EQ(d.p_all_video, 0.5);
  EXPECT_FALSE(training_config::legacy_joint().teacher_forcing.enabled);
  EXPECT_TRUE(training_config::wbwam_optional_idm().teacher_forcing.enabled);
}

/// The draws of one sample, replayed by hand in the documented order.
struct replayed {
  double sigma_v, sigma_a, sigma_c = 0;
  action_video_access access = action_video_access::none;
  bool noised = false;
  mat eps_v, eps_a, eps_c;
};

mat normals(pcg32& r, index_t rows, index_t cols) {
  mat m(rows, cols);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = standard_normal(r);
  return m;
}

}  // namespace

TEST(TeacherForcingOff, EqualsThePreviousStepBitForBitDouble) { expect_off_equals_previous_step<double>(); }
TEST(TeacherForcingOff, EqualsThePreviousStepBitForBitFloat) { expect_off_equals_previous_step<float>(); }

// The loss with teacher forcing, recomputed from the formula with the PLAIN MoT forward: the noisy
// branch's outputs are the plain MoT's video outputs on y_v (actions hidden), the actions' outputs are
// the plain MoT's on the conditioning latents c at t_cond with the sample's access.
TEST(TeacherForcing, LossMatchesAnIndependentRecomputation) {
  setup<double> s({true, true, false, true});
  const index_t sv = s.sv(), f0 = s.f0(), ta = s.ta;
  const auto tc = tf_on();
  int seen[2][2] = {{0, 0}, {0, 0}};  // [all?][noised?]
  typename mot<double>::workspace fw;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const auto res = s.step_seed(seed, tc);
    pcg32 r(seed);
    double lv = 0, la = 0;
    for (std::size_t b = 0; b < 4; ++b) {
      const auto& smp = s.samples[b];
      replayed d;
      d.sigma_v = s.sampler.sample(r).value();
      d.sigma_a = s.sampler.sample(r).value();
      if (smp.has_video) {
        d.access = uniform01(r) < 0.5 ? action_video_access::all : action_video_access::first_frame;
        d.noised = uniform01(r) < 0.5;
        if (d.noised) d.sigma_c = s.sampler.sample(r).value();
      }
      if (smp.has_video) d.eps_v = normals(r, sv, 3);  // no ε_v without video
      d.eps_a = normals(r, ta, 4);
      if (d.noised) d.eps_c = normals(r, sv, 3);
      // The recorded draws are the replayed ones.
      const auto& rec = res.draws[b];
      EXPECT_EQ(rec.sigma_video, d.sigma_v);
      EXPECT_EQ(rec.sigma_action, d.sigma_a);
      EXPECT_EQ(rec.access, d.access);
      EXPECT_EQ(rec.teacher_forced, smp.has_video);
      EXPECT_EQ(rec.cond_noised, d.noised);
      EXPECT_EQ(rec.sigma_cond, d.sigma_c);
      if (smp.has_video) ++seen[d.access == action_video_access::all][d.noised];

      const mat& x0 = s.video[b];
      mat ya = (1 - d.sigma_a) * s.action[b] + d.sigma_a * d.eps_a, ua = d.eps_a - s.action[b];
      if (b == 3) {
        ya.array() *= s.mask[b].array();
        ua.array() *= s.mask[b].array();
      }
      if (!smp.has_video) {
        // No video: the MoT on the actions alone (zero video tokens).
        const auto m0 = make_joint_mask(video_grid{}, ta, action_video_access::none);
        mat none(0, 3), va(ta, 4);
        s.net.forward(fw,
                      mot_inputs<double>{none, video_grid{}, 1000 * d.sigma_v, ya, 1000 * d.sigma_a, s.text[b],
                                         s.proprio[b], &m0},
                      none, va);
        la += s.weight(sigma_time(d.sigma_a)) * (va - ua).squaredNorm() / double(ta * 4) / 4.0;
        continue;
      }
      mat yv = (1 - d.sigma_v) * x0 + d.sigma_v * d.eps_v;
      yv.topRows(f0) = x0.topRows(f0);
      const mat uv = d.eps_v - x0;
      mat cond = x0;
      if (d.noised)
        cond.bottomRows(sv - f0) = (1 - d.sigma_c) * x0.bottomRows(sv - f0) + d.sigma_c * d.eps_c.bottomRows(sv - f0);
      mat vv(sv, 3), va(ta, 4), cv(sv, 3), ca(ta, 4);
      // Noisy branch: the video expert alone on y_v (what the actions see does not matter to it).
      const auto m_none = make_joint_mask(s.grid, ta, action_video_access::none);
      s.net.forward(
          fw, mot_inputs<double>{yv, s.grid, 1000 * d.sigma_v, ya, 1000 * d.sigma_a, s.text[b], s.proprio[b], &m_none},
          vv, va);
      if (smp.has_video) {
        lv += s.weight(sigma_time(d.sigma_v)) * (vv.bottomRows(sv - f0) - uv.bottomRows(sv - f0)).squaredNorm() /
              double((sv - f0) * 3) / 4.0;
        // Actions: the plain MoT on the conditioning latents at t_cond with the sample's access.
        const auto m_c = make_joint_mask(s.grid, ta, d.access);
        s.net.forward(
            fw, mot_inputs<double>{cond, s.grid, 1000 * d.sigma_c, ya, 1000 * d.sigma_a, s.text[b], s.proprio[b], &m_c},
            cv, ca);
        va = ca;
      }
      la += s.weight(sigma_time(d.sigma_a)) * (va - ua).squaredNorm() / double(ta * 4) / 4.0;
    }
    EXPECT_NEAR(res.video, lv, 1e-12 * std::max(1.0, lv)) << "seed " << seed;
    EXPECT_NEAR(res.action, la, 1e-12 * std::max(1.0, la)) << "seed " << seed;
    EXPECT_NEAR(res.total, lv + la, 1e-12 * std::max(1.0, lv + la));
  }
  // The seeds covered every combination of access and conditioning noise.
  for (auto& row : seen)
    for (int n : row) EXPECT_GT(n, 0);
}

TEST(TeacherForcing, GradientsMatchCentralDifferences) {
  setup<double> s({true, true, false, true, true});
  // A seed whose teacher-forced samples cover noised and clean branches and both access kinds.
  auto tc = tf_on();
  std::uint64_t seed = 0;
  for (std::uint64_t k = 1; k < 500 && seed == 0; ++k) {
    const auto r = s.step_seed(k, tc);
    bool noised = false, clean = false, all = false, ff = false;
    for (const auto& d : r.draws) {
      if (!d.teacher_forced) continue;
      (d.cond_noised ? noised : clean) = true;
      (d.access == action_video_access::all ? all : ff) = true;
    }
    if (noised && clean && all && ff) seed = k;
  }
  ASSERT_NE(seed, 0u);
  for (double lambda_v : {0.7, 0.0}) {  // λ_v = 0: the video expert learns only through the conditioning branch
    tc.lambda_video = lambda_v;
    tc.lambda_action = 1.3;
    auto loss = [&] {
      pcg32 g(seed);  // the same σ's, choices and noise on every evaluation
      return s.step(g, tc).total;
    };
    s.reg.zero_grad();
    loss();
    const auto analytic = s.grads();
    // A random subset: 3 entries of every parameter tensor (both experts, the context MLPs, proprio).
    pcg32 pick(7);
    int checked_video = 0, checked_action = 0;
    double max_video_grad = 0;
    for (std::size_t i = 0; i < s.reg.size(); ++i) {
      auto& p = s.reg[i];
      const auto n = static_cast<std::uint64_t>(p.value.size());
      for (int k = 0; k < 3; ++k) {
        const auto j = static_cast<index_t>(next_u64(pick) % n);
        const double v = p.value.data()[j], h = 1e-5;
        p.value.data()[j] = v + h;
        const double lp = loss();
        p.value.data()[j] = v - h;
        const double lm = loss();
        p.value.data()[j] = v;
        const double num = (lp - lm) / (2 * h), ana = analytic[i].data()[j];
        EXPECT_NEAR(ana, num, 1e-6 * std::max(1e-3, std::abs(num))) << p.name << "[" << j << "] λ_v " << lambda_v;
        if (p.name.rfind("video.blocks.", 0) == 0) {
          ++checked_video;
          max_video_grad = std::max(max_video_grad, std::abs(num));
        }
        if (p.name.rfind("action.blocks.", 0) == 0) ++checked_action;
      }
    }
    EXPECT_GT(checked_video, 20);
    EXPECT_GT(checked_action, 20);
    EXPECT_GT(max_video_grad, 1e-6) << "the video expert gets a gradient (with λ_v = 0: via the conditioning branch)";
  }
}

// (c) The noisy branch never reaches the actions: replacing ε_v (so y_v, frames >= 1) leaves the action
// loss, and with λ_v = 0 every gradient, unchanged; the video loss changes. Replacing ε_c (the
// conditioning branch's noise) leaves the video loss unchanged.
TEST(TeacherForcing, NoisyBranchNeverReachesTheActions) {
  setup<double> s({true});
  const index_t sv = s.sv(), f0 = s.f0();
  for (auto access : {action_video_access::all, action_video_access::first_frame}) {
    for (bool noised : {false, true}) {
      auto tc = tf_on();
      const auto seed = seed_for(s, access, noised, tc);
      const draw_layout at(noised, sv * 3, s.ta * 4);
      for (double lambda_v : {1.0, 0.0}) {
        tc.lambda_video = lambda_v;
        const auto base = s.step_seed(seed, tc);
        const auto d0 = base.draws[0];
        const auto g0 = s.grads();
        const mat yv0 = s.ws.samples[0].yv, ya0 = s.ws.ya, c0 = s.ws.samples[0].cond;
        // Splice ε_v.
        s.reg.zero_grad();
        spliced_generator gv{pcg32(seed), pcg32(seed + 1000), at.eps_v, at.eps_a};
        const auto pv = s.step(gv, tc);
        const auto& d1 = pv.draws[0];
        ASSERT_EQ(d1.access, d0.access);
        ASSERT_EQ(d1.cond_noised, d0.cond_noised);
        ASSERT_EQ(d1.sigma_cond, d0.sigma_cond);
        ASSERT_EQ(d1.sigma_video, d0.sigma_video);
        EXPECT_TRUE(bit_equal(s.ws.samples[0].yv.topRows(f0).eval(), yv0.topRows(f0).eval()));
        EXPECT_GT((s.ws.samples[0].yv - yv0).cwiseAbs().maxCoeff(), 1e-3) << "the noisy branch changed";
        EXPECT_TRUE(bit_equal(s.ws.samples[0].cond, c0)) << "the conditioning branch did not";
        EXPECT_TRUE(bit_equal(s.ws.ya, ya0));
        EXPECT_EQ(pv.action, base.action);
        EXPECT_GT(std::abs(pv.video - base.video), 1e-9 * base.video);
        if (lambda_v == 0.0) {
          const auto g1 = s.grads();
          for (std::size_t i = 0; i < g1.size(); ++i) EXPECT_TRUE(bit_equal(g1[i], g0[i])) << s.reg[i].name;
        }
        if (!noised) continue;
        // Splice ε_c: the conditioning branch changes (frames >= 1), the video loss does not.
        s.reg.zero_grad();
        spliced_generator gc{pcg32(seed), pcg32(seed + 2000), at.eps_c, at.end};
        const auto pc = s.step(gc, tc);
        EXPECT_TRUE(bit_equal(s.ws.samples[0].yv, yv0));
        EXPECT_GT((s.ws.samples[0].cond - c0).cwiseAbs().maxCoeff(), 1e-3);
        EXPECT_EQ(pc.video, base.video);
        if (access == action_video_access::all) {
          EXPECT_GT(std::abs(pc.action - base.action), 1e-9 * base.action) << "the actions read the branch";
        } else {
          EXPECT_EQ(pc.action, base.action);
        }
      }
    }
  }
}

// (d) The conditioning branch's frame 0 is exactly the clean latent, noised or not; its later frames
// are (1 − σ_c) x₀ + σ_c ε_c with ε_c the documented draws.
TEST(TeacherForcing, ConditioningFrameZeroIsTheCleanLatent) {
  setup<double> s({true});
  const index_t sv = s.sv(), f0 = s.f0();
  const mat& x0 = s.video[0];
  for (bool noised : {true, false}) {
    for (auto access : {action_video_access::all, action_video_access::first_frame}) {
      const auto tc = tf_on();
      const auto seed = seed_for(s, access, noised, tc);
      const auto r = s.step_seed(seed, tc);
      ASSERT_EQ(r.draws[0].cond_noised, noised);
      EXPECT_TRUE(bit_equal(s.ws.samples[0].cond.topRows(f0).eval(), x0.topRows(f0).eval()));
      if (!noised) {
        EXPECT_TRUE(bit_equal(s.ws.samples[0].cond, x0)) << "a clean branch is the clip";
        EXPECT_EQ(r.draws[0].sigma_cond, 0.0);
        continue;
      }
      const double sc = r.draws[0].sigma_cond;
      EXPECT_GT(sc, 0.0);
      pcg32 rep(seed);
      const draw_layout at(true, sv * 3, s.ta * 4);
      rep.discard(at.eps_c);
      const mat eps_c = normals(rep, sv, 3);
      const mat expect = (1 - sc) * x0 + sc * eps_c;
      EXPECT_LT((s.ws.samples[0].cond.bottomRows(sv - f0) - expect.bottomRows(sv - f0)).cwiseAbs().maxCoeff(), 1e-15);
      EXPECT_GT((s.ws.samples[0].cond.topRows(f0) - expect.topRows(f0)).cwiseAbs().maxCoeff(), 1e-6)
          << "frame 0 is not the noised formula";
    }
  }
}

TEST(TeacherForcing, MakeConditioningBranch) {
  const video_grid grid{3, 1, 2};
  pcg32 g(3);
  const mat clean = test::random_matrix(g, 6, 2), eps = test::random_matrix(g, 6, 2);
  mat out(6, 2);
  make_conditioning_branch<double>(clean, grid, 1.0, eps, out);
  EXPECT_TRUE(bit_equal(out.topRows(2).eval(), clean.topRows(2).eval()));
  EXPECT_TRUE(bit_equal(out.bottomRows(4).eval(), eps.bottomRows(4).eval()));
  make_conditioning_branch<double>(clean, grid, 0.25, eps, out);
  EXPECT_NEAR(out(5, 1), 0.75 * clean(5, 1) + 0.25 * eps(5, 1), 1e-15);
  EXPECT_EQ(out(1, 0), clean(1, 0));
  make_conditioning_branch<double>(clean, grid, 0.0, eps.topRows(0), out);
  EXPECT_TRUE(bit_equal(out, clean));
  using test::error_of;
  EXPECT_NE(error_of([&] {
              make_conditioning_branch<double>(clean, grid, 0.5, eps.topRows(2), out);
            }).find("eps: expected [6, 2], got [2, 2]"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              make_conditioning_branch<double>(clean, grid, 0.5, eps.topRows(0), out);
            }).find("expected noise eps [6, 2] for sigma_cond 0.5, got none"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              make_conditioning_branch<double>(clean, grid, 1.5, eps, out);
            }).find("expected sigma_cond in [0, 1], got 1.5"),
            std::string::npos);
  mat small(4, 2);
  EXPECT_NE(error_of([&] {
              make_conditioning_branch<double>(clean, grid, 0.5, eps, small);
            }).find("out: expected [6, 2], got [4, 2]"),
            std::string::npos);
}

// (f) Frame-0-only samples: the conditioning frames >= 1 do not reach the actions (clean branch: the
// clip's frames >= 1 changed; noised branch: ε_c of frames >= 1 replaced). Under `all` they do.
TEST(TeacherForcing, FrameZeroOnlySamplesIgnoreLaterConditioningFrames) {
  setup<double> s({true});
  const index_t sv = s.sv(), f0 = s.f0();
  for (auto access : {action_video_access::first_frame, action_video_access::all}) {
    const bool ff = access == action_video_access::first_frame;
    // Clean branch: perturb the clip's frames >= 1 (both branches change; neither reaches the actions).
    {
      const auto tc = tf_on();
      const auto seed = seed_for(s, access, false, tc);
      const auto base = s.step_seed(seed, tc);
      const mat saved = s.video[0];
      pcg32 g(17);
      s.video[0].bottomRows(sv - f0) += test::random_matrix(g, sv - f0, 3, 2.0);
      const auto pert = s.step_seed(seed, tc);
      s.video[0] = saved;
      EXPECT_GT((s.ws.samples[0].cond.bottomRows(sv - f0) - saved.bottomRows(sv - f0)).cwiseAbs().maxCoeff(), 1e-3);
      if (ff) {
        EXPECT_EQ(pert.action, base.action);
      } else {
        EXPECT_GT(std::abs(pert.action - base.action), 1e-9 * base.action);
      }
      EXPECT_GT(std::abs(pert.video - base.video), 1e-9 * base.video);
    }
    // Noised branch: replace ε_c of frames >= 1 only.
    {
      const auto tc = tf_on();
      const auto seed = seed_for(s, access, true, tc);
      const auto base = s.step_seed(seed, tc);
      const mat c0 = s.ws.samples[0].cond;
      const draw_layout at(true, sv * 3, s.ta * 4);
      s.reg.zero_grad();
      spliced_generator gc{pcg32(seed), pcg32(seed + 3000), at.eps_c + words_normal * std::uint64_t(f0 * 3), at.end};
      const auto pert = s.step(gc, tc);
      EXPECT_TRUE(bit_equal(s.ws.samples[0].cond.topRows(f0).eval(), c0.topRows(f0).eval()));
      EXPECT_GT((s.ws.samples[0].cond - c0).cwiseAbs().maxCoeff(), 1e-3);
      if (ff) {
        EXPECT_EQ(pert.action, base.action);
      } else {
        EXPECT_GT(std::abs(pert.action - base.action), 1e-9 * base.action);
      }
      EXPECT_EQ(pert.video, base.video);
    }
  }
}

// (e) Samples without video get neither branch: no teacher-forcing draws and no ε_v (the generator
// ends after σ_v, σ_a, ε_a of each sample), access none, zero video tokens — so teacher forcing on or
// off gives the same result bit for bit, and their loss equals the MoT on the actions alone.
TEST(TeacherForcing, SamplesWithoutVideoGetNeitherBranch) {
  setup<double> s({false, false});
  for (std::uint64_t seed : {21u, 22u}) {
    s.reg.zero_grad();
    pcg32 g_on(seed);
    const auto on = s.step(g_on, tf_on());
    const auto grads_on = s.grads();
    for (const auto& d : on.draws) {
      EXPECT_FALSE(d.teacher_forced);
      EXPECT_FALSE(d.cond_noised);
      EXPECT_EQ(d.sigma_cond, 0.0);
      EXPECT_EQ(d.access, action_video_access::none);
    }
    EXPECT_EQ(on.video, 0.0);
    EXPECT_FALSE(on.video_expert_reached);
    s.reg.zero_grad();
    pcg32 g_off(seed);
    const auto off = s.step(g_off, training_config::legacy_joint());
    EXPECT_TRUE(g_on == g_off);
    EXPECT_EQ(on.total, off.total);
    const auto grads_off = s.grads();
    for (std::size_t i = 0; i < grads_on.size(); ++i) EXPECT_TRUE(bit_equal(grads_on[i], grads_off[i]));
    // The draws and the loss, replayed.
    pcg32 r(seed);
    double la = 0;
    typename mot<double>::workspace fw;
    for (std::size_t b = 0; b < 2; ++b) {
      const double sig_v = s.sampler.sample(r).value(), sig_a = s.sampler.sample(r).value();
      const mat ea = normals(r, s.ta, 4);
      const mat ya = (1 - sig_a) * s.action[b] + sig_a * ea, ua = ea - s.action[b];
      const auto m0 = make_joint_mask(video_grid{}, s.ta, action_video_access::none);
      mat none(0, 3), va(s.ta, 4);
      s.net.forward(
          fw, mot_inputs<double>{none, video_grid{}, 1000 * sig_v, ya, 1000 * sig_a, s.text[b], s.proprio[b], &m0},
          none, va);
      la += s.weight(sigma_time(sig_a)) * (va - ua).squaredNorm() / double(s.ta * 4) / 2.0;
    }
    EXPECT_TRUE(r == g_on) << "σ_v, σ_a and ε_a per sample, nothing else";
    EXPECT_NEAR(on.action, la, 1e-12 * la);
  }
}

// (e) Frequencies of the per-sample choices over many samples. Each check uses Hoeffding's bound
// P(|k/n − p| ≥ t) ≤ 2 exp(−2 n t²) at 1e-7 (and the DKW bound for the σ_c distribution), so the test
// fails by chance with probability < 1e-6 overall.
TEST(TeacherForcingChoices, FrequenciesMatchTheProbabilities) {
  mot_config cfg = tiny_config();
  cfg.layers = 1;
  std::vector<bool> has_video;
  for (int i = 0; i < 4000; ++i) has_video.push_back(i % 4 != 3);
  setup<double> s(has_video, 31, video_grid{2, 1, 1}, 2, cfg);
  const double delta = 1e-7;
  auto bound = [&](double n) { return std::sqrt(std::log(2.0 / delta) / (2.0 * n)); };
  for (auto [p_noise, p_all] : {std::pair{0.5, 0.5}, std::pair{0.2, 0.8}}) {
    const auto r = s.step_seed(41, tf_on(p_noise, p_all));
    double n = 0, all = 0, noised = 0, both = 0;
    std::vector<double> sig;
    for (std::size_t b = 0; b < r.draws.size(); ++b) {
      const auto& d = r.draws[b];
      if (!has_video[b]) {
        EXPECT_FALSE(d.teacher_forced);
        EXPECT_FALSE(d.cond_noised);
        EXPECT_EQ(d.access, action_video_access::none);
        EXPECT_EQ(d.sigma_cond, 0.0);
        continue;
      }
      ASSERT_TRUE(d.teacher_forced);
      ASSERT_NE(d.access, action_video_access::none);
      n += 1;
      const bool a = d.access == action_video_access::all;
      all += a;
      noised += d.cond_noised;
      both += a && d.cond_noised;
      if (d.cond_noised) {
        sig.push_back(d.sigma_cond);
      } else {
        EXPECT_EQ(d.sigma_cond, 0.0);
      }
    }
    ASSERT_EQ(n, 3000);
    EXPECT_LE(std::abs(all / n - p_all), bound(n)) << all;
    EXPECT_LE(std::abs(noised / n - p_noise), bound(n)) << noised;
    EXPECT_LE(std::abs(both / n - p_all * p_noise), bound(n)) << both << " (independent choices)";
    // σ_c follows the video sampler (shifted uniform, shift 5): Kolmogorov–Smirnov with the DKW bound.
    std::sort(sig.begin(), sig.end());
    const double m = static_cast<double>(sig.size());
    double ks = 0;
    for (std::size_t i = 0; i < sig.size(); ++i) {
      const double f = s.sampler.cdf(sig[i]);
      ks = std::max({ks, std::abs(f - static_cast<double>(i) / m), std::abs(f - static_cast<double>(i + 1) / m)});
    }
    EXPECT_LE(ks, bound(m)) << "KS distance of σ_c";
  }
}

// (g) A tiny model still overfits a fixed batch with teacher forcing on.
TEST(TeacherForcing, TinyMotOverfitsAFixedBatch) {
  mot_config cfg = tiny_config();
  cfg.video_dim = 16;
  cfg.video_ffn = 32;
  cfg.action_dim = 12;
  cfg.action_ffn = 24;
  setup<float> s({true, false, true, true}, 94, video_grid{2, 2, 2}, 4, cfg, 0.0);
  const auto tc = tf_on();
  {
    const auto r = s.step_seed(95, tc);
    int noised = 0, clean = 0;
    for (const auto& d : r.draws)
      if (d.teacher_forced) (d.cond_noised ? noised : clean) += 1;
    EXPECT_GT(noised, 0);
    EXPECT_GT(clean, 0);
  }
  nn::adamw<float> opt(s.reg);
  const nn::warmup_cosine_schedule lr{3e-3, 1e-4, 20, 800};
  double first = 0, last = 0;
  for (long step = 0; step < 800; ++step) {
    const auto r = s.step_seed(95, tc);  // a fixed batch: the same σ's, choices and noise every step
    last = r.total;
    if (step == 0) first = last;
    nn::clip_grad_norm(s.reg, 1.0);
    opt.step(s.reg, lr(step));
  }
  RecordProperty("first_loss", std::to_string(first));
  RecordProperty("last_loss", std::to_string(last));
  EXPECT_LT(last, first / 100.0) << "first " << first << ", last " << last;
}

TEST(TeacherForcing, BadProbabilitiesAreRejected) {
  setup<double> s({true});
  using test::error_of;
  auto tc = tf_on(1.5);
  EXPECT_NE(error_of([&] { s.step_seed(1, tc); }).find("expected teacher_forcing.p_noise_cond in [0, 1], got 1.5"),
            std::string::npos);
  tc = tf_on(0.5, -0.1);
  EXPECT_NE(error_of([&] { s.step_seed(1, tc); }).find("expected p_all_video in [0, 1], got -0.1"), std::string::npos);
  pcg32 g(1);
  EXPECT_NE(error_of([&] {
              sample_teacher_forcing_choice(g, true, 0.5, 2.0, s.sampler);
            }).find("expected p_noise_cond in [0, 1], got 2"),
            std::string::npos);
}
