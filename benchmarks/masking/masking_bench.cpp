// SPDX-License-Identifier: BSD-3-Clause
// Loss assembly for a [16, 32, 96] batch: path y_σ = (1 − σ)·y0 + σ·ε, u = ε − y0, reference masking
// (zero y0, y_σ, u), full-tensor loss and ∂L/∂v̂. The named comparison is a naive fused hand loop over
// raw arrays doing the same arithmetic (no checks); the ratios to it are printed at the end.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/masking.hpp"

namespace {
using namespace wbwam;
constexpr shape3 shape{16, 32, 96};

template <TensorBackend Backend>
struct bench_batch {
  typename Backend::tensor y0, eps, y_sigma, u, v_hat, mask, grad;
  std::vector<typename Backend::scalar> sigma, w;
  bench_batch()
      : y0(Backend::make(shape)),
        eps(Backend::make(shape)),
        y_sigma(Backend::make(shape)),
        u(Backend::make(shape)),
        v_hat(Backend::make(shape)),
        mask(Backend::make(shape)),
        grad(Backend::make(shape)) {
    using S = typename Backend::scalar;
    pcg32 g(7);
    std::vector<sample_annotation<g1_wuji_layout>> ann;
    for (index_t b = 0; b < shape.batch; ++b) {
      sigma.push_back(S(uniform(g, 0.05, 0.95)));
      w.push_back(S(uniform(g, 0.5, 1.5)));
      ann.push_back(g1_annotation(static_cast<g1_source>(b % 3), b % 4 == 0 ? 20 : 32));
      for (index_t t = 0; t < shape.horizon; ++t)
        for (index_t d = 0; d < shape.dim; ++d) {
          Backend::at(Backend::view_of(y0), b, t, d) = S(normal(g, 0, 0.5));
          Backend::at(Backend::view_of(eps), b, t, d) = S(standard_normal(g));
          Backend::at(Backend::view_of(v_hat), b, t, d) = S(standard_normal(g));
        }
    }
    build_action_mask<g1_wuji_layout, Backend>(Backend::view_of(mask), ann);
  }
};

template <TensorBackend Backend>
void loss_assembly(benchmark::State& state) {
  using S = typename Backend::scalar;
  bench_batch<Backend> f;
  const reference_masking st;
  for (auto _ : state) {
    for (index_t b = 0; b < shape.batch; ++b) {
      const S sg = f.sigma[static_cast<std::size_t>(b)];
      const auto y0b = Backend::sample(Backend::view_of(std::as_const(f.y0)), b);
      const auto eb = Backend::sample(Backend::view_of(std::as_const(f.eps)), b);
      Backend::axpby(Backend::sample(Backend::view_of(f.y_sigma), b), S(1) - sg, y0b, sg, eb);
      Backend::axpby(Backend::sample(Backend::view_of(f.u), b), S(1), eb, S(-1), y0b);
    }
    st.template prepare<Backend>(Backend::view_of(f.y0), Backend::view_of(f.y_sigma), Backend::view_of(f.u),
                                 Backend::view_of(std::as_const(f.mask)));
    const S l = st.template loss<Backend>(Backend::view_of(std::as_const(f.v_hat)),
                                          Backend::view_of(std::as_const(f.u)), Backend::view_of(std::as_const(f.mask)),
                                          std::span<const S>(f.w), Backend::view_of(f.grad));
    benchmark::DoNotOptimize(l);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * shape.size());
}

void BM_loss_assembly_eigen_double(benchmark::State& s) { loss_assembly<eigen_backend<double>>(s); }
void BM_loss_assembly_eigen_float(benchmark::State& s) { loss_assembly<eigen_backend<float>>(s); }
void BM_loss_assembly_plain_double(benchmark::State& s) { loss_assembly<plain_backend<double>>(s); }

/// The comparison: one fused naive loop over raw arrays, no input validation.
template <class S>
void naive_hand_loop(benchmark::State& state) {
  using EB = eigen_backend<S>;
  bench_batch<EB> f;
  const index_t per = shape.horizon * shape.dim;
  const S n = static_cast<S>(shape.size());
  S* y0 = f.y0.data.data();
  const S* eps = f.eps.data.data();
  S* ys = f.y_sigma.data.data();
  S* u = f.u.data.data();
  const S* v = f.v_hat.data.data();
  const S* m = f.mask.data.data();
  S* g = f.grad.data.data();
  for (auto _ : state) {
    S total = 0;
    for (index_t b = 0; b < shape.batch; ++b) {
      const S sg = f.sigma[static_cast<std::size_t>(b)], wb = f.w[static_cast<std::size_t>(b)];
      S sum = 0;
      for (index_t i = b * per; i < (b + 1) * per; ++i) {
        ys[i] = ((1 - sg) * y0[i] + sg * eps[i]) * m[i];
        u[i] = (eps[i] - y0[i]) * m[i];
        y0[i] *= m[i];
        const S e = v[i] - u[i];
        sum += e * e;
        g[i] = 2 * wb * e / n;
      }
      total += wb * sum;
    }
    total /= n;
    benchmark::DoNotOptimize(total);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * shape.size());
}
void BM_naive_hand_loop_double(benchmark::State& s) { naive_hand_loop<double>(s); }
void BM_naive_hand_loop_float(benchmark::State& s) { naive_hand_loop<float>(s); }

BENCHMARK(BM_naive_hand_loop_double);
BENCHMARK(BM_naive_hand_loop_float);
BENCHMARK(BM_loss_assembly_eigen_double);
BENCHMARK(BM_loss_assembly_eigen_float);
BENCHMARK(BM_loss_assembly_plain_double);

/// The usual console table, then "library / naive" CPU-time ratios (medians when repetitions are used).
class ratio_console : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if (r.run_type == Run::RT_Iteration || median) {
        std::string name = r.benchmark_name();
        if (median) name = name.substr(0, name.rfind("_median"));
        if (median || cpu_ns_.count(name) == 0 || !has_median_[name]) cpu_ns_[name] = r.GetAdjustedCPUTime();
        if (median) has_median_[name] = true;
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  /// Each BM_loss_assembly_<backend>_<scalar> against BM_naive_hand_loop_<scalar>.
  void print_ratios() const {
    std::printf("\nCPU time relative to the naive fused loop of the same scalar:\n");
    for (const auto& [name, ns] : cpu_ns_) {
      if (name.rfind("BM_loss_assembly_", 0) != 0) continue;
      const std::string scalar = name.substr(name.rfind('_') + 1);
      const auto naive = cpu_ns_.find("BM_naive_hand_loop_" + scalar);
      if (naive == cpu_ns_.end()) continue;
      std::printf("  %-32s %8.1f us vs %8.1f us  ratio %.2f\n", name.c_str(), ns / 1e3, naive->second / 1e3,
                  ns / naive->second);
    }
  }

 private:
  std::map<std::string, double> cpu_ns_;
  std::map<std::string, bool> has_median_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  ratio_console reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print_ratios();
  benchmark::Shutdown();
  return 0;
}
