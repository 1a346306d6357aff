// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "wbwam/core/random.hpp"

namespace {

// PCG32 reference output (pcg32_random_r with the pcg-c demo seeding: initstate 42, initseq 54).
TEST(Pcg32, MatchesPublishedReferenceSequence) {
  wbwam::pcg32 g(42u, 54u);
  const std::uint32_t expected[6] = {0xa15c02b7u, 0x7b47f409u, 0xba1d3330u, 0x83d2f293u, 0xbfa4784bu, 0xcbed606eu};
  for (std::uint32_t e : expected) EXPECT_EQ(g(), e);
}

// Golden values from an independent Python implementation of the same engine and transforms
// (PCG32 XSH-RR, 53-bit uniforms, cosine-branch Box–Muller over glibc's log/cos/sqrt). The test runs
// in the g++ and the clang++ builds, so it also pins that the same seed gives the same numbers on both.
TEST(Transforms, BitExactGoldenValues) {
  wbwam::pcg32 g(2026u, 7u);
  EXPECT_EQ(wbwam::uniform01(g), 0.9796052571713834);
  EXPECT_EQ(wbwam::uniform01(g), 0.19202009733285974);
  EXPECT_EQ(wbwam::standard_normal(g), -0.31461232693818497);
  EXPECT_EQ(wbwam::standard_normal(g), 0.5024288706115237);
  EXPECT_EQ(wbwam::standard_normal(g), 0.29153637167142543);
  EXPECT_EQ(wbwam::standard_normal(g), 1.6022636515526805);
}

TEST(Pcg32, DiscardEqualsStepping) {
  wbwam::pcg32 a(7u, 3u), b(7u, 3u);
  for (int i = 0; i < 1000; ++i) a();
  b.discard(1000);
  EXPECT_TRUE(a == b);
  EXPECT_EQ(a(), b());
}

TEST(Pcg32, StreamsDiffer) {
  wbwam::pcg32 a(1u, 0u), b(1u, 1u);
  int same = 0;
  for (int i = 0; i < 100; ++i) same += (a() == b());
  EXPECT_LT(same, 3);
}

TEST(Uniform01, InRangeAndMeanHalf) {
  wbwam::pcg32 g(1u);
  double s = 0, lo = 1, hi = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = wbwam::uniform01(g);
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    s += u;
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  EXPECT_NEAR(s / n, 0.5, 4.0 * std::sqrt(1.0 / 12.0 / n));
  EXPECT_LT(lo, 1e-4);
  EXPECT_GT(hi, 1 - 1e-4);
}

TEST(StandardNormal, Moments) {
  wbwam::pcg32 g(2u);
  const int n = 400000;
  double m1 = 0, m2 = 0, m3 = 0, m4 = 0;
  for (int i = 0; i < n; ++i) {
    const double z = wbwam::standard_normal(g);
    m1 += z;
    m2 += z * z;
    m3 += z * z * z;
    m4 += z * z * z * z;
  }
  m1 /= n;
  m2 /= n;
  m3 /= n;
  m4 /= n;
  EXPECT_NEAR(m1, 0.0, 0.01);
  EXPECT_NEAR(m2, 1.0, 0.01);
  EXPECT_NEAR(m3, 0.0, 0.03);
  EXPECT_NEAR(m4, 3.0, 0.06);
}

TEST(Gamma, MeanAndVarianceEqualShape) {
  for (double alpha : {0.5, 1.0, 1.5, 4.0}) {
    wbwam::pcg32 g(3u);
    const int n = 200000;
    double m = 0, v = 0;
    std::vector<double> xs(n);
    for (double& x : xs) {
      x = wbwam::gamma(g, alpha);
      ASSERT_GT(x, 0.0);
      m += x;
    }
    m /= n;
    for (double x : xs) v += (x - m) * (x - m);
    v /= n;
    EXPECT_NEAR(m, alpha, 5 * std::sqrt(alpha / n)) << alpha;
    EXPECT_NEAR(v, alpha, 0.03 * alpha + 0.01) << alpha;
  }
}

TEST(Beta, MomentsAndRange) {
  const double a = 1.5, b = 1.0;
  wbwam::pcg32 g(4u);
  const int n = 200000;
  double m = 0, m2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = wbwam::beta(g, a, b);
    ASSERT_GE(x, 0.0);
    ASSERT_LE(x, 1.0);
    m += x;
    m2 += x * x;
  }
  m /= n;
  const double var = m2 / n - m * m;
  EXPECT_NEAR(m, a / (a + b), 0.003);                              // 0.6
  EXPECT_NEAR(var, a * b / ((a + b) * (a + b) * (a + b + 1)), 0.002);  // 0.0686
}

TEST(Transforms, RejectBadParameters) {
  wbwam::pcg32 g(5u);
  EXPECT_THROW(wbwam::gamma(g, 0.0), wbwam::error);
  EXPECT_THROW(wbwam::beta(g, -1.0, 1.0), wbwam::error);
}

}  // namespace
