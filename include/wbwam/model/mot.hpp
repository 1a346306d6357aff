// SPDX-License-Identifier: BSD-3-Clause
// The WB-WAM network: a Mixture-of-Transformers of a video expert and a narrower action expert,
// joined by one attention per layer over [video; action] tokens (Fast-WAM `mot.py`), with forward,
// backward, and the cached action-only fast path.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "wbwam/model/masks.hpp"
#include "wbwam/nn/dit_block.hpp"
#include "wbwam/nn/output_head.hpp"
#include "wbwam/nn/time_embedding.hpp"

namespace wbwam::model {

using nn::cref;
using nn::matrix;
using nn::mref;

/// Sizes of the MoT. Defaults: the miniature of issue 4 (the real model: video 3072 / FFN 14336,
/// action 1024 / FFN 4096, 24 heads × 128, 30 layers, text 4096).
struct mot_config {
  index_t video_dim = 256, video_ffn = 1024;
  index_t action_dim = 128, action_ffn = 512;
  index_t heads = 4, head_dim = 32;  ///< shared by both experts (one joint attention)
  index_t layers = 4;
  index_t latent_channels = 48;  ///< per video token (Wan2.2 VAE latents, patchified by the caller)
  index_t action_channels = 96;  ///< the padded action layout
  index_t proprio_dim = 96;      ///< the padded state
  index_t text_dim = 256;        ///< width of the text-encoder embeddings
  index_t freq_dim = 256;        ///< sinusoid width of the time embedding
  double eps = 1e-6;
  double rope_theta = 10000.0;
  /// Also add Linear(proprio) ("action.proprio_embedding", proprio_dim → action_dim) to every action
  /// token, besides the reference's one proprio context token (a wbwam option, off by default;
  /// docs/model.md "Proprio in the action tokens"). Off: the parameters and every result are the
  /// reference model's.
  bool proprio_to_actions = false;
};

/// One sample's inputs to the joint forward.
template <class Scalar>
struct mot_inputs {
  cref<Scalar> video;  ///< [grid.tokens(), latent_channels] noisy latents, frame 0 the clean frame
  video_grid grid;     ///< a grid of 0 tokens (e.g. video_grid{}): no video — the MoT runs the actions alone
  double t_video;           ///< model timestep 1000·σ_v of frames ≥ 1 (frame 0 always gets t = 0)
  cref<Scalar> action;      ///< [T, action_channels] noisy action chunk
  double t_action;          ///< model timestep 1000·σ_a
  cref<Scalar> text;        ///< [L, text_dim] text-encoder embeddings
  cref<Scalar> proprio;     ///< [1, proprio_dim] state at the chunk start (padded dims zeroed)
  const mask_matrix* mask;  ///< [Sv + T, Sv + T], e.g. make_joint_mask
};

/// What the fast path caches per observation: every layer's video K/V (frame 0, or a whole clean
/// video for IDM; computed once at t = 0) and the action expert's text context.
template <class Scalar>
struct action_cache {
  std::vector<nn::kv_cache<Scalar>> layers;
  /// Per layer, `layers` packed once for the steps' attention (nn::sdpa::pack_kv; filled by prefill, a
  /// snapshot like `blocks`). `action_step` uses them when their lengths match `layers`, else it
  /// concatenates the raw K/V with the chunk's own every step.
  std::vector<typename nn::sdpa<Scalar>::packed_kv> packed_layers;
  matrix<Scalar> context;  ///< the action expert's context [L + 1, action_dim]
  /// Per layer, the action blocks' cross-attention K/V of `context` (filled by prefill; they depend only on
  /// the context). `action_step` uses them while `context_kv_of` equals `context`, else recomputes them.
  std::vector<nn::kv_cache<Scalar>> context_kv;
  matrix<Scalar> context_kv_of;
  /// The action expert's weights packed for the steps (nn::dit_block::pack; filled by prefill, a
  /// snapshot like the K/V: prefill again after changing weights). Empty: the steps use the weights.
  std::vector<typename nn::dit_block<Scalar>::packed> blocks;
  typename nn::linear<Scalar>::packed action_in, action_out;
  /// [1, action_dim] Linear(proprio) added to every action token (mot_config::proprio_to_actions;
  /// filled by prefill, empty otherwise).
  matrix<Scalar> proprio_tokens;
};

/// The MoT. Parameter names: "video.*" (patch_embedding, text_embedding.{0,2}, time_embedding,
/// time_projection, blocks.<l>.*, head.*), "action.*" (action_embedding, text_embedding, time_*,
/// blocks.<l>.*, head) and "proprio_embedding". Per layer and expert: own modulated LN → q, k, v
/// (RMSNorm over all heads, RoPE: 3-D for video, 1-D over the chunk index for actions) → ONE joint
/// sdpa over [video; action] with the sample's mask → split → own output projection and gated
/// residual → own cross-attention to the context → own modulated FFN. The context is
/// [text; Linear(proprio)] ([L + 1, text_dim]) through each expert's own 2-layer GELU MLP.
/// Heads: video — Wan's modulated head to latent_channels; action — a plain Linear to action_channels.
template <class Scalar>
class mot {
 public:
  using scalar = Scalar;
  struct layer_workspace {
    typename nn::dit_block<Scalar>::workspace v, a;
    typename nn::sdpa<Scalar>::workspace att;
    matrix<Scalar> q, k, v_, o, dq, dk, dv, da;
  };
  struct workspace {
    std::vector<layer_workspace> layers;
    std::vector<matrix<Scalar>> xv, xa;  // layer inputs (index l) and the last layer's output (index L)
    typename nn::linear<Scalar>::workspace patch, act_in, act_out, proprio;
    typename nn::feed_forward<Scalar>::workspace text_v, text_a;
    typename nn::time_embedder<Scalar>::workspace time_v, time_a;
    typename nn::output_head<Scalar>::workspace head_v;
    nn::rope_table<Scalar> rope_v, rope_a;
    video_grid rope_grid{-1, -1, -1};
    index_t rope_tokens = -1;
    nn::time_index tt_v, tt_a;
    Eigen::VectorXd t_v, t_a;
    matrix<Scalar> ctx, ctx_v, ctx_a, e_v, e0_v, e_a, e0_a;
    matrix<Scalar> dxv, dxa, dyv, dya, de_v, de0_v, de0_a, dctx_v, dctx_a, dctx_in, dctx_in2, dprop;
    matrix<Scalar> vin;  // the teacher-forced forward's stacked [noisy; conditioning] latents
    index_t tt_v_rows = 0;                         // video rows of the last forward (0: it ran without video)
    std::vector<nn::kv_cache<Scalar>> context_kv;  // action_step's fallback when the cache has none
    mask_matrix prefill_mask;                      // the multi-frame prefill's video mask
    video_grid prefill_mask_grid{-1, -1, -1};
    typename nn::linear<Scalar>::workspace proprio_a;  // mot_config::proprio_to_actions
    matrix<Scalar> pa, dpa;
  };

