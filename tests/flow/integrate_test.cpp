// SPDX-License-Identifier: BSD-3-Clause
// integrate / integrate_lockstep: transport of a Gaussian mixture, backends and scalars agree,
// masks, the lock-step schedule pairing and hook, and every rejection.
#include "error_of.hpp"
#include "wbwam/flow/integrate.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <string>
#include <unsupported/Eigen/AutoDiff>
#include <utility>
#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/flow/analytic_fields.hpp"

namespace {

using E = wbwam::eigen_backend<double>;
using P = wbwam::plain_backend<double>;
using wbwam::shape3;

using wbwam::test::error_of;

TEST(integrate, transports_noise_to_a_gaussian_mixture) {
  // Data: 0.3 N(-2, 0.3^2) + 0.7 N(1.5, 0.5^2). Its exact marginal velocity moves N(0, 1) noise onto it.
  const wbwam::gaussian_mixture_1d mix({0.3, 0.7}, {-2.0, 1.5}, {0.3, 0.5});
  const wbwam::gaussian_mixture_field<E> field(mix);
  const shape3 s{40, 500, 1};  // 20000 independent samples
  auto x = E::make(s);
  wbwam::fill_standard_normal<E>(E::view_of(x), 2024);
  wbwam::ode_workspace<E> ws(s);
  wbwam::integrate(field, wbwam::shifted_schedule(200), wbwam::rk4{}, ws, E::view_of(x));
  const double n = double(s.size());
  const double mean = x.data.sum() / n;
  const double var = (x.data.array() - mean).square().sum() / (n - 1);
  const double left = double((x.data.array() < -0.25).count()) / n;  // the midpoint between the modes
  // Sampling tolerances: 4 standard errors of the mean, variance and fraction for n = 20000.
  const double sd = std::sqrt(mix.data_variance());
  EXPECT_NEAR(mean, mix.data_mean(), 4 * sd / std::sqrt(n));
  EXPECT_NEAR(var, mix.data_variance(), 4 * mix.data_variance() * std::sqrt(2.0 / n) * 1.5);
  EXPECT_NEAR(left, 0.3, 4 * std::sqrt(0.3 * 0.7 / n));
  // Histogram of the left mode: its own mean and spread.
  double ml = 0, vl = 0, cnt = 0;
  for (wbwam::index_t i = 0; i < x.data.size(); ++i)
    if (x.data.data()[i] < -0.25) ml += x.data.data()[i], cnt += 1;
  ml /= cnt;
  for (wbwam::index_t i = 0; i < x.data.size(); ++i)
    if (x.data.data()[i] < -0.25) vl += (x.data.data()[i] - ml) * (x.data.data()[i] - ml);
  EXPECT_NEAR(ml, -2.0, 4 * 0.3 / std::sqrt(cnt));
  EXPECT_NEAR(std::sqrt(vl / (cnt - 1)), 0.3, 0.02);
}

template <class Backend, class Solver>
typename Backend::tensor run_gauss(const Solver& solver, std::uint64_t seed) {
  const shape3 s{3, 8, 5};
  auto x = Backend::make(s);
  wbwam::fill_standard_normal<Backend>(Backend::view_of(x), seed);
  const wbwam::gaussian_mixture_field<Backend> field(wbwam::gaussian_mixture_1d({0.5, 0.5}, {-1.0, 1.0}, {0.4, 0.4}));
  wbwam::ode_workspace<Backend> ws(s);
  wbwam::integrate(field, wbwam::shifted_schedule(12), solver, ws, Backend::view_of(x));
  return x;
}

template <class Solver>
void expect_backends_agree(const Solver& solver) {
  const E::tensor a = run_gauss<E>(solver, 9);
  const P::tensor b = run_gauss<P>(solver, 9);
  for (std::size_t i = 0; i < b.values.size(); ++i) EXPECT_NEAR(a.data.data()[i], b.values[i], 1e-13) << Solver::name;
  // Float follows double to single precision.
  const auto f = run_gauss<wbwam::plain_backend<float>>(solver, 9);
  for (std::size_t i = 0; i < b.values.size(); ++i) EXPECT_NEAR(f.values[i], b.values[i], 2e-5) << Solver::name;
}

TEST(integrate, eigen_plain_and_float_agree_for_every_solver) {
  expect_backends_agree(wbwam::euler{});
  expect_backends_agree(wbwam::heun{});
  expect_backends_agree(wbwam::midpoint{});
  expect_backends_agree(wbwam::rk4{});
}

TEST(integrate, same_seed_same_sample) {
  const E::tensor a = run_gauss<E>(wbwam::euler{}, 3), b = run_gauss<E>(wbwam::euler{}, 3);
  EXPECT_EQ(a.data, b.data);
}

TEST(integrate, autodiff_gives_the_jacobian_of_the_flow_map) {
  // Single Gaussian N(mu, s^2): x(0) = mu + s x(1), so d x(0) / d x(1) = s; RK4 reproduces it closely.
  using AD = Eigen::AutoDiffScalar<Eigen::VectorXd>;
  using A = wbwam::eigen_backend<AD>;
  const double mu = 0.3, s = 0.45;
  const shape3 sh{1, 3, 1};
  auto x = A::make(sh);
  const double x1[3] = {-1.2, 0.1, 0.8};
  for (int i = 0; i < 3; ++i) x.data(i, 0) = AD(x1[i], 3, i);
  const wbwam::gaussian_mixture_field<A> field(wbwam::gaussian_mixture_1d({1.0}, {mu}, {s}));
  wbwam::ode_workspace<A> ws(sh);
  wbwam::integrate(field, wbwam::linear_schedule(64), wbwam::rk4{}, ws, A::view_of(x));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(x.data(i, 0).value(), mu + s * x1[i], 1e-7);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(x.data(i, 0).derivatives()(j), i == j ? s : 0.0, 1e-7);
  }
  // On a bimodal field the AD Jacobian matches a central difference of the double integration.
  const wbwam::gaussian_mixture_1d mix({0.4, 0.6}, {-1.0, 1.2}, {0.5, 0.3});
  auto xa = A::make({1, 1, 1});
  xa.data(0, 0) = AD(0.35, 1, 0);
  wbwam::ode_workspace<A> wa({1, 1, 1});
  wbwam::integrate(wbwam::gaussian_mixture_field<A>(mix), wbwam::shifted_schedule(40), wbwam::heun{}, wa,
                   A::view_of(xa));
  const auto run_double = [&](double z) {
    auto xd = E::make({1, 1, 1});
    xd.data(0, 0) = z;
    wbwam::ode_workspace<E> wd({1, 1, 1});
    wbwam::integrate(wbwam::gaussian_mixture_field<E>(mix), wbwam::shifted_schedule(40), wbwam::heun{}, wd,
                     E::view_of(xd));
    return xd.data(0, 0);
  };
  const double h = 1e-6;
  EXPECT_NEAR(xa.data(0, 0).value(), run_double(0.35), 1e-14);
  EXPECT_NEAR(xa.data(0, 0).derivatives()(0), (run_double(0.35 + h) - run_double(0.35 - h)) / (2 * h), 1e-6);
}

