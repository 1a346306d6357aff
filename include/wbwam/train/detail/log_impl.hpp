// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <system_error>
#include <utility>

#include "wbwam/config.hpp"
#include "wbwam/io/file.hpp"

namespace wbwam::train {

namespace detail {
using ::wbwam::detail::concat;
using ::wbwam::detail::raise;

inline std::string printf_text(const char* format, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, x);
  return buf;
}
}  // namespace detail

// --- progress --------------------------------------------------------------------------------

inline std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long long s = std::llround(seconds);
  const long long h = s / 3600, m = (s / 60) % 60, r = s % 60;
  char buf[64];
  if (h > 0)
    std::snprintf(buf, sizeof buf, "%lldh%02lldm%02llds", h, m, r);
  else if (m > 0)
    std::snprintf(buf, sizeof buf, "%lldm%02llds", m, r);
  else
    std::snprintf(buf, sizeof buf, "%llds", r);
  return buf;
}

inline std::string format_progress(const progress_info& p) {
  const int width = int(std::to_string(std::max(p.total_steps, 1L)).size());
  char buf[128];
  std::snprintf(buf, sizeof buf, "step %*ld/%ld", width, p.step, p.total_steps);
  std::string s = buf;
  for (const loss_term& t : p.terms) s += " | " + std::string(t.name) + " " + detail::printf_text("%.4g", t.value);
  s += " | lr " + detail::printf_text("%.2e", p.lr);
  s += " | " + detail::printf_text("%.1f", p.samples_per_second) + " samples/s";
  s += " | ETA " + format_duration(p.eta_seconds);
  return s;
}

inline throughput_meter::throughput_meter(long start_step, double start_seconds, long batch_size)
    : start_step_(start_step), start_seconds_(start_seconds), batch_size_(batch_size) {
  WBWAM_CHECK(start_step >= 0 && batch_size >= 1 && std::isfinite(start_seconds),
              "throughput_meter: expected start_step >= 0, batch_size >= 1 and a finite start time, got ", start_step,
              ", ", batch_size, ", ", start_seconds);
}

inline double throughput_meter::samples_per_second(long step, double now_seconds) const {
  const double dt = now_seconds - start_seconds_;
  if (step <= start_step_ || !(dt > 0)) return 0.0;
  return double(step - start_step_) * double(batch_size_) / dt;
}

inline double throughput_meter::eta_seconds(long step, long total_steps, double now_seconds) const {
  if (step <= start_step_) return std::numeric_limits<double>::infinity();
  const double per_step = (now_seconds - start_seconds_) / double(step - start_step_);
  return double(std::max(0L, total_steps - step)) * std::max(0.0, per_step);
}

inline double monotonic_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// --- CSV --------------------------------------------------------------------------------------

namespace detail {
inline void check_columns(const std::vector<std::string>& columns, const std::string& path) {
  WBWAM_CHECK(!columns.empty(), "csv_logger '", path, "': expected at least one column");
  for (std::size_t i = 0; i < columns.size(); ++i) {
    const std::string& c = columns[i];
    WBWAM_CHECK(!c.empty() && c != "step" && c.find_first_of(",\"\r\n") == std::string::npos, "csv_logger '", path,
                "': column ", i, ": expected a non-empty name other than 'step' without ',', '\"' or line breaks, got '",
                c, "'");
    for (std::size_t j = 0; j < i; ++j)
      WBWAM_CHECK(columns[j] != c, "csv_logger '", path, "': duplicate column '", c, "'");
  }
}

inline std::string header_line(const std::vector<std::string>& columns) {
  std::string s = "step";
  for (const std::string& c : columns) s += "," + c;
  return s + "\n";
}

inline std::vector<std::string> split_commas(std::string_view line) {
  std::vector<std::string> out;
  std::size_t begin = 0;
  while (true) {
    const std::size_t comma = line.find(',', begin);
    out.emplace_back(line.substr(begin, comma == std::string_view::npos ? std::string_view::npos : comma - begin));
    if (comma == std::string_view::npos) break;
    begin = comma + 1;
  }
  return out;
}

inline double parse_csv_number(const std::string& s, const std::string& where) {
  if (s == "nan" || s == "-nan") return std::numeric_limits<double>::quiet_NaN();
  if (s == "inf") return std::numeric_limits<double>::infinity();
  if (s == "-inf") return -std::numeric_limits<double>::infinity();
  double x = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), x);
  WBWAM_CHECK(!s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size(), where, ": expected a number, got '", s,
              "'");
  return x;
}

