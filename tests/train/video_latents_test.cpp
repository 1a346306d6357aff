// SPDX-License-Identifier: BSD-3-Clause
// The video latents of a window (train/video_latents.hpp) against the closed form written out here
// (per-frame encodes of the pixel map, averaged in the VAE's causal groups), their errors, and the
// trainer's video path (train/trainer.hpp, options.video_encoder): samples of episodes with frames
// carry the 3-frame grid, the video loss is computed and the video expert trains.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "error_of.hpp"
#include "tiny_mot.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/train/trainer.hpp"

namespace {

using namespace wbwam;
using wbwam::test::error_of;
namespace fs = std::filesystem;

model::patch_encoder_config encoder_config(index_t size = 16) {
  model::patch_encoder_config c;
  c.height = c.width = size;
  c.patch = 4;
  c.latent_channels = 48;
  return c;
}

/// An episode of `rows` rows with one frame per `stride` rows of size×size pseudo-random pixels and
/// identity camera poses; body + root + hands annotated.
data::episode video_episode(const std::string& name, index_t rows, index_t stride, std::uint64_t seed,
                            index_t size = 16, const std::string& source = "video_body_hand") {
  data::episode e;
  e.name = name;
  e.source = source;
  e.text = "touch the red ball with the left hand";
  e.fps = 20;
  e.rows = data::episode::table::Zero(rows, data::row_dim);
  e.mask = data::episode::mask_table::Zero(rows, data::row_dim);
  for (index_t t = 0; t < rows; ++t)
    for (index_t d = 0; d < 72; ++d) {
      e.rows(t, d) = static_cast<float>(0.2 * std::sin(0.1 * double(t) + 0.3 * double(d) + double(seed)));
      e.mask(t, d) = 1;
    }
  auto& v = e.video;
  v.frames = (rows - 1) / stride + 1;
  v.height = v.width = size;
  v.row_stride = stride;
  pcg32 g(seed);
  v.pixels.resize(v.bytes());
  for (auto& p : v.pixels) p = static_cast<std::uint8_t>(g() & 0xffu);
  for (index_t f = 0; f < v.frames; ++f)
    for (float c : {0.0f, 0.0f, 1.2f, 1.0f, 0.0f, 0.0f, 0.0f}) v.camera.push_back(c);
  return e;
}

/// Frame f of `e` as the encoder's input [H, W·3]: byte / 127.5 − 1, computed in double.
nn::matrix<double> frame_input(const data::episode& e, index_t f) {
  const index_t h = e.video.height, w = e.video.width * 3;
  nn::matrix<double> x(h, w);
  for (index_t i = 0; i < h; ++i)
    for (index_t j = 0; j < w; ++j)
      x(i, j) = double(e.video.pixels[static_cast<std::size_t>((f * h + i) * w + j)]) / 127.5 - 1.0;
  return x;
}

TEST(VideoLatents, ShapeArithmetic) {
  const model::patch_latent_encoder<double> enc(encoder_config(32));
  const auto g = train::window_latent_grid(enc);
  EXPECT_EQ(g.frames, 3);  // (9 − 1)/4 + 1
  EXPECT_EQ(g.height, 8);  // 32 / 4: one token per patch
  EXPECT_EQ(g.width, 8);
  EXPECT_EQ(g.tokens(), 192);
}

TEST(VideoLatents, CausalGroupsOfTheWindowFramesAgainstPerFrameEncodes) {
  const model::patch_latent_encoder<double> enc(encoder_config());
  const auto e = video_episode("v", 61, 4, 7);  // 16 frames, rows 0, 4, …, 60
  const index_t tpf = enc.tokens_per_frame();
  nn::matrix<double> lat(3 * tpf, 48), scratch;
  for (index_t k : {index_t(0), index_t(8), index_t(44)}) {
    train::encode_window_video(enc, e, k, scratch, lat);
    // The window's frames k/4 + j, j = 0 … 8, clamped to the last frame (15).
    auto frame = [&](index_t j) { return std::min<index_t>(k / 4 + j, 15); };
    nn::matrix<double> want(tpf, 48), one(tpf, 48);
    enc.encode_frame(frame_input(e, frame(0)), want);
    EXPECT_LT((lat.topRows(tpf) - want).cwiseAbs().maxCoeff(), 1e-12) << "k " << k;
    for (index_t t = 1; t <= 2; ++t) {
      want.setZero();
      for (index_t j = 4 * t - 3; j <= 4 * t; ++j) {
        enc.encode_frame(frame_input(e, frame(j)), one);
        want += one / 4.0;
      }
      EXPECT_LT((lat.middleRows(t * tpf, tpf) - want).cwiseAbs().maxCoeff(), 1e-12) << "k " << k << " t " << t;
    }
  }
  // Latent frame 0 decodes back to frame 0's bytes exactly (4 × 4 RGB tiles: E is invertible).
  train::encode_window_video(enc, e, 8, scratch, lat);
  std::vector<std::uint8_t> rgb(16 * 16 * 3);
  train::decode_latent_frame(enc, lat.topRows(tpf), scratch, rgb);
  for (std::size_t i = 0; i < rgb.size(); ++i) ASSERT_EQ(rgb[i], e.video.pixels[2 * rgb.size() + i]) << i;
}

TEST(VideoLatents, ErrorsNameTheEpisodeAndTheField) {
  const model::patch_latent_encoder<double> enc(encoder_config());
  nn::matrix<double> lat(48, 48), scratch;
  const auto e = video_episode("v", 41, 4, 1);
  EXPECT_NE(error_of([&] { train::encode_window_video(enc, e, 2, scratch, lat); })
                .find("episode 'v' field 'video': the window at row 2 has no frame"),
            std::string::npos);
  auto none = e;
  none.video = {};
  EXPECT_NE(error_of([&] { train::encode_window_video(enc, none, 0, scratch, lat); }).find("needs video frames"),
            std::string::npos);
  const auto small = video_episode("s", 41, 4, 1, 8);
  EXPECT_NE(error_of([&] { train::encode_window_video(enc, small, 0, scratch, lat); })
                .find("episode 's' field 'video': frames of 8 x 8, the latent encoder expects 16 x 16"),
            std::string::npos);
  nn::matrix<double> wrong(32, 48);
  EXPECT_NE(error_of([&] { train::encode_window_video(enc, e, 0, scratch, wrong); })
                .find("the latent buffer is [32, 48], the encoder's grid needs [48, 48]"),
            std::string::npos);
  model::mot_config m = wbwam::test::tiny_mot_config(96);
  EXPECT_NE(error_of([&] { train::check_video_encoder(enc, m, "here"); }).find("model's latent_channels is 3"),
            std::string::npos);
}

model::mot_config video_model() {
  model::mot_config c = wbwam::test::tiny_mot_config(96);
  c.proprio_dim = 96;
  c.latent_channels = 48;
  return c;
}

train::stage_config video_stage(long steps) {
  train::stage_config c = train::reference_stage_config(train::stage_kind::pretrain);
  c.steps = steps;
  c.batch_size = 4;
  c.checkpoint_interval = 0;
  c.log_interval = 1000;
  c.optimizer.lr = 1e-3;
  c.fk_loss.enabled = false;
  c.sources = {{"video_body_hand", 1.0}};
  return c;
}

std::string fresh_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("wbwam_video_latents_test_" + name);
  fs::remove_all(p);
  return p.string();
}

