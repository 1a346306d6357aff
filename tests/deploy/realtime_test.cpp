// SPDX-License-Identifier: BSD-3-Clause
// The SPSC ring under two threads, the timing statistics, the periodic loop on a fake clock, and the
// writer's 500 Hz path fed through a ring without allocating.
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>
#include <cmath>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wbwam/deploy/command_writer.hpp"
#include "wbwam/deploy/periodic_loop.hpp"
#include "wbwam/deploy/spsc_ring.hpp"

namespace {

using namespace wbwam::deploy;

TEST(SpscRing, FifoFullAndEmpty) {
  spsc_ring<int, 4> r;
  int x = -1;
  EXPECT_FALSE(r.pop(x));
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(r.push(i));
  EXPECT_FALSE(r.push(99));  // full
  EXPECT_EQ(r.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(r.pop(x));
    EXPECT_EQ(x, i);
  }
  EXPECT_FALSE(r.pop(x));
  r.push(7);
  r.push(8);
  EXPECT_TRUE(r.pop_latest(x));
  EXPECT_EQ(x, 8);
  EXPECT_EQ(r.size(), 0u);
}

TEST(SpscRing, TwoThreadsLoseNothingAndKeepOrder) {
  struct item {
    std::uint64_t seq;
    std::uint64_t check;  // a torn copy would break seq·3 + 1 == check
  };
  spsc_ring<item, 64> ring;
  constexpr std::uint64_t n = 200000;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < n;) {
      if (ring.push({i, 3 * i + 1})) ++i;
      else std::this_thread::yield();
    }
  });
  std::uint64_t expected = 0, bad = 0;
  while (expected < n) {
    item it{};
    if (ring.pop(it)) {
      if (it.seq != expected || it.check != 3 * it.seq + 1) ++bad;
      ++expected;
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(expected, n);
}

TEST(TimingStats, NearestRankPercentiles) {
  sample_series s(1000);
  for (int i = 1; i <= 100; ++i) s.record(i * 1e-6);  // 1..100 µs
  const percentiles p = s.summary();
  EXPECT_EQ(p.count, 100u);
  EXPECT_DOUBLE_EQ(p.p50, 50e-6);
  EXPECT_DOUBLE_EQ(p.p99, 99e-6);
  EXPECT_DOUBLE_EQ(p.max, 100e-6);
  EXPECT_NEAR(p.mean, 50.5e-6, 1e-15);
  const long n = wbwam::test::allocations_during([&] {
    for (int i = 0; i < 800; ++i) s.record(1.0);
  });
  EXPECT_EQ(n, 0);
}

TEST(PeriodicLoop, FakeClockExactPeriodAndOverrunsSkipCycles) {
  fake_clock clock(10.0);
  std::atomic<bool> stop{false};
  loop_timing timing(100);
  std::vector<double> ticks;
  ticks.reserve(100);
  run_periodic(clock, 0.002, stop, 10, [&](double t) { ticks.push_back(t); }, timing);
  ASSERT_EQ(ticks.size(), 10u);
  for (std::size_t i = 0; i < ticks.size(); ++i) EXPECT_NEAR(ticks[i], 10.0 + 0.002 * double(i), 1e-12);
  EXPECT_LT(timing.period_error.summary().max, 1e-12);
  EXPECT_EQ(timing.overruns, 0u);
  // A body that takes 5 ms once at cycle 3: one overrun, the next cycle is on the grid after it.
  ticks.clear();
  loop_timing t2(100);
  int k = 0;
  run_periodic(clock, 0.002, stop, 6, [&](double t) {
    ticks.push_back(t);
    if (k++ == 3) clock.advance(0.005);
  }, t2);
  EXPECT_EQ(t2.overruns, 1u);
  EXPECT_NEAR(ticks[4] - ticks[3], 0.006, 1e-12);  // 2 ms cycles at +2 and +4 skipped: next at +6
  EXPECT_NEAR(t2.period_error.summary().max, 0.004, 1e-12);
  EXPECT_NEAR(t2.execution.summary().max, 0.005, 1e-12);
}

TEST(PeriodicLoop, WriterFedThroughARingAllocatesNothing) {
  namespace g1 = wbwam::g1;
  robot_state<double> s0;
  s0.q = g1::default_pose_sdk_vector<double>();
  joint_targets<double> t0;
  t0.q = s0.q;
  t0.kp.setConstant(40);
  t0.kd.setConstant(1);
  command_writer<double> writer(writer_config::g1_defaults(), t0, s0, 0.0);
  spsc_ring<joint_targets<double>, 8> targets;
  spsc_ring<robot_state<double>, 8> states;
  fake_clock clock(0.0);
  std::atomic<bool> stop{false};
  loop_timing timing(2000);
  joint_targets<double> in = t0;
  robot_state<double> st = s0;
  std::uint64_t crc_ok = 0;
  const long n = wbwam::test::allocations_during([&] {
    run_periodic(clock, 0.002, stop, 1000, [&](double t) {
      // The producer side (50 Hz control, robot state) runs inline here; the ring is the hand-off.
      if (std::uint64_t(t / 0.002 + 0.5) % 10 == 0) {
        in.q(16) = t0.q(16) + 0.1 * std::sin(t);
        targets.push(in);
      }
      states.push(s0);
      if (targets.pop_latest(in)) writer.set_target(in, t);
      if (states.pop_latest(st)) writer.set_state(st, t);
      const auto& f = writer.step(t);
      crc_ok += f.crc == unitree::compute_crc(f);
    }, timing);
  });
  EXPECT_EQ(n, 0);
  EXPECT_EQ(crc_ok, 1000u);
  EXPECT_FALSE(writer.latched());
  EXPECT_EQ(timing.execution.count(), 1000u);
}

}  // namespace