/// v = 1 - x everywhere: masked dims would drift towards 1 without the mask.
struct towards_one {
  template <class V, class CV>
  void operator()(CV x, double, V v) const {
    v.as_matrix() = (1.0 - x.as_matrix().array()).matrix();
  }
};

TEST(integrate, masked_dims_stay_exactly_zero) {
  const shape3 s{2, 4, 6};
  auto x = E::make(s), x_free = E::make(s), mask = E::make(s);
  wbwam::fill_standard_normal<E>(E::view_of(x), 5);
  x_free.data = x.data;
  E::fill(E::view_of(mask), 1.0);
  for (wbwam::index_t r = 0; r < 8; ++r) mask.data(r, 4) = mask.data(r, 5) = 0.0;  // padding dims 4, 5
  mask.data(3, 1) = 0.0;                                                           // one per-call semantic mask
  wbwam::ode_workspace<E> ws(s);
  for (int solver = 0; solver < 2; ++solver) {
    auto xm = E::make(s);
    xm.data = x.data;
    if (solver == 0)
      wbwam::integrate(towards_one{}, wbwam::shifted_schedule(), wbwam::euler{}, ws, E::view_of(xm),
                       E::view_of(std::as_const(mask)));
    else
      wbwam::integrate(towards_one{}, wbwam::shifted_schedule(), wbwam::rk4{}, ws, E::view_of(xm),
                       E::view_of(std::as_const(mask)));
    auto xf = E::make(s);
    xf.data = x.data;
    if (solver == 0)
      wbwam::integrate(towards_one{}, wbwam::shifted_schedule(), wbwam::euler{}, ws, E::view_of(xf));
    else
      wbwam::integrate(towards_one{}, wbwam::shifted_schedule(), wbwam::rk4{}, ws, E::view_of(xf));
    for (wbwam::index_t r = 0; r < 8; ++r)
      for (wbwam::index_t d = 0; d < 6; ++d) {
        if (mask.data(r, d) == 0.0) {
          EXPECT_EQ(xm.data(r, d), 0.0);
        } else {
          EXPECT_EQ(xm.data(r, d), xf.data(r, d));  // elementwise field: unmasked dims are untouched by the mask
        }
      }
    EXPECT_NE(xf.data(0, 4), 0.0);  // without the mask the padding would not be zero
  }
}

