// SPDX-License-Identifier: BSD-3-Clause
// The deployment loop on a simulated G1, with real threads on the monotonic clock:
//   inference thread  chunk_scheduler's source: a StateChunkPredictor fed the live state row and the
//                     active task's instruction, seed 42 (deploy/predictor_chunk_source.hpp)
//   control thread    50 Hz: scheduler tick at 20 Hz, bridge, joint_pd_tracker -> SPSC -> writer
//   writer thread     500 Hz: command_writer -> LowCmd_ -> the motor law on MuJoCo (the "robot"),
//                     measured state -> SPSC -> control
// The policy is a trainer checkpoint (--checkpoint, train::policy<float>) or, without one, the exact
// flow-matching field of the linear path to a known reference chunk (20 Euler steps from the seed-42
// noise). The pelvis is on a weld gantry (deploy/mujoco_g1.hpp). Writes a JSON report (schema:
// docs/deploy.md) and prints `report: PATH` last.
// Usage: g1_deploy_sim [--seconds S] [--out FILE.json] [--checkpoint PATH] [--task TEXT]...
//                      [--realtime] [--spin-us U] [--guidance]
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "wbwam/deploy.hpp"
#include "wbwam/deploy/mot_action_field.hpp"
#include "wbwam/deploy/mujoco_g1.hpp"
#include "wbwam/deploy/predictor_chunk_source.hpp"
#include "wbwam/deploy/realtime.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/train/policy.hpp"

namespace {

using namespace wbwam::deploy;
namespace g1 = wbwam::g1;
using json = nlohmann::json;
using B = wbwam::eigen_backend<float>;

// Task success (docs/deploy.md): the eval protocol's threshold (docs/eval.md, 50 mm): an executed
// chunk succeeds when every one of the 13 FK-loss links stays within it of its commanded position at
// every writer sample of the chunk.
constexpr double success_threshold_m = 0.050;

// The reference motion every joint follows (SDK index k), as in tests/deploy/mujoco_closed_loop_test.cpp.
double q_ref(std::size_t k, double t) {
  return g1::default_pose_sdk[k] + 0.15 * std::sin(2 * M_PI * 0.5 * t + 0.3 * double(k)) * (1 - std::exp(-t / 0.3));
}

void reference_chunk(std::uint64_t n, chunk_buffer& out) {
  out.setZero();
  for (int row = 0; row < chunk_horizon; ++row) {
    const double t = double(n - 1) * 1.0 + 0.05 * row;
    for (std::size_t i = 0; i < g1::body_dof; ++i) {
      const std::size_t k = std::size_t(g1::isaaclab_from_sdk[i]);
      out(row, int(i)) = float(q_ref(k, t) - g1::default_pose_sdk[k]);
    }
  }
}

// Without a checkpoint: a StateChunkPredictor whose n-th call samples (20 Euler steps, the seed's
// noise) the exact field v(x, σ) = (x − a)/σ toward the n-th reference chunk a. It ignores the state
// and the instruction (a trained network reads both).
struct reference_predictor {
  chunk_buffer target = chunk_buffer::Zero();
  struct field_t {
    const chunk_buffer* a;
    void operator()(B::const_view x, double sigma, B::view v) const {
      const float s = float(std::max(sigma, 1e-6));
      for (int i = 0; i < chunk_horizon * 96; ++i) v.data[i] = (x.data[i] - a->data()[i]) / s;
    }
  };
  std::uint64_t calls = 0;
  chunk_buffer x = chunk_buffer::Zero();
  std::unique_ptr<flow_chunk_source<field_t>> flow;
  void predict(const Eigen::Ref<const Eigen::RowVectorXd>&, std::string_view, std::uint64_t seed, Eigen::MatrixXd& c) {
    if (!flow) flow = std::make_unique<flow_chunk_source<field_t>>(field_t{&target}, [](chunk_buffer&) {}, 20, 5.0, seed);
    reference_chunk(++calls, target);
    (*flow)(calls, x);
    c = x.cast<double>();
  }
};

// --guidance: the checkpoint's network sampled by guided_chunk_source (ΠGDM toward the previous
// chunk, deploy/chunk_guidance.hpp) instead of the policy's own engine, on exactly what the network
// sees there (the policy's normalized proprio and text embedding, its validity mask, the seed-42
// noise, 20 Euler steps, shift 5), then the policy's post-processing: unnormalize, decode the
// relative dims against the state (train/policy.hpp). The policy's own call runs first to prepare
// those inputs (its unguided chunk is not used).
struct guided_policy {
  struct field_ref {
    mot_action_field<float>* f;
    void operator()(B::const_view x, double sigma, B::view v) { (*f)(x, sigma, v); }
    void vjp(B::const_view e, B::view out) { f->vjp(e, out); }
  };
  wbwam::train::policy<float>& policy;
  mot_action_field<float> field;
  guided_chunk_source<field_ref> source;
  Eigen::MatrixXd unguided;
  chunk_buffer x = chunk_buffer::Zero();
  wbwam::nn::matrix<float> xn;
  // Self-check: the first chunk is not guided (no previous one), so it must reproduce the policy's
  // own chunk (its cached action steps vs the joint forward here): the largest difference.
  double first_chunk_max_diff = -1;

