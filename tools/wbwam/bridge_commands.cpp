// SPDX-License-Identifier: BSD-3-Clause
// `wbwam bridge --input FILE.json`: one chunk through the WB-WAM motion bridge (deploy/motion_bridge.hpp),
// printed as JSON to cross-check a Python bridge (schema: docs/deploy.md).
#ifdef WBWAM_HAS_JSON  // defined by the wbwam::json target

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "wbwam/config.hpp"
#include "wbwam/deploy/motion_bridge.hpp"

namespace {

using json = nlohmann::json;
using namespace wbwam::deploy;

double finite_number(const json& v, const std::string& where) {
  WBWAM_CHECK(v.is_number(), "bridge input \"", where, "\": expected a number, got ", v.type_name());
  const double x = v.get<double>();
  WBWAM_CHECK(std::isfinite(x), "bridge input \"", where, "\": expected a finite number, got ", x);
  return x;
}

std::vector<double> vector_of(const json& doc, const char* key, std::size_t n) {
  const json& v = doc.at(key);
  WBWAM_CHECK(v.is_array() && v.size() == n, "bridge input \"", key, "\": expected an array of ", n, " numbers, got ",
              v.is_array() ? std::to_string(v.size()) + " entries" : std::string(v.type_name()));
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = finite_number(v[i], std::string(key) + "[" + std::to_string(i) + "]");
  return out;
}

json matrix3(const mat3<double>& R) {
  json j = json::array();
  for (int r = 0; r < 3; ++r) j.push_back({R(r, 0), R(r, 1), R(r, 2)});
  return j;
}

template <class Row>
json row_of(const Row& row) {
  json j = json::array();
  for (Eigen::Index i = 0; i < row.size(); ++i) j.push_back(row(i));
  return j;
}

int run_bridge(const wbwam::cli::arguments& args, std::ostream& out) {
  args.allow_only({"input"});
  const std::string path = args.get("input");
  std::ifstream file(path);
  WBWAM_CHECK(file.good(), "bridge: cannot open --input '", path, "'");
  json doc;
  try {
    doc = json::parse(file);
  } catch (const json::exception& e) {  // parse errors and number overflow (1e999)
    wbwam::detail::raise(wbwam::detail::concat("bridge: --input '", path, "' is not valid JSON: ", e.what()));
  }
  WBWAM_CHECK(doc.is_object(), "bridge input: expected a JSON object, got ", doc.type_name());
  for (const auto& [key, value] : doc.items())
    WBWAM_CHECK(key == "chunk" || key == "q_live" || key == "previous_command", "bridge input: unknown key \"", key,
                "\"; expected \"chunk\", \"q_live\" and optionally \"previous_command\"");
  WBWAM_CHECK(doc.contains("chunk"), "bridge input: missing key \"chunk\" ([32][96] un-normalized layout rows)");
  WBWAM_CHECK(doc.contains("q_live"), "bridge input: missing key \"q_live\" ([29] joint positions, SDK order)");

  const json& c = doc.at("chunk");
  WBWAM_CHECK(c.is_array() && c.size() == std::size_t(chunk_horizon), "bridge input \"chunk\": expected ", chunk_horizon,
              " rows, got ", c.is_array() ? std::to_string(c.size()) : std::string(c.type_name()));
  Eigen::Matrix<double, chunk_horizon, 96, Eigen::RowMajor> chunk;
  for (int t = 0; t < chunk_horizon; ++t) {
    const json& row = c[std::size_t(t)];
    WBWAM_CHECK(row.is_array() && row.size() == 96, "bridge input \"chunk[", t, "]\": expected 96 numbers, got ",
                row.is_array() ? std::to_string(row.size()) : std::string(row.type_name()));
    for (int d = 0; d < 96; ++d)
      chunk(t, d) = finite_number(row[std::size_t(d)], "chunk[" + std::to_string(t) + "][" + std::to_string(d) + "]");
  }
  const std::vector<double> q_live = vector_of(doc, "q_live", wbwam::g1::body_dof);
  const bool have_previous = doc.contains("previous_command");
  const std::vector<double> q_before =
      have_previous ? vector_of(doc, "previous_command", wbwam::g1::body_dof) : q_live;

  motion_chunk<double> m;
  chunk_to_motion(chunk, Eigen::Map<const Eigen::Matrix<double, 29, 1>>(q_before.data()), m);

  json result;
  result["dt"] = bridge_dt;
  result["horizon"] = chunk_horizon;
  result["executed_rows"] = executed_rows;
  result["window_frames"] = window_frames;
  result["window_stride"] = window_stride;
  result["first_velocity_reference"] = have_previous ? "previous_command" : "q_live";
  json names = json::array();
  for (auto n : wbwam::g1::isaaclab_joint_names) names.push_back(std::string(n));
  result["joint_names"] = names;
  json rows = json::array();
  for (int t = 0; t < chunk_horizon; ++t) {
    rows.push_back({{"q", row_of(m.q.row(t))},
                    {"dq", row_of(m.dq.row(t))},
                    {"roll", m.roll(t)},
                    {"pitch", m.pitch(t)},
                    {"yaw_rate", m.yaw_rate(t)},
                    {"yaw", m.yaw(t)},
                    {"R", matrix3(m.R[std::size_t(t)])}});
  }
  result["rows"] = rows;
  json windows = json::array();
  motion_window<double> w;
  for (int k = 0; k < executed_rows; ++k) {
    motion_window_of(m, k, w);
    json q = json::array(), dq = json::array(), R = json::array(), index = json::array(), padded = json::array();
    for (int j = 0; j < window_frames; ++j) {
      q.push_back(row_of(w.q.row(j)));
      dq.push_back(row_of(w.dq.row(j)));
      R.push_back(matrix3(w.R[std::size_t(j)]));
      index.push_back(w.index[std::size_t(j)]);
      padded.push_back(bool(w.padded[std::size_t(j)]));
    }
    windows.push_back({{"row", k}, {"index", index}, {"padded", padded}, {"q", q}, {"dq", dq}, {"R", R}});
  }
  result["windows"] = windows;
  out << std::setprecision(17) << result.dump() << "\n";
  return 0;
}

const wbwam::cli::register_command reg_bridge{
    {"bridge", "bridge --input FILE.json        chunk [32][96] + q_live [29] (+ previous_command) -> motion rows and windows",
     &run_bridge}};

}  // namespace

#endif  // WBWAM_HAS_JSON
