// SPDX-License-Identifier: BSD-3-Clause
// Stage chaining (train/stages.hpp): run_stages gives exactly what the stages chained by hand give
// (the final checkpoint byte for byte), each stage starts from the previous one's final checkpoint,
// and errors name the stage.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <unistd.h>

#include "tiny_mot.hpp"
#include "wbwam/train/stages.hpp"

namespace {

using namespace wbwam;
namespace fs = std::filesystem;

std::vector<data::episode> episodes(const std::string& source, double rate) {
  std::vector<data::episode> out;
  for (int e = 0; e < 2; ++e) {
    data::episode ep;
    ep.name = source + "/" + std::to_string(e);
    ep.source = source;
    ep.text = e == 0 ? "wave" : "squat";
    ep.fps = 20;
    ep.rows = data::episode::table::Zero(40, data::row_dim);
    ep.mask = data::episode::mask_table::Zero(40, data::row_dim);
    for (index_t t = 0; t < 40; ++t)
      for (index_t d = 0; d < 32; ++d) {
        ep.rows(t, d) = static_cast<float>(0.3 * std::sin(rate * (e + 1) * double(t) + 0.37 * double(d)));
        ep.mask(t, d) = 1;
      }
    out.push_back(std::move(ep));
  }
  return out;
}

train::stage_config config(train::stage_kind k, const std::string& source, bool fk) {
  train::stage_config c = train::reference_stage_config(k);
  c.steps = 3;
  c.batch_size = 2;
  c.checkpoint_interval = 0;
  c.log_interval = 1000;
  c.optimizer.lr = 3e-3;
  c.fk_loss.enabled = fk;
  c.sources = {{source, 1.0}};
  return c;
}

std::string dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("wbwam_stages_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  return p.string();
}

std::string bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

model::mot_config tiny() {
  model::mot_config c = wbwam::test::tiny_mot_config(96);
  c.proprio_dim = 96;
  return c;
}

TEST(Stages, ChainEqualsHandChaining) {
  train::trainer_options quiet;
  quiet.progress = nullptr;
  const auto c1 = config(train::stage_kind::pretrain, "text_body", false);
  const auto c2 = config(train::stage_kind::midtrain, "pico", false);
  const auto c3 = config(train::stage_kind::posttrain, "robot", true);
  const std::string root = dir("chain"), hand = dir("hand");
  std::vector<train::stage_plan> plans{{"Stage I", c1, episodes("text_body", 0.1), root + "/s1"},
                                       {"Stage II", c2, episodes("pico", 0.2), root + "/s2"},
                                       {"Stage III", c3, episodes("robot", 0.3), root + "/s3"}};
  const auto out = train::run_stages<float>(plans, tiny(), quiet);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].initialized_from, "");
  EXPECT_EQ(out[1].initialized_from, out[0].checkpoint);
  EXPECT_EQ(out[2].initialized_from, out[1].checkpoint);
  for (const auto& o : out) {
    EXPECT_EQ(o.steps, 3);
    EXPECT_TRUE(fs::exists(o.checkpoint)) << o.checkpoint;
    EXPECT_GT(o.parameters, 0);
  }
  EXPECT_EQ(out[2].checkpoint, root + "/s3/checkpoint_00000003.safetensors");
  // The same by hand.
  std::string from;
  {
    train::trainer<float> t(c1, tiny(), episodes("text_body", 0.1), hand + "/s1", quiet);
    t.run(3);
    from = t.checkpoint_path(3);
  }
  {
    train::trainer<float> t(train::trainer<float>::initialize_from{from}, c2, tiny(), episodes("pico", 0.2),
                            hand + "/s2", quiet);
    t.run(3);
    from = t.checkpoint_path(3);
  }
  train::trainer<float> t(train::trainer<float>::initialize_from{from}, c3, tiny(), episodes("robot", 0.3), hand + "/s3",
                          quiet);
  t.run(3);
  const std::string a = bytes(out[2].checkpoint), b = bytes(t.checkpoint_path(3));
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  // Stage II did change the weights it was given (the chain is not a no-op).
  EXPECT_NE(bytes(out[0].checkpoint), bytes(out[1].checkpoint));
  fs::remove_all(root);
  fs::remove_all(hand);
}

TEST(Stages, Errors) {
  EXPECT_THROW(train::run_stages<float>({}, tiny()), wbwam::error);
  train::trainer_options quiet;
  quiet.progress = nullptr;
  // Stage II's data has a source its configuration does not weigh: the error names the stage.
  const std::string root = dir("errors");
  std::vector<train::stage_plan> plans{
      {"Stage I", config(train::stage_kind::pretrain, "text_body", false), episodes("text_body", 0.1), root + "/s1"},
      {"Stage II", config(train::stage_kind::midtrain, "pico", false), episodes("robot", 0.2), root + "/s2"}};
  try {
    train::run_stages<float>(plans, tiny(), quiet);
    ADD_FAILURE() << "expected an error";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("run_stages: Stage II: "), std::string::npos) << e.what();
  }
  fs::remove_all(root);
}

}  // namespace
