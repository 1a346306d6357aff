// SPDX-License-Identifier: BSD-3-Clause
// The policies and options of the MoT training step: the mask strategy (masked mean against a direct
// computation and central differences; the reference through the generic path equals the default),
// the probability path (a trigonometric path against a direct computation), samples without video
// (zero video tokens; the MoT's action rows equal the masked joint forward), the idle video expert and
// AdamW, parameters frozen by name, the gradient with respect to the text (central differences), and
// bf16 timesteps (hand-computed bfloat16 values).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "../nn/gradcheck.hpp"
#include "error_of.hpp"
#include "tiny_mot.hpp"
#include "wbwam/model/training_step.hpp"
#include "wbwam/nn/optim.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::mat;

namespace {

using B = training_backend<double>;

/// A variance-preserving trigonometric path: y = cos(πσ/2)·y0 + sin(πσ/2)·ε, u = dy/dσ.
struct trig_path {
  using backend = B;
  using convention = noise_at_one;
  static double a(double s) { return std::cos(0.5 * std::numbers::pi * s); }
  static double b(double s) { return std::sin(0.5 * std::numbers::pi * s); }
  void interpolate(B::const_view y0, B::const_view eps, std::span<const sigma_time> sigma, B::view y) const {
    for (index_t i = 0; i < B::shape(y0).batch; ++i) {
      const double s = sigma[std::size_t(i)].value();
      B::axpby(B::sample(y, i), a(s), B::sample(y0, i), b(s), B::sample(eps, i));
    }
  }
  void target(B::const_view y0, B::const_view eps, std::span<const sigma_time> sigma, B::view u) const {
    const double h = 0.5 * std::numbers::pi;
    for (index_t i = 0; i < B::shape(y0).batch; ++i) {
      const double s = sigma[std::size_t(i)].value();
      B::axpby(B::sample(u, i), -h * b(s), B::sample(y0, i), h * a(s), B::sample(eps, i));
    }
  }
};
static_assert(ProbabilityPath<trig_path>);

/// reference_masking seen as a generic strategy (another type: the step takes the generic path).
struct generic_reference : reference_masking {};

mat normals(pcg32& r, index_t rows, index_t cols) {
  mat m(rows, cols);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = standard_normal(r);
  return m;
}

struct fixture {
  nn::parameter_registry<double> reg;
  mot_config cfg = test::tiny_mot_config();
  mot<double> net{reg, cfg};
  video_grid grid{2, 2, 2};
  index_t ta = 3;
  std::vector<bool> has_video;
  std::vector<mat> video, action, mask, text, proprio;
  std::vector<training_sample<double>> samples;
  shifted_uniform_sampler sampler{5.0};
  gaussian_bump_weight weight{5.0};
  training_workspace<double> ws;

  explicit fixture(std::vector<bool> hv, std::uint64_t seed = 500) : has_video(std::move(hv)) {
    pcg32 g(seed);
    net.init_default(g);
    for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3);
    const std::size_t n = has_video.size();
    for (std::size_t b = 0; b < n; ++b) {
      video.push_back(test::random_matrix(g, grid.tokens(), cfg.latent_channels));
      action.push_back(test::random_matrix(g, ta, cfg.action_channels, 0.5));
      mask.push_back(mat::Ones(ta, cfg.action_channels));
      if (b % 2 == 0) {
        mask[b].col(std::min<index_t>(index_t(b) / 2, cfg.action_channels - 1)).setZero();
        mask[b].bottomRows(1).setZero();
      }
      text.push_back(test::random_matrix(g, 2 + index_t(b % 2), cfg.text_dim));
      proprio.push_back(test::random_matrix(g, 1, cfg.proprio_dim));
    }
    for (std::size_t b = 0; b < n; ++b)
      samples.push_back(training_sample<double>{has_video[b] ? nn::cref<double>(video[b])
                                                             : nn::cref<double>(video[b].topRows(0)),
                                                has_video[b] ? grid : video_grid{}, has_video[b], action[b], mask[b],
                                                text[b], proprio[b]});
  }
  std::span<const training_sample<double>> batch() const { return samples; }
  template <class Path = default_training_path<double>, class Mask = reference_masking>
  training_result step(std::uint64_t seed, const training_config& tc, const Path& path = {}, const Mask& m = {}) {
    pcg32 g(seed);
    return mot_training_step(net, ws, batch(), sampler, sampler, weight, g, tc, path, m);
  }
  std::vector<mat> grads() const {
    std::vector<mat> out;
    for (const auto& p : reg) out.push_back(p.grad);
    return out;
  }

