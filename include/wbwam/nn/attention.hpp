// SPDX-License-Identifier: BSD-3-Clause
// Multi-head attention: the scaled dot-product core with a boolean mask, Wan's self-attention
// (q/k RMSNorm over all heads, RoPE) with a per-layer K/V cache, and cross-attention to a context.
#pragma once

#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "wbwam/nn/detail/attention_kernels.hpp"
#include "wbwam/nn/linear.hpp"
#include "wbwam/nn/norm.hpp"
#include "wbwam/nn/rope.hpp"

namespace wbwam::nn {

/// Scaled dot-product attention (Vaswani et al. 2017, eq. 1) per head h over q [Sq, H·d_h],
/// k, v [Sk, H·d_h]: out_h = softmax(q_h k_hᵀ / sqrt(d_h) + log M) v_h, M the boolean mask [Sq, Sk]
/// (true = may attend; nullptr = all true).
/// A fully masked query row attends to nothing: its probabilities and output are 0 and it passes
/// no gradient (PyTorch's SDPA would return NaN there; we choose a defined, finite value).
template <class Scalar>
class sdpa {
 public:
  using scalar = Scalar;
  struct workspace {
    matrix<Scalar> probs;  // [H·Sq, Sk], head h in rows [h·Sq, (h+1)·Sq)
    matrix<Scalar> dp;
    vector<Scalar> rowdot;
    detail::packed_weight<Scalar> kh, vh;  // apply's per-head packed k and vᵀ
  };

  sdpa() = default;
  sdpa(index_t heads, index_t head_dim) : heads_(heads), head_dim_(head_dim) {
    WBWAM_CHECK(heads > 0 && head_dim > 0, "sdpa: expected heads > 0 and head_dim > 0, got ", heads, ", ", head_dim);
  }
  index_t heads() const { return heads_; }
  index_t head_dim() const { return head_dim_; }
  index_t inner_dim() const { return heads_ * head_dim_; }
  Scalar scale() const {
    using std::sqrt;
    return Scalar(1) / sqrt(static_cast<Scalar>(head_dim_));
  }

  void forward(
      workspace& ws, cref<Scalar> q, cref<Scalar> k, cref<Scalar> v, const mask_matrix* mask, mref<Scalar> out) const {
    check(q, k, v, mask);
    check_shape(out, q.rows(), inner_dim(), "sdpa output");
    detail::sdpa_forward(q, k, v, mask, heads_, head_dim_, scale(), ws.probs, out);
  }

  /// Inference `forward` (nothing kept for backward but the probabilities): float and double run
  /// both products through the packed kernel, other scalars `forward`'s products. Equal to
  /// `forward` up to rounding; no allocation after the first call at a size.
  void apply(
      workspace& ws, cref<Scalar> q, cref<Scalar> k, cref<Scalar> v, const mask_matrix* mask, mref<Scalar> out) const {
    check(q, k, v, mask);
    check_shape(out, q.rows(), inner_dim(), "sdpa output");
    if constexpr (detail::gemm_vectorized<Scalar>)
      detail::sdpa_apply(q, k, v, mask, heads_, head_dim_, scale(), ws.probs, ws.kh, ws.vh, out);
    else
      detail::sdpa_forward(q, k, v, mask, heads_, head_dim_, scale(), ws.probs, out);
  }

  /// Cached keys and values packed once for `apply_cached` (per head: scale · k_h and v_hᵀ in the
  /// packed product's panels). A snapshot of the K/V it was packed from: pack again after they change.
  struct packed_kv {
    std::vector<detail::packed_weight<Scalar>> k, v;  // per head
    index_t length = 0;                               // C, the cached tokens
  };
  /// Packs k, v [C, H·d_h] (C may be 0). No allocation after the first call at a size.
  void pack_kv(cref<Scalar> k, cref<Scalar> v, packed_kv& p) const {
    check_cols(k, inner_dim(), "sdpa pack_kv k");
    check_shape(v, k.rows(), inner_dim(), "sdpa pack_kv v");
    if (p.k.size() != static_cast<std::size_t>(heads_)) p.k.resize(static_cast<std::size_t>(heads_));
    if (p.v.size() != static_cast<std::size_t>(heads_)) p.v.resize(static_cast<std::size_t>(heads_));
    p.length = k.rows();
    if (p.length == 0) return;
    for (index_t h = 0; h < heads_; ++h)
      detail::pack_head_kv(k, v, h, head_dim_, scale(), p.k[static_cast<std::size_t>(h)],
                           p.v[static_cast<std::size_t>(h)]);
  }

