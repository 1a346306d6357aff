// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/closed_loop.hpp.
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "wbwam/config.hpp"
#include "wbwam/deploy/closed_loop.hpp"
#include "wbwam/deploy/motion_bridge.hpp"
#include "wbwam/deploy/periodic_loop.hpp"
#include "wbwam/deploy/spsc_ring.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/robots/g1.hpp"

namespace wbwam::deploy {
namespace detail {

// The chunk source on the inference thread, made real-time (`request`) on its first call.
template <class Source>
struct inference_thread_source {
  Source* src;
  bool realtime = false, first = true;
  realtime_request request;
  realtime_status status;
  void operator()(std::uint64_t id, chunk_buffer& out) {
    if (first && realtime) status = make_thread_realtime(request);
    first = false;
    (*src)(id, out);
  }
};

// The commanded joint positions of the row being executed (control → writer).
struct commanded_row {
  std::uint64_t chunk = 0;
  body_vector<double> q = body_vector<double>::Zero();
};

// One executed chunk's bookkeeping (writer thread).
struct chunk_window {
  std::uint64_t chunk = 0;
  double t_first = 0, t_last = 0;
  long samples = 0;
  bool ok = true;
  double max_link = 0;
};

inline void check_closed_loop_config(const closed_loop_config& c) {
  WBWAM_CHECK(std::isfinite(c.seconds_per_task) && c.seconds_per_task > 0 && c.seconds_per_task <= 600,
              "run_closed_loop: seconds_per_task: expected a duration in (0, 600] s, got ", c.seconds_per_task);
  WBWAM_CHECK(c.tasks.size() <= 32, "run_closed_loop: tasks: expected at most 32 instructions, got ", c.tasks.size());
  WBWAM_CHECK(std::isfinite(c.spin_us) && c.spin_us >= 0 && c.spin_us <= 1000,
              "run_closed_loop: spin_us: expected a spin in [0, 1000] us, got ", c.spin_us);
  WBWAM_CHECK(std::isfinite(c.success_threshold_m) && c.success_threshold_m > 0,
              "run_closed_loop: success_threshold_m: expected a distance > 0 m, got ", c.success_threshold_m);
  WBWAM_CHECK(std::isfinite(c.settle_s) && c.settle_s >= 0,
              "run_closed_loop: settle_s: expected a time >= 0 s, got ", c.settle_s);
}

}  // namespace detail

template <StateChunkPredictor Predictor, G1Plant Plant, TrackingController<double> Tracker>
closed_loop_report run_closed_loop(Predictor& predictor, Plant& plant, const body_vector<double>& q0,
                                   const closed_loop_config& config, Tracker tracker) {
  detail::check_closed_loop_config(config);
  WBWAM_CHECK(q0.allFinite(), "run_closed_loop: q0: expected finite joint positions");
  namespace g1 = wbwam::g1;
  const std::size_t n_tasks = std::max<std::size_t>(config.tasks.size(), 1);
  const double total_seconds = config.seconds_per_task * double(n_tasks);

  precise_clock clock(config.spin_us * 1e-6);
  const double t_start = clock.now();
  predictor_chunk_source<Predictor> source(predictor, config.tasks.empty() ? std::vector<std::string>{""} : config.tasks,
                                           plant.state());
  closed_loop_report report;
  const int last_cpu = std::max(1, int(std::thread::hardware_concurrency())) - 1;
  report.writer_request = {80, last_cpu, true};
  report.control_request = {70, last_cpu, true};
  report.inference_request = {0, 0, true};  // CPU 0, normal class
  detail::inference_thread_source<predictor_chunk_source<Predictor>> isource{&source, config.realtime, true,
                                                                             report.inference_request, {}};
  chunk_scheduler sched(isource, clock);
  joint_targets<double> hold;
  hold.q = q0;
  for (std::size_t k = 0; k < g1::body_dof; ++k) {
    hold.kp(Eigen::Index(k)) = unitree_g1_example_kp[k];
    hold.kd(Eigen::Index(k)) = unitree_g1_example_kd[k];
  }
  command_writer<double> writer(writer_config::g1_defaults(), hold, plant.state(), t_start);

  spsc_ring<joint_targets<double>, 8> targets;
  spsc_ring<robot_state<double>, 8> states;
  spsc_ring<detail::commanded_row, 8> commanded;
  std::atomic<bool> stop{false}, scheduler_fault{false};
  const std::size_t writer_cycles = std::size_t(total_seconds / 0.002);
  loop_timing writer_timing(writer_cycles + 16), control_timing(std::size_t(total_seconds * 50) + 16);
  sample_series boundary_jumps(std::size_t(total_seconds) + 16), row_steps(std::size_t(total_seconds * 20) + 16);

  // Tracking error against the commanded motion (writer thread, after settle_s).
  std::array<double, 29> joint_sq{};
  std::array<double, closed_loop_report::links> link_sq{};
  using Model = robots::g1<double>;
  const Model fk_model;
  typename Model::data_type fk_measured(fk_model), fk_reference(fk_model);
  constexpr auto links = robots::g1_fk_loss_frames::ids;
  static_assert(links.size() == closed_loop_report::links);
  std::vector<detail::chunk_window> windows;
  windows.reserve(std::size_t(total_seconds) + 8);
  detail::chunk_window current;

  sched.start(true);
  std::thread control([&] {
    if (config.realtime) report.control_realtime = make_thread_realtime(report.control_request);
    motion_chunk<double> motion;
    motion_window<double> window;
    bool have_window = false, row_started = false, chunk_started = false;
    long last_row_tick = -1;
    std::uint64_t chunk_id = 0;
    body_vector<double> last_command = q0;
    robot_state<double> s = plant.state();
    run_periodic(clock, 0.02, stop, std::size_t(-1), [&](double t) {
      states.pop_latest(s);
      const long row_tick = long(std::floor((t - t_start) / 0.05));
      if (row_tick != last_row_tick) {  // 20 Hz
        last_row_tick = row_tick;
        source.publish_state(s);
        source.set_task(std::min(int(n_tasks) - 1, int((t - t_start) / config.seconds_per_task)));
        const tick_result r = sched.tick();
        if (r.what == tick_result::kind::hold) scheduler_fault.store(true, std::memory_order_release);
        if (r.what == tick_result::kind::row || r.what == tick_result::kind::stale) {
          if (r.new_chunk) chunk_to_motion(r.chunk->template cast<double>(), last_command, motion);
          motion_window_of(motion, r.row, window);
          row_started = have_window;  // not the first row ever (that one moves from the initial pose)
          chunk_started = r.new_chunk;
          have_window = true;
          chunk_id = r.chunk_id;
        }
      }
      if (have_window) {
        joint_targets<double> target;
        tracker.update(window, s, target);
        if (row_started) {
          const double d = std::sqrt((target.q - last_command).squaredNorm() / double(g1::body_dof));
          (chunk_started ? boundary_jumps : row_steps).record(d);
          row_started = false;
        }
        targets.push(target);
        commanded.push({chunk_id, target.q});
        last_command = target.q;
      }
    }, control_timing);
  });

  if (config.realtime) report.writer_realtime = make_thread_realtime(report.writer_request);
  joint_targets<double> in;
  detail::commanded_row ref;
  bool have_ref = false;
  // A chunk counts once it ran its 20 rows (≥ 0.9 s of samples); the first chunk (the start-up
  // transition from the initial pose) never counts.
  auto close_window = [&] {
    if (current.chunk > 1 && current.samples > 0 && current.t_last - current.t_first >= 0.9 &&
        windows.size() < windows.capacity())
      windows.push_back(current);
  };
  run_periodic(clock, 0.002, stop, writer_cycles, [&](double t) {
    if (targets.pop_latest(in)) writer.set_target(in, t);
    if (commanded.pop_latest(ref)) {  // a new commanded row (50 Hz): its FK once
      have_ref = true;
      forward_kinematics(fk_model, fk_reference, ref.q, robots::g1_fk_loss_frames{});
    }
    const robot_state<double> s = plant.state();
    writer.set_state(s, t);
    if (scheduler_fault.load(std::memory_order_acquire) && !writer.latched()) writer.raise_fault(fault_external, t);
    report.torque_clamps += plant.apply(writer.step(t));
    plant.step();
    const robot_state<double> now = plant.state();
    states.push(now);
    if (have_ref && t - t_start >= config.settle_s) {
      for (std::size_t k = 0; k < g1::body_dof; ++k) {
        const double e = now.q(Eigen::Index(k)) - ref.q(Eigen::Index(k));
        joint_sq[k] += e * e;
        report.joint_max_rad[k] = std::max(report.joint_max_rad[k], std::abs(e));
      }
      forward_kinematics(fk_model, fk_measured, now.q, robots::g1_fk_loss_frames{});
      if (ref.chunk != current.chunk) {
        close_window();
        current = detail::chunk_window{ref.chunk, t, t, 0, true, 0.0};
      }
      for (std::size_t l = 0; l < links.size(); ++l) {
        const double e =
            (frame_pose(fk_model, fk_measured, links[l]).p - frame_pose(fk_model, fk_reference, links[l]).p).norm();
        link_sq[l] += e * e;
        report.link_max_m[l] = std::max(report.link_max_m[l], e);
        if (e > config.success_threshold_m) current.ok = false;
        current.max_link = std::max(current.max_link, e);
      }
      current.t_last = t;
      ++current.samples;
      ++report.samples;
    }
  }, writer_timing);
  close_window();
  stop.store(true);
  control.join();
  sched.stop();
  report.wall_seconds = clock.now() - t_start;

  // The statistics (off the real-time path: these allocate).
  const double n = double(std::max(report.samples, 1L));
  double sq = 0, lsq = 0;
  for (std::size_t k = 0; k < g1::body_dof; ++k) {
    report.joint_rms_rad[k] = std::sqrt(joint_sq[k] / n);
    report.joint_max_all_rad = std::max(report.joint_max_all_rad, report.joint_max_rad[k]);
    sq += joint_sq[k];
  }
  for (std::size_t l = 0; l < links.size(); ++l) {
    report.link_rms_m[l] = std::sqrt(link_sq[l] / n);
    report.link_max_all_m = std::max(report.link_max_all_m, report.link_max_m[l]);
    lsq += link_sq[l];
  }
  report.joint_rms_all_rad = std::sqrt(sq / (n * double(g1::body_dof)));
  report.link_rms_all_m = std::sqrt(lsq / (n * double(links.size())));
  report.tasks = source.tasks();
  report.task_chunks.assign(report.tasks.size(), 0);
  report.task_successes.assign(report.tasks.size(), 0);
  for (const auto& w : windows) {
    const int task = source.task_of(w.chunk);
    report.chunks.push_back({w.chunk, task, w.max_link, w.ok});
    report.successes += w.ok;
    if (task >= 0 && std::size_t(task) < report.tasks.size()) {
      ++report.task_chunks[std::size_t(task)];
      report.task_successes[std::size_t(task)] += w.ok;
    }
  }
  report.boundary_jump_rad = boundary_jumps.summary();
  report.row_step_rad = row_steps.summary();
  report.writer_period_error_s = writer_timing.period_error.summary();
  report.writer_execution_s = writer_timing.execution.summary();
  report.writer_overruns = writer_timing.overruns;
  report.control_period_error_s = control_timing.period_error.summary();
  report.control_execution_s = control_timing.execution.summary();
  report.control_overruns = control_timing.overruns;
  report.inference_realtime = isource.status;
  report.scheduler = sched.report();
  report.events = writer.events();
  report.latched = writer.latched();
  report.fault_bits = writer.faults();
  return report;
}

}  // namespace wbwam::deploy
