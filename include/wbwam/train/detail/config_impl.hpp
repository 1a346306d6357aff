// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <sstream>
#include <system_error>

#include <yaml-cpp/yaml.h>

#include "wbwam/config.hpp"
#include "wbwam/normalize/stats.hpp"

namespace wbwam::train {

inline std::string_view to_string(stage_kind s) {
  switch (s) {
    case stage_kind::pretrain:
      return "pretrain";
    case stage_kind::midtrain:
      return "midtrain";
    case stage_kind::posttrain:
      return "posttrain";
  }
  return "?";
}

inline stage_config reference_stage_config(stage_kind stage) {
  stage_config c;  // the member defaults are the values common to the released stages
  c.stage = stage;
  if (stage == stage_kind::posttrain) {
    c.batch_size = 16;  // posttrain.yaml
    c.checkpoint_interval = 1000;
    c.log_interval = 10;
    c.stats.downsample_rate = 1;
    c.fk_loss.enabled = true;
    c.eval.interval = 500;
    c.sources = {{"real", 1.0}};
  } else {
    c.batch_size = 24;  // midtrain.yaml (Stage I has no released preset: the same, with the paper's mixture)
    c.checkpoint_interval = 5000;
    c.log_interval = 50;
    c.stats.downsample_rate = 10;
    c.fk_loss.enabled = false;
    c.eval.interval = 0;
    if (stage == stage_kind::midtrain)
      c.sources = {{"pico", 1.0}};
    else
      c.sources = {{"video_body_hand", 3.0}, {"video_hand", 1.0}, {"text_body", 1.0}};  // paper 3:1:1
  }
  return c;
}

namespace detail {

using ::wbwam::detail::concat;
using ::wbwam::detail::raise;

/// Where a value came from: "config FILE:LINE:COL: key 'K'" or "override 'K=V': key 'K'".
struct place {
  std::string origin;
  std::string key;
  YAML::Mark mark = YAML::Mark::null_mark();
  bool is_override = false;

  std::string str() const {
    std::string s = is_override ? origin : "config " + origin;
    if (!mark.is_null()) s += concat(":", mark.line + 1, ":", mark.column + 1);
    return s + ": key '" + key + "'";
  }
};

inline std::string describe(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing (null)";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  if (n.Tag() == "!") return "the quoted string \"" + n.Scalar() + "\"";
  return "'" + n.Scalar() + "'";
}

inline bool plain_scalar(const YAML::Node& n) { return n.IsScalar() && n.Tag() != "!"; }

inline std::string range_text(double lo, double hi, bool lo_open, bool hi_open) {
  std::string s = lo_open ? "(" : "[";
  s += concat(lo, ", ");
  s += hi == std::numeric_limits<double>::infinity() ? std::string("inf") : concat(hi);
  return s + (hi_open ? ")" : "]");
}

inline double read_number(const YAML::Node& n, const place& at, double lo, double hi, bool lo_open = false,
                          bool hi_open = false) {
  const std::string range = range_text(lo, hi, lo_open, hi_open);
  WBWAM_CHECK(plain_scalar(n), at.str(), ": expected a number in ", range, ", got ", describe(n));
  const std::string& s = n.Scalar();
  double x = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), x, std::chars_format::general);
  WBWAM_CHECK(r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(x), at.str(),
              ": expected a number in ", range, ", got ", describe(n));
  const bool ok = (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  WBWAM_CHECK(ok, at.str(), ": expected a number in ", range, ", got ", s);
  return x;
}

inline long long read_integer(const YAML::Node& n, const place& at, long long lo, long long hi) {
  WBWAM_CHECK(plain_scalar(n), at.str(), ": expected an integer in [", lo, ", ", hi, "], got ", describe(n));
  const std::string& s = n.Scalar();
  long long x = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), x);
  WBWAM_CHECK(r.ec == std::errc() && r.ptr == s.data() + s.size(), at.str(), ": expected an integer in [", lo, ", ",
              hi, "], got ", describe(n));
  WBWAM_CHECK(x >= lo && x <= hi, at.str(), ": expected an integer in [", lo, ", ", hi, "], got ", s);
  return x;
}