  /// The workspace of `forward_batch` / `backward_batch` (a batch of samples without video).
  struct batch_workspace {
    struct layer {
      typename nn::dit_block<Scalar>::workspace block;          // the token-wise caches of all rows
      std::vector<typename nn::sdpa<Scalar>::workspace> att;    // the self-attention, per sample
      matrix<Scalar> q, k, v_, o, dq, dk, dv, da;
    };
    std::vector<layer> layers;
    std::vector<matrix<Scalar>> xa;  // layer inputs [B·T, D] (index l) and the last layer's output
    typename nn::linear<Scalar>::workspace act_in, act_out, proprio, proprio_a;
    typename nn::feed_forward<Scalar>::workspace text_a;
    typename nn::time_embedder<Scalar>::workspace time_a;
    nn::rope_table<Scalar> rope, rope_chunk;  // the chunk's 1-D table, and it repeated per sample
    index_t rope_tokens = -1, rope_samples = -1;
    nn::time_index tt;  // token → its sample's row of e0
    Eigen::VectorXd t;
    std::vector<index_t> token_first, context_first;  // row_segments offsets
    std::vector<const mask_matrix*> masks;
    matrix<Scalar> ain, props, pr, ctx, ctx_a, e_a, e0_a, pa, dpa, dprop, dxa, dya, de0_a, dctx_a, dctx_in;
    nn::batch_segments segments() const {
      return {nn::row_segments{token_first}, nn::row_segments{context_first}};
    }
  };

  mot(nn::parameter_registry<Scalar>& reg, const mot_config& cfg) : cfg_(cfg) {
    const std::size_t first = reg.size();
    WBWAM_CHECK(cfg.video_dim > 0 && cfg.action_dim > 0 && cfg.layers > 0 && cfg.heads > 0 && cfg.head_dim > 0,
                "mot: expected positive widths, heads, head_dim and layers");
    const nn::dit_block_config vc{cfg.video_dim, cfg.video_ffn, cfg.heads, cfg.head_dim, cfg.video_dim, cfg.eps};
    const nn::dit_block_config ac{cfg.action_dim, cfg.action_ffn, cfg.heads, cfg.head_dim, cfg.action_dim, cfg.eps};
    patch_ = nn::linear<Scalar>(reg, "video.patch_embedding", cfg.latent_channels, cfg.video_dim);
    text_v_ = nn::feed_forward<Scalar>(reg, "video.text_embedding", cfg.text_dim, cfg.video_dim, cfg.video_dim);
    time_v_ = nn::time_embedder<Scalar>(reg, "video.", cfg.freq_dim, cfg.video_dim);
    act_in_ = nn::linear<Scalar>(reg, "action.action_embedding", cfg.action_channels, cfg.action_dim);
    text_a_ = nn::feed_forward<Scalar>(reg, "action.text_embedding", cfg.text_dim, cfg.action_dim, cfg.action_dim);
    time_a_ = nn::time_embedder<Scalar>(reg, "action.", cfg.freq_dim, cfg.action_dim);
    proprio_ = nn::linear<Scalar>(reg, "proprio_embedding", cfg.proprio_dim, cfg.text_dim);
    for (index_t l = 0; l < cfg.layers; ++l) {
      video_.emplace_back(reg, "video.blocks." + std::to_string(l), vc);
      action_.emplace_back(reg, "action.blocks." + std::to_string(l), ac);
    }
    head_v_ = nn::output_head<Scalar>(reg, "video.head", cfg.video_dim, cfg.latent_channels, cfg.eps);
    act_out_ = nn::linear<Scalar>(reg, "action.head", cfg.action_dim, cfg.action_channels);
    if (cfg.proprio_to_actions)
      proprio_a_ = nn::linear<Scalar>(reg, "action.proprio_embedding", cfg.proprio_dim, cfg.action_dim);
    core_ = nn::sdpa<Scalar>(cfg.heads, cfg.head_dim);
    for (std::size_t i = first; i < reg.size(); ++i)
      (reg[i].name.rfind("video.", 0) == 0 ? video_params_ : action_params_).push_back(&reg[i]);
  }

  /// The MoT's parameters in the registry it was built on: the video expert ("video.*"), and the rest
  /// (the action expert and the proprio encoder, which a sample without video still reaches).
  std::span<nn::parameter<Scalar>* const> video_parameters() const { return video_params_; }
  std::span<nn::parameter<Scalar>* const> action_parameters() const { return action_params_; }

  const mot_config& config() const { return cfg_; }
  index_t inner_dim() const { return cfg_.heads * cfg_.head_dim; }

  /// Wan-style init (PyTorch default Linear init, adaLN-Zero time projections and gates, zero video
  /// head); the action head is random so that the action expert trains from the first step.
  template <std::uniform_random_bit_generator G>
  void init_default(G& g) const {
    patch_.init_default(g);
    text_v_.init_default(g);
    time_v_.init_default(g);
    act_in_.init_default(g);
    text_a_.init_default(g);
    time_a_.init_default(g);
    proprio_.init_default(g);
    for (std::size_t l = 0; l < video_.size(); ++l) {
      video_[l].init_default(g);
      action_[l].init_default(g);
    }
    head_v_.init_default(g);
    act_out_.init_default(g);
    if (cfg_.proprio_to_actions) proprio_a_.init_default(g);  // last: the default init stream is unchanged
  }

  /// Joint forward of one sample → velocity predictions v̂_video [Sv, latent_channels] and
  /// v̂_action [T, action_channels]. Caches everything `backward` needs in `ws`. With a grid of 0
  /// tokens (Sv = 0: video [0, latent_channels], mask [T, T]) the video expert does not run at all
  /// (no patch, time or context embedding, blocks or head), and `backward` reaches none of its parameters.
  void forward(workspace& ws, const mot_inputs<Scalar>& in, mref<Scalar> v_video, mref<Scalar> v_action) const {
    const index_t sv = in.grid.tokens(), ta = in.action.rows();
    check_inputs(in);
    nn::check_shape(v_video, sv, cfg_.latent_channels, "mot v_video");
    nn::check_shape(v_action, ta, cfg_.action_channels, "mot v_action");
    prepare(ws, in.grid, ta);
    embed_context(ws, in.text, in.proprio, sv > 0);
    time_rows(ws, in.grid, in.t_video, ta, in.t_action);
    if (sv > 0) time_v_.forward(ws.time_v, ws.t_v, ws.e_v, ws.e0_v);
    time_a_.forward(ws.time_a, ws.t_a, ws.e_a, ws.e0_a);
    if (sv > 0) patch_.forward(ws.patch, in.video, ws.xv[0]);
    act_in_.forward(ws.act_in, in.action, ws.xa[0]);
    add_proprio_tokens(ws, in.proprio);
    run_layers(ws, in.mask, v_video, v_action);
  }

