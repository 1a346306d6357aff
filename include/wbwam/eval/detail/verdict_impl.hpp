// SPDX-License-Identifier: BSD-3-Clause
// Implementation of eval/verdict.hpp.
#pragma once

#include <utility>

#include "wbwam/eval/verdict.hpp"

namespace wbwam::eval {

inline verdict compare_with_baselines(const evaluation_table& table, std::size_t index) {
  WBWAM_CHECK(index < table.entries.size(), "compare_with_baselines: entry ", index, " of ", table.entries.size());
  const policy_metrics& p = table.entries[index];
  verdict v;
  for (const auto& b : table.entries) {
    if (b.kind != "baseline") continue;
    v.against.push_back({b.name, p.joint_rmse_rad < b.joint_rmse_rad, p.link_error_mm < b.link_error_mm,
                         p.success_rate > b.success_rate});
  }
  WBWAM_CHECK(!v.against.empty(), "compare_with_baselines: the table has no baseline entry");
  v.beats_all = true;
  for (const auto& c : v.against) v.beats_all = v.beats_all && c.joint_rmse && c.link_error && c.success_rate;
  return v;
}

inline std::string describe(const verdict& v) {
  if (v.beats_all) return "beats all " + std::to_string(v.against.size()) + " baselines on joint RMSE, FK link error and success rate";
  std::string s = "does not beat every baseline:";
  for (const auto& c : v.against) {
    if (c.joint_rmse && c.link_error && c.success_rate) continue;
    std::string miss;
    for (const auto& [ok, what] : {std::pair{c.joint_rmse, "joint RMSE"}, std::pair{c.link_error, "FK link error"},
                                   std::pair{c.success_rate, "success rate"}})
      if (!ok) miss += std::string(miss.empty() ? "" : ", ") + what;
    s += " " + c.baseline + ": not on " + miss + ";";
  }
  s.pop_back();
  return s;
}

}  // namespace wbwam::eval
