// SPDX-License-Identifier: BSD-3-Clause
// Time samplers against their analytic CDFs (Kolmogorov–Smirnov), ranges, conventions, pairs.
#include "error_of.hpp"
#include "wbwam/flow/time_sampler.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

namespace {

using wbwam::pcg32;

constexpr std::size_t n_draws = 40000;
// One-sample KS: P(sqrt(n) D > 1.63) ~ 1 % for a correct CDF (Smirnov's asymptotic distribution).
const double ks_critical_1pct = 1.63 / std::sqrt(double(n_draws));

template <class Sampler>
std::vector<double> draw(const Sampler& s, std::uint64_t seed, std::size_t n = n_draws) {
  using time_type = wbwam::flow_time<typename Sampler::convention>;
  std::vector<time_type> times(n);
  pcg32 g(seed);
  s.fill(g, std::span<time_type>(times));
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = times[i].value();
  return v;
}

/// D = sup_x |F_n(x) - F(x)| over the sorted sample.
template <class Cdf>
double ks_statistic(std::vector<double> x, Cdf&& cdf) {
  std::sort(x.begin(), x.end());
  const double n = double(x.size());
  double d = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double f = cdf(x[i]);
    d = std::max({d, f - double(i) / n, double(i + 1) / n - f});
  }
  return d;
}

template <class Sampler>
void expect_matches_cdf(const Sampler& s, std::uint64_t seed, const char* what) {
  const std::vector<double> x = draw(s, seed);
  const double d = ks_statistic(x, [&](double v) { return s.cdf(v); });
  EXPECT_LT(d, ks_critical_1pct) << what;
  for (double v : x) {
    ASSERT_GE(v, 0.0) << what;
    ASSERT_LE(v, 1.0) << what;
  }
}

TEST(time_sampler, shifted_uniform_matches_its_cdf) {
  expect_matches_cdf(wbwam::shifted_uniform_sampler(), 1, "shift 5");
  expect_matches_cdf(wbwam::shifted_uniform_sampler(3.0), 2, "shift 3");
  expect_matches_cdf(wbwam::shifted_uniform_sampler(0.5), 3, "shift 0.5");
}

TEST(time_sampler, uniform_logit_normal_and_beta_match_their_cdfs) {
  expect_matches_cdf(wbwam::uniform_sampler{}, 4, "uniform");
  expect_matches_cdf(wbwam::logit_normal_sampler(), 5, "logit-normal(0, 1)");
  expect_matches_cdf(wbwam::logit_normal_sampler(0.4, 1.7), 6, "logit-normal(0.4, 1.7)");
  expect_matches_cdf(wbwam::openpi_beta_sampler(), 7, "openpi beta");
  expect_matches_cdf(wbwam::gr00t_n16_beta_sampler(), 8, "gr00t n1.6 beta");
  expect_matches_cdf(wbwam::with_convention<wbwam::noise_at_one>(wbwam::gr00t_n16_beta_sampler()), 9,
                     "gr00t n1.6 beta as sigma");
  expect_matches_cdf(wbwam::scaled_beta_sampler<wbwam::noise_at_one>(2.0, 3.0, 1.0, 0.0), 10, "beta(2, 3)");
}

