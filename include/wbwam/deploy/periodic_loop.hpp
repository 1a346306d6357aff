// SPDX-License-Identifier: BSD-3-Clause
// A fixed-rate loop on an injectable clock with timing statistics (ecosystem-reliability.md B1):
// absolute deadlines t_k = t_0 + k·period; a body that runs past the next deadline counts an
// overrun and the missed cycles are skipped (re-anchored on the period grid), never burst-run.
#pragma once

#include <atomic>
#include <cstddef>

#include "wbwam/deploy/clock.hpp"
#include "wbwam/deploy/timing_stats.hpp"

namespace wbwam::deploy {

/// Runs `body(t)` at `period` until `stop` is set or `max_cycles` bodies ran. Records per cycle the
/// period error |t_k − t_{k−1} − period| (from the second cycle on) and the body's execution time.
/// Allocation-free while `timing` has reserved room.
template <Clock C, class Body>
std::size_t run_periodic(C& clock, double period, const std::atomic<bool>& stop, std::size_t max_cycles, Body&& body,
                         loop_timing& timing) {
  double deadline = clock.now();
  double previous = 0;
  std::size_t cycles = 0;
  while (cycles < max_cycles && !stop.load(std::memory_order_acquire)) {
    clock.sleep_until(deadline);
    const double t = clock.now();
    if (cycles > 0) {
      const double e = t - previous - period;
      timing.period_error.record(e < 0 ? -e : e);
    }
    previous = t;
    body(t);
    ++cycles;
    const double done = clock.now();
    timing.execution.record(done - t);
    deadline += period;
    if (done > deadline) {
      ++timing.overruns;
      while (deadline < done) deadline += period;  // skip the missed cycles
    }
  }
  return cycles;
}

}  // namespace wbwam::deploy