  /// `apply` over the keys [cached ; k] and values [cached ; v] without re-packing the cached part:
  /// only the Sk new keys are packed per call, and the score and output products are split into
  /// the cached part and the new part (the output's second product continues the first's sums).
  /// `mask` is [Sq, C + Sk] (nullptr = all). Equals `apply` on the concatenated K/V bit for bit
  /// (every score and output is the same sequential sum; tested). No allocation after the first
  /// call at a size.
  void apply_cached(workspace& ws,
                    cref<Scalar> q,
                    const packed_kv& cached,
                    cref<Scalar> k,
                    cref<Scalar> v,
                    const mask_matrix* mask,
                    mref<Scalar> out) const {
    check_cols(q, inner_dim(), "sdpa q");
    check_cols(k, inner_dim(), "sdpa k");
    check_shape(v, k.rows(), inner_dim(), "sdpa v");
    WBWAM_CHECK(cached.length == 0 || (cached.k.size() == static_cast<std::size_t>(heads_) &&
                                       cached.v.size() == static_cast<std::size_t>(heads_)),
                "sdpa apply_cached: expected K/V packed for ", heads_, " heads (pack_kv), got ", cached.k.size());
    WBWAM_CHECK(cached.length == 0 || (cached.k[0].in == head_dim_ && cached.k[0].out == cached.length),
                "sdpa apply_cached: expected K/V packed at head_dim ", head_dim_, " for ", cached.length, " tokens");
    WBWAM_CHECK(cached.length + k.rows() > 0, "sdpa apply_cached: expected at least one key, got none");
    if (mask) check_shape(*mask, q.rows(), cached.length + k.rows(), "sdpa apply_cached mask");
    check_shape(out, q.rows(), inner_dim(), "sdpa output");
    detail::sdpa_apply_cached(q, cached.k.data(), cached.v.data(), cached.length, k, v, mask, heads_, head_dim_, scale(),
                              ws.probs, ws.kh, ws.vh, out);
  }

  /// Needs the q, k, v of the last forward on `ws` (the caller owns them). dq, dk, dv are written.
  void backward(workspace& ws,
                cref<Scalar> q,
                cref<Scalar> k,
                cref<Scalar> v,
                cref<Scalar> dout,
                mref<Scalar> dq,
                mref<Scalar> dk,
                mref<Scalar> dv) const {
    check(q, k, v, nullptr);
    WBWAM_CHECK(ws.probs.rows() == heads_ * q.rows() && ws.probs.cols() == k.rows(),
                "sdpa backward: expected the q, k of the last forward (", ws.probs.rows() / heads_, " x ",
                ws.probs.cols(), " tokens), got ", q.rows(), " x ", k.rows());
    check_shape(dout, q.rows(), inner_dim(), "sdpa backward dout");
    check_shape(dq, q.rows(), inner_dim(), "sdpa backward dq");
    check_shape(dk, k.rows(), inner_dim(), "sdpa backward dk");
    check_shape(dv, v.rows(), inner_dim(), "sdpa backward dv");
    detail::sdpa_backward(q, k, v, ws.probs, dout, heads_, head_dim_, scale(), ws.dp, ws.rowdot, dq, dk, dv);
  }

