// SPDX-License-Identifier: BSD-3-Clause
// One Wan DiT block for a single expert, with adaLN-Zero modulation, forward and backward.
#pragma once

#include <string>

#include "wbwam/nn/attention.hpp"
#include "wbwam/nn/feed_forward.hpp"
#include "wbwam/nn/modulation.hpp"

namespace wbwam::nn {

/// Sizes of a DiT block (Wan2.2-TI2V-5B: dim 3072, ffn 14336, 24 × 128, context 3072, eps 1e-6).
struct dit_block_config {
  index_t dim = 0;          ///< model width D
  index_t ffn_dim = 0;      ///< FFN hidden width
  index_t heads = 0;        ///< attention heads H
  index_t head_dim = 0;     ///< per-head width d_h (inner width H·d_h may differ from D)
  index_t context_dim = 0;  ///< width of the cross-attention context
  double eps = 1e-6;
};

/// A batch stacked along the rows (`finish`, `finish_backward`): sample b's tokens are rows
/// `tokens` segment b, its cross-attention context rows `context` segment b.
struct batch_segments {
  row_segments tokens, context;
};

/// Wan's WanAttentionBlock (wan/modules/model.py), per token s with m = base + e0[τ(s)]:
///   x₁ = x + m₂ ⊙ SelfAttn(LN₁(x) ⊙ (1 + m₁) + m₀)           (LN₁, LN₂ without affine)
///   x₂ = x₁ + CrossAttn(LN₃(x₁), context)                      (LN₃ with affine, no modulation)
///   y  = x₂ + m₅ ⊙ FFN(LN₂(x₂) ⊙ (1 + m₄) + m₃)
/// Parameters "<name>.{modulation, norm3, self_attn.*, cross_attn.*, ffn.{0,2}}.*".
/// With adaLN-Zero init (zero gate chunks, zero time projection) the block starts as
/// y = x + CrossAttn(LN₃(x), context); set `cross_attention = false` for a block without it.
template <class Scalar>
class dit_block {
 public:
  using scalar = Scalar;
  struct workspace {
    typename layer_norm<Scalar>::workspace n1, n2, n3;
    typename qkv_projection<Scalar>::workspace qkv;
    typename sdpa<Scalar>::workspace att;
    typename linear<Scalar>::workspace lo;
    typename cross_attention<Scalar>::workspace ca;
    typename feed_forward<Scalar>::workspace ff;
    matrix<Scalar> m, dm, h1, u1, q, k, v, a, ao, x1, h3, c, x2, h2, u2, f;
    matrix<Scalar> g, du, dh, dx1, dx2, dc, da, dao, dq, dk, dv;
  };

  /// Every projection of the block packed for repeated inference (`pack`, then the `*_apply`
  /// halves with it). A snapshot of the weights: repack after they change.
  struct packed {
    typename qkv_projection<Scalar>::packed qkv;
    typename linear<Scalar>::packed o;
    typename nn::cross_attention<Scalar>::packed cross;
    typename feed_forward<Scalar>::packed ffn;
  };

  dit_block() = default;
  dit_block(parameter_registry<Scalar>& reg,
            const std::string& name,
            const dit_block_config& cfg,
            bool cross_attention = true)
      : cfg_(cfg),
        mod_(reg, name + ".modulation", cfg.dim),
        norm1_(reg, name + ".norm1", cfg.dim, false, cfg.eps),
        norm2_(reg, name + ".norm2", cfg.dim, false, cfg.eps),
        qkv_(reg, name + ".self_attn", cfg.dim, cfg.heads, cfg.head_dim, cfg.eps),
        core_(cfg.heads, cfg.head_dim),
        o_(reg, name + ".self_attn.o", cfg.heads * cfg.head_dim, cfg.dim),
        ffn_(reg, name + ".ffn", cfg.dim, cfg.ffn_dim, cfg.dim),
        has_cross_(cross_attention) {
    if (has_cross_) {
      norm3_ = layer_norm<Scalar>(reg, name + ".norm3", cfg.dim, true, cfg.eps);
      cross_ = nn::cross_attention<Scalar>(reg, name + ".cross_attn", cfg.dim, cfg.context_dim, cfg.heads, cfg.head_dim,
                                           cfg.eps);
    }
  }

