// SPDX-License-Identifier: BSD-3-Clause
// `wbwam bridge` end to end: run the binary on a generated chunk, parse its JSON, compare with the
// hand-computed bridge values, and check that bad input fails naming the key.
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "wbwam/layout/joint_order.hpp"

namespace {

using json = nlohmann::json;

struct result {
  int status;
  std::string output;
};

result run_on(const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("wbwam_bridge_cli_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
                     ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".json");
  {
    std::ofstream f(path);
    f << text;
  }
  const std::string cmd = std::string(WBWAM_CLI_PATH) + " bridge --input " + path.string() + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  EXPECT_NE(pipe, nullptr);
  std::string out;
  std::array<char, 65536> buf{};
  while (pipe && std::fgets(buf.data(), int(buf.size()), pipe)) out += buf.data();
  const int status = pipe ? pclose(pipe) : -1;
  std::filesystem::remove(path);
  return {status, out};
}

json input() {
  json chunk = json::array();
  for (int t = 0; t < 32; ++t) {
    json row = json::array();
    for (int d = 0; d < 96; ++d) {
      double v = 0;
      if (d == 0) v = 0.01 * t * t;  // IsaacLab joint 0 (left_hip_pitch)
      if (d == 31) v = t;            // yaw rate
      if (d == 29) v = 0.1;          // roll
      row.push_back(v);
    }
    chunk.push_back(row);
  }
  json q = json::array();
  for (double v : wbwam::g1::default_pose_sdk) q.push_back(v);
  return {{"chunk", chunk}, {"q_live", q}};
}

TEST(BridgeCli, RowsAndWindowsMatchTheHandComputedBridge) {
  json in = input();
  in["q_live"][0] = -0.312 - 0.05;  // SDK 0 = left_hip_pitch: dq[0] = 0.05/0.05 = 1 against q_live
  const result r = run_on(in.dump());
  ASSERT_EQ(r.status, 0) << r.output;
  const json j = json::parse(r.output);
  EXPECT_EQ(j.at("first_velocity_reference"), "q_live");
  EXPECT_EQ(j.at("joint_names").at(1), "right_hip_pitch_joint");
  ASSERT_EQ(j.at("rows").size(), 32u);
  EXPECT_NEAR(j["rows"][0]["dq"][0].get<double>(), 1.0, 1e-12);
  for (int t = 1; t < 32; ++t) {
    EXPECT_NEAR(j["rows"][t]["q"][0].get<double>(), -0.312 + 0.01 * t * t, 1e-12);
    EXPECT_NEAR(j["rows"][t]["dq"][0].get<double>(), 0.2 * (2 * t - 1), 1e-9);
    EXPECT_NEAR(j["rows"][t]["yaw"].get<double>(), 0.025 * t * t, 1e-12);
  }
  // R of row 0 = Rx(0.1).
  EXPECT_NEAR(j["rows"][0]["R"][1][1].get<double>(), std::cos(0.1), 1e-15);
  EXPECT_NEAR(j["rows"][0]["R"][2][1].get<double>(), std::sin(0.1), 1e-15);
  ASSERT_EQ(j.at("windows").size(), 20u);
  const json& w19 = j["windows"][19];
  EXPECT_EQ(w19["index"], json({19, 21, 23, 25, 27, 29, 31, 31, 31, 31}));
  EXPECT_EQ(w19["padded"][7], true);
  EXPECT_EQ(w19["dq"][9][0].get<double>(), 0.0);
  EXPECT_NEAR(w19["dq"][6][0].get<double>(), 0.2 * 61, 1e-9);

  in["previous_command"] = in["q_live"];
  in["previous_command"][0] = -0.312;  // dq[0] = 0 against the previous command
  const result r2 = run_on(in.dump());
  ASSERT_EQ(r2.status, 0) << r2.output;
  const json j2 = json::parse(r2.output);
  EXPECT_EQ(j2.at("first_velocity_reference"), "previous_command");
  EXPECT_NEAR(j2["rows"][0]["dq"][0].get<double>(), 0.0, 1e-12);
}

TEST(BridgeCli, StrictInputNamesTheKey) {
  json in = input();
  in["extra"] = 1;
  result r = run_on(in.dump());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("unknown key \"extra\""), std::string::npos) << r.output;

  in = input();
  in["q_live"].erase(0);
  r = run_on(in.dump());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("\"q_live\""), std::string::npos) << r.output;

  in = input();
  in["chunk"][3].erase(5);
  r = run_on(in.dump());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("chunk[3]"), std::string::npos) << r.output;

  in = input();
  in["previous_command"] = json::array({1, 2});
  r = run_on(in.dump());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("\"previous_command\""), std::string::npos) << r.output;

  // A number out of the double range (1e999, an infinity) is rejected by the parser.
  std::string text = input().dump();
  text.replace(text.find("[[0.0"), 5, "[[1e999");
  r = run_on(text);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("1e999"), std::string::npos) << r.output;
  // A string where a number belongs names its position.
  in = input();
  in["chunk"][2][7] = "x";
  r = run_on(in.dump());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("chunk[2][7]"), std::string::npos) << r.output;

  in = input();
  in.erase("q_live");
  r = run_on(in.dump());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("missing key \"q_live\""), std::string::npos) << r.output;

  r = run_on("{not json");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("not valid JSON"), std::string::npos) << r.output;
}

}  // namespace