  /// Teacher-forced joint forward (WB-WAM `wbwam_idm.py`): the video expert processes two branches
  /// of the same clip concatenated along the sequence — the noisy branch `in.video` (frames ≥ 1 at
  /// in.t_video) and the conditioning branch `cond` [Sv, latent_channels] (frames ≥ 1 at t_cond,
  /// 0 for a clean branch) — both with the clip's 3-D RoPE positions and frame 0 at t = 0, then the
  /// actions. `in.mask` is [2·Sv + T]² (make_teacher_forcing_mask). v_video gets [2·Sv,
  /// latent_channels]: the noisy rows first (they carry the video loss), then the conditioning rows.
  /// `backward` takes d_video of the same [2·Sv] rows (zero the conditioning rows for the reference loss).
  void forward_teacher_forced(workspace& ws,
                              const mot_inputs<Scalar>& in,
                              cref<Scalar> cond,
                              double t_cond,
                              mref<Scalar> v_video,
                              mref<Scalar> v_action) const {
    const index_t sv = in.grid.tokens(), ta = in.action.rows();
    WBWAM_CHECK(in.mask != nullptr, "mot teacher forcing: expected a mask (make_teacher_forcing_mask)");
    nn::check_shape(*in.mask, 2 * sv + ta, 2 * sv + ta, "mot teacher-forcing mask");
    check_inputs_teacher_forced(in, cond, t_cond);
    nn::check_shape(v_video, 2 * sv, cfg_.latent_channels, "mot teacher-forcing v_video");
    nn::check_shape(v_action, ta, cfg_.action_channels, "mot v_action");
    prepare_action(ws, ta);
    prepare_video_doubled(ws, in.grid);
    embed_context(ws, in.text, in.proprio);
    // The action time rows of time_rows() (not time_rows itself: resizing its two-row / Sv-token video
    // buffers to the three rows / 2·Sv tokens below would allocate on every call).
    nn::ensure_size(ws.t_a, 1);
    ws.t_a(0) = in.t_action;
    nn::ensure_size(ws.tt_a, ta);
    ws.tt_a.setZero();
    nn::ensure_shape(ws.e_a, 1, cfg_.action_dim);
    nn::ensure_shape(ws.e0_a, 1, 6 * cfg_.action_dim);
    // Three video time rows: [0, t_video, t_cond]; conditioning frames ≥ 1 → row 2.
    nn::ensure_size(ws.t_v, 3);
    ws.t_v << 0.0, in.t_video, t_cond;
    nn::ensure_size(ws.tt_v, 2 * sv);
    ws.tt_v.head(sv).setOnes();
    ws.tt_v.tail(sv).setConstant(2);
    ws.tt_v.head(in.grid.tokens_per_frame()).setZero();
    ws.tt_v.segment(sv, in.grid.tokens_per_frame()).setZero();
    nn::ensure_shape(ws.e_v, 3, cfg_.video_dim);
    nn::ensure_shape(ws.e0_v, 3, 6 * cfg_.video_dim);
    time_v_.forward(ws.time_v, ws.t_v, ws.e_v, ws.e0_v);
    time_a_.forward(ws.time_a, ws.t_a, ws.e_a, ws.e0_a);
    nn::ensure_shape(ws.vin, 2 * sv, cfg_.latent_channels);
    ws.vin.topRows(sv) = in.video;
    ws.vin.bottomRows(sv) = cond;
    patch_.forward(ws.patch, ws.vin, ws.xv[0]);
    act_in_.forward(ws.act_in, in.action, ws.xa[0]);
    add_proprio_tokens(ws, in.proprio);
    run_layers(ws, in.mask, v_video, v_action);
  }

  /// Backward of the last forward on `ws`: ∂L/∂v̂_video, ∂L/∂v̂_action → every parameter gradient
  /// (accumulated). Inputs (latents, actions, text, proprio) are not differentiated.
  void backward(workspace& ws, cref<Scalar> d_video, cref<Scalar> d_action) const {
    backward_impl(ws, d_video, d_action, nullptr);
  }

  /// The same, and `d_text` [L, text_dim] receives (is overwritten with) ∂L/∂text, the gradient with
  /// respect to the text context of the last forward (through both experts' context MLPs), so that a
  /// learned text encoder can be trained through the MoT.
  void backward(workspace& ws, cref<Scalar> d_video, cref<Scalar> d_action, mref<Scalar> d_text) const {
    backward_impl(ws, d_video, d_action, &d_text);
  }