  /// The plain step (legacy_joint) replayed by hand with plain MoT forwards under a path given as
  /// (a(σ), b(σ), a'(σ), b'(σ)): per sample the action prediction v̂_a, target u_a and weight.
  struct replay {
    std::vector<mat> va, ua;
    std::vector<double> wa, video_terms;  // video_terms: w(σ_v)·mean (v̂ − u)² over frames >= 1 (0 without)
  };
  template <class A, class Bf, class Da, class Db>
  replay replay_plain(std::uint64_t seed, A a, Bf bcoef, Da da, Db db, bool zero_masked) {
    replay out;
    pcg32 r(seed);
    typename mot<double>::workspace fw;
    const index_t sv = grid.tokens(), f0 = grid.tokens_per_frame();
    for (std::size_t b = 0; b < samples.size(); ++b) {
      const double sv_ = sampler.sample(r).value(), sa = sampler.sample(r).value();
      auto access = action_video_access::none;
      if (has_video[b]) access = uniform01(r) < 0.5 ? action_video_access::all : action_video_access::first_frame;
      const mat ev = has_video[b] ? normals(r, sv, 3) : mat(0, 3);
      const mat ea = normals(r, ta, 4);
      mat yv(0, 3), uv(0, 3);
      if (has_video[b]) {
        yv = a(sv_) * video[b] + bcoef(sv_) * ev;
        uv = da(sv_) * video[b] + db(sv_) * ev;
        yv.topRows(f0) = video[b].topRows(f0);
      }
      mat ya = a(sa) * action[b] + bcoef(sa) * ea, ua = da(sa) * action[b] + db(sa) * ea;
      if (zero_masked) {
        ya.array() *= mask[b].array();
        ua.array() *= mask[b].array();
      }
      const video_grid gb = has_video[b] ? grid : video_grid{};
      const mask_matrix m = make_joint_mask(gb, ta, access);
      mat vv(yv.rows(), 3), va(ta, 4);
      net.forward(fw, mot_inputs<double>{yv, gb, 1000 * sv_, ya, 1000 * sa, text[b], proprio[b], &m}, vv, va);
      out.va.push_back(va);
      out.ua.push_back(ua);
      out.wa.push_back(weight(sigma_time(sa)));
      out.video_terms.push_back(
          has_video[b] ? weight(sigma_time(sv_)) * (vv.bottomRows(sv - f0) - uv.bottomRows(sv - f0)).squaredNorm() /
                             double((sv - f0) * 3)
                       : 0.0);
    }
    return out;
  }
  replay replay_linear(std::uint64_t seed, bool zero_masked) {
    return replay_plain(
        seed, [](double s) { return 1 - s; }, [](double s) { return s; }, [](double) { return -1.0; },
        [](double) { return 1.0; }, zero_masked);
  }
};

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}

template <class F>
void expect_gradients_match_central_differences(fixture& f, F loss, int per_tensor, double tol) {
  f.reg.zero_grad();
  loss();
  const auto analytic = f.grads();
  pcg32 pick(11);
  for (std::size_t i = 0; i < f.reg.size(); ++i) {
    auto& p = f.reg[i];
    for (int k = 0; k < per_tensor; ++k) {
      const auto j = static_cast<index_t>(next_u64(pick) % static_cast<std::uint64_t>(p.value.size()));
      const double v = p.value.data()[j], h = 1e-5;
      p.value.data()[j] = v + h;
      const double lp = loss();
      p.value.data()[j] = v - h;
      const double lm = loss();
      p.value.data()[j] = v;
      const double num = (lp - lm) / (2 * h);
      EXPECT_NEAR(analytic[i].data()[j], num, tol * std::max(1e-3, std::abs(num))) << p.name << "[" << j << "]";
    }
  }
}

}  // namespace