 private:
  void check(const cref<Scalar>& q, const cref<Scalar>& k, const cref<Scalar>& v, const mask_matrix* mask) const {
    check_cols(q, inner_dim(), "sdpa q");
    check_cols(k, inner_dim(), "sdpa k");
    check_shape(v, k.rows(), inner_dim(), "sdpa v");
    if (mask) check_shape(*mask, q.rows(), k.rows(), "sdpa mask");
  }
  index_t heads_ = 0, head_dim_ = 0;
};

/// The samples of a batch stacked along the rows of one matrix: sample b owns rows
/// [first[b], first[b + 1]). The token-wise layers run once over all rows; attention runs per
/// sample (model/mot.hpp "Batched action forward", docs/model.md "The batched training step").
struct row_segments {
  std::span<const index_t> first;  ///< count() + 1 offsets, first[0] = 0, non-decreasing
  index_t count() const { return static_cast<index_t>(first.size()) - 1; }
  index_t begin(index_t b) const { return first[static_cast<std::size_t>(b)]; }
  index_t rows(index_t b) const { return first[static_cast<std::size_t>(b) + 1] - first[static_cast<std::size_t>(b)]; }
  index_t total() const { return first.empty() ? 0 : first.back(); }
};

namespace detail {
inline void check_segments(const row_segments& s, index_t rows, const char* what) {
  WBWAM_CHECK(s.first.size() >= 2 && s.first.front() == 0 && s.total() == rows, what,
              ": expected segments covering the ", rows, " rows from row 0, got ", s.first.size(), " offsets ending at ",
              s.total());
  for (index_t b = 0; b < s.count(); ++b)
    WBWAM_CHECK(s.rows(b) >= 0, what, ": segment ", b, " has a negative row count ", s.rows(b));
}
}  // namespace detail

/// One layer's cached keys and values [C, H·d_h] (after q/k norm and RoPE), e.g. the video
/// expert's frame-0 tokens prefilled once per observation.
template <class Scalar>
struct kv_cache {
  matrix<Scalar> k, v;
  index_t length() const { return k.rows(); }
};

/// The q, k, v projections of one expert: q = RoPE(RMSNorm(x W_qᵀ + b_q)), k likewise, v = x W_vᵀ + b_v,
/// each [S, H·d_h]; x [S, model_dim]. Parameters "<name>.{q,k,v}.{weight,bias}" and
/// "<name>.norm_{q,k}.weight" (Wan's WanSelfAttention names). RMSNorm spans all heads (Wan).
template <class Scalar>
class qkv_projection {
 public:
  using scalar = Scalar;
  struct workspace {
    typename linear<Scalar>::workspace lq, lk, lv;
    typename rms_norm<Scalar>::workspace nq, nk;
    matrix<Scalar> qr, kr, g, dr, dxa;
  };

  qkv_projection() = default;
  qkv_projection(parameter_registry<Scalar>& reg,
                 const std::string& name,
                 index_t model_dim,
                 index_t heads,
                 index_t head_dim,
                 double eps = 1e-6)
      : q_(reg, name + ".q", model_dim, heads * head_dim),
        k_(reg, name + ".k", model_dim, heads * head_dim),
        v_(reg, name + ".v", model_dim, heads * head_dim),
        norm_q_(reg, name + ".norm_q", heads * head_dim, eps),
        norm_k_(reg, name + ".norm_k", heads * head_dim, eps),
        heads_(heads),
        head_dim_(head_dim) {}

  index_t model_dim() const { return q_.input_dim(); }
  index_t inner_dim() const { return heads_ * head_dim_; }
  index_t heads() const { return heads_; }
  index_t head_dim() const { return head_dim_; }
  template <std::uniform_random_bit_generator G>
  void init_default(G& g) const {
    q_.init_default(g);
    k_.init_default(g);
    v_.init_default(g);
  }

  /// `rope` may be nullptr (no rotation); its table must cover x.rows() tokens.
  void apply(cref<Scalar> x, const rope_table<Scalar>* rope, mref<Scalar> q, mref<Scalar> k, mref<Scalar> v) const {
    q_.apply(x, q);
    norm_q_.apply(q, q);
    k_.apply(x, k);
    norm_k_.apply(k, k);
    if (rope) {
      rope_apply(*rope, q);
      rope_apply(*rope, k);
    }
    v_.apply(x, v);
  }

  /// The three projections packed for repeated inference (linear::pack).
  struct packed {
    typename linear<Scalar>::packed q, k, v;
  };
  void pack(packed& p) const {
    q_.pack(p.q);
    k_.pack(p.k);
    v_.pack(p.v);
  }
  /// `apply` with packed projections (no allocation).
  void apply(const packed& p,
             cref<Scalar> x,
             const rope_table<Scalar>* rope,
             mref<Scalar> q,
             mref<Scalar> k,
             mref<Scalar> v) const {
    check_cols(x, model_dim(), "qkv_projection input");
    check_shape(q, x.rows(), inner_dim(), "qkv_projection q");
    check_shape(k, x.rows(), inner_dim(), "qkv_projection k");
    check_shape(v, x.rows(), inner_dim(), "qkv_projection v");
    q_.apply(p.q, x, q);
    norm_q_.apply(q, q);
    k_.apply(p.k, x, k);
    norm_k_.apply(k, k);
    if (rope) {
      rope_apply(*rope, q);
      rope_apply(*rope, k);
    }
    v_.apply(p.v, x, v);
  }