  /// Batched action forward (docs/model.md "The batched training step"): the samples `in` — all
  /// without video (a grid of 0 tokens), all with the same chunk length T — stacked along the rows,
  /// v_action [B·T, action_channels] (sample b's rows b·T … b·T + T − 1). Every token-wise layer
  /// (embeddings, modulation, norms, projections, FFN, head) runs once over the B·T rows, so each
  /// weight is read once per batch; the self-attention and the cross-attention to each sample's own
  /// context [text; Linear(proprio)] run per sample. Equals `forward` of each sample up to rounding
  /// (tested to 1e-12 in double). No allocation after the first call at a batch shape.
  void forward_batch(batch_workspace& ws, std::span<const mot_inputs<Scalar>> in, mref<Scalar> v_action) const {
    WBWAM_CHECK(!in.empty(), "mot forward_batch: expected at least one sample");
    const index_t nb = static_cast<index_t>(in.size()), ta = in[0].action.rows(), d = cfg_.action_dim;
    for (index_t b = 0; b < nb; ++b) {
      const auto& x = in[static_cast<std::size_t>(b)];
      WBWAM_CHECK(x.grid.tokens() == 0, "mot forward_batch: expected samples without video, sample ", b, " has ",
                  x.grid.tokens(), " video tokens (mot::forward runs those)");
      WBWAM_CHECK(x.action.rows() == ta, "mot forward_batch: expected every chunk of ", ta, " rows (sample 0), sample ",
                  b, " has ", x.action.rows());
      check_inputs(x);
    }
    nn::check_shape(v_action, nb * ta, cfg_.action_channels, "mot forward_batch v_action");
    const std::size_t nl = action_.size();
    if (ws.layers.size() != nl) ws.layers.resize(nl);
    if (ws.xa.size() != nl + 1) ws.xa.resize(nl + 1);
    for (auto& m : ws.xa) nn::ensure_shape(m, nb * ta, d);
    if (ws.rope_tokens != ta || ws.rope_samples != nb) {  // the chunk's table, once per sample
      nn::make_rope_1d(ws.rope_chunk, ta, cfg_.head_dim, cfg_.rope_theta);
      nn::ensure_shape(ws.rope.cos, nb * ta, ws.rope_chunk.cos.cols());
      nn::ensure_shape(ws.rope.sin, nb * ta, ws.rope_chunk.sin.cols());
      for (index_t b = 0; b < nb; ++b) {
        ws.rope.cos.middleRows(b * ta, ta) = ws.rope_chunk.cos;
        ws.rope.sin.middleRows(b * ta, ta) = ws.rope_chunk.sin;
      }
      ws.rope_tokens = ta;
      ws.rope_samples = nb;
    }
    // Segments, masks, timesteps, and the stacked inputs.
    ws.token_first.resize(static_cast<std::size_t>(nb) + 1);
    ws.context_first.resize(static_cast<std::size_t>(nb) + 1);
    ws.masks.resize(static_cast<std::size_t>(nb));
    ws.token_first[0] = ws.context_first[0] = 0;
    nn::ensure_size(ws.t, nb);
    nn::ensure_size(ws.tt, nb * ta);
    nn::ensure_shape(ws.ain, nb * ta, cfg_.action_channels);
    nn::ensure_shape(ws.props, nb, cfg_.proprio_dim);
    for (index_t b = 0; b < nb; ++b) {
      const auto& x = in[static_cast<std::size_t>(b)];
      const auto i = static_cast<std::size_t>(b);
      ws.token_first[i + 1] = ws.token_first[i] + ta;
      ws.context_first[i + 1] = ws.context_first[i] + x.text.rows() + 1;
      ws.masks[i] = x.mask;
      ws.t(b) = x.t_action;
      ws.tt.segment(b * ta, ta).setConstant(b);
      ws.ain.middleRows(b * ta, ta) = x.action;
      ws.props.row(b) = x.proprio;
    }
    // The contexts [text_b; Linear(proprio_b)] stacked, through the action expert's context MLP.
    const index_t lc = ws.context_first.back();
    nn::ensure_shape(ws.pr, nb, cfg_.text_dim);
    nn::ensure_shape(ws.ctx, lc, cfg_.text_dim);
    nn::ensure_shape(ws.ctx_a, lc, d);
    proprio_.forward(ws.proprio, ws.props, ws.pr);
    for (index_t b = 0; b < nb; ++b) {
      const auto& x = in[static_cast<std::size_t>(b)];
      const index_t c0 = ws.context_first[static_cast<std::size_t>(b)];
      ws.ctx.middleRows(c0, x.text.rows()) = x.text;
      ws.ctx.row(c0 + x.text.rows()) = ws.pr.row(b);
    }
    text_a_.forward(ws.text_a, ws.ctx, ws.ctx_a);
    nn::ensure_shape(ws.e_a, nb, d);
    nn::ensure_shape(ws.e0_a, nb, 6 * d);
    time_a_.forward(ws.time_a, ws.t, ws.e_a, ws.e0_a);
    act_in_.forward(ws.act_in, ws.ain, ws.xa[0]);
    if (cfg_.proprio_to_actions) {
      nn::ensure_shape(ws.pa, nb, d);
      proprio_a_.forward(ws.proprio_a, ws.props, ws.pa);
      for (index_t b = 0; b < nb; ++b) ws.xa[0].middleRows(b * ta, ta).rowwise() += ws.pa.row(b);
    }
    const nn::batch_segments seg = ws.segments();
    for (std::size_t l = 0; l < nl; ++l) {
      auto& lw = ws.layers[l];
      for (auto* m : {&lw.q, &lw.k, &lw.v_, &lw.o}) nn::ensure_shape(*m, nb * ta, inner_dim());
      if (lw.att.size() < static_cast<std::size_t>(nb)) lw.att.resize(static_cast<std::size_t>(nb));
      action_[l].attention_inputs(lw.block, ws.xa[l], ws.e0_a, ws.tt, &ws.rope, lw.q, lw.k, lw.v_);
      for (index_t b = 0; b < nb; ++b)
        core_.forward(lw.att[static_cast<std::size_t>(b)], lw.q.middleRows(b * ta, ta), lw.k.middleRows(b * ta, ta),
                      lw.v_.middleRows(b * ta, ta), ws.masks[static_cast<std::size_t>(b)], lw.o.middleRows(b * ta, ta));
      action_[l].finish(lw.block, ws.xa[l], lw.o, ws.tt, ws.ctx_a, ws.xa[l + 1], &seg);
    }
    act_out_.forward(ws.act_out, ws.xa.back(), v_action);
  }

  /// Backward of the last `forward_batch` on `ws`: d_action [B·T, action_channels] → every parameter
  /// gradient (accumulated; the sum over the samples, as `backward` per sample would give).
  void backward_batch(batch_workspace& ws, cref<Scalar> d_action) const {
    WBWAM_CHECK(!ws.masks.empty() && ws.layers.size() == action_.size() && ws.xa.size() == action_.size() + 1,
                "mot backward_batch: expected a forward_batch on this workspace first");
    const index_t nb = static_cast<index_t>(ws.masks.size()), rows = ws.xa[0].rows(), ta = rows / nb,
                  d = cfg_.action_dim, lc = ws.ctx.rows();
    nn::check_shape(d_action, rows, cfg_.action_channels, "mot backward_batch d_action");
    for (auto* m : {&ws.dxa, &ws.dya}) nn::ensure_shape(*m, rows, d);
    nn::ensure_shape(ws.de0_a, nb, 6 * d);
    nn::ensure_shape(ws.dctx_a, lc, d);
    ws.de0_a.setZero();
    ws.dctx_a.setZero();
    const nn::batch_segments seg = ws.segments();
    act_out_.backward(ws.act_out, d_action, ws.dya);
    for (std::size_t li = action_.size(); li-- > 0;) {
      auto& lw = ws.layers[li];
      for (auto* m : {&lw.dq, &lw.dk, &lw.dv, &lw.da}) nn::ensure_shape(*m, rows, inner_dim());
      action_[li].finish_backward(lw.block, ws.tt, ws.dya, ws.dxa, lw.da, ws.dctx_a, &seg);
      for (index_t b = 0; b < nb; ++b)
        core_.backward(lw.att[static_cast<std::size_t>(b)], lw.q.middleRows(b * ta, ta), lw.k.middleRows(b * ta, ta),
                       lw.v_.middleRows(b * ta, ta), lw.da.middleRows(b * ta, ta), lw.dq.middleRows(b * ta, ta),
                       lw.dk.middleRows(b * ta, ta), lw.dv.middleRows(b * ta, ta));
      action_[li].attention_inputs_backward(lw.block, ws.tt, &ws.rope, lw.dq, lw.dk, lw.dv, ws.dxa, ws.de0_a);
      ws.dya.swap(ws.dxa);
    }
    act_in_.backward(ws.act_in, ws.dya, nn::no_grad<Scalar>());
    if (cfg_.proprio_to_actions) {  // each sample's tokens got the same Linear(proprio_b): their summed gradient
      nn::ensure_shape(ws.dpa, nb, d);
      for (index_t b = 0; b < nb; ++b) ws.dpa.row(b) = ws.dya.middleRows(b * ta, ta).colwise().sum();
      proprio_a_.backward(ws.proprio_a, ws.dpa, nn::no_grad<Scalar>());
    }
    time_a_.backward(ws.time_a, nn::no_grad<Scalar>(), ws.de0_a);
    nn::ensure_shape(ws.dctx_in, lc, cfg_.text_dim);
    text_a_.backward(ws.text_a, ws.dctx_a, ws.dctx_in);
    nn::ensure_shape(ws.dprop, nb, cfg_.text_dim);
    for (index_t b = 0; b < nb; ++b) ws.dprop.row(b) = ws.dctx_in.row(ws.context_first[static_cast<std::size_t>(b) + 1] - 1);
    proprio_.backward(ws.proprio, ws.dprop, nn::no_grad<Scalar>());
  }

