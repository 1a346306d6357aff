// SPDX-License-Identifier: BSD-3-Clause
// `wbwam stats --input FILE.json [--quantiles 0.01,0.99] [--method order|linear]`: step-wise quantile
// stats [T, D] of N windows, computed as the WB-WAM reference computes them (`wb_stats.py`: masked
// entries left out, order statistic at int(q·(n − 1)), zero for a (t, d) without a valid entry), for
// cross-checking Python pipelines. Schema: docs/normalization.md ("The stats command").
#ifdef WBWAM_HAS_JSON  // defined by the wbwam::json target

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "wbwam/io/file.hpp"
#include "wbwam/io/json.hpp"
#include "wbwam/config.hpp"
#include "wbwam/normalize/compute_stats.hpp"

namespace {

using json = nlohmann::json;

/// The key of quantile q in the output: the reference's names (`WB_QUANTILE_SPEC`: 0.01 → "q01",
/// 0.999 → "q999", 0.00001 → "q00001"), i.e. "q" + the decimal digits of q; "q0" and "q1" for 0 and 1.
std::string quantile_key(double q) {
  if (q == 0.0) return "q0";
  if (q == 1.0) return "q1";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.12f", q);
  std::string s(buf);
  while (!s.empty() && s.back() == '0') s.pop_back();
  std::string key(1, 'q');
  key.append(s.begin() + static_cast<std::ptrdiff_t>(s.find('.') + 1), s.end());
  return key;
}

/// The extents of a nested array of depth 3, checking that it is not ragged; `key` names it in errors.
std::vector<std::size_t> shape_of(const json& v, const char* key) {
  std::vector<std::size_t> shape;
  const json* level = &v;
  for (int depth = 0; depth < 3; ++depth) {
    WBWAM_CHECK(level->is_array(), "stats input \"", key, "\": expected a [N][T][D] array, got ", level->type_name(),
                " at depth ", depth);
    WBWAM_CHECK(!level->empty(), "stats input \"", key, "\": expected a non-empty array at depth ", depth,
                " of [N][T][D], got an empty one");
    shape.push_back(level->size());
    level = &(*level)[0];
  }
  return shape;
}

/// Flattens `v` of exactly `shape` ([N][T][D], row-major). `mask`: entries may be 0/1 or booleans;
/// otherwise finite numbers only.
std::vector<double> flatten(const json& v, const std::vector<std::size_t>& shape, const char* key, bool mask) {
  std::vector<double> out;
  out.reserve(shape[0] * shape[1] * shape[2]);
  for (std::size_t n = 0; n < shape[0]; ++n) {
    const json& w = v[n];
    WBWAM_CHECK(w.is_array() && w.size() == shape[1], "stats input \"", key, "\"[", n, "]: expected an array of ",
                shape[1], " rows (T), got ", w.is_array() ? std::to_string(w.size()) + " entries" : w.type_name());
    for (std::size_t t = 0; t < shape[1]; ++t) {
      const json& r = w[t];
      WBWAM_CHECK(r.is_array() && r.size() == shape[2], "stats input \"", key, "\"[", n, "][", t,
                  "]: expected an array of ", shape[2], " numbers (D), got ",
                  r.is_array() ? std::to_string(r.size()) + " entries" : r.type_name());
      for (std::size_t d = 0; d < shape[2]; ++d) {
        const json& x = r[d];
        if (mask) {
          double m = -1;
          if (x.is_boolean()) m = x.get<bool>() ? 1.0 : 0.0;
          else if (x.is_number()) m = x.get<double>();
          WBWAM_CHECK(m == 0.0 || m == 1.0, "stats input \"", key, "\"[", n, "][", t, "][", d,
                      "]: expected 0, 1, true or false, got ", x.dump());
          out.push_back(m);
        } else {
          WBWAM_CHECK(x.is_number(), "stats input \"", key, "\"[", n, "][", t, "][", d, "]: expected a number, got ",
                      x.type_name(), " ", x.dump());
          const double value = x.get<double>();
          WBWAM_CHECK(std::isfinite(value), "stats input \"", key, "\"[", n, "][", t, "][", d,
                      "]: expected a finite number, got ", value);
          out.push_back(value);
        }
      }
    }
  }
  return out;
}

int run(const wbwam::cli::arguments& args, std::ostream& out) {
  args.allow_only({"input", "quantiles", "method"});
  const std::string path = args.get("input");
  std::vector<double> qs{0.01, 0.99};
  if (args.has("quantiles")) qs = args.get_doubles("quantiles");
  std::vector<std::string> keys;
  for (double q : qs) {
    WBWAM_CHECK(q >= 0.0 && q <= 1.0, "--quantiles: expected values in [0, 1], got ", q);
    const std::string k = quantile_key(q);
    WBWAM_CHECK(std::find(keys.begin(), keys.end(), k) == keys.end(), "--quantiles: ", q, " given twice");
    keys.push_back(k);
  }
  const std::string method_name = args.get_or("method", "order");
  WBWAM_CHECK(method_name == "order" || method_name == "linear", "--method: expected 'order' (the reference's "
              "order statistic) or 'linear' (np.quantile's interpolation), got '", method_name, "'");
  const auto method =
      method_name == "order" ? wbwam::quantile_method::order_statistic : wbwam::quantile_method::linear;

  // One input rule for every file the tool reads (io/file.hpp), strict JSON (io/json.hpp).
  const json doc = wbwam::io::parse_json_strict(wbwam::io::read_input_file(path, "stats --input"), "stats --input");
  WBWAM_CHECK(doc.is_object(), "stats input: expected a JSON object {\"windows\": ..., \"mask\": ...}, got ",
              doc.type_name());
  for (const auto& [key, value] : doc.items())
    WBWAM_CHECK(key == "windows" || key == "mask", "stats input: unknown key \"", key,
                "\"; expected \"windows\" and optionally \"mask\"");
  WBWAM_CHECK(doc.contains("windows"), "stats input: expected a key \"windows\" ([N][T][D] numbers)");
  const std::vector<std::size_t> shape = shape_of(doc["windows"], "windows");
  const std::vector<double> x = flatten(doc["windows"], shape, "windows", false);
  std::vector<double> m(x.size(), 1.0);
  if (doc.contains("mask")) {
    const std::vector<std::size_t> ms = shape_of(doc["mask"], "mask");
    WBWAM_CHECK(ms == shape, "stats input \"mask\": expected the shape of \"windows\" [", shape[0], "][", shape[1],
                "][", shape[2], "], got [", ms[0], "][", ms[1], "][", ms[2], "]");
    m = flatten(doc["mask"], shape, "mask", true);
  }

  const std::size_t N = shape[0], T = shape[1], D = shape[2];
  std::vector<json> tables(qs.size(), json::array());
  std::vector<double> values;
  for (std::size_t t = 0; t < T; ++t) {
    std::vector<json> rows(qs.size(), json::array());
    for (std::size_t d = 0; d < D; ++d) {
      values.clear();
      for (std::size_t n = 0; n < N; ++n) {
        const std::size_t k = (n * T + t) * D + d;
        if (m[k] != 0.0) values.push_back(x[k]);
      }
      std::sort(values.begin(), values.end());
      for (std::size_t i = 0; i < qs.size(); ++i)  // no valid entry: zero, as the reference stores
        rows[i].push_back(values.empty() ? 0.0 : wbwam::quantile_of(values, qs[i], method));
    }
    for (std::size_t i = 0; i < qs.size(); ++i) tables[i].push_back(std::move(rows[i]));
  }
  nlohmann::ordered_json result = nlohmann::ordered_json::object();  // keys in --quantiles order
  for (std::size_t i = 0; i < qs.size(); ++i) result[keys[i]] = std::move(tables[i]);
  out << result.dump() << "\n";
  return 0;
}

const wbwam::cli::register_command stats_command{wbwam::cli::command{
    "stats",
    "stats --input FILE.json [--quantiles 0.01,0.99] [--method order|linear]: step-wise q01/q99 [T, D] of "
    "{\"windows\": [N][T][D], \"mask\": [N][T][D]} as the reference computes them (docs/normalization.md)",
    &run}};

}  // namespace

#endif