TEST(integrate_lockstep, pairs_the_two_grids_step_by_step_and_runs_the_hook) {
  const shape3 sv{1, 3, 4}, sa{1, 2, 5};
  auto xv = E::make(sv), xa = E::make(sa), mask = E::make(sa);
  wbwam::fill_standard_normal<E>(E::view_of(xv), 1);
  wbwam::fill_standard_normal<E>(E::view_of(xa), 2);
  E::fill(E::view_of(mask), 1.0);
  mask.data(0, 4) = mask.data(1, 4) = 0.0;
  const wbwam::shifted_schedule video_schedule(10, 5.0);
  const wbwam::linear_schedule action_schedule(10);
  std::vector<std::pair<double, double>> calls;
  std::vector<double> frame0_seen;
  // Coupled field: the action velocity depends on the video state, the video one on the action state.
  const auto field = [&](E::const_view x_video, double s_video, E::const_view x_action, double s_action,
                         E::view v_video, E::view v_action) {
    calls.emplace_back(s_video, s_action);
    frame0_seen.push_back(x_video.as_matrix()(0, 0));
    v_video.as_matrix() = (-x_video.as_matrix().array() + x_action.as_matrix().mean()).matrix();
    v_action.as_matrix() = (-x_action.as_matrix().array() + x_video.as_matrix().mean()).matrix();
  };
  std::vector<std::size_t> hook_steps;
  const auto pin_first_frame = [&](std::size_t k, E::view x_video, E::view) {
    hook_steps.push_back(k);
    x_video.as_matrix().row(0).setConstant(0.25);  // re-pin the clean first frame
  };
  wbwam::ode_workspace<E> wv(sv), wa(sa);
  wbwam::integrate_lockstep(field, video_schedule, action_schedule, wbwam::heun{}, wv, wa, E::view_of(xv),
                            E::view_of(xa), E::view_of(std::as_const(mask)), pin_first_frame);
  ASSERT_EQ(calls.size(), 20u);  // heun: 2 calls per step
  for (std::size_t k = 0; k < 10; ++k) {
    EXPECT_EQ(calls[2 * k].first, video_schedule.sigma(k));
    EXPECT_EQ(calls[2 * k].second, action_schedule.sigma(k));
    EXPECT_EQ(calls[2 * k + 1].first, video_schedule.sigma(k + 1));
    EXPECT_EQ(calls[2 * k + 1].second, action_schedule.sigma(k + 1));
    if (k > 0) {
      EXPECT_EQ(frame0_seen[2 * k], 0.25);  // every step starts from the pinned frame
    }
  }
  ASSERT_EQ(hook_steps.size(), 10u);
  for (std::size_t k = 0; k < 10; ++k) EXPECT_EQ(hook_steps[k], k + 1);
  EXPECT_EQ(xv.data(0, 3), 0.25);
  EXPECT_EQ(xa.data(0, 4), 0.0);
  EXPECT_EQ(xa.data(1, 4), 0.0);
}

