// SPDX-License-Identifier: BSD-3-Clause
// Rotary position embedding (Su et al. 2021, RoFormer): 1-D over the action chunk index and 3-D
// (frame / height / width) for video tokens, in Wan's interleaved-pair convention.
#pragma once

#include <cmath>
#include <type_traits>

#include "wbwam/nn/tensor.hpp"

namespace wbwam::nn {

/// Per-token rotation angles: cos and sin [S, head_dim/2]. Pair i of every head, the features
/// (2i, 2i+1), is rotated by angle(s, i): (a, b) ↦ (a cos − b sin, a sin + b cos) — Wan's
/// `rope_apply` on view_as_complex(x.reshape(S, heads, head_dim/2, 2)).
template <class Scalar>
struct rope_table {
  matrix<Scalar> cos, sin;
  index_t head_dim() const { return 2 * cos.cols(); }
  index_t tokens() const { return cos.rows(); }
};

/// The 3-D split of a head dimension d into (frame, height, width) parts. All parts are even.
struct rope_3d_split {
  index_t frame, height, width;
};

/// The reference's split, literally (WB-WAM `training/src/wbwam/models/wan22/wan_video_dit.py`,
/// `precompute_freqs_cis_3d`): frame = d − 2⌊d/3⌋, height = width = ⌊d/3⌋ (d = 128 → 44/42/42).
/// It equals Wan's h = w = 2⌊d/6⌋ for d ≡ 0, 2 (mod 6) and differs only for d ≡ 4 (mod 6), where
/// ⌊d/3⌋ = 2⌊d/6⌋ + 1 is odd: `precompute_freqs_cis(⌊d/3⌋)` then gives ⌊d/6⌋ rotary pairs per axis and
/// the table d/2 − 1 pairs for d/2 — the reference cannot run such a head size (its rope_apply fails
/// to broadcast). So this throws there, naming the split (e.g. d = 64: 22/21/21).
inline rope_3d_split rope_3d_split_reference(index_t head_dim) {
  WBWAM_CHECK(head_dim >= 6 && head_dim % 2 == 0, "rope 3-D: expected an even head_dim >= 6, got ", head_dim);
  const index_t hw = head_dim / 3, f = head_dim - 2 * hw;
  WBWAM_CHECK(hw % 2 == 0, "rope 3-D (reference split): head_dim ", head_dim, " gives frame/height/width ", f, "/", hw,
              "/", hw, " with odd parts (", f / 2 + hw / 2 + hw / 2, " rotary pairs for ", head_dim / 2,
              "): the reference's precompute_freqs_cis_3d cannot run head_dim = 4 (mod 6); rope_3d_split_of "
              "uses Wan's 2*floor(d/6) there");
  return {f, hw, hw};
}

/// The split wbwam uses: the reference's (rope_3d_split_reference) wherever the reference runs
/// (d ≡ 0, 2 mod 6, e.g. 128 → 44/42/42, 96 → 32/32/32), and Wan's official
/// h = w = 2⌊d/6⌋, f = d − 2h for d ≡ 4 (mod 6) (e.g. 64 → 24/20/20), so every even d >= 6 works.
inline rope_3d_split rope_3d_split_of(index_t head_dim) {
  WBWAM_CHECK(head_dim >= 6 && head_dim % 2 == 0, "rope 3-D: expected an even head_dim >= 6, got ", head_dim);
  if ((head_dim / 3) % 2 == 0) return rope_3d_split_reference(head_dim);
  const index_t hw = 2 * (head_dim / 6);
  return {head_dim - 2 * hw, hw, hw};
}

namespace detail {
/// Angles p·ω_j, ω_j = θ^(−2j/dim) for j < dim/2, into columns [col0, col0 + dim/2) of row `row`.
template <class Scalar>
void rope_fill(rope_table<Scalar>& t, index_t row, index_t col0, index_t dim, double pos, double theta) {
  for (index_t j = 0; j < dim / 2; ++j) {
    const double angle = pos * std::pow(theta, -2.0 * static_cast<double>(j) / static_cast<double>(dim));
    t.cos(row, col0 + j) = static_cast<Scalar>(std::cos(angle));
    t.sin(row, col0 + j) = static_cast<Scalar>(std::sin(angle));
  }
}
}  // namespace detail

/// 1-D RoPE for `tokens` tokens at positions offset, offset+1, … (the action chunk index).
template <class Scalar>
void make_rope_1d(rope_table<Scalar>& t, index_t tokens, index_t head_dim, double theta = 10000.0, index_t offset = 0) {
  WBWAM_CHECK(head_dim > 0 && head_dim % 2 == 0, "rope 1-D: expected an even head_dim, got ", head_dim);
  WBWAM_CHECK(tokens >= 0 && theta > 0, "rope 1-D: expected tokens >= 0 and theta > 0, got ", tokens, ", ", theta);
  ensure_shape(t.cos, tokens, head_dim / 2);
  ensure_shape(t.sin, tokens, head_dim / 2);
  for (index_t s = 0; s < tokens; ++s) detail::rope_fill(t, s, 0, head_dim, static_cast<double>(s + offset), theta);
}

/// 3-D RoPE for a frames × height × width token grid in frame-major, then row, then column order
/// (token s = (f·H + y)·W + x), frames numbered from `frame_offset`. The first f/2 pairs rotate
/// with the frame index, the next h/2 with the row, the last w/2 with the column, each with its own
/// frequency ladder ω_j = θ^(−2j/part) (rope_3d_split_of: ⌊d/3⌋ for height and width, as the reference).
template <class Scalar>
void make_rope_3d(rope_table<Scalar>& t,
                  index_t frames,
                  index_t height,
                  index_t width,
                  index_t head_dim,
                  double theta = 10000.0,
                  index_t frame_offset = 0) {
  const rope_3d_split sp = rope_3d_split_of(head_dim);
  WBWAM_CHECK(frames >= 0 && height >= 0 && width >= 0, "rope 3-D: expected a non-negative grid, got ", frames, "x",
              height, "x", width);
  const index_t tokens = frames * height * width;
  ensure_shape(t.cos, tokens, head_dim / 2);
  ensure_shape(t.sin, tokens, head_dim / 2);
  for (index_t f = 0; f < frames; ++f)
    for (index_t y = 0; y < height; ++y)
      for (index_t x = 0; x < width; ++x) {
        const index_t s = (f * height + y) * width + x;
        detail::rope_fill(t, s, 0, sp.frame, static_cast<double>(f + frame_offset), theta);
        detail::rope_fill(t, s, sp.frame / 2, sp.height, static_cast<double>(y), theta);
        detail::rope_fill(t, s, (sp.frame + sp.height) / 2, sp.width, static_cast<double>(x), theta);
      }
}

/// Rotate x [S, heads·head_dim] in place (forward). An orthogonal map, so its backward is
/// `rope_apply_inverse` on the gradient.
template <class Scalar>
void rope_apply(const rope_table<Scalar>& t, std::type_identity_t<mref<Scalar>> x) {
  const index_t half = t.cos.cols();
  WBWAM_CHECK(x.rows() == t.tokens() && half > 0 && x.cols() % (2 * half) == 0, "rope: expected [", t.tokens(),
              ", heads·", 2 * half, "], got [", x.rows(), ", ", x.cols(), "]");
  const index_t heads = x.cols() / (2 * half);
  for (index_t s = 0; s < x.rows(); ++s)
    for (index_t h = 0; h < heads; ++h)
      for (index_t j = 0; j < half; ++j) {
        Scalar& a = x(s, h * 2 * half + 2 * j);
        Scalar& b = x(s, h * 2 * half + 2 * j + 1);
        const Scalar c = t.cos(s, j), sn = t.sin(s, j), a0 = a, b0 = b;
        a = a0 * c - b0 * sn;
        b = a0 * sn + b0 * c;
      }
}

/// The inverse rotation (= the transpose): the backward of rope_apply.
template <class Scalar>
void rope_apply_inverse(const rope_table<Scalar>& t, std::type_identity_t<mref<Scalar>> x) {
  const index_t half = t.cos.cols();
  WBWAM_CHECK(x.rows() == t.tokens() && half > 0 && x.cols() % (2 * half) == 0, "rope: expected [", t.tokens(),
              ", heads·", 2 * half, "], got [", x.rows(), ", ", x.cols(), "]");
  const index_t heads = x.cols() / (2 * half);
  for (index_t s = 0; s < x.rows(); ++s)
    for (index_t h = 0; h < heads; ++h)
      for (index_t j = 0; j < half; ++j) {
        Scalar& a = x(s, h * 2 * half + 2 * j);
        Scalar& b = x(s, h * 2 * half + 2 * j + 1);
        const Scalar c = t.cos(s, j), sn = t.sin(s, j), a0 = a, b0 = b;
        a = a0 * c + b0 * sn;
        b = -a0 * sn + b0 * c;
      }
}

}  // namespace wbwam::nn
