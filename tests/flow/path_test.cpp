// SPDX-License-Identifier: BSD-3-Clause
// The linear path y_sigma = (1 - sigma) y0 + sigma eps and its target u = eps - y0 (flow-matching.md b.1).
#include "error_of.hpp"
#include "wbwam/flow/path.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <string>
#include <unsupported/Eigen/AutoDiff>
#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/flow/integrate.hpp"

namespace {

using wbwam::shape3;
using wbwam::sigma_time;

template <class B>
struct path_fixture {
  shape3 shape{3, 4, 5};
  typename B::tensor y0 = B::make(shape), eps = B::make(shape), out = B::make(shape);
  path_fixture() {
    wbwam::fill_standard_normal<B>(B::view_of(y0), 11);
    wbwam::fill_standard_normal<B>(B::view_of(eps), 12);
  }
  typename B::const_view cy0() const { return B::view_of(y0); }
  typename B::const_view ceps() const { return B::view_of(eps); }
};

template <class B>
class linear_path_typed : public ::testing::Test {};
using backends = ::testing::Types<wbwam::eigen_backend<double>, wbwam::plain_backend<double>>;
TYPED_TEST_SUITE(linear_path_typed, backends);

TYPED_TEST(linear_path_typed, endpoints_are_data_and_noise) {
  using B = TypeParam;
  path_fixture<B> f;
  const wbwam::linear_path<B> path;
  const std::vector<sigma_time> zero(3, sigma_time(0.0)), one(3, sigma_time(1.0));
  path.interpolate(f.cy0(), f.ceps(), zero, B::view_of(f.out));
  EXPECT_EQ(B::squared_distance(B::view_of(std::as_const(f.out)), f.cy0()), 0.0);
  path.interpolate(f.cy0(), f.ceps(), one, B::view_of(f.out));
  EXPECT_EQ(B::squared_distance(B::view_of(std::as_const(f.out)), f.ceps()), 0.0);
}

TYPED_TEST(linear_path_typed, each_sample_uses_its_own_sigma) {
  using B = TypeParam;
  path_fixture<B> f;
  const std::vector<sigma_time> sigma{sigma_time(0.1), sigma_time(0.5), sigma_time(0.93)};
  wbwam::linear_path<B>{}.interpolate(f.cy0(), f.ceps(), sigma, B::view_of(f.out));
  for (wbwam::index_t b = 0; b < 3; ++b)
    for (wbwam::index_t t = 0; t < 4; ++t)
      for (wbwam::index_t d = 0; d < 5; ++d) {
        const double s = sigma[std::size_t(b)].value();
        const double expected = (1 - s) * B::at(f.cy0(), b, t, d) + s * B::at(f.ceps(), b, t, d);
        EXPECT_NEAR(B::at(B::view_of(std::as_const(f.out)), b, t, d), expected, 1e-15);
      }
}

TYPED_TEST(linear_path_typed, target_is_the_central_difference_of_the_path) {
  using B = TypeParam;
  path_fixture<B> f;
  const wbwam::linear_path<B> path;
  const double h = 1e-5;
  const std::vector<double> s{0.2, 0.5, 0.77};
  std::vector<sigma_time> plus, minus;
  for (double v : s) plus.emplace_back(v + h), minus.emplace_back(v - h);
  auto y_plus = B::make(f.shape), y_minus = B::make(f.shape), u = B::make(f.shape);
  path.interpolate(f.cy0(), f.ceps(), plus, B::view_of(y_plus));
  path.interpolate(f.cy0(), f.ceps(), minus, B::view_of(y_minus));
  std::vector<sigma_time> mid;
  for (double v : s) mid.emplace_back(v);
  path.target(f.cy0(), f.ceps(), mid, B::view_of(u));
  for (wbwam::index_t b = 0; b < 3; ++b)
    for (wbwam::index_t t = 0; t < 4; ++t)
      for (wbwam::index_t d = 0; d < 5; ++d) {
        const double fd =
            (B::at(B::view_of(std::as_const(y_plus)), b, t, d) - B::at(B::view_of(std::as_const(y_minus)), b, t, d)) /
            (2 * h);
        EXPECT_NEAR(B::at(B::view_of(std::as_const(u)), b, t, d), fd, 1e-9);
      }
}

TYPED_TEST(linear_path_typed, recover_data_inverts_the_path_with_the_true_velocity) {
  using B = TypeParam;
  path_fixture<B> f;
  const wbwam::linear_path<B> path;
  const std::vector<sigma_time> sigma{sigma_time(0.3), sigma_time(0.999), sigma_time(0.0)};
  auto y = B::make(f.shape), u = B::make(f.shape), x0 = B::make(f.shape);
  path.interpolate(f.cy0(), f.ceps(), sigma, B::view_of(y));
  path.target(f.cy0(), f.ceps(), sigma, B::view_of(u));
  path.recover_data(B::view_of(std::as_const(y)), B::view_of(std::as_const(u)), sigma, B::view_of(x0));
  EXPECT_LT(B::squared_distance(B::view_of(std::as_const(x0)), f.cy0()), 1e-26);
}

TEST(linear_path, eigen_and_plain_backends_agree) {
  using E = wbwam::eigen_backend<double>;
  using P = wbwam::plain_backend<double>;
  path_fixture<E> fe;
  path_fixture<P> fp;
  const std::vector<sigma_time> sigma{sigma_time(0.25), sigma_time(0.6), sigma_time(0.81)};
  wbwam::linear_path<E>{}.interpolate(fe.cy0(), fe.ceps(), sigma, E::view_of(fe.out));
  wbwam::linear_path<P>{}.interpolate(fp.cy0(), fp.ceps(), sigma, P::view_of(fp.out));
  for (std::size_t i = 0; i < 60; ++i) EXPECT_DOUBLE_EQ(fe.out.data.data()[i], fp.out.values[i]);
}

TEST(linear_path, float_instantiation_matches_double) {
  using F = wbwam::plain_backend<float>;
  using D = wbwam::plain_backend<double>;
  path_fixture<F> ff;
  path_fixture<D> fd;
  const std::vector<sigma_time> sigma{sigma_time(0.25), sigma_time(0.6), sigma_time(0.81)};
  wbwam::linear_path<F>{}.interpolate(ff.cy0(), ff.ceps(), sigma, F::view_of(ff.out));
  wbwam::linear_path<D>{}.interpolate(fd.cy0(), fd.ceps(), sigma, D::view_of(fd.out));
  for (std::size_t i = 0; i < 60; ++i) EXPECT_NEAR(ff.out.values[i], fd.out.values[i], 1e-5);
}

TEST(linear_path, autodiff_derivatives_are_one_minus_sigma_and_sigma) {
  using AD = Eigen::AutoDiffScalar<Eigen::VectorXd>;
  using B = wbwam::eigen_backend<AD>;
  const shape3 s{2, 1, 3};
  auto y0 = B::make(s), eps = B::make(s), y = B::make(s);
  // Seed d/dy0 in slot 0 and d/deps in slot 1 for every element.
  for (wbwam::index_t i = 0; i < 6; ++i) {
    y0.data.data()[i] = AD(0.1 * double(i), 2, 0);
    eps.data.data()[i] = AD(-0.3 * double(i), 2, 1);
  }
  const std::vector<sigma_time> sigma{sigma_time(0.2), sigma_time(0.7)};
  wbwam::linear_path<B>{}.interpolate(B::view_of(std::as_const(y0)), B::view_of(std::as_const(eps)), sigma,
                                      B::view_of(y));
  for (wbwam::index_t i = 0; i < 6; ++i) {
    const double sb = sigma[std::size_t(i / 3)].value();
    const AD& v = y.data.data()[i];
    EXPECT_NEAR(v.value(), (1 - sb) * 0.1 * double(i) + sb * -0.3 * double(i), 1e-15);
    EXPECT_NEAR(v.derivatives()(0), 1 - sb, 1e-15);
    EXPECT_NEAR(v.derivatives()(1), sb, 1e-15);
  }
}

// Bad input: every rejection is a wbwam::error whose message says what was expected and what came.
using wbwam::test::error_of;

TEST(linear_path, rejects_bad_input_with_expected_and_got) {
  using B = wbwam::eigen_backend<double>;
  path_fixture<B> f;
  const wbwam::linear_path<B> path;
  const std::vector<sigma_time> sigma(3, sigma_time(0.5));
  auto wrong = B::make({3, 4, 6});
  std::string m =
      error_of([&] { path.interpolate(f.cy0(), B::view_of(std::as_const(wrong)), sigma, B::view_of(f.out)); });
  EXPECT_NE(m.find("expected the shape of y0 [3, 4, 5], got [3, 4, 6]"), std::string::npos) << m;
  m = error_of([&] { path.target(f.cy0(), f.ceps(), sigma, B::view_of(wrong)); });
  EXPECT_NE(m.find("output: expected shape [3, 4, 5], got [3, 4, 6]"), std::string::npos) << m;
  const std::vector<sigma_time> two(2, sigma_time(0.5));
  m = error_of([&] { path.interpolate(f.cy0(), f.ceps(), two, B::view_of(f.out)); });
  EXPECT_NE(m.find("expected one sigma per sample (3), got 2"), std::string::npos) << m;
  f.y0.data(1, 2) = std::numeric_limits<double>::quiet_NaN();
  m = error_of([&] { path.interpolate(f.cy0(), f.ceps(), sigma, B::view_of(f.out)); });
  EXPECT_NE(m.find("expected a finite y0, got NaN or inf"), std::string::npos) << m;
  // sigma itself can only exist inside [0, 1].
  m = error_of([] { (void)sigma_time(1.5); });
  EXPECT_NE(m.find("expected a value in [0, 1], got 1.5"), std::string::npos) << m;
  m = error_of([] { (void)sigma_time(-0.01); });
  EXPECT_NE(m.find("got -0.01"), std::string::npos) << m;
  m = error_of([] { (void)sigma_time(std::numeric_limits<double>::quiet_NaN()); });
  EXPECT_NE(m.find("got nan"), std::string::npos) << m;
}

TEST(time_convention, conversion_is_one_minus) {
  EXPECT_EQ(wbwam::to_sigma(wbwam::data_time(0.25)).value(), 0.75);
  EXPECT_EQ(wbwam::to_data_time(sigma_time(0.125)).value(), 0.875);
  EXPECT_EQ(wbwam::convert<wbwam::noise_at_one>(wbwam::data_time(1.0)).value(), 0.0);
  EXPECT_EQ(wbwam::convert<wbwam::noise_at_one>(sigma_time(0.3)).value(), 0.3);
  const std::vector<wbwam::data_time> t{wbwam::data_time(0.0), wbwam::data_time(0.4)};
  std::vector<sigma_time> s(2);
  wbwam::convert<wbwam::noise_at_one>(std::span<const wbwam::data_time>(t), std::span<sigma_time>(s));
  EXPECT_EQ(s[0].value(), 1.0);
  EXPECT_EQ(s[1].value(), 0.6);
  EXPECT_EQ(wbwam::model_timestep(sigma_time(0.25)), 250.0);
  std::vector<sigma_time> one(1);
  EXPECT_THROW(wbwam::convert<wbwam::noise_at_one>(std::span<const wbwam::data_time>(t), std::span<sigma_time>(one)),
               wbwam::error);
}

}  // namespace
