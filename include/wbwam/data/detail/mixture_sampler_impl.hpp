// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "wbwam/core/random.hpp"
#include "wbwam/data/detail/draw.hpp"
#include "wbwam/data/mixture_sampler.hpp"

namespace wbwam::data {

inline mixture_sampler::mixture_sampler(std::vector<mixture_source> sources, std::uint64_t global_batch,
                                        std::uint64_t seed, mixture_weighting weighting) {
  WBWAM_CHECK(!sources.empty(), "mixture_sampler: expected at least one source, got none");
  WBWAM_CHECK(global_batch > 0, "mixture_sampler: global_batch: expected > 0, got 0");
  std::set<std::string> names;
  double total = 0;
  for (const auto& s : sources) {
    WBWAM_CHECK(names.insert(s.name).second, "mixture_sampler: source '", s.name, "' is listed twice");
    WBWAM_CHECK(s.windows > 0, "mixture_sampler: source '", s.name, "' is empty (no windows to draw)");
    WBWAM_CHECK(std::isfinite(s.weight) && s.weight >= 0, "mixture_sampler: source '", s.name,
                "' weight: expected a finite value >= 0, got ", s.weight);
    total += weighting == mixture_weighting::per_source ? s.weight : s.weight * static_cast<double>(s.windows);
  }
  WBWAM_CHECK(total > 0, "mixture_sampler: every source weight is 0 (nothing to draw)");
  state_.seed = seed;
  state_.global_batch = global_batch;
  state_.weighting = weighting;
  state_.sources = std::move(sources);
  double c = 0;
  std::size_t last = 0;
  for (std::size_t i = 0; i < state_.sources.size(); ++i) {
    const auto& s = state_.sources[i];
    const double w = weighting == mixture_weighting::per_source ? s.weight : s.weight * static_cast<double>(s.windows);
    p_.push_back(w / total);
    c += w / total;
    cum_.push_back(c);
    if (w > 0) last = i;
  }
  for (std::size_t i = last; i < cum_.size(); ++i) cum_[i] = 1.0;  // rounding: the last positive source ends at 1
}

inline mixture_draw mixture_sampler::draw(std::uint64_t step, std::uint64_t position) const {
  const std::uint64_t index = step * state_.global_batch + position;
  pcg32 g(detail::splitmix64(state_.seed ^ detail::splitmix64(index)), 0x6d6978747572ULL);  // stream "mixtur"
  const double u = uniform01(g);
  std::uint32_t i = 0;
  while (!(u < cum_[i])) ++i;  // u < 1 = cum_.back(): always terminates, never on a zero-weight source
  return {i, detail::uniform_below(g, state_.sources[i].windows)};
}

inline void mixture_sampler::next(std::span<mixture_draw> out, std::uint32_t rank, std::uint32_t world) {
  WBWAM_CHECK(world >= 1 && rank < world, "mixture_sampler::next: expected rank < world, got rank ", rank,
              " of world ", world);
  WBWAM_CHECK(state_.global_batch % world == 0, "mixture_sampler::next: global batch ", state_.global_batch,
              " does not divide into ", world, " ranks");
  const std::uint64_t local = state_.global_batch / world;
  WBWAM_CHECK(out.size() == local, "mixture_sampler::next: expected ", local, " draws per rank, got room for ",
              out.size());
  for (std::uint64_t j = 0; j < local; ++j) out[j] = draw(state_.step, rank * local + j);
  ++state_.step;
}

inline void mixture_sampler::restore(const sampler_state& s) {
  WBWAM_CHECK(s.global_batch == state_.global_batch, "mixture_sampler::restore: the state's global_batch ",
              s.global_batch, " differs from the sampler's ", state_.global_batch);
  WBWAM_CHECK(s.weighting == state_.weighting, "mixture_sampler::restore: the state's weighting differs");
  WBWAM_CHECK(s.sources.size() == state_.sources.size(), "mixture_sampler::restore: the state has ", s.sources.size(),
              " sources, the sampler ", state_.sources.size());
  for (std::size_t i = 0; i < s.sources.size(); ++i) {
    const auto &a = s.sources[i], &b = state_.sources[i];
    WBWAM_CHECK(a.name == b.name && a.weight == b.weight && a.windows == b.windows,
                "mixture_sampler::restore: source ", i, " is '", a.name, "' (weight ", a.weight, ", ", a.windows,
                " windows) in the state but '", b.name, "' (weight ", b.weight, ", ", b.windows,
                " windows) in the sampler");
  }
  state_.seed = s.seed;
  state_.step = s.step;
}

inline std::string to_json(const sampler_state& s) {
  nlohmann::ordered_json j;
  j["seed"] = s.seed;
  j["step"] = s.step;
  j["global_batch"] = s.global_batch;
  j["weighting"] = s.weighting == mixture_weighting::per_source ? "per_source" : "per_window";
  j["sources"] = nlohmann::ordered_json::array();
  for (const auto& x : s.sources) j["sources"].push_back({{"name", x.name}, {"weight", x.weight}, {"windows", x.windows}});
  return j.dump();
}

inline sampler_state sampler_state_from_json(std::string_view text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    ::wbwam::detail::raise(::wbwam::detail::concat("sampler state: malformed JSON: ", e.what()));
  }
  auto keys = [](const nlohmann::json& o, std::initializer_list<const char*> allowed, const std::string& where) {
    WBWAM_CHECK(o.is_object(), where, ": expected a JSON object, got ", o.type_name());
    for (const auto& [k, v] : o.items()) {
      (void)v;
      bool known = false;
      for (const char* a : allowed) known = known || k == a;
      WBWAM_CHECK(known, where, ": unknown key '", k, "'");
    }
    for (const char* a : allowed) WBWAM_CHECK(o.contains(a), where, ": missing key '", a, "'");
  };
  auto u64 = [](const nlohmann::json& v, const std::string& key) {
    WBWAM_CHECK(v.is_number_unsigned(), "sampler state: key '", key, "': expected a non-negative integer, got ",
                v.dump());
    return v.get<std::uint64_t>();
  };
  keys(j, {"seed", "step", "global_batch", "weighting", "sources"}, "sampler state");
  sampler_state s;
  s.seed = u64(j["seed"], "seed");
  s.step = u64(j["step"], "step");
  s.global_batch = u64(j["global_batch"], "global_batch");
  const auto& w = j["weighting"];
  WBWAM_CHECK(w == "per_source" || w == "per_window", "sampler state: key 'weighting': expected \"per_source\" or ",
              "\"per_window\", got ", w.dump());
  s.weighting = w == "per_source" ? mixture_weighting::per_source : mixture_weighting::per_window;
  WBWAM_CHECK(j["sources"].is_array(), "sampler state: key 'sources': expected an array");
  for (std::size_t i = 0; i < j["sources"].size(); ++i) {
    const auto& x = j["sources"][i];
    const std::string where = ::wbwam::detail::concat("sampler state: sources[", i, "]");
    keys(x, {"name", "weight", "windows"}, where);
    WBWAM_CHECK(x["name"].is_string() && x["weight"].is_number(), where, ": expected a string name and a number weight");
    s.sources.push_back({x["name"].get<std::string>(), x["weight"].get<double>(), u64(x["windows"], "windows")});
  }
  return s;
}

