// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "wbwam/config.hpp"
#include "wbwam/io/file.hpp"

namespace wbwam::eval {

namespace detail {
using json = nlohmann::json;
using ::wbwam::detail::concat;
using ::wbwam::detail::raise;

inline void check_keys(const json& j, std::string_view where, std::initializer_list<std::string_view> keys) {
  WBWAM_CHECK(j.is_object(), "evaluation json: ", where, ": expected an object, got ", j.type_name());
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (std::string_view k : keys) known = known || it.key() == k;
    WBWAM_CHECK(known, "evaluation json: ", where, ": unknown key '", it.key(), "'");
  }
  for (std::string_view k : keys)
    WBWAM_CHECK(j.contains(std::string(k)), "evaluation json: ", where, ": missing key '", k, "'");
}

inline double number(const json& j, std::string_view where, std::string_view key, double lo, double hi) {
  const json& v = j.at(std::string(key));
  WBWAM_CHECK(v.is_number(), "evaluation json: ", where, ".", key, ": expected a number, got ", v.type_name());
  const double x = v.get<double>();
  WBWAM_CHECK(std::isfinite(x) && x >= lo && x <= hi, "evaluation json: ", where, ".", key, ": expected a number in [",
              lo, ", ", hi, "], got ", x);
  return x;
}

inline long long integer(const json& j, std::string_view where, std::string_view key, long long lo) {
  const json& v = j.at(std::string(key));
  WBWAM_CHECK(v.is_number_integer(), "evaluation json: ", where, ".", key, ": expected an integer, got ",
              v.type_name());
  const long long x = v.get<long long>();
  WBWAM_CHECK(x >= lo, "evaluation json: ", where, ".", key, ": expected an integer >= ", lo, ", got ", x);
  return x;
}

inline std::string text(const json& j, std::string_view where, std::string_view key) {
  const json& v = j.at(std::string(key));
  WBWAM_CHECK(v.is_string(), "evaluation json: ", where, ".", key, ": expected a string, got ", v.type_name());
  return v.get<std::string>();
}

inline std::vector<double> numbers(const json& j, std::string_view where, std::string_view key, std::size_t n) {
  const json& v = j.at(std::string(key));
  WBWAM_CHECK(v.is_array() && v.size() == n, "evaluation json: ", where, ".", key, ": expected an array of ", n,
              " numbers (one per executed step)");
  std::vector<double> out;
  for (std::size_t i = 0; i < n; ++i) {
    WBWAM_CHECK(v[i].is_number() && std::isfinite(v[i].get<double>()) && v[i].get<double>() >= 0, "evaluation json: ",
                where, ".", key, "[", i, "]: expected a finite number >= 0");
    out.push_back(v[i].get<double>());
  }
  return out;
}

inline void finite(double x, std::string_view entry, std::string_view key) {
  WBWAM_CHECK(std::isfinite(x), "evaluation_to_json: entry '", entry, "': ", key, " is not finite (", x, ")");
}
}  // namespace detail

