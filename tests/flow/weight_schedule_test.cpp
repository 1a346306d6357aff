// SPDX-License-Identifier: BSD-3-Clause
// Loss weights and inference schedules against the values printed in flow-matching.md b.1
// (written into this file) and against exact closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "error_of.hpp"
#include "wbwam/flow/loss_weight.hpp"
#include "wbwam/flow/schedule.hpp"

namespace {

using wbwam::sigma_time;

using wbwam::test::error_of;

// --- loss weight -------------------------------------------------------------------------------

TEST(gaussian_bump_weight, grid_constants) {
  const wbwam::gaussian_bump_weight w;
  // The grid contains t = 1000 (k = 0) where g = exp(-2 (1/2)^2) = exp(-1/2), the bump's minimum on [0, 1000].
  EXPECT_NEAR(w.y_min(), std::exp(-0.5), 1e-15);
  EXPECT_NEAR(w.y_min(), 0.60653, 1e-6);      // printed in b.1
  EXPECT_NEAR(w.normalizer(), 0.1895, 5e-5);  // printed in b.1 as Z ~ 0.1895
}

TEST(gaussian_bump_weight, printed_values) {
  const wbwam::gaussian_bump_weight w;
  // b.1 (derived): w(0) = 0, w(0.1) = 0.63, w(0.25) = 1.46, w(0.5) = 2.08, w(0.75) = 1.46, w(0.9) = 0.63, w(1) = 0.
  EXPECT_NEAR(w(sigma_time(0.0)), 0.0, 1e-12);
  EXPECT_NEAR(w(sigma_time(1.0)), 0.0, 1e-12);
  EXPECT_NEAR(w(sigma_time(0.1)), 0.63, 5e-3);
  EXPECT_NEAR(w(sigma_time(0.25)), 1.46, 5e-3);
  EXPECT_NEAR(w(sigma_time(0.5)), 2.08, 5e-3);
  EXPECT_NEAR(w(sigma_time(0.75)), 1.46, 5e-3);
  EXPECT_NEAR(w(sigma_time(0.9)), 0.63, 5e-3);
  // Closed form at the peak: (1 - exp(-1/2)) / (Z + 1e-10).
  EXPECT_NEAR(w(sigma_time(0.5)), (1.0 - std::exp(-0.5)) / (w.normalizer() + 1e-10), 1e-12);
}

TEST(gaussian_bump_weight, is_symmetric_nonnegative_and_has_mean_one_on_its_grid) {
  const wbwam::gaussian_bump_weight w;
  for (int i = 0; i <= 100; ++i) {
    const double s = i / 100.0;
    EXPECT_NEAR(w(sigma_time(s)), w(sigma_time(1.0 - s)), 1e-12) << s;
    EXPECT_GE(w(sigma_time(s)), 0.0);
  }
  // Normalised so that the mean weight over the training grid t_k = 1000 phi_5(1 - k/1000) is 1 (up to the 1e-10).
  long double total = 0;
  for (int k = 0; k < 1000; ++k) {
    const long double u = 1.0L - k / 1000.0L;
    total += w(sigma_time(double(5 * u / (1 + 4 * u))));
  }
  EXPECT_NEAR(double(total / 1000), 1.0, 1e-8);
}

TEST(gaussian_bump_weight, z_recomputed_independently) {
  // Z = mean_k (g(t_k) - y_min), evaluated here in long double from the b.1 definition.
  long double z = 0;
  for (int k = 0; k < 1000; ++k) {
    const long double u = 1.0L - k / 1000.0L;
    const long double t = 1000.0L * 5 * u / (1 + 4 * u);
    const long double x = (t - 500) / 1000;
    z += std::exp(-2 * x * x) - std::exp(-0.5L);
  }
  EXPECT_NEAR(wbwam::gaussian_bump_weight().normalizer(), double(z / 1000), 1e-12);
}

TEST(uniform_weight, is_one) {
  for (double s : {0.0, 0.3, 1.0}) EXPECT_EQ(wbwam::uniform_weight{}(sigma_time(s)), 1.0);
}

TEST(gaussian_bump_weight, rejects_bad_parameters) {
  std::string m = error_of([] { (void)wbwam::gaussian_bump_weight(0.0); });
  EXPECT_NE(m.find("expected a finite shift > 0, got 0"), std::string::npos) << m;
  m = error_of([] { (void)wbwam::gaussian_bump_weight(5.0, 0); });
  EXPECT_NE(m.find("expected a grid size > 0, got 0"), std::string::npos) << m;
}

// --- schedules ---------------------------------------------------------------------------------

TEST(shifted_schedule, matches_the_printed_n20_grid) {
  // b.1 (derived), N = 20, s = 5, printed to 3 digits (so within half a unit, 5e-4).
  const std::vector<double> printed{1,    .990, .978, .966, .952, .938, .921, .903, .882, .859, .833,
                                    .804, .769, .729, .682, .625, .556, .469, .357, .208, 0};
  const wbwam::shifted_schedule s;  // defaults N = 20, s = 5
  ASSERT_EQ(s.steps(), 20u);
  for (std::size_t k = 0; k <= 20; ++k) EXPECT_NEAR(s.sigma(k), printed[k], 5e-4 + 1e-12) << k;
  EXPECT_NEAR(s.sigma(19) - s.sigma(20), 0.208, 5e-4);  // "the last step is a jump of 0.208"
}

TEST(shifted_schedule, matches_the_printed_n10_grid) {
  const std::vector<double> printed{1, .978, .952, .921, .882, .833, .769, .682, .556, .357, 0};
  const wbwam::shifted_schedule s(10);
  for (std::size_t k = 0; k <= 10; ++k) EXPECT_NEAR(s.sigma(k), printed[k], 5e-4 + 1e-12) << k;
}

TEST(shifted_schedule, equals_the_closed_form) {
  // phi_s(1 - k/N) = s (N - k) / (N + (s - 1)(N - k)), a rational in k.
  for (std::size_t n : {1u, 2u, 10u, 20u, 64u})
    for (double shift : {1.0, 3.0, 5.0, 7.5}) {
      const wbwam::shifted_schedule s(n, shift);
      for (std::size_t k = 0; k <= n; ++k) {
        const double m = double(n - k);
        EXPECT_NEAR(s.sigma(k), shift * m / (double(n) + (shift - 1) * m), 1e-12);
        if (k < n) {
          EXPECT_NEAR(s.timestep(k), 1000.0 * s.sigma(k), 1e-9);
        }
      }
      EXPECT_EQ(s.sigma(0), 1.0);
      EXPECT_EQ(s.sigma(n), 0.0);
    }
  // Exact points: phi_5(1/2) = 5/6, phi_5(1/4) = 5/8, phi_5(3/4) = 15/16.
  const wbwam::shifted_schedule s20;
  EXPECT_NEAR(s20.sigma(10), 5.0 / 6.0, 1e-12);
  EXPECT_NEAR(s20.sigma(15), 5.0 / 8.0, 1e-12);
  EXPECT_NEAR(s20.sigma(5), 15.0 / 16.0, 1e-12);
  EXPECT_NEAR(wbwam::shift_map(0.5, 5.0), 5.0 / 6.0, 1e-15);
  EXPECT_NEAR(wbwam::inverse_shift_map(5.0 / 6.0, 5.0), 0.5, 1e-15);
}

TEST(shifted_schedule, sigma_shift_overrides_shift) {
  const wbwam::shifted_schedule overridden(10, 5.0, 3.0), direct(10, 3.0);
  EXPECT_EQ(overridden.shift(), 3.0);
  for (std::size_t k = 0; k <= 10; ++k) EXPECT_EQ(overridden.sigma(k), direct.sigma(k));
}

TEST(linear_schedule, is_one_minus_k_over_n) {
  const wbwam::linear_schedule s(8);
  for (std::size_t k = 0; k <= 8; ++k) EXPECT_NEAR(s.sigma(k), 1.0 - k / 8.0, 1e-15);
  EXPECT_EQ(s.sigma(8), 0.0);
  EXPECT_EQ(s.timestep(2), 750.0);
}

TEST(schedules, reject_bad_parameters) {
  std::string m = error_of([] { (void)wbwam::shifted_schedule(0); });
  EXPECT_NE(m.find("expected at least 1 step, got 0"), std::string::npos) << m;
  m = error_of([] { (void)wbwam::shifted_schedule(20, 0.0); });
  EXPECT_NE(m.find("expected a finite shift > 0, got 0"), std::string::npos) << m;
  m = error_of([] { (void)wbwam::shifted_schedule(20, 5.0, -1.0); });
  EXPECT_NE(m.find("expected a finite shift > 0, got -1"), std::string::npos) << m;
  EXPECT_THROW((void)wbwam::shifted_schedule(20, std::numeric_limits<double>::infinity()), wbwam::error);
  m = error_of([] { (void)wbwam::linear_schedule(0); });
  EXPECT_NE(m.find("expected at least 1 step, got 0"), std::string::npos) << m;
  m = error_of([] { (void)wbwam::shift_map(1.5, 5.0); });
  EXPECT_NE(m.find("expected u in [0, 1], got 1.5"), std::string::npos) << m;
}

}  // namespace
