// SPDX-License-Identifier: BSD-3-Clause
// Token-wise modules: registry, Linear, LayerNorm, RMSNorm, GELU, SiLU, feed-forward.
#include <gtest/gtest.h>

#include <cmath>

#include "gradcheck.hpp"
#include "wbwam/nn/feed_forward.hpp"
#include "wbwam/nn/norm.hpp"

using namespace wbwam;
using namespace wbwam::nn;
using test::mat;

static_assert(Module<linear<float>> && Module<linear<double>>);
static_assert(Module<layer_norm<float>> && Module<rms_norm<double>>);
static_assert(Module<gelu<float>> && Module<silu_module<double>>);
static_assert(Module<feed_forward<float>>);

TEST(Registry, NamesShapesAndErrors) {
  parameter_registry<double> reg;
  auto& w = reg.add("a.weight", {3, 4});
  auto& b = reg.add("a.bias", {3});
  auto& m = reg.add("blocks.0.modulation", {1, 6, 5});
  EXPECT_EQ(w.value.rows(), 3);
  EXPECT_EQ(w.value.cols(), 4);
  EXPECT_EQ(b.value.rows(), 1);
  EXPECT_EQ(b.value.cols(), 3);
  EXPECT_EQ(m.value.rows(), 6);
  EXPECT_EQ(m.value.cols(), 5);
  EXPECT_EQ(reg.size(), 3u);
  EXPECT_EQ(reg.numel(), 12 + 3 + 30);
  EXPECT_EQ(&reg.get("a.bias"), &b);
  EXPECT_THROW(reg.add("a.weight", {1}), wbwam::error);
  EXPECT_THROW(reg.get("a.wieght"), wbwam::error);
  EXPECT_THROW(reg.add("bad", {2, -1}), wbwam::error);
  // Registration order is iteration order, and references survive later additions.
  for (int i = 0; i < 100; ++i) reg.add("extra." + std::to_string(i), {2});
  EXPECT_EQ(&reg.get("a.weight"), &w);
  EXPECT_EQ(reg[0].name, "a.weight");
  EXPECT_EQ(reg[2].name, "blocks.0.modulation");
  w.grad.setOnes();
  reg.zero_grad();
  EXPECT_EQ(w.grad.squaredNorm(), 0.0);
}

TEST(Linear, ForwardIsAffineMap) {
  parameter_registry<double> reg;
  linear<double> l(reg, "l", 2, 3);
  l.weight().value << 1, 2, 3, 4, 5, 6;
  l.bias().value << 0.5, -1, 2;
  mat x(2, 2);
  x << 1, -1, 2, 0.5;
  mat y(2, 3);
  typename linear<double>::workspace ws;
  l.forward(ws, x, y);
  mat expect(2, 3);  // by hand: y = x Wᵀ + b
  expect << 1 - 2 + 0.5, 3 - 4 - 1, 5 - 6 + 2, 2 + 1 + 0.5, 6 + 2 - 1, 10 + 3 + 2;
  EXPECT_LT((y - expect).cwiseAbs().maxCoeff(), 1e-15);
  mat wrong(3, 3);
  EXPECT_THROW(l.forward(ws, x, wrong), wbwam::error);
  EXPECT_THROW(l.forward(ws, mat(2, 5), y), wbwam::error);
}

template <class M>
void check_module_backward(
    const M& m, parameter_registry<double>& reg, index_t rows, std::uint64_t seed, double rtol = 1e-6) {
  pcg32 g(seed);
  for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3);
  mat x = test::random_matrix(g, rows, m.input_dim());
  const mat w = test::random_matrix(g, rows, m.output_dim());
  mat y(rows, m.output_dim()), dx(rows, m.input_dim());
  typename M::workspace ws;
  auto loss = [&] {
    m.forward(ws, x, y);
    return test::probe(y, w);
  };
  reg.zero_grad();
  loss();
  m.backward(ws, w, dx);
  // apply() agrees with forward()
  mat ya(rows, m.output_dim());
  m.apply(x, ya);
  EXPECT_LT((ya - y).cwiseAbs().maxCoeff(), 1e-12);
  test::expect_grad_near(dx, test::numeric_gradient(x, loss), rtol, "dx");
  test::expect_param_grads(reg, loss, rtol);
}