  void forward(workspace& ws,
               cref<Scalar> x,
               const rope_table<Scalar>* rope,
               mref<Scalar> q,
               mref<Scalar> k,
               mref<Scalar> v) const {
    ensure_shape(ws.qr, x.rows(), inner_dim());
    ensure_shape(ws.kr, x.rows(), inner_dim());
    q_.forward(ws.lq, x, ws.qr);
    norm_q_.forward(ws.nq, ws.qr, q);
    k_.forward(ws.lk, x, ws.kr);
    norm_k_.forward(ws.nk, ws.kr, k);
    if (rope) {
      rope_apply(*rope, q);
      rope_apply(*rope, k);
    }
    v_.forward(ws.lv, x, v);
  }

  /// ∂L/∂q, ∂L/∂k, ∂L/∂v (of the outputs) → dx [S, model_dim] (overwritten) + parameter gradients.
  void backward(workspace& ws,
                const rope_table<Scalar>* rope,
                cref<Scalar> dq,
                cref<Scalar> dk,
                cref<Scalar> dv,
                mref<Scalar> dx) const {
    const index_t s = ws.qr.rows();
    ensure_shape(ws.g, s, inner_dim());
    ensure_shape(ws.dr, s, inner_dim());
    ensure_shape(ws.dxa, s, model_dim());
    const bool want_dx = dx.size() != 0;
    mref<Scalar> dxa = want_dx ? mref<Scalar>(ws.dxa) : mref<Scalar>(dx);
    ws.g = dq;
    if (rope) rope_apply_inverse(*rope, ws.g);
    norm_q_.backward(ws.nq, ws.g, ws.dr);
    q_.backward(ws.lq, ws.dr, dx);
    ws.g = dk;
    if (rope) rope_apply_inverse(*rope, ws.g);
    norm_k_.backward(ws.nk, ws.g, ws.dr);
    k_.backward(ws.lk, ws.dr, dxa);
    if (want_dx) dx += ws.dxa;
    v_.backward(ws.lv, dv, dxa);
    if (want_dx) dx += ws.dxa;
  }

 private:
  linear<Scalar> q_, k_, v_;
  rms_norm<Scalar> norm_q_, norm_k_;
  index_t heads_ = 0, head_dim_ = 0;
};

/// Wan's self-attention for one expert: y = O(sdpa(qkv_projection(x), mask)), with parameters
/// "<name>.{q,k,v,o,norm_q,norm_k}.*". The Mixture-of-Transformers joins two experts' qkv
/// projections in one sdpa instead; this class is the single-expert composition.
template <class Scalar>
class self_attention {
 public:
  using scalar = Scalar;
  struct workspace {
    typename qkv_projection<Scalar>::workspace qkv;
    typename sdpa<Scalar>::workspace att;
    typename linear<Scalar>::workspace lo;
    matrix<Scalar> q, k, v, a, da, dq, dk, dv, kc, vc;
  };

  self_attention() = default;
  self_attention(parameter_registry<Scalar>& reg,
                 const std::string& name,
                 index_t model_dim,
                 index_t heads,
                 index_t head_dim,
                 double eps = 1e-6)
      : qkv_(reg, name, model_dim, heads, head_dim, eps),
        core_(heads, head_dim),
        o_(reg, name + ".o", heads * head_dim, model_dim) {}

  index_t model_dim() const { return qkv_.model_dim(); }
  index_t inner_dim() const { return qkv_.inner_dim(); }
  const qkv_projection<Scalar>& qkv() const { return qkv_; }
  const sdpa<Scalar>& core() const { return core_; }
  const linear<Scalar>& o() const { return o_; }
  template <std::uniform_random_bit_generator G>
  void init_default(G& g) const {
    qkv_.init_default(g);
    o_.init_default(g);
  }

  void forward(
      workspace& ws, cref<Scalar> x, const rope_table<Scalar>* rope, const mask_matrix* mask, mref<Scalar> y) const {
    size(ws, x.rows());
    qkv_.forward(ws.qkv, x, rope, ws.q, ws.k, ws.v);
    core_.forward(ws.att, ws.q, ws.k, ws.v, mask, ws.a);
    o_.forward(ws.lo, ws.a, y);
  }

