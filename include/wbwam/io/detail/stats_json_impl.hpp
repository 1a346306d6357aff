// SPDX-License-Identifier: BSD-3-Clause
// Implementation of the stats JSON reader/writer.
#pragma once

#include <cmath>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>

#include "wbwam/io/file.hpp"
#include "wbwam/io/json.hpp"

namespace wbwam {
namespace detail {

inline constexpr const char* stats_format_name = "wbwam.normalization_stats";
inline constexpr int stats_format_version = 1;

inline std::string json_type_name(const nlohmann::json& j) { return io::json_shown(j); }

inline nlohmann::json table_to_json(const normalization_stats::table& t, bool step_wise) {
  nlohmann::json out = nlohmann::json::array();
  if (!step_wise) {
    for (index_t d = 0; d < t.cols(); ++d) out.push_back(t(0, d));
    return out;
  }
  for (index_t r = 0; r < t.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (index_t d = 0; d < t.cols(); ++d) row.push_back(t(r, d));
    out.push_back(std::move(row));
  }
  return out;
}

inline double json_number(const nlohmann::json& j, const std::string& where) {
  WBWAM_CHECK(j.is_number(), "stats file ", where, ": expected a number, got ", json_type_name(j));
  const double v = j.get<double>();
  WBWAM_CHECK(std::isfinite(v), "stats file ", where, ": expected a finite number, got ", v);
  return v;
}

inline index_t json_extent(const nlohmann::json& j, const char* what) {
  WBWAM_CHECK(j.is_number_integer(), "stats file 'shape': expected an integer ", what, ", got ", io::json_shown(j));
  const auto v = j.get<std::int64_t>();
  WBWAM_CHECK(v > 0, "stats file 'shape': expected a positive ", what, ", got ", v);
  return static_cast<index_t>(v);
}

/// Reads a [rows][dim] (step-wise) or [dim] (per-dim) array after checking every length.
inline normalization_stats::table table_from_json(
    const nlohmann::json& j, const std::string& name, bool step_wise, index_t rows, index_t dim) {
  const std::string where = "'stats." + name + "'";
  WBWAM_CHECK(j.is_array(), "stats file ", where, ": expected an array, got ", json_type_name(j));
  if (!step_wise) {
    WBWAM_CHECK(static_cast<index_t>(j.size()) == dim, "stats file ", where, ": expected ", dim, " values (shape [",
                dim, "]), got ", j.size());
    normalization_stats::table t(1, dim);
    for (index_t d = 0; d < dim; ++d)
      t(0, d) = json_number(j[static_cast<std::size_t>(d)], where + "[" + std::to_string(d) + "]");
    return t;
  }
  WBWAM_CHECK(static_cast<index_t>(j.size()) == rows, "stats file ", where, ": expected ", rows, " rows (shape [", rows,
              ", ", dim, "]), got ", j.size());
  for (index_t r = 0; r < rows; ++r) {
    const nlohmann::json& row = j[static_cast<std::size_t>(r)];
    WBWAM_CHECK(row.is_array() && static_cast<index_t>(row.size()) == dim, "stats file ", where, " row ", r,
                ": expected an array of ", dim, " values, got ",
                row.is_array() ? std::to_string(row.size()) + " values" : std::string(json_type_name(row)));
  }
  normalization_stats::table t(rows, dim);
  for (index_t r = 0; r < rows; ++r)
    for (index_t d = 0; d < dim; ++d)
      t(r, d) = json_number(j[static_cast<std::size_t>(r)][static_cast<std::size_t>(d)],
                            where + "[" + std::to_string(r) + "][" + std::to_string(d) + "]");
  return t;
}

inline const nlohmann::json& json_member(const nlohmann::json& obj, const char* key) {
  const auto it = obj.find(key);
  WBWAM_CHECK(it != obj.end(), "stats file: expected a key '", key, "', got none");
  return *it;
}

inline normalization_stats parse_stats(const nlohmann::json& j) {
  WBWAM_CHECK(j.is_object(), "stats file: expected a JSON object at the top level, got ", json_type_name(j));
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    WBWAM_CHECK(k == "format" || k == "version" || k == "mode" || k == "layout" || k == "shape" || k == "stats",
                "stats file: expected keys format, version, mode, layout, shape, stats; got unknown key '", k, "'");
  }
  const nlohmann::json& format = json_member(j, "format");
  WBWAM_CHECK(format.is_string() && format.get<std::string>() == stats_format_name, "stats file 'format': expected \"",
              stats_format_name, "\", got ", io::json_shown(format));
  const nlohmann::json& version = json_member(j, "version");
  WBWAM_CHECK(version.is_number_integer() && version.get<std::int64_t>() == stats_format_version,
              "stats file 'version': expected ", stats_format_version, ", got ", io::json_shown(version));
  const nlohmann::json& mode = json_member(j, "mode");
  WBWAM_CHECK(mode.is_string(), "stats file 'mode': expected a string, got ", json_type_name(mode));
  const nlohmann::json& layout = json_member(j, "layout");
  WBWAM_CHECK(layout.is_string(), "stats file 'layout': expected a string, got ", json_type_name(layout));
  const nlohmann::json& shape = json_member(j, "shape");
  WBWAM_CHECK(shape.is_array() && (shape.size() == 1 || shape.size() == 2),
              "stats file 'shape': expected [D] or [T, D], got ", io::json_shown(shape));

