// SPDX-License-Identifier: BSD-3-Clause
// The whole MoT training step (forward, flow-matching loss, backward) against an independent
// PyTorch implementation with autograd (mot_torch.py): outputs, loss and every parameter gradient.
// Both sides run in double; the weights and the step's replayed draws (σ, noise, masks) pass
// through safetensors files written by wbwam's writer and read back by wbwam's reader.
#include <gtest/gtest.h>

#include <cstdlib>
#include <set>
#include <string>

#include "../nn/gradcheck.hpp"
#include "wbwam/io/safetensors.hpp"
#include "wbwam/model/training_step.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::mat;

namespace {

mot_config tiny_config() {
  mot_config c;
  c.video_dim = 12;
  c.video_ffn = 20;
  c.action_dim = 10;
  c.action_ffn = 14;
  c.heads = 2;
  c.head_dim = 8;  // 3-D RoPE split 4 / 2 / 2
  c.layers = 2;
  c.latent_channels = 3;
  c.action_channels = 5;
  c.proprio_dim = 4;
  c.text_dim = 6;
  c.freq_dim = 8;
  return c;
}

// A registry as a bag of named tensors, to write inputs with wbwam's safetensors writer.
void put(nn::parameter_registry<double>& bag, const std::string& name, const mat& m) {
  bag.add(name, {m.rows(), m.cols()}).value = m;
}

mat read(const io::safetensors_file& f, const std::string& name, index_t rows, index_t cols) {
  const auto& t = f.tensor(name);
  EXPECT_EQ(static_cast<index_t>(t.numel()), rows * cols) << name;
  mat m(rows, cols);
  if (static_cast<index_t>(t.numel()) == rows * cols) f.copy_values(t, m.data());
  return m;
}

// "b<index>." (built by appending: g++ 12 warns falsely (-Wrestrict) on `"b" + std::to_string(b) + "."`).
std::string sample_prefix(index_t b) {
  std::string p(1, 'b');
  p.append(std::to_string(b));
  p.push_back('.');
  return p;
}

double rel_err(const mat& a, const mat& b) {
  const double scale = std::max(a.cwiseAbs().maxCoeff(), b.cwiseAbs().maxCoeff());
  return scale == 0 ? 0.0 : (a - b).cwiseAbs().maxCoeff() / scale;
}

}  // namespace