  void backward(workspace& ws, const rope_table<Scalar>* rope, cref<Scalar> dy, mref<Scalar> dx) const {
    const index_t s = ws.q.rows();
    ensure_shape(ws.da, s, inner_dim());
    ensure_shape(ws.dq, s, inner_dim());
    ensure_shape(ws.dk, s, inner_dim());
    ensure_shape(ws.dv, s, inner_dim());
    o_.backward(ws.lo, dy, ws.da);
    core_.backward(ws.att, ws.q, ws.k, ws.v, ws.da, ws.dq, ws.dk, ws.dv);
    qkv_.backward(ws.qkv, rope, ws.dq, ws.dk, ws.dv, dx);
  }

  /// Inference forward that also stores this call's K/V in `cache` (the prefill of a K/V cache).
  void prefill(workspace& ws,
               cref<Scalar> x,
               const rope_table<Scalar>* rope,
               const mask_matrix* mask,
               mref<Scalar> y,
               kv_cache<Scalar>& cache) const {
    size(ws, x.rows());
    qkv_.apply(x, rope, ws.q, ws.k, ws.v);
    core_.forward(ws.att, ws.q, ws.k, ws.v, mask, ws.a);
    o_.apply(ws.a, y);
    cache.k = ws.k;
    cache.v = ws.v;
  }

  /// Inference forward of new tokens x [S, D] whose queries attend to [cached K/V ; own K/V];
  /// `mask` is [S, C + S] (nullptr = all). Equals the rows of a joint forward over
  /// [cached tokens ; x] whenever the cached tokens do not attend to x.
  void forward_cached(workspace& ws,
                      cref<Scalar> x,
                      const rope_table<Scalar>* rope,
                      const kv_cache<Scalar>& cache,
                      const mask_matrix* mask,
                      mref<Scalar> y) const {
    check_cols(cache.k, inner_dim(), "kv_cache k");
    check_shape(cache.v, cache.length(), inner_dim(), "kv_cache v");
    const index_t s = x.rows(), c = cache.length();
    ensure_shape(ws.kc, c + s, inner_dim());
    ensure_shape(ws.vc, c + s, inner_dim());
    ensure_shape(ws.q, s, inner_dim());
    ensure_shape(ws.a, s, inner_dim());
    ws.kc.topRows(c) = cache.k;
    ws.vc.topRows(c) = cache.v;
    qkv_.apply(x, rope, ws.q, ws.kc.bottomRows(s), ws.vc.bottomRows(s));
    core_.forward(ws.att, ws.q, ws.kc, ws.vc, mask, ws.a);
    o_.apply(ws.a, y);
  }

 private:
  void size(workspace& ws, index_t s) const {
    ensure_shape(ws.q, s, inner_dim());
    ensure_shape(ws.k, s, inner_dim());
    ensure_shape(ws.v, s, inner_dim());
    ensure_shape(ws.a, s, inner_dim());
  }
  qkv_projection<Scalar> qkv_;
  sdpa<Scalar> core_;
  linear<Scalar> o_;
};

/// Wan's cross-attention to a context c [L, context_dim] (text tokens + proprio token):
/// y = O(sdpa(RMSNorm(x W_qᵀ + b_q), RMSNorm(c W_kᵀ + b_k), c W_vᵀ + b_v)), no RoPE, no mask (Wan
/// attends to all context tokens, padding included). Parameters "<name>.{q,k,v,o,norm_q,norm_k}.*".
template <class Scalar>
class cross_attention {
 public:
  using scalar = Scalar;
  struct workspace {
    typename linear<Scalar>::workspace lq, lk, lv, lo;
    typename rms_norm<Scalar>::workspace nq, nk;
    typename sdpa<Scalar>::workspace att;
    matrix<Scalar> qr, kr, q, k, v, a, da, dq, dk, dv, dqr, dkr, dca;
    std::vector<typename sdpa<Scalar>::workspace> seg_att;  // forward_segments: one per sample
  };

  cross_attention() = default;
  cross_attention(parameter_registry<Scalar>& reg,
                  const std::string& name,
                  index_t model_dim,
                  index_t context_dim,
                  index_t heads,
                  index_t head_dim,
                  double eps = 1e-6)
      : q_(reg, name + ".q", model_dim, heads * head_dim),
        k_(reg, name + ".k", context_dim, heads * head_dim),
        v_(reg, name + ".v", context_dim, heads * head_dim),
        o_(reg, name + ".o", heads * head_dim, model_dim),
        norm_q_(reg, name + ".norm_q", heads * head_dim, eps),
        norm_k_(reg, name + ".norm_k", heads * head_dim, eps),
        core_(heads, head_dim) {}