  const dit_block_config& config() const { return cfg_; }
  index_t dim() const { return cfg_.dim; }
  index_t inner_dim() const { return cfg_.heads * cfg_.head_dim; }
  bool has_cross_attention() const { return has_cross_; }
  const adaln_modulation<Scalar>& modulation() const { return mod_; }
  const sdpa<Scalar>& core() const { return core_; }

  template <std::uniform_random_bit_generator G>
  void init_default(G& g) const {
    mod_.init_default(g);
    qkv_.init_default(g);
    o_.init_default(g);
    if (has_cross_) cross_.init_default(g);
    ffn_.init_default(g);
  }

  /// x [S, D], e0 [N, 6D] (time_embedder output), tt [S] rows of e0 per token, rope for S tokens
  /// (or nullptr), mask [S, S] (or nullptr), context [L, context_dim] → y [S, D].
  void forward(workspace& ws,
               cref<Scalar> x,
               cref<Scalar> e0,
               const time_index& tt,
               const rope_table<Scalar>* rope,
               const mask_matrix* mask,
               cref<Scalar> context,
               mref<Scalar> y) const {
    const index_t s = x.rows();
    for (auto* b : {&ws.q, &ws.k, &ws.v, &ws.a}) ensure_shape(*b, s, inner_dim());
    attention_inputs(ws, x, e0, tt, rope, ws.q, ws.k, ws.v);
    core_.forward(ws.att, ws.q, ws.k, ws.v, mask, ws.a);
    finish(ws, x, ws.a, tt, context, y);
  }

  /// dy [S, D] → dx [S, D] (overwritten); de0 [N, 6D] += ∂L/∂e0; dcontext [L, context_dim] +=
  /// ∂L/∂context (empty: skipped); parameter gradients accumulate.
  void backward(workspace& ws,
                const time_index& tt,
                const rope_table<Scalar>* rope,
                cref<Scalar> dy,
                mref<Scalar> dx,
                mref<Scalar> de0,
                mref<Scalar> dcontext) const {
    const index_t s = ws.x1.rows();
    for (auto* b : {&ws.da, &ws.dq, &ws.dk, &ws.dv}) ensure_shape(*b, s, inner_dim());
    finish_backward(ws, tt, dy, dx, ws.da, dcontext);
    core_.backward(ws.att, ws.q, ws.k, ws.v, ws.da, ws.dq, ws.dk, ws.dv);
    attention_inputs_backward(ws, tt, rope, ws.dq, ws.dk, ws.dv, dx, de0);
  }

  // --- the two halves around the attention core (the Mixture-of-Transformers joins two experts'
  // --- attention inputs in one sdpa and then finishes each expert with its own half) ----------

  /// m = base + e0; q, k, v [S, H·d_h] of LN₁(x) ⊙ (1 + m₁) + m₀.
  void attention_inputs(workspace& ws,
                        cref<Scalar> x,
                        cref<Scalar> e0,
                        const time_index& tt,
                        const rope_table<Scalar>* rope,
                        mref<Scalar> q,
                        mref<Scalar> k,
                        mref<Scalar> v) const {
    const index_t s = x.rows(), d = cfg_.dim;
    check_cols(x, d, "dit_block x");
    ensure_shape(ws.h1, s, d);
    ensure_shape(ws.u1, s, d);
    ensure_shape(ws.m, e0.rows(), 6 * d);
    mod_.forward(e0, ws.m);
    norm1_.forward(ws.n1, x, ws.h1);
    modulate<Scalar>(ws.h1, ws.m, 0, tt, ws.u1);
    qkv_.forward(ws.qkv, ws.u1, rope, q, k, v);
  }

