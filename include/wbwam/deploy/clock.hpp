// SPDX-License-Identifier: BSD-3-Clause
// Injectable monotonic clocks (ecosystem-reliability.md B1: "use a fake monotonic clock, so tests of
// overruns and late inference are deterministic"). Time is double seconds since an arbitrary epoch.
#pragma once

#include <atomic>
#include <chrono>
#include <concepts>
#include <thread>

namespace wbwam::deploy {

/// `c.now()` -> seconds (monotonic); `c.sleep_until(t)` returns at or after time t.
template <class C>
concept Clock = requires(C& c, double t) {
  { c.now() } -> std::convertible_to<double>;
  c.sleep_until(t);
};

/// std::chrono::steady_clock.
struct steady_clock_source {
  double now() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  }
  void sleep_until(double t) const {
    std::this_thread::sleep_until(std::chrono::steady_clock::time_point(
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(t))));
  }
};

/// A manual clock: time moves only by advance()/set(), and sleep_until() jumps to its target (so a
/// loop on a fake clock runs as fast as the CPU allows). Thread-safe (atomic), lock-free.
class fake_clock {
 public:
  explicit fake_clock(double t0 = 0.0) : t_(t0) {}
  double now() const { return t_.load(std::memory_order_acquire); }
  void set(double t) { t_.store(t, std::memory_order_release); }
  void advance(double dt) { set(now() + dt); }
  void sleep_until(double t) {
    if (t > now()) set(t);
  }

 private:
  std::atomic<double> t_;
};

static_assert(Clock<steady_clock_source>);
static_assert(Clock<fake_clock>);

}  // namespace wbwam::deploy
