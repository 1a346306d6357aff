// SPDX-License-Identifier: BSD-3-Clause
// The cost of wbwam::integrate itself: a 20-step Euler integration on the shifted grid of a
// [B, 32, 96] chunk (B = 1 and 16) with the trivial field v = -x, so almost all the time is the
// library's own work (schedule walk, stepper, axpy), against a hand-written raw loop doing the
// same two passes per step (v = -x; x += h v). Counters: ns per element-step, and the
// allocation-free workspace is built once outside the timed loop.
//
//   cmake -S . -B build -DWBWAM_BUILD_BENCHMARKS=ON && cmake --build build --target bench_flow
//   taskset -c 1 build/benchmarks/flow/bench_flow
#include <benchmark/benchmark.h>

#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/flow/integrate.hpp"

namespace {

constexpr wbwam::index_t horizon = 32, dim = 96;
constexpr std::size_t steps = 20;

void set_counters(benchmark::State& state, wbwam::index_t batch) {
  const double element_steps = double(batch * horizon * dim) * double(steps);
  state.counters["ns_per_element_step"] =
      benchmark::Counter(element_steps, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetItemsProcessed(state.iterations() * int64_t(element_steps));
}

template <class Backend>
struct decay;

template <class Scalar>
struct decay<wbwam::eigen_backend<Scalar>> {
  using B = wbwam::eigen_backend<Scalar>;
  void operator()(typename B::const_view x, double, typename B::view v) const {
    v.as_matrix().noalias() = -x.as_matrix();
  }
};
template <class Scalar>
struct decay<wbwam::plain_backend<Scalar>> {
  using B = wbwam::plain_backend<Scalar>;
  void operator()(typename B::const_view x, double, typename B::view v) const {
    for (wbwam::index_t i = 0; i < x.shape.size(); ++i) v.data[i] = -x.data[i];
  }
};

template <class Backend>
void BM_wbwam_integrate_euler20(benchmark::State& state) {
  const wbwam::index_t batch = state.range(0);
  const wbwam::shape3 shape{batch, horizon, dim};
  auto x = Backend::make(shape);
  wbwam::fill_standard_normal<Backend>(Backend::view_of(x), 1);
  wbwam::ode_workspace<Backend> workspace(shape);
  const wbwam::shifted_schedule schedule(steps, 5.0);
  for (auto _ : state) {
    Backend::fill(Backend::view_of(x), typename Backend::scalar(1));
    wbwam::integrate(decay<Backend>{}, schedule, wbwam::euler{}, workspace, Backend::view_of(x));
    benchmark::DoNotOptimize(Backend::at(Backend::view_of(x), 0, 0, 0));
    benchmark::ClobberMemory();
  }
  set_counters(state, batch);
}

/// The comparison: the same Euler steps on the same grid as two plain loops over a float array.
template <class Scalar>
void BM_raw_loop_euler20(benchmark::State& state) {
  const wbwam::index_t batch = state.range(0);
  const std::size_t n = std::size_t(batch * horizon * dim);
  std::vector<Scalar> x(n), v(n);
  const wbwam::shifted_schedule schedule(steps, 5.0);
  std::vector<double> sigma(schedule.sigmas());
  for (auto _ : state) {
    for (std::size_t i = 0; i < n; ++i) x[i] = Scalar(1);
    for (std::size_t k = 0; k < steps; ++k) {
      const Scalar h = Scalar(sigma[k + 1] - sigma[k]);
      for (std::size_t i = 0; i < n; ++i) v[i] = -x[i];
      for (std::size_t i = 0; i < n; ++i) x[i] += h * v[i];
    }
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
  }
  set_counters(state, batch);
}

BENCHMARK(BM_raw_loop_euler20<float>)->Arg(1)->Arg(16);
BENCHMARK(BM_wbwam_integrate_euler20<wbwam::eigen_backend<float>>)->Arg(1)->Arg(16);
BENCHMARK(BM_raw_loop_euler20<double>)->Arg(1)->Arg(16);
BENCHMARK(BM_wbwam_integrate_euler20<wbwam::eigen_backend<double>>)->Arg(1)->Arg(16);
BENCHMARK(BM_wbwam_integrate_euler20<wbwam::plain_backend<double>>)->Arg(1)->Arg(16);

}  // namespace
