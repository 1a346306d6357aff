// SPDX-License-Identifier: BSD-3-Clause
// Stats files: bit-exact save/load round trips and every rejection path.
#include "wbwam/io/stats_json.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "test_support.hpp"
#include "wbwam/normalize/normalizer.hpp"

namespace {
using namespace wbwam;

void expect_same(const normalization_stats& a, const normalization_stats& b) {
  EXPECT_EQ(a.mode, b.mode);
  EXPECT_EQ(a.layout, b.layout);
  EXPECT_EQ(a.horizon, b.horizon);
  EXPECT_EQ(a.dim, b.dim);
  EXPECT_EQ(a.min, b.min);  // bit-exact
  EXPECT_EQ(a.max, b.max);
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_EQ(a.std, b.std);
  EXPECT_EQ(a.q01, b.q01);
  EXPECT_EQ(a.q99, b.q99);
  EXPECT_EQ(a.q001, b.q001);
  EXPECT_EQ(a.q999, b.q999);
  EXPECT_EQ(a.q0001, b.q0001);
  EXPECT_EQ(a.q9999, b.q9999);
  EXPECT_EQ(a.q00001, b.q00001);
  EXPECT_EQ(a.q99999, b.q99999);
}

TEST(StatsJson, RoundTripIsBitExactForStepWiseAndPerDim) {
  pcg32 g(1);
  for (index_t horizon : {index_t(0), index_t(32)}) {
    normalization_stats s = test::random_stats(norm_mode::q01_q99_tail, horizon, 72, g);
    s.layout = "g1_wuji";
    s.q01(0, 3) = 0.1;  // not representable exactly in decimal: must still round-trip
    s.mean(0, 3) = 0.3;
    s.q99(0, 3) = 0.7;
    s.min(0, 3) = -0.2;
    s.max(0, 3) = 1.0 / 3.0;
    const normalization_stats back = stats_from_json(stats_to_json(s));
    expect_same(s, back);
  }
}

TEST(StatsJson, FileRoundTripAndTheNormalizerAgree) {
  pcg32 g(2);
  normalization_stats s = test::random_stats(norm_mode::q01_q99, 32, 72, g);
  s.layout = "g1_wuji";
  s.min.resize(0, 0);  // tables q01/q99 mode does not need may be absent
  s.max.resize(0, 0);
  const std::string path = ::testing::TempDir() + "wbwam_stats_roundtrip.json";
  save_stats_json(path, s);
  stats_expectation e;
  e.mode = norm_mode::q01_q99;
  e.dim = 72;
  e.horizon = 32;
  e.step_wise = true;
  e.layout = "g1_wuji";
  const normalization_stats back = load_stats_json(path, e);
  expect_same(s, back);
  EXPECT_EQ(back.min.size(), 0);
  const normalizer a(s), b(back);
  EXPECT_EQ(a.scale(), b.scale());
  EXPECT_EQ(a.offset(), b.offset());
  std::remove(path.c_str());
  EXPECT_THROW(load_stats_json(path), wbwam::error);  // gone
}

TEST(StatsJson, ExpectationMismatchesAreErrors) {
  pcg32 g(3);
  normalization_stats s = test::random_stats(norm_mode::q01_q99, 16, 8, g);
  s.layout = "g1_wuji";
  const std::string text = stats_to_json(s);
  auto reject = [&](stats_expectation e, const char* needle) {
    try {
      stats_from_json(text, e);
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const wbwam::error& err) {
      EXPECT_NE(std::string(err.what()).find(needle), std::string::npos) << err.what();
    }
  };
  stats_expectation e;
  e.mode = norm_mode::z_score;
  reject(e, "expected mode 'z-score', got 'q01/q99'");
  e = {};
  e.dim = 72;
  reject(e, "expected width 72, got 8");
  e = {};
  e.horizon = 32;
  reject(e, "horizon of at least 32, got 16");
  e = {};
  e.step_wise = false;
  reject(e, "expected per-dim [D] stats");
  e = {};
  e.layout = "other";
  reject(e, "expected layout 'other'");
  e = {};
  e.horizon = 8;  // a shorter chunk horizon is fine (horizon slicing)
  EXPECT_NO_THROW(stats_from_json(text, e));
}

// A minimal valid file to mutate.
std::string file(const std::string& mode,
                 const std::string& shape,
                 const std::string& stats,
                 const std::string& extra = "") {
  return R"({"format": "wbwam.normalization_stats", "version": 1, "mode": ")" + mode +
         R"(", "layout": "x", "shape": )" + shape + R"(, "stats": )" + stats + extra + "}";
}

