// SPDX-License-Identifier: BSD-3-Clause
// wbwam_train_representations: the measurement of docs/trainer.md "Action representations and
// proprio: measured" — the same Stage III run (FK term on) on the shipped G1 clips in each action
// representation and with the proprio added to the action tokens, evaluated with the library's
// evaluator on held-out windows: the first executed step's joint RMSE and the chunk's (20 executed
// steps), FK link error, against holding the chunk-start pose.
//
//   tasks   (default) the task suite (data/task_suite.hpp): trained on the robot training demos of
//           the 8 primitives, scored on the held-out demos (disjoint seeds; windows with 32 recorded
//           future rows, stride 4) and on training windows ("seen", stride 8)
//   tails   the hard benchmark: every clip's first 80 % of rows train, windows starting in its last
//           20 % (stride 4) held out
//   model   the wbwam_train miniature (action expert 64 wide, 2 layers, 2 heads × 16, text 64)
//   run     Stage III values (FK term on), batch 16, lr 1e-3, `steps` steps, training seed s
//   policy  train::policy from the final checkpoint, 20 Euler steps, the reference's seed 42
//
// Usage: wbwam_train_representations [tasks|tails] [steps] [seed ...]   (default tasks 600 1 2)
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "wbwam/data/importers.hpp"
#include "wbwam/data/task_suite.hpp"
#include "wbwam/eval/baselines.hpp"
#include "wbwam/eval/evaluate.hpp"
#include "wbwam/model/layout_config.hpp"
#include "wbwam/train/policy.hpp"
#include "wbwam/train/trainer.hpp"

using namespace wbwam;

namespace {

struct variant {
  const char* name;
  const char* representation;
  bool proprio_to_actions;
};

std::vector<eval::demo_window> windows_of(const data::episode& e, index_t first, index_t last, index_t stride) {
  std::vector<eval::demo_window> out;
  for (index_t k = std::max<index_t>(first, 1); k + 32 <= last; k += stride) {
    eval::demo_window w;
    w.previous = e.rows.row(k - 1).cast<double>();
    w.state = e.rows.row(k).cast<double>();
    w.future = e.rows.middleRows(k + 1, 32).cast<double>();
    w.text = e.text;
    out.push_back(std::move(w));
  }
  return out;
}

data::episode head_of(const data::episode& e, index_t rows) {
  data::episode h = e;
  h.rows = e.rows.topRows(rows);
  h.mask = e.mask.topRows(rows);
  return h;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string bench = argc > 1 ? argv[1] : "tasks";
    WBWAM_CHECK(bench == "tasks" || bench == "tails", "expected the benchmark tasks or tails, got '", bench, "'");
    const long steps = argc > 2 ? std::atol(argv[2]) : 600;
    std::vector<std::uint64_t> seeds;
    for (int i = 3; i < argc; ++i) seeds.push_back(std::strtoull(argv[i], nullptr, 10));
    if (seeds.empty()) seeds = {1, 2};
    data::g1_clip_import_options imp;
    imp.source = "robot";
    const std::string dir = std::string(WBWAM_DATA_DIR) + "/g1_motions";
    const auto clips = data::import_g1_clips(dir, imp);
    std::vector<data::episode> train_eps;
    std::vector<eval::demo_window> held, seen;
    if (bench == "tails") {
      const double eval_fraction = 0.2;
      for (const auto& c : clips) {
        const index_t n = c.frames(), split = static_cast<index_t>(static_cast<double>(n) * (1.0 - eval_fraction));
        train_eps.push_back(head_of(c, split));
        for (auto& w : windows_of(c, split, n - 1, 4)) held.push_back(std::move(w));
        for (auto& w : windows_of(c, 1, split - 1, 8)) seen.push_back(std::move(w));
      }
    } else {
      const auto hand = data::hand_episode(data::load_hand_csv(dir + "/hands/wuji_wave.csv"));
      const data::task_suite suite = data::make_task_suite(clips, hand);
      train_eps = suite.robot_train;
      for (const auto& e : suite.robot_held_out)
        for (auto& w : windows_of(e, 1, e.frames() - 1, 4)) held.push_back(std::move(w));
      for (const auto& e : suite.robot_train)
        for (auto& w : windows_of(e, 1, e.frames() - 1, 8)) seen.push_back(std::move(w));
    }
    std::printf("%s: %zu training episodes; %zu held-out windows, %zu seen windows; %ld steps\n", bench.c_str(),
                train_eps.size(), held.size(), seen.size(), steps);
    const model::mot_config m = model::miniature_action_config<g1_wuji_layout>();
    eval::evaluation_options eo;
    eo.samples = 1;
    eval::evaluator<> ev(eo);
    const auto hold_held = ev.evaluate(held, eval::hold_pose{}, "hold pose");
    const auto hold_seen = ev.evaluate(seen, eval::hold_pose{}, "hold pose");
    std::printf("| %-40s | %4s | %22s | %22s | %18s | %14s |\n", "run", "seed", "first step RMSE [rad]",
                "chunk joint RMSE [rad]", "FK link error [mm]", "success (held)");
    std::printf("| %-40s | %4s | %10s %11s | %10s %11s | %8s %9s | %14s |\n", "", "", "held out", "seen", "held out",
                "seen", "held", "seen", "");
    auto row = [](const char* name, const char* seed, const eval::policy_metrics& h, const eval::policy_metrics& s) {
      std::printf("| %-40s | %4s | %10.4f %11.4f | %10.4f %11.4f | %8.1f %9.1f | %14.3f |\n", name, seed,
                  h.first_step_joint_rmse_rad, s.first_step_joint_rmse_rad, h.joint_rmse_rad, s.joint_rmse_rad,
                  h.link_error_mm, s.link_error_mm, h.success_rate);
    };
    row("hold the chunk-start pose", "-", hold_held, hold_seen);
    const variant variants[] = {{"absolute (reference)", "absolute", false},
                                {"relative", "relative", false},
                                {"relative_with_absolute_vyaw", "relative_with_absolute_vyaw", false},
                                {"absolute + proprio in the action tokens", "absolute", true},
                                {"relative + proprio in the action tokens", "relative", true}};
    const std::string root = (std::filesystem::temp_directory_path() / "wbwam_train_representations").string();
    for (const variant& v : variants)
      for (const std::uint64_t seed : seeds) {
        train::stage_config c = train::reference_stage_config(train::stage_kind::posttrain);
        c.steps = steps;
        c.batch_size = 16;
        c.seed = seed;
        c.checkpoint_interval = 0;
        c.log_interval = steps;
        c.optimizer.lr = 1e-3;  // the miniature presets' rate
        c.sources = {{"robot", 1.0}};
        c.actions.representation = v.representation;
        model::mot_config mv = m;
        mv.proprio_to_actions = v.proprio_to_actions;
        train::trainer_options o;
        o.progress = nullptr;
        const std::string out = root + "/" + bench + "_" + v.representation + (v.proprio_to_actions ? "_proprio" : "") + "_" +
                                std::to_string(seed);
        std::string ckpt;
        {
          train::trainer<float> t(c, mv, train_eps, out, o);
          t.run(steps);
          ckpt = t.checkpoint_path(steps);
        }
        train::policy<float> p(ckpt);
        const auto h = ev.evaluate_sampled(held, p, v.name);
        const auto s = ev.evaluate_sampled(seen, p, v.name);
        row(v.name, std::to_string(seed).c_str(), h.single, s.single);
        std::fflush(stdout);
      }
  } catch (const wbwam::error& e) {
    std::fprintf(stderr, "wbwam_train_representations: %s\n", e.what());
    return 1;
  }
  return 0;
}
