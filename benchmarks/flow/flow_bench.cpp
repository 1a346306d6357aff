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

#include <cstdio>
#include <map>
#include <string>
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

/// Console output as usual, plus the library / raw-loop CPU-time ratio of every pair at the end.
class ratio_reporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const bool plain_run = r.run_type == Run::RT_Iteration;
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if (plain_run || median) cpu_ns_[r.run_name.str()] = r.GetAdjustedCPUTime();
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void print_ratios() const {
    std::printf("\nlibrary / raw loop (CPU time, same 20 Euler steps on the same grid):\n");
    const char* pairs[][2] = {
        {"BM_wbwam_integrate_euler20<wbwam::eigen_backend<float>>", "BM_raw_loop_euler20<float>"},
        {"BM_wbwam_integrate_euler20<wbwam::eigen_backend<double>>", "BM_raw_loop_euler20<double>"},
        {"BM_wbwam_integrate_euler20<wbwam::plain_backend<double>>", "BM_raw_loop_euler20<double>"}};
    for (const auto& p : pairs)
      for (const char* arg : {"/1", "/16"}) {
        const auto a = cpu_ns_.find(std::string(p[0]) + arg), b = cpu_ns_.find(std::string(p[1]) + arg);
        if (a != cpu_ns_.end() && b != cpu_ns_.end())
          std::printf("  %-60s %6.3f\n", (std::string(p[0]) + arg).c_str(), a->second / b->second);
      }
  }

 private:
  std::map<std::string, double> cpu_ns_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  ratio_reporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print_ratios();
  benchmark::Shutdown();
  return 0;
}
