// SPDX-License-Identifier: BSD-3-Clause
// flow_sampling: how accurate is sampling a flow-matching model with N steps of each ODE solver?
//
// The "model" here is an exact velocity field, so the only error is the solver's. Data is
// Gaussian, y0 ~ N(mu, s^2) in every one of the 32 x 96 entries of an action chunk; noise is
// eps ~ N(0, 1); the path is WB-WAM's y_sigma = (1 - sigma) y0 + sigma eps. The marginal velocity
// is then affine in y and the flow map is known in closed form: x(0) = mu + s x(1). We integrate
// from a fixed-seed noise chunk x(1) to sigma = 0 with Euler (the WB-WAM reference), Heun,
// midpoint and RK4, on the shifted grid (s = 5, the reference) and on a linear grid, for
// N = 1, 2, 4, ..., 64, and print max |x(0) - exact| with the observed order log2(e(N/2) / e(N)).
// A second part transports noise to a two-mode Gaussian mixture with the deployment setting
// (Euler, 20 shifted steps) and with RK4, and compares the sample moments to the exact ones.
#include <cmath>
#include <cstdio>
#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/flow.hpp"

namespace {

using backend = wbwam::eigen_backend<double>;
constexpr double mu = 0.7, s = 1.5;
constexpr std::size_t steps_list[] = {1, 2, 4, 8, 16, 32, 64};
constexpr std::size_t n_steps = std::size(steps_list);

struct result {
  double error[n_steps];
  int evaluations[n_steps];
};

template <class Solver, class MakeSchedule>
result run(const Solver& solver, MakeSchedule&& make_schedule, const backend::tensor& noise) {
  const wbwam::gaussian_mixture_field<backend> field(wbwam::gaussian_mixture_1d({1.0}, {mu}, {s}));
  wbwam::ode_workspace<backend> workspace(noise.shape);  // allocated once, reused for every N
  backend::tensor x = backend::make(noise.shape);
  result r{};
  for (std::size_t i = 0; i < n_steps; ++i) {
    x.data = noise.data;
    int calls = 0;
    const auto counted = [&](backend::const_view xin, double sigma, backend::view v) {
      ++calls;
      field(xin, sigma, v);
    };
    wbwam::integrate(counted, make_schedule(steps_list[i]), solver, workspace, backend::view_of(x));
    double e = 0.0;
    for (wbwam::index_t k = 0; k < x.data.size(); ++k)
      e = std::max(e, std::fabs(x.data.data()[k] - wbwam::gaussian_flow(noise.data.data()[k], 0.0, mu, s)));
    r.error[i] = e;
    r.evaluations[i] = calls;
  }
  return r;
}

bool print_table(const char* grid, const result (&r)[4], const char* const (&names)[4], const int (&orders)[4]) {
  std::printf("\n%s: max |x(0) - exact| over the [1, 32, 96] chunk (observed order in parentheses)\n", grid);
  std::printf("  %4s", "N");
  for (const char* n : names) std::printf("  %-22s", n);
  std::printf("\n");
  for (std::size_t i = 0; i < n_steps; ++i) {
    std::printf("  %4zu", steps_list[i]);
    for (int j = 0; j < 4; ++j) {
      char order[16] = "";
      if (i > 0) std::snprintf(order, sizeof order, "(%.2f)", std::log2(r[j].error[i - 1] / r[j].error[i]));
      char cell[40];
      std::snprintf(cell, sizeof cell, "%.3e %s", r[j].error[i], order);
      std::printf("  %-22s", cell);
    }
    std::printf("\n");
  }
  std::printf("  field evaluations at N = 64:");
  for (int j = 0; j < 4; ++j) std::printf(" %s %d", names[j], r[j].evaluations[n_steps - 1]);
  std::printf("\n");
  // Success: each solver reaches its nominal order between N = 32 and N = 64 (at least that order
  // for midpoint, which is observed one order higher on this affine flow).
  bool ok = true;
  for (int j = 0; j < 4; ++j) {
    const double p = std::log2(r[j].error[n_steps - 2] / r[j].error[n_steps - 1]);
    const bool good = j == 2 ? p > orders[j] - 0.3 : std::fabs(p - orders[j]) < 0.3;
    if (!good) std::printf("  !! %s: observed order %.2f, expected %d\n", names[j], p, orders[j]);
    ok = ok && good;
  }
  return ok;
}

struct moments {
  double mean, variance, left_fraction;
};

moments transport_mixture(bool reference_setting) {
  const wbwam::gaussian_mixture_1d mix({0.3, 0.7}, {-2.0, 1.5}, {0.3, 0.5});
  const wbwam::gaussian_mixture_field<backend> field(mix);
  const wbwam::shape3 shape{625, 32, 1};  // 20000 samples, one chunk row each
  backend::tensor x = backend::make(shape);
  wbwam::fill_standard_normal<backend>(backend::view_of(x), 7);
  wbwam::ode_workspace<backend> workspace(shape);
  if (reference_setting)
    wbwam::integrate(field, wbwam::shifted_schedule(20, 5.0), wbwam::euler{}, workspace, backend::view_of(x));
  else
    wbwam::integrate(field, wbwam::shifted_schedule(100, 5.0), wbwam::rk4{}, workspace, backend::view_of(x));
  const double n = double(shape.size());
  const double mean = x.data.sum() / n;
  const double var = (x.data.array() - mean).square().sum() / (n - 1);
  const double left = double((x.data.array() < -0.25).count()) / n;
  return {mean, var, left};
}

}  // namespace

