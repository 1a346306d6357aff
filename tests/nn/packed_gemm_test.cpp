// SPDX-License-Identifier: BSD-3-Clause
// The packed inference product y = x Wᵀ + b (nn/detail/packed_gemm.hpp) against a long-double
// loop: every register-block tail (token counts 0..2R+1), output widths around the panel width,
// odd depths, strided row blocks (nothing outside y is written), the scalar fallback, repacking,
// bad shapes, and no allocation; and the inference attention built on it against sdpa::forward.
#include "eigen_no_malloc.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "wbwam/core/random.hpp"
#include "wbwam/nn/attention.hpp"
#include "wbwam/nn/linear.hpp"

using namespace wbwam;
using namespace wbwam::nn;
namespace nd = wbwam::nn::detail;

namespace {

template <class Scalar>
matrix<Scalar> random_matrix(pcg32& g, index_t r, index_t c) {
  matrix<Scalar> m(r, c);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = Scalar(standard_normal(g));
  return m;
}

// |y − x Wᵀ − b| ≤ tol · (Σ_k |x_k W_k| + |b|) per element, the reference summed in long double.
template <class Scalar>
void expect_product(const cref<Scalar>& x, const matrix<Scalar>& w, const matrix<Scalar>* b, const cref<Scalar>& y,
                    double tol) {
  ASSERT_EQ(y.rows(), x.rows());
  ASSERT_EQ(y.cols(), w.rows());
  for (index_t i = 0; i < x.rows(); ++i)
    for (index_t o = 0; o < w.rows(); ++o) {
      long double s = b ? (long double)(*b)(0, o) : 0.0L, mag = b ? std::fabs((long double)(*b)(0, o)) : 0.0L;
      for (index_t k = 0; k < x.cols(); ++k) {
        s += (long double)x(i, k) * (long double)w(o, k);
        mag += std::fabs((long double)x(i, k) * (long double)w(o, k));
      }
      ASSERT_NEAR(double(y(i, o)), double(s), tol * double(mag) + 1e-300)
          << "token " << i << " of " << x.rows() << ", output " << o << " of " << w.rows() << ", depth " << x.cols();
    }
}

template <class Scalar>
void sweep(double tol) {
  constexpr index_t P = nd::packed_weight<Scalar>::panel_width, R = nd::gemm::block_rows;
  pcg32 g(7, 1);
  nd::packed_weight<Scalar> p;
  for (index_t out : {index_t(1), index_t(3), P - 1, P, P + 1, 2 * P + 5, index_t(96)})
    for (index_t in : {index_t(1), index_t(2), index_t(17), index_t(128)})
      for (bool with_bias : {false, true}) {
        const matrix<Scalar> w = random_matrix<Scalar>(g, out, in), b = random_matrix<Scalar>(g, 1, out);
        nd::pack_weight(w, with_bias ? &b : nullptr, p);
        for (index_t n = 0; n <= 2 * R + 1; ++n) {
          const matrix<Scalar> x = random_matrix<Scalar>(g, n, in);
          matrix<Scalar> y = matrix<Scalar>::Constant(n, out, Scalar(12345));
          mref<Scalar> ym(y);
          nd::packed_apply(p, cref<Scalar>(x), ym);
          expect_product<Scalar>(x, w, with_bias ? &b : nullptr, y, tol);
        }
      }
}

}  // namespace

TEST(PackedGemm, FloatEveryTailAgainstALongDoubleLoop) { sweep<float>(2e-6); }
TEST(PackedGemm, DoubleEveryTailAgainstALongDoubleLoop) { sweep<double>(1e-14); }
TEST(PackedGemm, ScalarFallbackForOtherTypes) { sweep<long double>(1e-17); }

TEST(PackedGemm, RowBlocksOfLargerBuffersAndNothingOutsideIsWritten) {
  pcg32 g(8, 1);
  const index_t n = 13, in = 40, out = 50;
  const matrix<float> w = random_matrix<float>(g, out, in), b = random_matrix<float>(g, 1, out);
  nd::packed_weight<float> p;
  nd::pack_weight(w, &b, p);
  const matrix<float> xbig = random_matrix<float>(g, n + 4, in + 9);
  matrix<float> ybig = matrix<float>::Constant(n + 6, out + 11, 7.0f);
  const cref<float> x = xbig.block(2, 5, n, in);
  mref<float> y = ybig.block(3, 4, n, out);
  nd::packed_apply(p, x, y);
  expect_product<float>(x, w, &b, y, 2e-6);
  for (index_t i = 0; i < ybig.rows(); ++i)
    for (index_t j = 0; j < ybig.cols(); ++j)
      if (i < 3 || i >= 3 + n || j < 4 || j >= 4 + out) {
        ASSERT_EQ(ybig(i, j), 7.0f) << i << ", " << j;
      }
}

