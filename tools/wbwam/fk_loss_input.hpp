// SPDX-License-Identifier: BSD-3-Clause
// The input of `wbwam fk-loss` (schema: docs/fk_loss.md), parsed strictly: shared by the command
// and by the fuzz target fuzz/fk_loss_input. Every error is a wbwam::error naming the key:
// duplicate keys (io::parse_json_strict), unknown keys at the top level, in "stats" and in
// "parameters", booleans where numbers belong (only the two masks take booleans), non-finite
// numbers, sigma outside [0, 1], a negative or non-finite timestep weight, stats wider than
// v_hat's D, a non-string "stats.mode". Values in messages are bounded (io::json_shown).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "wbwam/config.hpp"
#include "wbwam/io/json.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/normalize.hpp"

namespace wbwam::cli {

/// One parsed fk-loss batch: the tensors flattened row-major, and what the loss model needs.
struct fk_loss_input {
  std::size_t B = 0, T = 0, D = 0;
  std::vector<double> v_hat, y_sigma, sigma, target, timestep_weight, joint_zero;  // joint_zero may be empty
  std::vector<std::uint8_t> action_dim_is_pad, action_is_pad;
  normalization_stats stats;
  fk_loss_parameters parameters;
};

namespace fk_loss_detail {

using json = nlohmann::json;

inline const json& member(const json& j, const char* key) {
  WBWAM_CHECK(j.is_object() && j.contains(key), "fk-loss input: expected a field \"", key, "\"");
  return j.at(key);
}

inline double number(const json& v, const std::string& where) {
  WBWAM_CHECK(v.is_number(), "fk-loss input ", where, ": expected a number, got ", io::json_shown(v));
  const double x = v.get<double>();
  WBWAM_CHECK(std::isfinite(x), "fk-loss input ", where, ": expected a finite number, got ", x);
  return x;
}

// Flattens a nested array of exactly `shape` (row-major) into `out`; booleans only when `booleans`.
inline void flatten(const json& v, const std::vector<std::size_t>& shape, std::size_t level, const std::string& where,
                    std::vector<double>& out, bool booleans = false) {
  if (level == shape.size()) {
    if (booleans && v.is_boolean())
      out.push_back(v.get<bool>() ? 1.0 : 0.0);
    else
      out.push_back(number(v, where));
    return;
  }
  WBWAM_CHECK(v.is_array(), "fk-loss input ", where, ": expected an array at depth ", level, ", got ",
              io::json_shown(v));
  WBWAM_CHECK(v.size() == shape[level], "fk-loss input ", where, ": expected ", shape[level], " entries at depth ",
              level, ", got ", v.size());
  for (std::size_t k = 0; k < v.size(); ++k) flatten(v[k], shape, level + 1, where, out, booleans);
}

inline std::vector<double> tensor(const json& doc, const char* key, const std::vector<std::size_t>& shape) {
  std::vector<double> out;
  flatten(member(doc, key), shape, 0, std::string("\"") + key + "\"", out);
  return out;
}

inline std::vector<std::uint8_t> mask(const json& doc, const char* key, const std::vector<std::size_t>& shape) {
  std::size_t n = 1;
  for (std::size_t s : shape) n *= s;
  if (!doc.contains(key)) return std::vector<std::uint8_t>(n, 0);
  std::vector<double> v;
  flatten(doc.at(key), shape, 0, std::string("\"") + key + "\"", v, true);
  std::vector<std::uint8_t> out(n);
  for (std::size_t k = 0; k < n; ++k) {
    WBWAM_CHECK(v[k] == 0 || v[k] == 1, "fk-loss input \"", key, "\": expected 0/1 or booleans, got ", v[k]);
    out[k] = v[k] != 0;
  }
  return out;
}

inline normalization_stats read_stats(const json& stats, std::size_t D) {
  WBWAM_CHECK(stats.is_object(), "fk-loss input \"stats\": expected an object, got ", io::json_shown(stats));
  io::check_keys(stats, {"mode", "q01", "q99"}, "fk-loss input \"stats\"");
  normalization_stats s;
  if (stats.contains("mode")) {
    const json& m = stats.at("mode");
    WBWAM_CHECK(m.is_string(), "fk-loss input \"stats.mode\": expected a string such as \"q01/q99\", got ",
                io::json_shown(m));
    s.mode = parse_norm_mode(m.get<std::string>());
  } else {
    s.mode = norm_mode::q01_q99;
  }
  const json& q01 = member(stats, "q01");
  const json& q99 = member(stats, "q99");
  WBWAM_CHECK(q01.is_array() && !q01.empty(), "fk-loss input \"stats.q01\": expected a non-empty array, got ",
              io::json_shown(q01));
  const bool step_wise = q01[0].is_array();
  const std::size_t rows = step_wise ? q01.size() : 1, dim = step_wise ? q01[0].size() : q01.size();
  WBWAM_CHECK(dim <= D, "fk-loss input \"stats\": expected at most ", D, " dims (the D of \"v_hat\"), got ", dim,
              " (stats wider than the data)");
  const std::vector<std::size_t> shape = step_wise ? std::vector<std::size_t>{rows, dim} : std::vector<std::size_t>{dim};
  std::vector<double> lo, hi;
  flatten(q01, shape, 0, "\"stats.q01\"", lo);
  flatten(q99, shape, 0, "\"stats.q99\"", hi);
  s.horizon = step_wise ? index_t(rows) : 0;
  s.dim = index_t(dim);
  s.q01.resize(index_t(rows), index_t(dim));
  s.q99.resize(index_t(rows), index_t(dim));
  for (std::size_t k = 0; k < lo.size(); ++k) {
    s.q01.data()[k] = lo[k];
    s.q99.data()[k] = hi[k];
  }
  return s;
}

inline fk_loss_parameters read_parameters(const json& doc) {
  fk_loss_parameters p;
  if (!doc.contains("parameters")) return p;
  const json& j = doc.at("parameters");
  WBWAM_CHECK(j.is_object(), "fk-loss input \"parameters\": expected an object, got ", io::json_shown(j));
  io::check_keys(j,
                 {"weight", "position_scale", "orientation_weight", "orientation_scale", "group_weights",
                  "clip_threshold", "joint_zero"},
                 "fk-loss input \"parameters\"");
  for (const auto& [key, value] : j.items()) {
    if (key == "weight") p.weight = number(value, "parameters.weight");
    else if (key == "position_scale") p.position_scale = number(value, "parameters.position_scale");
    else if (key == "orientation_weight") p.orientation_weight = number(value, "parameters.orientation_weight");
    else if (key == "orientation_scale") p.orientation_scale = number(value, "parameters.orientation_scale");
    else if (key == "clip_threshold") p.clip_threshold = number(value, "parameters.clip_threshold");
    else if (key == "group_weights") {
      WBWAM_CHECK(value.is_object(), "fk-loss input \"parameters.group_weights\": expected an object, got ",
                  io::json_shown(value));
      io::check_keys(value, {"upper", "lower", "torso"}, "fk-loss input \"parameters.group_weights\"");
      for (const auto& [g, w] : value.items()) {
        std::size_t k = 0;
        while (k < fk_group_count && fk_group_names[k] != g) ++k;
        p.group_weights[k] = number(w, "parameters.group_weights." + g);
      }
    } else {  // joint_zero
      std::vector<double> z;
      flatten(value, {g1::body_dof}, 0, "\"parameters.joint_zero\"", z);
      for (std::size_t i = 0; i < g1::body_dof; ++i) p.joint_zero[i] = z[i];
    }
  }
  return p;
}

}  // namespace fk_loss_detail

/// Parses an fk-loss input document (already parsed by io::parse_json_strict).
inline fk_loss_input parse_fk_loss_input(const nlohmann::json& doc) {
  using namespace fk_loss_detail;
  WBWAM_CHECK(doc.is_object(), "fk-loss input: expected a JSON object at the top level, got ", io::json_shown(doc));
  io::check_keys(doc,
                 {"stats", "v_hat", "y_sigma", "sigma", "target", "action_dim_is_pad", "action_is_pad",
                  "timestep_weight", "joint_zero", "parameters"},
                 "fk-loss input");
  fk_loss_input in;
  const json& s = member(doc, "sigma");
  WBWAM_CHECK(s.is_array() && !s.empty(), "fk-loss input \"sigma\": expected a non-empty array [B], got ",
              io::json_shown(s));
  flatten(s, {s.size()}, 0, "\"sigma\"", in.sigma);
  for (std::size_t b = 0; b < in.sigma.size(); ++b)
    WBWAM_CHECK(in.sigma[b] >= 0 && in.sigma[b] <= 1, "fk-loss input \"sigma\"[", b, "]: expected a noise level in [0, 1], got ",
                in.sigma[b]);
  in.B = in.sigma.size();
  const json& v = member(doc, "v_hat");
  WBWAM_CHECK(v.is_array() && v.size() == in.B && !v.empty() && v[0].is_array() && !v[0].empty() &&
                  v[0][0].is_array() && !v[0][0].empty(),
              "fk-loss input \"v_hat\": expected [B, T, D] with B = ", in.B, " (the length of \"sigma\"), T, D > 0; got ",
              io::json_shown(v));
  in.T = v[0].size();
  in.D = v[0][0].size();
  in.v_hat = tensor(doc, "v_hat", {in.B, in.T, in.D});
  in.y_sigma = tensor(doc, "y_sigma", {in.B, in.T, in.D});
  in.target = tensor(doc, "target", {in.B, in.T, g1::body_dof});
  in.action_dim_is_pad = mask(doc, "action_dim_is_pad", {in.B, in.T, in.D});
  in.action_is_pad = mask(doc, "action_is_pad", {in.B, in.T});
  in.timestep_weight = doc.contains("timestep_weight") ? tensor(doc, "timestep_weight", {in.B})
                                                       : std::vector<double>(in.B, 1.0);
  for (std::size_t b = 0; b < in.B; ++b)
    WBWAM_CHECK(in.timestep_weight[b] >= 0, "fk-loss input \"timestep_weight\"[", b,
                "]: expected a flow weight >= 0, got ", in.timestep_weight[b]);
  if (doc.contains("joint_zero")) in.joint_zero = tensor(doc, "joint_zero", {in.B, g1::body_dof});
  in.stats = read_stats(member(doc, "stats"), in.D);
  in.parameters = read_parameters(doc);
  return in;
}

/// The loss, its metrics and (if `gradient`) dloss/dv̂ as the command's JSON. A non-finite result
/// is an error (never printed as null).
template <class Model>
nlohmann::json evaluate_fk_loss(const Model& model, const fk_loss_input& in, bool gradient) {
  const fk_loss_model<Model> loss(model, normalizer(in.stats), in.parameters);
  fk_loss_data<Model> data(loss, index_t(in.B), index_t(in.T));
  fk_loss_batch<double> batch;
  batch.batch = index_t(in.B);
  batch.horizon = index_t(in.T);
  batch.dim = index_t(in.D);
  batch.v_hat = in.v_hat.data();
  batch.y_sigma = in.y_sigma.data();
  batch.sigma = in.sigma.data();
  batch.target = in.target.data();
  batch.action_dim_is_pad = in.action_dim_is_pad.data();
  batch.action_is_pad = in.action_is_pad.data();
  batch.timestep_weight = in.timestep_weight.data();
  batch.joint_zero = in.joint_zero.empty() ? nullptr : in.joint_zero.data();
  std::vector<double> grad(gradient ? in.v_hat.size() : 0);
  const auto r = fk_loss_value_and_gradient(loss, data, batch, gradient ? grad.data() : nullptr);

  const auto finite = [](double x, const std::string& what) {
    WBWAM_CHECK(std::isfinite(x), "fk-loss: the result '", what, "' is not finite (", x,
                "); refusing to print it (check the input's magnitudes)");
    return x;
  };
  nlohmann::json result;
  result["loss"] = finite(r.loss, "loss");
  nlohmann::json& m = result["metrics"];
  for (std::size_t g = 0; g < fk_group_count; ++g) {
    const std::string name(fk_group_names[g]);
    m["fk_" + name + "_rmse_m"] = finite(r.metrics.rmse_m[g], "fk_" + name + "_rmse_m");
    m["fk_" + name + "_valid_ratio"] = finite(r.metrics.valid_ratio[g], "fk_" + name + "_valid_ratio");
    if (loss.parameters().orientation_weight > 0)
      m["fk_" + name + "_orientation_rmse_deg"] =
          finite(r.metrics.orientation_rmse_deg[g], "fk_" + name + "_orientation_rmse_deg");
  }
  m["loss_fk_position"] = finite(r.metrics.loss_fk_position, "loss_fk_position");
  m["loss_fk_orientation"] = finite(r.metrics.loss_fk_orientation, "loss_fk_orientation");
  m["loss_fk"] = finite(r.metrics.loss_fk, "loss_fk");
  m["loss_fk_weighted"] = finite(r.metrics.loss_fk_weighted, "loss_fk_weighted");
  m["fk_clipped_joint_ratio"] = finite(r.metrics.clipped_joint_ratio, "fk_clipped_joint_ratio");
  if (gradient) {
    for (std::size_t k = 0; k < grad.size(); ++k) finite(grad[k], "grad_v_hat[" + std::to_string(k) + "] (flat)");
    nlohmann::json g = nlohmann::json::array();
    for (std::size_t b = 0; b < in.B; ++b) {
      nlohmann::json steps = nlohmann::json::array();
      for (std::size_t t = 0; t < in.T; ++t)
        steps.push_back(std::vector<double>(grad.begin() + std::ptrdiff_t((b * in.T + t) * in.D),
                                            grad.begin() + std::ptrdiff_t((b * in.T + t + 1) * in.D)));
      g.push_back(std::move(steps));
    }
    result["grad_v_hat"] = std::move(g);
  }
  return result;
}

}  // namespace wbwam::cli
