// SPDX-License-Identifier: BSD-3-Clause
// Module timings at the miniature WB-WAM size of issue 4 (D_v 256, D_a 128, 4 heads × 32,
// 147 video tokens = 3 latent frames of 7×7, 32 action tokens, 16 text + 1 proprio context tokens).
// float32, single thread unless Eigen is built with OpenMP.
#include <benchmark/benchmark.h>

#include "wbwam/nn.hpp"

using namespace wbwam;
using namespace wbwam::nn;

namespace {
matrix<float> random(pcg32& g, index_t r, index_t c) {
  matrix<float> m(r, c);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(standard_normal(g));
  return m;
}

struct block_fixture {
  parameter_registry<float> reg;
  dit_block_config cfg;
  dit_block<float> block;
  index_t s, l = 17;
  matrix<float> x, ctx, e0, y, dy, dx, de0, dctx;
  time_index tt;
  rope_table<float> rope;
  mask_matrix mask;
  typename dit_block<float>::workspace ws;

  block_fixture(index_t dim, index_t ffn, index_t tokens, index_t frames)
      : cfg{dim, ffn, 4, 32, dim, 1e-6}, block(reg, "blocks.0", cfg), s(tokens) {
    pcg32 g(1);
    block.init_default(g);
    for (auto& p : reg) p.value += 0.05f * random(g, p.value.rows(), p.value.cols());
    x = random(g, s, dim);
    ctx = random(g, l, dim);
    e0 = 0.1f * random(g, 2, 6 * dim);
    dy = random(g, s, dim);
    y.resize(s, dim);
    dx.resize(s, dim);
    de0.resize(2, 6 * dim);
    dctx.resize(l, dim);
    tt = time_index::Ones(s);
    if (frames > 0) {
      make_rope_3d(rope, frames, 7, 7, 32);
      tt.head(49).setZero();
    } else {
      make_rope_1d(rope, s, 32);
    }
    mask = mask_matrix::Constant(s, s, true);
    if (frames > 0) mask.topRightCorner(49, s - 49).setConstant(false);  // first-frame causal
  }
  void forward() { block.forward(ws, x, e0, tt, &rope, &mask, ctx, y); }
  void backward() {
    de0.setZero();
    dctx.setZero();
    block.backward(ws, tt, &rope, dy, dx, de0, dctx);
  }
};
}  // namespace

/// One video-expert block (D 256, FFN 1024) on 147 tokens: forward + backward, per sample.
static void BM_dit_block_video_fwd_bwd(benchmark::State& state) {
  block_fixture f(256, 1024, 147, 3);
  for (auto _ : state) {
    f.forward();
    f.backward();
    benchmark::DoNotOptimize(f.dx.data());
  }
}
BENCHMARK(BM_dit_block_video_fwd_bwd)->Unit(benchmark::kMicrosecond);

/// One action-expert block (D 128, FFN 512) on 32 tokens: forward only.
static void BM_dit_block_action_fwd(benchmark::State& state) {
  block_fixture f(128, 512, 32, 0);
  for (auto _ : state) {
    f.forward();
    benchmark::DoNotOptimize(f.y.data());
  }
}
BENCHMARK(BM_dit_block_action_fwd)->Unit(benchmark::kMicrosecond);

/// Action self-attention (D 128 → 4 × 32) over [49 cached frame-0 K/V ; 32 own tokens].
static void BM_attention_cached_action(benchmark::State& state) {
  parameter_registry<float> reg;
  self_attention<float> attn(reg, "a", 128, 4, 32);
  pcg32 g(2);
  attn.init_default(g);
  kv_cache<float> cache;
  cache.k = random(g, 49, 128);
  cache.v = random(g, 49, 128);
  const matrix<float> x = random(g, 32, 128);
  rope_table<float> rope;
  make_rope_1d(rope, 32, 32);
  const mask_matrix mask = mask_matrix::Constant(32, 81, true);
  typename self_attention<float>::workspace ws;
  matrix<float> y(32, 128);
  for (auto _ : state) {
    attn.forward_cached(ws, x, &rope, cache, &mask, y);
    benchmark::DoNotOptimize(y.data());
  }
}
BENCHMARK(BM_attention_cached_action)->Unit(benchmark::kMicrosecond);

/// AdamW step over 4 video blocks' worth of parameters (~3.9 M floats).
static void BM_adamw_step(benchmark::State& state) {
  parameter_registry<float> reg;
  dit_block_config cfg{256, 1024, 4, 32, 256, 1e-6};
  std::vector<dit_block<float>> blocks;
  for (int i = 0; i < 4; ++i) blocks.emplace_back(reg, "blocks." + std::to_string(i), cfg);
  pcg32 g(3);
  for (auto& p : reg) p.grad = random(g, p.value.rows(), p.value.cols());
  adamw<float> opt(reg);
  for (auto _ : state) {
    opt.step(reg, 1e-4);
    benchmark::ClobberMemory();
  }
  state.counters["params"] = static_cast<double>(reg.numel());
}
BENCHMARK(BM_adamw_step)->Unit(benchmark::kMicrosecond);