TEST(TrainerVideo, SamplesCarryTheLatentGridAndTheVideoExpertTrains) {
  const std::vector<data::episode> eps{video_episode("a", 45, 4, 3), video_episode("b", 49, 4, 4)};
  train::trainer_options o;
  o.progress = nullptr;
  o.window_stride = 4;
  o.video_encoder = encoder_config();
  train::trainer<float> t(video_stage(3), video_model(), eps, fresh_dir("on"), o);
  const auto& patch = t.parameters().get("video.patch_embedding.weight").value;
  const nn::matrix<float> before = patch;
  for (int i = 0; i < 3; ++i) {
    const auto r = t.step();
    EXPECT_TRUE(std::isfinite(r.video));
    EXPECT_GT(r.video, 0.0);
  }
  EXPECT_GT((t.parameters().get("video.patch_embedding.weight").value - before).cwiseAbs().maxCoeff(), 0.0f);
  // Without the encoder the same episodes train the actions alone.
  o.video_encoder.reset();
  train::trainer<float> off(video_stage(1), video_model(), eps, fresh_dir("off"), o);
  EXPECT_EQ(off.step().video, 0.0);
}

TEST(TrainerVideo, RefusesWindowsWithoutFramesAndAMismatchedEncoder) {
  const std::vector<data::episode> eps{video_episode("a", 45, 4, 3)};
  train::trainer_options o;
  o.progress = nullptr;
  o.window_stride = 2;
  o.video_encoder = encoder_config();
  const std::string m = error_of([&] { train::trainer<float> t(video_stage(1), video_model(), eps, fresh_dir("e1"), o); });
  EXPECT_NE(m.find("episode 'a' field 'video.row_stride'"), std::string::npos) << m;
  o.window_stride = 4;
  auto small = video_model();
  small.latent_channels = 12;
  const std::string m2 = error_of([&] { train::trainer<float> t(video_stage(1), small, eps, fresh_dir("e2"), o); });
  EXPECT_NE(m2.find("options.video_encoder"), std::string::npos) << m2;
  EXPECT_NE(m2.find("latent_channels is 12"), std::string::npos) << m2;
}

}  // namespace

namespace {

TEST(TrainerVideo, StageOneMixtureWithItsThreeRealSources) {
  // The Stage I preset's 3 : 1 : 1 over video + body + hand, video + hand (body and root masked) and
  // text + body: every source has data, the two video sources carry frames.
  std::vector<data::episode> eps{video_episode("vbh", 45, 4, 3), video_episode("vh", 45, 4, 4, 16, "video_hand")};
  eps[1].mask.leftCols(32).setZero();  // body and root masked
  auto tb = video_episode("tb", 45, 4, 5, 16, "text_body");
  tb.video = {};
  tb.mask.middleCols(32, 40).setZero();
  eps.push_back(tb);
  train::stage_config c = train::reference_stage_config(train::stage_kind::pretrain);
  ASSERT_EQ(c.sources.size(), 3u);
  EXPECT_EQ(c.sources.at("video_body_hand"), 3.0);
  EXPECT_EQ(c.sources.at("video_hand"), 1.0);
  EXPECT_EQ(c.sources.at("text_body"), 1.0);
  c.steps = 2;
  c.batch_size = 8;
  c.checkpoint_interval = 0;
  c.log_interval = 1000;
  c.fk_loss.enabled = false;
  train::trainer_options o;
  o.progress = nullptr;
  o.window_stride = 4;
  o.video_encoder = encoder_config();
  train::trainer<float> t(c, video_model(), eps, fresh_dir("stage1"), o);
  for (int i = 0; i < 2; ++i) {
    const auto r = t.step();
    EXPECT_GT(r.video, 0.0);
    EXPECT_TRUE(std::isfinite(r.action));
  }
  // Without the video_hand data the preset's source is empty: refused, naming it.
  eps.erase(eps.begin() + 1);
  const std::string m = error_of([&] { train::trainer<float> t2(c, video_model(), eps, fresh_dir("stage1b"), o); });
  EXPECT_NE(m.find("video_hand"), std::string::npos) << m;
}

}  // namespace
