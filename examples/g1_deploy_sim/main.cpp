// SPDX-License-Identifier: BSD-3-Clause
// The deployment loop on a simulated G1, with real threads on the steady clock:
//   inference thread  chunk_scheduler's source: a flow-matching policy (20 Euler steps, seed 42)
//   control thread    50 Hz: scheduler tick at 20 Hz, bridge, joint_pd_tracker -> SPSC -> writer
//   writer thread     500 Hz: command_writer -> LowCmd_ -> the motor law on MuJoCo (the "robot"),
//                     measured state -> SPSC -> control
// The policy is any VelocityField; here the exact field of the linear path to a known reference
// chunk (a checkpoint's network plugs in the same way). The pelvis is on a weld gantry
// (deploy/mujoco_g1.hpp). Writes a JSON report (schema: docs/deploy.md) and prints `report: PATH`.
// Usage: g1_deploy_sim [--seconds S] [--out FILE.json]
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "wbwam/deploy.hpp"
#include "wbwam/deploy/mujoco_g1.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using namespace wbwam::deploy;
namespace g1 = wbwam::g1;
using json = nlohmann::json;
using B = wbwam::eigen_backend<float>;

// The reference motion every joint follows (SDK index k), as in tests/deploy/mujoco_closed_loop_test.cpp.
double q_ref(std::size_t k, double t) {
  return g1::default_pose_sdk[k] + 0.15 * std::sin(2 * M_PI * 0.5 * t + 0.3 * double(k)) * (1 - std::exp(-t / 0.3));
}

void reference_chunk(std::uint64_t id, chunk_buffer& out) {
  out.setZero();
  for (int row = 0; row < chunk_horizon; ++row) {
    const double t = double(id - 1) * 1.0 + 0.05 * row;
    for (std::size_t i = 0; i < g1::body_dof; ++i) {
      const std::size_t k = std::size_t(g1::isaaclab_from_sdk[i]);
      out(row, int(i)) = float(q_ref(k, t) - g1::default_pose_sdk[k]);
    }
  }
}

// The policy: v(x, σ) = (x − a)/σ toward the chunk a the request asks for.
struct policy_source {
  chunk_buffer target;
  struct field_t {
    const chunk_buffer* a;
    void operator()(B::const_view x, double sigma, B::view v) const {
      const float s = float(std::max(sigma, 1e-6));
      for (int i = 0; i < chunk_horizon * 96; ++i) v.data[i] = (x.data[i] - a->data()[i]) / s;
    }
  };
  flow_chunk_source<field_t> flow{field_t{&target}};
  void operator()(std::uint64_t id, chunk_buffer& out) {
    reference_chunk(id, target);
    flow(id, out);
  }
};