inline std::vector<source_windows> group_by_source(std::span<const episode> episodes,
                                                   std::span<const window_ref> windows) {
  std::vector<source_windows> out;
  std::map<std::string, std::size_t> slot;
  for (const auto& w : windows) {
    WBWAM_CHECK(w.episode < episodes.size(), "group_by_source: a window names episode ", w.episode, " of ",
                episodes.size());
    const auto& name = episodes[w.episode].source;
    const auto [it, fresh] = slot.emplace(name, out.size());
    if (fresh) out.push_back({name, {}});
    out[it->second].windows.push_back(w);
  }
  return out;
}

inline weighted_sources weigh_sources(std::span<const source_windows> groups,
                                      std::span<const std::pair<std::string, double>> weights) {
  weighted_sources out;
  std::set<std::string> weighted;
  for (const auto& [name, w] : weights) {
    WBWAM_CHECK(weighted.insert(name).second, "weigh_sources: source '", name, "' has two weights");
    const source_windows* g = nullptr;
    for (const auto& x : groups)
      if (x.name == name) g = &x;
    WBWAM_CHECK(g != nullptr && !g->windows.empty(), "weigh_sources: empty source '", name,
                "' (weighted, but no window of the data belongs to it)");
    out.groups.push_back(*g);
    out.sources.push_back({name, w, static_cast<std::uint64_t>(g->windows.size())});
  }
  for (const auto& x : groups)
    WBWAM_CHECK(weighted.count(x.name) != 0, "weigh_sources: source '", x.name, "' of the data (", x.windows.size(),
                " windows) has no weight");
  return out;
}

}  // namespace wbwam::data
