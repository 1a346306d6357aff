// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/timing_stats.hpp.
#pragma once

#include <algorithm>
#include <cmath>

#include "wbwam/config.hpp"

namespace wbwam::deploy {

inline sample_series::sample_series(std::size_t capacity) : capacity_(capacity) {
  WBWAM_CHECK(capacity > 0, "sample_series: expected a capacity > 0");
  samples_.reserve(capacity);
}

inline void sample_series::record(double x) noexcept {
  if (samples_.size() < capacity_) samples_.push_back(x);  // within the reserved capacity: no allocation
  ++count_;
  sum_ += x;
  max_ = count_ == 1 ? x : std::max(max_, x);
}

inline percentiles sample_series::summary() const {
  percentiles p;
  p.count = count_;
  if (count_ == 0) return p;
  std::vector<double> s = samples_;
  std::sort(s.begin(), s.end());
  auto rank = [&](double q) {
    const std::size_t r = std::size_t(std::ceil(q * double(s.size())));
    return s[std::min(s.size() - 1, r == 0 ? 0 : r - 1)];
  };
  p.p50 = rank(0.50);
  p.p99 = rank(0.99);
  p.max = max_;
  p.mean = sum_ / double(count_);
  return p;
}

}  // namespace wbwam::deploy
