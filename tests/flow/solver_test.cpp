// SPDX-License-Identifier: BSD-3-Clause
// Solver convergence orders (1 / 2 / 2 / 4) on fields whose flow is known in closed form, and the
// analytic Gaussian-mixture field against finite differences and numerical quadrature.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <type_traits>
#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/flow/analytic_fields.hpp"
#include "wbwam/flow/integrate.hpp"

namespace {

using B = wbwam::eigen_backend<double>;

/// dx/dsigma = x^2 cos(sigma): x(sigma) = 1 / (1 / x1 + sin 1 - sin sigma), so x(0) = 1 / (1 / x1 + sin 1).
struct riccati_field {
  void operator()(B::const_view x, double sigma, B::view v) const {
    v.as_matrix() = (x.as_matrix().array().square() * std::cos(sigma)).matrix();
  }
};
double riccati_exact(double x1) { return 1.0 / (1.0 / x1 + std::sin(1.0)); }

/// Max |x(0) - exact| over a fixed set of starting points.
template <class Field, class Schedule, class Solver, class Exact>
double max_error(
    const Field& field, const Schedule& schedule, const Solver& solver, const std::vector<double>& x1, Exact&& exact) {
  auto x = B::make({1, wbwam::index_t(x1.size()), 1});
  for (std::size_t i = 0; i < x1.size(); ++i) x.data(wbwam::index_t(i), 0) = x1[i];
  wbwam::ode_workspace<B> ws(x.shape);
  wbwam::integrate(field, schedule, solver, ws, B::view_of(x));
  double e = 0;
  for (std::size_t i = 0; i < x1.size(); ++i) e = std::max(e, std::fabs(x.data(wbwam::index_t(i), 0) - exact(x1[i])));
  return e;
}

/// Least-squares slope of log(error) against log(1/N).
template <class MakeSchedule, class Field, class Solver, class Exact>
double observed_order(
    MakeSchedule&& make, const Field& field, const Solver& solver, const std::vector<double>& x1, Exact&& exact) {
  std::vector<double> lx, ly;
  for (std::size_t n : {32u, 64u, 128u, 256u}) {
    lx.push_back(std::log(1.0 / double(n)));
    ly.push_back(std::log(max_error(field, make(n), solver, x1, exact)));
  }
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < lx.size(); ++i) mx += lx[i], my += ly[i];
  mx /= double(lx.size());
  my /= double(lx.size());
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < lx.size(); ++i) sxy += (lx[i] - mx) * (ly[i] - my), sxx += (lx[i] - mx) * (lx[i] - mx);
  return sxy / sxx;
}

template <class Solver>
void expect_order(const Solver& solver) {
  const int p = Solver::order;
  const std::vector<double> x1{-2.1, -0.7, 0.05, 0.9, 1.8};
  // Single Gaussian N(0.7, 1.5^2): x(0) = 0.7 + 1.5 x1 exactly. (A narrow Gaussian, s = 0.4, needs
  // N > 256 to leave the pre-asymptotic regime on these grids.)
  const wbwam::gaussian_mixture_field<B> gauss(wbwam::gaussian_mixture_1d({1.0}, {0.7}, {1.5}));
  const auto gauss_exact = [](double z) { return wbwam::gaussian_flow(z, 0.0, 0.7, 1.5); };
  const auto linear = [](std::size_t n) { return wbwam::linear_schedule(n); };
  const auto shifted = [](std::size_t n) { return wbwam::shifted_schedule(n); };
  // The midpoint rule is observed third order on this linear-Gaussian flow (its h^2 error term
  // cancels here), so there it is held to "at least 2"; the nonlinear field below pins it to 2.
  const double lin = observed_order(linear, gauss, solver, x1, gauss_exact);
  const double shf = observed_order(shifted, gauss, solver, x1, gauss_exact);
  if constexpr (std::is_same_v<Solver, wbwam::midpoint>) {
    EXPECT_GE(lin, p - 0.25) << Solver::name << " linear grid";
    EXPECT_GE(shf, p - 0.25) << Solver::name << " shifted grid";
  } else {
    EXPECT_NEAR(lin, p, 0.25) << Solver::name << " linear grid";
    EXPECT_NEAR(shf, p, 0.25) << Solver::name << " shifted grid";
  }
  const std::vector<double> x1_pos{0.3, 0.8, 1.5};
  EXPECT_NEAR(observed_order(linear, riccati_field{}, solver, x1_pos, riccati_exact), p, 0.25)
      << Solver::name << " riccati";
  EXPECT_NEAR(observed_order(shifted, riccati_field{}, solver, x1_pos, riccati_exact), p, 0.25)
      << Solver::name << " riccati shifted";
}