namespace detail {

inline json reach_to_json(const std::vector<reach_metrics>& reach) {
  json out = json::array();
  for (const reach_metrics& r : reach) {
    for (auto [key, x] : {std::pair<const char*, double>{"threshold_mm", r.threshold_mm},
                          {"mean_distance_mm", r.mean_distance_mm},
                          {"median_distance_mm", r.median_distance_mm},
                          {"max_distance_mm", r.max_distance_mm},
                          {"success_rate", r.success_rate}})
      finite(x, r.mode, key);
    out.push_back({{"mode", r.mode},
                   {"task", r.task},
                   {"windows", r.windows},
                   {"threshold_mm", r.threshold_mm},
                   {"mean_distance_mm", r.mean_distance_mm},
                   {"median_distance_mm", r.median_distance_mm},
                   {"max_distance_mm", r.max_distance_mm},
                   {"success_rate", r.success_rate},
                   {"successes", r.successes}});
  }
  return out;
}

inline std::vector<reach_metrics> reach_from_json(const json& j) {
  WBWAM_CHECK(j.is_array(), "evaluation json: reach: expected an array, got ", j.type_name());
  std::vector<reach_metrics> out;
  constexpr double big = 1e300;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string where = concat("reach[", i, "]");
    const json& e = j[i];
    check_keys(e, where,
               {"mode", "task", "windows", "threshold_mm", "mean_distance_mm", "median_distance_mm", "max_distance_mm",
                "success_rate", "successes"});
    reach_metrics r;
    r.mode = text(e, where, "mode");
    r.task = text(e, where, "task");
    r.windows = index_t(integer(e, where, "windows", 1));
    r.threshold_mm = number(e, where, "threshold_mm", 1e-300, big);
    r.mean_distance_mm = number(e, where, "mean_distance_mm", 0, big);
    r.median_distance_mm = number(e, where, "median_distance_mm", 0, big);
    r.max_distance_mm = number(e, where, "max_distance_mm", 0, big);
    r.success_rate = number(e, where, "success_rate", 0, 1);
    r.successes = index_t(integer(e, where, "successes", 0));
    WBWAM_CHECK(r.successes <= r.windows, "evaluation json: ", where, ".successes (", r.successes,
                ") exceeds windows (", r.windows, ")");
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace detail

inline std::string evaluation_to_json(const evaluation_table& table, int indent) {
  using detail::json;
  json protocol = {{"horizon", table.options.horizon},
                   {"executed_steps", table.options.executed_steps},
                   {"success_threshold_mm", table.options.success_threshold_mm},
                   {"samples", table.options.samples},
                   {"seed", table.options.seed},
                   {"links", json::array()}};
  for (std::string_view l : scored_links) protocol["links"].push_back(std::string(l));
  json entries = json::array();
  for (const policy_metrics& e : table.entries) {
    for (auto [key, x] : {std::pair<const char*, double>{"joint_rmse_rad", e.joint_rmse_rad},
                          {"first_step_joint_rmse_rad", e.first_step_joint_rmse_rad},
                          {"fk_link_error_mm", e.link_error_mm},
                          {"fk_link_rms_error_mm", e.link_rms_error_mm},
                          {"fk_max_link_error_mm", e.max_link_error_mm},
                          {"success_rate", e.success_rate}})
      detail::finite(x, e.name, key);
    WBWAM_CHECK(e.step_joint_rmse_rad.size() == std::size_t(e.executed_steps) &&
                    e.step_link_error_mm.size() == std::size_t(e.executed_steps),
                "evaluation_to_json: entry '", e.name, "': expected per-step tables of ", e.executed_steps,
                " steps, got ", e.step_joint_rmse_rad.size(), " and ", e.step_link_error_mm.size());
    for (std::size_t j = 0; j < e.step_joint_rmse_rad.size(); ++j) {
      detail::finite(e.step_joint_rmse_rad[j], e.name, "step_joint_rmse_rad");
      detail::finite(e.step_link_error_mm[j], e.name, "step_fk_link_error_mm");
    }
    entries.push_back({{"name", e.name},
                       {"kind", e.kind},
                       {"sampling", e.sampling},
                       {"windows", e.windows},
                       {"executed_steps", e.executed_steps},
                       {"joint_rmse_rad", e.joint_rmse_rad},
                       {"first_step_joint_rmse_rad", e.first_step_joint_rmse_rad},
                       {"fk_link_error_mm", e.link_error_mm},
                       {"fk_link_rms_error_mm", e.link_rms_error_mm},
                       {"fk_max_link_error_mm", e.max_link_error_mm},
                       {"success_rate", e.success_rate},
                       {"successes", e.successes},
                       {"step_joint_rmse_rad", e.step_joint_rmse_rad},
                       {"step_fk_link_error_mm", e.step_link_error_mm}});
  }
  json root = {{"format", "wbwam.evaluation"}, {"version", 1},          {"split", table.split},
               {"fk_model", table.fk_model},   {"protocol", protocol}, {"entries", entries}};
  if (!table.reach.empty()) root["reach"] = detail::reach_to_json(table.reach);  // optional, additive
  return root.dump(indent);
}

inline evaluation_table evaluation_from_json(std::string_view text) {
  using detail::json;
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    detail::raise(detail::concat("evaluation json: malformed JSON: ", e.what()));
  }
  evaluation_table t;
  if (root.is_object() && root.contains("reach")) {  // the optional vision section
    t.reach = detail::reach_from_json(root.at("reach"));
    root.erase("reach");
  }
  detail::check_keys(root, "top level", {"format", "version", "split", "fk_model", "protocol", "entries"});
  WBWAM_CHECK(detail::text(root, "top level", "format") == "wbwam.evaluation",
              "evaluation json: expected format 'wbwam.evaluation', got '", root.at("format").get<std::string>(), "'");
  const long long version = detail::integer(root, "top level", "version", 1);
  WBWAM_CHECK(version == 1, "evaluation json: expected version 1, got ", version);
  t.split = detail::text(root, "top level", "split");
  t.fk_model = detail::text(root, "top level", "fk_model");
  const json& p = root.at("protocol");
  detail::check_keys(p, "protocol", {"horizon", "executed_steps", "success_threshold_mm", "samples", "seed", "links"});
  t.options.horizon = index_t(detail::integer(p, "protocol", "horizon", 1));
  t.options.executed_steps = index_t(detail::integer(p, "protocol", "executed_steps", 1));
  WBWAM_CHECK(t.options.executed_steps <= t.options.horizon, "evaluation json: protocol.executed_steps (",
              t.options.executed_steps, ") exceeds protocol.horizon (", t.options.horizon, ")");
  t.options.success_threshold_mm = detail::number(p, "protocol", "success_threshold_mm", 1e-300, 1e300);
  t.options.samples = int(detail::integer(p, "protocol", "samples", 1));
  WBWAM_CHECK(p.at("seed").is_number_unsigned(), "evaluation json: protocol.seed: expected an unsigned integer");
  t.options.seed = p.at("seed").get<std::uint64_t>();
  const json& links = p.at("links");
  WBWAM_CHECK(links.is_array() && links.size() == scored_links.size(), "evaluation json: protocol.links: expected ",
              scored_links.size(), " link names");
  for (std::size_t l = 0; l < scored_links.size(); ++l)
    WBWAM_CHECK(links[l].is_string() && links[l].get<std::string>() == scored_links[l],
                "evaluation json: protocol.links[", l, "]: expected '", scored_links[l], "'");
  const json& entries = root.at("entries");
  WBWAM_CHECK(entries.is_array(), "evaluation json: entries: expected an array, got ", entries.type_name());
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const std::string where = detail::concat("entries[", i, "]");
    const json& e = entries[i];
    detail::check_keys(e, where,
                       {"name", "kind", "sampling", "windows", "executed_steps", "joint_rmse_rad",
                        "first_step_joint_rmse_rad", "fk_link_error_mm", "fk_link_rms_error_mm",
                        "fk_max_link_error_mm", "success_rate", "successes", "step_joint_rmse_rad",
                        "step_fk_link_error_mm"});
    policy_metrics m;
    m.name = detail::text(e, where, "name");
    m.kind = detail::text(e, where, "kind");
    WBWAM_CHECK(m.kind == "policy" || m.kind == "baseline", "evaluation json: ", where,
                ".kind: expected 'policy' or 'baseline', got '", m.kind, "'");
    m.sampling = detail::text(e, where, "sampling");
    m.windows = index_t(detail::integer(e, where, "windows", 1));
    m.executed_steps = index_t(detail::integer(e, where, "executed_steps", 1));
    constexpr double big = 1e300;
    m.joint_rmse_rad = detail::number(e, where, "joint_rmse_rad", 0, big);
    m.first_step_joint_rmse_rad = detail::number(e, where, "first_step_joint_rmse_rad", 0, big);
    m.link_error_mm = detail::number(e, where, "fk_link_error_mm", 0, big);
    m.link_rms_error_mm = detail::number(e, where, "fk_link_rms_error_mm", 0, big);
    m.max_link_error_mm = detail::number(e, where, "fk_max_link_error_mm", 0, big);
    m.success_rate = detail::number(e, where, "success_rate", 0, 1);
    m.successes = index_t(detail::integer(e, where, "successes", 0));
    m.step_joint_rmse_rad = detail::numbers(e, where, "step_joint_rmse_rad", std::size_t(m.executed_steps));
    m.step_link_error_mm = detail::numbers(e, where, "step_fk_link_error_mm", std::size_t(m.executed_steps));
    WBWAM_CHECK(m.successes <= m.windows, "evaluation json: ", where, ".successes (", m.successes,
                ") exceeds windows (", m.windows, ")");
    t.entries.push_back(std::move(m));
  }
  return t;
}

inline void write_evaluation_json(const std::string& path, const evaluation_table& table) {
  io::write_file_atomically(path, evaluation_to_json(table) + "\n");
}

inline evaluation_table read_evaluation_json(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  WBWAM_CHECK(f.good(), "read_evaluation_json: expected a readable file, could not open '", path, "'");
  std::ostringstream buf;
  buf << f.rdbuf();
  try {
    return evaluation_from_json(buf.str());
  } catch (const error& e) {
    detail::raise(detail::concat("read_evaluation_json '", path, "': ", e.what()));
  }
}

}  // namespace wbwam::eval
