// SPDX-License-Identifier: BSD-3-Clause
// The MoT at the miniature size of issue 4: D_v 256, D_a 128, 4 heads × 32, 4 layers, 147 video
// tokens (3 latent frames of 7×7), 32 action tokens, 16 text tokens (+1 proprio); text width 256.
// (1) one training step at batch 16 (forward, backward, AdamW) at 1 and 2 threads
// (training_config::threads; the argument; wall time, since the work is on two threads, and the
// process's CPU time over all threads); (2) a 20-step cached action-only
// Euler denoise at batch 1 (with and without the once-per-observation prefill); (3) the IDM action
// phase over the whole 3-frame video: 20 joint forwards (the engine before issue 10) against one
// whole-video prefill + 20 cached steps (the engine now).
#include <benchmark/benchmark.h>

#include "wbwam/model/inference.hpp"
#include "wbwam/model/training_step.hpp"
#include "wbwam/nn/optim.hpp"

using namespace wbwam;
using namespace wbwam::model;

namespace {
matrix<float> random(pcg32& g, index_t r, index_t c) {
  matrix<float> m(r, c);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(standard_normal(g));
  return m;
}
const video_grid grid{3, 7, 7};
constexpr index_t actions = 32, text_tokens = 16;

struct net_fixture {
  nn::parameter_registry<float> reg;
  mot_config cfg;
  mot<float> net;
  net_fixture() : net(reg, cfg) {
    pcg32 g(1);
    net.init_default(g);
    for (auto& p : reg) p.value += 0.02f * random(g, p.value.rows(), p.value.cols());
  }
};
}  // namespace

static void BM_mot_training_step_batch16(benchmark::State& state) {
  net_fixture f;
  pcg32 g(2);
  std::vector<matrix<float>> video, action, text, proprio;
  std::vector<training_sample<float>> batch;
  for (int b = 0; b < 16; ++b) {
    video.push_back(random(g, grid.tokens(), f.cfg.latent_channels));
    action.push_back(random(g, actions, f.cfg.action_channels));
    text.push_back(random(g, text_tokens, f.cfg.text_dim));
    proprio.push_back(random(g, 1, f.cfg.proprio_dim));
  }
  const matrix<float> no_mask(0, f.cfg.action_channels);
  for (int b = 0; b < 16; ++b)
    batch.push_back(training_sample<float>{video[b], grid, true, action[b], no_mask, text[b], proprio[b]});
  nn::adamw<float> opt(f.reg);
  training_workspace<float> ws;
  const shifted_uniform_sampler sampler(5.0);
  const gaussian_bump_weight weight(5.0);
  auto tc = training_config::legacy_joint();  // the plain step bench_mot_torch.py mirrors
  tc.threads = static_cast<unsigned>(state.range(0));
  for (auto _ : state) {
    f.reg.zero_grad();
    const auto loss =
        mot_training_step(f.net, ws, std::span<const training_sample<float>>(batch), sampler, sampler, weight, g, tc);
    nn::clip_grad_norm(f.reg, 1.0);
    opt.step(f.reg, 1e-4);
    benchmark::DoNotOptimize(loss.total);
  }
  state.counters["params"] = static_cast<double>(f.reg.numel());
}
BENCHMARK(BM_mot_training_step_batch16)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->MeasureProcessCPUTime()  // CPU: every thread's
    ->Unit(benchmark::kMillisecond)
    ->MinTime(5.0);

namespace {
template <bool WithPrefill>
void denoise(benchmark::State& state) {
  net_fixture f;
  pcg32 g(3);
  const matrix<float> frame0 = random(g, grid.tokens_per_frame(), f.cfg.latent_channels);
  const matrix<float> text = random(g, text_tokens, f.cfg.text_dim), proprio = random(g, 1, f.cfg.proprio_dim);
  typename mot<float>::workspace wp, wa;
  action_cache<float> cache;
  matrix<float> a(actions, f.cfg.action_channels), v(actions, f.cfg.action_channels);
  const matrix<float> noise = random(g, actions, f.cfg.action_channels);
  f.net.prefill(wp, cache, frame0, grid.height, grid.width, text, proprio);
  constexpr int steps = 20;
  double sigma[steps + 1];
  for (int k = 0; k <= steps; ++k) {
    const double u = 1.0 - static_cast<double>(k) / steps;
    sigma[k] = 5.0 * u / (1.0 + 4.0 * u);  // φ₅(u)
  }
  for (auto _ : state) {
    if (WithPrefill) f.net.prefill(wp, cache, frame0, grid.height, grid.width, text, proprio);
    a = noise;
    for (int k = 0; k < steps; ++k) {
      f.net.action_step(wa, cache, a, wbwam::model_timestep(sigma[k]), nullptr, v);
      a += static_cast<float>(sigma[k + 1] - sigma[k]) * v;
    }
    benchmark::DoNotOptimize(a.data());
  }
}
}  // namespace

static void BM_mot_denoise20_cached(benchmark::State& state) { denoise<false>(state); }
static void BM_mot_prefill_and_denoise20(benchmark::State& state) { denoise<true>(state); }
BENCHMARK(BM_mot_denoise20_cached)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_mot_prefill_and_denoise20)->Unit(benchmark::kMillisecond);

namespace {
template <bool Cached>
void idm_action_phase(benchmark::State& state) {
  net_fixture f;
  pcg32 g(4);
  const matrix<float> video = random(g, grid.tokens(), f.cfg.latent_channels);
  const matrix<float> text = random(g, text_tokens, f.cfg.text_dim), proprio = random(g, 1, f.cfg.proprio_dim);
  const matrix<float> noise = random(g, actions, f.cfg.action_channels);
  typename mot<float>::workspace wp, wa, wj;
  action_cache<float> cache;
  const mask_matrix mask = make_joint_mask(grid, actions, action_video_access::all);
  matrix<float> a(actions, f.cfg.action_channels), v(actions, f.cfg.action_channels),
      vv(grid.tokens(), f.cfg.latent_channels);
  const shifted_schedule sched(20, 5.0);
  for (auto _ : state) {
    if (Cached) f.net.prefill(wp, cache, video, grid, text, proprio);
    a = noise;
    for (std::size_t k = 0; k < sched.steps(); ++k) {
      const double t = wbwam::model_timestep(sched.sigma(k));
      if (Cached)
        f.net.action_step(wa, cache, a, t, nullptr, v);
      else
        f.net.forward(wj, mot_inputs<float>{video, grid, 0.0, a, t, text, proprio, &mask}, vv, v);
      a += static_cast<float>(sched.sigma(k + 1) - sched.sigma(k)) * v;
    }
    benchmark::DoNotOptimize(a.data());
  }
}
}  // namespace

static void BM_mot_idm_actions20_joint_forward(benchmark::State& state) { idm_action_phase<false>(state); }
static void BM_mot_idm_actions20_prefill_cached(benchmark::State& state) { idm_action_phase<true>(state); }
BENCHMARK(BM_mot_idm_actions20_joint_forward)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_mot_idm_actions20_prefill_cached)->Unit(benchmark::kMillisecond);
