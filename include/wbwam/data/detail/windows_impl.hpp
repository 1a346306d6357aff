// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <algorithm>

#include "wbwam/data/windows.hpp"

namespace wbwam::data {

inline index_t window_count(index_t frames, index_t stride) {
  WBWAM_CHECK(stride >= 1, "window_count: stride: expected >= 1, got ", stride);
  return frames < 2 ? 0 : (frames - 2) / stride + 1;
}

inline std::vector<window_ref> enumerate_windows(std::span<const episode> episodes, index_t stride,
                                                 std::span<const std::size_t> subset) {
  WBWAM_CHECK(stride >= 1, "enumerate_windows: stride: expected >= 1, got ", stride);
  std::vector<window_ref> out;
  auto add = [&](std::size_t i) {
    WBWAM_CHECK(i < episodes.size(), "enumerate_windows: episode ", i, " out of range (", episodes.size(),
                " episodes)");
    const index_t n = window_count(episodes[i].frames(), stride);
    for (index_t w = 0; w < n; ++w) out.push_back({static_cast<std::uint32_t>(i), w * stride});
  };
  if (subset.empty())
    for (std::size_t i = 0; i < episodes.size(); ++i) add(i);
  else
    for (std::size_t i : subset) add(i);
  return out;
}

inline index_t valid_steps(index_t frames, index_t k) { return std::min<index_t>(action_horizon, frames - 1 - k); }

template <class A, class M, class P, class PM>
index_t assemble_window(const episode& e, index_t k, Eigen::MatrixBase<A>& action, Eigen::MatrixBase<M>& mask,
                        Eigen::MatrixBase<P>& proprio, Eigen::MatrixBase<PM>& proprio_mask) {
  using S = typename A::Scalar;
  const index_t n = e.frames();
  WBWAM_CHECK(k >= 0 && k <= n - 2, "assemble_window: episode '", e.name, "': window start k = ", k,
              " outside [0, ", n - 2, "] (", n, " rows)");
  WBWAM_CHECK(action.rows() == action_horizon && action.cols() == row_dim, "assemble_window: action: expected [",
              action_horizon, ", ", row_dim, "], got [", action.rows(), ", ", action.cols(), "]");
  WBWAM_CHECK(mask.rows() == action_horizon && mask.cols() == row_dim, "assemble_window: mask: expected [",
              action_horizon, ", ", row_dim, "], got [", mask.rows(), ", ", mask.cols(), "]");
  WBWAM_CHECK(proprio.size() == row_dim && proprio_mask.size() == row_dim,
              "assemble_window: proprio and proprio_mask: expected ", row_dim, " entries, got ", proprio.size(), " and ",
              proprio_mask.size());
  auto& a = action.derived();
  auto& m = mask.derived();
  for (index_t j = 0; j < action_horizon; ++j) {
    const index_t u = k + 1 + j;  // unclamped
    const bool temporal_pad = u > n - 1;
    const index_t r = temporal_pad ? n - 1 : u;
    for (index_t d = 0; d < row_dim; ++d) {
      const bool valid = !temporal_pad && e.mask(r, d) != 0;
      m(j, d) = valid ? S(1) : S(0);
      a(j, d) = valid ? S(e.rows(r, d)) : S(0);
    }
  }
  auto& p = proprio.derived();
  auto& pm = proprio_mask.derived();
  for (index_t d = 0; d < row_dim; ++d) {
    const bool valid = e.mask(k, d) != 0;
    pm(d) = valid ? S(1) : S(0);
    p(d) = valid ? S(e.rows(k, d)) : S(0);
  }
  return valid_steps(n, k);
}

inline window_video window_video_indices(index_t k, index_t frames) {
  WBWAM_CHECK(frames >= 1 && k >= 0, "window_video_indices: expected frames >= 1 and k >= 0, got ", frames, " and ", k);
  window_video v;
  for (index_t j = 0; j < window_video_frames; ++j) {
    const index_t u = k + video_frame_ratio * j;
    v.pad[static_cast<std::size_t>(j)] = u >= frames;
    v.index[static_cast<std::size_t>(j)] = std::min(u, frames - 1);
  }
  return v;
}

template <ActionRepresentation R, class A, class M, class P, class PM>
index_t assemble_window(const episode& e, index_t k, const R& rep, Eigen::MatrixBase<A>& action,
                        Eigen::MatrixBase<M>& mask, Eigen::MatrixBase<P>& proprio, Eigen::MatrixBase<PM>& proprio_mask) {
  const index_t v = assemble_window(e, k, action, mask, proprio, proprio_mask);
  encode_actions(rep, action, mask, proprio, proprio_mask);
  return v;
}

template <class Scalar>
void assemble_batch(std::span<const episode> episodes, std::span<const window_ref> refs, const normalizer* action_norm,
                    const normalizer* state_norm, window_batch<Scalar>& out) {
  assemble_batch(episodes, refs, absolute_actions{}, action_norm, state_norm, out);
}

template <class Scalar, ActionRepresentation R>
void assemble_batch(std::span<const episode> episodes, std::span<const window_ref> refs, const R& rep,
                    const normalizer* action_norm, const normalizer* state_norm, window_batch<Scalar>& out) {
  const auto b = static_cast<index_t>(refs.size());
  if (out.action.rows() != b * action_horizon || out.action.cols() != row_dim) {
    out.action.resize(b * action_horizon, row_dim);
    out.mask.resize(b * action_horizon, row_dim);
    out.proprio.resize(b, row_dim);
    out.proprio_mask.resize(b, row_dim);
  }
  out.valid_steps.resize(refs.size());
  out.refs.assign(refs.begin(), refs.end());
  out.has_video.resize(refs.size());
  for (index_t i = 0; i < b; ++i) {
    const window_ref& w = refs[static_cast<std::size_t>(i)];
    WBWAM_CHECK(w.episode < episodes.size(), "assemble_batch: window ", i, " names episode ", w.episode, " of ",
                episodes.size());
    const episode& e = episodes[w.episode];
    auto a = out.action.middleRows(i * action_horizon, action_horizon);
    auto m = out.mask.middleRows(i * action_horizon, action_horizon);
    auto p = out.proprio.row(i);
    auto pm = out.proprio_mask.row(i);
    out.valid_steps[static_cast<std::size_t>(i)] = assemble_window(e, w.k, rep, a, m, p, pm);
    out.has_video[static_cast<std::size_t>(i)] = e.video.empty() ? 0 : 1;
    if (action_norm) {
      action_norm->normalize(a);
      a = (m.array() != Scalar(0)).select(a.array(), Scalar(0)).matrix();
    }
    if (state_norm) {
      state_norm->normalize(p);
      p = (pm.array() != Scalar(0)).select(p.array(), Scalar(0)).matrix();
    }
  }
}

}  // namespace wbwam::data