inline std::string read_whole(const std::string& path, std::string_view who) {
  std::error_code ec;
  WBWAM_CHECK(!std::filesystem::is_directory(path, ec), who, " '", path, "': is a directory, expected a CSV file");
  std::ifstream f(path, std::ios::binary);
  WBWAM_CHECK(f.good(), who, " '", path, "': expected a readable file, could not open it");
  std::ostringstream buf;
  buf << f.rdbuf();
  return buf.str();
}

// Parses the complete lines of `text` (a trailing partial line is ignored); rows with step >=
// keep_before are dropped when keep_before >= 0.
inline csv_log parse_csv(const std::string& text, const std::string& path, long keep_before = -1) {
  csv_log log;
  std::size_t begin = 0, line_no = 0;
  bool header = true;
  while (true) {
    const std::size_t nl = text.find('\n', begin);
    if (nl == std::string::npos) break;  // no line, or a partial last line (a crash mid-write)
    const std::string_view line(text.data() + begin, nl - begin);
    begin = nl + 1;
    ++line_no;
    const std::string where = concat("csv log '", path, "' line ", line_no);
    std::vector<std::string> cells = split_commas(line);
    if (header) {
      WBWAM_CHECK(cells.size() >= 2 && cells[0] == "step", where, ": expected a header 'step,<term>,...', got '", line,
                  "'");
      log.columns.assign(cells.begin() + 1, cells.end());
      header = false;
      continue;
    }
    WBWAM_CHECK(cells.size() == log.columns.size() + 1, where, ": expected ", log.columns.size() + 1, " values, got ",
                cells.size());
    long step = 0;
    const auto r = std::from_chars(cells[0].data(), cells[0].data() + cells[0].size(), step);
    WBWAM_CHECK(!cells[0].empty() && r.ec == std::errc() && r.ptr == cells[0].data() + cells[0].size(), where,
                ": expected an integer step, got '", cells[0], "'");
    if (keep_before >= 0 && step >= keep_before) continue;
    std::vector<double> row(log.columns.size());
    for (std::size_t c = 0; c < row.size(); ++c) row[c] = parse_csv_number(cells[c + 1], where);
    log.steps.push_back(step);
    log.rows.push_back(std::move(row));
  }
  WBWAM_CHECK(!header, "csv log '", path, "': expected a header line 'step,<term>,...', the file has none");
  return log;
}

inline std::string csv_cell(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);  // shortest form that reads back bit-exactly
  return std::string(buf, r.ptr);
}
}  // namespace detail

inline csv_logger::csv_logger(std::string path, std::vector<std::string> columns, std::FILE* f)
    : path_(std::move(path)), columns_(std::move(columns)), file_(f) {}

inline csv_logger::csv_logger(const std::string& path, std::vector<std::string> columns) : path_(path) {
  detail::check_columns(columns, path);
  columns_ = std::move(columns);
  file_ = std::fopen(path.c_str(), "wb");
  WBWAM_CHECK(file_ != nullptr, "csv_logger '", path, "': could not create the file");
  const std::string h = detail::header_line(columns_);
  const bool ok = std::fwrite(h.data(), 1, h.size(), file_) == h.size() && std::fflush(file_) == 0;
  if (!ok) {
    std::fclose(file_);
    file_ = nullptr;
    detail::raise(detail::concat("csv_logger '", path, "': writing the header failed (disk full or I/O error)"));
  }
}

