// SPDX-License-Identifier: BSD-3-Clause
// The 500 Hz command writer's period error under load, per sleep strategy (docs/deploy.md):
//   sleep_until     std::this_thread::sleep_until to the absolute deadline, normal class (before)
//   nanosleep       clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME), 1 ns timer slack
//   nanosleep+spin  the same to deadline − spin, then a spin on the clock
//   +fifo           the same, the thread SCHED_FIFO (priority 80)
//   +fifo+pin       and pinned to the last CPU (the load thread is pinned to CPU 0)
// Each runs `--seconds` (default 5) of the writer's real work per cycle (command_writer::step:
// interpolation, limits, LowCmd_ packing and CRC), fed a 50 Hz target, while an inference-like
// load thread (a dense 96-wide MLP field through 20 Euler steps, back to back) runs on CPU 0.
// Prints the period error p50 / p99 / max, overruns and execution p99 with the load average.
// Usage: bench_deploy_writer_timing [--seconds S] [--spin-us U] [--no-load]
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "wbwam/core/random.hpp"
#include "wbwam/deploy.hpp"
#include "wbwam/deploy/realtime.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using namespace wbwam::deploy;
using B = wbwam::eigen_backend<float>;

std::string loadavg() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a + " " + b + " " + c;
}

// A field with the arithmetic of a small network: v = tanh(x·W1)·W2 − x over the [32, 96] chunk
// (hidden width 512; plain loops, about 6 MFLOP per evaluation).
struct mlp_field {
  static constexpr int D = 96, H = 512;
  std::vector<float> w1, w2, h;
  mlp_field() : w1(std::size_t(D * H)), w2(std::size_t(H * D)), h(std::size_t(H)) {
    wbwam::pcg32 g(1);
    for (auto& w : w1) w = float(0.1 * wbwam::standard_normal(g));
    for (auto& w : w2) w = float(0.1 * wbwam::standard_normal(g));
  }
  void operator()(B::const_view x, double, B::view v) {
    for (int r = 0; r < chunk_horizon; ++r) {
      const float* xr = x.data + r * D;
      float* vr = v.data + r * D;
      for (int j = 0; j < H; ++j) {
        float a = 0;
        for (int i = 0; i < D; ++i) a += xr[i] * w1[std::size_t(i * H + j)];
        h[std::size_t(j)] = std::tanh(a);
      }
      for (int i = 0; i < D; ++i) {
        float a = 0;
        for (int j = 0; j < H; ++j) a += h[std::size_t(j)] * w2[std::size_t(j * D + i)];
        vr[i] = a - xr[i];
      }
    }
  }
};

template <class C>
percentiles run(C clock, double seconds, const realtime_request* rt, loop_timing& timing, realtime_status& st) {
  std::atomic<bool> stop{false};
  percentiles out;
  std::thread writer_thread([&] {
    if (rt) st = make_thread_realtime(*rt);
    joint_pd_tracker<double> tracker;
    joint_targets<double> target;
    for (std::size_t k = 0; k < wbwam::g1::body_dof; ++k) target.q(Eigen::Index(k)) = wbwam::g1::default_pose_sdk[k];
    target.kp = tracker.kp();
    target.kd = tracker.kd();
    robot_state<double> s;
    s.q = target.q;
    const double t0 = clock.now();
    command_writer<double> writer(writer_config::g1_defaults(), target, s, t0);
    std::size_t cycle = 0;
    std::uint32_t sink = 0;
    run_periodic(clock, 0.002, stop, std::size_t(seconds / 0.002), [&](double t) {
      if (cycle++ % 10 == 0) {  // 50 Hz target: a slow sine on every joint
        for (std::size_t k = 0; k < wbwam::g1::body_dof; ++k)
          target.q(Eigen::Index(k)) = wbwam::g1::default_pose_sdk[k] + 0.1 * std::sin(t - t0 + 0.3 * double(k));
        writer.set_target(target, t);
      }
      s.q = writer.last_output();  // the "robot" follows the command
      writer.set_state(s, t);
      sink ^= writer.step(t).crc;
    }, timing);
    if (writer.latched()) std::fprintf(stderr, "warning: the writer latched (faults 0x%x)\n", writer.faults());
    (void)sink;
  });
  writer_thread.join();
  out = timing.period_error.summary();
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 5, spin_us = 100;
  bool load = true;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seconds") && i + 1 < argc) seconds = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--spin-us") && i + 1 < argc) spin_us = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--no-load")) load = false;
    else {
      std::fprintf(stderr, "usage: bench_deploy_writer_timing [--seconds S] [--spin-us U] [--no-load]\n");
      return 2;
    }
  }
  const unsigned cpus = std::thread::hardware_concurrency();
  std::printf("cpus %u, load average at start %s, %.1f s per strategy, inference-like load thread %s\n", cpus,
              loadavg().c_str(), seconds, load ? "on CPU 0" : "off");

  std::atomic<bool> stop_load{false};
  std::atomic<long> chunks{0};
  std::thread load_thread;
  if (load) {
    load_thread = std::thread([&] {
      make_thread_realtime({0, 0, false});
      flow_chunk_source<mlp_field> src{mlp_field{}};
      chunk_buffer out;
      while (!stop_load.load(std::memory_order_acquire)) {
        src(1, out);
        chunks.fetch_add(1, std::memory_order_relaxed);
      }
    });
  }

  const std::size_t cap = std::size_t(seconds / 0.002) + 16;
  const int last_cpu = cpus > 0 ? int(cpus) - 1 : 0;
  std::printf("%-16s %10s %10s %10s %9s %12s  %s\n", "strategy", "p50 [us]", "p99 [us]", "max [us]", "overruns",
              "exec p99[us]", "real-time status");
  auto status = [](const realtime_request* r, const realtime_status& st) {
    if (!r) return std::string("normal class");
    std::string out = r->fifo_priority > 0 ? (st.fifo ? "SCHED_FIFO " + std::to_string(r->fifo_priority)
                                                      : "SCHED_FIFO refused (errno " + std::to_string(st.fifo_errno) + ")")
                                           : std::string("normal class");
    if (r->cpu >= 0) out += st.pinned ? ", pinned to CPU " + std::to_string(r->cpu) : ", pinning refused";
    if (st.timer_slack) out += ", timer slack 1 ns";
    return out;
  };
  auto measure = [&](const char* name, auto clock, const realtime_request* r) {
    loop_timing t(cap);
    realtime_status st;
    const auto p = run(clock, seconds, r, t, st);
    std::printf("%-16s %10.1f %10.1f %10.1f %9zu %12.1f  %s\n", name, 1e6 * p.p50, 1e6 * p.p99, 1e6 * p.max,
                t.overruns, 1e6 * t.execution.summary().p99, status(r, st).c_str());
    std::fflush(stdout);
  };
  const realtime_request slack{0, -1, true}, fifo{80, -1, true}, fifo_pin{80, last_cpu, true};
  measure("sleep_until", steady_clock_source{}, nullptr);
  measure("nanosleep", precise_clock(0.0), &slack);
  measure("nanosleep+spin", precise_clock(spin_us * 1e-6), &slack);
  measure("+fifo", precise_clock(spin_us * 1e-6), &fifo);
  measure("+fifo+pin", precise_clock(spin_us * 1e-6), &fifo_pin);
  stop_load.store(true);
  if (load_thread.joinable()) load_thread.join();
  std::printf("load thread: %.1f chunks/s (20 Euler steps each); load average at end %s\n",
              double(chunks.load()) / (5 * seconds), loadavg().c_str());
  return 0;
}
