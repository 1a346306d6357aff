// SPDX-License-Identifier: BSD-3-Clause
// The trainer (train/trainer.hpp) and its checkpoints (train/checkpoint.hpp) on the tiny MoT and a
// handful of hand-made episodes: the loss falls on a trivially learnable set, a resumed run is bit
// for bit the uninterrupted one (weights, moments, log), and bad checkpoints are refused.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "error_of.hpp"
#include "tiny_episodes.hpp"
#include "tiny_mot.hpp"
#include "wbwam/train/trainer.hpp"

namespace {

using namespace wbwam;
using wbwam::test::error_of;
namespace fs = std::filesystem;

// tests/train/tiny_episodes.hpp; `still`: one pose per episode, the chunk a function of the instruction.
std::vector<data::episode> tiny_episodes(bool still = false) { return test::tiny_episodes({.still = still}); }

model::mot_config tiny_model() {
  model::mot_config c = wbwam::test::tiny_mot_config(96);
  c.proprio_dim = 96;
  return c;
}

train::stage_config tiny_config(long steps, bool fk) {
  train::stage_config c = train::reference_stage_config(train::stage_kind::posttrain);
  c.steps = steps;
  c.batch_size = 4;
  c.checkpoint_interval = 3;
  c.log_interval = 1000;
  c.optimizer.lr = 3e-3;
  c.fk_loss.enabled = fk;
  c.sources = {{"robot", 1.0}};
  return c;
}

train::trainer_options quiet() {
  train::trainer_options o;
  o.progress = nullptr;
  return o;
}

std::string fresh_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("wbwam_trainer_test_" + name);
  fs::remove_all(p);
  return p.string();
}

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::vector<char>& b) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(b.data(), static_cast<std::streamsize>(b.size()));
}

bool bitwise_equal(const nn::matrix<float>& a, const nn::matrix<float>& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(float) * static_cast<std::size_t>(a.size())) == 0;
}

std::vector<nn::matrix<float>> snapshot(const train::trainer<float>& t) {
  std::vector<nn::matrix<float>> v;
  for (const auto& p : t.parameters()) v.push_back(p.value);
  return v;
}

TEST(Trainer, LossFallsOnALearnableSet) {
  auto cfg = tiny_config(60, false);
  cfg.batch_size = 8;
  model::mot_config m = tiny_model();  // a wider action expert than the gradient-check MoT
  m.action_dim = 32;
  m.action_ffn = 64;
  train::trainer<float> t(cfg, m, tiny_episodes(true), fresh_dir("loss"), quiet());
  // The probe: the mean loss over the batches and flow draws of steps 1000..1019 (never trained on
  // as such), before and after 60 steps.
  auto probe = [&] {
    double sum = 0;
    for (long s = 1000; s < 1020; ++s) sum += t.probe_loss(s).action / 20;
    return sum;
  };
  const double before = probe();
  EXPECT_EQ(t.probe_loss(1000).action, t.probe_loss(1000).action);  // deterministic
  for (int i = 0; i < 60; ++i) {
    const train::step_result r = t.step();
    ASSERT_TRUE(std::isfinite(r.action));
    EXPECT_EQ(r.video, 0.0);  // no video in these samples
  }
  const double after = probe();
  EXPECT_LT(after, 0.7 * before) << "probe action loss before: " << before << ", after 60 steps: " << after;
}

TEST(Trainer, ResumeIsBitIdenticalToAnUninterruptedRun) {
  const auto cfg = tiny_config(6, true);  // with the Stage III FK term
  const std::string da = fresh_dir("resume_a"), db = fresh_dir("resume_b");
  train::trainer<float> a(cfg, tiny_model(), tiny_episodes(), da, quiet());
  EXPECT_EQ(a.run(100), 6);  // bounded by the stage's steps
  EXPECT_TRUE(fs::exists(a.checkpoint_path(3)) && fs::exists(a.checkpoint_path(6)));
  EXPECT_TRUE(fs::exists(fs::path(da) / "loss.svg"));
  {
    train::trainer<float> b(cfg, tiny_model(), tiny_episodes(), db, quiet());
    EXPECT_EQ(b.run(3), 3);
  }
  train::trainer<float> c(train::trainer<float>::resume_from{db + "/checkpoint_00000003.safetensors"},
                          tiny_episodes(), db, quiet());
  EXPECT_EQ(c.step_count(), 3);
  EXPECT_EQ(c.run(3), 3);
  const auto wa = snapshot(a), wc = snapshot(c);
  ASSERT_EQ(wa.size(), wc.size());
  for (std::size_t i = 0; i < wa.size(); ++i)
    EXPECT_TRUE(bitwise_equal(wa[i], wc[i])) << "parameter " << a.parameters()[i].name;
  // The final checkpoints (weights, moments, sampler, stats) are byte for byte the same, and so is the log.
  EXPECT_EQ(read_bytes(a.checkpoint_path(6)), read_bytes(c.checkpoint_path(6)));
  const auto la = train::read_csv_log(da + "/train.csv"), lc = train::read_csv_log(db + "/train.csv");
  EXPECT_EQ(la.steps, lc.steps);
  EXPECT_EQ(la.rows, lc.rows);
  EXPECT_EQ(la.steps.size(), 6u);
}

