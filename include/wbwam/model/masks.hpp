// SPDX-License-Identifier: BSD-3-Clause
// The joint [video; action] attention masks of the Mixture-of-Transformers (Fast-WAM / WB-WAM).
#pragma once

#include "wbwam/core/random.hpp"
#include "wbwam/nn/tensor.hpp"

namespace wbwam::model {

using nn::index_t;
using nn::mask_matrix;

/// A sample's video tokens: latent frames × height × width, frame-major (token (f·H + y)·W + x).
struct video_grid {
  index_t frames = 0, height = 0, width = 0;
  index_t tokens_per_frame() const { return height * width; }
  index_t tokens() const { return frames * height * width; }
};

/// What the action tokens of a sample may see of its video.
enum class action_video_access {
  none,         ///< samples without video (and the no-video inference mode): actions see only actions
  first_frame,  ///< the conditioning frame 0 only (Fast-WAM `fastwam.py`, the deployment default)
  all,          ///< every video token (`fastwam_joint.py`, IDM)
};

/// The joint mask [Sv + T, Sv + T] (true = the row token may attend to the column token):
///  - video rows: first-frame causal — frame-0 tokens see only frame 0, later frames see all video;
///    video never sees actions (so the video expert's output does not depend on the actions);
///  - action rows: all actions, plus the video tokens `access` grants.
/// Writes into `m` (resized only when the size changes).
inline void make_joint_mask(mask_matrix& m, const video_grid& grid, index_t action_tokens, action_video_access access) {
  WBWAM_CHECK(grid.frames >= 0 && grid.height >= 0 && grid.width >= 0 && action_tokens >= 0,
              "make_joint_mask: expected non-negative sizes, got grid ", grid.frames, "x", grid.height, "x", grid.width,
              " and ", action_tokens, " action tokens");
  const index_t sv = grid.tokens(), f0 = grid.frames > 0 ? grid.tokens_per_frame() : 0, s = sv + action_tokens;
  if (m.rows() != s || m.cols() != s) m.resize(s, s);
  m.setConstant(false);
  m.topLeftCorner(sv, sv).setConstant(true);
  m.topLeftCorner(f0, sv).setConstant(false);
  m.topLeftCorner(f0, f0).setConstant(true);
  m.bottomRightCorner(action_tokens, action_tokens).setConstant(true);
  if (access == action_video_access::all) m.bottomLeftCorner(action_tokens, sv).setConstant(true);
  if (access == action_video_access::first_frame) m.bottomLeftCorner(action_tokens, f0).setConstant(true);
}
inline mask_matrix make_joint_mask(const video_grid& grid, index_t action_tokens, action_video_access access) {
  mask_matrix m;
  make_joint_mask(m, grid, action_tokens, access);
  return m;
}

/// The teacher-forcing mask [2·Sv + T, 2·Sv + T] over [noisy branch; conditioning branch; actions]
/// (WB-WAM `wbwam_idm.py`), true = the row may attend to the column:
///  - each video branch is first-frame causal within itself and never sees the other branch or the
///    actions (so the noisy branch's output is the plain MoT's video output on the same latents);
///  - action rows: all actions, plus the conditioning-branch tokens `access` grants (all of it, or
///    its frame 0); never the noisy branch. access == none gives the actions no video at all.
inline void make_teacher_forcing_mask(mask_matrix& m,
                                      const video_grid& grid,
                                      index_t action_tokens,
                                      action_video_access access) {
  WBWAM_CHECK(grid.frames >= 0 && grid.height >= 0 && grid.width >= 0 && action_tokens >= 0,
              "make_teacher_forcing_mask: expected non-negative sizes, got grid ", grid.frames, "x", grid.height, "x",
              grid.width, " and ", action_tokens, " action tokens");
  const index_t sv = grid.tokens(), f0 = grid.frames > 0 ? grid.tokens_per_frame() : 0,
                s = 2 * sv + action_tokens;
  if (m.rows() != s || m.cols() != s) m.resize(s, s);
  m.setConstant(false);
  for (index_t b = 0; b < 2; ++b) {
    auto blk = m.block(b * sv, b * sv, sv, sv);
    blk.setConstant(true);
    blk.topRows(f0).setConstant(false);
    blk.topLeftCorner(f0, f0).setConstant(true);
  }
  m.bottomRightCorner(action_tokens, action_tokens).setConstant(true);
  if (access == action_video_access::all) m.block(2 * sv, sv, action_tokens, sv).setConstant(true);
  if (access == action_video_access::first_frame) m.block(2 * sv, sv, action_tokens, f0).setConstant(true);
}
inline mask_matrix make_teacher_forcing_mask(const video_grid& grid, index_t action_tokens, action_video_access access) {
  mask_matrix m;
  make_teacher_forcing_mask(m, grid, action_tokens, access);
  return m;
}

/// The training-time choice of WB-WAM's optional-IDM mixing (`action_idm_prob` = 0.5): samples with
/// video see all of it with probability p, else frame 0 only; samples without video see none.
template <std::uniform_random_bit_generator G>
action_video_access sample_action_video_access(G& g, bool has_video, double p_all = 0.5) {
  WBWAM_CHECK(p_all >= 0 && p_all <= 1, "sample_action_video_access: expected p in [0, 1], got ", p_all);
  if (!has_video) return action_video_access::none;
  return uniform01(g) < p_all ? action_video_access::all : action_video_access::first_frame;
}

}  // namespace wbwam::model
