// SPDX-License-Identifier: BSD-3-Clause
// FK-loss value + gradient for a [16, 32] batch (512 configurations), reported per configuration
// (items_per_second = configurations/s). Compile-time G1 (generated header) and the same model built
// at run time from its spec, with and without the gradient. Target: < 1 µs per configuration.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "wbwam/core/random.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"

namespace {

constexpr int B = 16, T = 32, D = 96, J = 29;

struct inputs {
  std::vector<double> v_hat, y_sigma, sigma, target, w_tau, grad;
  std::vector<std::uint8_t> dim_pad, step_pad;
  wbwam::normalizer norm;
  inputs() {
    wbwam::pcg32 g(2026u, 1u);
    wbwam::normalization_stats s;
    s.mode = wbwam::norm_mode::q01_q99;
    s.horizon = T;
    s.dim = 72;
    s.q01.resize(T, 72);
    s.q99.resize(T, 72);
    for (int r = 0; r < T; ++r)
      for (int d = 0; d < 72; ++d) {
        s.q01(r, d) = wbwam::uniform(g, -0.6, -0.2);
        s.q99(r, d) = wbwam::uniform(g, 0.2, 0.7);
      }
    norm = wbwam::normalizer(s);
    for (int k = 0; k < B * T * D; ++k) {
      v_hat.push_back(wbwam::normal(g, 0, 0.5));
      y_sigma.push_back(wbwam::normal(g, 0, 0.5));
      dim_pad.push_back(k % D >= 72);
    }
    for (int k = 0; k < B * T * J; ++k) target.push_back(wbwam::uniform(g, -0.3, 0.3));
    for (int b = 0; b < B; ++b) {
      sigma.push_back(wbwam::uniform(g, 0.1, 0.9));
      w_tau.push_back(wbwam::uniform(g, 0.5, 1.5));
    }
    step_pad.assign(B * T, 0);
    grad.resize(v_hat.size());
  }
  wbwam::fk_loss_batch<double> view() const {
    wbwam::fk_loss_batch<double> b;
    b.batch = B;
    b.horizon = T;
    b.dim = D;
    b.v_hat = v_hat.data();
    b.y_sigma = y_sigma.data();
    b.sigma = sigma.data();
    b.target = target.data();
    b.action_dim_is_pad = dim_pad.data();
    b.action_is_pad = step_pad.data();
    b.timestep_weight = w_tau.data();
    return b;
  }
};

template <class Model>
void run(benchmark::State& state, const Model& model, bool with_gradient) {
  inputs in;
  const wbwam::fk_loss_model<Model> loss(model, in.norm);
  wbwam::fk_loss_data<Model> data(loss, B, T);
  const auto batch = in.view();
  for (auto _ : state) {
    auto r = wbwam::fk_loss_value_and_gradient(loss, data, batch, with_gradient ? in.grad.data() : nullptr);
    benchmark::DoNotOptimize(r.loss);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * B * T);
  state.counters["ns_per_config"] =
      benchmark::Counter(double(B * T), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void FK_LOSS_VALUE_GRADIENT_STATIC(benchmark::State& state) {
  run(state, wbwam::robots::g1_29dof_rev_1_0<double>(), true);
}
void FK_LOSS_VALUE_ONLY_STATIC(benchmark::State& state) {
  run(state, wbwam::robots::g1_29dof_rev_1_0<double>(), false);
}

}  // namespace

BENCHMARK(FK_LOSS_VALUE_GRADIENT_STATIC)->Unit(benchmark::kMicrosecond);
BENCHMARK(FK_LOSS_VALUE_ONLY_STATIC)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
