// SPDX-License-Identifier: BSD-3-Clause
// Structural parameter transfer: aligned-corner interpolation in closed form, and a checkpoint
// round trip through safetensors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "../nn/gradcheck.hpp"
#include "wbwam/model/param_transfer.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::mat;

TEST(Interpolation, LinearTensorStaysLinearWithAlignedCorners) {
  // f(i, j, k) = 2 + 3i − 0.5j + 0.25k on [5, 9, 2] → [3, 4, 2]: aligned corners sample the source at
  // i·(5−1)/(3−1) = 2i and j·(9−1)/(4−1) = 8j/3, so the result is f(2i, 8j/3, k) exactly.
  const std::vector<index_t> from{5, 9, 2}, to{3, 4, 2};
  std::vector<double> v;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 9; ++j)
      for (int k = 0; k < 2; ++k) v.push_back(2 + 3.0 * i - 0.5 * j + 0.25 * k);
  const auto out = interpolate_aligned_corners(v, from, to);
  ASSERT_EQ(out.size(), 24u);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 2; ++k)
        EXPECT_NEAR(out[static_cast<std::size_t>((i * 4 + j) * 2 + k)],
                    2 + 3.0 * (2 * i) - 0.5 * (8.0 * j / 3) + 0.25 * k, 1e-12);
  // Corners are kept for any function; a single output entry takes the first input entry.
  const std::vector<double> sq{0, 1, 4, 9, 16};
  const auto r = interpolate_aligned_corners(sq, {5}, {2});
  EXPECT_EQ(r[0], 0.0);
  EXPECT_EQ(r[1], 16.0);
  EXPECT_EQ(interpolate_aligned_corners(sq, {5}, {1})[0], 0.0);
  // Upsampling by aligned corners: 5 → 9 puts the originals at even positions, midpoints between.
  const auto up = interpolate_aligned_corners(sq, {5}, {9});
  EXPECT_EQ(up[4], 4.0);
  EXPECT_EQ(up[3], 2.5);
  EXPECT_THROW(interpolate_aligned_corners(sq, {5}, {2, 2}), wbwam::error);
  EXPECT_THROW(interpolate_aligned_corners(sq, {4}, {2}), wbwam::error);
}