TEST(OracleTorch, TrainingStepMatchesPyTorchAutograd) {
  const auto cfg = tiny_config();
  nn::parameter_registry<double> reg;
  mot<double> net(reg, cfg);
  pcg32 g(2024);
  net.init_default(g);
  // Away from the zero-initialised gates and heads, so that every gradient is non-trivial.
  for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3);

  const video_grid grid{3, 2, 2};
  const index_t sv = grid.tokens(), f0 = grid.tokens_per_frame(), ta = 4, batch = 4;
  std::vector<mat> video, action, mask, text, proprio;
  std::vector<training_sample<double>> samples;
  for (index_t b = 0; b < batch; ++b) {
    video.push_back(test::random_matrix(g, sv, cfg.latent_channels));
    action.push_back(test::random_matrix(g, ta, cfg.action_channels, 0.5));
    mask.push_back(mat::Ones(ta, cfg.action_channels));
    text.push_back(test::random_matrix(g, 3, cfg.text_dim));
    proprio.push_back(test::random_matrix(g, 1, cfg.proprio_dim));
  }
  mask[3].col(1).setZero();
  mask[3].bottomRows(1).setZero();
  for (index_t b = 0; b < batch; ++b)
    samples.push_back(training_sample<double>{video[b], grid, b != 2, action[b], mask[b], text[b], proprio[b]});

  const shifted_uniform_sampler sampler(5.0);
  const gaussian_bump_weight weight(5.0);
  training_config tc;
  tc.lambda_video = 0.8;
  tc.lambda_action = 1.25;

  // Pick the first seed whose draws give both video-access choices among the samples with video,
  // then replay the step's documented draw order to write σ, w(σ), the noise and the masks.
  nn::parameter_registry<double> bag;
  auto replay = [&](std::uint64_t seed, bool write) {
    pcg32 r(seed);
    std::set<action_video_access> seen;
    for (index_t b = 0; b < batch; ++b) {
      const auto& s = samples[std::size_t(b)];
      const double sig_v = sampler.sample(r).value(), sig_a = sampler.sample(r).value();
      const auto access = sample_action_video_access(r, s.has_video, tc.p_all_video);
      seen.insert(access);
      mat ev(sv, cfg.latent_channels), ea(ta, cfg.action_channels);
      for (index_t i = 0; i < ev.size(); ++i) ev.data()[i] = standard_normal(r);
      for (index_t i = 0; i < ea.size(); ++i) ea.data()[i] = standard_normal(r);
      if (!write) continue;
      const std::string p = sample_prefix(b);
      put(bag, p + "video", video[std::size_t(b)]);
      put(bag, p + "action", action[std::size_t(b)]);
      put(bag, p + "action_mask", mask[std::size_t(b)]);
      put(bag, p + "text", text[std::size_t(b)]);
      put(bag, p + "proprio", proprio[std::size_t(b)]);
      put(bag, p + "eps_v", ev);
      put(bag, p + "eps_a", ea);
      put(bag, p + "mask", make_joint_mask(grid, ta, access).cast<double>());
      mat sc(1, 5);
      sc << sig_v, sig_a, weight(sigma_time(sig_v)), weight(sigma_time(sig_a)), s.has_video ? 1.0 : 0.0;
      put(bag, p + "scalars", sc);
    }
    return seen.count(action_video_access::all) && seen.count(action_video_access::first_frame) &&
           seen.count(action_video_access::none);
  };
  std::uint64_t seed = 1;
  while (!replay(seed, false)) ASSERT_LT(++seed, 100u) << "no seed with every video-access choice";
  replay(seed, true);
  mat c(1, 7), lam(1, 2), eps(1, 1), theta(1, 1);
  c << double(cfg.heads), double(cfg.head_dim), double(grid.frames), double(grid.height), double(grid.width),
      double(batch), double(cfg.freq_dim);
  lam << tc.lambda_video, tc.lambda_action;
  eps << cfg.eps;
  theta << cfg.rope_theta;
  put(bag, "cfg", c);
  put(bag, "lambda", lam);
  put(bag, "eps", eps);
  put(bag, "theta", theta);

  const std::string dir = WBWAM_ORACLE_DIR, weights = dir + "/mot_weights.safetensors",
                    inputs = dir + "/mot_inputs.safetensors", outputs = dir + "/mot_torch_outputs.safetensors",
                    grads = dir + "/mot_torch_grads.safetensors";
  std::remove(outputs.c_str());
  std::remove(grads.c_str());
  io::save_safetensors(weights, reg, {}, io::dtype::f64);
  io::save_safetensors(inputs, bag, {}, io::dtype::f64);
  const std::string cmd = std::string(WBWAM_TORCH_PYTHON) + " " + WBWAM_MOT_TORCH_SCRIPT + " " + weights + " " +
                          inputs + " " + outputs + " " + grads;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;

  // Our step with the same seed, and plain forwards on the replayed inputs for the outputs.
  training_workspace<double> ws;
  pcg32 draws(seed);
  reg.zero_grad();
  const auto loss = mot_training_step(net, ws, std::span<const training_sample<double>>(samples), sampler, sampler,
                                      weight, draws, tc);

  const auto out = io::safetensors_file::read(outputs);
  const mat tl = read(out, "loss", 1, 3);
  EXPECT_NEAR(loss.total, tl(0), 1e-10 * std::abs(tl(0)));
  EXPECT_NEAR(loss.video, tl(1), 1e-10 * std::abs(tl(1)));
  EXPECT_NEAR(loss.action, tl(2), 1e-10 * std::abs(tl(2)));
  EXPECT_GT(tl(1), 0.0);

  typename mot<double>::workspace fw;
  for (index_t b = 0; b < batch; ++b) {
    const std::string p = sample_prefix(b);
    const auto& sc = bag.get(p + "scalars").value;
    const auto& x0 = video[std::size_t(b)];
    mat yv = (1 - sc(0, 0)) * x0 + sc(0, 0) * bag.get(p + "eps_v").value;
    yv.topRows(f0) = x0.topRows(f0);
    mat ya = ((1 - sc(0, 1)) * action[std::size_t(b)] + sc(0, 1) * bag.get(p + "eps_a").value)
                 .cwiseProduct(mask[std::size_t(b)]);
    const mask_matrix m = bag.get(p + "mask").value.array() > 0.5;
    mat vv(sv, cfg.latent_channels), va(ta, cfg.action_channels);
    net.forward(fw,
                mot_inputs<double>{yv, grid, 1000 * sc(0, 0), ya, 1000 * sc(0, 1), text[std::size_t(b)],
                                   proprio[std::size_t(b)], &m},
                vv, va);
    EXPECT_LT(rel_err(vv, read(out, p + "v_video", sv, cfg.latent_channels)), 1e-10) << p << "v_video";
    EXPECT_LT(rel_err(va, read(out, p + "v_action", ta, cfg.action_channels)), 1e-10) << p << "v_action";
  }

  const auto gf = io::safetensors_file::read(grads);
  EXPECT_EQ(gf.tensors().size(), reg.size());
  for (const auto& p : reg) {
    const mat theirs = read(gf, p.name, p.grad.rows(), p.grad.cols());
    EXPECT_GT(p.grad.cwiseAbs().maxCoeff(), 0.0) << p.name << ": a zero gradient tests nothing";
    EXPECT_LT(rel_err(p.grad, theirs), 1e-9) << p.name;
  }
}