TEST(integrate_lockstep, separable_field_equals_two_separate_integrations) {
  const shape3 sv{2, 3, 4}, sa{2, 5, 3};
  const wbwam::gaussian_mixture_field<E> fv(wbwam::gaussian_mixture_1d({1.0}, {0.5}, {0.2}));
  const wbwam::gaussian_mixture_field<E> fa(wbwam::gaussian_mixture_1d({0.5, 0.5}, {-1.0, 1.0}, {0.3, 0.3}));
  auto xv = E::make(sv), xa = E::make(sa), yv = E::make(sv), ya = E::make(sa);
  wbwam::fill_standard_normal<E>(E::view_of(xv), 7);
  wbwam::fill_standard_normal<E>(E::view_of(xa), 8);
  yv.data = xv.data;
  ya.data = xa.data;
  const wbwam::shifted_schedule sched_v(16, 5.0);
  const wbwam::shifted_schedule sched_a(16, 3.0);
  wbwam::ode_workspace<E> wv(sv), wa(sa);
  wbwam::integrate_lockstep(
      [&](E::const_view x1, double s1, E::const_view x2, double s2, E::view v1, E::view v2) {
        fv(x1, s1, v1);
        fa(x2, s2, v2);
      },
      sched_v, sched_a, wbwam::rk4{}, wv, wa, E::view_of(xv), E::view_of(xa));
  wbwam::integrate(fv, sched_v, wbwam::rk4{}, wv, E::view_of(yv));
  wbwam::integrate(fa, sched_a, wbwam::rk4{}, wa, E::view_of(ya));
  EXPECT_EQ(xv.data, yv.data);
  EXPECT_EQ(xa.data, ya.data);
}

TEST(integrate, works_in_place_on_an_external_float_buffer) {
  // An inference runtime's output buffer, mapped without a copy; v = -x makes Euler a product of (1 - h_k).
  using F = wbwam::eigen_backend<float>;
  const shape3 s{1, 32, 96};
  std::vector<float> buffer(std::size_t(s.size()));
  for (std::size_t i = 0; i < buffer.size(); ++i) buffer[i] = float(i % 7) - 3.0f;
  const std::vector<float> start = buffer;
  wbwam::ode_workspace<F> ws(s);
  const wbwam::shifted_schedule schedule(20);
  wbwam::integrate([](F::const_view x, double, F::view v) { v.as_matrix() = -x.as_matrix(); }, schedule, wbwam::euler{},
                   ws, F::map(buffer.data(), s));
  double factor = 1.0;
  for (std::size_t k = 0; k < 20; ++k) factor *= 1.0 - (schedule.sigma(k + 1) - schedule.sigma(k));  // x += h (-x)
  for (std::size_t i = 0; i < buffer.size(); ++i) EXPECT_NEAR(buffer[i], factor * start[i], 1e-5 * factor * 3.0);
}

/// A user schedule that can break the contract, to test the checks.
struct list_schedule {
  using convention = wbwam::noise_at_one;
  std::vector<double> s;
  std::size_t steps() const { return s.size() - 1; }
  double sigma(std::size_t k) const { return s[k]; }
};

