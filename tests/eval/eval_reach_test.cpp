// SPDX-License-Identifier: BSD-3-Clause
// The vision reach metrics (eval/metrics.hpp summarize_reach) on hand-computed distances, and the
// optional "reach" section of evaluation.json (eval/evaluation_json.hpp): round trip, a table
// without it unchanged, and its fields checked.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <vector>

#include "wbwam/eval/evaluation_json.hpp"
#include "wbwam/eval/metrics.hpp"

namespace {

using namespace wbwam;
using namespace wbwam::eval;

std::string error_of(auto&& f) {
  try {
    f();
  } catch (const wbwam::error& e) {
    return e.what();
  }
  return "<none>";
}

TEST(EvalReach, SummaryOfHandComputedDistances) {
  const std::vector<double> d{0.010, 0.080, 0.050, 0.030};  // m
  const reach_metrics m = summarize_reach("first_frame", "touch", d, 50.0);
  EXPECT_EQ(m.windows, 4);
  EXPECT_EQ(m.successes, 3);  // 10, 50 (<= threshold) and 30 mm
  EXPECT_DOUBLE_EQ(m.success_rate, 0.75);
  EXPECT_NEAR(m.mean_distance_mm, 42.5, 1e-12);
  EXPECT_NEAR(m.median_distance_mm, 40.0, 1e-12);
  EXPECT_NEAR(m.max_distance_mm, 80.0, 1e-12);
  const std::vector<double> odd{0.2, 0.1, 0.3};
  EXPECT_NEAR(summarize_reach("x", "t", odd).median_distance_mm, 200.0, 1e-12);
  EXPECT_NE(error_of([] { summarize_reach("x", "t", std::vector<double>{}); }).find("got none"), std::string::npos);
  EXPECT_NE(error_of([] { summarize_reach("x", "t", std::vector<double>{std::nan("")}); }).find("distance 0"),
            std::string::npos);
  EXPECT_NE(error_of([] { summarize_reach("x", "t", std::vector<double>{0.1}, 0.0); }).find("threshold"),
            std::string::npos);
}

evaluation_table table_with_reach() {
  evaluation_table t;
  t.fk_model = "g1_29dof_rev_1_0";
  t.split = "held-out ball placements (seed 1000)";
  const std::vector<double> a{0.01, 0.02}, b{0.09, 0.07};
  t.reach.push_back(summarize_reach("first_frame", "touch the red ball", a));
  t.reach.push_back(summarize_reach("no_video", "touch the red ball", b));
  return t;
}

TEST(EvalReach, JsonRoundTripAndOptionalSection) {
  const evaluation_table t = table_with_reach();
  const std::string text = evaluation_to_json(t);
  const auto j = nlohmann::json::parse(text);
  ASSERT_TRUE(j.contains("reach"));
  EXPECT_EQ(j["reach"][1]["mode"], "no_video");
  EXPECT_EQ(j["reach"][0]["successes"], 2);
  const evaluation_table back = evaluation_from_json(text);
  ASSERT_EQ(back.reach.size(), 2u);
  EXPECT_EQ(back.reach[0].mode, "first_frame");
  EXPECT_EQ(back.reach[1].successes, 0);
  EXPECT_DOUBLE_EQ(back.reach[1].mean_distance_mm, t.reach[1].mean_distance_mm);
  EXPECT_DOUBLE_EQ(back.reach[0].success_rate, 1.0);
  // Without reach metrics the file has no "reach" key (the format before it).
  evaluation_table plain = t;
  plain.reach.clear();
  EXPECT_FALSE(nlohmann::json::parse(evaluation_to_json(plain)).contains("reach"));
  EXPECT_TRUE(evaluation_from_json(evaluation_to_json(plain)).reach.empty());
  // Its fields are checked.
  auto bad = j;
  bad["reach"][0]["colour"] = 1;
  EXPECT_NE(error_of([&] { evaluation_from_json(bad.dump()); }).find("reach[0]: unknown key 'colour'"),
            std::string::npos);
  bad = j;
  bad["reach"][1]["successes"] = 5;
  EXPECT_NE(error_of([&] { evaluation_from_json(bad.dump()); }).find("exceeds windows"), std::string::npos);
  bad = j;
  bad["reach"][0].erase("median_distance_mm");
  EXPECT_NE(error_of([&] { evaluation_from_json(bad.dump()); }).find("missing key 'median_distance_mm'"),
            std::string::npos);
  bad = j;
  bad["reach"] = 3;
  EXPECT_NE(error_of([&] { evaluation_from_json(bad.dump()); }).find("reach: expected an array"), std::string::npos);
}

}  // namespace
