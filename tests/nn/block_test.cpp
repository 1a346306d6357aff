// SPDX-License-Identifier: BSD-3-Clause
// Time conditioning, adaLN-Zero modulation and the DiT block.
#include <gtest/gtest.h>

#include <cmath>

#include "gradcheck.hpp"
#include "wbwam/nn/dit_block.hpp"
#include "wbwam/nn/time_embedding.hpp"

using namespace wbwam;
using namespace wbwam::nn;
using test::mat;

TEST(TimestepEmbedding, ClosedForm) {
  EXPECT_DOUBLE_EQ(model_timestep(0.25), 250.0);
  // dim 4: half 2, ω = (1, 10000^(−1/2) = 0.01) → [cos t, cos 0.01t, sin t, sin 0.01t]
  Eigen::VectorXd t(3);
  t << 0.0, 500.0, 1000.0 * 0.9;
  mat e(3, 4);
  timestep_embedding<double>(t, e);
  for (index_t n = 0; n < 3; ++n) {
    EXPECT_NEAR(e(n, 0), std::cos(t(n)), 1e-12);
    EXPECT_NEAR(e(n, 1), std::cos(0.01 * t(n)), 1e-12);
    EXPECT_NEAR(e(n, 2), std::sin(t(n)), 1e-12);
    EXPECT_NEAR(e(n, 3), std::sin(0.01 * t(n)), 1e-12);
  }
  // dim 256 at t = 0: cos half ones, sin half zeros; column j+128 at t = 1 is sin(10000^(−j/128)).
  Eigen::VectorXd t2(2);
  t2 << 0.0, 1.0;
  mat e2(2, 256);
  timestep_embedding<double>(t2, e2);
  EXPECT_EQ(e2.row(0).head(128).minCoeff(), 1.0);
  EXPECT_EQ(e2.row(0).tail(128).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_NEAR(e2(1, 128 + 64), std::sin(0.01), 1e-12);
  EXPECT_NEAR(e2(1, 32), std::cos(std::pow(10.0, -1.0)), 1e-12);  // 10000^(−32/128) = 0.1
  mat odd(2, 5);
  EXPECT_THROW(timestep_embedding<double>(t2, odd), wbwam::error);
  t2(1) = std::nan("");
  EXPECT_THROW(timestep_embedding<double>(t2, e2), wbwam::error);
}

TEST(TimeEmbedder, ZeroProjectionAtInitAndBackward) {
  parameter_registry<double> reg;
  time_embedder<double> te(reg, "", 8, 5);
  EXPECT_TRUE(reg.contains("time_embedding.0.weight"));
  EXPECT_TRUE(reg.contains("time_embedding.2.bias"));
  EXPECT_EQ(reg.get("time_projection.1.weight").shape, (std::vector<index_t>{30, 5}));
  pcg32 g(40);
  te.init_default(g);
  Eigen::VectorXd t(2);
  t << 0.0, 731.0;
  typename time_embedder<double>::workspace ws;
  mat e(2, 5), e0(2, 30);
  te.forward(ws, t, e, e0);
  EXPECT_EQ(e0.cwiseAbs().maxCoeff(), 0.0);  // adaLN-Zero
  EXPECT_GT(e.cwiseAbs().maxCoeff(), 0.0);
  for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3);
  const mat we = test::random_matrix(g, 2, 5), we0 = test::random_matrix(g, 2, 30);
  auto loss = [&] {
    te.forward(ws, t / 1000.0, e, e0);  // small t keeps the sinusoid smooth for differences
    return test::probe(e, we) + test::probe(e0, we0);
  };
  reg.zero_grad();
  loss();
  te.backward(ws, we, we0);
  test::expect_param_grads(reg, loss);
}

TEST(Modulation, ModulateAndGatedResidualBackward) {
  pcg32 g(41);
  const index_t s = 5, d = 3, n = 2;
  mat xn = test::random_matrix(g, s, d), m = test::random_matrix(g, n, 6 * d), y = test::random_matrix(g, s, d);
  time_index tt(s);
  tt << 0, 1, 1, 0, 1;
  const mat w = test::random_matrix(g, s, d);
  // Hand check of one entry: out[1] = xn[1] ⊙ (1 + m[1, scale]) + m[1, shift] for shift chunk 3.
  mat out(s, d);
  modulate<double>(xn, m, 3, tt, out);
  EXPECT_NEAR(out(1, 2), xn(1, 2) * (1 + m(1, 4 * d + 2)) + m(1, 3 * d + 2), 1e-15);
  auto lmod = [&] {
    modulate<double>(xn, m, 3, tt, out);
    return test::probe(out, w);
  };
  mat dxn(s, d), dm = mat::Zero(n, 6 * d);
  modulate_backward<double>(xn, m, 3, tt, w, dxn, dm);
  test::expect_grad_near(dxn, test::numeric_gradient(xn, lmod), 1e-6, "modulate dxn");
  test::expect_grad_near(dm, test::numeric_gradient(m, lmod), 1e-6, "modulate dm");
  const mat x0 = test::random_matrix(g, s, d);
  auto lres = [&] {
    mat x = x0;
    gated_residual<double>(y, m, 5, tt, x);
    return test::probe(x, w);
  };
  mat dy(s, d);
  dm.setZero();
  gated_residual_backward<double>(y, m, 5, tt, w, dy, dm);
  test::expect_grad_near(dy, test::numeric_gradient(y, lres), 1e-6, "gated dy");
  test::expect_grad_near(dm, test::numeric_gradient(m, lres), 1e-6, "gated dm");
  time_index bad(s);
  bad << 0, 1, 2, 0, 1;  // row 2 does not exist
  EXPECT_THROW(modulate<double>(xn, m, 3, bad, out), wbwam::error);
  EXPECT_THROW(modulate<double>(xn, m, 3, time_index::Zero(s - 1), out), wbwam::error);
}

