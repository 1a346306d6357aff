// SPDX-License-Identifier: BSD-3-Clause
// io/json.hpp through the stats loader: duplicate keys at any depth, nesting deeper than 64, booleans
// where numbers belong, and messages that show a bounded summary of the offending value, never the
// value itself (a 3000-deep array used to overflow the stack when it was dumped into the message).
#include "wbwam/io/json.hpp"

#include <gtest/gtest.h>

#include <string>

#include "error_of.hpp"
#include "wbwam/io/stats_json.hpp"

namespace {

using wbwam::test::error_of;

bool contains(const std::string& s, const std::string& needle) { return s.find(needle) != std::string::npos; }

const std::string valid_stats =
    R"({"format": "wbwam.normalization_stats", "version": 1, "mode": "q01/q99", "layout": "", "shape": [2],)"
    R"( "stats": {"q01": [-1, -2], "q99": [1, 2]}})";

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  return s.replace(p, from.size(), to);
}

}  // namespace

TEST(JsonStrict, DuplicateKeysAreNamedWithTheirPath) {
  EXPECT_NO_THROW((void)wbwam::stats_from_json(valid_stats));
  std::string e = error_of([] { (void)wbwam::io::parse_json_strict(R"({"a": 1, "b": {"x": 1, "x": 2}})", "t"); });
  EXPECT_TRUE(contains(e, "duplicate key 'x' in 'b'")) << e;
  e = error_of([] { (void)wbwam::io::parse_json_strict(R"({"a": [{"k": 1, "k": 1}]})", "t"); });
  EXPECT_TRUE(contains(e, "duplicate key 'k' in 'a[]'")) << e;
  // In a stats file the last "mode" would silently win and change the normalization.
  e = error_of([] { (void)wbwam::stats_from_json(replaced(valid_stats, R"("mode": "q01/q99",)", R"("mode": "q01/q99", "mode": "min/max",)")); });
  EXPECT_TRUE(contains(e, "stats file: duplicate key 'mode' in the top-level object")) << e;
  e = error_of([] { (void)wbwam::stats_from_json(replaced(valid_stats, R"("q99": [1, 2])", R"("q99": [1, 2], "q01": [0, 0])")); });
  EXPECT_TRUE(contains(e, "duplicate key 'q01' in 'stats'")) << e;
}

TEST(JsonStrict, DeepNestingIsRefusedWithoutRecursion) {
  const std::string deep = std::string(3000, '[') + std::string(3000, ']');
  std::string e = error_of([&] { (void)wbwam::stats_from_json(deep); });
  EXPECT_TRUE(contains(e, "nested at most 64 levels")) << e;
  // 60 levels pass the parser; the message shows the type and size, not the value.
  const std::string nested = std::string(60, '[') + std::string(60, ']');
  e = error_of([&] { (void)wbwam::stats_from_json(replaced(valid_stats, R"("shape": [2])", R"("shape": )" + nested)); });
  EXPECT_TRUE(contains(e, "expected an integer width D, got an array of 1 entry")) << e;
  EXPECT_LT(e.size(), 200u) << e;
}

TEST(JsonStrict, BooleansAndStringsAreNotNumbers) {
  std::string e = error_of([] { (void)wbwam::stats_from_json(replaced(valid_stats, "[-1, -2]", "[true, -2]")); });
  EXPECT_TRUE(contains(e, "'stats.q01'[0]: expected a number, got the boolean true")) << e;
  e = error_of([] { (void)wbwam::stats_from_json(replaced(valid_stats, R"("version": 1)", R"("version": true)")); });
  EXPECT_TRUE(contains(e, "'version': expected 1, got the boolean true")) << e;
  e = error_of([] { (void)wbwam::stats_from_json(replaced(valid_stats, R"("mode": "q01/q99")", R"("mode": 3)")); });
  EXPECT_TRUE(contains(e, "'mode': expected a string, got the number 3")) << e;
  const std::string long_string(100000, 'x');
  e = error_of([&] { (void)wbwam::stats_from_json(replaced(valid_stats, R"("format": "wbwam.normalization_stats")", R"("format": ")" + long_string + "\"")); });
  EXPECT_TRUE(contains(e, "'format'")) << e;
  EXPECT_LT(e.size(), 250u) << e;
}

TEST(JsonStrict, UnknownKeysAreNamed) {
  const std::string e =
      error_of([] { (void)wbwam::stats_from_json(replaced(valid_stats, R"("layout": "")", R"("layout": "", "lyout": "")")); });
  EXPECT_TRUE(contains(e, "unknown key 'lyout'")) << e;
  const nlohmann::json j = nlohmann::json::parse(R"({"a": 1, "bb": 2})");
  EXPECT_NO_THROW(wbwam::io::check_keys(j, {"a", "bb"}, "t"));
  EXPECT_TRUE(contains(error_of([&] { wbwam::io::check_keys(j, {"a"}, "t"); }), "t: unknown key 'bb' (expected one of: a)"));
}
