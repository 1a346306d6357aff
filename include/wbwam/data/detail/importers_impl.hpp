// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "wbwam/data/importers.hpp"
#include "wbwam/layout/g1_action.hpp"

namespace wbwam::data {

inline episode g1_clip_episode(const io::motion_clip& clip, std::string name, std::string text, std::string source) {
  using L = g1_wuji_layout;
  episode e;
  e.name = std::move(name);
  e.text = std::move(text);
  e.source = std::move(source);
  e.fps = clip.fps;
  const index_t n = clip.frames();
  e.rows.resize(n, row_dim);
  e.mask.setZero(n, row_dim);
  for (index_t f = 0; f < n; ++f)
    g1::assemble_action(clip.joints.row(f).transpose(), clip.root.row(f).transpose(), e.rows.row(f));
  e.mask.leftCols(index_t(L::offset<"root"> + L::size<"root">)).setOnes();
  validate(e, "g1_clip_episode");
  return e;
}

inline std::vector<episode> import_g1_clips(const std::string& dir, const g1_clip_import_options& o) {
  WBWAM_CHECK(std::isfinite(o.rate) && o.rate > 0, "import_g1_clips: rate: expected > 0, got ", o.rate);
  const auto index = io::load_motion_index(dir + "/clips.csv");
  std::vector<episode> out;
  out.reserve(index.size());
  for (const auto& entry : index) {
    const auto clip = io::resample_linear(io::load_motion_clip(dir, entry), o.rate);
    std::string stem = entry.file;
    if (stem.size() > 4 && stem.compare(stem.size() - 4, 4, ".csv") == 0) stem.resize(stem.size() - 4);
    out.push_back(g1_clip_episode(clip, o.prefix + stem, entry.label, o.source));
  }
  return out;
}

inline std::vector<std::string> hand_csv_columns() {
  std::vector<std::string> c{"t"};
  for (int f = 1; f <= 5; ++f)
    for (int j = 1; j <= 4; ++j) c.push_back(::wbwam::detail::concat("finger", f, "_joint", j));
  return c;
}

inline hand_trajectory parse_hand_csv(std::string_view text, std::string_view name, double tol) {
  const auto cols = hand_csv_columns();
  std::vector<std::array<double, 21>> rows;
  std::size_t pos = 0;
  long line = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view l = text.substr(pos, end - pos);
    pos = end + 1;
    ++line;
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    if (l.empty() && pos >= text.size()) break;  // final newline
    WBWAM_CHECK(!l.empty(), "hand csv '", name, "' line ", line, ": blank line");
    std::vector<std::string_view> fields;
    std::size_t a = 0;
    for (;;) {
      const std::size_t c = l.find(',', a);
      fields.push_back(l.substr(a, c == std::string_view::npos ? std::string_view::npos : c - a));
      if (c == std::string_view::npos) break;
      a = c + 1;
    }
    WBWAM_CHECK(fields.size() == 21, "hand csv '", name, "' line ", line, ": expected 21 columns, got ", fields.size());
    if (line == 1) {
      for (std::size_t k = 0; k < 21; ++k)
        WBWAM_CHECK(fields[k] == cols[k], "hand csv '", name, "' line 1 column ", k + 1, ": expected header '",
                    cols[k], "', got '", std::string(fields[k]), "'");
      continue;
    }
    std::array<double, 21> r{};
    for (std::size_t k = 0; k < 21; ++k) {
      const auto f = fields[k];
      double v = 0;
      const auto res = std::from_chars(f.data(), f.data() + f.size(), v);
      WBWAM_CHECK(!f.empty() && res.ec == std::errc() && res.ptr == f.data() + f.size() && std::isfinite(v),
                  "hand csv '", name, "' line ", line, " column ", k + 1, " (", cols[k],
                  "): expected one finite number, got '", std::string(f), "'");
      r[k] = v;
    }
    rows.push_back(r);
  }
  WBWAM_CHECK(line >= 1, "hand csv '", name, "': empty file (expected a header)");
  WBWAM_CHECK(rows.size() >= 2, "hand csv '", name, "': expected at least 2 frames, got ", rows.size());
  const double dt = (rows.back()[0] - rows.front()[0]) / static_cast<double>(rows.size() - 1);
  WBWAM_CHECK(std::abs(rows.front()[0]) <= tol, "hand csv '", name, "' line 2 column 1 (t): expected 0, got ",
              rows.front()[0]);
  WBWAM_CHECK(dt > 0, "hand csv '", name, "': expected increasing time, got a mean step of ", dt);
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const double step = rows[i][0] - rows[i - 1][0];
    WBWAM_CHECK(std::abs(step - dt) <= tol, "hand csv '", name, "' line ", i + 2, " column 1 (t): step ", step,
                " s differs from the mean step ", dt, " s by more than ", tol);
  }
  hand_trajectory h;
  h.name = std::string(name);
  h.fps = 1.0 / dt;
  h.joints.resize(static_cast<index_t>(rows.size()), 20);
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (index_t k = 0; k < 20; ++k) h.joints(static_cast<index_t>(i), k) = rows[i][static_cast<std::size_t>(k) + 1];
  return h;
}

inline hand_trajectory load_hand_csv(const std::string& path, double tol) {
  std::ifstream in(path, std::ios::binary);
  WBWAM_CHECK(in.good(), "hand csv: cannot open '", path, "' for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_hand_csv(ss.str(), path, tol);
}

inline episode hand_episode(const hand_trajectory& h, const hand_import_options& o) {
  using L = g1_wuji_layout;
  WBWAM_CHECK(std::isfinite(o.rate) && o.rate > 0, "hand_episode: rate: expected > 0, got ", o.rate);
  WBWAM_CHECK(h.joints.rows() >= 2 && h.fps > 0, "hand_episode '", h.name, "': expected >= 2 frames and fps > 0");
  const index_t n_in = h.joints.rows();
  const double duration = static_cast<double>(n_in - 1) / h.fps;
  const auto n = static_cast<index_t>(std::floor(duration * o.rate + 1e-9)) + 1;
  WBWAM_CHECK(n >= 2, "hand_episode '", h.name, "': ", duration, " s gives fewer than 2 rows at ", o.rate, " Hz");
  episode e;
  e.name = o.name;
  e.source = o.source;
  e.text = o.text;
  e.fps = o.rate;
  e.rows.setZero(n, row_dim);
  e.mask.setZero(n, row_dim);
  const index_t off = index_t(o.side == hand_side::right ? L::offset<"right_hand"> : L::offset<"left_hand">);
  for (index_t k = 0; k < n; ++k) {
    const double u = static_cast<double>(k) / o.rate * h.fps;  // fractional input frame
    auto i = static_cast<index_t>(std::floor(u));
    if (i >= n_in - 1) i = n_in - 2;
    const double a = u - static_cast<double>(i);
    for (index_t j = 0; j < 20; ++j) {
      e.rows(k, off + j) = static_cast<float>((1.0 - a) * h.joints(i, j) + a * h.joints(i + 1, j));
      e.mask(k, off + j) = 1;
    }
  }
  validate(e, "hand_episode");
  return e;
}

}  // namespace wbwam::data
