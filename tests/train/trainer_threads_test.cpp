// SPDX-License-Identifier: BSD-3-Clause
// trainer_options::threads (the multi-core training step, issue 14) on the tiny MoT with the FK-loss
// term: 1 and 2 threads give the same losses to float rounding, and two 2-thread runs are bit for
// bit the same (every step's losses and the final weights).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "tiny_episodes.hpp"
#include "tiny_mot.hpp"
#include "wbwam/train/trainer.hpp"

namespace {

using namespace wbwam;
namespace fs = std::filesystem;

// tests/train/tiny_episodes.hpp
std::vector<data::episode> episodes() { return test::tiny_episodes({.prefix = "threads/"}); }

struct run_result {
  std::vector<train::step_result> steps;
  std::vector<nn::matrix<float>> weights;
};

run_result run(unsigned threads, const std::string& name) {
  train::stage_config c = train::reference_stage_config(train::stage_kind::posttrain);
  c.steps = 3;
  c.batch_size = 4;
  c.checkpoint_interval = 0;
  c.log_interval = 1000;
  c.optimizer.lr = 3e-3;
  c.fk_loss.enabled = true;
  c.sources = {{"robot", 1.0}};
  model::mot_config m = test::tiny_mot_config(96);
  m.proprio_dim = 96;
  train::trainer_options o;
  o.progress = nullptr;
  o.threads = threads;
  const fs::path dir = fs::temp_directory_path() / ("wbwam_trainer_threads_" + name);
  fs::remove_all(dir);
  train::trainer<float> t(c, m, episodes(), dir.string(), o);
  run_result r;
  for (int k = 0; k < 3; ++k) r.steps.push_back(t.step());
  for (const auto& p : t.parameters()) r.weights.push_back(p.value);
  fs::remove_all(dir);
  return r;
}

}  // namespace

TEST(TrainerThreads, OneAndTwoThreadsAgreeTwoThreadsRepeat) {
  const auto one = run(1, "one"), two = run(2, "two"), again = run(2, "again");
  ASSERT_EQ(one.steps.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    // Step 0 from the same weights: rounding only. Later steps: AdamW normalises the gradients, so a
    // rounding-level difference in a near-zero gradient moves a weight by up to lr; looser there.
    const double tol = k == 0 ? 1e-5 : 1e-3;
    EXPECT_NEAR(two.steps[k].loss, one.steps[k].loss, tol * std::abs(one.steps[k].loss)) << "step " << k;
    EXPECT_NEAR(two.steps[k].fk, one.steps[k].fk, tol * std::abs(one.steps[k].fk)) << "step " << k;
    EXPECT_NEAR(two.steps[k].grad_norm, one.steps[k].grad_norm, tol * one.steps[k].grad_norm) << "step " << k;
    EXPECT_GT(one.steps[k].fk, 0.0);  // the FK term ran
    EXPECT_EQ(std::memcmp(&two.steps[k].loss, &again.steps[k].loss, sizeof(double)), 0) << "step " << k;
    EXPECT_EQ(std::memcmp(&two.steps[k].grad_norm, &again.steps[k].grad_norm, sizeof(double)), 0);
  }
  ASSERT_EQ(two.weights.size(), again.weights.size());
  for (std::size_t i = 0; i < two.weights.size(); ++i) {
    const auto& a = two.weights[i];
    const auto& b = again.weights[i];
    EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(float) * static_cast<std::size_t>(a.size())), 0) << i;
  }
}