  /// Given the attention output a [S, H·d_h] of this expert's queries (before the output projection):
  /// x₁ = x + m₂ ⊙ O(a), the cross-attention and the modulated FFN → y [S, D]. With `batch`, the
  /// rows are a stacked batch whose samples each attend to their own context rows (everything else
  /// is token-wise); nullptr: one sample.
  void finish(workspace& ws,
              cref<Scalar> x,
              cref<Scalar> a,
              const time_index& tt,
              cref<Scalar> context,
              mref<Scalar> y,
              const batch_segments* batch = nullptr) const {
    const index_t s = x.rows(), d = cfg_.dim;
    check_shape(y, s, d, "dit_block y");
    check_shape(a, s, inner_dim(), "dit_block attention output");
    for (auto* b : {&ws.ao, &ws.x1, &ws.h3, &ws.c, &ws.x2, &ws.h2, &ws.u2, &ws.f}) ensure_shape(*b, s, d);
    o_.forward(ws.lo, a, ws.ao);
    ws.x1 = x;
    gated_residual<Scalar>(ws.ao, ws.m, 2, tt, ws.x1);
    ws.x2 = ws.x1;
    if (has_cross_) {
      norm3_.forward(ws.n3, ws.x1, ws.h3);
      if (batch)
        cross_.forward_segments(ws.ca, ws.h3, context, batch->tokens, batch->context, ws.c);
      else
        cross_.forward(ws.ca, ws.h3, context, ws.c);
      ws.x2 += ws.c;
    }
    norm2_.forward(ws.n2, ws.x2, ws.h2);
    modulate<Scalar>(ws.h2, ws.m, 3, tt, ws.u2);
    ffn_.forward(ws.ff, ws.u2, ws.f);
    y = ws.x2;
    gated_residual<Scalar>(ws.f, ws.m, 5, tt, y);
  }

  // --- inference halves (nothing is cached for backward; the workspace lends scratch buffers) ---

  void pack(packed& p) const {
    qkv_.pack(p.qkv);
    o_.pack(p.o);
    if (has_cross_) cross_.pack(p.cross);
    ffn_.pack(p.ffn);
  }

  /// Inference `attention_inputs` (optionally with the packed weights of `pack`): also leaves
  /// m = base + e0 in the workspace for `finish_apply`.
  void attention_inputs_apply(workspace& ws,
                              cref<Scalar> x,
                              cref<Scalar> e0,
                              const time_index& tt,
                              const rope_table<Scalar>* rope,
                              mref<Scalar> q,
                              mref<Scalar> k,
                              mref<Scalar> v,
                              const packed* p = nullptr) const {
    const index_t s = x.rows(), d = cfg_.dim;
    check_cols(x, d, "dit_block x");
    ensure_shape(ws.h1, s, d);
    ensure_shape(ws.m, e0.rows(), 6 * d);
    mod_.forward(e0, ws.m);
    norm1_.apply(x, ws.h1);
    modulate<Scalar>(ws.h1, ws.m, 0, tt, ws.h1);
    if (p)
      qkv_.apply(p->qkv, ws.h1, rope, q, k, v);
    else
      qkv_.apply(ws.h1, rope, q, k, v);
  }

  /// The cross-attention keys and values of a context (cross_attention::context_kv), [L, H·d_h] each.
  void context_kv(cref<Scalar> context, mref<Scalar> k, mref<Scalar> v) const {
    WBWAM_CHECK(has_cross_, "dit_block::context_kv: the block has no cross-attention");
    cross_.context_kv(context, k, v);
  }

  /// Inference `finish` after `attention_inputs_apply`, with the cross-attention's context K/V
  /// precomputed by `context_kv` (ignored without cross-attention). Equals `finish` on that context.
  void finish_apply(workspace& ws,
                    cref<Scalar> x,
                    cref<Scalar> a,
                    const time_index& tt,
                    cref<Scalar> context_k,
                    cref<Scalar> context_v,
                    mref<Scalar> y,
                    const packed* p = nullptr) const {
    const index_t s = x.rows(), d = cfg_.dim;
    check_shape(y, s, d, "dit_block y");
    check_shape(a, s, inner_dim(), "dit_block attention output");
    for (auto* b : {&ws.ao, &ws.x1, &ws.h3, &ws.c, &ws.h2}) ensure_shape(*b, s, d);
    if (p)
      o_.apply(p->o, a, ws.ao);
    else
      o_.apply(a, ws.ao);
    ws.x1 = x;
    gated_residual<Scalar>(ws.ao, ws.m, 2, tt, ws.x1);
    if (has_cross_) {
      norm3_.apply(ws.x1, ws.h3);
      cross_.apply_with_kv(ws.ca, ws.h3, context_k, context_v, ws.c, p ? &p->cross : nullptr);
      ws.x1 += ws.c;
    }
    norm2_.apply(ws.x1, ws.h2);
    modulate<Scalar>(ws.h2, ws.m, 3, tt, ws.h2);
    if (p)
      ffn_.apply(p->ffn, ws.h2, ws.ao, ws.ff.h);
    else
      ffn_.apply(ws.h2, ws.ao, ws.ff.h);
    y = ws.x1;
    gated_residual<Scalar>(ws.ao, ws.m, 5, tt, y);
  }