// The masked mean (GR00T): L_a = Σ_b w_b Σ M (v̂ − u)² / Σ M (whole batch) or the mean over samples of
// w_b Σ M_b (v̂ − u)² / Σ M_b (per sample), computed directly from replayed plain forwards.
TEST(TrainingPolicies, MaskedMeanLossMatchesADirectComputation) {
  fixture f({true, true, false, true});
  const auto tc = training_config::legacy_joint();
  for (auto reduction : {masked_mean_reduction::whole_batch, masked_mean_reduction::per_sample}) {
    masked_mean_masking mm;
    mm.reduction = reduction;
    for (std::uint64_t seed : {1u, 2u}) {
      f.reg.zero_grad();
      const auto res = f.step(seed, tc, default_training_path<double>{}, mm);
      const auto rp = f.replay_linear(seed, false);  // masked mean: the inputs are not zero-filled
      double num = 0, den = 0, per = 0;
      for (std::size_t b = 0; b < rp.va.size(); ++b) {
        const double sb = (f.mask[b].array() * (rp.va[b] - rp.ua[b]).array().square()).sum(), mb = f.mask[b].sum();
        num += rp.wa[b] * sb;
        den += mb;
        per += rp.wa[b] * sb / mb / double(rp.va.size());
      }
      const double expected = reduction == masked_mean_reduction::whole_batch ? num / den : per;
      EXPECT_NEAR(res.action, expected, 1e-12 * expected);
      EXPECT_NEAR(res.video, mean(rp.video_terms), 1e-12 * res.video);
      EXPECT_NEAR(res.total, res.video + res.action, 1e-12 * res.total);
      // The reference loss differs (it averages over the full tensor, masked entries included as 0 − v̂).
      const auto ref = f.step(seed, tc);
      EXPECT_GT(std::abs(ref.action - res.action), 1e-6 * res.action);
    }
  }
}

TEST(TrainingPolicies, MaskedMeanGradientsMatchCentralDifferences) {
  fixture f({true, false, true});
  masked_mean_masking mm;  // whole batch: the gradient of every sample depends on the whole mask
  for (const auto& tc0 : {training_config::legacy_joint(), training_config{}}) {
    auto tc = tc0;
    tc.lambda_video = 0.6;
    tc.lambda_action = 1.4;
    expect_gradients_match_central_differences(
        f, [&] { return f.step(7, tc, default_training_path<double>{}, mm).total; }, 2, 1e-6);
  }
}

// The reference masking through the generic MaskStrategy call equals the default (specialised) step,
// with and without teacher forcing; the default equals the explicit reference policies bit for bit.
TEST(TrainingPolicies, ReferenceThroughTheGenericPathEqualsTheDefault) {
  fixture f({true, false, true, true});
  for (const auto& tc0 : {training_config{}, training_config::legacy_joint()}) {
    auto tc = tc0;
    tc.lambda_action = 1.3;
    f.reg.zero_grad();
    const auto d = f.step(3, tc);
    const auto gd = f.grads();
    f.reg.zero_grad();
    pcg32 g(3);
    const auto e = mot_training_step(f.net, f.ws, f.batch(), f.sampler, f.sampler, f.weight, g, tc);
    EXPECT_EQ(d.total, e.total);
    const auto ge = f.grads();
    for (std::size_t i = 0; i < ge.size(); ++i) EXPECT_TRUE((ge[i].array() == gd[i].array()).all()) << f.reg[i].name;
    f.reg.zero_grad();
    const auto r = f.step(3, tc, default_training_path<double>{}, generic_reference{});
    EXPECT_NEAR(r.action, d.action, 1e-13 * d.action);
    EXPECT_NEAR(r.total, d.total, 1e-13 * d.total);
    const auto gr = f.grads();
    for (std::size_t i = 0; i < gr.size(); ++i)
      EXPECT_LE((gr[i] - gd[i]).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, gd[i].cwiseAbs().maxCoeff()))
          << f.reg[i].name;
  }
}

