// SPDX-License-Identifier: BSD-3-Clause
// `wbwam stats --input FILE.json`: the CLI's step-wise quantiles on a stored [7, 3, 4] window set with
// a mask (0/1 and booleans, one (t, d) never valid) against values computed with numpy 1.24 the way
// the reference's `wb_stats.py` `_masked_stats_2d` does (np.partition(v, k)[k], k = int(q·(n − 1)),
// zero where no entry is valid), and its refusals of malformed input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace {

using json = nlohmann::json;
using grid = std::vector<std::vector<double>>;

struct run_result {
  int rc;
  std::string out, err;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Per-process scratch names: ctest runs each test case as its own process, in parallel.
std::string scratch(const std::string& name) {
  return testing::TempDir() + "wbwam_stats_cli_" + std::to_string(::getpid()) + "_" + name;
}

run_result run_cli(const std::string& args) {
  const std::string out = scratch("out.txt"), err = scratch("err.txt");
  const std::string cmd = std::string(WBWAM_CLI) + " stats " + args + " > " + out + " 2> " + err;
  const int rc = std::system(cmd.c_str());
  return {rc, slurp(out), slurp(err)};
}

grid as_grid(const json& j) { return j.get<grid>(); }

// numpy (the reference's estimator) on tests/normalize/data/stats_windows.json; the pooled values per
// (t, d) are listed in the file's comment below for a hand check, e.g. (t 0, d 0): sorted valid values
// [-0.75, 0.5, 1.5, 1.75, 2.75], q99 at k = int(0.99·4) = 3 → 1.75 (np.quantile would give 2.71).
//   (0,1) [-0.25, 0.75, 1.0, 2.0, 4.25, 4.5]  (0,2) [0.25, 1.25, 1.5, 3.5, 3.75, 4.75]
//   (0,3) [3.0, 4.0, 4.25, 5.25, 6.25, 6.5]   (1,0) [-1.5, -1.25, -0.25, 0.75, 1.0, 2.0]
//   (1,1) [-1.0, 0.25, 1.25, 1.5, 3.5, 3.75]  (1,2) [0.5, 0.75, 3.0, 4.0, 4.25, 5.25]   (1,3) []
//   (2,0) [-2.0, -1.0, 0.25, 1.25, 1.5, 3.5]  (2,1) [-0.5, 0.5, 0.75, 3.0, 4.0, 4.25]
//   (2,2) [0.0, 2.25, 3.25, 3.5, 4.5]         (2,3) [1.5, 2.75, 3.75, 4.0, 5.0]
const grid q01 = {{-0.75, -0.25, 0.25, 3.0}, {-1.5, -1.0, 0.5, 0.0}, {-2.0, -0.5, 0.0, 1.5}};
const grid q99 = {{1.75, 4.25, 3.75, 6.25}, {1.0, 3.5, 4.25, 0.0}, {1.5, 4.0, 3.5, 4.0}};
const grid q50 = {{1.5, 1.0, 1.5, 4.25}, {-0.25, 1.25, 3.0, 0.0}, {0.25, 0.75, 3.25, 3.75}};

TEST(StatsCli, ReferenceOrderStatisticsOfAStoredWindowSet) {
  const run_result r = run_cli(std::string("--input ") + STATS_WINDOWS_JSON);
  ASSERT_EQ(r.rc, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_EQ(j.size(), 2u) << r.out;
  EXPECT_EQ(as_grid(j.at("q01")), q01);
  EXPECT_EQ(as_grid(j.at("q99")), q99);

  // Other quantiles by name (the reference's keys: 0.001 → q001, 0.999 → q999), in the order given.
  const run_result o = run_cli(std::string("--input ") + STATS_WINDOWS_JSON + " --quantiles 0.5,0.001,0.999");
  ASSERT_EQ(o.rc, 0) << o.err;
  EXPECT_LT(o.out.find("\"q5\""), o.out.find("\"q001\""));
  const json k = json::parse(o.out);
  EXPECT_EQ(as_grid(k.at("q5")), q50);
  EXPECT_EQ(as_grid(k.at("q001")), q01);  // n ≤ 6 valid entries: int(0.001·(n − 1)) = 0 like q01
  EXPECT_EQ(as_grid(k.at("q999")), q99);

  // np.quantile's interpolation on request: (0, 0) h = 3.96 → 1.75 + 0.96·(2.75 − 1.75) = 2.71.
  const run_result l = run_cli(std::string("--input ") + STATS_WINDOWS_JSON + " --method linear");
  ASSERT_EQ(l.rc, 0) << l.err;
  EXPECT_NEAR(json::parse(l.out).at("q99")[0][0].get<double>(), 2.71, 1e-12);
  EXPECT_EQ(json::parse(l.out).at("q99")[1][3].get<double>(), 0.0);  // still zero where nothing is valid
}

TEST(StatsCli, RefusesMalformedInputNamingTheKey) {
  auto expect_refused = [](const std::string& doc, const std::string& needle, const std::string& extra = "") {
    const std::string path = scratch("bad.json");
    std::ofstream(path) << doc;
    const run_result r = run_cli("--input " + path + extra);
    EXPECT_NE(r.rc, 0) << doc;
    EXPECT_NE(r.err.find(needle), std::string::npos) << doc << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  };
  expect_refused(R"({"windows": [[[1, 2]]], "extra": 1})", "unknown key \"extra\"");
  expect_refused(R"({"windows": [[[1, 2]]], "windows": [[[3, 4]]]})", "duplicate key 'windows'");
  expect_refused(R"({"mask": [[[1]]]})", "\"windows\"");
  expect_refused(R"({"windows": [[[1, 2]], [[1]]]})", "\"windows\"[1][0]: expected an array of 2 numbers");
  expect_refused(R"({"windows": [[[1, 2], [3, 4]], [[1, 2]]]})", "\"windows\"[1]: expected an array of 2 rows");
  expect_refused(R"({"windows": [[[1, "x"]]]})", "\"windows\"[0][0][1]: expected a number, got string");
  expect_refused(R"({"windows": [[[1, true]]]})", "\"windows\"[0][0][1]: expected a number, got boolean");
  expect_refused(R"({"windows": [[[1, NaN]]]})", "malformed JSON");
  expect_refused(R"({"windows": [[[1, 1e999]]]})", "malformed JSON");
  expect_refused(R"({"windows": []})", "non-empty array at depth 0");
  expect_refused(R"({"windows": [[[1, 2]]], "mask": [[[1]]]})", "\"mask\": expected the shape of \"windows\" [1][1][2]");
  expect_refused(R"({"windows": [[[1, 2]]], "mask": [[[1, 2]]]})", "\"mask\"[0][0][1]: expected 0, 1, true or false");
  expect_refused(R"({"windows": [[[1, 2]]], "mask": [[[1, null]]]})", "\"mask\"[0][0][1]");
  expect_refused(R"([1, 2])", "expected a JSON object");
  expect_refused(R"({"windows": [[[1, 2]]]})", "--quantiles: expected values in [0, 1]", " --quantiles 0.5,1.5");
  expect_refused(R"({"windows": [[[1, 2]]]})", "given twice", " --quantiles 0.01,0.01");
  expect_refused(R"({"windows": [[[1, 2]]]})", "--method", " --method nearest");
  expect_refused(R"({"windows": [[[1, 2]]]})", "unknown option --quantile", " --quantile 0.5");
  const run_result missing = run_cli("--input /nonexistent/wbwam_stats.json");
  EXPECT_NE(missing.rc, 0);
  EXPECT_NE(missing.err.find("cannot open '/nonexistent/wbwam_stats.json'"), std::string::npos) << missing.err;
  const run_result directory = run_cli("--input /tmp");
  EXPECT_NE(directory.rc, 0);
  EXPECT_NE(directory.err.find("expected a regular file, got a directory"), std::string::npos) << directory.err;
}

}  // namespace
