// SPDX-License-Identifier: BSD-3-Clause
// The MoT's action velocity as a differentiable field (deploy/mot_action_field.hpp): its VJP — the
// action expert's backward taken to the noisy action input (mot::backward_action_input) — against
// central finite differences on a tiny model, without video and with the clean frame 0; the
// parameter gradients equal the plain backward's; the guided chunk pipeline on a tiny float MoT.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "tiny_mot.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/deploy/chunk_guidance.hpp"
#include "wbwam/deploy/mot_action_field.hpp"

namespace {

using namespace wbwam;
using deploy::mot_action_field;

template <class Scalar>
void fill_normal(nn::matrix<Scalar>& m, pcg32& g, double scale = 1.0) {
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = Scalar(scale * standard_normal(g));
}

// eᵀ v(x) of the field at (x, σ)
double projected(mot_action_field<double>& f, const nn::matrix<double>& x, double sigma, const nn::matrix<double>& e) {
  using Bd = eigen_backend<double>;
  nn::matrix<double> v(x.rows(), x.cols());
  const shape3 sh{1, x.rows(), x.cols()};
  f(Bd::const_view(x.data(), sh), sigma, Bd::map(v.data(), sh));
  return e.cwiseProduct(v).sum();
}

void check_vjp(bool with_frame0) {
  using Bd = eigen_backend<double>;
  nn::parameter_registry<double> reg;
  const auto cfg = test::tiny_mot_config(4);
  model::mot<double> net(reg, cfg);
  pcg32 g(11);
  net.init_default(g);
  for (auto& p : reg) fill_normal(p.value, g, 0.3);  // every parameter non-zero (adaLN-Zero would hide paths)
  const index_t T = 5;
  nn::matrix<double> text(3, cfg.text_dim), proprio(1, cfg.proprio_dim), frame0(4, cfg.latent_channels);
  fill_normal(text, g);
  fill_normal(proprio, g);
  fill_normal(frame0, g);
  mot_action_field<double> f(net);
  if (with_frame0)
    f.set_observation(frame0, model::video_grid{1, 2, 2}, text, proprio);
  else
    f.set_observation(text, proprio);
  nn::matrix<double> x(T, cfg.action_channels), e(T, cfg.action_channels), v(T, cfg.action_channels),
      u(T, cfg.action_channels);
  fill_normal(x, g);
  fill_normal(e, g);
  const double sigma = 0.6;
  const shape3 sh{1, T, cfg.action_channels};
  f(Bd::const_view(x.data(), sh), sigma, Bd::map(v.data(), sh));
  f.vjp(Bd::const_view(e.data(), sh), Bd::map(u.data(), sh));
  // Every entry of (∂v/∂x)ᵀ e against the central difference of eᵀ v along that entry.
  const double h = 1e-5;
  double worst = 0, scale = 0;
  for (index_t i = 0; i < x.size(); ++i) {
    nn::matrix<double> xp = x, xm = x;
    xp.data()[i] += h;
    xm.data()[i] -= h;
    const double fd = (projected(f, xp, sigma, e) - projected(f, xm, sigma, e)) / (2 * h);
    worst = std::max(worst, std::abs(fd - u.data()[i]));
    scale = std::max(scale, std::abs(fd));
  }
  EXPECT_GT(scale, 1e-3);  // the field does depend on x
  EXPECT_LT(worst, 1e-6 * std::max(1.0, scale)) << "worst |VJP − FD| " << worst << " of scale " << scale;
}

TEST(MotActionField, VjpAgainstFiniteDifferencesNoVideo) { check_vjp(false); }
TEST(MotActionField, VjpAgainstFiniteDifferencesFirstFrame) { check_vjp(true); }

TEST(MotActionField, BackwardActionInputKeepsTheParameterGradients) {
  nn::parameter_registry<double> reg;
  const auto cfg = test::tiny_mot_config(4);
  model::mot<double> net(reg, cfg);
  pcg32 g(3);
  net.init_default(g);
  for (auto& p : reg) fill_normal(p.value, g, 0.3);
  nn::matrix<double> text(2, cfg.text_dim), proprio(1, cfg.proprio_dim), x(4, cfg.action_channels),
      e(4, cfg.action_channels), v(4, cfg.action_channels), d_in(4, cfg.action_channels),
      no_video(0, cfg.latent_channels), vv(0, cfg.latent_channels);
  for (auto* m : {&text, &proprio, &x, &e}) fill_normal(*m, g);
  const auto mask = model::make_joint_mask(model::video_grid{}, 4, model::action_video_access::none);
  typename model::mot<double>::workspace ws;
  const model::mot_inputs<double> in{no_video, model::video_grid{}, 0.0, x, 400.0, text, proprio, &mask};
  net.forward(ws, in, vv, v);
  reg.zero_grad();
  net.backward(ws, vv, e);
  std::vector<nn::matrix<double>> plain;
  for (auto& p : reg) plain.push_back(p.grad);
  reg.zero_grad();
  net.backward_action_input(ws, vv, e, d_in);
  std::size_t k = 0;
  for (auto& p : reg) EXPECT_EQ(p.grad, plain[k++]) << p.name;
  EXPECT_TRUE(d_in.allFinite());
  EXPECT_GT(d_in.cwiseAbs().maxCoeff(), 0.0);
  nn::matrix<double> wrong(3, cfg.action_channels);
  EXPECT_THROW(net.backward_action_input(ws, vv, e, wrong), wbwam::error);
}

// The guided pipeline on a tiny float MoT (action_channels 96, the chunk layout): consecutive
// requests see different proprio (the robot moved), so the chunks disagree at the boundary;
// guidance toward the previous chunk shrinks the jump. Deterministic (fixed weights, fixed seed).
TEST(MotActionField, GuidedChunksOfATinyMot) {
  nn::parameter_registry<float> reg;
  const auto cfg = test::tiny_mot_config(96);
  model::mot<float> net(reg, cfg);
  pcg32 g(5);
  net.init_default(g);
  nn::matrix<float> text(3, cfg.text_dim), p1(1, cfg.proprio_dim), p2(1, cfg.proprio_dim);
  for (auto* m : {&text, &p1, &p2}) fill_normal(*m, g);
  auto run = [&](auto& src, mot_action_field<float>& f) {
    deploy::chunk_buffer c1, c2;
    f.set_observation(text, p1);
    src(1, c1);
    f.set_observation(text, p2);
    src(2, c2);
    EXPECT_TRUE(c2.allFinite());
    return std::sqrt((c2.row(0) - c1.row(19)).squaredNorm() / 96.0);
  };
  mot_action_field<float> f_plain(net), f_guided(net);
  auto ref_field = [](mot_action_field<float>& f) {
    struct ref {
      mot_action_field<float>* f;
      void operator()(eigen_backend<float>::const_view x, double s, eigen_backend<float>::view v) { (*f)(x, s, v); }
      void vjp(eigen_backend<float>::const_view e, eigen_backend<float>::view o) { f->vjp(e, o); }
    };
    return ref{&f};
  };
  deploy::flow_chunk_source free_src(ref_field(f_plain));
  deploy::guided_chunk_source guided_src(ref_field(f_guided), deploy::guidance_config{});
  const double without = run(free_src, f_plain);
  const double with = run(guided_src, f_guided);
  std::printf("tiny MoT boundary jump RMS: %.4f free, %.4f guided\n", without, with);
  EXPECT_GT(without, 0.0);
  EXPECT_LT(with, without);
  // After the warm-up at this shape, a guided chunk allocates nothing.
  deploy::chunk_buffer c3;
  const long n = test::allocations_during([&] { guided_src(3, c3); });
  EXPECT_EQ(n, 0);
}

}  // namespace
