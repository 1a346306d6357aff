// SPDX-License-Identifier: BSD-3-Clause
// Stage configurations: the three shipped presets parse to the documented values (the reference's,
// docs/trainer.md), YAML round-trips, and bad input (unknown key, wrong type, out of range,
// duplicate key, missing file, a directory, malformed YAML, bad overrides) is an error that names
// the key, the file and the line.
#include <algorithm>
#include <array>
#include <filesystem>
#include <map>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "error_of.hpp"
#include "wbwam/train/config.hpp"

namespace {

using namespace wbwam::train;
using wbwam::test::error_of;

const std::string config_dir = WBWAM_CONFIG_DIR;

testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return testing::AssertionSuccess();
  return testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

void expect_reference_common(const stage_config& c) {
  EXPECT_EQ(c.seed, 42u);
  EXPECT_EQ(c.optimizer.beta1, 0.9);
  EXPECT_EQ(c.optimizer.beta2, 0.95);
  EXPECT_EQ(c.optimizer.weight_decay, 1e-2);
  EXPECT_TRUE(c.optimizer.decay_only_matrices);
  EXPECT_EQ(c.optimizer.grad_clip, 1.0);
  EXPECT_EQ(c.schedule.warmup_fraction, 0.05);
  EXPECT_EQ(c.schedule.lr_floor, 0.01);
  EXPECT_EQ(c.flow.time_sampler, "shifted");
  EXPECT_EQ(c.flow.shift, 5.0);
  EXPECT_EQ(c.flow.loss_weight, "gaussian_bump");
  EXPECT_EQ(c.loss.lambda_video, 1.0);
  EXPECT_EQ(c.loss.lambda_action, 1.0);
  EXPECT_EQ(c.loss.p_all_video, 0.5);
  EXPECT_TRUE(c.loss.teacher_forcing);
  EXPECT_EQ(c.loss.p_noise_cond, 0.5);
  EXPECT_EQ(c.fk_loss.weight, 0.05);
  EXPECT_EQ(c.fk_loss.position_scale, 0.3);
  EXPECT_EQ(c.fk_loss.orientation_weight, 1.0);
  EXPECT_EQ(c.fk_loss.orientation_scale, 0.4);
  EXPECT_EQ(c.fk_loss.group_weights, (std::array<double, 3>{1.0, 1.0, 1.0}));
  EXPECT_EQ(c.stats.mode, "q01/q99");
  EXPECT_TRUE(c.stats.stepwise);
  EXPECT_EQ(c.eval.seed, 42u);
  EXPECT_EQ(c.eval.denoise_steps, 20);
  EXPECT_EQ(c.eval.executed_steps, 20);
  EXPECT_EQ(c.eval.success_threshold_mm, 50.0);
  EXPECT_EQ(c.eval.noise_scale, 1.0);
  // The member defaults are the same reference values: a preset restates them.
  const stage_config ref = reference_stage_config(c.stage);
  EXPECT_EQ(c.optimizer.beta2, ref.optimizer.beta2);
  EXPECT_EQ(c.stats.downsample_rate, ref.stats.downsample_rate);
  EXPECT_EQ(c.fk_loss.enabled, ref.fk_loss.enabled);
}

TEST(TrainConfig, ShippedPresetsCarryTheReferenceValues) {
  const stage_config s1 = load_stage_config(config_dir + "/stage1_pretrain.yaml");
  const stage_config s2 = load_stage_config(config_dir + "/stage2_midtrain.yaml");
  const stage_config s3 = load_stage_config(config_dir + "/stage3_posttrain.yaml");
  EXPECT_EQ(s1.stage, stage_kind::pretrain);
  EXPECT_EQ(s2.stage, stage_kind::midtrain);
  EXPECT_EQ(s3.stage, stage_kind::posttrain);
  for (const stage_config* c : {&s1, &s2, &s3}) expect_reference_common(*c);
  EXPECT_FALSE(s1.fk_loss.enabled);
  EXPECT_FALSE(s2.fk_loss.enabled);
  EXPECT_TRUE(s3.fk_loss.enabled);
  EXPECT_EQ(s1.stats.downsample_rate, 10);
  EXPECT_EQ(s2.stats.downsample_rate, 10);
  EXPECT_EQ(s3.stats.downsample_rate, 1);
  const std::map<std::string, double> mix{{"text_body", 1.0}, {"video_body_hand", 3.0}, {"video_hand", 1.0}};
  EXPECT_EQ(s1.sources, mix);
  EXPECT_EQ(s2.sources, (std::map<std::string, double>{{"pico", 1.0}}));
  EXPECT_EQ(s3.sources, (std::map<std::string, double>{{"robot", 1.0}}));
  EXPECT_EQ(s3.steps, 800);
  EXPECT_EQ(s3.batch_size, 16);
  EXPECT_EQ(s3.optimizer.lr, 1e-3);
}

TEST(TrainConfig, MissingKeysTakeTheStageReferenceValues) {
  const stage_config c = parse_stage_config("stage: posttrain\nsteps: 5\n");
  stage_config expected = reference_stage_config(stage_kind::posttrain);
  expected.steps = 5;
  EXPECT_EQ(c, expected);
  EXPECT_EQ(c.batch_size, 16);
  EXPECT_EQ(c.optimizer.lr, 1e-4);
  EXPECT_TRUE(c.fk_loss.enabled);
  const stage_config m = parse_stage_config("stage: midtrain\nsteps: 5\n");
  EXPECT_EQ(m.batch_size, 24);
  EXPECT_EQ(m.stats.downsample_rate, 10);
  EXPECT_FALSE(m.fk_loss.enabled);
}

TEST(TrainConfig, YamlRoundTrips) {
  for (const char* f : {"stage1_pretrain.yaml", "stage2_midtrain.yaml", "stage3_posttrain.yaml"}) {
    stage_config c = load_stage_config(config_dir + "/" + f);
    c.optimizer.lr = 0.1 + 0.2;  // a number without a short decimal form
    c.eval.seed = 18446744073709551615ull;
    c.fk_loss.group_weights[2] = 0.7;
    EXPECT_EQ(parse_stage_config(to_yaml(c), "round trip"), c) << f << "\n" << to_yaml(c);
  }
}

TEST(TrainConfig, BadKeysAndValuesNameTheKeyFileAndLine) {
  const std::string head = "stage: posttrain\nsteps: 10\n";
  auto err = [&](const std::string& body) { return error_of([&] { (void)parse_stage_config(head + body, "x.yaml"); }); };
  EXPECT_TRUE(contains(err("optimizer:\n  lr: 1e-4\n  lrr: 2\n"), "config x.yaml:5:3: key 'optimizer.lrr': unknown key (known keys of 'optimizer': lr, betas,"));
  EXPECT_TRUE(contains(err("warmup: 3\n"), "config x.yaml:3:1: key 'warmup': unknown key (known top-level keys: stage, steps,"));
  EXPECT_TRUE(contains(err("batch_size: 8.5\n"), "config x.yaml:3:1: key 'batch_size': expected an integer in [1, 65536], got '8.5'"));
  EXPECT_TRUE(contains(err("batch_size: \"8\"\n"), "key 'batch_size': expected an integer in [1, 65536], got the quoted string \"8\""));
  EXPECT_TRUE(contains(err("optimizer:\n  lr: [1, 2]\n"), "config x.yaml:4:3: key 'optimizer.lr': expected a number in (0, 1], got a list"));
  EXPECT_TRUE(contains(err("optimizer:\n  lr: 5\n"), "key 'optimizer.lr': expected a number in (0, 1], got 5"));
  EXPECT_TRUE(contains(err("optimizer:\n  lr: .inf\n"), "key 'optimizer.lr': expected a number in (0, 1], got '.inf'"));
  EXPECT_TRUE(contains(err("optimizer:\n  lr: nan\n"), "key 'optimizer.lr': expected a number"));
  EXPECT_TRUE(contains(err("optimizer:\n  lr:\n"), "key 'optimizer.lr': expected a number in (0, 1], got nothing (null)"));
  EXPECT_TRUE(contains(err("optimizer:\n  betas: [0.9]\n"), "key 'optimizer.betas': expected a list of two numbers [beta1, beta2] in [0, 1), got a list of 1"));
  EXPECT_TRUE(contains(err("optimizer:\n  betas: [0.9, 1.0]\n"), "key 'optimizer.betas[1]': expected a number in [0, 1), got 1.0"));
  EXPECT_TRUE(contains(err("optimizer: 3\n"), "key 'optimizer': expected a mapping of the keys lr, betas"));
  EXPECT_TRUE(contains(err("fk_loss:\n  enabled: yes\n"), "key 'fk_loss.enabled': expected true or false, got 'yes'"));
  EXPECT_TRUE(contains(err("loss:\n  p_noise_cond: 1.5\n"), "key 'loss.p_noise_cond': expected a number in [0, 1], got 1.5"));
  EXPECT_TRUE(contains(err("schedule:\n  warmup_fraction: 1\n"), "key 'schedule.warmup_fraction': expected a number in [0, 1), got 1"));
  EXPECT_TRUE(contains(err("flow:\n  time_sampler: beta\n"), "key 'flow.time_sampler': expected one of shifted, uniform, logit_normal, got 'beta'"));
  EXPECT_TRUE(contains(err("stats:\n  mode: q02/q98\n"), "key 'stats.mode': normalization mode: expected one of raw,"));
  EXPECT_TRUE(contains(err("eval:\n  executed_steps: 33\n"), "key 'eval.executed_steps': expected an integer in [1, 32], got 33"));
  EXPECT_TRUE(contains(err("eval:\n  noise_scale: -0.5\n"), "key 'eval.noise_scale': expected a number in [0, 10], got -0.5"));
  EXPECT_TRUE(contains(err("fk_loss:\n  group_weights: {upper: 1, lower: 1}\n"), "key 'fk_loss.group_weights': missing key 'torso'"));
  EXPECT_TRUE(contains(err("fk_loss:\n  group_weights: {upper: 1, lower: 1, torso: 1, arms: 2}\n"), "key 'fk_loss.group_weights.arms': unknown key (known keys of 'fk_loss.group_weights': upper, lower, torso)"));
  EXPECT_TRUE(contains(err("fk_loss:\n  group_weights:\n    upper: 1\n    upper: 2\n"), "config x.yaml:6:5: key 'fk_loss.group_weights.upper': duplicate key"));
  EXPECT_TRUE(contains(err("fk_loss:\n  group_weights: {upper: -1, lower: 1, torso: 1}\n"), "key 'fk_loss.group_weights.upper': expected a number in [0, 1000000], got -1"));
  EXPECT_TRUE(contains(err("steps: 20\n"), "config x.yaml:3:1: key 'steps': duplicate key"));
  EXPECT_TRUE(contains(err("optimizer:\n  lr: 1e-4\n  lr: 2e-4\n"), "config x.yaml:5:3: key 'optimizer.lr': duplicate key"));
  EXPECT_TRUE(contains(err("sources:\n  a: 1\n  a: 2\n"), "config x.yaml:5:3: key 'sources.a': duplicate key"));
  EXPECT_TRUE(contains(err("sources:\n  a: 0\n"), "key 'sources.a': expected a number in (0, 1000000000], got 0"));
  EXPECT_TRUE(contains(err("sources:\n  a.b: 1\n"), "key 'sources.a.b': expected a source name of letters"));
  EXPECT_TRUE(contains(err("sources: {}\n"), "key 'sources': expected a mapping of source name to mixture weight"));
  EXPECT_TRUE(contains(err("stats:\n  mode: min/max\n"), "key 'fk_loss.enabled': the FK loss needs stats.mode q01/q99"));
  EXPECT_TRUE(contains(err("optimizer: {lr: [1, 2\n"), "config x.yaml:"));
  EXPECT_TRUE(contains(err("optimizer: {lr: [1, 2\n"), "malformed YAML"));
  EXPECT_TRUE(contains(error_of([] { (void)parse_stage_config("steps: 3\n", "y.yaml"); }), "config y.yaml: missing key 'stage'"));
  EXPECT_TRUE(contains(error_of([] { (void)parse_stage_config("stage: midtrain\n", "y.yaml"); }), "config y.yaml: missing key 'steps'"));
  EXPECT_TRUE(contains(error_of([] { (void)parse_stage_config("stage: final\nsteps: 3\n", "y.yaml"); }),
                       "config y.yaml:1:1: key 'stage': expected one of pretrain, midtrain, posttrain, got 'final'"));
  EXPECT_TRUE(contains(error_of([] { (void)parse_stage_config("", "y.yaml"); }), "got an empty document"));
  EXPECT_TRUE(contains(error_of([] { (void)parse_stage_config("- 1\n- 2\n", "y.yaml"); }), "expected a mapping of keys at the top level, got a list"));
}

TEST(TrainConfig, FilesThatAreNotThereOrNotFiles) {
  namespace fs = std::filesystem;
  EXPECT_TRUE(contains(error_of([] { (void)load_stage_config("/nonexistent/stage.yaml"); }), "config '/nonexistent/stage.yaml': no such file"));
  EXPECT_TRUE(contains(error_of([] { (void)load_stage_config(config_dir); }), "is a directory, expected a YAML file"));
  // errors inside a file carry its path and line
  const fs::path p = fs::temp_directory_path() / ("wbwam_config_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(p) << "stage: posttrain\nsteps: 10\nbatch_size: -1\n";
  EXPECT_TRUE(contains(error_of([&] { (void)load_stage_config(p.string()); }),
                       "config " + p.string() + ":3:1: key 'batch_size': expected an integer in [1, 65536], got -1"));
  fs::remove(p);
}

TEST(TrainConfig, OverridesAreValidatedTheSameWay) {
  stage_config c = load_stage_config(config_dir + "/stage3_posttrain.yaml");
  const stage_config before = c;
  apply_override(c, "optimizer.lr=2e-4");
  EXPECT_EQ(c.optimizer.lr, 2e-4);
  const std::vector<std::string> more{"optimizer.betas=[0.9, 0.99]", "fk_loss.enabled=false", "sources.pico=3",
                                      "steps=12", "eval.seed=7"};
  apply_overrides(c, more);
  EXPECT_EQ(c.optimizer.beta2, 0.99);
  EXPECT_FALSE(c.fk_loss.enabled);
  EXPECT_EQ(c.sources.at("pico"), 3.0);
  EXPECT_EQ(c.sources.at("robot"), 1.0);
  EXPECT_EQ(c.steps, 12);
  EXPECT_EQ(c.eval.seed, 7u);
  apply_override(c, "fk_loss.group_weights={upper: 2, lower: 1, torso: 0.5}");
  EXPECT_EQ(c.fk_loss.group_weights, (std::array<double, 3>{2.0, 1.0, 0.5}));
  apply_override(c, "sources={a: 1, b: 2}");
  EXPECT_EQ(c.sources, (std::map<std::string, double>{{"a", 1.0}, {"b", 2.0}}));
  stage_config d = before;
  auto err = [&](const char* a) { return error_of([&] { apply_override(d, a); }); };
  EXPECT_TRUE(contains(err("optimizer.lr=5"), "override 'optimizer.lr=5': key 'optimizer.lr': expected a number in (0, 1], got 5"));
  EXPECT_TRUE(contains(err("optimizer.lrr=1"), "override 'optimizer.lrr=1': key 'optimizer.lrr': unknown key (known keys of 'optimizer': lr,"));
  EXPECT_TRUE(contains(err("optimiser.lr=1"), "unknown key (known top-level keys: stage,"));
  EXPECT_TRUE(contains(err("steps=ten"), "key 'steps': expected an integer in [1, 1000000000], got 'ten'"));
  EXPECT_TRUE(contains(err("steps="), "key 'steps': expected an integer in [1, 1000000000], got nothing (null)"));
  EXPECT_TRUE(contains(err("lr"), "override 'lr': expected key=value"));
  EXPECT_TRUE(contains(err("stage=midtrain"), "the stage cannot be overridden"));
  EXPECT_TRUE(contains(err("optimizer=3"), "key 'optimizer': is a section; override one of its keys (lr, betas,"));
  EXPECT_TRUE(contains(err("sources.robot=-1"), "key 'sources.robot': expected a number in (0, 1000000000], got -1"));
  EXPECT_TRUE(contains(err("stats.mode=z-score"), "the FK loss needs stats.mode q01/q99"));
  EXPECT_EQ(d, before);  // a failed override changes nothing
}

TEST(TrainConfig, KeysForHelp) {
  const std::vector<std::string> keys = config_keys();
  EXPECT_EQ(keys.front(), "stage");
  EXPECT_EQ(keys.back(), "sources.<name>");
  EXPECT_NE(std::find(keys.begin(), keys.end(), "fk_loss.orientation_scale"), keys.end());
  // every key but the sources appears in the round-trip YAML of a preset
  const std::string y = to_yaml(load_stage_config(config_dir + "/stage1_pretrain.yaml"));
  for (const std::string& k : keys) {
    if (k.starts_with("sources.")) continue;
    const std::string leaf = k.substr(k.rfind('.') + 1);
    EXPECT_NE(y.find(leaf + ":"), std::string::npos) << k;
  }
}

}  // namespace
