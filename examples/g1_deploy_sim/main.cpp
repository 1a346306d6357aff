// SPDX-License-Identifier: BSD-3-Clause
// The deployment loop on a simulated G1: the library's closed loop (deploy/closed_loop.hpp: inference,
// 50 Hz control, 500 Hz writer on real threads) driving MuJoCo (deploy/mujoco_g1.hpp, pelvis on a
// weld gantry). The policy is a trainer checkpoint (--checkpoint, train::policy<float>), optionally
// guided toward the previous chunk (--guidance), or, without one, the exact flow-matching field of
// the linear path to a known reference motion (20 Euler steps from the seed-42 noise). Writes a JSON
// report (schema: docs/deploy.md) and prints `report: PATH` last. `g1_deploy_sim --help` lists the
// options.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "wbwam/deploy.hpp"
#include "wbwam/deploy/closed_loop.hpp"
#include "wbwam/deploy/mot_action_field.hpp"
#include "wbwam/deploy/mujoco_g1.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/train/policy.hpp"

namespace {

using namespace wbwam::deploy;
namespace g1 = wbwam::g1;
using json = nlohmann::json;
using B = wbwam::eigen_backend<float>;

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
  closed_loop_config loop;
  std::string out_path = "g1_deploy_sim_report.json";
  std::string checkpoint;
  bool guidance = false;
  std::size_t samples = 1;
};

// The report (schema: docs/deploy.md) of one run of the library's loop (deploy/closed_loop.hpp).
json report_json(const options& opt, const closed_loop_report& r, const mujoco_g1& sim, json policy_info,
                 const json& load_start) {
  json joints = json::object();
  for (std::size_t k = 0; k < g1::body_dof; ++k)
    joints[std::string(g1::sdk_joint_names[k])] = {{"rms", r.joint_rms_rad[k]}, {"max", r.joint_max_rad[k]}};
  json links = json::object();
  constexpr auto ids = wbwam::robots::g1_fk_loss_frames::ids;
  for (std::size_t l = 0; l < ids.size(); ++l)
    links[std::string(wbwam::robots::g1_spec::frames[std::size_t(ids[l])].name)] = {{"rms", r.link_rms_m[l]},
                                                                                    {"max", r.link_max_m[l]}};
  auto rate = [](long s, long n) { return n > 0 ? json(double(s) / double(n)) : json(nullptr); };
  json per_chunk = json::array();
  for (const auto& c : r.chunks)
    per_chunk.push_back(
        {{"chunk", c.chunk}, {"task", c.task}, {"max_link_error_m", c.max_link_error_m}, {"success", c.success}});
  json per_task = json::array();
  if (!opt.loop.tasks.empty())
    for (std::size_t k = 0; k < r.tasks.size(); ++k)
      per_task.push_back({{"task", r.tasks[k]},
                          {"windows", r.task_chunks[k]},
                          {"successes", r.task_successes[k]},
                          {"success_rate", rate(r.task_successes[k], r.task_chunks[k])}});
  json warnings = json::array();
  for (int w : sim.warnings()) warnings.push_back(w);
  const writer_events& ev = r.events;
  const scheduler_report& sr = r.scheduler;
  const bool rt = opt.loop.realtime;
  return {
      {"simulated_seconds", sim.time()},
      {"wall_seconds", r.wall_seconds},
      {"gantry", "pelvis welded to the world (no balance controller)"},
      {"policy", policy_info},
      {"tracking", {{"samples", r.samples},
                    {"joint_rms_rad", r.joint_rms_all_rad},
                    {"joint_max_rad", r.joint_max_all_rad},
                    {"per_joint", joints},
                    {"link_rms_m", r.link_rms_all_m},
                    {"link_max_m", r.link_max_all_m},
                    {"per_link", links}}},
      {"task_success", {{"threshold_m", opt.loop.success_threshold_m},
                        {"rule", "an executed chunk (after the first) succeeds when all 13 FK-loss links stay within "
                                 "threshold_m of their commanded positions (pelvis frame) at every 500 Hz sample"},
                        {"windows", long(r.chunks.size())},
                        {"successes", r.successes},
                        {"success_rate", rate(r.successes, long(r.chunks.size()))},
                        {"per_task", per_task},
                        {"per_chunk", per_chunk}}},
      {"chunk_boundaries", {{"guidance", opt.guidance},
                            {"jump_rms_rad", series(r.boundary_jump_rad)},
                            {"row_step_rms_rad", series(r.row_step_rad)}}},
      {"writer_timing_s", {{"period_error", series(r.writer_period_error_s)},
                           {"execution", series(r.writer_execution_s)},
                           {"overruns", r.writer_overruns}}},
      {"control_timing_s", {{"period_error", series(r.control_period_error_s)},
                            {"execution", series(r.control_execution_s)},
                            {"overruns", r.control_overruns}}},
      {"realtime", {{"requested", rt},
                    {"sleep", "clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) to deadline - spin, then spin"},
                    {"spin_us", opt.loop.spin_us},
                    {"writer", rt ? status_json(r.writer_request, r.writer_realtime) : json(nullptr)},
                    {"control", rt ? status_json(r.control_request, r.control_realtime) : json(nullptr)},
                    {"inference", rt ? status_json(r.inference_request, r.inference_realtime) : json(nullptr)},
                    {"load_average_start", load_start},
                    {"load_average_end", load_average()},
                    {"cpus", std::thread::hardware_concurrency()}}},
      {"inference", {{"time_s", series(sr.inference_time)},
                     {"ratio_p99_of_1s_budget", sr.inference_ratio_p99},
                     {"delay_request_to_use_s", series(sr.delay)}}},
      {"scheduler", {{"chunks_requested", sr.chunks_requested}, {"chunks_used", sr.chunks_used},
                     {"rows_executed", sr.rows_executed}, {"stale_steps", sr.stale_steps},
                     {"hold_steps", sr.hold_steps}, {"faults", sr.faults}, {"bad_chunks", sr.bad_chunks}}},
      {"safety_events", {{"latched", r.latched}, {"fault_bits", r.fault_bits}, {"latches", ev.latches},
                         {"non_finite_targets", ev.non_finite_targets}, {"non_finite_states", ev.non_finite_states},
                         {"command_timeouts", ev.command_timeouts}, {"state_absent", ev.state_absent},
                         {"state_late_steps", ev.state_late_steps}, {"position_clamps", ev.position_clamps},
                         {"step_limits", ev.step_limits}, {"safe_stop_steps", ev.safe_stop_steps},
                         {"torque_clamps", r.torque_clamps}}},
      {"mujoco_warnings", {{"total", sim.warning_count()}, {"by_kind", warnings}}},
  };
}

