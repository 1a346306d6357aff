// SPDX-License-Identifier: BSD-3-Clause
// Training progress and loss curves (docs/trainer.md "Logging"): a one-line progress formatter
// (step, every loss term, lr, samples/s, ETA), a CSV log of every term that is flushed row by row
// (a crash leaves a valid prefix; a resume drops the rows after the checkpoint), and loss curves as
// SVG drawn by hand-written code (axes, ticks, labels, legend, one polyline per term, optional
// log-scale y): no dependency, byte-for-byte deterministic, viewable in any browser.
#pragma once

#include <cstdio>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace wbwam::train {

/// One named loss term (or any logged scalar) of a step.
struct loss_term {
  std::string_view name;
  double value = 0;
};

/// What one progress line shows.
struct progress_info {
  long step = 0;         ///< optimiser steps done
  long total_steps = 0;  ///< of the stage
  std::span<const loss_term> terms;
  double lr = 0;
  double samples_per_second = 0;
  double eta_seconds = 0;
};

/// "step   120/2000 | loss 0.1234 | action 0.1100 | fk 0.01340 | lr 1.00e-04 | 385.2 samples/s | ETA 1m12s".
/// Terms are printed with 4 significant digits (%.4g). Non-finite values print as nan / inf.
inline std::string format_progress(const progress_info& p);

/// A duration as "1h02m03s", "4m05s", "12s" (rounded to the second); "?" when not finite or < 0.
inline std::string format_duration(double seconds);

/// Samples per second and the remaining time, measured from a start point (a resume starts
/// counting at its own step). Times are passed in (seconds on any monotonic clock), so it is pure.
class throughput_meter {
 public:
  throughput_meter(long start_step, double start_seconds, long batch_size);
  /// (step − start_step)·batch / (now − start); 0 before any step or time has passed.
  double samples_per_second(long step, double now_seconds) const;
  /// (total − step) · (now − start)/(step − start_step); +inf before the first step.
  double eta_seconds(long step, long total_steps, double now_seconds) const;

 private:
  long start_step_;
  double start_seconds_;
  long batch_size_;
};

/// Seconds on std::chrono::steady_clock (for throughput_meter).
inline double monotonic_seconds();

/// The CSV log: a header `step,<term>,...` then one row per logged step, each written with a single
/// write and flushed, numbers in the shortest form that reads back bit-exactly (nan / inf / -inf as
/// such). Write errors (a full disk) are a
/// wbwam::error naming the file.
class csv_logger {
 public:
  /// Creates (truncates) `path` and writes the header. Column names must be non-empty, unique, not
  /// "step", and free of ',', '"' and line breaks.
  csv_logger(const std::string& path, std::vector<std::string> columns);
  /// Continues an existing log after a resume from `resume_step`: the header must equal
  /// step + `columns`; a partial last line (a crash mid-write) and every row with step >= resume_step
  /// are dropped (the file is rewritten atomically), then rows are appended.
  static csv_logger resume(const std::string& path, std::vector<std::string> columns, long resume_step);

  csv_logger(csv_logger&& other) noexcept;
  csv_logger& operator=(csv_logger&&) = delete;
  csv_logger(const csv_logger&) = delete;
  ~csv_logger();

  /// Appends one row; `values` in column order (exactly one per column).
  void write(long step, std::span<const double> values);
  const std::vector<std::string>& columns() const { return columns_; }
  const std::string& path() const { return path_; }

 private:
  csv_logger(std::string path, std::vector<std::string> columns, std::FILE* f);
  std::string path_;
  std::vector<std::string> columns_;
  std::FILE* file_ = nullptr;
  std::string line_;
};

/// A CSV log read back (strictly: header `step,...`, every row with exactly one value per column,
/// integer steps, numbers or nan/inf). A partial last line without '\n' is ignored (a crash).
struct csv_log {
  std::vector<std::string> columns;      ///< without "step"
  std::vector<long> steps;
  std::vector<std::vector<double>> rows;  ///< rows[i][c]
};
inline csv_log read_csv_log(const std::string& path);

/// One curve of a plot.
struct curve {
  std::string name;
  std::vector<double> x, y;
};

struct plot_options {
  std::string title = "training loss";
  std::string x_label = "step";
  std::string y_label = "loss";
  bool log_y = false;  ///< log10 y axis; values <= 0 are left out (the line is broken there)
  int width = 860, height = 520;
};

/// The curves of `log` (all its columns, or the named ones), x = step.
inline std::vector<curve> curves_from_csv(const csv_log& log, std::span<const std::string> columns = {});

/// The plot as an SVG document: a frame with grid, ticks and tick labels on both axes, axis labels,
/// a title, a legend right of the plot (one entry per curve) and one polyline per curve (several when
/// a curve has non-finite, or on a log axis non-positive, values, which are left out). Deterministic.
/// Throws wbwam::error for x/y of different lengths, no curve, or no plottable point at all.
inline std::string loss_curves_svg(std::span<const curve> curves, const plot_options& options = {});

/// Writes the SVG to `path` atomically (io/file.hpp).
inline void write_loss_curves_svg(const std::string& path, std::span<const curve> curves,
                                  const plot_options& options = {});

}  // namespace wbwam::train

#include "wbwam/train/detail/log_impl.hpp"