inline std::uint64_t read_unsigned(const YAML::Node& n, const place& at) {
  WBWAM_CHECK(plain_scalar(n), at.str(), ": expected an unsigned 64-bit integer, got ", describe(n));
  const std::string& s = n.Scalar();
  std::uint64_t x = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), x);
  WBWAM_CHECK(r.ec == std::errc() && r.ptr == s.data() + s.size(), at.str(),
              ": expected an unsigned 64-bit integer, got ", describe(n));
  return x;
}

inline bool read_bool(const YAML::Node& n, const place& at) {
  WBWAM_CHECK(plain_scalar(n) && (n.Scalar() == "true" || n.Scalar() == "false"), at.str(),
              ": expected true or false, got ", describe(n));
  return n.Scalar() == "true";
}

inline std::string read_choice(const YAML::Node& n, const place& at, std::initializer_list<std::string_view> choices) {
  std::string list;
  for (std::string_view c : choices) list += (list.empty() ? "" : ", ") + std::string(c);
  WBWAM_CHECK(n.IsScalar(), at.str(), ": expected one of ", list, ", got ", describe(n));
  for (std::string_view c : choices)
    if (n.Scalar() == c) return n.Scalar();
  raise(concat(at.str(), ": expected one of ", list, ", got '", n.Scalar(), "'"));
}

using setter = std::function<void(stage_config&, const YAML::Node&, const place&)>;
struct leaf {
  std::string_view key;
  setter set;
};