TEST(integrate, rejects_bad_input_with_expected_and_got) {
  const shape3 s{1, 2, 3};
  auto x = E::make(s), wrong = E::make({1, 2, 4}), mask = E::make(s);
  wbwam::ode_workspace<E> ws(s), small(s, 1);
  const auto field = [](E::const_view xin, double, E::view v) { v.as_matrix() = -xin.as_matrix(); };
  const wbwam::shifted_schedule sched(4);
  std::string m = error_of([&] { wbwam::integrate(field, sched, wbwam::euler{}, ws, E::view_of(wrong)); });
  EXPECT_NE(m.find("expected the workspace shape [1, 2, 3], got [1, 2, 4]"), std::string::npos) << m;
  m = error_of([&] { wbwam::integrate(field, sched, wbwam::rk4{}, small, E::view_of(x)); });
  EXPECT_NE(m.find("has 1 buffers, expected at least 3 for rk4"), std::string::npos) << m;
  x.data(0, 1) = std::numeric_limits<double>::quiet_NaN();
  m = error_of([&] { wbwam::integrate(field, sched, wbwam::euler{}, ws, E::view_of(x)); });
  EXPECT_NE(m.find("expected a finite state x on entry, got NaN or inf"), std::string::npos) << m;
  x.data(0, 1) = -std::numeric_limits<double>::infinity();
  m = error_of([&] { wbwam::integrate(field, sched, wbwam::euler{}, ws, E::view_of(x)); });
  EXPECT_NE(m.find("expected a finite state x on entry, got NaN or inf"), std::string::npos) << m;
  // Huge but finite values (their sum overflows) are accepted: the finite check is exact.
  x.data.setConstant(6e307);  // 6 entries sum to 3.6e308 = inf; one Euler step doubles them to 1.2e308
  EXPECT_NO_THROW(wbwam::integrate(field, wbwam::shifted_schedule(1), wbwam::euler{}, ws, E::view_of(x)));
  x.data.setZero();
  E::fill(E::view_of(mask), 1.0);
  mask.data(1, 2) = 0.5;
  m = error_of(
      [&] { wbwam::integrate(field, sched, wbwam::euler{}, ws, E::view_of(x), E::view_of(std::as_const(mask))); });
  EXPECT_NE(m.find("mask: expected only 0 or 1, got 0.5 at [0, 1, 2]"), std::string::npos) << m;
  m = error_of(
      [&] { wbwam::integrate(field, sched, wbwam::euler{}, ws, E::view_of(x), E::view_of(std::as_const(wrong))); });
  EXPECT_NE(m.find("mask: expected the state's shape [1, 2, 3], got [1, 2, 4]"), std::string::npos) << m;
  const auto nan_field = [](E::const_view, double sigma, E::view v) {
    v.as_matrix().setConstant(sigma < 0.7 ? std::numeric_limits<double>::quiet_NaN() : 0.0);
  };
  m = error_of([&] { wbwam::integrate(nan_field, sched, wbwam::euler{}, ws, E::view_of(x)); });
  EXPECT_NE(m.find("became non-finite"), std::string::npos) << m;
  x.data.setZero();
  m = error_of([&] { wbwam::integrate(field, list_schedule{{0.9, 0.5, 0.0}}, wbwam::euler{}, ws, E::view_of(x)); });
  EXPECT_NE(m.find("expected the schedule to start at sigma = 1, got 0.9"), std::string::npos) << m;
  m = error_of([&] { wbwam::integrate(field, list_schedule{{1.0, 0.5, 0.1}}, wbwam::euler{}, ws, E::view_of(x)); });
  EXPECT_NE(m.find("expected the schedule to end at sigma = 0, got 0.1"), std::string::npos) << m;
  m = error_of([&] {
    wbwam::integrate(field, list_schedule{{1.0, 0.5, 0.75, 0.0}}, wbwam::euler{}, ws, E::view_of(x));
  });
  EXPECT_NE(m.find("expected strictly decreasing sigmas, got sigma_1 = 0.5, sigma_2 = 0.75"), std::string::npos) << m;
  m = error_of([&] { wbwam::integrate(field, list_schedule{{1.0}}, wbwam::euler{}, ws, E::view_of(x)); });
  EXPECT_NE(m.find("expected a schedule with at least 1 step, got 0"), std::string::npos) << m;
  m = error_of([] { wbwam::ode_workspace<E> bad({0, 2, 3}); });
  EXPECT_NE(m.find("expected a non-empty shape, got [0, 2, 3]"), std::string::npos) << m;
  // Lock-step: step counts must agree.
  auto xa = E::make(s);
  wbwam::ode_workspace<E> wa(s);
  const auto joint = [](E::const_view, double, E::const_view, double, E::view v1, E::view v2) {
    v1.as_matrix().setZero();
    v2.as_matrix().setZero();
  };
  m = error_of([&] {
    wbwam::integrate_lockstep(joint, wbwam::shifted_schedule(4), wbwam::shifted_schedule(5), wbwam::euler{}, ws, wa,
                              E::view_of(x), E::view_of(xa));
  });
  EXPECT_NE(m.find("same number of steps, got 4 (video) and 5 (action)"), std::string::npos) << m;
  m = error_of([&] {
    wbwam::integrate_lockstep(joint, wbwam::shifted_schedule(4), wbwam::shifted_schedule(4), wbwam::euler{}, ws, ws,
                              E::view_of(x), E::view_of(xa));
  });
  EXPECT_NE(m.find("two distinct workspaces"), std::string::npos) << m;
}

}  // namespace