// The CDFs themselves against closed forms written here independently.
TEST(time_sampler, cdfs_match_closed_forms) {
  const double s = 5.0;
  const wbwam::shifted_uniform_sampler shifted(s);
  for (double x : {0.1, 0.5, 0.833333, 0.99}) {
    // P(s u / (1 + (s - 1) u) <= x) = P(u <= x / (s - (s - 1) x)).
    EXPECT_NEAR(shifted.cdf(x), x / (s - (s - 1) * x), 1e-15);
  }
  // The b.1 derived figures for s = 5: median ~ 0.833, P(sigma > 0.5) ~ 0.83, P(sigma < 0.1) ~ 0.022.
  EXPECT_NEAR(shifted.cdf(0.833), 0.5, 5e-3);
  EXPECT_NEAR(1.0 - shifted.cdf(0.5), 0.83, 5e-3);
  EXPECT_NEAR(shifted.cdf(0.1), 0.022, 5e-4);
  // openpi: tau = 0.001 + 0.999 B, B ~ Beta(1.5, 1) with CDF y^1.5.
  const auto openpi = wbwam::openpi_beta_sampler();
  for (double x : {0.01, 0.3, 0.5, 0.9}) EXPECT_NEAR(openpi.cdf(x), std::pow((x - 0.001) / 0.999, 1.5), 1e-12);
  EXPECT_EQ(openpi.cdf(0.0005), 0.0);
  // GR00T N1.6: t = 0.999 (1 - B): P(t <= x) = 1 - (1 - x / 0.999)^1.5.
  const auto gr00t = wbwam::gr00t_n16_beta_sampler();
  for (double x : {0.01, 0.3, 0.5, 0.9}) EXPECT_NEAR(gr00t.cdf(x), 1.0 - std::pow(1.0 - x / 0.999, 1.5), 1e-12);
  EXPECT_EQ(gr00t.cdf(0.9995), 1.0);
  // Beta(2, 3): 6x^2 - 8x^3 + 3x^4; Beta(1/2, 1/2): (2 / pi) asin(sqrt x).
  const wbwam::scaled_beta_sampler<wbwam::noise_at_one> b23(2.0, 3.0, 1.0, 0.0), arcsine(0.5, 0.5, 1.0, 0.0);
  for (double x : {0.05, 0.2, 0.45, 0.7, 0.95}) {
    EXPECT_NEAR(b23.cdf(x), 6 * x * x - 8 * x * x * x + 3 * x * x * x * x, 1e-12);
    EXPECT_NEAR(arcsine.cdf(x), 2.0 / std::numbers::pi * std::asin(std::sqrt(x)), 1e-12);
  }
  // Logit-normal(m, s): median at sigmoid(m); P(sigma <= sigmoid(m + s)) = Phi(1) = 0.841344746...
  const wbwam::logit_normal_sampler ln(0.4, 1.7);
  EXPECT_NEAR(ln.cdf(1.0 / (1.0 + std::exp(-0.4))), 0.5, 1e-14);
  EXPECT_NEAR(ln.cdf(1.0 / (1.0 + std::exp(-2.1))), 0.8413447460685429, 1e-12);
}

TEST(time_sampler, extreme_parameters_never_leave_the_unit_interval) {
  const std::vector<double> a = draw(wbwam::logit_normal_sampler(0.0, 40.0), 21);  // saturates to 0 and 1
  const std::vector<double> b = draw(wbwam::shifted_uniform_sampler(1e6), 22);
  const std::vector<double> c = draw(wbwam::shifted_uniform_sampler(1e-6), 23);
  const std::vector<double> d = draw(wbwam::scaled_beta_sampler<wbwam::noise_at_one>(0.05, 0.05, 1.0, 0.0), 24);
  for (const auto* v : {&a, &b, &c, &d})
    for (double x : *v) {
      ASSERT_GE(x, 0.0);
      ASSERT_LE(x, 1.0);
    }
  // The extremes really were reached: sigmoid rounds to exactly 1 above x ~ 36.7, and is below 1e-30 under x ~ -69.
  EXPECT_EQ(*std::max_element(a.begin(), a.end()), 1.0);
  EXPECT_LT(*std::min_element(a.begin(), a.end()), 1e-30);
}

// GR00T N1/N1.5: t = (s - Beta(1.5, 1)) / s with s = 0.999 is negative whenever Beta > 0.999
// (probability 1 - 0.999^1.5 ~ 0.0015). Regression: that formula does go below 0 with our
// generator, it could not even be held in a data_time, and the samplers we ship never do.
TEST(time_sampler, gr00t_n15_formula_goes_negative_ours_never_do) {
  pcg32 g(31);
  const double s = 0.999;
  std::size_t negatives = 0;
  double lowest = 1.0;
  for (std::size_t i = 0; i < n_draws; ++i) {
    const double t = (s - wbwam::beta(g, 1.5, 1.0)) / s;
    if (t < 0.0) ++negatives;
    lowest = std::min(lowest, t);
  }
  EXPECT_GT(negatives, 0u);
  // Expected count n (1 - 0.999^1.5) ~ 60; a loose 5-sigma window.
  EXPECT_NEAR(double(negatives), double(n_draws) * (1.0 - std::pow(0.999, 1.5)), 40.0);
  EXPECT_THROW((void)wbwam::data_time(lowest), wbwam::error);
  for (double v : draw(wbwam::gr00t_n16_beta_sampler(), 31)) ASSERT_GE(v, 0.0);
  for (double v : draw(wbwam::openpi_beta_sampler(), 31)) ASSERT_GE(v, 0.001 * (1 - 1e-12));
}