inline const std::vector<leaf>& leaves() {
  constexpr double inf = std::numeric_limits<double>::infinity();
  static const std::vector<leaf> table{
      {"steps", [](stage_config& c, const YAML::Node& n, const place& p) { c.steps = long(read_integer(n, p, 1, 1'000'000'000)); }},
      {"batch_size", [](stage_config& c, const YAML::Node& n, const place& p) { c.batch_size = int(read_integer(n, p, 1, 65536)); }},
      {"seed", [](stage_config& c, const YAML::Node& n, const place& p) { c.seed = read_unsigned(n, p); }},
      {"checkpoint_interval", [](stage_config& c, const YAML::Node& n, const place& p) { c.checkpoint_interval = long(read_integer(n, p, 0, 1'000'000'000)); }},
      {"log_interval", [](stage_config& c, const YAML::Node& n, const place& p) { c.log_interval = long(read_integer(n, p, 1, 1'000'000'000)); }},
      {"optimizer.lr", [](stage_config& c, const YAML::Node& n, const place& p) { c.optimizer.lr = read_number(n, p, 0, 1, true); }},
      {"optimizer.betas",
       [](stage_config& c, const YAML::Node& n, const place& p) {
         WBWAM_CHECK(n.IsSequence() && n.size() == 2, p.str(), ": expected a list of two numbers [beta1, beta2] in [0, 1), got ",
                     n.IsSequence() ? concat("a list of ", n.size()) : describe(n));
         place p1 = p, p2 = p;
         p1.key += "[0]";
         p2.key += "[1]";
         c.optimizer.beta1 = read_number(n[0], p1, 0, 1, false, true);
         c.optimizer.beta2 = read_number(n[1], p2, 0, 1, false, true);
       }},
      {"optimizer.eps", [](stage_config& c, const YAML::Node& n, const place& p) { c.optimizer.eps = read_number(n, p, 0, 1, true); }},
      {"optimizer.weight_decay", [](stage_config& c, const YAML::Node& n, const place& p) { c.optimizer.weight_decay = read_number(n, p, 0, 1); }},
      {"optimizer.decay_only_matrices", [](stage_config& c, const YAML::Node& n, const place& p) { c.optimizer.decay_only_matrices = read_bool(n, p); }},
      {"optimizer.grad_clip", [](stage_config& c, const YAML::Node& n, const place& p) { c.optimizer.grad_clip = read_number(n, p, 0, 1e6); }},
      {"schedule.warmup_fraction", [](stage_config& c, const YAML::Node& n, const place& p) { c.schedule.warmup_fraction = read_number(n, p, 0, 1, false, true); }},
      {"schedule.lr_floor", [](stage_config& c, const YAML::Node& n, const place& p) { c.schedule.lr_floor = read_number(n, p, 0, 1); }},
      {"flow.time_sampler", [](stage_config& c, const YAML::Node& n, const place& p) { c.flow.time_sampler = read_choice(n, p, {"shifted", "uniform", "logit_normal"}); }},
      {"flow.shift", [](stage_config& c, const YAML::Node& n, const place& p) { c.flow.shift = read_number(n, p, 0, 1000, true); }},
      {"flow.logit_m", [](stage_config& c, const YAML::Node& n, const place& p) { c.flow.logit_m = read_number(n, p, -100, 100); }},
      {"flow.logit_s", [](stage_config& c, const YAML::Node& n, const place& p) { c.flow.logit_s = read_number(n, p, 0, 100, true); }},
      {"flow.loss_weight", [](stage_config& c, const YAML::Node& n, const place& p) { c.flow.loss_weight = read_choice(n, p, {"gaussian_bump", "uniform"}); }},
      {"loss.lambda_video", [](stage_config& c, const YAML::Node& n, const place& p) { c.loss.lambda_video = read_number(n, p, 0, 1e6); }},
      {"loss.lambda_action", [](stage_config& c, const YAML::Node& n, const place& p) { c.loss.lambda_action = read_number(n, p, 0, 1e6); }},
      {"loss.p_all_video", [](stage_config& c, const YAML::Node& n, const place& p) { c.loss.p_all_video = read_number(n, p, 0, 1); }},
      {"loss.teacher_forcing", [](stage_config& c, const YAML::Node& n, const place& p) { c.loss.teacher_forcing = read_bool(n, p); }},
      {"loss.p_noise_cond", [](stage_config& c, const YAML::Node& n, const place& p) { c.loss.p_noise_cond = read_number(n, p, 0, 1); }},
      {"fk_loss.enabled", [](stage_config& c, const YAML::Node& n, const place& p) { c.fk_loss.enabled = read_bool(n, p); }},
      {"fk_loss.lambda", [](stage_config& c, const YAML::Node& n, const place& p) { c.fk_loss.lambda = read_number(n, p, 0, 1e6); }},
      {"fk_loss.weight", [](stage_config& c, const YAML::Node& n, const place& p) { c.fk_loss.weight = read_number(n, p, 0, 1e6); }},
      {"fk_loss.position_scale", [](stage_config& c, const YAML::Node& n, const place& p) { c.fk_loss.position_scale = read_number(n, p, 0, 100, true); }},
      {"fk_loss.orientation_weight", [](stage_config& c, const YAML::Node& n, const place& p) { c.fk_loss.orientation_weight = read_number(n, p, 0, 1e6); }},
      {"fk_loss.orientation_scale", [](stage_config& c, const YAML::Node& n, const place& p) { c.fk_loss.orientation_scale = read_number(n, p, 0, 100, true); }},
      {"fk_loss.group_weights",
       [](stage_config& c, const YAML::Node& n, const place& p) {
         WBWAM_CHECK(n.IsMap(), p.str(), ": expected a mapping {upper, lower, torso} of weights >= 0, got ", describe(n));
         constexpr std::string_view groups[] = {"upper", "lower", "torso"};
         std::array<bool, 3> seen{};
         std::array<double, 3> w{};
         for (auto it = n.begin(); it != n.end(); ++it) {
           place q = p;
           q.mark = it->first.Mark();
           const std::string name = it->first.IsScalar() ? it->first.Scalar() : std::string("?");
           q.key = p.key + "." + name;
           std::size_t g = 3;
           for (std::size_t k = 0; k < 3; ++k)
             if (groups[k] == name) g = k;
           WBWAM_CHECK(g < 3, q.str(), ": unknown key (known keys of '", p.key, "': upper, lower, torso)");
           WBWAM_CHECK(!seen[g], q.str(), ": duplicate key");
           seen[g] = true;
           w[g] = read_number(it->second, q, 0, 1e6);
         }
         for (std::size_t k = 0; k < 3; ++k)
           WBWAM_CHECK(seen[k], p.str(), ": missing key '", groups[k], "' (expected upper, lower and torso)");
         c.fk_loss.group_weights = w;
       }},
      {"stats.mode",
       [](stage_config& c, const YAML::Node& n, const place& p) {
         WBWAM_CHECK(n.IsScalar(), p.str(), ": expected a normalization mode name, got ", describe(n));
         try {
           (void)parse_norm_mode(n.Scalar());
         } catch (const error& e) {
           raise(concat(p.str(), ": ", std::string_view(e.what()).substr(7)));  // drop the "wbwam: " prefix
         }
         c.stats.mode = n.Scalar();
       }},
      {"stats.stepwise", [](stage_config& c, const YAML::Node& n, const place& p) { c.stats.stepwise = read_bool(n, p); }},
      {"stats.downsample_rate", [](stage_config& c, const YAML::Node& n, const place& p) { c.stats.downsample_rate = int(read_integer(n, p, 1, 1'000'000)); }},
      {"eval.denoise_steps", [](stage_config& c, const YAML::Node& n, const place& p) { c.eval.denoise_steps = int(read_integer(n, p, 1, 1000)); }},
      {"eval.samples", [](stage_config& c, const YAML::Node& n, const place& p) { c.eval.samples = int(read_integer(n, p, 1, 1024)); }},
      {"eval.seed", [](stage_config& c, const YAML::Node& n, const place& p) { c.eval.seed = read_unsigned(n, p); }},
      {"eval.success_threshold_mm", [](stage_config& c, const YAML::Node& n, const place& p) { c.eval.success_threshold_mm = read_number(n, p, 0, 10000, true); }},
      {"eval.executed_steps", [](stage_config& c, const YAML::Node& n, const place& p) { c.eval.executed_steps = int(read_integer(n, p, 1, 32)); }},
      {"eval.noise_scale", [](stage_config& c, const YAML::Node& n, const place& p) { c.eval.noise_scale = read_number(n, p, 0, 10); }},
      {"eval.interval", [](stage_config& c, const YAML::Node& n, const place& p) { c.eval.interval = long(read_integer(n, p, 0, 1'000'000'000)); }},
      {"actions.representation", [](stage_config& c, const YAML::Node& n, const place& p) { c.actions.representation = read_choice(n, p, {"absolute", "relative", "relative_with_absolute_vyaw", "absolute_with_relative_vyaw"}); }},
  };
  (void)inf;
  return table;
}

inline const leaf* find_leaf(std::string_view key) {
  for (const leaf& l : leaves())
    if (l.key == key) return &l;
  return nullptr;
}

inline bool is_section(std::string_view name) {
  for (const leaf& l : leaves()) {
    const auto dot = l.key.find('.');
    if (dot != std::string_view::npos && l.key.substr(0, dot) == name) return true;
  }
  return false;
}

inline std::string known_keys(std::string_view section) {
  std::string s;
  for (const leaf& l : leaves()) {
    const auto dot = l.key.find('.');
    const std::string_view sec = dot == std::string_view::npos ? std::string_view() : l.key.substr(0, dot);
    if (sec != section) continue;
    s += (s.empty() ? "" : ", ") + std::string(dot == std::string_view::npos ? l.key : l.key.substr(dot + 1));
  }
  if (section.empty()) {
    s = "stage, " + s;
    for (std::string_view sec : {"optimizer", "schedule", "flow", "loss", "fk_loss", "stats", "eval", "sources", "actions"})
      s += ", " + std::string(sec);
  }
  return s;
}

inline void check_source_name(std::string_view name, const place& at) {
  bool ok = !name.empty();
  for (char ch : name)
    ok = ok && ((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_' || ch == '-');
  WBWAM_CHECK(ok, at.str(), ": expected a source name of letters, digits, '_' or '-', got '", name, "'");
}

inline std::string key_of(const YAML::Node& k, const place& parent) {
  WBWAM_CHECK(k.IsScalar(), parent.str(), ": expected keys to be plain names, got ", describe(k));
  return k.Scalar();
}

inline void read_sources(stage_config& c, const YAML::Node& map, const place& at) {
  WBWAM_CHECK(map.IsMap() && map.size() > 0, at.str(), ": expected a mapping of source name to mixture weight (> 0), got ",
              describe(map));
  std::map<std::string, double> sources;
  for (auto it = map.begin(); it != map.end(); ++it) {
    place p = at;
    p.mark = it->first.Mark();
    const std::string name = key_of(it->first, p);
    p.key = "sources." + name;
    check_source_name(name, p);
    WBWAM_CHECK(!sources.contains(name), p.str(), ": duplicate key");
    sources[name] = read_number(it->second, p, 0, 1e9, true);
  }
  c.sources = std::move(sources);
}

inline void read_map(stage_config& c, const YAML::Node& map, const std::string& section, const place& at) {
  std::vector<std::string> seen;
  for (auto it = map.begin(); it != map.end(); ++it) {
    place p = at;
    p.mark = it->first.Mark();
    const std::string name = key_of(it->first, p);
    const std::string key = section.empty() ? name : section + "." + name;
    p.key = key;
    for (const std::string& s : seen) WBWAM_CHECK(s != name, p.str(), ": duplicate key");
    seen.push_back(name);
    if (key == "stage") continue;  // read first, by parse_stage_config
    if (section.empty() && name == "sources") {
      read_sources(c, it->second, p);
    } else if (section.empty() && is_section(name)) {
      WBWAM_CHECK(it->second.IsMap(), p.str(), ": expected a mapping of the keys ", known_keys(name), ", got ",
                  describe(it->second));
      read_map(c, it->second, name, p);
    } else if (const leaf* l = find_leaf(key)) {
      l->set(c, it->second, p);
    } else {
      raise(concat(p.str(), ": unknown key (known ", section.empty() ? std::string("top-level keys") : "keys of '" + section + "'",
                   ": ", known_keys(section), ")"));
    }
  }
}

inline stage_kind read_stage(const YAML::Node& n, const place& at) {
  const std::string s = read_choice(n, at, {"pretrain", "midtrain", "posttrain"});
  return s == "pretrain" ? stage_kind::pretrain : s == "midtrain" ? stage_kind::midtrain : stage_kind::posttrain;
}

inline std::string number_text(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  std::string s(buf, r.ptr);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";  // keep it visibly a real number
  return s;
}

}  // namespace detail

inline void validate(const stage_config& c, std::string_view origin) {
  WBWAM_CHECK(c.steps >= 1, "config ", origin, ": key 'steps': expected the number of optimiser steps (>= 1), got ",
              c.steps);
  WBWAM_CHECK(!c.sources.empty(), "config ", origin, ": key 'sources': expected at least one source");
  for (const auto& [name, w] : c.sources)
    WBWAM_CHECK(std::isfinite(w) && w > 0, "config ", origin, ": key 'sources.", name,
                "': expected a mixture weight > 0, got ", w);
  WBWAM_CHECK(!c.fk_loss.enabled || c.stats.mode == "q01/q99", "config ", origin,
              ": key 'fk_loss.enabled': the FK loss needs stats.mode q01/q99 (docs/fk_loss.md), got '", c.stats.mode, "'");
}

inline stage_config parse_stage_config(std::string_view yaml, std::string_view origin) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml));
  } catch (const YAML::Exception& e) {
    detail::raise(detail::concat("config ", origin, ":", e.mark.line + 1, ":", e.mark.column + 1, ": malformed YAML: ", e.msg));
  }
  WBWAM_CHECK(root.IsMap(), "config ", origin, ": expected a mapping of keys at the top level, got ",
              root.IsNull() ? std::string("an empty document") : detail::describe(root));
  detail::place at{std::string(origin), "stage", YAML::Mark::null_mark(), false};
  YAML::Node stage_node;
  bool has_stage = false, has_steps = false;
  for (auto it = root.begin(); it != root.end(); ++it) {
    if (!it->first.IsScalar()) continue;
    if (it->first.Scalar() == "stage" && !has_stage) {
      stage_node = it->second;
      at.mark = it->first.Mark();
      has_stage = true;
    }
    has_steps = has_steps || it->first.Scalar() == "steps";
  }
  WBWAM_CHECK(has_stage, "config ", origin, ": missing key 'stage' (pretrain, midtrain or posttrain)");
  stage_config c = reference_stage_config(detail::read_stage(stage_node, at));
  detail::read_map(c, root, "", at);
  WBWAM_CHECK(has_steps, "config ", origin, ": missing key 'steps' (the number of optimiser steps)");
  validate(c, origin);
  return c;
}

inline stage_config load_stage_config(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  WBWAM_CHECK(fs::exists(path, ec), "config '", path, "': no such file");
  WBWAM_CHECK(!fs::is_directory(path, ec), "config '", path, "': is a directory, expected a YAML file");
  std::ifstream f(path, std::ios::binary);
  WBWAM_CHECK(f.good(), "config '", path, "': expected a readable file, could not open it");
  std::ostringstream buf;
  buf << f.rdbuf();
  WBWAM_CHECK(!f.bad(), "config '", path, "': reading failed");
  return parse_stage_config(buf.str(), path);
}

inline void apply_override(stage_config& c, std::string_view assignment) {
  const std::string origin = detail::concat("override '", assignment, "'");
  const auto eq = assignment.find('=');
  WBWAM_CHECK(eq != std::string_view::npos && eq > 0, origin, ": expected key=value (e.g. optimizer.lr=2e-4)");
  const std::string key(assignment.substr(0, eq));
  const std::string value(assignment.substr(eq + 1));
  detail::place at{origin, key, YAML::Mark::null_mark(), true};
  YAML::Node node;
  try {
    node = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    detail::raise(detail::concat(at.str(), ": malformed value: ", e.msg));
  }
  stage_config next = c;
  if (key == "stage") {
    detail::raise(detail::concat(at.str(), ": the stage cannot be overridden (it selects the defaults); use another file"));
  } else if (key == "sources") {
    detail::read_sources(next, node, at);
  } else if (key.starts_with("sources.")) {
    const std::string name = key.substr(8);
    detail::check_source_name(name, at);
    next.sources[name] = detail::read_number(node, at, 0, 1e9, true);
  } else if (detail::is_section(key)) {
    detail::raise(detail::concat(at.str(), ": is a section; override one of its keys (", detail::known_keys(key), ")"));
  } else if (const detail::leaf* l = detail::find_leaf(key)) {
    l->set(next, node, at);
  } else {
    const auto dot = key.find('.');
    const std::string section = dot == std::string::npos ? std::string() : key.substr(0, dot);
    detail::raise(detail::concat(at.str(), ": unknown key (known ",
                                 detail::is_section(section) ? "keys of '" + section + "': " + detail::known_keys(section)
                                                             : "top-level keys: " + detail::known_keys(""),
                                 ")"));
  }
  validate(next, origin);
  c = std::move(next);
}

inline void apply_overrides(stage_config& c, std::span<const std::string> assignments) {
  for (const std::string& a : assignments) apply_override(c, a);
}

inline std::string to_yaml(const stage_config& c) {
  using detail::number_text;
  auto b = [](bool x) { return x ? "true" : "false"; };
  std::ostringstream o;
  o << "stage: " << to_string(c.stage) << "\n"
    << "steps: " << c.steps << "\n"
    << "batch_size: " << c.batch_size << "\n"
    << "seed: " << c.seed << "\n"
    << "checkpoint_interval: " << c.checkpoint_interval << "\n"
    << "log_interval: " << c.log_interval << "\n"
    << "optimizer:\n"
    << "  lr: " << number_text(c.optimizer.lr) << "\n"
    << "  betas: [" << number_text(c.optimizer.beta1) << ", " << number_text(c.optimizer.beta2) << "]\n"
    << "  eps: " << number_text(c.optimizer.eps) << "\n"
    << "  weight_decay: " << number_text(c.optimizer.weight_decay) << "\n"
    << "  decay_only_matrices: " << b(c.optimizer.decay_only_matrices) << "\n"
    << "  grad_clip: " << number_text(c.optimizer.grad_clip) << "\n"
    << "schedule:\n"
    << "  warmup_fraction: " << number_text(c.schedule.warmup_fraction) << "\n"
    << "  lr_floor: " << number_text(c.schedule.lr_floor) << "\n"
    << "flow:\n"
    << "  time_sampler: " << c.flow.time_sampler << "\n"
    << "  shift: " << number_text(c.flow.shift) << "\n"
    << "  logit_m: " << number_text(c.flow.logit_m) << "\n"
    << "  logit_s: " << number_text(c.flow.logit_s) << "\n"
    << "  loss_weight: " << c.flow.loss_weight << "\n"
    << "loss:\n"
    << "  lambda_video: " << number_text(c.loss.lambda_video) << "\n"
    << "  lambda_action: " << number_text(c.loss.lambda_action) << "\n"
    << "  p_all_video: " << number_text(c.loss.p_all_video) << "\n"
    << "  teacher_forcing: " << b(c.loss.teacher_forcing) << "\n"
    << "  p_noise_cond: " << number_text(c.loss.p_noise_cond) << "\n"
    << "fk_loss:\n"
    << "  enabled: " << b(c.fk_loss.enabled) << "\n"
    << "  lambda: " << number_text(c.fk_loss.lambda) << "\n"
    << "  weight: " << number_text(c.fk_loss.weight) << "\n"
    << "  position_scale: " << number_text(c.fk_loss.position_scale) << "\n"
    << "  orientation_weight: " << number_text(c.fk_loss.orientation_weight) << "\n"
    << "  orientation_scale: " << number_text(c.fk_loss.orientation_scale) << "\n"
    << "  group_weights: {upper: " << number_text(c.fk_loss.group_weights[0])
    << ", lower: " << number_text(c.fk_loss.group_weights[1]) << ", torso: " << number_text(c.fk_loss.group_weights[2])
    << "}\n"
    << "stats:\n"
    << "  mode: " << c.stats.mode << "\n"
    << "  stepwise: " << b(c.stats.stepwise) << "\n"
    << "  downsample_rate: " << c.stats.downsample_rate << "\n"
    << "eval:\n"
    << "  denoise_steps: " << c.eval.denoise_steps << "\n"
    << "  samples: " << c.eval.samples << "\n"
    << "  seed: " << c.eval.seed << "\n"
    << "  success_threshold_mm: " << number_text(c.eval.success_threshold_mm) << "\n"
    << "  executed_steps: " << c.eval.executed_steps << "\n"
    << "  interval: " << c.eval.interval << "\n"
    << "  noise_scale: " << number_text(c.eval.noise_scale) << "\n"
    << "sources:\n";
  for (const auto& [name, w] : c.sources) o << "  " << name << ": " << number_text(w) << "\n";
  o << "actions:\n"
    << "  representation: " << c.actions.representation << "\n";
  return o.str();
}

inline std::vector<std::string> config_keys() {
  std::vector<std::string> keys{"stage"};
  for (const detail::leaf& l : detail::leaves()) keys.emplace_back(l.key);
  keys.emplace_back("sources.<name>");
  return keys;
}

}  // namespace wbwam::train
