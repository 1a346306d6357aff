// SPDX-License-Identifier: BSD-3-Clause
// Loop timing statistics: period error and execution time, p50/p99/max (ecosystem-reliability.md
// B1, the ros2_control diagnostics). Storage is reserved at construction; record() never allocates.
#pragma once

#include <cstddef>
#include <vector>

namespace wbwam::deploy {

/// Percentiles of one series [s]. Nearest-rank on the sorted samples: p = sorted[⌈q·n⌉ − 1].
struct percentiles {
  std::size_t count = 0;
  double p50 = 0, p99 = 0, max = 0, mean = 0;
};

/// A fixed-capacity sample buffer (the first `capacity` samples are kept; later ones only update
/// the count, max and mean).
class sample_series {
 public:
  explicit sample_series(std::size_t capacity);
  void record(double x) noexcept;
  /// Sorts a copy (allocates): call at the end, not in the loop.
  percentiles summary() const;
  std::size_t count() const noexcept { return count_; }

 private:
  std::vector<double> samples_;
  std::size_t capacity_;
  std::size_t count_ = 0;
  double max_ = 0, sum_ = 0;
};

/// A periodic loop's statistics: |actual period − nominal| and the body's execution time, plus
/// overruns (a body that ran past the next deadline; that cycle is skipped and the loop re-anchors,
/// never burst-publishing to catch up).
struct loop_timing {
  explicit loop_timing(std::size_t capacity) : period_error(capacity), execution(capacity) {}
  sample_series period_error;
  sample_series execution;
  std::size_t overruns = 0;
};

}  // namespace wbwam::deploy

#include "wbwam/deploy/detail/timing_stats_impl.hpp"