  normalization_stats s;
  s.mode = parse_norm_mode(mode.get<std::string>());
  s.layout = layout.get<std::string>();
  const bool step_wise = shape.size() == 2;
  s.horizon = step_wise ? json_extent(shape[0], "horizon T") : 0;
  s.dim = json_extent(shape[step_wise ? 1 : 0], "width D");

  const nlohmann::json& stats = json_member(j, "stats");
  WBWAM_CHECK(stats.is_object(), "stats file 'stats': expected an object, got ", json_type_name(stats));
  for (auto it = stats.begin(); it != stats.end(); ++it) {
    const std::string& k = it.key();
    normalization_stats::table* target = nullptr;
    for_each_table(s, [&](const char* name, normalization_stats::table& t, bool) {
      if (k == name) target = &t;
    });
    WBWAM_CHECK(target != nullptr,
                "stats file 'stats': expected keys among min, max, mean, std, q01, q99, q001, q999, q0001, q9999, "
                "q00001, q99999; got unknown key '",
                k, "'");
    *target = table_from_json(it.value(), k, step_wise, s.rows(), s.dim);
  }
  for_each_table(s, [&](const char* name, const normalization_stats::table& t, bool required) {
    WBWAM_CHECK(!required || t.size() != 0, "stats file: mode '", to_string(s.mode), "' needs 'stats.", name,
                "', got none");
  });
  validate(s);
  return s;
}

}  // namespace detail

inline void check_expectation(const normalization_stats& s, const stats_expectation& e) {
  if (e.mode)
    WBWAM_CHECK(s.mode == *e.mode, "stats: expected mode '", to_string(*e.mode), "', got '", to_string(s.mode), "'");
  if (e.dim) WBWAM_CHECK(s.dim == *e.dim, "stats: expected width ", *e.dim, ", got ", s.dim);
  if (e.step_wise)
    WBWAM_CHECK(s.step_wise() == *e.step_wise, "stats: expected ", *e.step_wise ? "step-wise [T, D]" : "per-dim [D]",
                " stats, got ", s.step_wise() ? "step-wise [T, D]" : "per-dim [D]", " stats");
  if (e.horizon)
    WBWAM_CHECK(!s.step_wise() || s.horizon >= *e.horizon, "stats: expected a step-wise horizon of at least ",
                *e.horizon, ", got ", s.horizon);
  if (e.layout) WBWAM_CHECK(s.layout == *e.layout, "stats: expected layout '", *e.layout, "', got '", s.layout, "'");
}

inline std::string stats_to_json(const normalization_stats& s, int indent) {
  validate(s);
  nlohmann::json j;
  j["format"] = detail::stats_format_name;
  j["version"] = detail::stats_format_version;
  j["mode"] = std::string(to_string(s.mode));
  j["layout"] = s.layout;
  j["shape"] = s.step_wise() ? nlohmann::json::array({s.horizon, s.dim}) : nlohmann::json::array({s.dim});
  nlohmann::json st = nlohmann::json::object();
  for_each_table(s, [&](const char* name, const normalization_stats::table& t, bool) {
    if (t.size() != 0) st[name] = detail::table_to_json(t, s.step_wise());
  });
  j["stats"] = std::move(st);
  return j.dump(indent);
}

inline normalization_stats stats_from_json(std::string_view text, const stats_expectation& expect) {
  const nlohmann::json j = io::parse_json_strict(text, "stats file");
  normalization_stats s;
  try {
    s = detail::parse_stats(j);
  } catch (const nlohmann::json::exception& e) {  // defensive: no nlohmann error escapes as another type
    detail::raise(detail::concat("stats file: unexpected content: ", e.what()));
  }
  check_expectation(s, expect);
  return s;
}

inline void save_stats_json(const std::string& path, const normalization_stats& s) {
  io::write_file_atomically(path, stats_to_json(s) + "\n", "save_stats_json");
}

inline normalization_stats load_stats_json(const std::string& path, const stats_expectation& expect) {
  const std::string text = io::read_input_file(path, "load_stats_json");
  try {
    return stats_from_json(text, expect);
  } catch (const error& e) {
    detail::raise(detail::concat("load_stats_json '", path, "': ", std::string_view(e.what()).substr(7)));  // drop "wbwam: "
  }
}

}  // namespace wbwam
