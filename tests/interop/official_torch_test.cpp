// SPDX-License-Identifier: BSD-3-Clause
// wbwam against a PyTorch miniature of the official WB-WAM module tree (official_miniature.py):
// the miniature's checkpoint (.pt, as WBWAM.save_checkpoint writes it) is converted by
// tools/pt_to_safetensors.py, imported, and the joint forward compared with the miniature's
// official-style forward (Conv3d patches, unpatchified head output); wbwam's export is converted
// back and loaded by the miniature with load_state_dict(strict=True), every tensor bit for bit.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "wbwam/interop/official.hpp"
#include "wbwam/model/inference.hpp"

using namespace wbwam;

namespace {

const std::string dir = WBWAM_INTEROP_DIR;
const std::string py = WBWAM_TORCH_PYTHON;

nlohmann::json miniature_config() {
  // The official `model` section's keys (training/configs/model/wbwam_optional_idm.yaml), small.
  return nlohmann::json::parse(R"({"model": {
    "proprio_dim": 4, "tokenizer_max_len": 3,
    "video_dit_config": {"has_image_input": false, "patch_size": [1, 2, 2], "in_dim": 3, "hidden_dim": 16,
      "ffn_dim": 24, "freq_dim": 8, "text_dim": 6, "out_dim": 3, "num_heads": 2, "attn_head_dim": 8,
      "num_layers": 2, "eps": 1e-06, "seperated_timestep": true, "fuse_vae_embedding_in_latents": true,
      "action_conditioned": false, "action_dim": 5, "video_attention_mask_mode": "first_frame_causal"},
    "action_dit_config": {"action_dim": 5, "hidden_dim": 12, "ffn_dim": 20, "num_heads": 2, "attn_head_dim": 8,
      "num_layers": 2, "text_dim": 6, "freq_dim": 8, "eps": 1e-06}}})");
}

bool run(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << cmd;
  return rc == 0;
}

nn::matrix<double> read(const io::safetensors_file& f, const std::string& name, index_t rows, index_t cols) {
  const auto& t = f.tensor(name);
  EXPECT_EQ(static_cast<index_t>(t.numel()), rows * cols) << name;
  nn::matrix<double> m(rows, cols);
  f.copy_values(t, m.data());
  return m;
}

double rel_err(const nn::matrix<double>& a, const nn::matrix<double>& b) {
  const double scale = std::max(a.cwiseAbs().maxCoeff(), b.cwiseAbs().maxCoeff());
  return (a - b).cwiseAbs().maxCoeff() / scale;
}

template <class Scalar>
struct imported {
  nn::parameter_registry<Scalar> reg;
  interop::official_config cfg;
  std::optional<model::mot<Scalar>> net;
};

template <class Scalar>
void import_into(imported<Scalar>& m, const std::string& path) {
  const auto file = io::safetensors_file::read(path);
  m.cfg = interop::official_config_of(file);
  m.net.emplace(m.reg, interop::to_mot_config(m.cfg));
  interop::import_official(file, m.cfg, m.reg);
}

template <class Scalar>
void forward(const imported<Scalar>& m,
             const io::safetensors_file& in,
             nn::matrix<double>& v_video,
             nn::matrix<double>& v_action) {
  const index_t C = 3, T = 3, H = 4, W = 4, ta = 4, L = 3;
  const model::video_grid grid{T, H / 2, W / 2};
  const nn::matrix<Scalar> lat = read(in, "latents", C, T * H * W).cast<Scalar>();
  const nn::matrix<Scalar> act = read(in, "action", ta, 5).cast<Scalar>();
  const nn::matrix<Scalar> text = read(in, "text", L, 6).cast<Scalar>();
  const nn::matrix<Scalar> prop = read(in, "proprio", 1, 4).cast<Scalar>();
  const auto t = read(in, "t", 1, 2);
  const auto mask = model::make_joint_mask(grid, ta, model::action_video_access::first_frame);
  const auto tokens = interop::patchify<Scalar>(m.cfg, lat, T, H, W);
  typename model::mot<Scalar>::workspace ws;
  nn::matrix<Scalar> vv(grid.tokens(), m.cfg.patch_features()), va(ta, 5);
  m.net->forward(ws, {tokens, grid, t(0, 0), act, t(0, 1), text, prop, &mask}, vv, va);
  v_video = interop::unpatchify<Scalar>(m.cfg, vv, T, H, W).template cast<double>();
  v_action = va.template cast<double>();
}

// wbwam's 20-step first-frame inference (model/inference.hpp) of frame 0, noise ~ pcg32(seed).
template <class Scalar>
nn::matrix<double> infer(const imported<Scalar>& m, const io::safetensors_file& in, std::uint64_t seed) {
  const index_t C = 3, T = 3, H = 4, W = 4;
  const nn::matrix<Scalar> lat = read(in, "latents", C, T * H * W).cast<Scalar>();
  const nn::matrix<Scalar> frame0_lat = lat.leftCols(H * W);
  const nn::matrix<Scalar> text = read(in, "text", 3, 6).cast<Scalar>();
  const nn::matrix<Scalar> prop = read(in, "proprio", 1, 4).cast<Scalar>();
  const auto frame0 = interop::patchify<Scalar>(m.cfg, frame0_lat, 1, H, W);
  model::inference_engine<Scalar> engine(*m.net);
  model::inference_options opt;  // 20 steps, shift 5
  opt.seed = seed;
  model::inference_result<Scalar> out;
  engine.run(model::inference_mode::first_frame, {frame0, {T, H / 2, W / 2}, text, prop, 4}, opt, out);
  return out.action.template cast<double>();
}

}  // namespace

