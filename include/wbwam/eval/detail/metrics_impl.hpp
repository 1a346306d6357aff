// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "wbwam/config.hpp"

namespace wbwam::eval {

inline const policy_metrics& evaluation_table::at(std::string_view name) const {
  for (const policy_metrics& e : entries)
    if (e.name == name) return e;
  std::string known;
  for (const policy_metrics& e : entries) known += (known.empty() ? "'" : ", '") + e.name + "'";
  ::wbwam::detail::raise(::wbwam::detail::concat("evaluation_table: no entry '", name, "' (entries: ", known.empty() ? "none" : known, ")"));
}

inline metrics_accumulator::metrics_accumulator(index_t executed_steps, double success_threshold_mm)
    : executed_steps_(executed_steps), threshold_mm_(success_threshold_mm) {
  WBWAM_CHECK(executed_steps >= 1, "metrics_accumulator: expected executed_steps >= 1, got ", executed_steps);
  step_joint_sq_.assign(std::size_t(executed_steps), 0.0);
  step_link_mm_.assign(std::size_t(executed_steps), 0.0);
  WBWAM_CHECK(std::isfinite(success_threshold_mm) && success_threshold_mm > 0,
              "metrics_accumulator: expected a finite success threshold > 0 mm, got ", success_threshold_mm);
}

inline void metrics_accumulator::add_step(index_t step, const body_joints& q_hat, const body_joints& q,
                                          const link_positions& p_hat, const link_positions& p) {
  WBWAM_CHECK(step == next_step_ && step < executed_steps_, "metrics_accumulator: expected step ", next_step_,
              " of ", executed_steps_, ", got ", step);
  WBWAM_CHECK(q_hat.allFinite() && q.allFinite(), "metrics_accumulator: non-finite joint angle at step ", step);
  WBWAM_CHECK(p_hat.allFinite() && p.allFinite(), "metrics_accumulator: non-finite link position at step ", step);
  const double sq = (q_hat - q).squaredNorm();
  joint_sq_ += sq;
  joint_n_ += q.size();
  step_joint_sq_[std::size_t(step)] += sq;
  if (step == 0) {
    first_joint_sq_ += sq;
    first_joint_n_ += q.size();
  }
  for (index_t l = 0; l < link_count; ++l) {
    const double mm = 1000.0 * (p_hat.col(l) - p.col(l)).norm();
    link_mm_ += mm;
    step_link_mm_[std::size_t(step)] += mm;
    link_sq_mm_ += mm * mm;
    ++link_n_;
    max_mm_ = std::max(max_mm_, mm);
    window_max_mm_ = std::max(window_max_mm_, mm);
  }
  ++next_step_;
}

inline void metrics_accumulator::end_window() {
  WBWAM_CHECK(next_step_ == executed_steps_, "metrics_accumulator: a window needs ", executed_steps_,
              " steps, got ", next_step_);
  ++windows_;
  if (window_max_mm_ <= threshold_mm_) ++successes_;
  next_step_ = 0;
  window_max_mm_ = 0;
}

inline policy_metrics metrics_accumulator::result(std::string name, std::string kind, std::string sampling) const {
  WBWAM_CHECK(windows_ > 0, "metrics_accumulator: no window was evaluated for '", name, "'");
  policy_metrics m;
  m.name = std::move(name);
  m.kind = std::move(kind);
  m.sampling = std::move(sampling);
  m.windows = windows_;
  m.executed_steps = executed_steps_;
  m.joint_rmse_rad = std::sqrt(joint_sq_ / double(joint_n_));
  m.first_step_joint_rmse_rad = std::sqrt(first_joint_sq_ / double(first_joint_n_));
  m.link_error_mm = link_mm_ / double(link_n_);
  m.link_rms_error_mm = std::sqrt(link_sq_mm_ / double(link_n_));
  m.max_link_error_mm = max_mm_;
  m.successes = successes_;
  m.success_rate = double(successes_) / double(windows_);
  for (std::size_t j = 0; j < step_joint_sq_.size(); ++j) {
    m.step_joint_rmse_rad.push_back(std::sqrt(step_joint_sq_[j] / double(windows_ * body_joints::RowsAtCompileTime)));
    m.step_link_error_mm.push_back(step_link_mm_[j] / double(windows_ * link_count));
  }
  return m;
}

inline policy_metrics mean_of(const std::vector<policy_metrics>& entries, std::string name, std::string kind,
                              std::string sampling) {
  WBWAM_CHECK(!entries.empty(), "mean_of: expected at least one entry, got none");
  policy_metrics m;
  m.name = std::move(name);
  m.kind = std::move(kind);
  m.sampling = std::move(sampling);
  m.windows = entries.front().windows;
  m.executed_steps = entries.front().executed_steps;
  const double inv = 1.0 / double(entries.size());
  double successes = 0;
  m.step_joint_rmse_rad.assign(std::size_t(m.executed_steps), 0.0);
  m.step_link_error_mm.assign(std::size_t(m.executed_steps), 0.0);
  for (const policy_metrics& e : entries) {
    WBWAM_CHECK(e.windows == m.windows && e.executed_steps == m.executed_steps, "mean_of: entry '", e.name,
                "' has ", e.windows, " windows x ", e.executed_steps, " steps, expected ", m.windows, " x ",
                m.executed_steps);
    m.joint_rmse_rad += inv * e.joint_rmse_rad;
    m.first_step_joint_rmse_rad += inv * e.first_step_joint_rmse_rad;
    m.link_error_mm += inv * e.link_error_mm;
    m.link_rms_error_mm += inv * e.link_rms_error_mm;
    m.max_link_error_mm += inv * e.max_link_error_mm;
    m.success_rate += inv * e.success_rate;
    successes += inv * double(e.successes);
    WBWAM_CHECK(e.step_joint_rmse_rad.size() == std::size_t(m.executed_steps) &&
                    e.step_link_error_mm.size() == std::size_t(m.executed_steps),
                "mean_of: entry '", e.name, "' has per-step tables of ", e.step_joint_rmse_rad.size(), " and ",
                e.step_link_error_mm.size(), " steps, expected ", m.executed_steps);
    for (std::size_t j = 0; j < std::size_t(m.executed_steps); ++j) {
      m.step_joint_rmse_rad[j] += inv * e.step_joint_rmse_rad[j];
      m.step_link_error_mm[j] += inv * e.step_link_error_mm[j];
    }
  }
  m.successes = index_t(std::lround(successes));
  return m;
}

inline std::string format_table(const evaluation_table& table) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line,
                "held out: %s; %ld executed steps of %ld-step chunks; success = every one of the 13 FK-loss links "
                "within %.0f mm at every executed step; links on %s\n",
                table.split.empty() ? "(unnamed split)" : table.split.c_str(), long(table.options.executed_steps),
                long(table.options.horizon), table.options.success_threshold_mm,
                table.fk_model.empty() ? "(unnamed model)" : table.fk_model.c_str());
  out += line;
  std::snprintf(line, sizeof line, "| %-40s | %-8s | %7s | %16s | %14s | %13s | %12s | %12s |\n", "entry", "kind",
                "windows", "joint RMSE [rad]", "1st step [rad]", "link err [mm]", "link RMS [mm]", "success");
  out += line;
  out += "|------------------------------------------|----------|---------|------------------|----------------|"
         "---------------|--------------|--------------|\n";
  for (const policy_metrics& e : table.entries) {
    const std::string label = e.sampling.empty() || e.sampling == "deterministic" ? e.name : e.name + " (" + e.sampling + ")";
    std::snprintf(line, sizeof line, "| %-40s | %-8s | %7ld | %16.4f | %14.4f | %13.1f | %12.1f | %11.1f%% |\n",
                  label.c_str(), e.kind.c_str(), long(e.windows), e.joint_rmse_rad, e.first_step_joint_rmse_rad,
                  e.link_error_mm, e.link_rms_error_mm, 100.0 * e.success_rate);
    out += line;
  }
  return out;
}

