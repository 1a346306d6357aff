// SPDX-License-Identifier: BSD-3-Clause
// The chunk scheduler on a fake clock: 20 of 32 rows per chunk, request-to-use delay from the rows
// consumed (warm-up excluded), the stale hold of at most 10 steps, the fault and the re-arm; a
// threaded run with a flow-matching source; no allocation in tick().
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wbwam/deploy/chunk_scheduler.hpp"

namespace {

using namespace wbwam::deploy;
using kind = tick_result::kind;

// Writes (id, row) into every row so a test can see which chunk and row it got.
struct tagged_source {
  fake_clock* clock = nullptr;
  double inference_time = 0;  // simulated by moving the fake clock
  bool poison = false;
  void operator()(std::uint64_t id, chunk_buffer& out) {
    for (int t = 0; t < chunk_horizon; ++t) out.row(t).setConstant(float(1000 * id + t));
    if (poison) out(3, 3) = NAN;
    if (clock) clock->advance(inference_time);
  }
};

TEST(ChunkScheduler, TwentyRowsPerChunkThenTheNextAndTheDelayOfConsumedRows) {
  fake_clock clock(0.0);
  tagged_source src;
  chunk_scheduler sched(src, clock);
  sched.start(false);
  EXPECT_EQ(sched.tick().what, kind::waiting);  // nothing served yet
  ASSERT_TRUE(sched.serve_one());               // chunk 1 (warm-up)
  EXPECT_FALSE(sched.serve_one());              // chunk 2 not requested until chunk 1 runs
  tick_result r = sched.tick();                 // t = 0: chunk 1 row 0, chunk 2 requested
  EXPECT_EQ(r.what, kind::row);
  EXPECT_TRUE(r.new_chunk);
  EXPECT_EQ(r.chunk_id, 1u);
  EXPECT_EQ(r.row, 0);
  EXPECT_EQ((*r.chunk)(0, 0), 1000.0f);
  for (int k = 1; k < 20; ++k) {
    clock.set(0.05 * k);
    if (k == 10) {
      ASSERT_TRUE(sched.serve_one());  // chunk 2 ready at 0.5 s
    }
    r = sched.tick();
    EXPECT_EQ(r.what, kind::row);
    EXPECT_EQ(r.chunk_id, 1u);
    EXPECT_EQ(r.row, k);
    EXPECT_FALSE(r.new_chunk);
  }
  clock.set(1.0);  // row 20 is never executed from chunk 1: chunk 2 takes over
  r = sched.tick();
  EXPECT_EQ(r.chunk_id, 2u);
  EXPECT_EQ(r.row, 0);
  EXPECT_TRUE(r.new_chunk);
  EXPECT_EQ((*r.chunk)(0, 0), 2000.0f);
  const scheduler_report rep = sched.report();
  EXPECT_EQ(rep.delay.count, 1u);             // the warm-up chunk 1 is not counted
  EXPECT_NEAR(rep.delay.p50, 1.0, 1e-12);     // requested at 0.0, first row consumed at 1.0
  EXPECT_EQ(rep.rows_executed, 21u);
  EXPECT_EQ(rep.chunks_used, 2u);
}

TEST(ChunkScheduler, StaleChunkHeldTenStepsThenHoldAndFaultUntilRearm) {
  fake_clock clock(0.0);
  tagged_source src;
  chunk_scheduler sched(src, clock);
  sched.start(false);
  sched.serve_one();
  double t = 0;
  for (int k = 0; k < 20; ++k, t += 0.05) {
    clock.set(t);
    EXPECT_EQ(sched.tick().what, kind::row);
  }
  // Chunk 2 (requested at t = 0) never arrives: rows 20..29 of chunk 1, then hold + fault.
  for (int k = 0; k < 10; ++k, t += 0.05) {
    clock.set(t);
    const tick_result r = sched.tick();
    EXPECT_EQ(r.what, kind::stale) << k;
    EXPECT_EQ(r.row, 20 + k);
    EXPECT_EQ(r.chunk_id, 1u);
    EXPECT_EQ((*r.chunk)(r.row, 5), float(1000 + 20 + k));
  }
  clock.set(t);
  EXPECT_EQ(sched.tick().what, kind::hold);
  EXPECT_TRUE(sched.faulted());
  // The chunk arriving late does not release the fault by itself.
  t += 0.05;
  clock.set(t);
  ASSERT_TRUE(sched.serve_one());
  EXPECT_EQ(sched.tick().what, kind::hold);
  sched.rearm();
  t += 0.05;
  clock.set(t);
  const tick_result r = sched.tick();
  EXPECT_EQ(r.what, kind::row);
  EXPECT_EQ(r.chunk_id, 2u);
  EXPECT_EQ(r.row, 0);
  const scheduler_report rep = sched.report();
  EXPECT_EQ(rep.stale_steps, 10u);
  EXPECT_EQ(rep.faults, 1u);
  EXPECT_EQ(rep.hold_steps, 2u);
  EXPECT_NEAR(rep.delay.max, t, 1e-12);  // requested at 0, used at t
}

TEST(ChunkScheduler, InferenceTimeRatioExcludesWarmUp) {
  fake_clock clock(0.0);
  tagged_source src{&clock, 0.0};
  chunk_scheduler sched(src, clock);
  sched.start(false);
  src.inference_time = 2.0;  // the warm-up call is slow
  sched.serve_one();
  src.inference_time = 0.25;
  for (int k = 0; k < 60; ++k) {
    sched.tick();
    sched.serve_one();
    clock.advance(0.05);
  }
  const scheduler_report rep = sched.report();
  ASSERT_GE(rep.inference_time.count, 2u);
  EXPECT_NEAR(rep.inference_time.max, 0.25, 1e-12);
  EXPECT_NEAR(rep.inference_ratio_p99, 0.25, 1e-12);  // 0.25 s of the 1 s budget
  EXPECT_FALSE(sched.faulted());
}

TEST(ChunkScheduler, NonFiniteChunkIsAFault) {
  fake_clock clock(0.0);
  tagged_source src;
  src.poison = true;
  chunk_scheduler sched(src, clock);
  sched.start(false);
  sched.serve_one();
  EXPECT_EQ(sched.tick().what, kind::hold);
  EXPECT_TRUE(sched.faulted());
  EXPECT_EQ(sched.report().bad_chunks, 1u);
}

TEST(ChunkScheduler, TickAllocatesNothing) {
  fake_clock clock(0.0);
  tagged_source src;
  chunk_scheduler sched(src, clock);
  sched.start(false);
  long allocations = 0;
  for (int k = 0; k < 200; ++k) {
    if (k % 7 == 0) sched.serve_one();
    allocations += wbwam::test::allocations_during([&] { sched.tick(); });
    clock.advance(0.05);
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(sched.report().chunks_used, 5u);
}

TEST(ChunkScheduler, ThreadedFlowSourceWithTheFixedSeed) {
  // v(x, σ) = (x − a)/σ is the exact field of the linear path to the data point a, so 20 Euler steps
  // land on a; the fixed seed makes every chunk identical.
  chunk_buffer a;
  for (int t = 0; t < chunk_horizon; ++t)
    for (int d = 0; d < 96; ++d) a(t, d) = 0.01f * float(t) - 0.002f * float(d);
  using B = wbwam::eigen_backend<float>;
  auto field = [&a](B::const_view x, double sigma, B::view v) {
    const float s = float(std::max(sigma, 1e-6));
    for (int i = 0; i < chunk_horizon * 96; ++i) v.data[i] = (x.data[i] - a.data()[i]) / s;
  };
  flow_chunk_source source(field);
  chunk_buffer first, second;
  source(1, first);
  source(2, second);
  EXPECT_EQ(first, second);
  EXPECT_LT((first - a).cwiseAbs().maxCoeff(), 1e-4f);

  steady_clock_source clock;
  scheduler_config cfg;
  cfg.publish_period = 0.002;  // fast ticks: a 40 ms chunk budget
  chunk_scheduler sched(source, clock, cfg);
  sched.start(true);
  int rows = 0, new_chunks = 0, rearms = 0;
  // Generous wall-time limit: on a loaded machine the inference thread may be starved long enough
  // for the stale hold to run out; then the fault is re-armed and the run goes on (timing is not
  // what this test checks: the hand-off and the chunks' content are).
  const double t_end = clock.now() + 20.0;
  while (rows < 100 && clock.now() < t_end) {
    const tick_result r = sched.tick();
    if (r.what == kind::row || r.what == kind::stale) {
      ++rows;
      new_chunks += r.new_chunk;
      EXPECT_NEAR((*r.chunk)(r.row, 0), a(r.row, 0), 1e-4f);
    } else if (r.what == kind::hold) {
      sched.rearm();
      ++rearms;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  sched.stop();
  EXPECT_EQ(rows, 100);
  EXPECT_GE(new_chunks, 3);
  if (rearms > 0) std::printf("(%d re-arms after a starved inference thread)\n", rearms);
  EXPECT_EQ(sched.report().bad_chunks, 0u);
}

}  // namespace