TEST(Trainer, RefusesACheckpointOfAnotherLayoutOrModelSize) {
  const std::string d = fresh_dir("refuse");
  train::trainer<float> t(tiny_config(3, false), tiny_model(), tiny_episodes(), d, quiet());
  t.run(3);
  const std::string ckpt = t.checkpoint_path(3);
  // Another layout: rename it in the header (same length, so the offsets stay valid).
  auto bytes = read_bytes(ckpt);
  std::string header(bytes.begin(), bytes.begin() + 8 + static_cast<long>(std::min<std::size_t>(bytes.size() - 8, 1 << 20)));
  for (std::size_t at = header.find("\"g1_wuji\""); at != std::string::npos; at = header.find("\"g1_wuji\"", at + 1))
    bytes[at + 7] = 'X';
  const std::string other = d + "/other_layout.safetensors";
  write_bytes(other, bytes);
  EXPECT_NE(error_of([&] { train::trainer<float> r(train::trainer<float>::resume_from{other}, tiny_episodes(), d, quiet()); })
                .find("the file was made for layout 'g1_wujX'"),
            std::string::npos);
  // Another model size: refused naming the field, nothing changed.
  model::mot_config bigger = tiny_model();
  bigger.action_dim = 12;
  bigger.action_ffn = 9;
  train::trainer<float> u(tiny_config(3, false), bigger, tiny_episodes(), fresh_dir("refuse_u"), quiet());
  const auto before = snapshot(u);
  const std::string msg = error_of([&] { u.load_checkpoint(ckpt); });
  EXPECT_NE(msg.find("'action_dim'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("12"), std::string::npos) << msg;
  EXPECT_EQ(u.step_count(), 0);
  const auto after = snapshot(u);
  for (std::size_t i = 0; i < before.size(); ++i) EXPECT_TRUE(bitwise_equal(before[i], after[i]));
  // Another stage configuration (a different learning rate) is refused too.
  auto cfg = tiny_config(3, false);
  cfg.optimizer.lr = 1e-4;
  train::trainer<float> v(cfg, tiny_model(), tiny_episodes(), fresh_dir("refuse_v"), quiet());
  EXPECT_NE(error_of([&] { v.load_checkpoint(ckpt); }).find("stage configuration differs"), std::string::npos);
}

TEST(Trainer, RefusesToResumeOnOtherData) {
  const std::string d = fresh_dir("other_data");
  train::trainer<float> t(tiny_config(3, false), tiny_model(), tiny_episodes(), d, quiet());
  t.run(3);
  auto fewer = tiny_episodes();
  fewer.pop_back();  // 2 episodes: the source has fewer windows than the sampler's state
  const std::string msg = error_of([&] {
    train::trainer<float> r(train::trainer<float>::resume_from{t.checkpoint_path(3)}, fewer, d, quiet());
  });
  EXPECT_NE(msg.find("mixture_sampler::restore: source 0 is 'robot'"), std::string::npos) << msg;
}

TEST(Trainer, RefusesATruncatedCheckpoint) {
  const std::string d = fresh_dir("truncated");
  train::trainer<float> t(tiny_config(3, false), tiny_model(), tiny_episodes(), d, quiet());
  t.run(3);
  auto bytes = read_bytes(t.checkpoint_path(3));
  train::trainer<float> u(tiny_config(3, false), tiny_model(), tiny_episodes(), fresh_dir("truncated_u"), quiet());
  const auto before = snapshot(u);
  for (const std::size_t keep : {bytes.size() - 4, bytes.size() / 2, std::size_t(12)}) {
    const std::string cut = d + "/cut.safetensors";
    write_bytes(cut, std::vector<char>(bytes.begin(), bytes.begin() + static_cast<long>(keep)));
    const std::string msg = error_of([&] { u.load_checkpoint(cut); });
    EXPECT_NE(msg.find("safetensors"), std::string::npos) << keep << ": " << msg;
  }
  EXPECT_EQ(u.step_count(), 0);
  const auto after = snapshot(u);
  for (std::size_t i = 0; i < before.size(); ++i) EXPECT_TRUE(bitwise_equal(before[i], after[i]));
}

TEST(Trainer, LeavesNoHalfWrittenFileOnError) {
  const std::string d = fresh_dir("no_partial");
  train::trainer<float> t(tiny_config(3, false), tiny_model(), tiny_episodes(), d, quiet());
  t.run(3);
  const std::string ckpt = t.checkpoint_path(3);
  const auto good = read_bytes(ckpt);
  t.parameters()[0].value(0, 0) = std::nanf("");  // a NaN weight: refused before anything is written
  EXPECT_NE(error_of([&] { t.save_checkpoint(ckpt); }).find("NaN"), std::string::npos);
  EXPECT_EQ(read_bytes(ckpt), good);  // the previous checkpoint is intact
  t.parameters()[0].value(0, 0) = 0.0f;
  EXPECT_NE(error_of([&] { t.save_checkpoint(d + "/missing/ckpt.safetensors"); }).find("does not exist"),
            std::string::npos);
  for (const auto& e : fs::recursive_directory_iterator(d))
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
  EXPECT_FALSE(fs::exists(d + "/missing"));
}

}  // namespace