inline std::string format_step_table(const evaluation_table& table, int bins) {
  const index_t steps = table.options.executed_steps;
  WBWAM_CHECK(bins >= 1 && bins <= steps, "format_step_table: expected 1 <= bins <= ", steps, ", got ", bins);
  const index_t per = steps / bins;
  std::string out = "by executed step (joint RMSE [rad] / mean link error [mm]):\n| entry                                    |";
  char cell[128];
  for (int b = 0; b < bins; ++b) {
    const index_t lo = b * per, hi = b == bins - 1 ? steps : lo + per;
    std::snprintf(cell, sizeof cell, " %19s |", ::wbwam::detail::concat("steps ", lo + 1, "-", hi).c_str());
    out += cell;
  }
  out += "\n|------------------------------------------|";
  for (int b = 0; b < bins; ++b) out += "---------------------|";
  out += "\n";
  for (const policy_metrics& e : table.entries) {
    WBWAM_CHECK(e.step_joint_rmse_rad.size() == std::size_t(steps) && e.step_link_error_mm.size() == std::size_t(steps),
                "format_step_table: entry '", e.name, "' has no per-step table of ", steps, " steps");
    const std::string label = e.sampling.empty() || e.sampling == "deterministic" ? e.name : e.name + " (" + e.sampling + ")";
    std::snprintf(cell, sizeof cell, "| %-40s |", label.c_str());
    out += cell;
    for (int b = 0; b < bins; ++b) {
      const index_t lo = b * per, hi = b == bins - 1 ? steps : lo + per;
      double sq = 0, mm = 0;
      for (index_t j = lo; j < hi; ++j) {
        sq += e.step_joint_rmse_rad[std::size_t(j)] * e.step_joint_rmse_rad[std::size_t(j)];
        mm += e.step_link_error_mm[std::size_t(j)];
      }
      std::snprintf(cell, sizeof cell, " %8.4f / %8.1f |", std::sqrt(sq / double(hi - lo)), mm / double(hi - lo));
      out += cell;
    }
    out += "\n";
  }
  return out;
}

