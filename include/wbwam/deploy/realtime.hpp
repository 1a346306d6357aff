// SPDX-License-Identifier: BSD-3-Clause
// What a 500 Hz loop on a general-purpose Linux needs beyond a correct period grid
// (ecosystem-reliability.md B1: absolute deadlines, a real-time class, an isolated core):
//  - precise_clock: the Clock of periodic_loop.hpp on CLOCK_MONOTONIC (the clock std::steady_clock
//    reads on Linux), sleeping with clock_nanosleep(TIMER_ABSTIME) to an ABSOLUTE deadline (no
//    relative-sleep drift, no early wake-up on a signal: EINTR re-sleeps to the same deadline) until
//    `spin` before it, then spinning on the clock for the last stretch (the kernel's wake-up latency
//    and timer slack are paid before the deadline, not after);
//  - make_thread_realtime: for the calling thread, SCHED_FIFO at a priority (needs CAP_SYS_NICE or an
//    RLIMIT_RTPRIO), pinning to one CPU, and a 1 ns timer slack (PR_SET_TIMERSLACK; the default
//    50 µs is added to every sleep of a normal thread). Each step is attempted and reported, never
//    assumed: without the permission the loop runs, slower, and the report says so.
// Linux only; elsewhere precise_clock falls back to std::this_thread and nothing is made real-time.
#pragma once

#include <cerrno>
#include <chrono>
#include <thread>

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>
#include <time.h>
#endif

#include "wbwam/deploy/clock.hpp"

namespace wbwam::deploy {

/// CLOCK_MONOTONIC seconds; sleep_until(t) = absolute clock_nanosleep to t − spin, then a spin to t.
class precise_clock {
 public:
  explicit precise_clock(double spin_seconds = 50e-6) : spin_(spin_seconds < 0 ? 0 : spin_seconds) {}
  double spin() const { return spin_; }
  double now() const {
#if defined(__linux__)
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
#else
    return steady_clock_source{}.now();
#endif
  }
  void sleep_until(double t) const {
#if defined(__linux__)
    const double wake = t - spin_;
    if (wake > now()) {
      timespec ts{};
      ts.tv_sec = time_t(wake);
      ts.tv_nsec = long((wake - double(ts.tv_sec)) * 1e9);
      if (ts.tv_nsec >= 1000000000L) {
        ++ts.tv_sec;
        ts.tv_nsec -= 1000000000L;
      }
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
    }
    while (now() < t) {
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
    }
#else
    steady_clock_source{}.sleep_until(t);
#endif
  }

 private:
  double spin_;
};
static_assert(Clock<precise_clock>);

struct realtime_request {
  int fifo_priority = 0;  ///< 1..99: SCHED_FIFO at this priority; 0: keep the normal class
  int cpu = -1;           ///< ≥ 0: pin the thread to this CPU
  bool timer_slack_1ns = true;
};

/// What make_thread_realtime achieved (errno 0 = done or not asked).
struct realtime_status {
  bool fifo = false;
  int fifo_errno = 0;
  bool pinned = false;
  int pin_errno = 0;
  bool timer_slack = false;
};

/// Applies `r` to the calling thread, step by step; failures are reported, not thrown.
inline realtime_status make_thread_realtime(const realtime_request& r) {
  realtime_status s;
#if defined(__linux__)
  if (r.timer_slack_1ns) s.timer_slack = prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL) == 0;
  if (r.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(r.cpu, &set);
    s.pin_errno = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    s.pinned = s.pin_errno == 0;
  }
  if (r.fifo_priority > 0) {
    sched_param p{};
    p.sched_priority = r.fifo_priority;
    s.fifo_errno = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    s.fifo = s.fifo_errno == 0;
  }
#else
  (void)r;
  s.fifo_errno = s.pin_errno = ENOSYS;
#endif
  return s;
}

}  // namespace wbwam::deploy
