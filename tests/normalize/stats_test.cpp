// SPDX-License-Identifier: BSD-3-Clause
// Stats from data (mask-aware, per step / per dim) against an independent computation in this file,
// numpy reference quantiles (np.partition order statistics, the reference's, and np.quantile),
// episode pooling against a hand-made case, and every `validate` rejection.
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

// Independent: the reference's estimator via std::nth_element (a partition, like np.partition at
// k = int(q·(n − 1))).
double partition_quantile(std::vector<double> v, double q) {
  const auto k = static_cast<std::ptrdiff_t>(q * (static_cast<double>(v.size()) - 1.0));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

TEST(Quantile, OrderStatisticMatchesNpPartition) {
  // k = int(q·(n − 1)); values from np.partition(v, k)[k] (numpy 1.24):
  // v = 1…10: q 0.01 → k 0 → 1; q 0.5 → k 4 → 5; q 0.99 → k int(8.91) = 8 → 9 (np.quantile: 9.91).
  std::vector<double> v{1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_EQ(quantile_order_statistic(v, 0.01), 1.0);
  EXPECT_EQ(quantile_order_statistic(v, 0.5), 5.0);
  EXPECT_EQ(quantile_order_statistic(v, 0.99), 9.0);
  EXPECT_EQ(quantile_order_statistic(v, 1.0), 10.0);
  EXPECT_EQ(quantile_of(v, 0.99, quantile_method::linear), quantile_linear(v, 0.99));
  EXPECT_EQ(quantile_of(v, 0.99, quantile_method::order_statistic), 9.0);
  // 0..100: int(0.01·100) = 1, int(0.99·100) = 99 (the product rounds to 99.0 exactly).
  std::vector<double> w;
  for (int i = 0; i <= 100; ++i) w.push_back(i);
  EXPECT_EQ(quantile_order_statistic(w, 0.01), 1.0);
  EXPECT_EQ(quantile_order_statistic(w, 0.99), 99.0);
  // [12, 13, 14, 22]: np.partition at int(0.99·3) = 2 → 14 (np.quantile: 21.76).
  std::vector<double> u{12, 13, 14, 22};
  EXPECT_EQ(quantile_order_statistic(u, 0.99), 14.0);
  EXPECT_NEAR(quantile_linear(u, 0.99), 21.76, 1e-12);
  std::vector<double> none;
  EXPECT_THROW(quantile_order_statistic(none, 0.5), wbwam::error);
  EXPECT_THROW(quantile_order_statistic(v, -0.1), wbwam::error);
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

void expect_stats_of(const normalization_stats& s,
                     index_t r,
                     index_t d,
                     const std::vector<double>& v,
                     quantile_method method = quantile_method::order_statistic) {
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
  auto q = [&](double p) {
    return method == quantile_method::linear ? numpy_linear_quantile(v, p) : partition_quantile(v, p);
  };
  EXPECT_NEAR(s.q01(r, d), q(0.01), 1e-12);
  EXPECT_NEAR(s.q99(r, d), q(0.99), 1e-12);
  EXPECT_NEAR(s.q001(r, d), q(0.001), 1e-12);
  EXPECT_NEAR(s.q999(r, d), q(0.999), 1e-12);
  EXPECT_NEAR(s.q0001(r, d), q(0.0001), 1e-12);
  EXPECT_NEAR(s.q9999(r, d), q(0.9999), 1e-12);
  EXPECT_NEAR(s.q00001(r, d), q(0.00001), 1e-12);
  EXPECT_NEAR(s.q99999(r, d), q(0.99999), 1e-12);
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
  // The interpolated estimator stays available as an option.
  opt.quantile = quantile_method::linear;
  const normalization_stats l = compute_stats<EB>(EB::view_of(ds.data), EB::view_of(ds.mask), opt);
  for (index_t t = 0; t < 6; ++t)
    for (index_t d = 0; d < 7; ++d) {
      std::vector<double> v;
      for (index_t b = 0; b < sh.batch; ++b)
        if (EB::at(EB::view_of(ds.mask), b, t, d) == 1.0) v.push_back(EB::at(EB::view_of(ds.data), b, t, d));
      expect_stats_of(l, t, d, v, quantile_method::linear);
    }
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
  stats_options strict;
  strict.zero_when_empty = false;
  try {
    compute_stats<EB>(EB::view_of(ds.data), EB::view_of(ds.mask), strict);
    FAIL() << "stats invented for an all-masked entry";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("chunk index 2, dim 0"), std::string::npos) << e.what();
  }
  stats_options wide;
  wide.dim = 3;
  EXPECT_THROW(compute_stats<EB>(EB::view_of(ds.data), wide), wbwam::error);
}

TEST(ComputeStats, AnEmptyDimGetsZeroStatsAndPassesThrough) {
  // A body-only source ([N, T, 72] with the 40 hand dims never valid) stores [T, 72]-wide stats
  // (reference `_masked_stats_2d`: zero stats where count = 0); the normalizer then passes those
  // dims through (degenerate range: y = x − 0) and normalizes the others.
  pcg32 g(9);
  const shape3 sh{8, 3, 72};
  EB::tensor data = EB::make(sh), mask = EB::make(sh);
  for (index_t b = 0; b < sh.batch; ++b)
    for (index_t t = 0; t < sh.horizon; ++t)
      for (index_t d = 0; d < sh.dim; ++d) {
        EB::at(EB::view_of(data), b, t, d) = d < 32 ? normal(g, 0.0, 1.0) : 1e6;
        EB::at(EB::view_of(mask), b, t, d) = d < 32 ? 1.0 : 0.0;
      }
  for (norm_mode mode : {norm_mode::q01_q99, norm_mode::z_score, norm_mode::min_max}) {
    stats_options opt;
    opt.mode = mode;
    const normalization_stats s = compute_stats<EB>(EB::view_of(data), EB::view_of(mask), opt);
    ASSERT_EQ(s.dim, 72);
    for (index_t t = 0; t < 3; ++t)
      for (index_t d = 32; d < 72; ++d) {
        EXPECT_EQ(s.q01(t, d), 0.0);
        EXPECT_EQ(s.q99(t, d), 0.0);
        EXPECT_EQ(s.mean(t, d), 0.0);
        EXPECT_EQ(s.std(t, d), 0.0);
        EXPECT_EQ(s.min(t, d), 0.0);
        EXPECT_EQ(s.max(t, d), 0.0);
      }
    const normalizer norm(s);
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> x(3, 72);
    for (index_t i = 0; i < x.size(); ++i) x.data()[i] = 0.37 * static_cast<double>(i % 11) - 1.5;
    const auto x0 = x;
    norm.normalize(x);
    EXPECT_EQ(x.rightCols(40), x0.rightCols(40)) << to_string(mode) << ": empty dims must pass through";
    EXPECT_NE(x.leftCols(32), x0.leftCols(32));
  }
}

TEST(PooledStepStats, WindowStartsAndTailsOfTheReferenceByHand) {
  // Two episodes, concatenated rows g = 0…7: A = [10 … 14] (g 0–4), B = [20, 21, 22] (g 5–7).
  // Column 1 = column 0 + 100 with A's row 1 and B's row 2 masked out; column 2 is never valid.
  using table = normalization_stats::table;
  episode_rows ep;
  table a(5, 3), b(3, 3), ma = table::Ones(5, 3), mb = table::Ones(3, 3);
  for (index_t i = 0; i < 5; ++i) a.row(i) << 10.0 + i, 110.0 + i, 1e6;
  for (index_t i = 0; i < 3; ++i) b.row(i) << 20.0 + i, 120.0 + i, 1e6;
  ma(1, 1) = 0;
  mb(2, 1) = 0;
  ma.col(2).setZero();
  mb.col(2).setZero();
  ep.values = {a, b};
  ep.masks = {ma, mb};
  // Rate 1: chunk index s pools row g + s of every start g still inside g's episode:
  // s = 0: {10…14, 20…22}; s = 1: {11…14, 21, 22}; s = 2: {12, 13, 14, 22} (no clamping at the tails).
  // Order statistics (np.partition at int(q·(n − 1))): q01 = the smallest; q99 at k = 6, 4, 2.
  const normalization_stats s = pooled_step_stats(ep, 3, 1);
  ASSERT_EQ(s.horizon, 3);
  ASSERT_EQ(s.dim, 3);
  EXPECT_EQ(s.q01(0, 0), 10.0);
  EXPECT_EQ(s.q99(0, 0), 21.0);
  EXPECT_EQ(s.q01(1, 0), 11.0);
  EXPECT_EQ(s.q99(1, 0), 21.0);
  EXPECT_EQ(s.q01(2, 0), 12.0);
  EXPECT_EQ(s.q99(2, 0), 14.0);
  EXPECT_EQ(s.max(2, 0), 22.0);
  EXPECT_DOUBLE_EQ(s.mean(2, 0), 61.0 / 4);
  // Column 1: s = 0 {110, 112, 113, 114, 120, 121} → q99 120; s = 1 {112, 113, 114, 121} → 114;
  // s = 2 {112, 113, 114} → q99 at k = int(1.98) = 1 → 113.
  EXPECT_EQ(s.q99(0, 1), 120.0);
  EXPECT_EQ(s.q01(0, 1), 110.0);
  EXPECT_EQ(s.q99(1, 1), 114.0);
  EXPECT_EQ(s.q99(2, 1), 113.0);
  EXPECT_EQ(s.max(2, 1), 114.0);
  // Column 2 has no valid entry: zero stats.
  for (index_t t = 0; t < 3; ++t) EXPECT_EQ(s.q99(t, 2), 0.0);

  // Rate 3 (`stats_downsample_rate`): starts g = 0, 3, 6 = A0, A3, B1, rows left 5, 2, 2:
  // s = 0: {10, 13, 21}; s = 1: {11, 14, 22}; s = 2: {12} (A3 and B1 have no third row).
  const normalization_stats r = pooled_step_stats(ep, 3, 3);
  EXPECT_EQ(r.q01(0, 0), 10.0);
  EXPECT_EQ(r.q99(0, 0), 13.0);
  EXPECT_DOUBLE_EQ(r.mean(0, 0), 44.0 / 3);
  EXPECT_EQ(r.q99(1, 0), 14.0);
  EXPECT_EQ(r.max(1, 0), 22.0);
  EXPECT_EQ(r.q01(2, 0), 12.0);
  EXPECT_EQ(r.q99(2, 0), 12.0);
  EXPECT_EQ(r.std(2, 0), 0.0);
  // Per-dim (the reference's global_*): the start rows themselves.
  stats_options global;
  global.step_wise = false;
  const normalization_stats gl = pooled_step_stats(ep, 3, 3, global);
  EXPECT_EQ(gl.horizon, 0);
  EXPECT_EQ(gl.max(0, 0), 21.0);
  EXPECT_DOUBLE_EQ(gl.mean(0, 0), 44.0 / 3);

  // Without masks every entry counts; with the interpolated estimator, np.quantile values.
  episode_rows plain;
  plain.values = {a.leftCols(1), b.leftCols(1)};
  stats_options lin;
  lin.quantile = quantile_method::linear;
  const normalization_stats p = pooled_step_stats(plain, 3, 1, lin);
  EXPECT_NEAR(p.q99(2, 0), 21.76, 1e-12);  // np.quantile([12, 13, 14, 22], 0.99)
  EXPECT_NEAR(p.q01(0, 0), 10.07, 1e-12);

  // Rejections.
  EXPECT_THROW(pooled_step_stats(episode_rows{}, 3), wbwam::error);
  EXPECT_THROW(pooled_step_stats(ep, 0), wbwam::error);
  EXPECT_THROW(pooled_step_stats(ep, 3, 0), wbwam::error);
  episode_rows ragged = ep;
  ragged.values[1] = table::Zero(3, 2);
  EXPECT_THROW(pooled_step_stats(ragged, 3), wbwam::error);
  episode_rows bad_mask = ep;
  bad_mask.masks[0](0, 0) = 0.5;
  EXPECT_THROW(pooled_step_stats(bad_mask, 3), wbwam::error);
  episode_rows nan = plain;
  nan.values[0](2, 0) = NAN;
  EXPECT_THROW(pooled_step_stats(nan, 3), wbwam::error);
  stats_options strict;
  strict.zero_when_empty = false;
  EXPECT_THROW(pooled_step_stats(ep, 3, 1, strict), wbwam::error);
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
