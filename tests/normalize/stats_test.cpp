// SPDX-License-Identifier: BSD-3-Clause
// Stats from data (mask-aware, per step / per dim) against an independent computation in this file,
// numpy reference quantiles, and every `validate` rejection.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "test_support.hpp"
#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/normalize/compute_stats.hpp"
#include "wbwam/normalize/normalizer.hpp"

namespace {
using namespace wbwam;
using EB = eigen_backend<double>;
using PB = plain_backend<double>;

// Independent: numpy.quantile(v, q) (method "linear") from its definition, on a sorted copy,
// using the "1 + (n − 1)·q" one-based position form.
double numpy_linear_quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = 1.0 + (static_cast<double>(v.size()) - 1.0) * q;  // one-based
  const auto k = static_cast<std::size_t>(pos);                        // floor, >= 1
  const double frac = pos - static_cast<double>(k);
  if (k >= v.size()) return v.back();
  return v[k - 1] * (1.0 - frac) + v[k] * frac;
}

TEST(Quantile, MatchesNumpyReferenceValues) {
  // numpy.quantile(np.arange(1, 11), [0.01, 0.5, 0.99]) = [1.09, 5.5, 9.91]
  std::vector<double> v{1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_NEAR(quantile_linear(v, 0.01), 1.09, 1e-14);
  EXPECT_NEAR(quantile_linear(v, 0.5), 5.5, 1e-14);
  EXPECT_NEAR(quantile_linear(v, 0.99), 9.91, 1e-14);
  EXPECT_EQ(quantile_linear(v, 0.0), 1.0);
  EXPECT_EQ(quantile_linear(v, 1.0), 10.0);
  // numpy.quantile([0., 1., 4., 9.], 0.3) = 0.9
  std::vector<double> w{0, 1, 4, 9};
  EXPECT_NEAR(quantile_linear(w, 0.3), 0.9, 1e-14);
  std::vector<double> one{3.5};
  EXPECT_EQ(quantile_linear(one, 0.99), 3.5);
  std::vector<double> none;
  EXPECT_THROW(quantile_linear(none, 0.5), wbwam::error);
  EXPECT_THROW(quantile_linear(v, 1.5), wbwam::error);
}

struct dataset {
  EB::tensor data, mask;
};

dataset random_dataset(shape3 s, pcg32& g, double masked_fraction) {
  dataset ds{EB::make(s), EB::make(s)};
  for (index_t i = 0; i < ds.data.data.size(); ++i) {
    const bool valid = uniform01(g) >= masked_fraction;
    ds.mask.data.data()[i] = valid ? 1.0 : 0.0;
    // masked entries hold wild values: if one leaked into a statistic the test would see it
    ds.data.data.data()[i] = valid ? normal(g, 0.3, 1.7) : 1e6;
  }
  // every (t, d) keeps at least one valid entry
  for (index_t t = 0; t < s.horizon; ++t)
    for (index_t d = 0; d < s.dim; ++d) {
      EB::at(EB::view_of(ds.mask), 0, t, d) = 1.0;
      EB::at(EB::view_of(ds.data), 0, t, d) = normal(g, 0.3, 1.7);
    }
  return ds;
}

void expect_stats_of(const normalization_stats& s, index_t r, index_t d, const std::vector<double>& v) {
  ASSERT_FALSE(v.empty());
  double mean = 0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double var = 0;
  for (double x : v) var += (x - mean) * (x - mean);
  var /= static_cast<double>(v.size());
  EXPECT_NEAR(s.mean(r, d), mean, 1e-12);
  EXPECT_NEAR(s.std(r, d), std::sqrt(var), 1e-12);
  EXPECT_EQ(s.min(r, d), *std::min_element(v.begin(), v.end()));
  EXPECT_EQ(s.max(r, d), *std::max_element(v.begin(), v.end()));
  EXPECT_NEAR(s.q01(r, d), numpy_linear_quantile(v, 0.01), 1e-12);
  EXPECT_NEAR(s.q99(r, d), numpy_linear_quantile(v, 0.99), 1e-12);
  EXPECT_NEAR(s.q001(r, d), numpy_linear_quantile(v, 0.001), 1e-12);
  EXPECT_NEAR(s.q999(r, d), numpy_linear_quantile(v, 0.999), 1e-12);
  EXPECT_NEAR(s.q0001(r, d), numpy_linear_quantile(v, 0.0001), 1e-12);
  EXPECT_NEAR(s.q9999(r, d), numpy_linear_quantile(v, 0.9999), 1e-12);
  EXPECT_NEAR(s.q00001(r, d), numpy_linear_quantile(v, 0.00001), 1e-12);
  EXPECT_NEAR(s.q99999(r, d), numpy_linear_quantile(v, 0.99999), 1e-12);
}

TEST(ComputeStats, StepWiseMaskAwareMatchesAnIndependentComputation) {
  pcg32 g(3);
  const shape3 sh{40, 6, 9};
  const dataset ds = random_dataset(sh, g, 0.3);
  stats_options opt;
  opt.dim = 7;  // the first 7 columns only
  opt.layout = "g1_wuji";
  const normalization_stats s = compute_stats<EB>(EB::view_of(ds.data), EB::view_of(ds.mask), opt);
  EXPECT_EQ(s.horizon, 6);
  EXPECT_EQ(s.dim, 7);
  EXPECT_EQ(s.layout, "g1_wuji");
  EXPECT_EQ(s.mode, norm_mode::q01_q99);
  for (index_t t = 0; t < 6; ++t)
    for (index_t d = 0; d < 7; ++d) {
      std::vector<double> v;
      for (index_t b = 0; b < sh.batch; ++b)
        if (EB::at(EB::view_of(ds.mask), b, t, d) == 1.0) v.push_back(EB::at(EB::view_of(ds.data), b, t, d));
      expect_stats_of(s, t, d, v);
      EXPECT_LT(s.max(t, d), 1e5) << "a masked entry entered the stats";
    }
  EXPECT_NO_THROW(normalizer{s});
}

TEST(ComputeStats, PerDimPoolsEveryStepAndBackendsAgree) {
  pcg32 g(4);
  const shape3 sh{12, 5, 4};
  const dataset ds = random_dataset(sh, g, 0.25);
  stats_options opt;
  opt.step_wise = false;
  opt.mode = norm_mode::z_score;
  const normalization_stats s = compute_stats<EB>(EB::view_of(ds.data), EB::view_of(ds.mask), opt);
  EXPECT_EQ(s.horizon, 0);
  EXPECT_EQ(s.rows(), 1);
  for (index_t d = 0; d < 4; ++d) {
    std::vector<double> v;
    for (index_t b = 0; b < sh.batch; ++b)
      for (index_t t = 0; t < sh.horizon; ++t)
        if (EB::at(EB::view_of(ds.mask), b, t, d) == 1.0) v.push_back(EB::at(EB::view_of(ds.data), b, t, d));
    expect_stats_of(s, 0, d, v);
  }
  // The same data through plain_backend gives bit-identical stats.
  PB::tensor pd = PB::make(sh), pm = PB::make(sh);
  for (index_t i = 0; i < sh.size(); ++i) {
    pd.values[static_cast<std::size_t>(i)] = ds.data.data.data()[i];
    pm.values[static_cast<std::size_t>(i)] = ds.mask.data.data()[i];
  }
  const normalization_stats p = compute_stats<PB>(PB::view_of(pd), PB::view_of(pm), opt);
  EXPECT_EQ(p.q01, s.q01);
  EXPECT_EQ(p.q99, s.q99);
  EXPECT_EQ(p.mean, s.mean);
  EXPECT_EQ(p.std, s.std);
}

TEST(ComputeStats, UnmaskedOverloadUsesEveryEntry) {
  pcg32 g(5);
  EB::tensor data = EB::make({7, 3, 2});
  for (index_t i = 0; i < data.data.size(); ++i) data.data.data()[i] = uniform(g, -1, 1);
  const normalization_stats s = compute_stats<EB>(EB::view_of(data));
  for (index_t t = 0; t < 3; ++t)
    for (index_t d = 0; d < 2; ++d) {
      std::vector<double> v;
      for (index_t b = 0; b < 7; ++b) v.push_back(EB::at(EB::view_of(data), b, t, d));
      expect_stats_of(s, t, d, v);
    }
}

TEST(ComputeStats, Rejections) {
  pcg32 g(6);
  dataset ds = random_dataset({4, 3, 2}, g, 0.0);
  EB::tensor wrong = EB::make({4, 3, 3});
  EXPECT_THROW(compute_stats<EB>(EB::view_of(ds.data), EB::view_of(wrong)), wbwam::error);
  EB::at(EB::view_of(ds.mask), 1, 1, 1) = 0.5;
  EXPECT_THROW(compute_stats<EB>(EB::view_of(ds.data), EB::view_of(ds.mask)), wbwam::error);
  EB::at(EB::view_of(ds.mask), 1, 1, 1) = 1.0;
  EB::at(EB::view_of(ds.data), 2, 0, 1) = NAN;
  EXPECT_THROW(compute_stats<EB>(EB::view_of(ds.data), EB::view_of(ds.mask)), wbwam::error);
  EB::at(EB::view_of(ds.data), 2, 0, 1) = 0.0;
  for (index_t b = 0; b < 4; ++b) EB::at(EB::view_of(ds.mask), b, 2, 0) = 0.0;  // (t=2, d=0) never valid
  try {
    compute_stats<EB>(EB::view_of(ds.data), EB::view_of(ds.mask));
    FAIL() << "stats invented for an all-masked entry";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("chunk index 2, dim 0"), std::string::npos) << e.what();
  }
  stats_options wide;
  wide.dim = 3;
  EXPECT_THROW(compute_stats<EB>(EB::view_of(ds.data), wide), wbwam::error);
}