// Runs the loop, writes the report (a temporary file renamed into place) and prints its summary.
template <class Predictor>
int run(const options& opt, Predictor& predictor, mujoco_g1& sim, const body_vector<double>& q0, json policy_info,
        const std::function<void(json&)>& add_policy_info = {}) {
  const json load_start = load_average();
  const closed_loop_report r = run_closed_loop(predictor, sim, q0, opt.loop);
  if (add_policy_info) add_policy_info(policy_info);
  const json report = report_json(opt, r, sim, policy_info, load_start);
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
              sim.time(), r.joint_rms_all_rad, r.joint_max_all_rad, r.link_rms_all_m, r.successes, r.chunks.size(),
              1e6 * r.writer_period_error_s.p99, r.scheduler.inference_ratio_p99,
              static_cast<unsigned long long>(r.events.latches), sim.warning_count());
  std::printf("report: %s\n", std::filesystem::absolute(path).c_str());
  // Exit status: the physics must stay clean (no MuJoCo warning); timing-dependent events are reported, not judged.
  return sim.warning_count() == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  options opt;
  CLI::App app{"g1_deploy_sim: the deployment loop on a simulated G1 (MuJoCo, pelvis on a gantry); writes a JSON "
               "report (docs/deploy.md) and prints `report: PATH` last"};
  app.add_option("--seconds", opt.loop.seconds_per_task, "simulated span per task [s], in (0, 600]")
      ->capture_default_str()
      ->check(CLI::Range(1e-9, 600.0));
  app.add_option("--out", opt.out_path, "the JSON report")->capture_default_str();
  app.add_option("--checkpoint", opt.checkpoint,
                 "a trainer checkpoint (wbwam_train --out) as the policy; default: the exact field of a known "
                 "reference motion");
  app.add_option("--task", opt.loop.tasks,
                 "an instruction (repeatable, at most 32: the tasks run one after the other, --seconds each); the "
                 "report gives the task success per task");
  app.add_flag("--realtime", opt.loop.realtime,
               "SCHED_FIFO and CPU pinning for the writer, control and inference threads (reported if refused)");
  app.add_option("--spin-us", opt.loop.spin_us, "the writer's final spin before each deadline [us]")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  app.add_flag("--guidance", opt.guidance,
               "with --checkpoint: PiGDM guidance of each chunk's first rows toward the previous chunk (1 frozen + "
               "6 ramp rows, beta 5; docs/deploy.md)");
  app.add_option("--samples", opt.samples,
                 "with --checkpoint: each chunk is the mean of K sampled chunks (train::policy_options::samples; 1: "
                 "the reference's single draw; K times the denoising)")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  CLI11_PARSE(app, argc, argv);
  if (opt.samples != 1 && (opt.checkpoint.empty() || opt.guidance)) {
    std::fprintf(stderr, "g1_deploy_sim: --samples needs --checkpoint and no --guidance (a guided chunk is one draw)\n");
    return 2;
  }
  try {
    mujoco_g1 sim(std::string(WBWAM_DATA_DIR) + "/robots/g1/g1_29dof_rev_1_0.xml");
    body_vector<double> q0;
    for (std::size_t k = 0; k < g1::body_dof; ++k) q0(Eigen::Index(k)) = q_ref(k, 0.0);
    sim.reset(q0);
    if (!opt.checkpoint.empty()) {
      wbwam::train::policy_options po;
      po.samples = opt.samples;
      wbwam::train::policy<float> policy(opt.checkpoint, po);
      static_assert(StateChunkPredictor<wbwam::train::policy<float>>);
      const auto& info = policy.checkpoint();
      const json policy_info{{"kind", "checkpoint"},         {"checkpoint", opt.checkpoint},
                             {"layout", info.layout},        {"training_step", info.step},
                             {"denoise_steps", policy.options().denoise_steps}, {"samples", policy.options().samples},
                             {"guidance", opt.guidance}};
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