  /// After `backward_batch`: ∂L/∂text of sample b [L_b, text_dim] (written), as `backward`'s d_text.
  void batch_text_gradient(const batch_workspace& ws, index_t b, mref<Scalar> d_text) const {
    WBWAM_CHECK(b >= 0 && b < static_cast<index_t>(ws.masks.size()), "mot batch_text_gradient: expected a sample < ",
                ws.masks.size(), ", got ", b);
    const index_t c0 = ws.context_first[static_cast<std::size_t>(b)],
                  l = ws.context_first[static_cast<std::size_t>(b) + 1] - c0 - 1;
    nn::check_shape(d_text, l, cfg_.text_dim, "mot batch_text_gradient d_text");
    WBWAM_CHECK(ws.dctx_in.rows() == ws.ctx.rows(), "mot batch_text_gradient: expected a backward_batch first");
    d_text = ws.dctx_in.middleRows(c0, l);
  }

  /// The same, and `d_action_in` [T, action_channels] receives (is overwritten with) the gradient with
  /// respect to the NOISY ACTION INPUT of the last forward, i.e. the vector–Jacobian product
  /// (∂v̂_action/∂x_action)ᵀ d_action (+ the video term through the joint attention when d_video ≠ 0).
  /// Guidance at inference uses it (ΠGDM toward the previous chunk, deploy/chunk_guidance.hpp); the
  /// parameter gradients are accumulated as by every backward (zero_grad clears them).
  void backward_action_input(workspace& ws, cref<Scalar> d_video, cref<Scalar> d_action, mref<Scalar> d_action_in) const {
    nn::check_shape(d_action_in, ws.xa[0].rows(), cfg_.action_channels, "mot backward d_action_in");
    backward_impl(ws, d_video, d_action, nullptr, &d_action_in);
  }

 private:
  void backward_impl(workspace& ws, cref<Scalar> d_video, cref<Scalar> d_action, mref<Scalar>* d_text,
                     mref<Scalar>* d_action_in = nullptr) const {
    const index_t sv = video_rows(ws), ta = ws.xa[0].rows();
    nn::check_shape(d_video, sv, cfg_.latent_channels, "mot backward d_video");
    nn::check_shape(d_action, ta, cfg_.action_channels, "mot backward d_action");
    const index_t dvid = cfg_.video_dim, dact = cfg_.action_dim, lc = ws.ctx.rows();
    if (d_text) nn::check_shape(*d_text, lc - 1, cfg_.text_dim, "mot backward d_text");
    if (sv > 0)
      for (auto* b : {&ws.dxv, &ws.dyv}) nn::ensure_shape(*b, sv, dvid);
    for (auto* b : {&ws.dxa, &ws.dya}) nn::ensure_shape(*b, ta, dact);
    nn::ensure_shape(ws.de_v, ws.e_v.rows(), dvid);
    nn::ensure_shape(ws.de0_v, ws.e0_v.rows(), 6 * dvid);
    nn::ensure_shape(ws.de0_a, ws.e0_a.rows(), 6 * dact);
    nn::ensure_shape(ws.dctx_v, lc, dvid);
    nn::ensure_shape(ws.dctx_a, lc, dact);
    ws.de_v.setZero();
    ws.de0_v.setZero();
    ws.de0_a.setZero();
    ws.dctx_v.setZero();
    ws.dctx_a.setZero();
    const bool video = sv > 0;  // Sv = 0: the video expert did not run
    if (video) head_v_.backward(ws.head_v, ws.tt_v, d_video, ws.dyv, ws.de_v);
    act_out_.backward(ws.act_out, d_action, ws.dya);
    for (std::size_t li = video_.size(); li-- > 0;) {
      auto& lw = ws.layers[li];
      const index_t s = sv + ta;
      for (auto* b : {&lw.dq, &lw.dk, &lw.dv, &lw.da}) nn::ensure_shape(*b, s, inner_dim());
      if (video) video_[li].finish_backward(lw.v, ws.tt_v, ws.dyv, ws.dxv, lw.da.topRows(sv), ws.dctx_v);
      action_[li].finish_backward(lw.a, ws.tt_a, ws.dya, ws.dxa, lw.da.bottomRows(ta), ws.dctx_a);
      core_.backward(lw.att, lw.q, lw.k, lw.v_, lw.da, lw.dq, lw.dk, lw.dv);
      if (video)
        video_[li].attention_inputs_backward(lw.v, ws.tt_v, &ws.rope_v, lw.dq.topRows(sv), lw.dk.topRows(sv),
                                             lw.dv.topRows(sv), ws.dxv, ws.de0_v);
      action_[li].attention_inputs_backward(lw.a, ws.tt_a, &ws.rope_a, lw.dq.bottomRows(ta), lw.dk.bottomRows(ta),
                                            lw.dv.bottomRows(ta), ws.dxa, ws.de0_a);
      if (video) ws.dyv.swap(ws.dxv);
      ws.dya.swap(ws.dxa);
    }
    if (video) patch_.backward(ws.patch, ws.dyv, nn::no_grad<Scalar>());
    if (d_action_in)
      act_in_.backward(ws.act_in, ws.dya, *d_action_in);
    else
      act_in_.backward(ws.act_in, ws.dya, nn::no_grad<Scalar>());
    if (cfg_.proprio_to_actions) {  // every token got the same Linear(proprio): the summed gradient
      nn::ensure_shape(ws.dpa, 1, cfg_.action_dim);
      ws.dpa = ws.dya.colwise().sum();
      proprio_a_.backward(ws.proprio_a, ws.dpa, nn::no_grad<Scalar>());
    }
    if (video) time_v_.backward(ws.time_v, ws.de_v, ws.de0_v);
    time_a_.backward(ws.time_a, nn::no_grad<Scalar>(), ws.de0_a);
    nn::ensure_shape(ws.dctx_in, lc, cfg_.text_dim);
    nn::ensure_shape(ws.dctx_in2, lc, cfg_.text_dim);
    if (video) text_v_.backward(ws.text_v, ws.dctx_v, ws.dctx_in);
    text_a_.backward(ws.text_a, ws.dctx_a, ws.dctx_in2);
    nn::ensure_shape(ws.dprop, 1, cfg_.text_dim);
    if (video)
      ws.dprop = ws.dctx_in.bottomRows(1) + ws.dctx_in2.bottomRows(1);
    else
      ws.dprop = ws.dctx_in2.bottomRows(1);
    proprio_.backward(ws.proprio, ws.dprop, nn::no_grad<Scalar>());
    if (d_text) {
      // The text rows of the context [text; Linear(proprio)] feed both experts' context MLPs.
      if (video)
        d_text->noalias() = ws.dctx_in.topRows(lc - 1) + ws.dctx_in2.topRows(lc - 1);
      else
        d_text->noalias() = ws.dctx_in2.topRows(lc - 1);
    }
  }

  // Video rows of the last forward: 0 when it ran without video (ws.xv may hold an older forward's).
  static index_t video_rows(const workspace& ws) { return ws.tt_v_rows; }

 public:
  /// Fast path, once per observation (use a workspace of its own, apart from the action steps'): run the video expert
  /// alone on the clean frame 0 (frame0 [H·W, latent_channels], t = 0, frame 0 attends only to itself as under the
  /// first-frame-causal mask) and cache every layer's frame-0 K/V and the action context.
  void prefill(workspace& ws,
               action_cache<Scalar>& cache,
               cref<Scalar> frame0,
               index_t height,
               index_t width,
               cref<Scalar> text,
               cref<Scalar> proprio) const {
    nn::check_shape(frame0, height * width, cfg_.latent_channels, "mot prefill frame0");
    prefill(ws, cache, frame0, video_grid{1, height, width}, text, proprio);
  }