TEST(Transfer, VideoCheckpointInitialisesTheActionBackbone) {
  mot_config cfg;
  cfg.video_dim = 12;
  cfg.video_ffn = 20;
  cfg.action_dim = 4;
  cfg.action_ffn = 8;
  cfg.heads = 2;
  cfg.head_dim = 6;
  cfg.layers = 2;
  cfg.latent_channels = 3;
  cfg.action_channels = 5;
  cfg.proprio_dim = 5;
  cfg.text_dim = 7;
  cfg.freq_dim = 8;
  // A "video expert checkpoint": a MoT whose video tensors are the source.
  nn::parameter_registry<float> video_reg;
  const mot<float> video_net(video_reg, cfg);
  pcg32 g(110);
  video_net.init_default(g);
  for (auto& p : video_reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols()).cast<float>();
  // Hand-checkable sources: values linear in the indices survive aligned-corner interpolation exactly.
  auto& ffn2 = video_reg.get("video.blocks.1.ffn.2.weight");  // [12, 20] -> [4, 8]
  for (index_t r = 0; r < 12; ++r)
    for (index_t c = 0; c < 20; ++c) ffn2.value(r, c) = static_cast<float>(r + 0.5 * c);
  auto& tbias = video_reg.get("video.time_projection.1.bias");  // [72] -> [24]
  for (index_t i = 0; i < 72; ++i) tbias.value(0, i) = static_cast<float>(2 * i + 1);
  const std::string in = ::testing::TempDir() + "wbwam_transfer_in.safetensors";
  const std::string out = ::testing::TempDir() + "wbwam_transfer_out.safetensors";
  io::save_safetensors(in, video_reg, {{"model_config", "video expert"}});

  pcg32 init(111);
  transfer_checkpoint(in, out, cfg, init);
  nn::parameter_registry<float> reg;
  const mot<float> net(reg, cfg);
  const auto meta = io::load_safetensors(out, reg);
  EXPECT_EQ(meta.at("model_config"), "video expert");
  EXPECT_NE(meta.at("wbwam.init").find("alpha=sqrt(n_src/n_dst)"), std::string::npos);

  // The same random init the transfer started from, to check what was left alone.
  nn::parameter_registry<float> fresh;
  const mot<float> fresh_net(fresh, cfg);
  pcg32 init2(111);
  fresh_net.init_default(init2);

  const double alpha = std::sqrt(3.0);
  auto source = [&](const std::string& name) {
    const auto& p = video_reg.get(name);
    return std::vector<double>(p.value.data(), p.value.data() + p.value.size());
  };
  auto expect_transfer = [&](const std::string& action_name, const std::string& video_name, double scale) {
    const auto& a = reg.get(action_name);
    const auto expect = interpolate_aligned_corners(source(video_name), video_reg.get(video_name).shape, a.shape);
    for (index_t i = 0; i < a.value.size(); ++i)
      ASSERT_NEAR(a.value.data()[i], scale * expect[static_cast<std::size_t>(i)], 1e-5)
          << action_name << "[" << i << "]";
  };
  // The reference (`preprocess_action_dit_backbone.py`): α = sqrt(n_src / n_dst) of the last dim, only for
  // tensors with >= 2 dims whose last dim was resized. q: [12, 12] → [12, 4]: × sqrt(12/4).
  // o: [12, 12] → [4, 12]: first dim only, no α. ffn.2: [12, 20] → [4, 8]: × sqrt(20/8), not sqrt(12/4).
  expect_transfer("action.blocks.1.self_attn.q.weight", "video.blocks.1.self_attn.q.weight", alpha);
  expect_transfer("action.blocks.0.self_attn.o.weight", "video.blocks.0.self_attn.o.weight", 1.0);
  expect_transfer("action.blocks.0.ffn.0.weight", "video.blocks.0.ffn.0.weight", alpha);
  expect_transfer("action.blocks.0.ffn.2.weight", "video.blocks.0.ffn.2.weight", std::sqrt(2.5));
  expect_transfer("action.blocks.0.modulation", "video.blocks.0.modulation", alpha);  // {1, 6, D}: 3-D
  expect_transfer("action.time_embedding.0.weight", "video.time_embedding.0.weight", 1.0);
  expect_transfer("action.time_projection.1.weight", "video.time_projection.1.weight", alpha);
  // 1-D tensors are interpolated but never scaled: biases, norm weights and biases, the time projection's bias.
  expect_transfer("action.text_embedding.2.bias", "video.text_embedding.2.bias", 1.0);
  expect_transfer("action.time_projection.1.bias", "video.time_projection.1.bias", 1.0);
  expect_transfer("action.blocks.0.norm3.weight", "video.blocks.0.norm3.weight", 1.0);
  expect_transfer("action.blocks.1.norm3.bias", "video.blocks.1.norm3.bias", 1.0);
  expect_transfer("action.blocks.0.ffn.0.bias", "video.blocks.0.ffn.0.bias", 1.0);

  // By hand. ffn.2 source W[r][c] = r + c/2 on [12, 20]; target [4, 8] samples r = i·11/3, c = j·19/7:
  // W'[i][j] = sqrt(20/8)·(11i/3 + 19j/14). E.g. W'[1][2] = sqrt(2.5)·(11/3 + 19/7) = 10.08917…
  const auto& f2 = reg.get("action.blocks.1.ffn.2.weight");
  ASSERT_EQ(f2.value.rows(), 4);
  ASSERT_EQ(f2.value.cols(), 8);
  EXPECT_NEAR(f2.value(0, 0), 0.0, 1e-6);
  EXPECT_NEAR(f2.value(1, 2), std::sqrt(2.5) * (11.0 / 3 + 19.0 / 7), 1e-5);
  EXPECT_NEAR(f2.value(3, 7), std::sqrt(2.5) * (11.0 + 9.5), 1e-5);
  EXPECT_NEAR(f2.value(1, 2), 10.08917, 1e-4);
  // time_projection.1.bias b[i] = 2i + 1 on [72] → [24] (the 6·D axis interpolated naively, as the
  // reference does): b'[k] = 2·(71k/23) + 1, no α. b'[23] = 143, b'[1] = 7.1739…
  const auto& tb = reg.get("action.time_projection.1.bias");
  ASSERT_EQ(tb.value.cols(), 24);
  EXPECT_NEAR(tb.value(0, 0), 1.0, 1e-6);
  EXPECT_NEAR(tb.value(0, 1), 2.0 * 71.0 / 23.0 + 1.0, 1e-5);
  EXPECT_NEAR(tb.value(0, 23), 143.0, 1e-4);

  // transfer_alpha by hand, and alpha scaling off keeps the interpolated values.
  EXPECT_EQ(transfer_alpha({12}, {4}), 1.0);
  EXPECT_EQ(transfer_alpha({12, 12}, {4, 12}), 1.0);
  EXPECT_DOUBLE_EQ(transfer_alpha({12, 12}, {12, 4}), std::sqrt(3.0));
  EXPECT_DOUBLE_EQ(transfer_alpha({4, 8}, {4, 16}), std::sqrt(0.5));  // a grown last dim: α < 1
  EXPECT_DOUBLE_EQ(transfer_alpha({1, 6, 12}, {1, 6, 4}), std::sqrt(3.0));
  {
    const auto file = io::safetensors_file::read(in);
    nn::parameter_registry<float> plain;
    const mot<float> plain_net(plain, cfg);
    transfer_options no_alpha;
    no_alpha.alpha_scaling = false;
    (void)transfer_video_to_action(file, plain, no_alpha);
    EXPECT_NEAR(plain.get("action.blocks.1.ffn.2.weight").value(1, 2), 11.0 / 3 + 19.0 / 7, 1e-5);
  }
  // The video expert is copied; the action input/output projections and the proprio encoder keep their init.
  EXPECT_EQ((reg.get("video.blocks.1.ffn.2.weight").value - video_reg.get("video.blocks.1.ffn.2.weight").value)
                .cwiseAbs()
                .maxCoeff(),
            0.0f);
  for (const char* keep : {"action.action_embedding.weight", "action.head.weight", "proprio_embedding.weight"})
    EXPECT_EQ((reg.get(keep).value - fresh.get(keep).value).cwiseAbs().maxCoeff(), 0.0f) << keep;

  // A source without the backbone tensors is rejected, naming what is missing.
  nn::parameter_registry<float> partial;
  partial.add("video.patch_embedding.weight", {cfg.video_dim, cfg.latent_channels});
  io::save_safetensors(in, partial);
  pcg32 init3(112);
  try {
    transfer_checkpoint(in, out, cfg, init3);
    ADD_FAILURE() << "accepted a checkpoint without the backbone";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("needs source tensor 'video."), std::string::npos) << e.what();
  }
  std::remove(in.c_str());
  std::remove(out.c_str());
}
