// SPDX-License-Identifier: BSD-3-Clause
// After warm-up, forward + backward + optimiser step make no heap allocation through Eigen.
// Eigen's heap guard is active in every build type (see tests/support/eigen_no_malloc.hpp).
#include "eigen_no_malloc.hpp"  // first: it defines eigen_assert for every Eigen header
#include <gtest/gtest.h>

#include "wbwam/nn.hpp"

using namespace wbwam;
using namespace wbwam::nn;
using test::eigen_assert_failure;
using test::without_malloc;

namespace {
matrix<float> random(pcg32& g, index_t r, index_t c) {
  matrix<float> m(r, c);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(standard_normal(g));
  return m;
}
}  // namespace

TEST(NoAlloc, GuardIsActive) {
  // The guard itself works: an Eigen heap allocation throws when disallowed.
  EXPECT_THROW(without_malloc([] {
                 matrix<float> m(64, 64);
                 m.setZero();
               }),
               eigen_assert_failure);
  EXPECT_TRUE(Eigen::internal::is_malloc_allowed());
}

TEST(NoAlloc, DitBlockTrainingStepAfterWarmup) {
  parameter_registry<float> reg;
  dit_block_config cfg{16, 24, 2, 8, 12, 1e-6};
  dit_block<float> block(reg, "blocks.0", cfg);
  time_embedder<float> te(reg, "", 16, cfg.dim);
  pcg32 g(70);
  block.init_default(g);
  te.init_default(g);
  for (auto& p : reg) p.value += 0.1f * random(g, p.value.rows(), p.value.cols());
  adamw<float> opt(reg);
  ema<float> avg(reg, 0.999);
  const index_t s = 10, l = 5;
  const matrix<float> x = random(g, s, cfg.dim), ctx = random(g, l, cfg.context_dim), dy = random(g, s, cfg.dim);
  Eigen::VectorXd t(2);
  t << 0.0, 700.0;
  time_index tt = time_index::Ones(s);
  tt.head(4).setZero();
  rope_table<float> rope;
  make_rope_3d(rope, 1, 2, 5, cfg.head_dim);
  mask_matrix mask = mask_matrix::Constant(s, s, true);
  mask.topRightCorner(4, 6).setConstant(false);
  typename dit_block<float>::workspace ws;
  typename time_embedder<float>::workspace tws;
  matrix<float> e(2, cfg.dim), e0(2, 6 * cfg.dim), y(s, cfg.dim), dx(s, cfg.dim), de0(2, 6 * cfg.dim),
      dctx(l, cfg.context_dim);
  auto step = [&] {
    reg.zero_grad();
    te.forward(tws, t, e, e0);
    block.forward(ws, x, e0, tt, &rope, &mask, ctx, y);
    de0.setZero();
    dctx.setZero();
    block.backward(ws, tt, &rope, dy, dx, de0, dctx);
    te.backward(tws, no_grad<float>(), de0);
    clip_grad_norm(reg, 1.0);
    opt.step(reg, 1e-3);
    avg.update(reg);
  };
  step();  // warm-up sizes the workspaces
  const matrix<float> y_warm = y;
  EXPECT_NO_THROW(without_malloc(step));
  EXPECT_TRUE(y.allFinite());
  EXPECT_GT((y - y_warm).cwiseAbs().maxCoeff(), 0.0f);  // the step changed the parameters
}

TEST(NoAlloc, CachedAttentionAfterWarmup) {
  parameter_registry<float> reg;
  self_attention<float> attn(reg, "self_attn", 16, 2, 8);
  pcg32 g(71);
  attn.init_default(g);
  const index_t c = 6, s = 4;
  const matrix<float> prefix = random(g, c, 16), tail = random(g, s, 16);
  rope_table<float> rp, rt;
  make_rope_1d(rp, c, 8);
  make_rope_1d(rt, s, 8, 10000.0, c);
  typename self_attention<float>::workspace wp, wt;
  kv_cache<float> cache;
  matrix<float> yp(c, 16), yt(s, 16);
  const mask_matrix mt = mask_matrix::Constant(s, c + s, true);
  attn.prefill(wp, prefix, &rp, nullptr, yp, cache);
  attn.forward_cached(wt, tail, &rt, cache, &mt, yt);
  const matrix<float> first = yt;
  EXPECT_NO_THROW(without_malloc([&] {
    for (int k = 0; k < 3; ++k) attn.forward_cached(wt, tail, &rt, cache, &mt, yt);
  }));
  EXPECT_EQ((yt - first).cwiseAbs().maxCoeff(), 0.0f);
}
