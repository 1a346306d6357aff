// SPDX-License-Identifier: BSD-3-Clause
// deploy/realtime.hpp: precise_clock never wakes early and reads the steady clock's time base;
// make_thread_realtime reports what it could not do instead of pretending. (How punctual the
// clock is under load is measured by benchmarks/deploy, not asserted here.)
#include <thread>

#include <gtest/gtest.h>

#include "wbwam/deploy/periodic_loop.hpp"
#include "wbwam/deploy/realtime.hpp"

namespace {

using namespace wbwam::deploy;

TEST(PreciseClock, SameTimeBaseAsSteadyClockAndNeverEarly) {
  const precise_clock c(50e-6);
  EXPECT_NEAR(c.now(), steady_clock_source{}.now(), 1e-3);
  double previous = c.now();
  for (int i = 0; i < 50; ++i) {
    const double deadline = c.now() + 1e-4 * (i % 5);  // 0..400 µs ahead, some inside the spin
    c.sleep_until(deadline);
    const double t = c.now();
    EXPECT_GE(t, deadline);
    EXPECT_GE(t, previous);
    previous = t;
  }
  c.sleep_until(c.now() - 1.0);  // a past deadline returns at once
  const precise_clock no_spin(0.0), negative(-1.0);
  EXPECT_EQ(no_spin.spin(), 0.0);
  EXPECT_EQ(negative.spin(), 0.0);
  const double d = no_spin.now() + 2e-3;
  no_spin.sleep_until(d);
  EXPECT_GE(no_spin.now(), d);
}

TEST(PreciseClock, RunsThePeriodicLoop) {
  precise_clock c(100e-6);
  std::atomic<bool> stop{false};
  loop_timing timing(64);
  std::vector<double> ticks;
  ticks.reserve(20);
  const double start = c.now();  // the loop's first deadline is at or after this
  run_periodic(c, 0.002, stop, 20, [&](double t) { ticks.push_back(t); }, timing);
  ASSERT_EQ(ticks.size(), 20u);
  // cycle k never runs before its deadline t₀ + 2 ms·k (later, on a skipped grid point, when late)
  for (std::size_t k = 1; k < ticks.size(); ++k) EXPECT_GE(ticks[k], start + 0.002 * double(k) - 1e-9);
}

TEST(MakeThreadRealtime, ReportsRefusalsWithTheirErrno) {
  std::thread t([] {
    const realtime_status bad = make_thread_realtime({0, 1 << 20, false});  // no such CPU
    EXPECT_FALSE(bad.pinned);
    EXPECT_NE(bad.pin_errno, 0);
    EXPECT_FALSE(bad.fifo);
    EXPECT_EQ(bad.fifo_errno, 0);  // not asked
    const realtime_status pin0 = make_thread_realtime({0, 0, true});
    EXPECT_TRUE(pin0.pinned) << "errno " << pin0.pin_errno;
    EXPECT_TRUE(pin0.timer_slack);
    // SCHED_FIFO may or may not be permitted here: either it is granted or its errno says why.
    const realtime_status fifo = make_thread_realtime({1, -1, false});
    EXPECT_TRUE(fifo.fifo != (fifo.fifo_errno != 0));
  });
  t.join();
}

}  // namespace