TEST(Linear, BackwardMatchesCentralDifferences) {
  parameter_registry<double> reg;
  linear<double> l(reg, "l", 5, 7);
  check_module_backward(l, reg, 4, 1);
  parameter_registry<double> reg2;
  linear<double> nb(reg2, "nb", 3, 2, false);
  EXPECT_FALSE(nb.has_bias());
  check_module_backward(nb, reg2, 3, 2);
}

TEST(Linear, BackwardAccumulatesIntoGradients) {
  parameter_registry<double> reg;
  linear<double> l(reg, "l", 3, 2);
  pcg32 g(3);
  l.init_default(g);
  const mat x = test::random_matrix(g, 4, 3), w = test::random_matrix(g, 4, 2);
  mat y(4, 2);
  typename linear<double>::workspace ws;
  l.forward(ws, x, y);
  l.backward(ws, w, no_grad<double>());
  const mat once = l.weight().grad;
  l.backward(ws, w, no_grad<double>());
  EXPECT_LT((l.weight().grad - 2 * once).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((once - w.transpose() * x).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(LayerNorm, NormalisesRowsAndBackward) {
  parameter_registry<double> reg;
  layer_norm<double> plain(reg, "n", 6, false);
  EXPECT_EQ(reg.size(), 0u);
  pcg32 g(4);
  const mat x = test::random_matrix(g, 3, 6, 2.0).array() + 5.0;
  mat y(3, 6);
  plain.apply(x, y);
  for (index_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(y.row(i).mean(), 0.0, 1e-12);
    const double var = y.row(i).squaredNorm() / 6;
    const double xv = (x.row(i).array() - x.row(i).mean()).square().mean();
    EXPECT_NEAR(var, xv / (xv + 1e-6), 1e-12);  // biased variance, eps inside the root
  }
  check_module_backward(plain, reg, 5, 5);
  parameter_registry<double> reg2;
  layer_norm<double> affine(reg2, "n", 6, true);
  EXPECT_EQ(reg2.size(), 2u);
  check_module_backward(affine, reg2, 5, 6);
}

TEST(RmsNorm, NormalisesRowsAndBackward) {
  parameter_registry<double> reg;
  rms_norm<double> n(reg, "norm_q", 8);
  pcg32 g(7);
  const mat x = test::random_matrix(g, 4, 8, 3.0);
  mat y(4, 8);
  n.apply(x, y);
  for (index_t i = 0; i < 4; ++i) {
    const double ms = x.row(i).squaredNorm() / 8;
    EXPECT_NEAR(y.row(i).squaredNorm() / 8, ms / (ms + 1e-6), 1e-12);
  }
  check_module_backward(n, reg, 4, 8);
}

TEST(Activations, ClosedFormsAndBackward) {
  // GELU(tanh) approximates x·Φ(x) to ~1e-3; SiLU(x) = x/(1+e^{-x}).
  for (double x : {-3.0, -1.0, -0.1, 0.0, 0.4, 1.0, 2.5}) {
    const double exact = 0.5 * x * (1 + std::erf(x / std::sqrt(2.0)));
    EXPECT_NEAR(gelu_tanh(x), exact, 2e-3) << x;
    EXPECT_NEAR(silu(x), x / (1 + std::exp(-x)), 1e-15);
  }
  EXPECT_EQ(gelu_tanh(0.0), 0.0);
  EXPECT_NEAR(silu_grad(0.0), 0.5, 1e-15);
  EXPECT_NEAR(gelu_tanh_grad(0.0), 0.5, 1e-15);
  parameter_registry<double> reg;
  check_module_backward(gelu<double>(5), reg, 3, 9);
  check_module_backward(silu_module<double>(5), reg, 3, 10);
}

TEST(FeedForward, BackwardAndNames) {
  parameter_registry<double> reg;
  feed_forward<double> f(reg, "ffn", 4, 9, 3);
  EXPECT_TRUE(reg.contains("ffn.0.weight"));
  EXPECT_TRUE(reg.contains("ffn.2.bias"));
  EXPECT_EQ(reg.get("ffn.2.weight").shape, (std::vector<index_t>{3, 9}));
  check_module_backward(f, reg, 5, 11);
}