TEST(InteropTorch, ImportsTheOfficialMiniatureForwardAndExportsItBitForBit) {
  const std::string cfg_path = dir + "/miniature_config.json", inputs = dir + "/miniature_inputs.safetensors",
                    payload = dir + "/miniature_step.pt", outputs = dir + "/miniature_outputs.safetensors",
                    ckpt = dir + "/miniature_step.safetensors", exported = dir + "/exported.safetensors",
                    exported_pt = dir + "/exported.pt";
  std::ofstream(cfg_path) << miniature_config().dump(2);
  // Inputs: latents in the official [C, T, H, W] layout (flattened per channel), a joint mask with
  // first-frame access (model/masks.hpp, the layout of the official first_frame_causal mask).
  {
    const index_t C = 3, T = 3, H = 4, W = 4, ta = 4;
    nn::parameter_registry<double> bag;
    pcg32 g(11);
    const auto rnd = [&](const std::string& name, index_t r, index_t c) {
      auto& p = bag.add(name, {r, c});
      for (index_t i = 0; i < p.value.size(); ++i) p.value.data()[i] = standard_normal(g);
    };
    rnd("latents", C, T * H * W);
    rnd("action", ta, 5);
    rnd("text", 3, 6);
    rnd("proprio", 1, 4);
    bag.add("t", {1, 2}).value << 700.0, 300.0;
    bag.add("grid", {1, 3}).value << T, H, W;
    bag.add("infer", {1, 2}).value << 20, 5.0;  // inference_options defaults: 20 steps, shift 5
    auto& noise = bag.add("noise", {ta, 5});    // what model::inference draws for seed 3 (fill_standard_normal)
    pcg32 gn(3);
    for (index_t t = 0; t < ta; ++t)
      for (index_t d = 0; d < 5; ++d) noise.value(t, d) = standard_normal(gn);
    const auto mask = model::make_joint_mask({T, H / 2, W / 2}, ta, model::action_video_access::first_frame);
    bag.add("mask", {mask.rows(), mask.cols()}).value = mask.cast<double>();
    io::save_safetensors(inputs, bag, {}, io::dtype::f64);
  }
  const std::string script = WBWAM_MINIATURE_SCRIPT, conv = WBWAM_CONVERT_SCRIPT;
  ASSERT_TRUE(run(py + " " + script + " make " + cfg_path + " " + inputs + " " + payload + " " + outputs));
  ASSERT_TRUE(run(py + " " + conv + " " + payload + " " + ckpt + " --config " + cfg_path));

  imported<float> f32;
  imported<double> f64;
  import_into(f32, ckpt);
  import_into(f64, ckpt);
  EXPECT_EQ(f32.cfg.text_len, 3);
  // The shapes alone give the same sizes (with the head count, which no shape holds).
  const auto file = io::safetensors_file::read(ckpt);
  auto inferred = interop::infer_official_config(file, 2);
  inferred.text_len = f32.cfg.text_len;
  EXPECT_EQ(interop::official_config_to_json(inferred), interop::official_config_to_json(f32.cfg));

  const auto in = io::safetensors_file::read(inputs);
  const auto ref = io::safetensors_file::read(outputs);
  const auto ref_v = read(ref, "v_video", 3, 48), ref_a = read(ref, "v_action", 4, 5);
  ASSERT_GT(ref_v.cwiseAbs().maxCoeff(), 0.1);
  ASSERT_GT(ref_a.cwiseAbs().maxCoeff(), 0.1);
  nn::matrix<double> vv, va;
  forward(f64, in, vv, va);
  EXPECT_LT(rel_err(vv, ref_v), 1e-10);
  EXPECT_LT(rel_err(va, ref_a), 1e-10);
  forward(f32, in, vv, va);
  EXPECT_LT(rel_err(vv, ref_v), 1e-5);
  EXPECT_LT(rel_err(va, ref_a), 1e-5);

  // The 20-step first-frame inference from the same noise.
  const auto ref_chunk = read(ref, "chunk", 4, 5);
  ASSERT_GT(ref_chunk.cwiseAbs().maxCoeff(), 0.1);
  EXPECT_LT(rel_err(infer(f64, in, 3), ref_chunk), 1e-9);
  EXPECT_LT(rel_err(infer(f32, in, 3), ref_chunk), 1e-5);

  // Export back; the miniature loads it strictly and finds every tensor equal to its own.
  interop::export_official(exported, f32.reg, f32.cfg);
  ASSERT_TRUE(run(py + " " + conv + " --reverse " + exported + " " + exported_pt));
  ASSERT_TRUE(run(py + " " + script + " check " + cfg_path + " " + payload + " " + exported_pt));
}