TEST(solver_order, euler_is_first_order) { expect_order(wbwam::euler{}); }
TEST(solver_order, heun_is_second_order) { expect_order(wbwam::heun{}); }
TEST(solver_order, midpoint_is_second_order) { expect_order(wbwam::midpoint{}); }
TEST(solver_order, rk4_is_fourth_order) { expect_order(wbwam::rk4{}); }

TEST(solver_order, rk4_is_accurate_on_the_shifted_20_step_grid) {
  const std::vector<double> x1{-1.0, 0.5, 2.0};
  const wbwam::gaussian_mixture_field<B> gauss(wbwam::gaussian_mixture_1d({1.0}, {0.7}, {1.5}));
  const double e =
      max_error(gauss, wbwam::shifted_schedule(), wbwam::rk4{}, x1, [](double z) { return 0.7 + 1.5 * z; });
  EXPECT_LT(e, 1e-4);
  EXPECT_GT(e, 0.0);
}

// --- the analytic field itself -----------------------------------------------------------------

TEST(gaussian_mixture_field, single_gaussian_velocity_is_the_derivative_of_its_flow) {
  const double mu = -0.4, s = 1.7;
  const wbwam::gaussian_mixture_field<B> f(wbwam::gaussian_mixture_1d({2.0}, {mu}, {s}));
  for (double x1 : {-1.5, 0.2, 2.2})
    for (double sigma : {0.05, 0.3, 0.6, 0.95}) {
      const double h = 1e-6;
      const double fd =
          (wbwam::gaussian_flow(x1, sigma + h, mu, s) - wbwam::gaussian_flow(x1, sigma - h, mu, s)) / (2 * h);
      EXPECT_NEAR(f.velocity(wbwam::gaussian_flow(x1, sigma, mu, s), sigma), fd, 1e-8);
    }
}

TEST(gaussian_mixture_field, equals_the_conditional_expectation_by_quadrature) {
  // u(y, sigma) = E[eps - y0 | y_sigma = y] = int (eps(y0) - y0) p(y0) N(eps(y0)) dy0 / int p(y0) N(eps(y0)) dy0
  // with eps(y0) = (y - (1 - sigma) y0) / sigma: a trapezoid rule over y0, independent of the closed form.
  const wbwam::gaussian_mixture_1d mix({0.3, 0.7}, {-2.0, 1.5}, {0.3, 0.6});
  const wbwam::gaussian_mixture_field<B> f(mix);
  const auto normal_pdf = [](double x, double m, double s) {
    return std::exp(-0.5 * (x - m) * (x - m) / (s * s)) / (s * std::sqrt(2 * std::numbers::pi));
  };
  for (double sigma : {0.2, 0.5, 0.8})
    for (double y : {-2.0, -0.3, 0.4, 1.9}) {
      double num = 0, den = 0;
      const double lo = -8, hi = 8;
      const int n = 200000;
      for (int i = 0; i <= n; ++i) {
        const double y0 = lo + (hi - lo) * i / n;
        const double eps = (y - (1 - sigma) * y0) / sigma;
        const double p = (0.3 * normal_pdf(y0, -2.0, 0.3) + 0.7 * normal_pdf(y0, 1.5, 0.6)) * normal_pdf(eps, 0, 1);
        const double wt = (i == 0 || i == n) ? 0.5 : 1.0;
        num += wt * (eps - y0) * p;
        den += wt * p;
      }
      EXPECT_NEAR(f.velocity(y, sigma), num / den, 1e-6) << "sigma " << sigma << " y " << y;
    }
}

TEST(gaussian_mixture, moments_and_bad_input) {
  const wbwam::gaussian_mixture_1d mix({1.0, 3.0}, {-1.0, 1.0}, {0.5, 0.5});
  EXPECT_DOUBLE_EQ(mix.weight[0], 0.25);
  EXPECT_DOUBLE_EQ(mix.data_mean(), 0.5);
  EXPECT_DOUBLE_EQ(mix.data_variance(), 0.25 + 1.0 - 0.25);
  EXPECT_THROW(wbwam::gaussian_mixture_1d({1.0}, {0.0, 1.0}, {1.0}), wbwam::error);
  EXPECT_THROW(wbwam::gaussian_mixture_1d({1.0}, {0.0}, {0.0}), wbwam::error);
  EXPECT_THROW(wbwam::gaussian_mixture_1d({-1.0}, {0.0}, {1.0}), wbwam::error);
  EXPECT_THROW(wbwam::gaussian_mixture_1d({}, {}, {}), wbwam::error);
}

}  // namespace