// The probability path is the step's: a trigonometric path, against a direct computation.
TEST(TrainingPolicies, PathIsAParameter) {
  fixture f({true, false, true});
  const auto tc = training_config::legacy_joint();
  const double h = 0.5 * std::numbers::pi;
  f.reg.zero_grad();
  const auto res = f.step(5, tc, trig_path{});
  const auto rp = f.replay_plain(
      5, trig_path::a, trig_path::b, [h](double s) { return -h * trig_path::b(s); },
      [h](double s) { return h * trig_path::a(s); }, true);
  double la = 0;
  for (std::size_t b = 0; b < rp.va.size(); ++b)
    la += rp.wa[b] * (rp.va[b] - rp.ua[b]).squaredNorm() / double(rp.va[b].size()) / double(rp.va.size());
  EXPECT_NEAR(res.action, la, 1e-12 * la);
  EXPECT_NEAR(res.video, mean(rp.video_terms), 1e-12 * res.video);
  EXPECT_GT(std::abs(res.action - f.step(5, tc).action), 1e-6 * la) << "differs from the linear path";
}

// A sample without video runs the MoT with zero video tokens: its action outputs equal the joint
// forward's with the video hidden, its gradients the joint backward's, and no video-expert
// parameter is reached; ∂L/∂text of the MoT backward matches central differences.
TEST(TrainingPolicies, MotWithoutVideoTokens) {
  fixture f({true});
  pcg32 g(9);
  const mat ya = test::random_matrix(g, f.ta, 4), yv = test::random_matrix(g, f.grid.tokens(), 3);
  const mat d_act = test::random_matrix(g, f.ta, 4);
  typename mot<double>::workspace w0, w1;
  const mask_matrix m0 = make_joint_mask(video_grid{}, f.ta, action_video_access::none);
  const mask_matrix m1 = make_joint_mask(f.grid, f.ta, action_video_access::none);
  mat none(0, 3), v0(f.ta, 4), vv(f.grid.tokens(), 3), v1(f.ta, 4);
  f.net.forward(w0, mot_inputs<double>{none, video_grid{}, 300.0, ya, 700.0, f.text[0], f.proprio[0], &m0}, none, v0);
  f.net.forward(w1, mot_inputs<double>{yv, f.grid, 300.0, ya, 700.0, f.text[0], f.proprio[0], &m1}, vv, v1);
  EXPECT_LT((v0 - v1).cwiseAbs().maxCoeff(), 1e-12);
  f.reg.zero_grad();
  mat dt0(f.text[0].rows(), f.cfg.text_dim);
  f.net.backward(w0, none, d_act, dt0);
  const auto g0 = f.grads();
  f.reg.zero_grad();
  mat dt1(f.text[0].rows(), f.cfg.text_dim);
  f.net.backward(w1, mat::Zero(f.grid.tokens(), 3), d_act, dt1);
  const auto g1 = f.grads();
  for (std::size_t i = 0; i < g0.size(); ++i) {
    if (f.reg[i].name.rfind("video.", 0) == 0) {
      EXPECT_TRUE((g0[i].array() == 0).all()) << f.reg[i].name << " reached without video";
    } else {
      EXPECT_GT(g0[i].cwiseAbs().maxCoeff(), 0.0) << f.reg[i].name;
      EXPECT_LT((g0[i] - g1[i]).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, g1[i].cwiseAbs().maxCoeff()))
          << f.reg[i].name;
    }
  }
  EXPECT_LT((dt0 - dt1).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, dt1.cwiseAbs().maxCoeff()));
  // ∂⟨d_act, v̂_a⟩/∂text by central differences, with and without video tokens.
  for (int with_video = 0; with_video < 2; ++with_video) {
    const mat& dt = with_video ? dt1 : dt0;
    mat text = f.text[0];
    typename mot<double>::workspace w;
    auto value = [&] {
      mat va(f.ta, 4), out_v(with_video ? f.grid.tokens() : 0, 3);
      if (with_video)
        f.net.forward(w, mot_inputs<double>{yv, f.grid, 300.0, ya, 700.0, text, f.proprio[0], &m1}, out_v, va);
      else
        f.net.forward(w, mot_inputs<double>{none, video_grid{}, 300.0, ya, 700.0, text, f.proprio[0], &m0}, out_v, va);
      return (va.array() * d_act.array()).sum();
    };
    for (index_t j = 0; j < text.size(); ++j) {
      const double v = text.data()[j], hh = 1e-6;
      text.data()[j] = v + hh;
      const double lp = value();
      text.data()[j] = v - hh;
      const double lm = value();
      text.data()[j] = v;
      EXPECT_NEAR(dt.data()[j], (lp - lm) / (2 * hh), 1e-7 * std::max(1.0, std::abs(dt.data()[j])));
    }
  }
}