  /// The prefill of a whole video (the IDM mode, reference b.3: the actions attend to all of the
  /// denoised video): the video expert alone on `video` [grid.tokens(), latent_channels] with frame 0
  /// at t = 0 and frames ≥ 1 at `t_video` (0 for a clean video), under the video rows of the
  /// first-frame-causal mask (frame 0 sees frame 0, later frames all video; video never sees
  /// actions, so its K/V do not depend on them), caching every layer's K/V of all Sv tokens and the
  /// action context. `action_step` with mask nullptr then equals the action rows of the joint forward
  /// with action_video_access::all on this video (tested). One frame: the frame-0 prefill above.
  void prefill(workspace& ws,
               action_cache<Scalar>& cache,
               cref<Scalar> video,
               const video_grid& grid,
               cref<Scalar> text,
               cref<Scalar> proprio,
               double t_video = 0.0) const {
    WBWAM_CHECK(grid.frames >= 1 && grid.height >= 1 && grid.width >= 1,
                "mot prefill: expected a video grid of at least 1x1x1, got ", grid.frames, "x", grid.height, "x",
                grid.width);
    const index_t sv = grid.tokens();
    nn::check_shape(video, sv, cfg_.latent_channels, "mot prefill video");
    WBWAM_CHECK(std::isfinite(t_video), "mot prefill: expected a finite t_video, got ", t_video);
    WBWAM_CHECK(video.allFinite(), "mot prefill: expected finite video latents");
    prepare_video(ws, grid);
    const mask_matrix* mask = nullptr;  // one frame: every token sees every token
    if (grid.frames > 1) {
      const auto& g = ws.prefill_mask_grid;
      if (g.frames != grid.frames || g.height != grid.height || g.width != grid.width) {
        make_joint_mask(ws.prefill_mask, grid, 0, action_video_access::none);
        ws.prefill_mask_grid = grid;
      }
      mask = &ws.prefill_mask;
    }
    embed_context(ws, text, proprio);
    time_rows(ws, grid, t_video, 0, 0.0);
    time_v_.forward(ws.time_v, ws.t_v, ws.e_v, ws.e0_v);
    patch_.apply(video, ws.xv[0]);
    if (cache.layers.size() != video_.size()) cache.layers.resize(video_.size());
    if (cache.packed_layers.size() != video_.size()) cache.packed_layers.resize(video_.size());
    for (std::size_t l = 0; l < video_.size(); ++l) {
      auto& lw = ws.layers[l];
      size_layer(lw, sv);
      video_[l].attention_inputs(lw.v, ws.xv[l], ws.e0_v, ws.tt_v, &ws.rope_v, lw.q, lw.k, lw.v_);
      auto& kv = cache.layers[l];
      kv.k = lw.k;
      kv.v = lw.v_;
      core_.pack_kv(kv.k, kv.v, cache.packed_layers[l]);
      if (l + 1 == video_.size()) break;  // the last layer's output is not needed
      core_.forward(lw.att, lw.q, lw.k, lw.v_, mask, lw.o);
      video_[l].finish(lw.v, ws.xv[l], lw.o, ws.tt_v, ws.ctx_v, ws.xv[l + 1]);
    }
    cache.context = ws.ctx_a;
    cache_proprio_tokens(cache, proprio);
    fill_context_kv(cache.context, cache.context_kv);
    cache.context_kv_of = cache.context;
    pack_action_expert(cache);
  }

  /// The no-video mode: a cache with no video K/V (every layer empty) and the action context, so that
  /// `action_step` attends to the actions alone. Equals the action rows of the joint forward with
  /// action_video_access::none, whatever the video input.
  void prefill_no_video(workspace& ws, action_cache<Scalar>& cache, cref<Scalar> text, cref<Scalar> proprio) const {
    embed_context(ws, text, proprio);
    if (cache.layers.size() != video_.size()) cache.layers.resize(video_.size());
    if (cache.packed_layers.size() != video_.size()) cache.packed_layers.resize(video_.size());
    for (std::size_t l = 0; l < video_.size(); ++l) {
      auto& kv = cache.layers[l];
      nn::ensure_shape(kv.k, 0, inner_dim());
      nn::ensure_shape(kv.v, 0, inner_dim());
      core_.pack_kv(kv.k, kv.v, cache.packed_layers[l]);
    }
    cache.context = ws.ctx_a;
    cache_proprio_tokens(cache, proprio);
    fill_context_kv(cache.context, cache.context_kv);
    cache.context_kv_of = cache.context;
    pack_action_expert(cache);
  }