  index_t model_dim() const { return q_.input_dim(); }
  index_t context_dim() const { return k_.input_dim(); }
  index_t inner_dim() const { return core_.inner_dim(); }
  template <std::uniform_random_bit_generator G>
  void init_default(G& g) const {
    q_.init_default(g);
    k_.init_default(g);
    v_.init_default(g);
    o_.init_default(g);
  }

  void forward(workspace& ws, cref<Scalar> x, cref<Scalar> context, mref<Scalar> y) const {
    project(ws, x, context);
    core_.forward(ws.att, ws.q, ws.k, ws.v, nullptr, ws.a);
    o_.forward(ws.lo, ws.a, y);
  }

  /// `forward` of a batch stacked along the rows: the queries of sample b (rows `xs` segment b of x)
  /// attend to its own context (rows `cs` segment b of `context`). The four projections run once
  /// over all rows; the attention per sample. Equals `forward` per sample up to rounding.
  void forward_segments(
      workspace& ws, cref<Scalar> x, cref<Scalar> context, row_segments xs, row_segments cs, mref<Scalar> y) const {
    const index_t s = x.rows(), l = context.rows();
    detail::check_segments(xs, s, "cross_attention queries");
    detail::check_segments(cs, l, "cross_attention context");
    WBWAM_CHECK(xs.count() == cs.count(), "cross_attention: expected as many context segments as query segments (",
                xs.count(), "), got ", cs.count());
    project(ws, x, context);
    if (ws.seg_att.size() < static_cast<std::size_t>(xs.count())) ws.seg_att.resize(static_cast<std::size_t>(xs.count()));
    for (index_t b = 0; b < xs.count(); ++b)
      core_.forward(ws.seg_att[static_cast<std::size_t>(b)], ws.q.middleRows(xs.begin(b), xs.rows(b)),
                    ws.k.middleRows(cs.begin(b), cs.rows(b)), ws.v.middleRows(cs.begin(b), cs.rows(b)), nullptr,
                    ws.a.middleRows(xs.begin(b), xs.rows(b)));
    o_.forward(ws.lo, ws.a, y);
  }

  /// Backward of `forward_segments` (the same segments): dx and dcontext as in `backward`.
  void backward_segments(
      workspace& ws, row_segments xs, row_segments cs, cref<Scalar> dy, mref<Scalar> dx, mref<Scalar> dcontext) const {
    const index_t s = ws.q.rows(), l = ws.k.rows();
    detail::check_segments(xs, s, "cross_attention backward queries");
    detail::check_segments(cs, l, "cross_attention backward context");
    WBWAM_CHECK(ws.seg_att.size() >= static_cast<std::size_t>(xs.count()),
                "cross_attention backward_segments: expected the segments of the last forward_segments");
    ensure_shape(ws.da, s, inner_dim());
    ensure_shape(ws.dq, s, inner_dim());
    ensure_shape(ws.dk, l, inner_dim());
    ensure_shape(ws.dv, l, inner_dim());
    o_.backward(ws.lo, dy, ws.da);
    for (index_t b = 0; b < xs.count(); ++b) {
      const index_t x0 = xs.begin(b), xn = xs.rows(b), c0 = cs.begin(b), cn = cs.rows(b);
      core_.backward(ws.seg_att[static_cast<std::size_t>(b)], ws.q.middleRows(x0, xn), ws.k.middleRows(c0, cn),
                     ws.v.middleRows(c0, cn), ws.da.middleRows(x0, xn), ws.dq.middleRows(x0, xn),
                     ws.dk.middleRows(c0, cn), ws.dv.middleRows(c0, cn));
    }
    projections_backward(ws, dx, dcontext);
  }

  /// The context's keys and values k = RMSNorm(c W_kᵀ + b_k), v = c W_vᵀ + b_v, each [L, H·d_h]. They
  /// depend only on the context, so a denoising loop over a fixed context computes them once.
  void context_kv(cref<Scalar> context, mref<Scalar> k, mref<Scalar> v) const {
    k_.apply(context, k);
    norm_k_.apply(k, k);
    v_.apply(context, v);
  }

  /// The query and output projections packed for repeated inference (linear::pack).
  struct packed {
    typename linear<Scalar>::packed q, o;
  };
  void pack(packed& p) const {
    q_.pack(p.q);
    o_.pack(p.o);
  }