int main() {
  std::printf("flow_sampling: solver error against the number of steps, for an exact velocity field\n");
  std::printf("data y0 ~ N(%.1f, %.1f^2) per entry, noise N(0, 1), path y = (1 - sigma) y0 + sigma eps,\n", mu, s);
  std::printf("exact flow x(0) = mu + s x(1); integration sigma: 1 -> 0 from fixed-seed noise (pcg32 seed 1)\n");

  backend::tensor noise = backend::make({1, 32, 96});
  wbwam::fill_standard_normal<backend>(backend::view_of(noise), 1);

  const char* const names[4] = {"euler", "heun", "midpoint", "rk4"};
  const int orders[4] = {wbwam::euler::order, wbwam::heun::order, wbwam::midpoint::order, wbwam::rk4::order};
  const auto shifted = [](std::size_t n) { return wbwam::shifted_schedule(n, 5.0); };
  const auto linear = [](std::size_t n) { return wbwam::linear_schedule(n); };
  const result on_shifted[4] = {run(wbwam::euler{}, shifted, noise), run(wbwam::heun{}, shifted, noise),
                                run(wbwam::midpoint{}, shifted, noise), run(wbwam::rk4{}, shifted, noise)};
  const result on_linear[4] = {run(wbwam::euler{}, linear, noise), run(wbwam::heun{}, linear, noise),
                               run(wbwam::midpoint{}, linear, noise), run(wbwam::rk4{}, linear, noise)};
  bool ok =
      print_table("shifted grid (s = 5, sigma_k = phi_5(1 - k/N), the WB-WAM reference)", on_shifted, names, orders);
  ok = print_table("linear grid (sigma_k = 1 - k/N)", on_linear, names, orders) && ok;
  std::printf(
      "\nnominal orders: euler 1, heun 2, midpoint 2, rk4 4. On this affine (linear-Gaussian) flow the\n"
      "midpoint rule is observed at order 3; on a nonlinear field it is order 2 (tests/flow/solver_test.cpp).\n"
      "The shifted grid spends its steps near sigma = 1 and ends with one long jump (0.208 for N = 20), so\n"
      "at small N it is less accurate than the linear grid for this field.\n");

  const wbwam::gaussian_mixture_1d mix({0.3, 0.7}, {-2.0, 1.5}, {0.3, 0.5});
  std::printf("\nGaussian mixture 0.3 N(-2, 0.3^2) + 0.7 N(1.5, 0.5^2), 20000 samples from noise:\n");
  std::printf("  %-34s %10s %10s %14s\n", "", "mean", "variance", "P(x < -0.25)");
  std::printf("  %-34s %10.4f %10.4f %14.4f\n", "exact", mix.data_mean(), mix.data_variance(), 0.3);
  const moments euler20 = transport_mixture(true);
  const moments rk100 = transport_mixture(false);
  std::printf("  %-34s %10.4f %10.4f %14.4f\n", "euler, 20 shifted steps (deploy)", euler20.mean, euler20.variance,
              euler20.left_fraction);
  std::printf("  %-34s %10.4f %10.4f %14.4f\n", "rk4, 100 shifted steps", rk100.mean, rk100.variance,
              rk100.left_fraction);
  const double se = 4.0 * std::sqrt(mix.data_variance() / 20000.0);
  const bool mixture_ok =
      std::fabs(rk100.mean - mix.data_mean()) < se &&
      std::fabs(rk100.variance - mix.data_variance()) < 5.0 * std::sqrt(2.0 / 20000.0) * mix.data_variance() &&
      std::fabs(rk100.left_fraction - 0.3) < 4.0 * std::sqrt(0.3 * 0.7 / 20000.0);
  if (!mixture_ok) std::printf("  !! rk4 mixture moments are outside the sampling tolerance\n");
  std::printf("  (sampling noise: 4 standard errors of the mean = %.4f)\n", se);
  ok = ok && mixture_ok;
  std::printf("\n%s\n", ok ? "flow_sampling: all observed orders and the mixture moments are as expected"
                           : "flow_sampling: FAILED (see the lines marked !!)");
  return ok ? 0 : 1;
}