  /// Fast path, once per denoising step: the action expert alone, its queries attending to
  /// [cached video K/V ; own K/V] (mask [T, C + T] or nullptr = all). Equals the action rows of
  /// the joint forward with action_video_access::first_frame after the frame-0 prefill (tested to
  /// 1e-5 in float), with access::all after a whole-video prefill. The cached K/V are read packed
  /// (cache.packed_layers, sdpa::apply_cached); only the chunk's own K/V are packed per step.
  void action_step(workspace& ws,
                   const action_cache<Scalar>& cache,
                   cref<Scalar> action,
                   double t_action,
                   const mask_matrix* mask,
                   mref<Scalar> v_action) const {
    const index_t ta = action.rows();
    WBWAM_CHECK(cache.layers.size() == video_.size(), "mot action_step: expected a cache of ", video_.size(),
                " layers (call prefill first), got ", cache.layers.size());
    nn::check_shape(action, ta, cfg_.action_channels, "mot action_step action");
    nn::check_shape(v_action, ta, cfg_.action_channels, "mot action_step v_action");
    const index_t c = cache.layers[0].length();
    if (mask) nn::check_shape(*mask, ta, c + ta, "mot action_step mask");
    prepare_action(ws, ta);
    nn::ensure_size(ws.t_a, 1);
    ws.t_a(0) = t_action;
    nn::ensure_size(ws.tt_a, ta);
    ws.tt_a.setZero();
    nn::ensure_shape(ws.e_a, 1, cfg_.action_dim);
    nn::ensure_shape(ws.e0_a, 1, 6 * cfg_.action_dim);
    time_a_.forward(ws.time_a, ws.t_a, ws.e_a, ws.e0_a);
    const bool packed = cache.blocks.size() == action_.size() && !cache.action_in.empty() && !cache.action_out.empty();
    if (packed)
      act_in_.apply(cache.action_in, action, ws.xa[0]);
    else
      act_in_.apply(action, ws.xa[0]);
    if (cfg_.proprio_to_actions) {
      WBWAM_CHECK(cache.proprio_tokens.rows() == 1 && cache.proprio_tokens.cols() == cfg_.action_dim,
                  "mot action_step: expected the cache's proprio tokens (call prefill first)");
      ws.xa[0].rowwise() += cache.proprio_tokens.row(0);
    }
    // The text cross-attention K/V of the chunk's context: from the cache, or recomputed when the
    // cache has none for this context (a cache assembled by hand).
    const bool cached_ctx = cache.context_kv.size() == action_.size() && cache.context_kv_of.rows() == cache.context.rows() &&
                            cache.context_kv_of.cols() == cache.context.cols() && cache.context_kv_of == cache.context;
    if (!cached_ctx) fill_context_kv(cache.context, ws.context_kv);
    const auto& ckv = cached_ctx ? cache.context_kv : ws.context_kv;
    // The video K/V packed once per chunk (prefill): only the chunk's own K/V are packed per step,
    // and the attention's products are split into the cached part and the chunk's (sdpa::apply_cached).
    bool packed_kv = cache.packed_layers.size() == cache.layers.size();
    for (std::size_t l = 0; packed_kv && l < cache.layers.size(); ++l)
      packed_kv = cache.packed_layers[l].length == cache.layers[l].length();
    const index_t own = packed_kv ? 0 : c;  // rows of lw.k / lw.v_ before the chunk's own
    for (std::size_t l = 0; l < action_.size(); ++l) {
      auto& lw = ws.layers[l];
      const auto& kv = cache.layers[l];
      WBWAM_CHECK(kv.length() == c && kv.v.rows() == c, "mot action_step: expected ", c,
                  " cached tokens in every layer, got ", kv.length(), " in layer ", l);
      for (auto* b : {&lw.k, &lw.v_}) nn::ensure_shape(*b, own + ta, inner_dim());
      for (auto* b : {&lw.q, &lw.o}) nn::ensure_shape(*b, ta, inner_dim());
      if (!packed_kv) {
        lw.k.topRows(c) = kv.k;
        lw.v_.topRows(c) = kv.v;
      }
      const auto* pk = packed ? &cache.blocks[l] : nullptr;
      action_[l].attention_inputs_apply(lw.a, ws.xa[l], ws.e0_a, ws.tt_a, &ws.rope_a, lw.q, lw.k.bottomRows(ta),
                                        lw.v_.bottomRows(ta), pk);
      if (packed_kv)
        core_.apply_cached(lw.att, lw.q, cache.packed_layers[l], lw.k, lw.v_, mask, lw.o);
      else
        core_.apply(lw.att, lw.q, lw.k, lw.v_, mask, lw.o);
      action_[l].finish_apply(lw.a, ws.xa[l], lw.o, ws.tt_a, ckv[l].k, ckv[l].v, ws.xa[l + 1], pk);
    }
    if (packed)
      act_out_.apply(cache.action_out, ws.xa.back(), v_action);
    else
      act_out_.apply(ws.xa.back(), v_action);
  }

 private:
  void check_inputs(const mot_inputs<Scalar>& in) const {
    const index_t sv = in.grid.tokens(), ta = in.action.rows();
    WBWAM_CHECK(in.grid.frames >= 0 && in.grid.height >= 0 && in.grid.width >= 0,
                "mot: expected a video grid of at least 1x1x1, or one of 0 tokens for no video, got ", in.grid.frames,
                "x", in.grid.height, "x", in.grid.width);
    nn::check_shape(in.video, sv, cfg_.latent_channels, "mot video latents");
    nn::check_cols(in.action, cfg_.action_channels, "mot action");
    nn::check_cols(in.text, cfg_.text_dim, "mot text");
    nn::check_shape(in.proprio, 1, cfg_.proprio_dim, "mot proprio");
    WBWAM_CHECK(in.mask != nullptr, "mot: expected a joint attention mask (make_joint_mask)");
    nn::check_shape(*in.mask, sv + ta, sv + ta, "mot mask");
    WBWAM_CHECK(std::isfinite(in.t_video) && std::isfinite(in.t_action), "mot: expected finite timesteps, got ",
                in.t_video, ", ", in.t_action);
    WBWAM_CHECK(in.video.allFinite() && in.action.allFinite() && in.text.allFinite() && in.proprio.allFinite(),
                "mot: expected finite inputs (video, action, text, proprio)");
  }

  // The layer stack and heads over ws.xv[0] (all video tokens) and ws.xa[0].
  void run_layers(workspace& ws, const mask_matrix* mask, mref<Scalar> v_video, mref<Scalar> v_action) const {
    const index_t sv = ws.tt_v_rows, ta = ws.xa[0].rows(), s = sv + ta;
    for (std::size_t l = 0; l < video_.size(); ++l) {
      auto& lw = ws.layers[l];
      size_layer(lw, s);
      if (sv > 0)
        video_[l].attention_inputs(lw.v, ws.xv[l], ws.e0_v, ws.tt_v, &ws.rope_v, lw.q.topRows(sv), lw.k.topRows(sv),
                                   lw.v_.topRows(sv));
      action_[l].attention_inputs(lw.a, ws.xa[l], ws.e0_a, ws.tt_a, &ws.rope_a, lw.q.bottomRows(ta),
                                  lw.k.bottomRows(ta), lw.v_.bottomRows(ta));
      core_.forward(lw.att, lw.q, lw.k, lw.v_, mask, lw.o);
      if (sv > 0) video_[l].finish(lw.v, ws.xv[l], lw.o.topRows(sv), ws.tt_v, ws.ctx_v, ws.xv[l + 1]);
      action_[l].finish(lw.a, ws.xa[l], lw.o.bottomRows(ta), ws.tt_a, ws.ctx_a, ws.xa[l + 1]);
    }
    if (sv > 0) head_v_.forward(ws.head_v, ws.xv.back(), ws.e_v, ws.tt_v, v_video);
    act_out_.forward(ws.act_out, ws.xa.back(), v_action);
  }

  void check_inputs_teacher_forced(const mot_inputs<Scalar>& in, cref<Scalar> cond, double t_cond) const {
    const index_t sv = in.grid.tokens();
    WBWAM_CHECK(in.grid.frames >= 1 && in.grid.height >= 1 && in.grid.width >= 1,
                "mot: expected a video grid of at least 1x1x1, got ", in.grid.frames, "x", in.grid.height, "x",
                in.grid.width);
    nn::check_shape(in.video, sv, cfg_.latent_channels, "mot video latents");
    nn::check_shape(cond, sv, cfg_.latent_channels, "mot conditioning-branch latents");
    nn::check_cols(in.action, cfg_.action_channels, "mot action");
    nn::check_cols(in.text, cfg_.text_dim, "mot text");
    nn::check_shape(in.proprio, 1, cfg_.proprio_dim, "mot proprio");
    WBWAM_CHECK(std::isfinite(in.t_video) && std::isfinite(in.t_action) && std::isfinite(t_cond),
                "mot: expected finite timesteps, got ", in.t_video, ", ", in.t_action, ", ", t_cond);
    WBWAM_CHECK(in.video.allFinite() && cond.allFinite() && in.action.allFinite() && in.text.allFinite() &&
                    in.proprio.allFinite(),
                "mot: expected finite inputs (video, conditioning video, action, text, proprio)");
  }

