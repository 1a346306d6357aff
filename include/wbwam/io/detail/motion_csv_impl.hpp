// SPDX-License-Identifier: BSD-3-Clause
// Implementation of io/motion_csv.hpp (cold: parses text, allocates).
#pragma once

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <system_error>

#include "wbwam/io/file.hpp"

namespace wbwam::io {
namespace detail {

inline std::string read_text_file(const std::string& path, std::string_view what) {
  return read_input_file(path, what);
}

/// A UTF-8 byte-order mark (what spreadsheet programs put in front of "CSV UTF-8") is skipped.
inline std::string_view skip_bom(std::string_view text) {
  return text.substr(0, 3) == "\xEF\xBB\xBF" ? text.substr(3) : text;
}

/// One double that spans the whole field (no blanks, no trailing characters), or nullopt.
inline std::optional<double> parse_number(std::string_view field) {
  double v = 0;
  const char* first = field.data();
  const char* last = field.data() + field.size();
  if (first != last && *first == '+') return std::nullopt;  // from_chars rejects it too; be explicit
  const auto [ptr, ec] = std::from_chars(first, last, v);
  if (ec != std::errc() || ptr != last || field.empty()) return std::nullopt;
  return v;
}

/// Splits `text` into lines (\n or \r\n). A final line break does not start another line.
inline std::vector<std::string_view> split_lines(std::string_view text) {
  std::vector<std::string_view> lines;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

inline void split_commas(std::string_view line, std::vector<std::string_view>& fields) {
  fields.clear();
  std::size_t start = 0;
  for (;;) {
    const std::size_t c = line.find(',', start);
    if (c == std::string_view::npos) {
      fields.push_back(line.substr(start));
      return;
    }
    fields.push_back(line.substr(start, c - start));
    start = c + 1;
  }
}

/// True for a relative path that stays inside its folder: not empty, no leading '/', no '\\', no
/// NUL, no empty, "." or ".." component.
inline bool is_plain_relative(std::string_view p) {
  if (p.empty() || p.front() == '/' || p.find('\\') != std::string_view::npos || p.find('\0') != std::string_view::npos)
    return false;
  std::size_t start = 0;
  for (;;) {
    const std::size_t e = p.find('/', start);
    const std::string_view part = p.substr(start, e == std::string_view::npos ? std::string_view::npos : e - start);
    if (part.empty() || part == "." || part == "..") return false;
    if (e == std::string_view::npos) return true;
    start = e + 1;
  }
}

/// A time or rate for a message: 9 significant digits (the files hold 6 decimals).
inline std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

inline std::string shown(std::string_view field) {
  constexpr std::size_t max = 40;
  std::string s(1, '\'');
  for (const char ch : field.substr(0, max)) {  // control and non-ASCII bytes as \xNN
    const auto u = static_cast<unsigned char>(ch);
    if (u >= 0x20 && u < 0x7f) {
      s.push_back(ch);
    } else {
      char buf[5];
      std::snprintf(buf, sizeof buf, "\\x%02X", u);
      s.append(buf);
    }
  }
  if (field.size() > max) s.append("...");
  s.push_back('\'');
  return s;
}

/// RFC 4180 records of `text`: fields may be quoted ("a, ""b""" → a, "b"), quoted fields may hold
/// line breaks; a quote inside an unquoted field is kept literally (clips.csv has such a label). `line_of[r]` is the
/// 1-based line where record r starts. Unterminated quotes and characters after a closing quote are errors.
inline void parse_rfc4180(std::string_view text,
                          std::string_view name,
                          std::vector<std::vector<std::string>>& records,
                          std::vector<index_t>& line_of) {
  std::size_t i = 0;
  index_t line = 1;
  while (i < text.size()) {
    std::vector<std::string> rec;
    line_of.push_back(line);
    const index_t rec_line = line;
    for (;;) {
      std::string field;
      if (i < text.size() && text[i] == '"') {
        ++i;
        for (;;) {
          WBWAM_CHECK(i < text.size(), name, ": line ", rec_line, ", field ", rec.size() + 1,
                      ": expected a closing quote, got the end of the file");
          const char ch = text[i++];
          if (ch == '"') {
            if (i < text.size() && text[i] == '"') {
              field += '"';
              ++i;
            } else {
              break;
            }
          } else {
            if (ch == '\n') ++line;
            field += ch;
          }
        }
        WBWAM_CHECK(i >= text.size() || text[i] == ',' || text[i] == '\n' || text[i] == '\r', name, ": line ", line,
                    ", field ", rec.size() + 1, ": expected ',' or a line break after a closing quote, got '", text[i],
                    "'");
      } else {
        // A quote inside an unquoted field is a literal character (as Python's csv module reads it).
        while (i < text.size() && text[i] != ',' && text[i] != '\n' && text[i] != '\r') field += text[i++];
      }
      rec.push_back(std::move(field));
      if (i < text.size() && text[i] == ',') {
        ++i;
        continue;
      }
      if (i < text.size() && text[i] == '\r') ++i;
      if (i < text.size()) {
        WBWAM_CHECK(text[i] == '\n', name, ": line ", line, ": expected a line break after '\\r'");
        ++i;
      }
      ++line;
      break;
    }
    records.push_back(std::move(rec));
  }
}

}  // namespace detail

inline motion_clip parse_motion_csv(std::string_view text, std::string_view name, const motion_csv_options& opt) {
  constexpr std::size_t ncols = motion_csv_columns.size();
  WBWAM_CHECK(std::isfinite(opt.time_tolerance) && opt.time_tolerance > 0, name,
              ": motion_csv_options::time_tolerance: expected a finite value > 0, got ", opt.time_tolerance);
  const std::vector<std::string_view> lines = detail::split_lines(detail::skip_bom(text));
  WBWAM_CHECK(!lines.empty(), name, ": expected a header line, got an empty file");
  std::vector<std::string_view> f;
  detail::split_commas(lines[0], f);
  WBWAM_CHECK(f.size() == ncols, name, ": line 1 (header): expected ", ncols, " columns, got ", f.size());
  for (std::size_t c = 0; c < ncols; ++c)
    WBWAM_CHECK(f[c] == motion_csv_columns[c], name, ": line 1 (header), column ", c + 1, ": expected '",
                motion_csv_columns[c], "', got ", detail::shown(f[c]));
  const auto n = static_cast<index_t>(lines.size() - 1);
  WBWAM_CHECK(n >= 2, name, ": expected at least 2 frames (a time step), got ", n);
  motion_clip clip;
  clip.name = std::string(name);
  clip.joints.resize(n, index_t(g1::body_dof));
  clip.root.resize(n, 3);
  clip.position.resize(n, 3);
  Eigen::VectorXd t(n);
  for (index_t r = 0; r < n; ++r) {
    const std::size_t line = static_cast<std::size_t>(r) + 2;  // 1-based, after the header
    detail::split_commas(lines[line - 1], f);
    WBWAM_CHECK(f.size() == ncols, name, ": line ", line, ": expected ", ncols, " columns, got ", f.size(),
                lines[line - 1].empty() ? " (a blank line)" : "");
    for (std::size_t c = 0; c < ncols; ++c) {
      const std::optional<double> v = detail::parse_number(f[c]);
      WBWAM_CHECK(v && std::isfinite(*v), name, ": line ", line, ", column ", c + 1, " '", motion_csv_columns[c],
                  "': expected a finite number, got ", detail::shown(f[c]));
      const double bound = c == 0                   ? std::numeric_limits<double>::max()
                           : c <= g1::body_dof + 2  ? opt.max_abs_angle
                           : c == g1::body_dof + 3  ? opt.max_abs_yaw_rate
                                                    : opt.max_abs_position;
      WBWAM_CHECK(std::abs(*v) <= bound, name, ": line ", line, ", column ", c + 1, " '", motion_csv_columns[c],
                  "': expected a value in [-", detail::num(bound), ", ", detail::num(bound), "] (",
                  c <= g1::body_dof + 2 ? "rad" : c == g1::body_dof + 3 ? "rad/s" : "m", "), got ",
                  detail::shown(f[c]));
      if (c == 0)
        t(r) = *v;
      else if (c <= g1::body_dof)
        clip.joints(r, index_t(c - 1)) = *v;
      else if (c <= g1::body_dof + 3)
        clip.root(r, index_t(c - 1 - g1::body_dof)) = *v;
      else
        clip.position(r, index_t(c - 4 - g1::body_dof)) = *v;
    }
  }
  // Time: t₀ = 0, strictly increasing, uniform.
  const double tol = opt.time_tolerance;
  WBWAM_CHECK(std::abs(t(0)) <= tol, name, ": line 2, column 1 't': expected the first time 0, got ",
              detail::num(t(0)));
  // Strictly increasing first (a repeated frame is blamed on its own line), then every step against
  // the median step (a single missing or repeated frame does not shift the reference and blame an
  // earlier, correct line).
  for (index_t r = 1; r < n; ++r)
    WBWAM_CHECK(t(r) - t(r - 1) > 0, name, ": line ", r + 2, ", column 1 't': expected a time after ",
                detail::num(t(r - 1)), ", got ", detail::num(t(r)),
                t(r) == t(r - 1) ? " (a repeated frame? times must increase strictly)" : " (times must increase strictly)");
  std::vector<double> steps(static_cast<std::size_t>(n - 1));
  for (index_t r = 1; r < n; ++r) steps[static_cast<std::size_t>(r - 1)] = t(r) - t(r - 1);
  std::nth_element(steps.begin(), steps.begin() + std::ptrdiff_t(steps.size() / 2), steps.end());
  const double median = steps[steps.size() / 2];
  for (index_t r = 1; r < n; ++r) {
    const double step = t(r) - t(r - 1);
    WBWAM_CHECK(std::abs(step - median) <= tol, name, ": line ", r + 2, ", column 1 't': expected a uniform step of ",
                detail::num(median), " s (within ", detail::num(tol), "), got ", detail::num(step), " (from ",
                detail::num(t(r - 1)), " to ", detail::num(t(r)), ")");
  }
  const double dt = (t(n - 1) - t(0)) / static_cast<double>(n - 1);
  clip.fps = 1.0 / dt;
  if (opt.expected_fps) {
    WBWAM_CHECK(*opt.expected_fps > 0 && std::abs(dt - 1.0 / *opt.expected_fps) <= tol, name, ": expected ",
                detail::num(*opt.expected_fps), " fps (step ", detail::num(1.0 / *opt.expected_fps),
                " s), got a step of ", detail::num(dt), " s (", detail::num(clip.fps), " fps)");
    clip.fps = *opt.expected_fps;
  }
  if (opt.expected_frames)
    WBWAM_CHECK(n == *opt.expected_frames, name, ": expected ", *opt.expected_frames, " frames, got ", n);
  return clip;
}

inline motion_clip load_motion_csv(const std::string& path, const motion_csv_options& opt) {
  return parse_motion_csv(detail::read_text_file(path, "motion csv"), path, opt);
}

inline std::vector<motion_clip_entry> parse_motion_index(std::string_view text, std::string_view name) {
  std::vector<std::vector<std::string>> rec;
  std::vector<index_t> line_of;
  detail::parse_rfc4180(detail::skip_bom(text), name, rec, line_of);
  WBWAM_CHECK(!rec.empty(), name, ": expected a header line, got an empty file");
  const std::vector<std::string>& header = rec[0];
  constexpr std::array<std::string_view, 5> required{"file", "fps", "frames", "motion_type", "label"};
  std::array<std::size_t, required.size()> col{};
  for (std::size_t k = 0; k < required.size(); ++k) {
    const auto hits = std::count(header.begin(), header.end(), required[k]);
    WBWAM_CHECK(hits == 1, name, ": line 1 (header): expected one column '", required[k], "', got ", hits);
    col[k] = static_cast<std::size_t>(std::find(header.begin(), header.end(), required[k]) - header.begin());
  }
  std::vector<motion_clip_entry> out;
  std::set<std::string> seen;
  for (std::size_t r = 1; r < rec.size(); ++r) {
    const auto& row = rec[r];
    const index_t line = line_of[r];
    WBWAM_CHECK(row.size() == header.size(), name, ": line ", line, ": expected ", header.size(),
                " columns (as the header), got ", row.size());
    motion_clip_entry e;
    e.file = row[col[0]];
    WBWAM_CHECK(!e.file.empty(), name, ": line ", line, ", column 'file': expected a file name, got ''");
    WBWAM_CHECK(detail::is_plain_relative(e.file), name, ": line ", line,
                ", column 'file': expected a relative path inside the data folder (no leading '/', no '..', no "
                "'\\'), got ", detail::shown(e.file));
    WBWAM_CHECK(seen.insert(e.file).second, name, ": line ", line, ", column 'file': expected unique names, got '",
                e.file, "' twice");
    const std::optional<double> fps = detail::parse_number(row[col[1]]);
    WBWAM_CHECK(fps && std::isfinite(*fps) && *fps > 0, name, ": line ", line,
                ", column 'fps': expected a finite number > 0, got ", detail::shown(row[col[1]]));
    e.fps = *fps;
    const std::string& fr = row[col[2]];
    long long frames = 0;
    const auto [ptr, ec] = std::from_chars(fr.data(), fr.data() + fr.size(), frames);
    WBWAM_CHECK(ec == std::errc() && ptr == fr.data() + fr.size() && !fr.empty() && frames >= 2, name, ": line ", line,
                ", column 'frames': expected an integer >= 2, got ", detail::shown(fr));
    e.frames = static_cast<index_t>(frames);
    e.motion_type = row[col[3]];
    e.label = row[col[4]];
    WBWAM_CHECK(!e.label.empty(), name, ": line ", line, ", column 'label': expected a text label, got ''");
    out.push_back(std::move(e));
  }
  WBWAM_CHECK(!out.empty(), name, ": expected at least one clip row, got none");
  return out;
}

inline std::vector<motion_clip_entry> load_motion_index(const std::string& path) {
  return parse_motion_index(detail::read_text_file(path, "motion index"), path);
}

inline motion_clip load_motion_clip(const std::string& dir, const motion_clip_entry& entry, double time_tolerance) {
  motion_csv_options opt;
  opt.time_tolerance = time_tolerance;
  opt.expected_fps = entry.fps;
  opt.expected_frames = entry.frames;
  WBWAM_CHECK(detail::is_plain_relative(entry.file), "motion clip '", detail::shown(entry.file), "' of '", dir,
              "': expected a relative path inside the data folder (no leading '/', no '..')");
  // Symlinks are followed: the resolved file must still be inside the resolved folder.
  std::error_code ec1, ec2;
  const std::filesystem::path root = std::filesystem::weakly_canonical(dir, ec1);
  const std::filesystem::path file = std::filesystem::weakly_canonical(std::filesystem::path(dir) / entry.file, ec2);
  if (!ec1 && !ec2) {
    const auto rel = file.lexically_relative(root);
    WBWAM_CHECK(!rel.empty() && *rel.begin() != "..", "motion clip '", entry.file, "': resolves to '", file.string(),
                "', outside the data folder '", root.string(), "'");
  }
  return load_motion_csv(dir + "/" + entry.file, opt);
}

inline motion_clip resample_linear(const motion_clip& clip, double rate) {
  WBWAM_CHECK(std::isfinite(rate) && rate > 0, "resample_linear: expected a finite rate > 0, got ", rate);
  WBWAM_CHECK(clip.frames() >= 2 && clip.fps > 0, "resample_linear: expected a clip with >= 2 frames and fps > 0, got ",
              clip.frames(), " frames at ", clip.fps, " fps");
  const index_t n = static_cast<index_t>(std::floor(clip.duration() * rate + 1e-9)) + 1;
  motion_clip out;
  out.name = clip.name;
  out.fps = rate;
  out.joints.resize(n, clip.joints.cols());
  out.root.resize(n, 3);
  out.position.resize(n, 3);
  for (index_t k = 0; k < n; ++k) {
    const double s = static_cast<double>(k) / rate * clip.fps;  // fractional source frame
    index_t i = std::min(static_cast<index_t>(std::floor(s)), clip.frames() - 2);
    const double a = std::clamp(s - static_cast<double>(i), 0.0, 1.0);
    out.joints.row(k) = (1 - a) * clip.joints.row(i) + a * clip.joints.row(i + 1);
    out.root.row(k) = (1 - a) * clip.root.row(i) + a * clip.root.row(i + 1);
    out.position.row(k) = (1 - a) * clip.position.row(i) + a * clip.position.row(i + 1);
  }
  return out;
}

}  // namespace wbwam::io