// ∂L_total/∂text of every sample, from the step (teacher forcing on and off, a sample without video,
// texts of different lengths), against central differences of the step's total loss.
TEST(TrainingPolicies, TextGradientMatchesCentralDifferences) {
  fixture f({true, false, true});
  for (const auto& tc0 : {training_config{}, training_config::legacy_joint()}) {
    auto tc = tc0;
    tc.text_gradient = true;
    tc.lambda_video = 0.8;
    f.reg.zero_grad();
    f.step(13, tc);
    std::vector<mat> dt;
    for (std::size_t b = 0; b < 3; ++b) dt.push_back(f.ws.text_gradient(b));
    for (std::size_t b = 0; b < 3; ++b) {
      ASSERT_EQ(dt[b].rows(), f.text[b].rows());
      ASSERT_EQ(dt[b].cols(), f.cfg.text_dim);
      EXPECT_GT(dt[b].cwiseAbs().maxCoeff(), 0.0);
      for (index_t j = 0; j < f.text[b].size(); ++j) {
        const double v = f.text[b].data()[j], hh = 1e-6;
        f.text[b].data()[j] = v + hh;
        const double lp = f.step(13, tc).total;
        f.text[b].data()[j] = v - hh;
        const double lm = f.step(13, tc).total;
        f.text[b].data()[j] = v;
        const double num = (lp - lm) / (2 * hh);
        EXPECT_NEAR(dt[b].data()[j], num, 1e-6 * std::max(1e-2, std::abs(num))) << "sample " << b << " [" << j << "]";
      }
    }
  }
}

// A batch without video reaches no video-expert parameter: their gradients stay exactly zero, they are
// marked idle, and AdamW (with weight decay) leaves them bit for bit — while the action expert moves.
// zero_grad clears the flag; a batch with video, or an accumulated one, does not mark it.
TEST(TrainingPolicies, IdleVideoExpertGetsNoDecay) {
  fixture f({false, false});
  nn::adamw<double> opt(f.reg);
  ASSERT_GT(opt.config().weight_decay, 0.0);
  f.reg.zero_grad();
  const auto r = f.step(21, training_config{});
  EXPECT_FALSE(r.video_expert_reached);
  std::vector<mat> before;
  for (const auto& p : f.reg) before.push_back(p.value);
  std::size_t idle = 0;
  for (const auto& p : f.reg) {
    const bool video = p.name.rfind("video.", 0) == 0;
    EXPECT_EQ(p.idle, video) << p.name;
    if (video) {
      EXPECT_TRUE((p.grad.array() == 0).all()) << p.name;
    }
    idle += p.idle;
  }
  EXPECT_EQ(idle, f.net.video_parameters().size());
  opt.step(f.reg, 1e-2);
  for (std::size_t i = 0; i < f.reg.size(); ++i) {
    const auto& p = f.reg[i];
    if (p.idle) {
      EXPECT_TRUE((p.value.array() == before[i].array()).all()) << p.name << " moved";
      EXPECT_TRUE((opt.first_moment(i).array() == 0).all());
    } else {
      EXPECT_GT((p.value - before[i]).cwiseAbs().maxCoeff(), 0.0) << p.name;
    }
  }
  f.reg.zero_grad();
  for (const auto& p : f.reg) EXPECT_FALSE(p.idle);
  // Gradient accumulation: a batch with video, then one without, before the optimiser step.
  fixture h({true});
  h.reg.zero_grad();
  EXPECT_TRUE(h.step(22, training_config{}).video_expert_reached);
  for (const auto& p : h.reg) EXPECT_FALSE(p.idle) << p.name;
  h.has_video = {false};
  h.samples.clear();  // (a sample's views cannot be re-seated: a new one)
  h.samples.push_back(training_sample<double>{h.video[0].topRows(0), {}, false, h.action[0], h.mask[0], h.text[0],
                                              h.proprio[0]});
  EXPECT_FALSE(h.step(23, training_config{}).video_expert_reached);
  for (const auto& p : h.reg) {
    if (p.name.rfind("video.", 0) == 0) {
      EXPECT_FALSE(p.idle) << p.name << ": it has the first batch's gradient";
    }
  }
}

