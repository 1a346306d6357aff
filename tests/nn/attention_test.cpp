// SPDX-License-Identifier: BSD-3-Clause
// Attention: the SDPA core with masks, RoPE, self-attention with a K/V cache, cross-attention.
#include "wbwam/nn/attention.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "gradcheck.hpp"

using namespace wbwam;
using namespace wbwam::nn;
using test::mat;

namespace {

mask_matrix random_mask(pcg32& g, index_t r, index_t c, double p_true) {
  mask_matrix m(r, c);
  for (index_t i = 0; i < r; ++i)
    for (index_t j = 0; j < c; ++j) m(i, j) = uniform01(g) < p_true;
  return m;
}

/// Attention written directly from the definition, one head at a time, for comparison.
mat naive_attention(const mat& q, const mat& k, const mat& v, const mask_matrix* mask, index_t heads) {
  const index_t dh = q.cols() / heads;
  mat out = mat::Zero(q.rows(), q.cols());
  for (index_t h = 0; h < heads; ++h)
    for (index_t i = 0; i < q.rows(); ++i) {
      std::vector<double> w(static_cast<std::size_t>(k.rows()), 0.0);
      double z = 0;
      for (index_t j = 0; j < k.rows(); ++j) {
        if (mask && !(*mask)(i, j)) continue;
        double s = 0;
        for (index_t c = 0; c < dh; ++c) s += q(i, h * dh + c) * k(j, h * dh + c);
        w[static_cast<std::size_t>(j)] = std::exp(s / std::sqrt(static_cast<double>(dh)));
        z += w[static_cast<std::size_t>(j)];
      }
      if (z == 0) continue;
      for (index_t j = 0; j < k.rows(); ++j)
        for (index_t c = 0; c < dh; ++c) out(i, h * dh + c) += w[static_cast<std::size_t>(j)] / z * v(j, h * dh + c);
    }
  return out;
}

}  // namespace