  // Video buffers for 2·Sv tokens; the RoPE table is the clip's repeated for the second branch.
  void prepare_video_doubled(workspace& ws, const video_grid& g) const {
    ws.tt_v_rows = 2 * g.tokens();
    if (ws.layers.size() != video_.size()) ws.layers.resize(video_.size());
    if (ws.xv.size() != video_.size() + 1) ws.xv.resize(video_.size() + 1);
    for (auto& m : ws.xv) nn::ensure_shape(m, 2 * g.tokens(), cfg_.video_dim);
    const auto& r = ws.rope_grid;
    if (r.frames != -2 - g.frames || r.height != g.height || r.width != g.width) {
      nn::make_rope_3d(ws.rope_v, g.frames, g.height, g.width, cfg_.head_dim, cfg_.rope_theta);
      const index_t n = g.tokens();
      ws.rope_v.cos.conservativeResize(2 * n, Eigen::NoChange);
      ws.rope_v.sin.conservativeResize(2 * n, Eigen::NoChange);
      ws.rope_v.cos.bottomRows(n) = ws.rope_v.cos.topRows(n).eval();
      ws.rope_v.sin.bottomRows(n) = ws.rope_v.sin.topRows(n).eval();
      ws.rope_grid = video_grid{-2 - g.frames, g.height, g.width};  // marks the doubled table
    }
  }

  // mot_config::proprio_to_actions: Linear(proprio) added to every action token (forward, kept for backward).
  void add_proprio_tokens(workspace& ws, cref<Scalar> proprio) const {
    if (!cfg_.proprio_to_actions) return;
    nn::ensure_shape(ws.pa, 1, cfg_.action_dim);
    proprio_a_.forward(ws.proprio_a, proprio, ws.pa);
    ws.xa[0].rowwise() += ws.pa.row(0);
  }
  void cache_proprio_tokens(action_cache<Scalar>& cache, cref<Scalar> proprio) const {
    if (!cfg_.proprio_to_actions) return;
    nn::ensure_shape(cache.proprio_tokens, 1, cfg_.action_dim);
    proprio_a_.apply(proprio, cache.proprio_tokens);
  }

  // The action expert's packed weights for action_step.
  void pack_action_expert(action_cache<Scalar>& cache) const {
    if (cache.blocks.size() != action_.size()) cache.blocks.resize(action_.size());
    for (std::size_t l = 0; l < action_.size(); ++l) action_[l].pack(cache.blocks[l]);
    act_in_.pack(cache.action_in);
    act_out_.pack(cache.action_out);
  }

  // Every action block's cross-attention K/V of the action context.
  void fill_context_kv(const matrix<Scalar>& context, std::vector<nn::kv_cache<Scalar>>& out) const {
    if (out.size() != action_.size()) out.resize(action_.size());
    for (std::size_t l = 0; l < action_.size(); ++l) {
      for (auto* b : {&out[l].k, &out[l].v}) nn::ensure_shape(*b, context.rows(), inner_dim());
      action_[l].context_kv(context, out[l].k, out[l].v);
    }
  }

  void size_layer(layer_workspace& lw, index_t s) const {
    for (auto* b : {&lw.q, &lw.k, &lw.v_, &lw.o}) nn::ensure_shape(*b, s, inner_dim());
  }

  void prepare_action(workspace& ws, index_t ta) const {
    const std::size_t n = video_.size();
    if (ws.layers.size() != n) ws.layers.resize(n);
    if (ws.xa.size() != n + 1) ws.xa.resize(n + 1);
    for (auto& m : ws.xa) nn::ensure_shape(m, ta, cfg_.action_dim);
    if (ws.rope_tokens != ta) {
      nn::make_rope_1d(ws.rope_a, ta, cfg_.head_dim, cfg_.rope_theta);
      ws.rope_tokens = ta;
    }
  }

  void prepare(workspace& ws, const video_grid& g, index_t ta) const {
    prepare_action(ws, ta);
    ws.tt_v_rows = g.tokens();
    if (g.tokens() > 0) prepare_video(ws, g);  // no video: its buffers stay as they are (no reallocation)
  }

  void prepare_video(workspace& ws, const video_grid& g) const {
    if (ws.layers.size() != video_.size()) ws.layers.resize(video_.size());
    if (ws.xv.size() != video_.size() + 1) ws.xv.resize(video_.size() + 1);
    for (auto& m : ws.xv) nn::ensure_shape(m, g.tokens(), cfg_.video_dim);
    const auto& r = ws.rope_grid;
    if (r.frames != g.frames || r.height != g.height || r.width != g.width) {
      nn::make_rope_3d(ws.rope_v, g.frames, g.height, g.width, cfg_.head_dim, cfg_.rope_theta);
      ws.rope_grid = g;
    }
  }

  /// ctx = [text; Linear(proprio)] → per-expert context MLPs (the video expert's only with `video`).
  void embed_context(workspace& ws, cref<Scalar> text, cref<Scalar> proprio, bool video = true) const {
    nn::check_cols(text, cfg_.text_dim, "mot text");
    nn::check_shape(proprio, 1, cfg_.proprio_dim, "mot proprio");
    const index_t lc = text.rows() + 1;
    nn::ensure_shape(ws.ctx, lc, cfg_.text_dim);
    nn::ensure_shape(ws.ctx_v, lc, cfg_.video_dim);
    nn::ensure_shape(ws.ctx_a, lc, cfg_.action_dim);
    ws.ctx.topRows(lc - 1) = text;
    proprio_.forward(ws.proprio, proprio, ws.ctx.bottomRows(1));
    if (video) text_v_.forward(ws.text_v, ws.ctx, ws.ctx_v);
    text_a_.forward(ws.text_a, ws.ctx, ws.ctx_a);
  }

  /// Video time rows [0, t_video] (frame 0 → row 0, later frames → row 1); action row [t_action].
  void time_rows(workspace& ws, const video_grid& g, double t_video, index_t ta, double t_action) const {
    nn::ensure_size(ws.t_v, 2);
    ws.t_v << 0.0, t_video;
    if (g.tokens() > 0) {  // no video: tt_v is not read
      nn::ensure_size(ws.tt_v, g.tokens());
      ws.tt_v.setOnes();
      ws.tt_v.head(g.tokens_per_frame()).setZero();
    }
    nn::ensure_size(ws.t_a, 1);
    ws.t_a(0) = t_action;
    nn::ensure_size(ws.tt_a, ta);
    ws.tt_a.setZero();
    nn::ensure_shape(ws.e_v, 2, cfg_.video_dim);
    nn::ensure_shape(ws.e0_v, 2, 6 * cfg_.video_dim);
    nn::ensure_shape(ws.e_a, 1, cfg_.action_dim);
    nn::ensure_shape(ws.e0_a, 1, 6 * cfg_.action_dim);
  }

  mot_config cfg_;
  std::vector<nn::parameter<Scalar>*> video_params_, action_params_;
  nn::linear<Scalar> patch_, act_in_, act_out_, proprio_;
  nn::linear<Scalar> proprio_a_;  // mot_config::proprio_to_actions
  nn::feed_forward<Scalar> text_v_, text_a_;
  nn::time_embedder<Scalar> time_v_, time_a_;
  std::vector<nn::dit_block<Scalar>> video_, action_;
  nn::output_head<Scalar> head_v_;
  nn::sdpa<Scalar> core_;
};

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(mot);

}  // namespace wbwam::model