// Parameters frozen by name get no gradient from the step, are not updated (nor decayed) by AdamW and
// are left out of the gradient norm; the other gradients are those of the unfrozen step, bit for bit.
TEST(TrainingPolicies, FrozenParametersByName) {
  EXPECT_TRUE(nn::parameter_name_matches("video", "video.blocks.0.ffn.0.weight"));
  EXPECT_TRUE(nn::parameter_name_matches("video.head", "video.head.head.weight"));
  EXPECT_TRUE(nn::parameter_name_matches("action.blocks.*.ffn", "action.blocks.1.ffn.2.bias"));
  EXPECT_TRUE(nn::parameter_name_matches("*.modulation", "video.blocks.0.modulation"));
  EXPECT_TRUE(nn::parameter_name_matches("proprio_embedding.weight", "proprio_embedding.weight"));
  EXPECT_FALSE(nn::parameter_name_matches("action.blocks.1", "action.blocks.10.ffn.0.weight"));
  EXPECT_FALSE(nn::parameter_name_matches("video", "video_head.weight"));
  EXPECT_FALSE(nn::parameter_name_matches("proprio_embedding.w", "proprio_embedding.weight"));
  EXPECT_FALSE(nn::parameter_name_matches("*.ffn", "action.blocks.0.ffn_norm"));

  fixture f({true, false});
  f.reg.zero_grad();
  f.step(31, training_config{});
  const auto g_all = f.grads();
  const std::vector<std::string> patterns{"action.blocks.0", "video.head", "*.time_projection"};
  const std::size_t n = nn::freeze(f.reg, patterns);
  std::size_t frozen = 0;
  for (const auto& p : f.reg) frozen += p.frozen;
  EXPECT_EQ(n, frozen);
  EXPECT_GT(n, 10u);
  f.reg.zero_grad();
  f.step(31, training_config{});
  for (std::size_t i = 0; i < f.reg.size(); ++i) {
    const auto& p = f.reg[i];
    if (p.frozen) {
      EXPECT_TRUE((p.grad.array() == 0).all()) << p.name;
      EXPECT_GT(g_all[i].cwiseAbs().maxCoeff(), 0.0) << p.name << ": a gradient to withhold";
    } else {
      EXPECT_TRUE((p.grad.array() == g_all[i].array()).all()) << p.name;
    }
  }
  // The norm of the frozen gradients is not counted, even if some code accumulated one.
  const double norm = nn::grad_global_norm(f.reg);
  f.reg.get("video.head.head.weight").grad.setConstant(1.0);
  EXPECT_EQ(nn::grad_global_norm(f.reg), norm);
  std::vector<mat> before;
  for (const auto& p : f.reg) before.push_back(p.value);
  nn::adamw<double> opt(f.reg);
  opt.step(f.reg, 1e-2);
  for (std::size_t i = 0; i < f.reg.size(); ++i) {
    const auto& p = f.reg[i];
    if (p.frozen) {
      EXPECT_TRUE((p.value.array() == before[i].array()).all()) << p.name;
    } else {
      EXPECT_GT((p.value - before[i]).cwiseAbs().maxCoeff(), 0.0) << p.name;
    }
  }
  std::size_t block0 = 0;
  for (const auto& p : f.reg) block0 += p.name.rfind("action.blocks.0.", 0) == 0;
  EXPECT_EQ(nn::freeze(f.reg, {std::string("action.blocks.0")}, false), block0);
  EXPECT_FALSE(f.reg.get("action.blocks.0.ffn.0.weight").frozen);
  EXPECT_NE(test::error_of([&] {
              nn::freeze(f.reg, {std::string("action.blokcs.0")});
            }).find("the pattern 'action.blokcs.0' matches none of the"),
            std::string::npos);
}