namespace {
dit_block_config small_config() {
  dit_block_config c;
  c.dim = 6;
  c.ffn_dim = 10;
  c.heads = 2;
  c.head_dim = 4;
  c.context_dim = 5;
  return c;
}
}  // namespace

TEST(DitBlock, AdaLnZeroInitIsIdentity) {
  parameter_registry<double> reg;
  const auto cfg = small_config();
  dit_block<double> block(reg, "blocks.0", cfg, /*cross_attention=*/false);
  time_embedder<double> te(reg, "", 8, cfg.dim);
  pcg32 g(42);
  block.init_default(g);
  te.init_default(g);
  // The base's shift/scale chunks are random, the gate chunks zero.
  const auto& base = block.modulation().base().value;
  EXPECT_GT(base.row(0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(base.row(2).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(base.row(5).cwiseAbs().maxCoeff(), 0.0);
  const index_t s = 7;
  const mat x = test::random_matrix(g, s, cfg.dim);
  Eigen::VectorXd t(2);
  t << 0.0, 640.0;
  mat e(2, cfg.dim), e0(2, 6 * cfg.dim);
  typename time_embedder<double>::workspace tws;
  te.forward(tws, t, e, e0);
  time_index tt = time_index::Ones(s);
  tt(0) = 0;
  rope_table<double> rope;
  make_rope_1d(rope, s, cfg.head_dim);
  typename dit_block<double>::workspace ws;
  mat y(s, cfg.dim);
  block.forward(ws, x, e0, tt, &rope, nullptr, mat(0, cfg.context_dim), y);
  EXPECT_EQ((y - x).cwiseAbs().maxCoeff(), 0.0);
  // The gates still receive gradient, so training leaves the identity.
  reg.zero_grad();
  mat dx(s, cfg.dim), de0 = mat::Zero(2, 6 * cfg.dim);
  block.backward(ws, tt, &rope, mat::Ones(s, cfg.dim), dx, de0, no_grad<double>());
  EXPECT_GT(block.modulation().base().grad.row(2).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT(block.modulation().base().grad.row(5).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((dx - mat::Ones(s, cfg.dim)).cwiseAbs().maxCoeff(), 0.0);
}

TEST(DitBlock, BackwardMatchesCentralDifferences) {
  parameter_registry<double> reg;
  const auto cfg = small_config();
  dit_block<double> block(reg, "blocks.0", cfg);
  for (const char* name : {"blocks.0.modulation", "blocks.0.norm3.weight", "blocks.0.self_attn.norm_k.weight",
                           "blocks.0.cross_attn.o.bias", "blocks.0.ffn.2.weight"})
    EXPECT_TRUE(reg.contains(name)) << name;
  pcg32 g(43);
  block.init_default(g);
  for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3);
  const index_t s = 5, l = 3;
  mat x = test::random_matrix(g, s, cfg.dim), ctx = test::random_matrix(g, l, cfg.context_dim),
      e0 = test::random_matrix(g, 2, 6 * cfg.dim, 0.5);
  const mat w = test::random_matrix(g, s, cfg.dim);
  time_index tt(s);
  tt << 0, 0, 1, 1, 1;
  rope_table<double> rope;
  make_rope_1d(rope, s, cfg.head_dim);
  mask_matrix mask = mask_matrix::Constant(s, s, true);
  mask.topRightCorner(2, 3).setConstant(false);
  typename dit_block<double>::workspace ws;
  mat y(s, cfg.dim), dx(s, cfg.dim), de0 = mat::Zero(2, 6 * cfg.dim), dctx = mat::Zero(l, cfg.context_dim);
  auto loss = [&] {
    block.forward(ws, x, e0, tt, &rope, &mask, ctx, y);
    return test::probe(y, w);
  };
  reg.zero_grad();
  loss();
  block.backward(ws, tt, &rope, w, dx, de0, dctx);
  test::expect_grad_near(dx, test::numeric_gradient(x, loss), 1e-6, "dx");
  test::expect_grad_near(de0, test::numeric_gradient(e0, loss), 1e-6, "de0");
  test::expect_grad_near(dctx, test::numeric_gradient(ctx, loss), 1e-6, "dcontext");
  test::expect_param_grads(reg, loss);
}