  /// Inference forward with the context's K/V from `context_kv` (nothing cached for backward; the
  /// workspace only lends scratch buffers), optionally with packed projections. Equals `forward`
  /// on that context.
  void apply_with_kv(
      workspace& ws, cref<Scalar> x, cref<Scalar> k, cref<Scalar> v, mref<Scalar> y, const packed* p = nullptr) const {
    const index_t s = x.rows();
    check_shape(k, v.rows(), inner_dim(), "cross_attention cached k");
    check_cols(v, inner_dim(), "cross_attention cached v");
    ensure_shape(ws.q, s, inner_dim());
    ensure_shape(ws.a, s, inner_dim());
    if (p)
      q_.apply(p->q, x, ws.q);
    else
      q_.apply(x, ws.q);
    norm_q_.apply(ws.q, ws.q);
    core_.apply(ws.att, ws.q, k, v, nullptr, ws.a);
    if (p)
      o_.apply(p->o, ws.a, y);
    else
      o_.apply(ws.a, y);
  }

  /// dx [S, model_dim] and dcontext [L, context_dim] are overwritten (either may be empty to skip).
  void backward(workspace& ws, cref<Scalar> dy, mref<Scalar> dx, mref<Scalar> dcontext) const {
    const index_t s = ws.q.rows(), l = ws.k.rows();
    ensure_shape(ws.da, s, inner_dim());
    ensure_shape(ws.dq, s, inner_dim());
    ensure_shape(ws.dk, l, inner_dim());
    ensure_shape(ws.dv, l, inner_dim());
    o_.backward(ws.lo, dy, ws.da);
    core_.backward(ws.att, ws.q, ws.k, ws.v, ws.da, ws.dq, ws.dk, ws.dv);
    projections_backward(ws, dx, dcontext);
  }

 private:
  // The projections of forward / forward_segments: q = RMSNorm(x W_qᵀ + b_q) [S, H·d_h] and the
  // context's k = RMSNorm(c W_kᵀ + b_k), v = c W_vᵀ + b_v [L, H·d_h], kept for backward; sizes ws.a.
  void project(workspace& ws, cref<Scalar> x, cref<Scalar> context) const {
    const index_t s = x.rows(), l = context.rows();
    ensure_shape(ws.qr, s, inner_dim());
    ensure_shape(ws.q, s, inner_dim());
    ensure_shape(ws.kr, l, inner_dim());
    ensure_shape(ws.k, l, inner_dim());
    ensure_shape(ws.v, l, inner_dim());
    ensure_shape(ws.a, s, inner_dim());
    q_.forward(ws.lq, x, ws.qr);
    norm_q_.forward(ws.nq, ws.qr, ws.q);
    k_.forward(ws.lk, context, ws.kr);
    norm_k_.forward(ws.nk, ws.kr, ws.k);
    v_.forward(ws.lv, context, ws.v);
  }

  // ∂L/∂q, ∂L/∂k, ∂L/∂v in ws.dq, ws.dk, ws.dv → dx, dcontext (either may be empty) and the projections' gradients.
  void projections_backward(workspace& ws, mref<Scalar> dx, mref<Scalar> dcontext) const {
    const index_t s = ws.q.rows(), l = ws.k.rows();
    ensure_shape(ws.dqr, s, inner_dim());
    norm_q_.backward(ws.nq, ws.dq, ws.dqr);
    q_.backward(ws.lq, ws.dqr, dx);
    ensure_shape(ws.dkr, l, inner_dim());
    norm_k_.backward(ws.nk, ws.dk, ws.dkr);
    const bool want_dc = dcontext.size() != 0;
    ensure_shape(ws.dca, l, context_dim());
    k_.backward(ws.lk, ws.dkr, dcontext);
    v_.backward(ws.lv, ws.dv, want_dc ? mref<Scalar>(ws.dca) : mref<Scalar>(dcontext));
    if (want_dc) dcontext += ws.dca;
  }

  linear<Scalar> q_, k_, v_, o_;
  rms_norm<Scalar> norm_q_, norm_k_;
  sdpa<Scalar> core_;
};

WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(sdpa);
WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(qkv_projection);
WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(self_attention);
WBWAM_EXTERN_TEMPLATE_FLOAT_DOUBLE(cross_attention);

}  // namespace wbwam::nn