TEST(Sdpa, MatchesDefinitionWithMaskAndFullyMaskedRowIsZero) {
  pcg32 g(21);
  const index_t heads = 3, dh = 4, sq = 5, sk = 7;
  const mat q = test::random_matrix(g, sq, heads * dh), k = test::random_matrix(g, sk, heads * dh),
            v = test::random_matrix(g, sk, heads * dh);
  mask_matrix mask = random_mask(g, sq, sk, 0.6);
  mask.row(2).setConstant(false);  // a query that may attend to nothing
  sdpa<double> core(heads, dh);
  typename sdpa<double>::workspace ws;
  mat out(sq, heads * dh);
  core.forward(ws, q, k, v, &mask, out);
  EXPECT_LT((out - naive_attention(q, k, v, &mask, heads)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(out.row(2).cwiseAbs().maxCoeff(), 0.0);
  core.forward(ws, q, k, v, nullptr, out);
  EXPECT_LT((out - naive_attention(q, k, v, nullptr, heads)).cwiseAbs().maxCoeff(), 1e-12);
  mask_matrix bad(sq, sk + 1);
  EXPECT_THROW(core.forward(ws, q, k, v, &bad, out), wbwam::error);
}

TEST(Sdpa, BackwardMatchesCentralDifferences) {
  pcg32 g(22);
  const index_t heads = 2, dh = 3, sq = 4, sk = 6;
  mat q = test::random_matrix(g, sq, heads * dh), k = test::random_matrix(g, sk, heads * dh),
      v = test::random_matrix(g, sk, heads * dh);
  const mat w = test::random_matrix(g, sq, heads * dh);
  mask_matrix mask = random_mask(g, sq, sk, 0.5);
  mask.row(1).setConstant(false);
  mask(0, 0) = true;
  sdpa<double> core(heads, dh);
  typename sdpa<double>::workspace ws;
  mat out(sq, heads * dh), dq(sq, heads * dh), dk(sk, heads * dh), dv(sk, heads * dh);
  const mask_matrix* masks[] = {nullptr, &mask};
  for (const mask_matrix* m : masks) {
    auto loss = [&] {
      core.forward(ws, q, k, v, m, out);
      return test::probe(out, w);
    };
    loss();
    core.backward(ws, q, k, v, w, dq, dk, dv);
    test::expect_grad_near(dq, test::numeric_gradient(q, loss), 1e-6, "dq");
    test::expect_grad_near(dk, test::numeric_gradient(k, loss), 1e-6, "dk");
    test::expect_grad_near(dv, test::numeric_gradient(v, loss), 1e-6, "dv");
    if (m) {
      EXPECT_EQ(dq.row(1).cwiseAbs().maxCoeff(), 0.0);
    }
  }
}

TEST(Sdpa, HiddenKeysDoNotInfluenceQueriesTheyAreHiddenFrom) {
  pcg32 g(23);
  const index_t heads = 2, dh = 4, s = 6;
  mat q = test::random_matrix(g, s, heads * dh), k = test::random_matrix(g, s, heads * dh),
      v = test::random_matrix(g, s, heads * dh);
  mask_matrix mask = mask_matrix::Constant(s, s, true);
  mask.col(4).topRows(3).setConstant(false);  // token 4 hidden from queries 0..2
  sdpa<double> core(heads, dh);
  typename sdpa<double>::workspace ws;
  mat a(s, heads * dh), b(s, heads * dh);
  core.forward(ws, q, k, v, &mask, a);
  k.row(4) += test::random_matrix(g, 1, heads * dh, 5.0);
  v.row(4) += test::random_matrix(g, 1, heads * dh, 5.0);
  core.forward(ws, q, k, v, &mask, b);
  EXPECT_EQ((a.topRows(3) - b.topRows(3)).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT((a.bottomRows(3) - b.bottomRows(3)).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(Rope, ThreeDSplitIsTheReferencesWhereverItRuns) {
  // Reference (`wan_video_dit.py` precompute_freqs_cis_3d): f = d − 2⌊d/3⌋, h = w = ⌊d/3⌋.
  // ⌊d/3⌋ ≠ 2⌊d/6⌋ exactly when d ≡ 4 (mod 6) — e.g. d = 64: 21 vs 20 — and there ⌊d/3⌋ is odd, so
  // the reference's table has d/2 − 1 rotary pairs and cannot be applied (checked: it throws).
  for (index_t d = 6; d <= 600; d += 2) {
    const index_t third = d / 3, wan = 2 * (d / 6);
    const rope_3d_split s = rope_3d_split_of(d);
    EXPECT_EQ(s.frame + s.height + s.width, d);
    EXPECT_EQ(s.height % 2 + s.frame % 2, 0) << d;
    if (d % 6 != 4) {
      EXPECT_EQ(third, wan) << d;
      const rope_3d_split r = rope_3d_split_reference(d);
      EXPECT_EQ(r.height, third) << d;
      EXPECT_EQ(r.width, third) << d;
      EXPECT_EQ(r.frame, d - 2 * third) << d;
      EXPECT_EQ(s.height, r.height) << d;
      EXPECT_EQ(s.frame, r.frame) << d;
    } else {
      EXPECT_EQ(third, wan + 1) << d;
      EXPECT_THROW(rope_3d_split_reference(d), wbwam::error) << d;
      EXPECT_EQ(s.height, wan) << d;
      EXPECT_EQ(s.frame, d - 2 * wan) << d;
    }
  }
  // By hand: 96 → ⌊96/3⌋ = 32: 32/32/32; 98 → 32, 98 − 64 = 34: 34/32/32; 64 → reference 22/21/21 (odd),
  // wbwam 2·⌊64/6⌋ = 20: 24/20/20.
  const auto s96 = rope_3d_split_of(96), s98 = rope_3d_split_of(98), s64 = rope_3d_split_of(64);
  EXPECT_EQ(s96.frame, 32);
  EXPECT_EQ(s96.height, 32);
  EXPECT_EQ(s98.frame, 34);
  EXPECT_EQ(s98.width, 32);
  EXPECT_EQ(s64.frame, 24);
  EXPECT_EQ(s64.height, 20);
  try {
    (void)rope_3d_split_reference(64);
    ADD_FAILURE() << "the reference's odd split at d = 64 was accepted";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("22/21/21"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("31 rotary pairs for 32"), std::string::npos) << e.what();
  }
}

TEST(Rope, ThreeDSplitAt128And32) {
  const auto s128 = rope_3d_split_of(128);
  EXPECT_EQ(s128.frame, 44);
  EXPECT_EQ(s128.height, 42);
  EXPECT_EQ(s128.width, 42);
  const auto s32 = rope_3d_split_of(32);  // 2·⌊32/6⌋ = 10 → 12/10/10
  EXPECT_EQ(s32.frame, 12);
  EXPECT_EQ(s32.height, 10);
  EXPECT_EQ(s32.width, 10);
  EXPECT_THROW(rope_3d_split_of(7), wbwam::error);
}

TEST(Rope, OneDAnglesPreserveNormAndDependOnOffsetOnly) {
  const index_t dh = 8, heads = 2, s = 12;
  rope_table<double> t;
  make_rope_1d(t, s, dh);
  // angle(p, j) = p · 10000^(−2j/d_h), by hand for p = 3, j = 1: 3 · 10000^(−1/4) = 0.3
  EXPECT_NEAR(t.cos(3, 1), std::cos(0.3), 1e-15);
  EXPECT_NEAR(t.sin(3, 1), std::sin(0.3), 1e-15);
  pcg32 g(24);
  const mat u = test::random_matrix(g, 1, heads * dh), w = test::random_matrix(g, 1, heads * dh);
  mat q = u.replicate(s, 1), k = w.replicate(s, 1);
  rope_apply(t, q);
  rope_apply(t, k);
  for (index_t i = 0; i < s; ++i) {
    EXPECT_NEAR(q.row(i).norm(), u.norm(), 1e-12);
    EXPECT_NEAR(k.row(i).norm(), w.norm(), 1e-12);
  }
  // Per head, q_m · k_n depends only on m − n.
  for (index_t h = 0; h < heads; ++h) {
    auto dot = [&](index_t m, index_t n) { return q.row(m).segment(h * dh, dh).dot(k.row(n).segment(h * dh, dh)); };
    EXPECT_NEAR(dot(5, 2), dot(9, 6), 1e-12);
    EXPECT_NEAR(dot(0, 4), dot(7, 11), 1e-12);
    EXPECT_GT(std::abs(dot(5, 2) - dot(5, 3)), 1e-6);
  }
  // The inverse undoes the rotation.
  rope_apply_inverse(t, q);
  EXPECT_LT((q - u.replicate(s, 1)).cwiseAbs().maxCoeff(), 1e-14);
  mat wrong(s, 6);
  EXPECT_THROW(rope_apply(t, wrong), wbwam::error);
}

TEST(Rope, ThreeDRelativeInEachAxis) {
  const index_t dh = 12, f = 3, h = 4, w = 5;  // split 4/4/4
  rope_table<double> t;
  make_rope_3d(t, f, h, w, dh);
  ASSERT_EQ(t.tokens(), f * h * w);
  pcg32 g(25);
  const mat u = test::random_matrix(g, 1, dh), v = test::random_matrix(g, 1, dh);
  mat q = u.replicate(t.tokens(), 1), k = v.replicate(t.tokens(), 1);
  rope_apply(t, q);
  rope_apply(t, k);
  auto id = [&](index_t fi, index_t y, index_t x) { return (fi * h + y) * w + x; };
  auto dot = [&](index_t a, index_t b) { return q.row(a).dot(k.row(b)); };
  // same (Δf, Δy, Δx) → same score
  EXPECT_NEAR(dot(id(2, 3, 4), id(1, 1, 2)), dot(id(1, 2, 2), id(0, 0, 0)), 1e-12);
  EXPECT_NEAR(dot(id(0, 3, 1), id(2, 0, 4)), dot(id(0, 3, 0), id(2, 0, 3)), 1e-12);
  EXPECT_GT(std::abs(dot(id(2, 3, 4), id(1, 1, 2)) - dot(id(2, 3, 4), id(1, 2, 2))), 1e-6);
  for (index_t s = 0; s < t.tokens(); ++s) EXPECT_NEAR(q.row(s).norm(), u.norm(), 1e-12);
  // Token (f, y, x): frame pairs rotate with f, then the height pairs with y, width pairs with x.
  EXPECT_NEAR(t.cos(id(2, 1, 3), 0), std::cos(2.0), 1e-15);
  EXPECT_NEAR(t.cos(id(2, 1, 3), 2), std::cos(1.0), 1e-15);
  EXPECT_NEAR(t.cos(id(2, 1, 3), 4), std::cos(3.0), 1e-15);
  EXPECT_NEAR(t.sin(id(2, 1, 3), 5), std::sin(3.0 * 0.01), 1e-15);  // 10000^(−2/4)
}

namespace {
struct attention_fixture {
  parameter_registry<double> reg;
  self_attention<double> attn;
  attention_fixture(index_t d, index_t heads, index_t dh, std::uint64_t seed) : attn(reg, "self_attn", d, heads, dh) {
    pcg32 g(seed);
    attn.init_default(g);
    for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.2);
  }
};
}  // namespace

TEST(SelfAttention, BackwardWithRopeAndMask) {
  const index_t d = 6, heads = 2, dh = 4, s = 5;
  attention_fixture fx(d, heads, dh, 26);
  EXPECT_TRUE(fx.reg.contains("self_attn.norm_q.weight"));
  EXPECT_EQ(fx.reg.get("self_attn.q.weight").shape, (std::vector<index_t>{heads * dh, d}));
  pcg32 g(27);
  mat x = test::random_matrix(g, s, d);
  const mat w = test::random_matrix(g, s, d);
  rope_table<double> rope;
  make_rope_1d(rope, s, dh);
  mask_matrix mask = random_mask(g, s, s, 0.6);
  mask.diagonal().setConstant(true);
  typename self_attention<double>::workspace ws;
  mat y(s, d), dx(s, d);
  auto loss = [&] {
    fx.attn.forward(ws, x, &rope, &mask, y);
    return test::probe(y, w);
  };
  fx.reg.zero_grad();
  loss();
  fx.attn.backward(ws, &rope, w, dx);
  test::expect_grad_near(dx, test::numeric_gradient(x, loss), 1e-6, "dx");
  test::expect_param_grads(fx.reg, loss);
}

TEST(SelfAttention, CachedEqualsUncached) {
  const index_t d = 8, heads = 2, dh = 4, c = 4, s = 3;
  attention_fixture fx(d, heads, dh, 28);
  pcg32 g(29);
  const mat x = test::random_matrix(g, c + s, d);
  rope_table<double> rope, rope_prefix, rope_tail;
  make_rope_1d(rope, c + s, dh);
  make_rope_1d(rope_prefix, c, dh);
  make_rope_1d(rope_tail, s, dh, 10000.0, c);
  // Prefix tokens see only the prefix ("first-frame causal"); the tail sees a random subset of all.
  mask_matrix mask = random_mask(g, c + s, c + s, 0.7);
  mask.topRightCorner(c, s).setConstant(false);
  mask.diagonal().setConstant(true);
  typename self_attention<double>::workspace ws;
  mat y_full(c + s, d);
  fx.attn.forward(ws, x, &rope, &mask, y_full);

  kv_cache<double> cache;
  mat y_prefix(c, d), y_tail(s, d);
  const mask_matrix m_prefix = mask.topLeftCorner(c, c), m_tail = mask.bottomRows(s);
  fx.attn.prefill(ws, x.topRows(c), &rope_prefix, &m_prefix, y_prefix, cache);
  EXPECT_EQ(cache.length(), c);
  fx.attn.forward_cached(ws, x.bottomRows(s), &rope_tail, cache, &m_tail, y_tail);
  EXPECT_LT((y_prefix - y_full.topRows(c)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((y_tail - y_full.bottomRows(s)).cwiseAbs().maxCoeff(), 1e-12);
  // A mask of the wrong width (not [S, C + S]) is rejected.
  const mask_matrix narrow = mask.bottomRightCorner(s, s);
  EXPECT_THROW(fx.attn.forward_cached(ws, x.bottomRows(s), &rope_tail, cache, &narrow, y_tail), wbwam::error);
}

TEST(CrossAttention, BackwardIncludingContext) {
  const index_t d = 5, dc = 7, heads = 2, dh = 3, s = 4, l = 6;
  parameter_registry<double> reg;
  cross_attention<double> ca(reg, "cross_attn", d, dc, heads, dh);
  pcg32 g(30);
  ca.init_default(g);
  for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.2);
  EXPECT_EQ(reg.get("cross_attn.k.weight").shape, (std::vector<index_t>{heads * dh, dc}));
  mat x = test::random_matrix(g, s, d), ctx = test::random_matrix(g, l, dc);
  const mat w = test::random_matrix(g, s, d);
  typename cross_attention<double>::workspace ws;
  mat y(s, d), dx(s, d), dctx(l, dc);
  auto loss = [&] {
    ca.forward(ws, x, ctx, y);
    return test::probe(y, w);
  };
  reg.zero_grad();
  loss();
  ca.backward(ws, w, dx, dctx);
  test::expect_grad_near(dx, test::numeric_gradient(x, loss), 1e-6, "dx");
  test::expect_grad_near(dctx, test::numeric_gradient(ctx, loss), 1e-6, "dcontext");
  test::expect_param_grads(reg, loss);
}
