// SPDX-License-Identifier: BSD-3-Clause
// Mask strategies: zeroed targets, losses vs independent hand loops, gradients vs central differences
// and vs Eigen::AutoDiffScalar, masked-mean Σ M = 0 handling, Eigen vs plain backend, rejections.
#include "wbwam/masking/strategies.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <span>
#include <unsupported/Eigen/AutoDiff>

#include "masking_support.hpp"
#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"

namespace {
using namespace wbwam;
using EB = eigen_backend<double>;
using PB = plain_backend<double>;
using batch = test::flow_batch<EB>;

// --- independent hand loops ------------------------------------------------------------------------
double hand_full_mean(const batch& f) {
  const shape3 s = f.y0.shape;
  double total = 0;
  for (index_t b = 0; b < s.batch; ++b) {
    double per = 0;
    for (index_t t = 0; t < s.horizon; ++t)
      for (index_t d = 0; d < s.dim; ++d) {
        const double e = EB::at(f.c(f.v_hat), b, t, d) - EB::at(f.c(f.u), b, t, d);
        per += e * e;
      }
    total += f.w[static_cast<std::size_t>(b)] * per / static_cast<double>(s.horizon * s.dim);
  }
  return total / static_cast<double>(s.batch);
}

double hand_masked_mean(const batch& f, masked_mean_reduction red, double eps = 0.0) {
  const shape3 s = f.y0.shape;
  double num = 0, den = 0, per_sample_total = 0;
  for (index_t b = 0; b < s.batch; ++b) {
    double nb = 0, db = 0;
    for (index_t t = 0; t < s.horizon; ++t)
      for (index_t d = 0; d < s.dim; ++d) {
        const double m = EB::at(f.c(f.mask), b, t, d);
        const double e = EB::at(f.c(f.v_hat), b, t, d) - EB::at(f.c(f.u), b, t, d);
        nb += m * e * e;
        db += m;
      }
    num += f.w[static_cast<std::size_t>(b)] * nb;
    den += db;
    if (db > 0) per_sample_total += f.w[static_cast<std::size_t>(b)] * nb / (db + eps);
  }
  if (red == masked_mean_reduction::whole_batch) return den > 0 ? num / (den + eps) : 0.0;
  return per_sample_total / static_cast<double>(s.batch);
}

template <class Strategy>
double loss_of(const Strategy& st, batch& f) {
  return st.template loss<EB>(f.c(f.v_hat), f.c(f.u), f.c(f.mask), std::span<const double>(f.w), f.m(f.grad));
}

/// ∂L/∂v̂ by central differences at `n` entries, compared with the analytic gradient.
template <class Strategy>
void expect_gradient_matches_fd(const Strategy& st, batch& f, int n, pcg32& g) {
  loss_of(st, f);
  const EB::tensor analytic = f.grad;
  const shape3 s = f.y0.shape;
  for (int k = 0; k < n; ++k) {
    const index_t b = static_cast<index_t>(uniform01(g) * static_cast<double>(s.batch));
    const index_t t = static_cast<index_t>(uniform01(g) * static_cast<double>(s.horizon));
    const index_t d = static_cast<index_t>(uniform01(g) * static_cast<double>(s.dim));
    double& v = EB::at(f.m(f.v_hat), b, t, d);
    const double v0 = v, h = 1e-5;
    v = v0 + h;
    const double lp = loss_of(st, f);
    v = v0 - h;
    const double lm = loss_of(st, f);
    v = v0;
    const double fd = (lp - lm) / (2 * h);
    EXPECT_NEAR(EB::at(EB::view_of(analytic), b, t, d), fd, 1e-9 + 1e-6 * std::abs(fd))
        << Strategy::name << " at [" << b << ", " << t << ", " << d << "]";
  }
  f.grad = analytic;
}

TEST(ReferenceMasking, ZeroesCleanNoisyAndTargetExactlyWhereMasked) {
  pcg32 g(1);
  batch f({4, 8, 96}, g, 0.3);
  const batch orig = f;
  reference_masking{}.prepare<EB>(f.m(f.y0), f.m(f.y_sigma), f.m(f.u), f.c(f.mask));
  for (index_t i = 0; i < f.y0.data.size(); ++i) {
    const bool valid = f.mask.data.data()[i] == 1.0;
    for (auto [now, before] : {std::pair{&f.y0, &orig.y0}, {&f.y_sigma, &orig.y_sigma}, {&f.u, &orig.u}}) {
      if (valid) {
        EXPECT_EQ(now->data.data()[i], before->data.data()[i]);
      } else {
        EXPECT_EQ(now->data.data()[i], 0.0);  // exactly zero, not small
      }
    }
  }
}

TEST(ReferenceMasking, LossIsTheFullTensorMeanAndGradientMatchesCentralDifferences) {
  pcg32 g(2);
  batch f({3, 5, 96}, g, 0.4);
  const reference_masking st;
  st.prepare<EB>(f.m(f.y0), f.m(f.y_sigma), f.m(f.u), f.c(f.mask));
  EXPECT_NEAR(loss_of(st, f), hand_full_mean(f), 1e-13);
  // Padded dims (u = 0) still carry gradient 2·w·v̂/N: the reference trains them to zero velocity.
  const double n = 3.0 * 5 * 96;
  for (index_t b = 0; b < 3; ++b)
    for (index_t d = 0; d < 96; ++d)
      if (EB::at(f.c(f.mask), b, 1, d) == 0.0) {
        EXPECT_NEAR(EB::at(f.c(f.grad), b, 1, d), 2 * f.w[b] * EB::at(f.c(f.v_hat), b, 1, d) / n, 1e-15);
      }
  expect_gradient_matches_fd(st, f, 60, g);
}

TEST(NoMasking, LeavesInputsAloneAndIsThePlainMean) {
  pcg32 g(3);
  batch f({2, 4, 10}, g, 0.5);
  const batch orig = f;
  const no_masking st;
  st.prepare<EB>(f.m(f.y0), f.m(f.y_sigma), f.m(f.u), f.c(f.mask));
  EXPECT_EQ(f.y0.data, orig.y0.data);
  EXPECT_EQ(f.u.data, orig.u.data);
  EXPECT_NEAR(loss_of(st, f), hand_full_mean(f), 1e-13);
  expect_gradient_matches_fd(st, f, 30, g);
  EB::at(f.m(f.mask), 0, 0, 0) = 0.5;  // values ignored: no error
  EXPECT_NO_THROW(loss_of(st, f));
}

TEST(MaskedMean, WholeBatchAndPerSampleMatchHandLoopsWithExactZeroGradientWhereMasked) {
  pcg32 g(4);
  for (auto red : {masked_mean_reduction::whole_batch, masked_mean_reduction::per_sample}) {
    for (double eps : {0.0, 1e-6}) {
      batch f({4, 6, 20}, g, 0.45);
      masked_mean_masking st;
      st.reduction = red;
      st.eps = eps;
      const batch orig = f;
      st.prepare<EB>(f.m(f.y0), f.m(f.y_sigma), f.m(f.u), f.c(f.mask));
      EXPECT_EQ(f.y_sigma.data, orig.y_sigma.data) << "GR00T style does not zero inputs by default";
      EXPECT_NEAR(loss_of(st, f), hand_masked_mean(f, red, eps), 1e-13);
      for (index_t i = 0; i < f.grad.data.size(); ++i)
        if (f.mask.data.data()[i] == 0.0) {
          EXPECT_EQ(f.grad.data.data()[i], 0.0);
        }
      expect_gradient_matches_fd(st, f, 40, g);
    }
  }
  batch f({2, 3, 4}, g, 0.5);
  masked_mean_masking zi;
  zi.zero_inputs = true;
  zi.prepare<EB>(f.m(f.y0), f.m(f.y_sigma), f.m(f.u), f.c(f.mask));
  for (index_t i = 0; i < f.mask.data.size(); ++i)
    if (f.mask.data.data()[i] == 0.0) {
      EXPECT_EQ(f.y_sigma.data.data()[i], 0.0);
    }
}

TEST(MaskedMean, AnAllZeroMaskGivesZeroLossAndZeroGradient) {
  pcg32 g(5);
  batch f({3, 4, 8}, g, 0.3);
  masked_mean_masking whole;
  f.mask.data.setZero();
  f.grad.data.setConstant(7.0);
  EXPECT_EQ(loss_of(whole, f), 0.0);
  EXPECT_TRUE((f.grad.data.array() == 0.0).all());

  // Per sample: sample 1 has no valid entry, it contributes 0 but still counts in 1/B.
  batch p({3, 4, 8}, g, 0.3);
  EB::sample(p.m(p.mask), 1).as_matrix().setZero();
  masked_mean_masking per;
  per.reduction = masked_mean_reduction::per_sample;
  p.grad.data.setConstant(7.0);
  const double l = loss_of(per, p);
  EXPECT_TRUE(std::isfinite(l));
  EXPECT_NEAR(l, hand_masked_mean(p, masked_mean_reduction::per_sample), 1e-13);
  EXPECT_TRUE((EB::sample(p.c(p.grad), 1).as_matrix().array() == 0.0).all());
}

TEST(Strategies, EigenAndPlainBackendsAgree) {
  pcg32 g(6);
  const shape3 s{3, 7, 96};
  batch f(s, g, 0.35);
  test::flow_batch<PB> p(s, g, 0.0);
  auto copy_in = [](const EB::tensor& from, PB::tensor& to) {
    for (index_t i = 0; i < from.data.size(); ++i) to.values[static_cast<std::size_t>(i)] = from.data.data()[i];
  };
  for (auto [e, q] : {std::pair{&f.y0, &p.y0},
                      {&f.eps, &p.eps},
                      {&f.y_sigma, &p.y_sigma},
                      {&f.u, &p.u},
                      {&f.v_hat, &p.v_hat},
                      {&f.mask, &p.mask}})
    copy_in(*e, *q);
  p.w = f.w;
  auto run = [&](const auto& st) {
    batch fe = f;
    test::flow_batch<PB> pe = p;
    st.template prepare<EB>(fe.m(fe.y0), fe.m(fe.y_sigma), fe.m(fe.u), fe.c(fe.mask));
    st.template prepare<PB>(pe.m(pe.y0), pe.m(pe.y_sigma), pe.m(pe.u), pe.c(pe.mask));
    const double le = loss_of(st, fe);
    const double lp =
        st.template loss<PB>(pe.c(pe.v_hat), pe.c(pe.u), pe.c(pe.mask), std::span<const double>(pe.w), pe.m(pe.grad));
    EXPECT_NEAR(le, lp, 1e-13 * (1 + std::abs(le)));
    for (index_t i = 0; i < s.size(); ++i) {
      EXPECT_NEAR(fe.grad.data.data()[i], pe.grad.values[static_cast<std::size_t>(i)], 1e-15);
      EXPECT_EQ(fe.u.data.data()[i], pe.u.values[static_cast<std::size_t>(i)]);
    }
  };
  run(reference_masking{});
  run(masked_mean_masking{});
  run(masked_mean_masking{masked_mean_reduction::per_sample, 0.0, true});
  run(no_masking{});
}

TEST(Strategies, FloatInstantiation) {
  using FB = eigen_backend<float>;
  pcg32 g(7);
  test::flow_batch<FB> f({2, 4, 96}, g, 0.3);
  reference_masking{}.prepare<FB>(f.m(f.y0), f.m(f.y_sigma), f.m(f.u), f.c(f.mask));
  const float l =
      reference_masking{}.loss<FB>(f.c(f.v_hat), f.c(f.u), f.c(f.mask), std::span<const float>(f.w), f.m(f.grad));
  double hand = 0;
  for (index_t b = 0; b < 2; ++b) {
    double per = 0;
    for (index_t t = 0; t < 4; ++t)
      for (index_t d = 0; d < 96; ++d) {
        const double e = double(FB::at(f.c(f.v_hat), b, t, d)) - double(FB::at(f.c(f.u), b, t, d));
        per += e * e;
      }
    hand += double(f.w[b]) * per / (4 * 96);
  }
  EXPECT_NEAR(l, hand / 2, 1e-5 * hand);
}

TEST(Strategies, AutoDiffLossDerivativesEqualTheGradientOutput) {
  using ad = Eigen::AutoDiffScalar<Eigen::VectorXd>;
  using AB = eigen_backend<ad>;
  pcg32 g(8);
  const shape3 s{2, 3, 4};
  const int n = static_cast<int>(s.size());
  AB::tensor v_hat = AB::make(s), u = AB::make(s), mask = AB::make(s), grad = AB::make(s);
  for (int i = 0; i < n; ++i) {
    v_hat.data.data()[i] = ad(normal(g, 0, 1), n, i);  // seed ∂/∂v̂_i
    u.data.data()[i] = ad(normal(g, 0, 1), Eigen::VectorXd::Zero(n));
    mask.data.data()[i] = ad(uniform01(g) < 0.4 ? 0.0 : 1.0, Eigen::VectorXd::Zero(n));
    grad.data.data()[i] = ad(0.0, Eigen::VectorXd::Zero(n));
  }
  const std::vector<ad> w{ad(0.7, Eigen::VectorXd::Zero(n)), ad(1.3, Eigen::VectorXd::Zero(n))};
  auto check = [&](const auto& st) {
    const ad l = st.template loss<AB>(AB::view_of(v_hat), AB::view_of(u), AB::view_of(mask), std::span<const ad>(w),
                                      AB::view_of(grad));
    for (int i = 0; i < n; ++i)
      EXPECT_NEAR(l.derivatives()(i), grad.data.data()[i].value(), 1e-14)
          << std::remove_cvref_t<decltype(st)>::name << " entry " << i;
  };
  check(reference_masking{});
  check(masked_mean_masking{});
  check(masked_mean_masking{masked_mean_reduction::per_sample, 0.0, false});
}

TEST(Strategies, BadInputIsAnError) {
  pcg32 g(9);
  batch f({2, 3, 8}, g, 0.3);
  const reference_masking st;
  auto expect_error = [](auto&& call, const char* needle) {
    try {
      call();
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const wbwam::error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  EB::tensor wrong = EB::make({2, 3, 9});
  expect_error([&] { st.loss<EB>(f.c(f.v_hat), f.c(f.u), EB::view_of(std::as_const(wrong)), f.w, f.m(f.grad)); },
               "action loss mask: expected shape [2, 3, 8], got [2, 3, 9]");
  expect_error([&] { st.loss<EB>(f.c(f.v_hat), EB::view_of(std::as_const(wrong)), f.c(f.mask), f.w, f.m(f.grad)); },
               "target u");
  expect_error([&] { st.loss<EB>(f.c(f.v_hat), f.c(f.u), f.c(f.mask), f.w, EB::view_of(wrong)); }, "gradient");
  expect_error([&] { st.prepare<EB>(f.m(f.y0), EB::view_of(wrong), f.m(f.u), f.c(f.mask)); }, "y_sigma");
  for (double bad : {0.5, 2.0, -1.0, double(NAN)}) {
    batch h = f;
    EB::at(h.m(h.mask), 1, 2, 3) = bad;
    expect_error([&] { st.loss<EB>(h.c(h.v_hat), h.c(h.u), h.c(h.mask), h.w, h.m(h.grad)); }, "0 or 1");
    expect_error([&] { st.prepare<EB>(h.m(h.y0), h.m(h.y_sigma), h.m(h.u), h.c(h.mask)); }, "0 or 1");
    expect_error([&] { masked_mean_masking{}.loss<EB>(h.c(h.v_hat), h.c(h.u), h.c(h.mask), h.w, h.m(h.grad)); },
                 "at [1, 2, 3]");
    expect_error([&] { zero_masked<EB>(h.m(h.y0), h.c(h.mask)); }, "0 or 1");
  }
  {
    batch h = f;
    EB::at(h.m(h.v_hat), 0, 1, 2) = NAN;
    expect_error([&] { st.loss<EB>(h.c(h.v_hat), h.c(h.u), h.c(h.mask), h.w, h.m(h.grad)); },
                 "v_hat: expected finite values, got nan at [0, 1, 2]");
    EB::at(h.m(h.v_hat), 0, 1, 2) = 0;
    EB::at(h.m(h.y0), 1, 0, 0) = INFINITY;
    expect_error([&] { st.prepare<EB>(h.m(h.y0), h.m(h.y_sigma), h.m(h.u), h.c(h.mask)); }, "clean action y0");
  }
  std::vector<double> short_w{1.0};
  expect_error([&] { st.loss<EB>(f.c(f.v_hat), f.c(f.u), f.c(f.mask), short_w, f.m(f.grad)); },
               "per sample: expected 2, got 1");
  std::vector<double> neg_w{1.0, -0.1};
  expect_error([&] { st.loss<EB>(f.c(f.v_hat), f.c(f.u), f.c(f.mask), neg_w, f.m(f.grad)); }, ">= 0");
  masked_mean_masking bad_eps;
  bad_eps.eps = -1;
  expect_error([&] { bad_eps.loss<EB>(f.c(f.v_hat), f.c(f.u), f.c(f.mask), f.w, f.m(f.grad)); }, "eps");
  EB::tensor empty = EB::make({0, 3, 8});
  expect_error(
      [&] {
        st.loss<EB>(EB::view_of(std::as_const(empty)), EB::view_of(std::as_const(empty)),
                    EB::view_of(std::as_const(empty)), std::span<const double>(), EB::view_of(empty));
      },
      "non-empty");
}

TEST(Strategies, ZeroMaskedReZeroesInferenceState) {
  pcg32 g(10);
  batch f({2, 4, 96}, g, 0.5);
  EB::tensor x = f.v_hat;
  zero_masked<EB>(EB::view_of(x), f.c(f.mask));
  for (index_t i = 0; i < x.data.size(); ++i)
    EXPECT_EQ(x.data.data()[i], f.mask.data.data()[i] == 0.0 ? 0.0 : f.v_hat.data.data()[i]);
}

}  // namespace