TEST(time_sampler, video_and_action_times_are_independent) {
  const wbwam::shifted_uniform_sampler video;
  const auto action = wbwam::with_convention<wbwam::noise_at_one>(wbwam::gr00t_n16_beta_sampler());
  pcg32 g(41);
  std::vector<double> v(n_draws), a(n_draws);
  for (std::size_t i = 0; i < n_draws; ++i) {
    const wbwam::video_action_sigma p = wbwam::sample_video_action(video, action, g);
    v[i] = p.video.value();
    a[i] = p.action.value();
  }
  EXPECT_LT(ks_statistic(v, [&](double x) { return video.cdf(x); }), ks_critical_1pct);
  EXPECT_LT(ks_statistic(a, [&](double x) { return action.cdf(x); }), ks_critical_1pct);
  double mv = 0, ma = 0;
  for (std::size_t i = 0; i < n_draws; ++i) mv += v[i], ma += a[i];
  mv /= double(n_draws);
  ma /= double(n_draws);
  double cov = 0, vv = 0, va = 0;
  for (std::size_t i = 0; i < n_draws; ++i) {
    cov += (v[i] - mv) * (a[i] - ma);
    vv += (v[i] - mv) * (v[i] - mv);
    va += (a[i] - ma) * (a[i] - ma);
  }
  EXPECT_LT(std::fabs(cov / std::sqrt(vv * va)), 4.0 / std::sqrt(double(n_draws)));  // 4 sigma under independence
  // Draw order is part of the contract: the video draw, then the action draw, from the same generator.
  pcg32 g1(5), g2(5);
  const wbwam::video_action_sigma p = wbwam::sample_video_action(video, action, g1);
  EXPECT_EQ(p.video, video.sample(g2));
  EXPECT_EQ(p.action, action.sample(g2));
  // Batch fill matches pairwise draws.
  std::vector<wbwam::sigma_time> bv(4), ba(4);
  pcg32 g3(6), g4(6);
  wbwam::fill_video_action(video, action, g3, std::span<wbwam::sigma_time>(bv), std::span<wbwam::sigma_time>(ba));
  for (std::size_t b = 0; b < 4; ++b) {
    const wbwam::video_action_sigma q = wbwam::sample_video_action(video, action, g4);
    EXPECT_EQ(bv[b], q.video);
    EXPECT_EQ(ba[b], q.action);
  }
  std::vector<wbwam::sigma_time> three(3);
  EXPECT_THROW(wbwam::fill_video_action(video, action, g3, std::span<wbwam::sigma_time>(bv),
                                        std::span<wbwam::sigma_time>(three)),
               wbwam::error);
}

TEST(time_sampler, same_seed_same_times) {
  EXPECT_EQ(draw(wbwam::shifted_uniform_sampler(), 77, 100), draw(wbwam::shifted_uniform_sampler(), 77, 100));
  EXPECT_NE(draw(wbwam::shifted_uniform_sampler(), 77, 100), draw(wbwam::shifted_uniform_sampler(), 78, 100));
}

using wbwam::test::error_of;

TEST(time_sampler, rejects_bad_parameters) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::string m = error_of([] { (void)wbwam::shifted_uniform_sampler(0.0); });
  EXPECT_NE(m.find("expected a finite shift > 0, got 0"), std::string::npos) << m;
  EXPECT_THROW((void)wbwam::shifted_uniform_sampler(-2.0), wbwam::error);
  EXPECT_THROW((void)wbwam::shifted_uniform_sampler(nan), wbwam::error);
  m = error_of([] { (void)wbwam::logit_normal_sampler(0.0, 0.0); });
  EXPECT_NE(m.find("expected a finite scale s > 0, got 0"), std::string::npos) << m;
  EXPECT_THROW((void)wbwam::logit_normal_sampler(nan, 1.0), wbwam::error);
  m = error_of([] { (void)wbwam::scaled_beta_sampler<wbwam::noise_at_one>(1.5, 1.0, 1.0, 0.001); });
  EXPECT_NE(m.find("offset + scale <= 1"), std::string::npos) << m;
  EXPECT_THROW((void)wbwam::scaled_beta_sampler<wbwam::noise_at_one>(0.0, 1.0, 1.0, 0.0), wbwam::error);
}

}  // namespace
