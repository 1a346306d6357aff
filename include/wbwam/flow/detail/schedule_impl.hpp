// SPDX-License-Identifier: BSD-3-Clause
// Implementation of the schedules (flow/schedule.hpp) and the check integrate() applies to any Schedule.
#pragma once

#include <cmath>

#include "wbwam/config.hpp"
#include "wbwam/flow/schedule.hpp"

namespace wbwam {

inline shifted_schedule::shifted_schedule(std::size_t steps, double shift, std::optional<double> sigma_shift)
    : shift_(sigma_shift.value_or(shift)) {
  WBWAM_CHECK(steps > 0, "shifted_schedule: expected at least 1 step, got ", steps);
  WBWAM_CHECK(std::isfinite(shift_) && shift_ > 0.0, "shifted_schedule: expected a finite shift > 0, got ", shift_);
  sigmas_.resize(steps + 1);
  const double n = static_cast<double>(steps);
  for (std::size_t k = 0; k <= steps; ++k) {
    // u_k = 1 - k / N, exact at both ends (u_0 = 1, u_N = 0), so sigma_0 = 1 and sigma_N = 0 exactly.
    sigmas_[k] = shift_map(1.0 - static_cast<double>(k) / n, shift_);
  }
}

inline linear_schedule::linear_schedule(std::size_t steps) : steps_(steps) {
  WBWAM_CHECK(steps > 0, "linear_schedule: expected at least 1 step, got ", steps);
}

namespace detail {

/// Checks a schedule's contract: N >= 1, sigma_0 = 1, strictly decreasing, sigma_N = 0.
template <Schedule S>
void check_schedule(const S& schedule, const char* what) {
  const std::size_t n = schedule.steps();
  WBWAM_CHECK(n > 0, what, ": expected a schedule with at least 1 step, got 0");
  WBWAM_CHECK(static_cast<double>(schedule.sigma(0)) == 1.0, what,
              ": expected the schedule to start at sigma = 1, got ", static_cast<double>(schedule.sigma(0)));
  WBWAM_CHECK(static_cast<double>(schedule.sigma(n)) == 0.0, what, ": expected the schedule to end at sigma = 0, got ",
              static_cast<double>(schedule.sigma(n)));
  for (std::size_t k = 0; k < n; ++k) {
    const double a = schedule.sigma(k), b = schedule.sigma(k + 1);
    WBWAM_CHECK(b < a, what, ": expected strictly decreasing sigmas, got sigma_", k, " = ", a, ", sigma_", k + 1, " = ",
                b);
  }
}

}  // namespace detail
}  // namespace wbwam