TEST(StatsJson, RejectsEveryMalformedFile) {
  const std::string ok = file("q01/q99", "[2]", R"({"q01": [0, 1], "q99": [1, 2]})");
  EXPECT_NO_THROW(stats_from_json(ok));
  const std::string ok_steps = file("q01/q99", "[2, 1]", R"({"q01": [[0], [1]], "q99": [[1], [2]]})");
  EXPECT_NO_THROW(stats_from_json(ok_steps));
  struct bad_case {
    std::string text, needle;
  };
  const bad_case cases[] = {
      {"", "well-formed JSON"},
      {"{\"format\": ", "well-formed JSON"},
      {"[1, 2]", "JSON object"},
      {R"({"format": "nope", "version": 1, "mode": "raw", "layout": "", "shape": [1], "stats": {}})", "'format'"},
      {R"({"format": "wbwam.normalization_stats", "version": 2, "mode": "raw", "layout": "", "shape": [1], "stats": {}})",
       "'version'"},
      {R"({"format": "wbwam.normalization_stats", "version": 1, "layout": "", "shape": [1], "stats": {}})",
       "key 'mode'"},
      {file("q01/q98", "[2]", "{}"), "normalization mode"},
      {file("q01/q99", "[2]", R"({"q01": [0, 1], "q99": [1, 2]})", R"(, "extra": 1)"), "unknown key 'extra'"},
      {file("q01/q99", "[2]", R"({"q01": [0, 1], "q99": [1, 2], "q50": [0, 0]})"), "unknown key 'q50'"},
      {file("q01/q99", "[2]", R"({"q01": [0, 1]})"), "needs 'stats.q99'"},
      {file("q001/q999", "[2]", R"({"q01": [0, 1], "q99": [1, 2]})"), "needs 'stats.q001'"},
      {file("q0001/q9999", "[1]", R"({"q0001": [3], "q9999": [2]})"), "q0001 <= q9999"},
      {file("q01/q99", "[2]", R"({"q01": [0, 1], "q99": [1, 2, 3]})"), "expected 2 values"},
      {file("q01/q99", "[2, 1]", R"({"q01": [[0], [1]], "q99": [[1]]})"), "expected 2 rows"},
      {file("q01/q99", "[2, 1]", R"({"q01": [[0], [1, 2]], "q99": [[1], [2]]})"), "row 1"},
      {file("q01/q99", "[2]", R"({"q01": [0, "1"], "q99": [1, 2]})"), "expected a number"},
      {file("q01/q99", "[2]", R"({"q01": [0, true], "q99": [1, 2]})"), "expected a number"},
      {file("q01/q99", "[2]", R"({"q01": [0, 1e999], "q99": [1, 2]})"), "overflow"},
      {file("q01/q99", "[2]", R"({"q01": [0, 3], "q99": [1, 2]})"), "q01 <= q99"},
      {file("min/max", "[1]", R"({"min": [4], "max": [2]})"), "min <= max"},
      {file("z-score", "[1]", R"({"mean": [0], "std": [-1]})"), ">= 0"},
      {file("q01/q99", "[0]", R"({"q01": [], "q99": []})"), "positive width"},
      {file("q01/q99", "[2.5]", R"({"q01": [0, 1], "q99": [1, 2]})"), "integer"},
      {file("q01/q99", "[1, 2, 3]", R"({})"), "'shape'"},
      {file("q01/q99", "\"2\"", R"({})"), "'shape'"},
      {file("q01/q99", "[2]", "[]"), "'stats': expected an object"},
      {file("q01/q99", "[2]", R"({"q01": 3, "q99": [1, 2]})"), "expected an array"},
  };
  for (const bad_case& c : cases) {
    try {
      stats_from_json(c.text);
      ADD_FAILURE() << "accepted: " << c.text;
    } catch (const wbwam::error& e) {
      EXPECT_NE(std::string(e.what()).find(c.needle), std::string::npos) << c.text << "\n -> " << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not a wbwam::error: " << e.what();
    }
  }
}

TEST(StatsJson, SavingInvalidStatsOrToABadPathFails) {
  normalization_stats s;
  s.mode = norm_mode::q01_q99;
  s.dim = 2;  // but no q01/q99 tables
  EXPECT_THROW(stats_to_json(s), wbwam::error);
  pcg32 g(4);
  EXPECT_THROW(save_stats_json("/nonexistent-dir/x.json", test::random_stats(norm_mode::raw, 0, 3, g)), wbwam::error);
}

}  // namespace
