// SPDX-License-Identifier: BSD-3-Clause
// wbwam_stages — the main job (issue 11): WB-WAM's three training stages at miniature size on the
// task suite (data/task_suite.hpp), then the Stage III policy against three baselines on held-out
// demonstrations (eval/benchmark.hpp). Every piece is the library's:
//   Stage I   configs/stage1_pretrain.yaml  on the pool (the clips that are no task's source + the hand)
//   Stage II  configs/stage2_midtrain.yaml  on the PICO demonstrations, from Stage I's weights
//   Stage III configs/stage3_posttrain.yaml on the robot demonstrations with the FK loss, co-trained on the
//             PICO demonstrations (sources robot: 1, pico: 0.5; --stage3-pico-weight 0: robot only), from Stage II's
//   (train::run_stages), the trained policy (train::policy, 20 Euler steps, seed 42 and the mean of 8),
//   evaluation.json beside the checkpoints (eval/evaluation_json.hpp). Last line: "evaluation: PATH".
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "wbwam/data/importers.hpp"
#include "wbwam/data/task_suite.hpp"
#include "wbwam/eval/benchmark.hpp"
#include "wbwam/eval/episode_windows.hpp"
#include "wbwam/eval/evaluation_json.hpp"
#include "wbwam/train/policy.hpp"
#include "wbwam/train/stages.hpp"

