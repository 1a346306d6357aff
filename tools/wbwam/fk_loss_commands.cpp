// SPDX-License-Identifier: BSD-3-Clause
// `wbwam fk-loss --input FILE.json [--urdf PATH] [--no-gradient]`: the WB-WAM FK loss, its metrics
// and dloss/dv̂ for a batch stored in JSON (schema: docs/fk_loss.md).
#ifdef WBWAM_HAS_JSON  // defined by the wbwam::json target

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iomanip>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "wbwam/config.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"
#ifdef WBWAM_HAS_URDF  // defined by the wbwam::urdf target
#include "wbwam/io/urdf.hpp"
#define WBWAM_FK_LOSS_CLI_URDF 1
#endif

namespace {

using json = nlohmann::json;

const json& member(const json& j, const char* key) {
  WBWAM_CHECK(j.is_object() && j.contains(key), "fk-loss input: expected a field \"", key, "\"");
  return j.at(key);
}

double number(const json& v, const std::string& where) {
  WBWAM_CHECK(v.is_number(), "fk-loss input ", where, ": expected a number, got ", v.type_name());
  return v.get<double>();
}

// Flattens a nested array of exactly `shape` (row-major) into `out`.
void flatten(const json& v, const std::vector<std::size_t>& shape, std::size_t level, const std::string& where,
             std::vector<double>& out) {
  if (level == shape.size()) {
    if (v.is_boolean()) out.push_back(v.get<bool>() ? 1.0 : 0.0);
    else out.push_back(number(v, where));
    return;
  }
  WBWAM_CHECK(v.is_array(), "fk-loss input ", where, ": expected an array at depth ", level, ", got ", v.type_name());
  WBWAM_CHECK(v.size() == shape[level], "fk-loss input ", where, ": expected ", shape[level], " entries at depth ",
              level, ", got ", v.size());
  for (std::size_t k = 0; k < v.size(); ++k) flatten(v[k], shape, level + 1, where, out);
}

std::vector<double> tensor(const json& doc, const char* key, const std::vector<std::size_t>& shape) {
  std::vector<double> out;
  flatten(member(doc, key), shape, 0, std::string("\"") + key + "\"", out);
  return out;
}

std::vector<std::uint8_t> mask(const json& doc, const char* key, const std::vector<std::size_t>& shape) {
  std::size_t n = 1;
  for (std::size_t s : shape) n *= s;
  if (!doc.contains(key)) return std::vector<std::uint8_t>(n, 0);
  const std::vector<double> v = tensor(doc, key, shape);
  std::vector<std::uint8_t> out(n);
  for (std::size_t k = 0; k < n; ++k) {
    WBWAM_CHECK(v[k] == 0 || v[k] == 1, "fk-loss input \"", key, "\": expected 0/1 or booleans, got ", v[k]);
    out[k] = v[k] != 0;
  }
  return out;
}

wbwam::normalizer read_normalizer(const json& stats) {
  const json& q01 = member(stats, "q01");
  const json& q99 = member(stats, "q99");
  wbwam::normalization_stats s;
  s.mode = wbwam::parse_norm_mode(stats.value("mode", std::string("q01/q99")));
  WBWAM_CHECK(q01.is_array() && !q01.empty(), "fk-loss input \"stats.q01\": expected a non-empty array");
  const bool step_wise = q01[0].is_array();
  const std::size_t rows = step_wise ? q01.size() : 1, dim = step_wise ? q01[0].size() : q01.size();
  const std::vector<std::size_t> shape = step_wise ? std::vector<std::size_t>{rows, dim} : std::vector<std::size_t>{dim};
  std::vector<double> lo, hi;
  flatten(q01, shape, 0, "\"stats.q01\"", lo);
  flatten(q99, shape, 0, "\"stats.q99\"", hi);
  s.horizon = step_wise ? wbwam::index_t(rows) : 0;
  s.dim = wbwam::index_t(dim);
  s.q01.resize(wbwam::index_t(rows), wbwam::index_t(dim));
  s.q99.resize(wbwam::index_t(rows), wbwam::index_t(dim));
  for (std::size_t k = 0; k < lo.size(); ++k) {
    s.q01.data()[k] = lo[k];
    s.q99.data()[k] = hi[k];
  }
  return wbwam::normalizer(s);
}

wbwam::fk_loss_parameters read_parameters(const json& doc) {
  wbwam::fk_loss_parameters p;
  if (!doc.contains("parameters")) return p;
  const json& j = doc.at("parameters");
  WBWAM_CHECK(j.is_object(), "fk-loss input \"parameters\": expected an object");
  for (const auto& [key, value] : j.items()) {
    if (key == "weight") p.weight = number(value, "parameters.weight");
    else if (key == "position_scale") p.position_scale = number(value, "parameters.position_scale");
    else if (key == "orientation_weight") p.orientation_weight = number(value, "parameters.orientation_weight");
    else if (key == "orientation_scale") p.orientation_scale = number(value, "parameters.orientation_scale");
    else if (key == "clip_threshold") p.clip_threshold = number(value, "parameters.clip_threshold");
    else if (key == "group_weights") {
      WBWAM_CHECK(value.is_object(), "fk-loss input \"parameters.group_weights\": expected an object");
      for (const auto& [g, w] : value.items()) {
        std::size_t k = 0;
        while (k < wbwam::fk_group_count && wbwam::fk_group_names[k] != g) ++k;
        WBWAM_CHECK(k < wbwam::fk_group_count, "fk-loss input \"parameters.group_weights\": expected upper, lower or "
                    "torso, got \"", g, "\"");
        p.group_weights[k] = number(w, "parameters.group_weights." + g);
      }
    } else if (key == "joint_zero") {
      std::vector<double> z;
      flatten(value, {wbwam::g1::body_dof}, 0, "\"parameters.joint_zero\"", z);
      for (std::size_t i = 0; i < wbwam::g1::body_dof; ++i) p.joint_zero[i] = z[i];
    } else {
      wbwam::detail::raise("fk-loss input \"parameters\": unknown key \"" + key +
                           "\" (expected weight, position_scale, orientation_weight, orientation_scale, "
                           "group_weights, clip_threshold, joint_zero)");
    }
  }
  return p;
}

template <class Model>
int run_with(const Model& model, const json& doc, bool gradient, std::ostream& out) {
  const std::vector<double> sigma_raw = [&] {
    const json& s = member(doc, "sigma");
    WBWAM_CHECK(s.is_array() && !s.empty(), "fk-loss input \"sigma\": expected a non-empty array [B]");
    std::vector<double> v;
    flatten(s, {s.size()}, 0, "\"sigma\"", v);
    return v;
  }();
  const std::size_t B = sigma_raw.size();
  const json& v_json = member(doc, "v_hat");
  WBWAM_CHECK(v_json.is_array() && v_json.size() == B && !v_json.empty() && v_json[0].is_array() &&
                  !v_json[0].empty() && v_json[0][0].is_array(),
              "fk-loss input \"v_hat\": expected [B, T, D] with B = ", B, " (the length of \"sigma\")");
  const std::size_t T = v_json[0].size(), D = v_json[0][0].size();
  const std::vector<double> v_hat = tensor(doc, "v_hat", {B, T, D});
  const std::vector<double> y_sigma = tensor(doc, "y_sigma", {B, T, D});
  const std::vector<double> target = tensor(doc, "target", {B, T, wbwam::g1::body_dof});
  const std::vector<std::uint8_t> dim_pad = mask(doc, "action_dim_is_pad", {B, T, D});
  const std::vector<std::uint8_t> step_pad = mask(doc, "action_is_pad", {B, T});
  const std::vector<double> w_tau =
      doc.contains("timestep_weight") ? tensor(doc, "timestep_weight", {B}) : std::vector<double>(B, 1.0);
  const std::vector<double> zero = doc.contains("joint_zero") ? tensor(doc, "joint_zero", {B, wbwam::g1::body_dof})
                                                              : std::vector<double>();

  const wbwam::fk_loss_model<Model> loss(model, read_normalizer(member(doc, "stats")), read_parameters(doc));
  wbwam::fk_loss_data<Model> data(loss, wbwam::index_t(B), wbwam::index_t(T));
  wbwam::fk_loss_batch<double> batch;
  batch.batch = wbwam::index_t(B);
  batch.horizon = wbwam::index_t(T);
  batch.dim = wbwam::index_t(D);
  batch.v_hat = v_hat.data();
  batch.y_sigma = y_sigma.data();
  batch.sigma = sigma_raw.data();
  batch.target = target.data();
  batch.action_dim_is_pad = dim_pad.data();
  batch.action_is_pad = step_pad.data();
  batch.timestep_weight = w_tau.data();
  batch.joint_zero = zero.empty() ? nullptr : zero.data();
  std::vector<double> grad(gradient ? v_hat.size() : 0);
  const auto r = wbwam::fk_loss_value_and_gradient(loss, data, batch, gradient ? grad.data() : nullptr);

  json result;
  result["loss"] = r.loss;
  json& m = result["metrics"];
  for (std::size_t g = 0; g < wbwam::fk_group_count; ++g) {
    const std::string name(wbwam::fk_group_names[g]);
    m["fk_" + name + "_rmse_m"] = r.metrics.rmse_m[g];
    m["fk_" + name + "_valid_ratio"] = r.metrics.valid_ratio[g];
    if (loss.parameters().orientation_weight > 0)
      m["fk_" + name + "_orientation_rmse_deg"] = r.metrics.orientation_rmse_deg[g];
  }
  m["loss_fk_position"] = r.metrics.loss_fk_position;
  m["loss_fk_orientation"] = r.metrics.loss_fk_orientation;
  m["loss_fk"] = r.metrics.loss_fk;
  m["loss_fk_weighted"] = r.metrics.loss_fk_weighted;
  m["fk_clipped_joint_ratio"] = r.metrics.clipped_joint_ratio;
  if (gradient) {
    json g = json::array();
    for (std::size_t b = 0; b < B; ++b) {
      json steps = json::array();
      for (std::size_t t = 0; t < T; ++t)
        steps.push_back(std::vector<double>(grad.begin() + std::ptrdiff_t((b * T + t) * D),
                                            grad.begin() + std::ptrdiff_t((b * T + t + 1) * D)));
      g.push_back(std::move(steps));
    }
    result["grad_v_hat"] = std::move(g);
  }
  out << std::setprecision(17) << result.dump(2) << "\n";
  return 0;
}

int run(const wbwam::cli::arguments& args, std::ostream& out) {
  args.allow_only({"input", "urdf", "no-gradient"});
  const std::string path = args.get("input");
  std::ifstream in(path);
  WBWAM_CHECK(in.good(), "fk-loss --input '", path, "': expected a readable JSON file");
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::exception& e) {
    wbwam::detail::raise("fk-loss --input '" + path + "': malformed JSON: " + e.what());
  }
  const bool gradient = !args.has("no-gradient");
  if (args.has("urdf")) {
#ifdef WBWAM_FK_LOSS_CLI_URDF
    const auto model = wbwam::build_model<double>(wbwam::load_urdf_file(args.get("urdf")));
    return run_with(model, doc, gradient, out);
#else
    wbwam::detail::raise("fk-loss --urdf: this wbwam was built without urdfdom");
#endif
  }
  return run_with(wbwam::robots::g1_29dof_rev_1_0<double>(), doc, gradient, out);
}

const wbwam::cli::register_command fk_loss_command{wbwam::cli::command{
    "fk-loss",
    "fk-loss --input FILE.json [--urdf PATH] [--no-gradient]: WB-WAM FK loss, metrics and dloss/dv_hat (docs/fk_loss.md)",
    &run}};

}  // namespace

#endif