json series(const percentiles& p) {
  return {{"count", p.count}, {"p50", p.p50}, {"p99", p.p99}, {"max", p.max}, {"mean", p.mean}};
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 5.0;
  std::string out_path = "g1_deploy_sim_report.json";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seconds") && i + 1 < argc) seconds = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--out") && i + 1 < argc) out_path = argv[++i];
    else {
      std::fprintf(stderr, "usage: g1_deploy_sim [--seconds S] [--out FILE.json]\n");
      return 2;
    }
  }
  if (!(seconds > 0 && seconds <= 600)) {
    std::fprintf(stderr, "g1_deploy_sim: --seconds must be in (0, 600]\n");
    return 2;
  }

  mujoco_g1 sim(std::string(WBWAM_DATA_DIR) + "/robots/g1/g1_29dof_rev_1_0.xml");
  body_vector<double> q0;
  for (std::size_t k = 0; k < g1::body_dof; ++k) q0(Eigen::Index(k)) = q_ref(k, 0.0);
  sim.reset(q0);

  steady_clock_source clock;
  const double t_start = clock.now();
  policy_source source;
  chunk_scheduler sched(source, clock);
  joint_pd_tracker<double> tracker;
  joint_targets<double> hold;
  hold.q = q0;
  hold.kp = tracker.kp();
  hold.kd = tracker.kd();
  command_writer<double> writer(writer_config::g1_defaults(), hold, sim.state(), t_start);

  spsc_ring<joint_targets<double>, 8> targets;
  spsc_ring<robot_state<double>, 8> states;
  std::atomic<bool> stop{false}, scheduler_fault{false};
  std::atomic<double> row_time{0.0};  // reference time of the row being executed
  const std::size_t writer_cycles = std::size_t(seconds / 0.002);
  loop_timing writer_timing(writer_cycles + 16), control_timing(std::size_t(seconds * 50) + 16);

  // Tracking error, accumulated by the writer thread after 0.5 s.
  std::array<double, 29> joint_sq{}, joint_max{};
  long samples = 0;
  int torque_clamps = 0;
  // 13-link error: the FK-loss links (robots/g1.hpp) in the pelvis frame, measured vs reference pose.
  using Model = wbwam::robots::g1<double>;
  const Model fk_model;
  Model::data_type fk_measured(fk_model), fk_reference(fk_model);
  constexpr auto links = wbwam::robots::g1_fk_loss_frames::ids;
  std::array<double, links.size()> link_sq{}, link_max{};
  body_vector<double> q_reference;

  sched.start(true);
  std::thread control([&] {
    motion_chunk<double> motion;
    motion_window<double> window;
    bool have_window = false;
    long last_row_tick = -1;
    body_vector<double> last_command = q0;
    robot_state<double> s = sim.state();
    run_periodic(clock, 0.02, stop, std::size_t(-1), [&](double t) {
      states.pop_latest(s);
      const long row_tick = long(std::floor((t - t_start) / 0.05));
      if (row_tick != last_row_tick) {  // 20 Hz
        last_row_tick = row_tick;
        const tick_result r = sched.tick();
        if (r.what == tick_result::kind::hold) scheduler_fault.store(true, std::memory_order_release);
        if (r.what == tick_result::kind::row || r.what == tick_result::kind::stale) {
          if (r.new_chunk) chunk_to_motion(r.chunk->cast<double>(), last_command, motion);
          motion_window_of(motion, r.row, window);
          have_window = true;
          row_time.store(double(r.chunk_id - 1) * 1.0 + 0.05 * r.row, std::memory_order_release);
        }
      }
      if (have_window) {
        joint_targets<double> target;
        tracker.update(window, s, target);
        targets.push(target);
        last_command = target.q;
      }
    }, control_timing);
  });

  joint_targets<double> in;
  run_periodic(clock, 0.002, stop, writer_cycles, [&](double t) {
    if (targets.pop_latest(in)) writer.set_target(in, t);
    const robot_state<double> s = sim.state();
    writer.set_state(s, t);
    if (scheduler_fault.load(std::memory_order_acquire) && !writer.latched()) writer.raise_fault(fault_external, t);
    torque_clamps += sim.apply(writer.step(t));
    sim.step();
    states.push(sim.state());
    if (t - t_start >= 0.5) {
      const double rt = row_time.load(std::memory_order_acquire);
      const robot_state<double> now = sim.state();
      for (std::size_t k = 0; k < g1::body_dof; ++k) {
        q_reference(Eigen::Index(k)) = q_ref(k, rt);
        const double e = now.q(Eigen::Index(k)) - q_reference(Eigen::Index(k));
        joint_sq[k] += e * e;
        joint_max[k] = std::max(joint_max[k], std::abs(e));
      }
      wbwam::forward_kinematics(fk_model, fk_measured, now.q, wbwam::robots::g1_fk_loss_frames{});
      wbwam::forward_kinematics(fk_model, fk_reference, q_reference, wbwam::robots::g1_fk_loss_frames{});
      for (std::size_t l = 0; l < links.size(); ++l) {
        const double e = (wbwam::frame_pose(fk_model, fk_measured, links[l]).p -
                          wbwam::frame_pose(fk_model, fk_reference, links[l]).p).norm();
        link_sq[l] += e * e;
        link_max[l] = std::max(link_max[l], e);
      }
      ++samples;
    }
  }, writer_timing);
  stop.store(true);
  control.join();
  sched.stop();

  // The report.
  const scheduler_report sr = sched.report();
  const writer_events& ev = writer.events();
  json joints = json::object();
  double sq = 0, mx = 0;
  for (std::size_t k = 0; k < g1::body_dof; ++k) {
    const double rms = samples ? std::sqrt(joint_sq[k] / double(samples)) : 0;
    joints[std::string(g1::sdk_joint_names[k])] = {{"rms", rms}, {"max", joint_max[k]}};
    sq += joint_sq[k];
    mx = std::max(mx, joint_max[k]);
  }
  json link_json = json::object();
  double link_sq_all = 0, link_mx = 0;
  for (std::size_t l = 0; l < links.size(); ++l) {
    const std::string name(wbwam::robots::g1_spec::frames[std::size_t(links[l])].name);
    link_json[name] = {{"rms", samples ? std::sqrt(link_sq[l] / double(samples)) : 0}, {"max", link_max[l]}};
    link_sq_all += link_sq[l];
    link_mx = std::max(link_mx, link_max[l]);
  }
  json warnings = json::array();
  for (int w : sim.warnings()) warnings.push_back(w);
  json report = {
      {"simulated_seconds", sim.time()},
      {"wall_seconds", clock.now() - t_start},
      {"gantry", "pelvis welded to the world (no balance controller)"},
      {"tracking", {{"samples", samples},
                    {"joint_rms_rad", samples ? std::sqrt(sq / double(samples * 29)) : 0},
                    {"joint_max_rad", mx},
                    {"per_joint", joints},
                    {"link_rms_m", samples ? std::sqrt(link_sq_all / double(samples * long(links.size()))) : 0},
                    {"link_max_m", link_mx},
                    {"per_link", link_json}}},
      {"writer_timing_s", {{"period_error", series(writer_timing.period_error.summary())},
                           {"execution", series(writer_timing.execution.summary())},
                           {"overruns", writer_timing.overruns}}},
      {"control_timing_s", {{"period_error", series(control_timing.period_error.summary())},
                            {"execution", series(control_timing.execution.summary())},
                            {"overruns", control_timing.overruns}}},
      {"inference", {{"time_s", series(sr.inference_time)},
                     {"ratio_p99_of_1s_budget", sr.inference_ratio_p99},
                     {"delay_request_to_use_s", series(sr.delay)}}},
      {"scheduler", {{"chunks_requested", sr.chunks_requested}, {"chunks_used", sr.chunks_used},
                     {"rows_executed", sr.rows_executed}, {"stale_steps", sr.stale_steps},
                     {"hold_steps", sr.hold_steps}, {"faults", sr.faults}, {"bad_chunks", sr.bad_chunks}}},
      {"safety_events", {{"latched", writer.latched()}, {"fault_bits", writer.faults()}, {"latches", ev.latches},
                         {"non_finite_targets", ev.non_finite_targets}, {"non_finite_states", ev.non_finite_states},
                         {"command_timeouts", ev.command_timeouts}, {"state_absent", ev.state_absent},
                         {"state_late_steps", ev.state_late_steps}, {"position_clamps", ev.position_clamps},
                         {"step_limits", ev.step_limits}, {"safe_stop_steps", ev.safe_stop_steps},
                         {"torque_clamps", torque_clamps}}},
      {"mujoco_warnings", {{"total", sim.warning_count()}, {"by_kind", warnings}}},
  };
  const std::filesystem::path path(out_path);
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp);
    f << report.dump(2) << "\n";
    if (!f) {
      std::fprintf(stderr, "g1_deploy_sim: cannot write %s\n", tmp.c_str());
      return 1;
    }
  }
  std::filesystem::rename(tmp, path);
  std::printf("simulated %.2f s: joint RMS %.4f rad (max %.4f), 13-link RMS %.4f m, writer period error p99 %.1f us, inference ratio %.4f, "
              "latches %llu, MuJoCo warnings %d\n",
              sim.time(), report["tracking"]["joint_rms_rad"].get<double>(), mx,
              report["tracking"]["link_rms_m"].get<double>(),
              1e6 * writer_timing.period_error.summary().p99, sr.inference_ratio_p99,
              static_cast<unsigned long long>(ev.latches), sim.warning_count());
  std::printf("report: %s\n", std::filesystem::absolute(path).c_str());
  // Exit status: the physics must stay clean (no MuJoCo warning); timing-dependent events are reported, not judged.
  return sim.warning_count() == 0 ? 0 : 1;
}