TEST(PackedGemm, LinearPackedApplyEqualsApplyAndRepackFollowsTheWeights) {
  parameter_registry<float> reg;
  linear<float> lin(reg, "l", 33, 70, true);
  pcg32 g(9, 1);
  lin.init_default(g);
  for (auto& prm : reg) prm.value = random_matrix<float>(g, prm.value.rows(), prm.value.cols());
  linear<float>::packed p;
  lin.pack(p);
  const matrix<float> x = random_matrix<float>(g, 32, 33);
  matrix<float> y0(32, 70), y1(32, 70);
  lin.apply(x, y0);
  lin.apply(p, x, y1);
  EXPECT_LE((y1 - y0).cwiseAbs().maxCoeff(), 1e-5f * (1.0f + y0.cwiseAbs().maxCoeff()));
  // A snapshot: changing the weights leaves p as it was until it is packed again.
  reg.get("l.weight").value *= 2.0f;
  matrix<float> y2(32, 70);
  lin.apply(p, x, y2);
  EXPECT_EQ(y2, y1);
  lin.pack(p);
  lin.apply(x, y0);
  lin.apply(p, x, y2);
  EXPECT_LE((y2 - y0).cwiseAbs().maxCoeff(), 1e-5f * (1.0f + y0.cwiseAbs().maxCoeff()));
}

TEST(PackedGemm, WrongShapesAreRejectedWithTheirNames) {
  parameter_registry<float> reg;
  linear<float> lin(reg, "l", 8, 5, true);
  linear<float>::packed p;
  lin.pack(p);
  const matrix<float> x(4, 7);
  matrix<float> y(4, 5), y_bad(3, 5);
  try {
    lin.apply(p, x, y);
    FAIL() << "expected wbwam::error";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("packed linear input"), std::string::npos) << e.what();
  }
  const matrix<float> x_ok(4, 8);
  EXPECT_THROW(lin.apply(p, x_ok, y_bad), wbwam::error);
  linear<float> other(reg, "m", 8, 6, true);
  EXPECT_THROW(other.apply(p, x_ok, y), wbwam::error);  // weights of another shape
}

TEST(PackedGemm, NoAllocationPerCall) {
  pcg32 g(10, 1);
  const matrix<float> w = random_matrix<float>(g, 128, 128), b = random_matrix<float>(g, 1, 128);
  nd::packed_weight<float> p;
  nd::pack_weight(w, &b, p);
  const matrix<float> x = random_matrix<float>(g, 32, 128);
  matrix<float> y(32, 128);
  test::without_malloc([&] {
    mref<float> ym(y);
    for (int i = 0; i < 3; ++i) nd::packed_apply(p, cref<float>(x), ym);
  });
  expect_product<float>(x, w, &b, y, 2e-6);
}

namespace {
template <class Scalar>
void sdpa_apply_equals_forward(double tol) {
  pcg32 g(11, 1);
  const sdpa<Scalar> core(4, 8);
  typename sdpa<Scalar>::workspace wf, wa;
  for (index_t sk : {index_t(1), index_t(17), index_t(81)})
    for (bool masked : {false, true}) {
      const index_t sq = 13;
      const matrix<Scalar> q = random_matrix<Scalar>(g, sq, 32), k = random_matrix<Scalar>(g, sk, 32),
                           v = random_matrix<Scalar>(g, sk, 32);
      mask_matrix m(sq, sk);
      for (index_t i = 0; i < sq; ++i)
        for (index_t j = 0; j < sk; ++j) m(i, j) = i == 3 ? false : (i + 2 * j) % 3 != 0 || j == 0;
      matrix<Scalar> yf(sq, 32), ya(sq, 32);
      core.forward(wf, q, k, v, masked ? &m : nullptr, yf);
      core.apply(wa, q, k, v, masked ? &m : nullptr, ya);
      EXPECT_LE((ya - yf).cwiseAbs().maxCoeff(), Scalar(tol)) << "Sk " << sk << (masked ? ", masked" : "");
      if (masked) {
        EXPECT_EQ(ya.row(3).cwiseAbs().maxCoeff(), Scalar(0));  // a query that sees nothing gives 0
      }
      EXPECT_LE((wa.probs - wf.probs).cwiseAbs().maxCoeff(), Scalar(tol));
    }
}
}  // namespace

TEST(PackedGemm, InferenceAttentionEqualsForward) {
  sdpa_apply_equals_forward<float>(2e-6);
  sdpa_apply_equals_forward<double>(1e-14);
}
