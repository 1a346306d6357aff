// SPDX-License-Identifier: BSD-3-Clause
// The two TensorBackend models must agree on every primitive; Eigen views map external memory.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/core/random.hpp"

namespace {
using E = wbwam::eigen_backend<double>;
using P = wbwam::plain_backend<double>;
constexpr wbwam::shape3 kShape{3, 5, 7};

std::vector<double> random_values(std::uint64_t seed) {
  wbwam::pcg32 g(seed);
  std::vector<double> v(std::size_t(kShape.size()));
  for (double& x : v) x = wbwam::standard_normal(g);
  return v;
}

TEST(Backend, PrimitivesAgree) {
  const auto x = random_values(1), y = random_values(2);
  auto m = random_values(3);
  for (double& v : m) v = v > 0 ? 1.0 : 0.0;

  auto ex = E::make(kShape), ey = E::make(kShape), em = E::make(kShape), eo = E::make(kShape);
  auto px = P::make(kShape), py = P::make(kShape), pm = P::make(kShape), po = P::make(kShape);
  for (wbwam::index_t b = 0; b < kShape.batch; ++b)
    for (wbwam::index_t t = 0; t < kShape.horizon; ++t)
      for (wbwam::index_t d = 0; d < kShape.dim; ++d) {
        const std::size_t i = std::size_t((b * kShape.horizon + t) * kShape.dim + d);
        E::at(E::view_of(ex), b, t, d) = x[i];
        E::at(E::view_of(ey), b, t, d) = y[i];
        E::at(E::view_of(em), b, t, d) = m[i];
        P::at(P::view_of(px), b, t, d) = x[i];
        P::at(P::view_of(py), b, t, d) = y[i];
        P::at(P::view_of(pm), b, t, d) = m[i];
      }
  E::axpby(E::view_of(eo), 0.3, E::view_of(ex), -1.7, E::view_of(ey));
  P::axpby(P::view_of(po), 0.3, P::view_of(px), -1.7, P::view_of(py));
  E::axpy(E::view_of(eo), 2.0, E::view_of(ex));
  P::axpy(P::view_of(po), 2.0, P::view_of(px));
  E::multiply(E::view_of(eo), E::view_of(em));
  P::multiply(P::view_of(po), P::view_of(pm));
  for (wbwam::index_t b = 0; b < kShape.batch; ++b)
    for (wbwam::index_t t = 0; t < kShape.horizon; ++t)
      for (wbwam::index_t d = 0; d < kShape.dim; ++d) {
        const std::size_t i = std::size_t((b * kShape.horizon + t) * kShape.dim + d);
        const double expected = m[i] * (0.3 * x[i] - 1.7 * y[i] + 2.0 * x[i]);
        EXPECT_NEAR(E::at(E::view_of(std::as_const(eo)), b, t, d), expected, 1e-14);
        EXPECT_NEAR(P::at(P::view_of(std::as_const(po)), b, t, d), expected, 1e-14);
      }
  EXPECT_NEAR(E::squared_distance(E::view_of(ex), E::view_of(ey)), P::squared_distance(P::view_of(px), P::view_of(py)),
              1e-11);
  EXPECT_NEAR(E::masked_squared_distance(E::view_of(ex), E::view_of(ey), E::view_of(em)),
              P::masked_squared_distance(P::view_of(px), P::view_of(py), P::view_of(pm)), 1e-11);
  EXPECT_NEAR(E::sum(E::view_of(ex)), P::sum(P::view_of(px)), 1e-12);
}

TEST(Backend, SampleViewsAreTheBatchSlices) {
  auto t = E::make(kShape);
  auto v = E::view_of(t);
  for (wbwam::index_t b = 0; b < kShape.batch; ++b) E::fill(E::sample(v, b), double(b + 1));
  EXPECT_EQ(E::shape(E::sample(v, 1)), (wbwam::shape3{1, 5, 7}));
  EXPECT_EQ(E::at(v, 0, 4, 6), 1.0);
  EXPECT_EQ(E::at(v, 1, 0, 0), 2.0);
  EXPECT_EQ(E::at(v, 2, 4, 6), 3.0);
  EXPECT_EQ(E::sum(E::view_of(t)), 35.0 * (1 + 2 + 3));
}

TEST(Backend, MapUsesExternalMemoryWithoutCopy) {
  std::vector<float> buffer(2 * 4 * 3, 0.0f);
  using F = wbwam::eigen_backend<float>;
  auto v = F::map(buffer.data(), wbwam::shape3{2, 4, 3});
  F::at(v, 1, 2, 1) = 5.0f;
  EXPECT_EQ(buffer[std::size_t((1 * 4 + 2) * 3 + 1)], 5.0f);
  EXPECT_EQ(v.data, buffer.data());
  using PF = wbwam::plain_backend<float>;
  auto pv = PF::map(buffer.data(), wbwam::shape3{2, 4, 3});
  EXPECT_EQ(PF::at(pv, 1, 2, 1), 5.0f);
}

TEST(Backend, AllFiniteDetectsNanAndInf) {
  auto t = E::make(kShape);
  EXPECT_TRUE(E::all_finite(E::view_of(t)));
  E::at(E::view_of(t), 2, 3, 4) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(E::all_finite(E::view_of(t)));
  auto p = P::make(kShape);
  P::at(P::view_of(p), 0, 0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(P::all_finite(P::view_of(p)));
}

TEST(Backend, CheckShapeNamesExpectedAndActual) {
  try {
    wbwam::check_shape(wbwam::shape3{16, 32, 95}, wbwam::shape3{16, 32, 96}, "mask");
    FAIL();
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("mask: expected shape [16, 32, 96], got [16, 32, 95]"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(E::make(wbwam::shape3{-1, 2, 3}), wbwam::error);
}

}  // namespace
