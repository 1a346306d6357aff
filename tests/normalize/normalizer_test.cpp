// SPDX-License-Identifier: BSD-3-Clause
// Normalizer: closed forms per mode (restated from the WB-WAM reference in this file), exact round
// trips, clamping, degenerate and pass-through dims, step-wise vs per-dim stats, AD and float scalars.
#include "wbwam/normalize/normalizer.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <unsupported/Eigen/AutoDiff>

#include "test_support.hpp"
#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"

namespace {
using namespace wbwam;
using test::table;
using chunk_t = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr norm_mode all_modes[] = {norm_mode::raw,          norm_mode::dummy,        norm_mode::min_max,
                                   norm_mode::q01_q99,      norm_mode::q01_q99_tail, norm_mode::z_score,
                                   norm_mode::z_score_tail, norm_mode::tanh,         norm_mode::q99_clamped,
                                   norm_mode::q001_q999,    norm_mode::q0001_q9999,  norm_mode::q00001_q99999};

// --- an independent oracle: the reference formulas, written out per element ------------------------
double tail_oracle(double x, double lo, double hi, double mu) {
  const bool degenerate = !(lo < hi) || !(lo < mu) || !(mu < hi);
  const double cp = degenerate ? 1.0 : 0.075 * (hi - mu);
  const double cn = degenerate ? 1.0 : 0.075 * (mu - lo);
  if (x > hi) return hi + cp * std::log(1.0 + (x - hi) / cp);
  if (x < lo) return lo - cn * std::log(1.0 + (lo - x) / cn);
  return x;
}

double oracle(norm_mode m, double x, const normalization_stats& s, index_t r, index_t d) {
  auto clamp5 = [](double y) { return y > 5.0 ? 5.0 : (y < -5.0 ? -5.0 : y); };
  auto affine = [](double v, double lo, double hi) {
    if (hi - lo < 1e-4) return v - lo;  // degenerate: identity offset
    return (v - lo) / (hi - lo) * 2.0 - 1.0;
  };
  auto zscore = [](double v, double mu, double sd) { return sd < 1e-4 ? v - mu : (v - mu) / (sd + 1e-8); };
  switch (m) {
    case norm_mode::raw:
      return x;
    case norm_mode::dummy:
      return clamp5(x);
    case norm_mode::min_max:
      return clamp5(affine(x, s.min(r, d), s.max(r, d)));
    case norm_mode::q01_q99:
      return clamp5(affine(x, s.q01(r, d), s.q99(r, d)));
    case norm_mode::q01_q99_tail:
      return clamp5(affine(tail_oracle(x, s.q01(r, d), s.q99(r, d), s.mean(r, d)), s.q01(r, d), s.q99(r, d)));
    case norm_mode::z_score:
      return clamp5(zscore(x, s.mean(r, d), s.std(r, d)));
    case norm_mode::z_score_tail:
      return clamp5(zscore(tail_oracle(x, s.q01(r, d), s.q99(r, d), s.mean(r, d)), s.mean(r, d), s.std(r, d)));
    case norm_mode::tanh:
      return std::tanh(affine(x, s.q01(r, d), s.q99(r, d)));
    case norm_mode::q99_clamped: {
      const double y = affine(x, s.q01(r, d), s.q99(r, d));
      return y > 1.0 ? 1.0 : (y < -1.0 ? -1.0 : y);
    }
    case norm_mode::q001_q999:
      return clamp5(affine(x, s.q001(r, d), s.q999(r, d)));
    case norm_mode::q0001_q9999:
      return clamp5(affine(x, s.q0001(r, d), s.q9999(r, d)));
    case norm_mode::q00001_q99999:
      return clamp5(affine(x, s.q00001(r, d), s.q99999(r, d)));
  }
  return NAN;
}

/// Raw data around the stats range with outliers far beyond the clamp.
chunk_t random_chunk(index_t rows, index_t cols, pcg32& g) {
  chunk_t x(rows, cols);
  for (index_t i = 0; i < x.size(); ++i) {
    const double u = uniform01(g);
    x.data()[i] = u < 0.1 ? uniform(g, -40.0, 40.0) : uniform(g, -3.0, 3.5);
  }
  return x;
}

class EveryMode : public ::testing::TestWithParam<norm_mode> {};

TEST_P(EveryMode, MatchesTheClosedFormElementwise) {
  const norm_mode m = GetParam();
  pcg32 g(11, 3);
  for (index_t horizon : {index_t(0), index_t(8)}) {
    const normalization_stats s = test::random_stats(m, horizon, 10, g);
    const normalizer n(s);
    chunk_t x = random_chunk(8, 14, g);  // 4 pass-through columns
    const chunk_t x0 = x;
    n.normalize(x);
    for (index_t t = 0; t < x.rows(); ++t)
      for (index_t d = 0; d < x.cols(); ++d) {
        const double want =
            d >= 10 && m != norm_mode::dummy ? x0(t, d) : oracle(m, x0(t, d), s, s.step_wise() ? t : 0, d);
        EXPECT_NEAR(x(t, d), want, 1e-12 * (1.0 + std::abs(want)))
            << to_string(m) << " horizon " << horizon << " at " << t << "," << d;
      }
  }
}

TEST_P(EveryMode, RoundTripIsExactInsideTheClampRange) {
  const norm_mode m = GetParam();
  pcg32 g(12, 5);
  for (index_t horizon : {index_t(0), index_t(6)}) {
    const normalization_stats s = test::random_stats(m, horizon, 72, g);
    const normalizer n(s);
    const chunk_t x0 = random_chunk(6, 96, g);
    chunk_t y = x0;
    n.normalize(y);
    chunk_t x = y;
    n.unnormalize(x);
    int checked = 0, clamped = 0;
    for (index_t t = 0; t < x.rows(); ++t)
      for (index_t d = 0; d < x.cols(); ++d) {
        const double bound = n.clamp_bound();
        const bool saturated = m == norm_mode::tanh ? std::abs(y(t, d)) > 1.0 - 1e-7 : std::abs(y(t, d)) >= bound;
        if (d >= 72 && m != norm_mode::dummy) {
          EXPECT_EQ(y(t, d), x0(t, d)) << "pass-through dim changed by normalize";
          EXPECT_EQ(x(t, d), x0(t, d)) << "pass-through dim changed by unnormalize";
        } else if (!saturated) {
          // tanh: atanh amplifies rounding by 1/(1 − y²) near ±1.
          const double amp = m == norm_mode::tanh ? 1.0 / (1.0 - y(t, d) * y(t, d)) : 1.0;
          EXPECT_NEAR(x(t, d), x0(t, d), 1e-12 * amp * (1.0 + std::abs(x0(t, d))))
              << to_string(m) << " at " << t << "," << d;
          ++checked;
        } else if (m != norm_mode::tanh) {
          EXPECT_EQ(std::abs(y(t, d)), bound) << "a saturated value must sit exactly at the bound";
          ++clamped;
        }
      }
    EXPECT_GT(checked, m == norm_mode::q99_clamped ? 50 : 200);                      // q99-clamped saturates at ±1
    const bool tail = m == norm_mode::q01_q99_tail || m == norm_mode::z_score_tail;  // compresses outliers
    if (m != norm_mode::raw && m != norm_mode::tanh && !tail) {
      EXPECT_GT(clamped, 0) << "outliers must reach the clamp";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, EveryMode, ::testing::ValuesIn(all_modes), [](const auto& info) {
  std::string n(to_string(info.param));
  for (char& c : n)
    if (c == '/' || c == '-') c = '_';
  return n;
});

normalization_stats one_dim_q(double lo, double hi, norm_mode m = norm_mode::q01_q99) {
  normalization_stats s;
  s.mode = m;
  s.dim = 1;
  s.q01 = table::Constant(1, 1, lo);
  s.q99 = table::Constant(1, 1, hi);
  s.mean = table::Constant(1, 1, 0.5 * (lo + hi));
  s.std = table::Constant(1, 1, 1.0);
  return s;
}

TEST(Normalizer, UnnormalizeNeverClipsFirst) {
  // FlashRT PR #209: a prediction outside [−1, 1] (or even beyond ±5) extrapolates linearly.
  const normalizer n(one_dim_q(-1.0, 3.0));
  EXPECT_DOUBLE_EQ(n.unnormalize_value(7.0, 0, 0), -1.0 + (7.0 + 1.0) / 2.0 * 4.0);
  EXPECT_DOUBLE_EQ(n.unnormalize_value(-1.5, 0, 0), -1.0 + (-1.5 + 1.0) / 2.0 * 4.0);
  EXPECT_DOUBLE_EQ(n.normalize_value(100.0, 0, 0), 5.0);
  EXPECT_DOUBLE_EQ(n.normalize_value(-100.0, 0, 0), -5.0);
  const normalizer gr(one_dim_q(-1.0, 3.0, norm_mode::q99_clamped));
  EXPECT_DOUBLE_EQ(gr.normalize_value(3.5, 0, 0), 1.0);
  EXPECT_DOUBLE_EQ(gr.unnormalize_value(1.25, 0, 0), -1.0 + 2.25 / 2.0 * 4.0);
}

TEST(Normalizer, DegenerateDimsUseTheIdentityOffset) {
  // range < 1e-4: y = x − q01 (0 at the constant), exactly invertible.
  const normalizer n(one_dim_q(0.3, 0.3 + 5e-5));
  EXPECT_DOUBLE_EQ(n.normalize_value(0.3, 0, 0), 0.0);
  EXPECT_DOUBLE_EQ(n.normalize_value(0.8, 0, 0), 0.8 - 0.3);
  EXPECT_DOUBLE_EQ(n.unnormalize_value(0.5, 0, 0), 0.8);
  normalization_stats z = one_dim_q(0.0, 1.0, norm_mode::z_score);
  z.mean(0, 0) = 2.0;
  z.std(0, 0) = 5e-5;
  const normalizer nz(z);
  EXPECT_DOUBLE_EQ(nz.normalize_value(2.0, 0, 0), 0.0);
  EXPECT_DOUBLE_EQ(nz.normalize_value(2.75, 0, 0), 0.75);
}

TEST(Normalizer, TailCompressionIsContinuousAndInvertible) {
  normalization_stats s = one_dim_q(-1.0, 1.0, norm_mode::q01_q99_tail);
  s.mean(0, 0) = 0.2;
  const normalizer n(s);
  // At q99 both branches agree; just above, the slope is 1 (log1p'(0) = 1).
  EXPECT_NEAR(n.normalize_value(1.0, 0, 0), 1.0, 1e-15);
  const double h = 1e-7;
  EXPECT_NEAR((n.normalize_value(1.0 + h, 0, 0) - n.normalize_value(1.0, 0, 0)) / h, 1.0, 1e-5);
  // Far outliers are compressed: x = 1 + 0.06·(e^10 − 1) lands at tail 1 + 0.06·10 = 1.6 → y = 1.6.
  const double cp = 0.075 * (1.0 - 0.2);
  const double x = 1.0 + cp * std::expm1(10.0);
  EXPECT_NEAR(n.normalize_value(x, 0, 0), 1.0 + cp * 10.0, 1e-12);
  EXPECT_NEAR(n.unnormalize_value(n.normalize_value(x, 0, 0), 0, 0), x, 1e-9 * x);
  const double xn = -1.0 - 0.075 * 1.2 * std::expm1(3.0);
  EXPECT_NEAR(n.unnormalize_value(n.normalize_value(xn, 0, 0), 0, 0), xn, 1e-12);
}

TEST(Normalizer, StepWiseUsesRowTAndSlicesShorterHorizons) {
  pcg32 g(5);
  const normalization_stats sw = test::random_stats(norm_mode::q01_q99, 8, 4, g);
  const normalizer n(sw);
  chunk_t x = random_chunk(5, 4, g);  // T = 5 < 8: the first 5 stats rows
  const chunk_t x0 = x;
  n.normalize(x);
  for (index_t t = 0; t < 5; ++t)
    for (index_t d = 0; d < 4; ++d) EXPECT_NEAR(x(t, d), oracle(norm_mode::q01_q99, x0(t, d), sw, t, d), 1e-13);
  chunk_t too_long = random_chunk(9, 4, g);
  EXPECT_THROW(n.normalize(too_long), wbwam::error);
  EXPECT_THROW(n.unnormalize(too_long), wbwam::error);

  // Step-wise stats whose rows are all equal behave exactly like per-dim stats.
  normalization_stats per = test::random_stats(norm_mode::q01_q99, 0, 4, g);
  normalization_stats rep = per;
  rep.horizon = 8;
  for_each_table(rep, [](const char*, table& t, bool) { t = t.row(0).replicate(8, 1).eval(); });
  chunk_t a = random_chunk(8, 4, g), b = a;
  normalizer(per).normalize(a);
  normalizer(rep).normalize(b);
  EXPECT_EQ(a, b);
}

TEST(Normalizer, PartialUnnormalizeMatchesTheFullOneOnItsDims) {
  pcg32 g(9);
  const normalizer n(test::random_stats(norm_mode::q01_q99, 32, 72, g));
  chunk_t y = random_chunk(32, 96, g);
  chunk_t full = y;
  n.unnormalize(full);

  chunk_t part = y;
  n.unnormalize_dims(part, 0, 29);
  EXPECT_EQ(part.leftCols(29), full.leftCols(29));
  EXPECT_EQ(part.rightCols(96 - 29), y.rightCols(96 - 29));

  chunk_t cols = y;
  n.unnormalize_dims(cols.middleCols(0, 40), 29, 32);  // rvalue block
  EXPECT_EQ(cols.middleCols(29, 3), full.middleCols(29, 3));
  EXPECT_EQ(cols.leftCols(29), y.leftCols(29));

  Eigen::RowVectorXd row = y.row(17);
  n.unnormalize_row(row, 17, 0, 29);
  EXPECT_EQ(row.head(29), full.row(17).head(29));
  EXPECT_EQ(row.tail(96 - 29), y.row(17).tail(96 - 29));

  Eigen::Matrix<double, 29, 1> body = y.row(3).head(29).transpose();
  n.unnormalize_segment(body, 3, 0);
  EXPECT_EQ(body.transpose(), full.row(3).head(29));
  Eigen::Vector3d root = y.row(4).segment(29, 3).transpose();
  n.unnormalize_segment(root, 4, 29);
  EXPECT_EQ(root.transpose(), full.row(4).segment(29, 3));

  EXPECT_THROW(n.unnormalize_dims(part, 5, 97), wbwam::error);
  EXPECT_THROW(n.unnormalize_dims(part, 6, 5), wbwam::error);
  EXPECT_THROW(n.unnormalize_row(row, 32, 0, 29), wbwam::error);
  EXPECT_THROW(n.unnormalize_segment(body, -1, 0), wbwam::error);
}

TEST(Normalizer, BadInputIsAnError) {
  pcg32 g(10);
  const normalizer n(test::random_stats(norm_mode::q01_q99, 0, 72, g));
  chunk_t narrow = random_chunk(4, 71, g);
  EXPECT_THROW(n.normalize(narrow), wbwam::error);
  chunk_t x = random_chunk(4, 96, g);
  x(2, 7) = NAN;
  try {
    n.normalize(x);
    FAIL() << "NaN accepted";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("row 2, dim 7"), std::string::npos) << e.what();
  }
  x(2, 7) = INFINITY;
  EXPECT_THROW(n.unnormalize(x), wbwam::error);
}

TEST(Normalizer, IsClippedFlagsValuesBeyondFive) {
  EXPECT_FALSE(normalizer::is_clipped(5.0));
  EXPECT_FALSE(normalizer::is_clipped(-4.999));
  EXPECT_TRUE(normalizer::is_clipped(5.0001));
  EXPECT_TRUE(normalizer::is_clipped(-6.0f));
  using ad = Eigen::AutoDiffScalar<Eigen::VectorXd>;
  EXPECT_TRUE(normalizer::is_clipped(ad(-7.0, 2, 0)));
  EXPECT_FALSE(is_clipped(ad(0.5, 2, 1)));
}

TEST(Normalizer, AutoDiffDerivativesMatchCentralDifferences) {
  using ad = Eigen::AutoDiffScalar<Eigen::VectorXd>;
  pcg32 g(21);
  for (norm_mode m :
       {norm_mode::q01_q99, norm_mode::q01_q99_tail, norm_mode::z_score_tail, norm_mode::tanh, norm_mode::min_max}) {
    const normalizer n(test::random_stats(m, 4, 8, g));
    for (index_t d = 0; d < 8; ++d) {
      for (double y : {-0.7, 0.1, 0.93, 3.5, -4.2}) {
        if (m == norm_mode::tanh && std::abs(y) >= 1.0) continue;
        const ad yad(y, 1, 0);
        const ad x = n.unnormalize_value(yad, 2, d);
        EXPECT_NEAR(x.value(), n.unnormalize_value(y, 2, d), 1e-13 * (1.0 + std::abs(x.value())));  // AD: log(1 + z)
        const double h = 1e-6;
        const double fd = (n.unnormalize_value(y + h, 2, d) - n.unnormalize_value(y - h, 2, d)) / (2 * h);
        EXPECT_NEAR(x.derivatives()(0), fd, 1e-6 * (1.0 + std::abs(fd))) << to_string(m) << " d " << d << " y " << y;
      }
    }
  }
  // A whole AD chunk through unnormalize_dims: derivative of the q01/q99 affine is (q99 − q01)/2.
  const normalization_stats s = one_dim_q(-2.0, 4.0);
  const normalizer n(s);
  Eigen::Matrix<ad, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(2, 3);
  for (int i = 0; i < 6; ++i) c.data()[i] = ad(0.1 * i, 6, i);
  n.unnormalize_dims(c, 0, 1);
  EXPECT_DOUBLE_EQ(c(1, 0).derivatives()(3), 3.0);
  EXPECT_DOUBLE_EQ(c(1, 1).derivatives()(4), 1.0);  // pass-through
}

TEST(Normalizer, FloatInstantiationRoundTrips) {
  pcg32 g(31);
  const normalizer n(test::random_stats(norm_mode::q01_q99, 32, 72, g));
  Eigen::Matrix<float, 32, 96, Eigen::RowMajor> x;
  for (int i = 0; i < x.size(); ++i) x.data()[i] = static_cast<float>(uniform(g, -1.5, 2.0));
  const Eigen::Matrix<float, 32, 96, Eigen::RowMajor> x0 = x;
  n.normalize(x);
  const Eigen::Matrix<float, 32, 96, Eigen::RowMajor> y = x;
  n.unnormalize(x);
  int checked = 0;
  for (int i = 0; i < x.size(); ++i) {
    if (std::abs(y.data()[i]) >= 5.0f) continue;  // clamped: not invertible by design
    EXPECT_NEAR(x.data()[i], x0.data()[i], 5e-6f * (1 + std::abs(x0.data()[i])));
    ++checked;
  }
  EXPECT_GT(checked, 2000);
}

TEST(Normalizer, EigenAndPlainBackendsAgreeWithTheChunkCall) {
  pcg32 g(41);
  const normalizer n(test::random_stats(norm_mode::q01_q99_tail, 16, 72, g));
  using EB = eigen_backend<double>;
  using PB = plain_backend<double>;
  const shape3 s{3, 16, 96};
  EB::tensor te = EB::make(s);
  PB::tensor tp = PB::make(s);
  for (index_t b = 0; b < 3; ++b)
    for (index_t t = 0; t < 16; ++t)
      for (index_t d = 0; d < 96; ++d)
        EB::at(EB::view_of(te), b, t, d) = PB::at(PB::view_of(tp), b, t, d) = uniform(g, -4, 4);
  const EB::tensor orig = te;
  n.normalize_tensor<EB>(EB::view_of(te));
  n.normalize_tensor<PB>(PB::view_of(tp));
  for (index_t b = 0; b < 3; ++b) {
    chunk_t c = orig.data.middleRows(b * 16, 16);
    n.normalize(c);
    for (index_t t = 0; t < 16; ++t)
      for (index_t d = 0; d < 96; ++d) {
        EXPECT_EQ(EB::at(EB::view_of(std::as_const(te)), b, t, d), c(t, d));
        EXPECT_EQ(PB::at(PB::view_of(std::as_const(tp)), b, t, d), c(t, d));
      }
  }
  n.unnormalize_tensor<EB>(EB::view_of(te));
  n.unnormalize_tensor<PB>(PB::view_of(tp));
  EXPECT_EQ(te.data.size(), static_cast<index_t>(tp.values.size()));
  for (index_t i = 0; i < te.data.size(); ++i) EXPECT_EQ(te.data.data()[i], tp.values[static_cast<std::size_t>(i)]);
  EB::tensor too_long = EB::make({1, 17, 96});
  EXPECT_THROW(n.normalize_tensor<EB>(EB::view_of(too_long)), wbwam::error);
}

TEST(Normalizer, ModeNamesRoundTripAndUnknownNamesFail) {
  for (norm_mode m : all_modes) EXPECT_EQ(parse_norm_mode(to_string(m)), m);
  EXPECT_THROW(parse_norm_mode("q01/q98"), wbwam::error);
  EXPECT_THROW(parse_norm_mode(""), wbwam::error);
}

}  // namespace