// bf16 timesteps: round to nearest, ties to even, of float32(1000σ).
TEST(TrainingPolicies, Bfloat16Timesteps) {
  EXPECT_EQ(round_to_bfloat16(300.0), 300.0);   // 1.00101100b · 2^8 (7 fraction bits suffice)
  EXPECT_EQ(round_to_bfloat16(123.0), 123.0);   // 1.1110110b · 2^6
  EXPECT_EQ(round_to_bfloat16(777.7), 776.0);   // 2^9 · (1 + 66.425/128) → 66/128
  EXPECT_EQ(round_to_bfloat16(999.0), 1000.0);  // 2^9 · (1 + 121.75/128) → 122/128
  EXPECT_EQ(round_to_bfloat16(257.0), 256.0);   // a tie (1/256 = 0.5/128): to the even 0
  EXPECT_EQ(round_to_bfloat16(259.0), 260.0);   // a tie (1.5/128): to the even 2/128
  EXPECT_EQ(round_to_bfloat16(0.0), 0.0);
  EXPECT_EQ(round_to_bfloat16(1000.0), 1000.0);
  EXPECT_EQ(round_to_bfloat16(-777.7), -776.0);
  EXPECT_EQ(round_to_bfloat16(3.0e38), std::ldexp(1.0 + 98.0 / 128.0, 127));  // 2^127 · 1.7637.. → 1 + 98/128
  EXPECT_EQ(round_to_bfloat16(3.4e38), std::numeric_limits<double>::infinity());  // past bf16's max 3.39e38
  EXPECT_TRUE(std::isnan(round_to_bfloat16(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_EQ(model_timestep(0.7777, timestep_precision::bfloat16), 776.0);
  EXPECT_EQ(model_timestep(0.123, timestep_precision::bfloat16), 123.0);
  EXPECT_EQ(model_timestep(0.3, timestep_precision::bfloat16), 300.0);
  EXPECT_EQ(model_timestep(0.7777, timestep_precision::exact), 1000.0 * 0.7777);
  // Every bf16 between 1 and 1000 is exact, and every value rounds to one of its two neighbours.
  pcg32 g(3);
  for (int k = 0; k < 2000; ++k) {
    const double x = uniform(g, 1.0, 1000.0), r = round_to_bfloat16(x);
    const int e = std::ilogb(x);
    const double ulp = std::ldexp(1.0, e - 7);
    EXPECT_LE(std::abs(r - x), 0.5 * ulp + 1e-9) << x;
    EXPECT_EQ(round_to_bfloat16(r), r);
  }
}

TEST(TrainingPolicies, RejectsBadBatches) {
  fixture f({true, false});
  f.samples.pop_back();  // sample 1 again, with latents although it has no video
  f.samples.push_back(training_sample<double>{f.video[1], {}, false, f.action[1], f.mask[1], f.text[1], f.proprio[1]});
  EXPECT_NE(test::error_of([&] { f.step(1, training_config{}); }).find("has has_video = false but carries 8 latent rows"),
            std::string::npos);
  fixture h({true, true});
  pcg32 g(1);
  const mat longer = test::random_matrix(g, 4, 4);
  h.samples.pop_back();
  h.samples.push_back(
      training_sample<double>{h.video[1], h.grid, true, longer, longer.topRows(0), h.text[1], h.proprio[1]});
  EXPECT_NE(test::error_of([&] { h.step(1, training_config{}); }).find("every chunk of a batch has the T of sample 0"),
            std::string::npos);
}