  guided_policy(wbwam::train::policy<float>& p, const guidance_config& c)
      : policy(p), field(p.net()), source(field_ref{&field}, c, [](chunk_buffer&) {}, p.options().denoise_steps,
                                          p.options().shift, 42) {
    WBWAM_CHECK(p.horizon() == chunk_horizon && p.action_mask().cols() == 96,
                "g1_deploy_sim --guidance: expected a policy of [32, 96] chunks, got [", p.horizon(), ", ",
                p.action_mask().cols(), "]");
    const chunk_buffer mask = p.action_mask();
    source.set_mask(mask);
  }
  guided_policy(const guided_policy&) = delete;
  void predict(const Eigen::Ref<const Eigen::RowVectorXd>& state, std::string_view text, std::uint64_t seed,
               Eigen::MatrixXd& chunk) {
    WBWAM_CHECK(seed == 42, "g1_deploy_sim --guidance: the guided source samples the seed-42 noise, got seed ", seed);
    policy.predict(state, text, seed, unguided);
    field.set_observation(policy.last_text(), policy.last_proprio());
    source(0, x);
    xn = x;
    policy.action_normalizer().unnormalize(xn);
    chunk = xn.cast<double>();
    wbwam::data::decode_actions(policy.representation(), chunk, state);
    if (first_chunk_max_diff < 0) first_chunk_max_diff = (chunk - unguided).cwiseAbs().maxCoeff();
  }
};

// The chunk source on the inference thread, pinned to CPU 0 with --realtime.
template <class Source>
struct inference_thread_source {
  Source* src;
  bool pin = false, first = true;
  realtime_status status;
  void operator()(std::uint64_t id, chunk_buffer& out) {
    if (first && pin) status = make_thread_realtime({0, 0, true});
    first = false;
    (*src)(id, out);
  }
};

json series(const percentiles& p) {
  return {{"count", p.count}, {"p50", p.p50}, {"p99", p.p99}, {"max", p.max}, {"mean", p.mean}};
}

json load_average() {
  std::ifstream f("/proc/loadavg");
  double a = -1, b = -1, c = -1;
  f >> a >> b >> c;
  return json::array({a, b, c});
}

json status_json(const realtime_request& r, const realtime_status& s) {
  return {{"sched_fifo_priority", r.fifo_priority}, {"sched_fifo", s.fifo}, {"sched_fifo_errno", s.fifo_errno},
          {"cpu", r.cpu},                           {"pinned", s.pinned},   {"pin_errno", s.pin_errno},
          {"timer_slack_1ns", s.timer_slack}};
}

struct options {
  double seconds = 5.0;  // per task
  std::string out_path = "g1_deploy_sim_report.json";
  std::string checkpoint;
  std::vector<std::string> tasks;
  bool realtime = false;
  double spin_us = 100;
  bool guidance = false;
};

// One executed chunk's success bookkeeping (writer thread).
struct chunk_window {
  std::uint64_t chunk = 0;
  double t_first = 0, t_last = 0;
  long samples = 0;
  bool ok = true;
  double max_link = 0;  // the largest 13-link error over the chunk [m]
};

// The commanded joint positions of the row being executed (control → writer).
struct commanded_row {
  std::uint64_t chunk = 0;
  body_vector<double> q = body_vector<double>::Zero();
};

template <class Predictor>
int run(const options& opt, Predictor& predictor, mujoco_g1& sim, const body_vector<double>& q0, json policy_info,
        const std::function<void(json&)>& add_policy_info = {}) {
  const std::size_t n_tasks = std::max<std::size_t>(opt.tasks.size(), 1);
  const double total_seconds = opt.seconds * double(n_tasks);
  const json load_start = load_average();

  precise_clock clock(opt.spin_us * 1e-6);
  const double t_start = clock.now();
  predictor_chunk_source<Predictor> source(predictor, opt.tasks.empty() ? std::vector<std::string>{""} : opt.tasks,
                                           sim.state());
  inference_thread_source<predictor_chunk_source<Predictor>> isource{&source, opt.realtime, true, {}};
  chunk_scheduler sched(isource, clock);
  joint_pd_tracker<double> tracker;
  joint_targets<double> hold;
  hold.q = q0;
  hold.kp = tracker.kp();
  hold.kd = tracker.kd();
  command_writer<double> writer(writer_config::g1_defaults(), hold, sim.state(), t_start);

  spsc_ring<joint_targets<double>, 8> targets;
  spsc_ring<robot_state<double>, 8> states;
  spsc_ring<commanded_row, 8> commanded;
  std::atomic<bool> stop{false}, scheduler_fault{false};
  const std::size_t writer_cycles = std::size_t(total_seconds / 0.002);
  loop_timing writer_timing(writer_cycles + 16), control_timing(std::size_t(total_seconds * 50) + 16);
  // The commanded motion's smoothness: the RMS (over the 29 joints) change of the command from one
  // executed row to the next, at chunk boundaries and inside chunks.
  sample_series boundary_jumps(std::size_t(total_seconds) + 16), row_steps(std::size_t(total_seconds * 20) + 16);
  const int last_cpu = std::max(1, int(std::thread::hardware_concurrency())) - 1;
  const realtime_request writer_rt{80, last_cpu, true}, control_rt{70, last_cpu, true};
  realtime_status writer_st, control_st;

  // Tracking error against the commanded motion, accumulated by the writer thread after 0.5 s.
  std::array<double, 29> joint_sq{}, joint_max{};
  long samples = 0;
  int torque_clamps = 0;
  // 13-link error: the FK-loss links (robots/g1.hpp) in the pelvis frame, measured vs commanded pose.
  using Model = wbwam::robots::g1<double>;
  const Model fk_model;
  Model::data_type fk_measured(fk_model), fk_reference(fk_model);
  constexpr auto links = wbwam::robots::g1_fk_loss_frames::ids;
  std::array<double, links.size()> link_sq{}, link_max{};
  // Task success per executed chunk (preallocated: no allocation in the writer loop).
  std::vector<chunk_window> windows;
  windows.reserve(std::size_t(total_seconds) + 8);
  chunk_window current;

  sched.start(true);
  std::thread control([&] {
    if (opt.realtime) control_st = make_thread_realtime(control_rt);
    motion_chunk<double> motion;
    motion_window<double> window;
    bool have_window = false, row_started = false, chunk_started = false;
    long last_row_tick = -1;
    std::uint64_t chunk_id = 0;
    body_vector<double> last_command = q0;
    robot_state<double> s = sim.state();
    run_periodic(clock, 0.02, stop, std::size_t(-1), [&](double t) {
      states.pop_latest(s);
      const long row_tick = long(std::floor((t - t_start) / 0.05));
      if (row_tick != last_row_tick) {  // 20 Hz
        last_row_tick = row_tick;
        source.publish_state(s);
        source.set_task(std::min(int(n_tasks) - 1, int((t - t_start) / opt.seconds)));
        const tick_result r = sched.tick();
        if (r.what == tick_result::kind::hold) scheduler_fault.store(true, std::memory_order_release);
        if (r.what == tick_result::kind::row || r.what == tick_result::kind::stale) {
          if (r.new_chunk) chunk_to_motion(r.chunk->cast<double>(), last_command, motion);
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

  if (opt.realtime) writer_st = make_thread_realtime(writer_rt);
  joint_targets<double> in;
  commanded_row ref;
  bool have_ref = false;
  auto close_window = [&](bool final) {
    // A chunk counts once it ran its 20 rows (≥ 0.9 s of samples); the first chunk (the start-up
    // transition from the initial pose) never counts.
    if (current.chunk > 1 && current.samples > 0 && current.t_last - current.t_first >= 0.9 &&
        windows.size() < windows.capacity())
      windows.push_back(current);
    (void)final;
  };
  run_periodic(clock, 0.002, stop, writer_cycles, [&](double t) {
    if (targets.pop_latest(in)) writer.set_target(in, t);
    if (commanded.pop_latest(ref)) have_ref = true;
    const robot_state<double> s = sim.state();
    writer.set_state(s, t);
    if (scheduler_fault.load(std::memory_order_acquire) && !writer.latched()) writer.raise_fault(fault_external, t);
    torque_clamps += sim.apply(writer.step(t));
    sim.step();
    states.push(sim.state());
    if (have_ref && t - t_start >= 0.5) {
      const robot_state<double> now = sim.state();
      for (std::size_t k = 0; k < g1::body_dof; ++k) {
        const double e = now.q(Eigen::Index(k)) - ref.q(Eigen::Index(k));
        joint_sq[k] += e * e;
        joint_max[k] = std::max(joint_max[k], std::abs(e));
      }
      wbwam::forward_kinematics(fk_model, fk_measured, now.q, wbwam::robots::g1_fk_loss_frames{});
      wbwam::forward_kinematics(fk_model, fk_reference, ref.q, wbwam::robots::g1_fk_loss_frames{});
      if (ref.chunk != current.chunk) {
        close_window(false);
        current = chunk_window{ref.chunk, t, t, 0, true, 0.0};
      }
      for (std::size_t l = 0; l < links.size(); ++l) {
        const double e = (wbwam::frame_pose(fk_model, fk_measured, links[l]).p -
                          wbwam::frame_pose(fk_model, fk_reference, links[l]).p).norm();
        link_sq[l] += e * e;
        link_max[l] = std::max(link_max[l], e);
        if (e > success_threshold_m) current.ok = false;
        current.max_link = std::max(current.max_link, e);
      }
      current.t_last = t;
      ++current.samples;
      ++samples;
    }
  }, writer_timing);
  close_window(true);
  stop.store(true);
  control.join();
  sched.stop();

  // The report.
  if (add_policy_info) add_policy_info(policy_info);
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
  // Task success, overall and per task (the task of the chunk, as the source recorded it).
  const auto& task_names = source.tasks();
  std::vector<long> task_windows(task_names.size(), 0), task_successes(task_names.size(), 0);
  long successes = 0;
  json per_chunk = json::array();
  for (const auto& w : windows) {
    successes += w.ok;
    per_chunk.push_back({{"chunk", w.chunk}, {"task", source.task_of(w.chunk)}, {"max_link_error_m", w.max_link},
                         {"success", w.ok}});
    const int k = source.task_of(w.chunk);
    if (k >= 0 && std::size_t(k) < task_names.size()) {
      ++task_windows[std::size_t(k)];
      task_successes[std::size_t(k)] += w.ok;
    }
  }
  auto rate = [](long s, long n) { return n > 0 ? json(double(s) / double(n)) : json(nullptr); };
  json per_task = json::array();
  if (!opt.tasks.empty())
    for (std::size_t k = 0; k < task_names.size(); ++k)
      per_task.push_back({{"task", task_names[k]},
                          {"windows", task_windows[k]},
                          {"successes", task_successes[k]},
                          {"success_rate", rate(task_successes[k], task_windows[k])}});
  json warnings = json::array();
  for (int w : sim.warnings()) warnings.push_back(w);
  json report = {
      {"simulated_seconds", sim.time()},
      {"wall_seconds", clock.now() - t_start},
      {"gantry", "pelvis welded to the world (no balance controller)"},
      {"policy", policy_info},
      {"tracking", {{"samples", samples},
                    {"joint_rms_rad", samples ? std::sqrt(sq / double(samples * 29)) : 0},
                    {"joint_max_rad", mx},
                    {"per_joint", joints},
                    {"link_rms_m", samples ? std::sqrt(link_sq_all / double(samples * long(links.size()))) : 0},
                    {"link_max_m", link_mx},
                    {"per_link", link_json}}},
      {"task_success", {{"threshold_m", success_threshold_m},
                        {"rule", "an executed chunk (after the first) succeeds when all 13 FK-loss links stay within "
                                 "threshold_m of their commanded positions (pelvis frame) at every 500 Hz sample"},
                        {"windows", long(windows.size())},
                        {"successes", successes},
                        {"success_rate", rate(successes, long(windows.size()))},
                        {"per_task", per_task},
                        {"per_chunk", per_chunk}}},
      {"chunk_boundaries", {{"guidance", opt.guidance},
                            {"jump_rms_rad", series(boundary_jumps.summary())},
                            {"row_step_rms_rad", series(row_steps.summary())}}},
      {"writer_timing_s", {{"period_error", series(writer_timing.period_error.summary())},
                           {"execution", series(writer_timing.execution.summary())},
                           {"overruns", writer_timing.overruns}}},
      {"control_timing_s", {{"period_error", series(control_timing.period_error.summary())},
                            {"execution", series(control_timing.execution.summary())},
                            {"overruns", control_timing.overruns}}},
      {"realtime", {{"requested", opt.realtime},
                    {"sleep", "clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) to deadline - spin, then spin"},
                    {"spin_us", opt.spin_us},
                    {"writer", opt.realtime ? status_json(writer_rt, writer_st) : json(nullptr)},
                    {"control", opt.realtime ? status_json(control_rt, control_st) : json(nullptr)},
                    {"inference", opt.realtime ? status_json({0, 0, true}, isource.status) : json(nullptr)},
                    {"load_average_start", load_start},
                    {"load_average_end", load_average()},
                    {"cpus", std::thread::hardware_concurrency()}}},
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
  const std::filesystem::path path(opt.out_path);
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
  std::printf("simulated %.2f s: joint RMS %.4f rad (max %.4f), 13-link RMS %.4f m, task success %ld/%zu, "
              "writer period error p99 %.1f us, inference ratio %.4f, latches %llu, MuJoCo warnings %d\n",
              sim.time(), report["tracking"]["joint_rms_rad"].get<double>(), mx,
              report["tracking"]["link_rms_m"].get<double>(), successes, windows.size(),
              1e6 * writer_timing.period_error.summary().p99, sr.inference_ratio_p99,
              static_cast<unsigned long long>(ev.latches), sim.warning_count());
  std::printf("report: %s\n", std::filesystem::absolute(path).c_str());
  // Exit status: the physics must stay clean (no MuJoCo warning); timing-dependent events are reported, not judged.
  return sim.warning_count() == 0 ? 0 : 1;
}

const char* usage =
    "usage: g1_deploy_sim [--seconds S] [--out FILE.json] [--checkpoint PATH] [--task TEXT]... [--realtime] "
    "[--spin-us U] [--guidance]\n"
    "  --seconds S        simulated span per task (default 5, at most 600)\n"
    "  --checkpoint PATH  a trainer checkpoint (wbwam_train --out) as the policy; default: the exact field of a\n"
    "                     known reference motion\n"
    "  --task TEXT        an instruction (repeatable: the tasks run one after the other, S seconds each); the\n"
    "                     report gives the task success per task\n"
    "  --realtime         SCHED_FIFO and CPU pinning for the writer and control threads (reported if refused)\n"
    "  --spin-us U        the writer's final spin before each deadline (default 100)\n"
    "  --guidance         with --checkpoint: PiGDM guidance of each chunk's first rows toward the previous\n"
    "                     chunk (1 frozen + 6 ramp rows, beta 5; docs/deploy.md)\n";

}  // namespace

int main(int argc, char** argv) {
  options opt;
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (!std::strcmp(argv[i], "--seconds") && has_value) opt.seconds = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--out") && has_value) opt.out_path = argv[++i];
    else if (!std::strcmp(argv[i], "--checkpoint") && has_value) opt.checkpoint = argv[++i];
    else if (!std::strcmp(argv[i], "--task") && has_value) opt.tasks.emplace_back(argv[++i]);
    else if (!std::strcmp(argv[i], "--realtime")) opt.realtime = true;
    else if (!std::strcmp(argv[i], "--guidance")) opt.guidance = true;
    else if (!std::strcmp(argv[i], "--spin-us") && has_value) opt.spin_us = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--help")) {
      std::fputs(usage, stdout);
      return 0;
    } else {
      std::fprintf(stderr, "g1_deploy_sim: unknown or incomplete argument '%s'\n%s", argv[i], usage);
      return 2;
    }
  }
  if (!(opt.seconds > 0 && opt.seconds <= 600)) {
    std::fprintf(stderr, "g1_deploy_sim: --seconds must be in (0, 600]\n");
    return 2;
  }
  if (!(opt.spin_us >= 0 && opt.spin_us <= 1000)) {
    std::fprintf(stderr, "g1_deploy_sim: --spin-us must be in [0, 1000]\n");
    return 2;
  }
  if (opt.tasks.size() > 32) {
    std::fprintf(stderr, "g1_deploy_sim: at most 32 --task\n");
    return 2;
  }
  try {
    mujoco_g1 sim(std::string(WBWAM_DATA_DIR) + "/robots/g1/g1_29dof_rev_1_0.xml");
    body_vector<double> q0;
    for (std::size_t k = 0; k < g1::body_dof; ++k) q0(Eigen::Index(k)) = q_ref(k, 0.0);
    sim.reset(q0);
    if (!opt.checkpoint.empty()) {
      wbwam::train::policy<float> policy(opt.checkpoint);
      static_assert(StateChunkPredictor<wbwam::train::policy<float>>);
      const auto& info = policy.checkpoint();
      const json policy_info{{"kind", "checkpoint"},         {"checkpoint", opt.checkpoint},
                             {"layout", info.layout},        {"training_step", info.step},
                             {"denoise_steps", policy.options().denoise_steps}, {"guidance", opt.guidance}};
      if (opt.guidance) {
        guided_policy guided(policy, guidance_config{});
        return run(opt, guided, sim, q0, policy_info,
                   [&](json& j) { j["guidance_first_chunk_max_diff"] = guided.first_chunk_max_diff; });
      }
      return run(opt, policy, sim, q0, policy_info);
    }
    if (opt.guidance) {
      std::fprintf(stderr, "g1_deploy_sim: --guidance needs --checkpoint (the reference field has no network)\n");
      return 2;
    }
    reference_predictor reference;
    return run(opt, reference, sim, q0,
               json{{"kind", "reference_field"},
                    {"note", "exact flow-matching field toward a known reference motion; ignores state and text"}});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "g1_deploy_sim: %s\n", e.what());
    return 1;
  }
}