TEST(Validate, RejectsEveryMalformedStat) {
  pcg32 g(7);
  const normalization_stats good = test::random_stats(norm_mode::z_score_tail, 4, 6, g);
  EXPECT_NO_THROW(validate(good));
  auto expect_reject = [&](auto&& mutate, const char* needle) {
    normalization_stats s = good;
    mutate(s);
    try {
      validate(s);
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const wbwam::error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_THROW(normalizer{s}, wbwam::error);
  };
  expect_reject([](auto& s) { s.q01(1, 2) = NAN; }, "finite");
  expect_reject([](auto& s) { s.mean(0, 0) = INFINITY; }, "finite");
  expect_reject([](auto& s) { s.q01(3, 4) = s.q99(3, 4) + 0.1; }, "q01 <= q99");
  expect_reject([](auto& s) { s.q0001(2, 4) = s.q9999(2, 4) + 0.1; }, "q0001 <= q9999");
  expect_reject([](auto& s) { s.q99999.resize(4, 2); }, "'q99999': expected shape [4, 6]");
  expect_reject([](auto& s) { s.min(2, 1) = s.max(2, 1) + 1.0; }, "min <= max");
  expect_reject([](auto& s) { s.std(1, 1) = -0.5; }, ">= 0");
  expect_reject(
      [](auto& s) {
        s.q01(0, 1) = -1e308;
        s.q99(0, 1) = 1e308;
      },
      "finite range");
  expect_reject([](auto& s) { s.q99.resize(4, 5); }, "'q99': expected shape [4, 6]");
  expect_reject([](auto& s) { s.std.resize(0, 0); }, "'std': expected shape");
  expect_reject([](auto& s) { s.horizon = -1; }, "horizon");
  expect_reject([](auto& s) { s.horizon = 3; }, "expected shape [3, 6]");
  expect_reject([](auto& s) { s.dim = 0; }, "dim");
  // Tables a mode does not need may be absent; raw needs nothing.
  normalization_stats q = good;
  q.mode = norm_mode::q01_q99;
  q.mean.resize(0, 0);
  q.std.resize(0, 0);
  q.min.resize(0, 0);
  q.max.resize(0, 0);
  EXPECT_NO_THROW(validate(q));
  normalization_stats r;
  r.mode = norm_mode::raw;
  EXPECT_NO_THROW(validate(r));
}

}  // namespace
