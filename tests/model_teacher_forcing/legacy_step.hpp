// SPDX-License-Identifier: BSD-3-Clause
// The plain training step exactly as it was before teacher forcing was wired in (commit f356134,
// include/wbwam/model/training_step.hpp, FK term removed): the frozen reference for "teacher
// forcing off changes nothing, bit for bit". Only its buffers moved into a struct of its own
// (legacy::workspace, the fields of the training_workspace of that commit); the arithmetic is unchanged.
#pragma once

#include "wbwam/model/training_step.hpp"

namespace wbwam::test::legacy {

using namespace wbwam::model;

template <class Scalar>
struct workspace {
  typename mot<Scalar>::workspace net;
  matrix<Scalar> yv, ya, uv, ua, vv, va, dv, da;
  mask_matrix mask;
};

template <class Scalar, TimeSampler SV, TimeSampler SA, LossWeight W, std::uniform_random_bit_generator G>
training_loss mot_training_step(const mot<Scalar>& net,
                                workspace<Scalar>& ws,
                                std::span<const training_sample<Scalar>> batch,
                                const SV& video_sampler,
                                const SA& action_sampler,
                                const W& weight,
                                G& g,
                                const training_config& cfg = {}) {
  WBWAM_CHECK(!batch.empty(), "mot_training_step: expected a non-empty batch");
  const auto& c = net.config();
  const double inv_b = 1.0 / static_cast<double>(batch.size());
  training_loss out;
  for (const auto& s : batch) {
    const index_t sv = s.grid.tokens(), f0 = s.grid.tokens_per_frame(), ta = s.action.rows();
    WBWAM_CHECK(s.grid.frames >= 2, "mot_training_step: expected >= 2 latent frames (frame 0 conditions), got ",
                s.grid.frames);
    nn::check_shape(s.video, sv, c.latent_channels, "mot_training_step video");
    nn::check_cols(s.action, c.action_channels, "mot_training_step action");
    if (s.action_mask.size() != 0)
      nn::check_shape(s.action_mask, ta, c.action_channels, "mot_training_step action_mask");
    const auto sig = sample_video_action(video_sampler, action_sampler, g);
    const double sv_sigma = sig.video.value(), sa_sigma = sig.action.value();
    make_joint_mask(ws.mask, s.grid, ta, sample_action_video_access(g, s.has_video, cfg.p_all_video));
    for (auto* m : {&ws.yv, &ws.uv, &ws.vv, &ws.dv}) nn::ensure_shape(*m, sv, c.latent_channels);
    for (auto* m : {&ws.ya, &ws.ua, &ws.va, &ws.da}) nn::ensure_shape(*m, ta, c.action_channels);
    for (index_t i = 0; i < ws.uv.size(); ++i) ws.uv.data()[i] = static_cast<Scalar>(standard_normal(g));
    for (index_t i = 0; i < ws.ua.size(); ++i) ws.ua.data()[i] = static_cast<Scalar>(standard_normal(g));
    // Noisy inputs, then targets u = ε − x₀ (ws.uv / ws.ua hold ε until here).
    ws.yv = static_cast<Scalar>(1 - sv_sigma) * s.video + static_cast<Scalar>(sv_sigma) * ws.uv;
    ws.yv.topRows(f0) = s.video.topRows(f0);
    ws.uv -= s.video;
    ws.ya = static_cast<Scalar>(1 - sa_sigma) * s.action + static_cast<Scalar>(sa_sigma) * ws.ua;
    ws.ua -= s.action;
    if (s.action_mask.size() != 0) {
      ws.ya.array() *= s.action_mask.array();
      ws.ua.array() *= s.action_mask.array();
    }
    const mot_inputs<Scalar> in{ws.yv,  s.grid,    1000.0 * sv_sigma, ws.ya, 1000.0 * sa_sigma,
                                s.text, s.proprio, &ws.mask};
    net.forward(ws.net, in, ws.vv, ws.va);
    // Video: frames ≥ 1 only, zero without video. ws.dv / ws.da first hold v̂ − u, then ∂L/∂v̂.
    ws.dv.setZero();
    if (s.has_video) {
      const index_t n = (sv - f0) * c.latent_channels;
      const double wv = weight(sig.video);
      ws.dv.bottomRows(sv - f0) = ws.vv.bottomRows(sv - f0) - ws.uv.bottomRows(sv - f0);
      out.video += inv_b * wv * static_cast<double>(ws.dv.squaredNorm()) / static_cast<double>(n);
      ws.dv *= static_cast<Scalar>(cfg.lambda_video * inv_b * wv * 2.0 / static_cast<double>(n));
    }
    const double wa = weight(sig.action);
    const auto na = static_cast<double>(ws.va.size());
    ws.da = ws.va - ws.ua;
    out.action += inv_b * wa * static_cast<double>(ws.da.squaredNorm()) / na;
    ws.da *= static_cast<Scalar>(cfg.lambda_action * inv_b * wa * 2.0 / na);
    net.backward(ws.net, ws.dv, ws.da);
  }
  out.total = cfg.lambda_video * out.video + cfg.lambda_action * out.action;
  return out;
}

}  // namespace wbwam::test::legacy