inline reach_metrics summarize_reach(std::string mode, std::string task, std::span<const double> distances_m,
                                     double threshold_mm) {
  WBWAM_CHECK(!distances_m.empty(), "summarize_reach '", mode, "': expected at least one distance, got none");
  WBWAM_CHECK(std::isfinite(threshold_mm) && threshold_mm > 0, "summarize_reach '", mode,
              "': expected a finite threshold > 0 mm, got ", threshold_mm);
  reach_metrics m;
  m.mode = std::move(mode);
  m.task = std::move(task);
  m.windows = static_cast<index_t>(distances_m.size());
  m.threshold_mm = threshold_mm;
  std::vector<double> mm(distances_m.size());
  double sum = 0;
  for (std::size_t i = 0; i < distances_m.size(); ++i) {
    WBWAM_CHECK(std::isfinite(distances_m[i]) && distances_m[i] >= 0, "summarize_reach '", m.mode, "': distance ", i,
                " is ", distances_m[i], " (expected finite, >= 0)");
    mm[i] = 1000.0 * distances_m[i];
    sum += mm[i];
    m.successes += mm[i] <= threshold_mm ? 1 : 0;
  }
  std::sort(mm.begin(), mm.end());
  const std::size_t n = mm.size();
  m.mean_distance_mm = sum / double(n);
  m.median_distance_mm = n % 2 == 1 ? mm[n / 2] : 0.5 * (mm[n / 2 - 1] + mm[n / 2]);
  m.max_distance_mm = mm.back();
  m.success_rate = double(m.successes) / double(n);
  return m;
}

}  // namespace wbwam::eval