  /// Backward of `finish`: dy → dx_residual = ∂L/∂x along the residual path (overwritten),
  /// da = ∂L/∂a (overwritten), dcontext += ∂L/∂context. Starts this block's ∂m accumulation.
  /// `batch`: the segments of the forward (nullptr: one sample).
  void finish_backward(workspace& ws,
                       const time_index& tt,
                       cref<Scalar> dy,
                       mref<Scalar> dx_residual,
                       mref<Scalar> da,
                       mref<Scalar> dcontext,
                       const batch_segments* batch = nullptr) const {
    const index_t s = ws.x1.rows(), d = cfg_.dim;
    check_shape(dy, s, d, "dit_block backward dy");
    check_shape(dx_residual, s, d, "dit_block backward dx");
    for (auto* b : {&ws.g, &ws.du, &ws.dh, &ws.dx1, &ws.dx2, &ws.dao}) ensure_shape(*b, s, d);
    ensure_shape(ws.dm, ws.m.rows(), ws.m.cols());
    ws.dm.setZero();
    // y = x₂ + m₅ ⊙ f
    gated_residual_backward<Scalar>(ws.f, ws.m, 5, tt, dy, ws.g, ws.dm);
    ffn_.backward(ws.ff, ws.g, ws.du);
    modulate_backward<Scalar>(ws.h2, ws.m, 3, tt, ws.du, ws.dh, ws.dm);
    norm2_.backward(ws.n2, ws.dh, ws.dx2);
    ws.dx2 += dy;
    // x₂ = x₁ + c
    ws.dx1 = ws.dx2;
    if (has_cross_) {
      const bool want_dc = dcontext.size() != 0;
      if (want_dc) ensure_shape(ws.dc, dcontext.rows(), dcontext.cols());
      if (batch)
        cross_.backward_segments(ws.ca, batch->tokens, batch->context, ws.dx2, ws.dh,
                                 want_dc ? mref<Scalar>(ws.dc) : no_grad<Scalar>());
      else
        cross_.backward(ws.ca, ws.dx2, ws.dh, want_dc ? mref<Scalar>(ws.dc) : no_grad<Scalar>());
      if (want_dc) dcontext += ws.dc;
      norm3_.backward(ws.n3, ws.dh, ws.g);
      ws.dx1 += ws.g;
    }
    // x₁ = x + m₂ ⊙ O(a)
    gated_residual_backward<Scalar>(ws.ao, ws.m, 2, tt, ws.dx1, ws.dao, ws.dm);
    o_.backward(ws.lo, ws.dao, da);
    dx_residual = ws.dx1;
  }

  /// Backward of `attention_inputs`: dq, dk, dv → dx += ∂L/∂x, de0 += ∂L/∂e0 (ends the ∂m accumulation).
  void attention_inputs_backward(workspace& ws,
                                 const time_index& tt,
                                 const rope_table<Scalar>* rope,
                                 cref<Scalar> dq,
                                 cref<Scalar> dk,
                                 cref<Scalar> dv,
                                 mref<Scalar> dx,
                                 mref<Scalar> de0) const {
    qkv_.backward(ws.qkv, rope, dq, dk, dv, ws.du);
    modulate_backward<Scalar>(ws.h1, ws.m, 0, tt, ws.du, ws.dh, ws.dm);
    norm1_.backward(ws.n1, ws.dh, ws.g);
    dx += ws.g;
    mod_.backward(ws.dm, de0);
  }

 private:
  dit_block_config cfg_;
  adaln_modulation<Scalar> mod_;
  layer_norm<Scalar> norm1_, norm2_, norm3_;
  qkv_projection<Scalar> qkv_;
  sdpa<Scalar> core_;
  linear<Scalar> o_;
  nn::cross_attention<Scalar> cross_;
  feed_forward<Scalar> ffn_;
  bool has_cross_ = true;
};

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(dit_block);

}  // namespace wbwam::nn
