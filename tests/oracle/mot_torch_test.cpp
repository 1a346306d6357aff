// SPDX-License-Identifier: BSD-3-Clause
// The whole MoT training step (forward, flow-matching loss, backward) against an independent
// PyTorch implementation with autograd (mot_torch.py): outputs, loss, every parameter gradient and
// the gradient with respect to every sample's text; with the default configuration (teacher forcing
// on) and the plain joint step, a sample without video (zero video tokens) in the batch.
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

mat normals(pcg32& r, index_t rows, index_t cols) {
  mat m(rows, cols);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = standard_normal(r);
  return m;
}

// One training step of the given configuration against PyTorch: loss, outputs, every parameter
// gradient and ∂L/∂text of every sample.
void expect_step_matches_pytorch(const training_config& tc0, const std::string& tag) {
  const auto cfg = tiny_config();
  nn::parameter_registry<double> reg;
  mot<double> net(reg, cfg);
  pcg32 g(2024);
  net.init_default(g);
  // Away from the zero-initialised gates and heads, so that every gradient is non-trivial.
  for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3);

  const video_grid grid{3, 2, 2};
  const index_t sv = grid.tokens(), f0 = grid.tokens_per_frame(), ta = 4, batch = 5;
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
  for (index_t b = 0; b < batch; ++b) {
    const bool hv = b != 2;  // sample 2 has no video: no latents, no grid
    samples.push_back(training_sample<double>{hv ? nn::cref<double>(video[std::size_t(b)])
                                                 : nn::cref<double>(video[std::size_t(b)].topRows(0)),
                                              hv ? grid : video_grid{}, hv, action[std::size_t(b)],
                                              mask[std::size_t(b)], text[std::size_t(b)], proprio[std::size_t(b)]});
  }

  const shifted_uniform_sampler sampler(5.0);
  const gaussian_bump_weight weight(5.0);
  training_config tc = tc0;
  tc.lambda_video = 0.8;
  tc.lambda_action = 1.25;
  tc.text_gradient = true;
  const bool tf_on = tc.teacher_forcing.enabled;

  // Pick the first seed whose draws cover every choice (access all / frame 0 / none; with teacher
  // forcing a clean and a noised conditioning branch), then replay the step's documented draw order to
  // write σ, w(σ), the noise, the conditioning branches and the masks.
  nn::parameter_registry<double> bag;
  auto replay = [&](std::uint64_t seed, bool write) {
    pcg32 r(seed);
    std::set<action_video_access> seen;
    std::set<bool> noised_seen;
    for (index_t b = 0; b < batch; ++b) {
      const auto& s = samples[std::size_t(b)];
      const double sig_v = sampler.sample(r).value(), sig_a = sampler.sample(r).value();
      auto access = action_video_access::none;
      bool noised = false;
      double sig_c = 0;
      const bool tf = tf_on && s.has_video;
      if (s.has_video) {
        access = uniform01(r) < tc.p_all_video ? action_video_access::all : action_video_access::first_frame;
        if (tf) {
          noised = uniform01(r) < tc.teacher_forcing.p_noise_cond;
          if (noised) sig_c = sampler.sample(r).value();
          noised_seen.insert(noised);
        }
      }
      seen.insert(access);
      const mat ev = s.has_video ? normals(r, sv, cfg.latent_channels) : mat(0, cfg.latent_channels);
      const mat ea = normals(r, ta, cfg.action_channels);
      const mat ec = noised ? normals(r, sv, cfg.latent_channels) : mat(0, cfg.latent_channels);
      if (!write) continue;
      const std::string p = sample_prefix(b);
      if (s.has_video) {
        put(bag, p + "video", video[std::size_t(b)]);
        put(bag, p + "eps_v", ev);
      }
      if (tf) {
        mat cond = video[std::size_t(b)];
        if (noised) cond.bottomRows(sv - f0) = (1 - sig_c) * cond.bottomRows(sv - f0) + sig_c * ec.bottomRows(sv - f0);
        put(bag, p + "cond", cond);
        put(bag, p + "mask", make_teacher_forcing_mask(grid, ta, access).cast<double>());
      } else {
        put(bag, p + "mask", make_joint_mask(s.has_video ? grid : video_grid{}, ta, access).cast<double>());
      }
      put(bag, p + "action", action[std::size_t(b)]);
      put(bag, p + "action_mask", mask[std::size_t(b)]);
      put(bag, p + "text", text[std::size_t(b)]);
      put(bag, p + "proprio", proprio[std::size_t(b)]);
      put(bag, p + "eps_a", ea);
      mat sc(1, 7);
      sc << sig_v, sig_a, weight(sigma_time(sig_v)), weight(sigma_time(sig_a)), s.has_video ? 1.0 : 0.0,
          tf ? 1.0 : 0.0, sig_c;
      put(bag, p + "scalars", sc);
    }
    return seen.size() == 3 && (!tf_on || noised_seen.size() == 2);
  };
  std::uint64_t seed = 1;
  while (!replay(seed, false)) ASSERT_LT(++seed, 1000u) << "no seed with every choice";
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

  const std::string dir = WBWAM_ORACLE_DIR, weights = dir + "/mot_weights_" + tag + ".safetensors",
                    inputs = dir + "/mot_inputs_" + tag + ".safetensors",
                    outputs = dir + "/mot_torch_outputs_" + tag + ".safetensors",
                    grads = dir + "/mot_torch_grads_" + tag + ".safetensors";
  std::remove(outputs.c_str());
  std::remove(grads.c_str());
  io::save_safetensors(weights, reg, {}, io::dtype::f64);
  io::save_safetensors(inputs, bag, {}, io::dtype::f64);
  const std::string cmd = std::string(WBWAM_TORCH_PYTHON) + " " + WBWAM_MOT_TORCH_SCRIPT + " " + weights + " " +
                          inputs + " " + outputs + " " + grads;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;

  // Our step with the same seed.
  training_workspace<double> ws;
  pcg32 draws(seed);
  reg.zero_grad();
  const auto loss = mot_training_step(net, ws, std::span<const training_sample<double>>(samples), sampler, sampler,
                                      weight, draws, tc);
  for (index_t b = 0; b < batch; ++b)
    EXPECT_EQ(loss.draws[std::size_t(b)].teacher_forced, tf_on && b != 2) << tag;

  const auto out = io::safetensors_file::read(outputs);
  const mat tl = read(out, "loss", 1, 3);
  EXPECT_NEAR(loss.total, tl(0), 1e-10 * std::abs(tl(0))) << tag;
  EXPECT_NEAR(loss.video, tl(1), 1e-10 * std::abs(tl(1))) << tag;
  EXPECT_NEAR(loss.action, tl(2), 1e-10 * std::abs(tl(2))) << tag;
  EXPECT_GT(tl(1), 0.0);

  for (index_t b = 0; b < batch; ++b) {
    const std::string p = sample_prefix(b);
    const auto& sb = ws.samples[std::size_t(b)];
    const mat va = ws.va.middleRows(b * ta, ta);
    EXPECT_LT(rel_err(va, read(out, p + "v_action", ta, cfg.action_channels)), 1e-10) << tag << " " << p << "v_action";
    if (b != 2) {
      const mat& vv = tf_on ? sb.vv_tf : sb.vv;
      EXPECT_LT(rel_err(vv, read(out, p + "v_video", vv.rows(), cfg.latent_channels)), 1e-10) << tag << " " << p;
    }
    const mat& dt = ws.text_gradient(std::size_t(b));
    EXPECT_GT(dt.cwiseAbs().maxCoeff(), 0.0);
    EXPECT_LT(rel_err(dt, read(out, p + "d_text", text[std::size_t(b)].rows(), cfg.text_dim)), 1e-9)
        << tag << " " << p << "d_text";
  }

  const auto gf = io::safetensors_file::read(grads);
  EXPECT_EQ(gf.tensors().size(), reg.size());
  for (const auto& p : reg) {
    const mat theirs = read(gf, p.name, p.grad.rows(), p.grad.cols());
    EXPECT_GT(p.grad.cwiseAbs().maxCoeff(), 0.0) << p.name << ": a zero gradient tests nothing";
    EXPECT_LT(rel_err(p.grad, theirs), 1e-9) << tag << " " << p.name;
  }
}

}  // namespace

// The default: the released configuration (teacher forcing on, p_noise_cond 0.5).
TEST(OracleTorch, TrainingStepMatchesPyTorchAutograd) { expect_step_matches_pytorch(training_config{}, "tf"); }

// The plain joint step, by name.
TEST(OracleTorch, LegacyJointStepMatchesPyTorchAutograd) {
  expect_step_matches_pytorch(training_config::legacy_joint(), "joint");
}