inline csv_logger csv_logger::resume(const std::string& path, std::vector<std::string> columns, long resume_step) {
  detail::check_columns(columns, path);
  WBWAM_CHECK(resume_step >= 0, "csv_logger::resume '", path, "': expected a resume step >= 0, got ", resume_step);
  const csv_log old = detail::parse_csv(detail::read_whole(path, "csv_logger::resume"), path, resume_step);
  WBWAM_CHECK(old.columns == columns, "csv_logger::resume '", path, "': expected the header '",
              detail::header_line(columns).substr(0, detail::header_line(columns).size() - 1), "', the file has '",
              detail::header_line(old.columns).substr(0, detail::header_line(old.columns).size() - 1), "'");
  std::string text = detail::header_line(columns);
  for (std::size_t i = 0; i < old.steps.size(); ++i) {
    text += std::to_string(old.steps[i]);
    for (double x : old.rows[i]) {
      text += ',';
      text += detail::csv_cell(x);
    }
    text += '\n';
  }
  io::write_file_atomically(path, text);
  std::FILE* f = std::fopen(path.c_str(), "ab");
  WBWAM_CHECK(f != nullptr, "csv_logger::resume '", path, "': could not open the file for appending");
  return csv_logger(path, std::move(columns), f);
}

inline csv_logger::csv_logger(csv_logger&& other) noexcept
    : path_(std::move(other.path_)), columns_(std::move(other.columns_)), file_(std::exchange(other.file_, nullptr)) {}

inline csv_logger::~csv_logger() {
  if (file_ != nullptr) std::fclose(file_);
}

inline void csv_logger::write(long step, std::span<const double> values) {
  WBWAM_CHECK(file_ != nullptr, "csv_logger '", path_, "': the logger was moved from");
  WBWAM_CHECK(values.size() == columns_.size(), "csv_logger '", path_, "': expected ", columns_.size(),
              " values (one per column), got ", values.size());
  line_ = std::to_string(step);
  for (double x : values) {
    line_ += ',';
    line_ += detail::csv_cell(x);
  }
  line_ += '\n';
  const bool ok = std::fwrite(line_.data(), 1, line_.size(), file_) == line_.size() && std::fflush(file_) == 0;
  WBWAM_CHECK(ok, "csv_logger '", path_, "': writing the row of step ", step, " failed (disk full or I/O error)");
}

inline csv_log read_csv_log(const std::string& path) { return detail::parse_csv(detail::read_whole(path, "read_csv_log"), path); }

// --- SVG ----------------------------------------------------------------------------------------

inline std::vector<curve> curves_from_csv(const csv_log& log, std::span<const std::string> columns) {
  std::vector<std::size_t> picked;
  if (columns.empty()) {
    for (std::size_t c = 0; c < log.columns.size(); ++c) picked.push_back(c);
  } else {
    for (const std::string& name : columns) {
      const auto it = std::find(log.columns.begin(), log.columns.end(), name);
      WBWAM_CHECK(it != log.columns.end(), "curves_from_csv: no column '", name, "' in the log");
      picked.push_back(std::size_t(it - log.columns.begin()));
    }
  }
  std::vector<curve> out;
  for (std::size_t c : picked) {
    curve k;
    k.name = log.columns[c];
    for (std::size_t i = 0; i < log.steps.size(); ++i) {
      k.x.push_back(double(log.steps[i]));
      k.y.push_back(log.rows[i][c]);
    }
    out.push_back(std::move(k));
  }
  return out;
}

namespace detail {

inline std::string xml_escape(std::string_view s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default: o += c;
    }
  }
  return o;
}

/// s += each piece (string views), without temporaries (GCC 12's -Wrestrict misfires on
/// `"literal" + std::string&&` chains).
template <class... Pieces>
void append(std::string& s, const Pieces&... pieces) {
  (s.append(std::string_view(pieces)), ...);
}