namespace {

using namespace wbwam;

struct options {
  std::string out = "wbwam_stages_out", data = std::string(WBWAM_DATA_DIR) + "/g1_motions";
  std::string configs = WBWAM_CONFIG_DIR;
  bool quick = false;
  std::array<long, 3> steps{400, 1200, 96000};  // the presets: 400, 400, 800 (README: measured)
  std::string stage3_lr = "3e-3";  // the preset: 1e-3 (README: chosen on the validation split)
  long batch = -1, eval_stride = 4, action_dim = 64, layers = 2;
  std::string representation = "relative";  // README: measured against the reference's "absolute"
  bool proprio_to_actions = true;
  std::vector<std::string> overrides[3];
  int first_stage = 1;   // run stages first_stage..3
  std::string init;      // the checkpoint the first run stage starts from ("" = seeded)
  unsigned threads = 0;  // training threads (0: all cores)
  bool batch_tokens = true;
  double stage3_pico = 0.5;  // > 0: Stage III co-trains on the PICO demos at this weight (robot: 1; README: validation)
  std::string evaluate;  // evaluate this Stage III checkpoint, no training
  std::string eval_set = "held_out";  // held_out, validation or training
};

train::stage_config stage_config(const options& o, int s, const char* file) {
  train::stage_config c = train::load_stage_config(o.configs + "/" + file);
  // In order (a later assignment wins): the example's steps, the Stage I sources without video,
  // Stage III's checkpoint interval, the --quick sizes, the representation, Stage III's lr, --batch,
  // then --setN.
  std::vector<std::string> set;
  if (o.steps[std::size_t(s)] >= 0) set.push_back("steps=" + std::to_string(o.steps[std::size_t(s)]));
  if (s == 0) set.emplace_back("sources={text_body: 1, hand: 1}");
  if (s == 2) set.emplace_back("checkpoint_interval=12000");  // 8 checkpoints of the 96 000 steps, not 480
  if (o.quick) set.insert(set.end(), {"steps=6", "batch_size=4", "checkpoint_interval=0", "log_interval=3"});
  set.push_back("actions.representation=" + o.representation);
  if (s == 2 && !o.stage3_lr.empty()) set.push_back("optimizer.lr=" + o.stage3_lr);
  if (s == 2 && o.stage3_pico > 0) set.push_back("sources={robot: 1, pico: " + std::to_string(o.stage3_pico) + "}");
  if (o.batch > 0) set.push_back("batch_size=" + std::to_string(o.batch));
  set.insert(set.end(), o.overrides[s].begin(), o.overrides[s].end());
  train::apply_overrides(c, set);
  return c;
}

double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

int main(int argc, char** argv) {
  const auto t0 = std::chrono::steady_clock::now();
  options o;
  CLI::App app{"wbwam_stages: WB-WAM's three stages on the task suite, then the held-out evaluation (issue 11)"};
  app.option_defaults()->always_capture_default();
  app.add_option("--out", o.out, "output folder: stage1/, stage2/, stage3/ (checkpoints, train.csv, loss.svg), evaluation.json");
  app.add_option("--data", o.data, "folder with clips.csv, the G1 clips and hands/wuji_wave.csv");
  app.add_option("--configs", o.configs, "folder with the three stage presets");
  app.add_flag("--quick", o.quick,
              "a smoke run: 6 steps of batch 4 per stage, few demonstrations, a window every 20 rows (the ctest)");
  app.add_option("--stage1-steps", o.steps[0], "Stage I steps (-1: the preset's, 400)")->check(CLI::Range(-1L, 10000000L));
  app.add_option("--stage2-steps", o.steps[1], "Stage II steps (-1: the preset's, 400)")->check(CLI::Range(-1L, 10000000L));
  app.add_option("--stage3-steps", o.steps[2], "Stage III steps (-1: the preset's, 800)")->check(CLI::Range(-1L, 10000000L));
  app.add_option("--stage3-lr", o.stage3_lr, "Stage III optimizer.lr (\"\": the preset's, 1e-3)");
  app.add_option("--batch", o.batch, "batch size of every stage (-1: the presets')")->check(CLI::Range(-1L, 4096L));
  app.add_option("--set1", o.overrides[0], "override a Stage I key, key=value (repeatable)");
  app.add_option("--set2", o.overrides[1], "override a Stage II key, key=value (repeatable)");
  app.add_option("--set3", o.overrides[2], "override a Stage III key, key=value (repeatable)");
  app.add_option("--eval-stride", o.eval_stride, "held-out window starts every n rows")->check(CLI::Range(1L, 1000L));
  app.add_option("--action-dim", o.action_dim, "action expert width")->check(CLI::Range(8L, 1024L));
  app.add_option("--layers", o.layers, "MoT layers")->check(CLI::Range(1L, 16L));
  app.add_flag("--proprio-to-actions,!--no-proprio-to-actions", o.proprio_to_actions,
               "add Linear(proprio) to every action token (mot_config::proprio_to_actions)");
  app.add_option("--first-stage", o.first_stage, "run stages N..3 only (with --init: e.g. Stage III from a Stage II checkpoint)")
      ->check(CLI::Range(1, 3));
  app.add_option("--init", o.init, "checkpoint the first run stage starts from (trainer::initialize_from; \"\": seeded)");
  app.add_option("--threads", o.threads, "training threads (0: all cores)");
  app.add_option("--stage3-pico-weight", o.stage3_pico,
                 "> 0: Stage III co-trains on the PICO demonstrations too, sources {robot: 1, pico: W}; 0: robot demos only (the reference's Stage III)")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_flag("--batch-tokens,!--no-batch-tokens", o.batch_tokens,
               "each thread's samples as one [n*T]-row batch (training_config::batch_tokens), or one by one");
  app.add_option("--evaluate", o.evaluate, "evaluate this checkpoint instead of training (\"\": train the stages)");
  app.add_option("--eval-set", o.eval_set,
                 "the demonstrations evaluated: held_out (seeds 1000000+), validation (3 per task, seeds 3000000+: for "
                 "choosing training settings without looking at the held-out ones) or training (a fit check)")
      ->check(CLI::IsMember({"held_out", "validation", "training"}));
  app.add_option("--representation", o.representation, "actions.representation of every stage")
      ->check(CLI::IsMember({"absolute", "relative", "relative_with_absolute_vyaw", "absolute_with_relative_vyaw"}));
  CLI11_PARSE(app, argc, argv);
  try {
    // 1. The task suite.
    const auto clips = data::import_g1_clips(o.data);
    const auto hand = data::hand_episode(data::load_hand_csv(o.data + "/hands/wuji_wave.csv"));
    data::task_suite_options so;
    if (o.eval_set == "validation") so.robot_validation_demos = 3;
    if (o.quick) so.robot_train_demos = 2, so.robot_held_out_demos = 1, so.pico_demos = 4;
    if (o.quick && o.eval_set == "validation") so.robot_validation_demos = 1;
    data::task_suite suite = data::make_task_suite(clips, hand, so);
    std::printf("task suite: %zu tasks; %zu robot demos for training (seeds 0..%ld), %zu held out (seeds %llu..%llu), "
                "%zu PICO demos; Stage I pool of %zu episodes\n",
                suite.primitives.size(), suite.robot_train.size(), long(so.robot_train_demos - 1),
                suite.robot_held_out.size(), (unsigned long long)data::task_suite_seeds::robot_held_out,
                (unsigned long long)(data::task_suite_seeds::robot_held_out + std::uint64_t(so.robot_held_out_demos) - 1),
                suite.pico.size(), suite.pool.size());
    // Held-out and nearest-neighbour windows before the episodes move into the trainers.
    if (o.quick) o.eval_stride = 20;
    const auto& evaluated = o.eval_set == "training"     ? suite.robot_train
                            : o.eval_set == "validation" ? suite.robot_validation
                                                         : suite.robot_held_out;
    const auto held = eval::demo_windows(evaluated, 20, o.eval_stride);
    const auto training = eval::demo_windows(suite.robot_train, data::action_horizon, 1);

    // 2. The three stages.
    model::mot_config m = model::miniature_action_config<g1_wuji_layout>();  // no video: the video expert never runs
    m.action_dim = o.action_dim, m.action_ffn = 4 * o.action_dim, m.layers = o.layers;
    m.proprio_to_actions = o.proprio_to_actions;
    std::printf("model: MoT %ld layers, action expert %ld wide, no video; actions.representation %s; proprio %s\n",
                long(m.layers), long(m.action_dim), o.representation.c_str(),
                m.proprio_to_actions ? "as the context token and added to every action token" : "as the context token");
    namespace fs = std::filesystem;
    std::vector<data::episode> stage3_episodes = std::move(suite.robot_train);
    if (o.stage3_pico > 0) stage3_episodes.insert(stage3_episodes.end(), suite.pico.begin(), suite.pico.end());
    std::vector<train::stage_plan> plans{
        {"Stage I", stage_config(o, 0, "stage1_pretrain.yaml"), std::move(suite.pool), (fs::path(o.out) / "stage1").string()},
        {"Stage II", stage_config(o, 1, "stage2_midtrain.yaml"), std::move(suite.pico), (fs::path(o.out) / "stage2").string()},
        {"Stage III", stage_config(o, 2, "stage3_posttrain.yaml"), std::move(stage3_episodes),
         (fs::path(o.out) / "stage3").string()}};
    const train::eval_config ec = plans[2].config.eval;
    plans.erase(plans.begin(), plans.begin() + (o.first_stage - 1));
    train::trainer_options to;
    to.threads = o.threads;
    to.batch_tokens = o.batch_tokens;
    const auto stages = o.evaluate.empty() ? train::run_stages<float>(std::move(plans), m, to, o.init)
                                           : std::vector<train::stage_outcome>{{"(given)", o.evaluate, "", 0, 0, 0}};
    const double train_s = since(t0);

    // 3. The evaluation.
    const auto t_eval = std::chrono::steady_clock::now();
    train::policy_options po;
    po.denoise_steps = std::size_t(ec.denoise_steps);
    po.noise_scale = ec.noise_scale;
    train::policy<float> policy(stages.back().checkpoint, po);
    eval::evaluation_options eo;
    eo.executed_steps = ec.executed_steps, eo.samples = ec.samples, eo.seed = ec.seed;
    eo.success_threshold_mm = ec.success_threshold_mm;
    eval::evaluator<> ev(eo);
    const auto table = eval::evaluate_against_baselines(
        ev, held, training, policy, "Stage III policy",
        std::string(o.eval_set == "training"     ? "the training robot demonstrations (a fit check"
                    : o.eval_set == "validation" ? "validation robot demonstrations of the task suite (seeds 3000000+"
                                                 : "held-out robot demonstrations of the task suite (seeds 1000000+") +
            ", a window every " +
            std::to_string(o.eval_stride) + " rows)");
    fs::create_directories(o.out);
    const std::string json = (fs::path(o.out) / "evaluation.json").string();
    eval::write_evaluation_json(json, table);
    std::printf("\n%s\n%s\n", eval::format_table(table).c_str(), eval::format_step_table(table).c_str());
    std::printf("verdict (Stage III, seed 42): %s\n", eval::describe(eval::compare_with_baselines(table, 0)).c_str());
    std::printf("verdict (Stage III, mean of %d chunks: the policy with policy_options::samples = %d): %s\n", ec.samples,
                ec.samples,
                eval::describe(eval::compare_with_baselines(table, 1)).c_str());
    if (o.evaluate.empty())
      for (const auto& s : stages) std::printf("time: %s %.1f s (%ld steps)\n", s.name.c_str(), s.seconds, s.steps);
    std::printf("time: training %.1f s, evaluation %.1f s, total %.1f s\n", train_s, since(t_eval), since(t0));
    std::printf("evaluation: %s\n", json.c_str());
  } catch (const wbwam::error& e) {
    std::fprintf(stderr, "wbwam_stages: %s\n", e.what());
    return 1;
  }
  return 0;
}
