// SPDX-License-Identifier: BSD-3-Clause
// Video loss: excludes the conditioning frame 0, zero for samples without video, gradient checks.
#include "wbwam/masking/video_loss.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <span>
#include <unsupported/Eigen/AutoDiff>
#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/core/random.hpp"

namespace {
using namespace wbwam;
using EB = eigen_backend<double>;
using PB = plain_backend<double>;

struct video_batch {
  EB::tensor v_hat, u, grad;
  std::vector<double> w;
  std::array<bool, 4> has_video{true, false, true, true};
  explicit video_batch(pcg32& g, shape3 s = {4, 5, 12}) : v_hat(EB::make(s)), u(EB::make(s)), grad(EB::make(s)) {
    for (index_t i = 0; i < v_hat.data.size(); ++i) {
      v_hat.data.data()[i] = normal(g, 0, 1);
      u.data.data()[i] = normal(g, 0, 1);
    }
    for (index_t b = 0; b < s.batch; ++b) w.push_back(uniform(g, 0.3, 2.0));
  }
  double loss() {
    return video_loss<EB>(EB::view_of(std::as_const(v_hat)), EB::view_of(std::as_const(u)), has_video, w,
                          EB::view_of(grad));
  }
};

double hand_video_loss(const video_batch& f) {
  const shape3 s = f.v_hat.shape;
  double total = 0;
  for (index_t b = 0; b < s.batch; ++b) {
    if (!f.has_video[static_cast<std::size_t>(b)]) continue;
    double per = 0;
    for (index_t fr = 1; fr < s.horizon; ++fr)
      for (index_t k = 0; k < s.dim; ++k) {
        const double e = f.v_hat.data(b * s.horizon + fr, k) - f.u.data(b * s.horizon + fr, k);
        per += e * e;
      }
    total += f.w[static_cast<std::size_t>(b)] * per / static_cast<double>((s.horizon - 1) * s.dim);
  }
  return total / static_cast<double>(s.batch);
}

TEST(VideoLoss, MatchesAHandLoop) {
  pcg32 g(1);
  video_batch f(g);
  EXPECT_NEAR(f.loss(), hand_video_loss(f), 1e-14);
}

TEST(VideoLoss, PerturbingTheConditioningFrameChangesNothing) {
  pcg32 g(2);
  video_batch f(g);
  const double l0 = f.loss();
  const EB::tensor g0 = f.grad;
  for (index_t b = 0; b < 4; ++b)
    for (index_t k = 0; k < 12; ++k) {
      EB::at(EB::view_of(f.v_hat), b, 0, k) += 10.0;
      EB::at(EB::view_of(f.u), b, 0, k) -= 3.0;
    }
  EXPECT_EQ(f.loss(), l0);
  EXPECT_EQ(f.grad.data, g0.data);
  for (index_t b = 0; b < 4; ++b)
    for (index_t k = 0; k < 12; ++k) EXPECT_EQ(EB::at(EB::view_of(std::as_const(f.grad)), b, 0, k), 0.0);
}

TEST(VideoLoss, SamplesWithoutVideoContributeZero) {
  pcg32 g(3);
  video_batch f(g);
  f.has_video = {false, false, false, false};
  EXPECT_EQ(f.loss(), 0.0);
  EXPECT_TRUE((f.grad.data.array() == 0.0).all());
  // Sample 1 (no video) can hold anything without changing the loss.
  video_batch h(g);
  const double l0 = h.loss();
  EB::sample(EB::view_of(h.v_hat), 1).as_matrix().setConstant(1e3);
  EXPECT_EQ(h.loss(), l0);
  EXPECT_TRUE((EB::sample(EB::view_of(std::as_const(h.grad)), 1).as_matrix().array() == 0.0).all());
}

TEST(VideoLoss, GradientMatchesCentralDifferences) {
  pcg32 g(4);
  video_batch f(g);
  f.loss();
  const EB::tensor analytic = f.grad;
  for (index_t i = 0; i < f.v_hat.data.size(); i += 7) {
    double& v = f.v_hat.data.data()[i];
    const double v0 = v, h = 1e-5;
    v = v0 + h;
    const double lp = f.loss();
    v = v0 - h;
    const double lm = f.loss();
    v = v0;
    EXPECT_NEAR(analytic.data.data()[i], (lp - lm) / (2 * h), 1e-9) << "entry " << i;
  }
}

TEST(VideoLoss, PlainBackendAgrees) {
  pcg32 g(5);
  video_batch f(g);
  const double le = f.loss();
  const shape3 s = f.v_hat.shape;
  PB::tensor pv = PB::make(s), pu = PB::make(s), pg = PB::make(s);
  for (index_t i = 0; i < s.size(); ++i) {
    pv.values[static_cast<std::size_t>(i)] = f.v_hat.data.data()[i];
    pu.values[static_cast<std::size_t>(i)] = f.u.data.data()[i];
  }
  const double lp =
      video_loss<PB>(PB::view_of(std::as_const(pv)), PB::view_of(std::as_const(pu)), f.has_video, f.w, PB::view_of(pg));
  EXPECT_NEAR(le, lp, 1e-15);
  for (index_t i = 0; i < s.size(); ++i) EXPECT_EQ(pg.values[static_cast<std::size_t>(i)], f.grad.data.data()[i]);
}

TEST(VideoLoss, AutoDiffAndFloatInstantiations) {
  using ad = Eigen::AutoDiffScalar<Eigen::VectorXd>;
  using AB = eigen_backend<ad>;
  pcg32 g(7);
  const shape3 s{2, 3, 4};
  const int n = static_cast<int>(s.size());
  AB::tensor v = AB::make(s), u = AB::make(s), grad = AB::make(s);
  for (int i = 0; i < n; ++i) {
    v.data.data()[i] = ad(normal(g, 0, 1), n, i);
    u.data.data()[i] = ad(normal(g, 0, 1), Eigen::VectorXd::Zero(n));
    grad.data.data()[i] = ad(0.0, Eigen::VectorXd::Zero(n));
  }
  const std::vector<ad> w{ad(0.8, Eigen::VectorXd::Zero(n)), ad(1.1, Eigen::VectorXd::Zero(n))};
  const std::array<bool, 2> has{true, true};
  const ad l = video_loss<AB>(AB::view_of(std::as_const(v)), AB::view_of(std::as_const(u)), has, w, AB::view_of(grad));
  for (int i = 0; i < n; ++i) EXPECT_NEAR(l.derivatives()(i), grad.data.data()[i].value(), 1e-14) << i;

  using FB = eigen_backend<float>;
  FB::tensor fv = FB::make(s), fu = FB::make(s), fg = FB::make(s);
  double hand = 0;
  for (int i = 0; i < n; ++i) {
    fv.data.data()[i] = static_cast<float>(v.data.data()[i].value());
    fu.data.data()[i] = static_cast<float>(u.data.data()[i].value());
    const index_t frame = (i / 4) % 3, b = i / 12;
    const double e = double(fv.data.data()[i]) - double(fu.data.data()[i]);
    if (frame > 0) hand += (b == 0 ? 0.8 : 1.1) * e * e / (2.0 * 4.0) / 2.0;
  }
  const std::vector<float> fw{0.8f, 1.1f};
  const float lf =
      video_loss<FB>(FB::view_of(std::as_const(fv)), FB::view_of(std::as_const(fu)), has, fw, FB::view_of(fg));
  EXPECT_NEAR(lf, hand, 1e-5 * hand);
}

TEST(VideoLoss, BadInputIsAnError) {
  pcg32 g(6);
  video_batch one_frame(g, {4, 1, 12});
  EXPECT_THROW(one_frame.loss(), wbwam::error);
  video_batch f(g);
  std::array<bool, 3> short_flags{true, true, true};
  EXPECT_THROW(video_loss<EB>(EB::view_of(std::as_const(f.v_hat)), EB::view_of(std::as_const(f.u)), short_flags, f.w,
                              EB::view_of(f.grad)),
               wbwam::error);
  EB::tensor wrong = EB::make({4, 5, 11});
  EXPECT_THROW(video_loss<EB>(EB::view_of(std::as_const(f.v_hat)), EB::view_of(std::as_const(wrong)), f.has_video, f.w,
                              EB::view_of(f.grad)),
               wbwam::error);
  f.u.data(3, 2) = NAN;
  EXPECT_THROW(f.loss(), wbwam::error);
  f.u.data(3, 2) = 0;
  f.w.pop_back();
  EXPECT_THROW(f.loss(), wbwam::error);
}

}  // namespace