inline std::string fixed2(double x) { return printf_text("%.2f", x); }

/// A "nice" tick step (1, 2 or 5 × 10^k) giving about `target` intervals over `range`.
inline double nice_step(double range, int target) {
  const double raw = range / double(target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  return (f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 5.0 ? 5.0 : 10.0) * mag;
}

inline std::string tick_label(double v, double step) {
  if (std::abs(v) < step * 1e-9) v = 0;
  const double a = std::max(std::abs(v), step);
  if (a >= 1e6 || step < 1e-4) return printf_text("%.3g", v);
  const int decimals = std::max(0, int(-std::floor(std::log10(step) + 1e-9)));
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

struct axis {
  double lo = 0, hi = 1;
  std::vector<std::pair<double, std::string>> ticks;  // value (in axis units: log10 for log axes), label
};

inline axis linear_axis(double lo, double hi, int target) {
  if (!(hi > lo)) {
    const double pad = lo == 0 ? 1.0 : 0.5 * std::abs(lo);
    lo -= pad;
    hi += pad;
  }
  const double step = nice_step(hi - lo, target);
  axis a;
  a.lo = std::floor(lo / step) * step;
  a.hi = std::ceil(hi / step) * step;
  for (long k = 0;; ++k) {
    const double v = a.lo + double(k) * step;
    if (v > a.hi + 0.5 * step) break;
    a.ticks.emplace_back(v, tick_label(v, step));
  }
  return a;
}

inline axis log_axis(double lo, double hi) {  // lo, hi > 0
  // The ends snap outwards to 1, 2 or 5 × 10^k; ticks at every decade (every k-th beyond 8
  // decades), and at 2 and 5 × 10^k too when the axis spans at most 2.5 decades.
  auto snap = [](double v, bool down) {
    const double m = std::pow(10.0, std::floor(std::log10(v)));
    if (down) {
      for (double f : {5.0, 2.0, 1.0})
        if (f * m <= v * (1 + 1e-12)) return f * m;
      return m;
    }
    for (double f : {1.0, 2.0, 5.0, 10.0})
      if (f * m >= v * (1 - 1e-12)) return f * m;
    return 10 * m;
  };
  double lo_v = snap(lo, true), hi_v = snap(hi, false);
  if (!(hi_v > lo_v)) hi_v = snap(lo_v * 1.5, false);
  axis a;
  a.lo = std::log10(lo_v);
  a.hi = std::log10(hi_v);
  const double span = a.hi - a.lo;
  const int every = std::max(1, int(std::ceil(span / 8.0)));
  const int e0 = int(std::floor(a.lo + 1e-9)), e1 = int(std::ceil(a.hi - 1e-9));
  for (int e = e0; e <= e1; ++e) {
    for (double f : {1.0, 2.0, 5.0}) {
      if (f != 1.0 && span > 2.5) continue;
      if (f == 1.0 && (e - e0) % every != 0) continue;
      const double v = f * std::pow(10.0, double(e));
      if (v < lo_v * (1 - 1e-9) || v > hi_v * (1 + 1e-9)) continue;
      a.ticks.emplace_back(std::log10(v), printf_text("%g", v));
    }
  }
  return a;
}

inline constexpr const char* palette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                          "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};

}  // namespace detail

inline std::string loss_curves_svg(std::span<const curve> curves, const plot_options& o) {
  using detail::fixed2;
  using detail::xml_escape;
  WBWAM_CHECK(!curves.empty(), "loss_curves_svg: expected at least one curve, got none");
  WBWAM_CHECK(o.width >= 200 && o.height >= 150, "loss_curves_svg: expected a size of at least 200 x 150, got ",
              o.width, " x ", o.height);
  auto usable = [&](double x, double y) { return std::isfinite(x) && std::isfinite(y) && (!o.log_y || y > 0); };
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  for (const curve& c : curves) {
    WBWAM_CHECK(c.x.size() == c.y.size(), "loss_curves_svg: curve '", c.name, "' has ", c.x.size(), " x and ",
                c.y.size(), " y values");
    for (std::size_t i = 0; i < c.x.size(); ++i) {
      if (!usable(c.x[i], c.y[i])) continue;
      x_lo = std::min(x_lo, c.x[i]);
      x_hi = std::max(x_hi, c.x[i]);
      y_lo = std::min(y_lo, c.y[i]);
      y_hi = std::max(y_hi, c.y[i]);
    }
  }
  WBWAM_CHECK(std::isfinite(x_lo), "loss_curves_svg: no plottable point (all values non-finite",
              o.log_y ? " or <= 0 on the log axis)" : ")");
  const detail::axis ax = detail::linear_axis(x_lo, x_hi, 8);
  const detail::axis ay = o.log_y ? detail::log_axis(y_lo, y_hi) : detail::linear_axis(y_lo, y_hi, 6);

  // Plot area: left margin for the y tick labels and axis label, the legend on the right.
  std::size_t longest = 0;
  for (const curve& c : curves) longest = std::max(longest, c.name.size());
  const double legend_w = 40.0 + 7.0 * double(std::min<std::size_t>(longest, 40));
  const double left = 84, top = 44, bottom = 62, right = 24 + legend_w;
  const double pw = std::max(40.0, double(o.width) - left - right), ph = double(o.height) - top - bottom;
  auto sx = [&](double x) { return left + (x - ax.lo) / (ax.hi - ax.lo) * pw; };
  auto sy = [&](double y) {
    const double v = o.log_y ? std::log10(y) : y;
    return top + ph - (v - ay.lo) / (ay.hi - ay.lo) * ph;
  };
  auto sy_axis = [&](double v) { return top + ph - (v - ay.lo) / (ay.hi - ay.lo) * ph; };

  std::string s;
  detail::append(s, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
  detail::append(s, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"", std::to_string(o.width), "\" height=\"", std::to_string(o.height), "\" viewBox=\"0 0 ", std::to_string(o.width), " ", std::to_string(o.height), "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\">\n");
  detail::append(s, "<rect x=\"0\" y=\"0\" width=\"", std::to_string(o.width), "\" height=\"", std::to_string(o.height), "\" fill=\"white\"/>\n");
  detail::append(s, "<text x=\"", fixed2(left + pw / 2), "\" y=\"26\" text-anchor=\"middle\" font-size=\"16\">", xml_escape(o.title), "</text>\n");
  // grid, ticks and tick labels
  detail::append(s, "<g stroke=\"#dddddd\" stroke-width=\"1\">\n");
  for (const auto& [v, label] : ax.ticks)
    detail::append(s, "<line x1=\"", fixed2(sx(v)), "\" y1=\"", fixed2(top), "\" x2=\"", fixed2(sx(v)), "\" y2=\"", fixed2(top + ph), "\"/>\n");
  for (const auto& [v, label] : ay.ticks)
    detail::append(s, "<line x1=\"", fixed2(left), "\" y1=\"", fixed2(sy_axis(v)), "\" x2=\"", fixed2(left + pw), "\" y2=\"", fixed2(sy_axis(v)), "\"/>\n");
  detail::append(s, "</g>\n<g stroke=\"black\" stroke-width=\"1\">\n");
  for (const auto& [v, label] : ax.ticks)
    detail::append(s, "<line x1=\"", fixed2(sx(v)), "\" y1=\"", fixed2(top + ph), "\" x2=\"", fixed2(sx(v)), "\" y2=\"", fixed2(top + ph + 5), "\"/>\n");
  for (const auto& [v, label] : ay.ticks)
    detail::append(s, "<line x1=\"", fixed2(left - 5), "\" y1=\"", fixed2(sy_axis(v)), "\" x2=\"", fixed2(left), "\" y2=\"", fixed2(sy_axis(v)), "\"/>\n");
  detail::append(s, "</g>\n<g fill=\"black\">\n");
  for (const auto& [v, label] : ax.ticks)
    detail::append(s, "<text x=\"", fixed2(sx(v)), "\" y=\"", fixed2(top + ph + 19), "\" text-anchor=\"middle\">", xml_escape(label), "</text>\n");
  for (const auto& [v, label] : ay.ticks)
    detail::append(s, "<text x=\"", fixed2(left - 8), "\" y=\"", fixed2(sy_axis(v) + 4), "\" text-anchor=\"end\">", xml_escape(label), "</text>\n");
  detail::append(s, "</g>\n");
  // axis labels
  detail::append(s, "<text x=\"", fixed2(left + pw / 2), "\" y=\"", fixed2(double(o.height) - 16), "\" text-anchor=\"middle\" font-size=\"13\">", xml_escape(o.x_label), "</text>\n");
  const double ly = top + ph / 2;
  detail::append(s, "<text x=\"18\" y=\"", fixed2(ly), "\" text-anchor=\"middle\" font-size=\"13\" transform=\"rotate(-90 18 ", fixed2(ly), ")\">", xml_escape(o.y_label + (o.log_y ? " (log scale)" : "")), "</text>\n");
  // curves, clipped to the plot area
  detail::append(s, "<defs><clipPath id=\"plot-area\"><rect x=\"", fixed2(left), "\" y=\"", fixed2(top), "\" width=\"", fixed2(pw), "\" height=\"", fixed2(ph), "\"/></clipPath></defs>\n");
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const curve& c = curves[k];
    const char* color = detail::palette[k % std::size(detail::palette)];
    detail::append(s, "<g clip-path=\"url(#plot-area)\" fill=\"none\" stroke=\"", std::string(color), "\" stroke-width=\"1.6\" stroke-linejoin=\"round\">\n");
    std::string points;
    std::size_t n = 0;
    auto flush = [&] {
      if (n == 1) {  // one point: a zero-length line, drawn as a dot by the round cap
        const std::string single = points;
        detail::append(points, " ", single);
      }
      if (n >= 1)
        detail::append(s, "<polyline stroke-linecap=\"round\" points=\"", points, "\"><title>", xml_escape(c.name), "</title></polyline>\n");
      points.clear();
      n = 0;
    };
    for (std::size_t i = 0; i < c.x.size(); ++i) {
      if (!usable(c.x[i], c.y[i])) {
        flush();
        continue;
      }
      if (n > 0) points += ' ';
      detail::append(points, fixed2(sx(c.x[i])), ",", fixed2(sy(c.y[i])));
      ++n;
    }
    flush();
    detail::append(s, "</g>\n");
  }
  // frame and legend
  detail::append(s, "<rect x=\"", fixed2(left), "\" y=\"", fixed2(top), "\" width=\"", fixed2(pw), "\" height=\"", fixed2(ph), "\" fill=\"none\" stroke=\"black\" stroke-width=\"1\"/>\n");
  const double lx = left + pw + 16;
  detail::append(s, "<g font-size=\"12\">\n");
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const double y = top + 10 + 20.0 * double(k);
    const char* color = detail::palette[k % std::size(detail::palette)];
    detail::append(s, "<line x1=\"", fixed2(lx), "\" y1=\"", fixed2(y), "\" x2=\"", fixed2(lx + 24), "\" y2=\"", fixed2(y), "\" stroke=\"", color, "\" stroke-width=\"2.5\"/>\n");
    std::string name = curves[k].name.size() > 40 ? curves[k].name.substr(0, 39) + "~" : curves[k].name;
    detail::append(s, "<text x=\"", fixed2(lx + 30), "\" y=\"", fixed2(y + 4), "\">", xml_escape(name), "</text>\n");
  }
  detail::append(s, "</g>\n</svg>\n");
  return s;
}

inline void write_loss_curves_svg(const std::string& path, std::span<const curve> curves, const plot_options& options) {
  io::write_file_atomically(path, loss_curves_svg(curves, options));
}

}  // namespace wbwam::train
