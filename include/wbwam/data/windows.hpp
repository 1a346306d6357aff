// SPDX-License-Identifier: BSD-3-Clause
// The reference's 33-row training windows (flow-matching.md §b.10; WB-WaM/WB-WAM-Official
// training/src/wbwam/datasets/wb_dataset.py, WBDataset._build_numeric_window, commit 6a9bf12):
// `num_frames: 33`, action_horizon = 32. In wbwam's single pose stream (data/episode.hpp) the window
// at k is the state row k and the actions rows k+1 … k+32:
//
//   j-th action (j = 0 … 31):  r_j = min(k + 1 + j, N − 1)                     (indices clamped to the last row)
//   action[j]  = rows[r_j] ⊙ M[j],  M[j, d] = mask[r_j, d] · [k + 1 + j ≤ N − 1]  (tail folded into the mask)
//   proprio    = rows[k] ⊙ mask[k]                                            (masked proprio zeroed)
//
// as the reference: clip(local_start + arange(32), 0, length − 1), `action_dim_is_pad[temporal_pad, :]
// = True`, `action[action_dim_is_pad] = 0`, `proprio[proprio_dim_is_pad] = 0`; after normalization
// the masked entries are zeroed again (`masked_fill(action_dim_is_pad, 0)`). The reference's archive
// stores action row i = the qpos after state row i, so its window start i over an archive of length
// L = N − 1 is exactly wbwam's k = i; starts are k = 0 … N − 2 (at least one real action).
// Video frames of a window are rows k + 4j, j = 0 … 8 (`action_video_freq_ratio: 4`, 9 frames),
// clamped to the last frame and flagged as padding beyond it (`image_is_pad`).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "wbwam/data/action_representation.hpp"
#include "wbwam/data/episode.hpp"
#include "wbwam/normalize/normalizer.hpp"

namespace wbwam::data {

inline constexpr index_t window_rows = 33;     ///< reference num_frames
inline constexpr index_t action_horizon = 32;  ///< reference num_frames − 1 (actions per window)
inline constexpr index_t video_frame_ratio = 4;
inline constexpr index_t window_video_frames = action_horizon / video_frame_ratio + 1;  ///< 9

/// A window: episode index (into the caller's episode list) and the state row k.
struct window_ref {
  std::uint32_t episode = 0;
  index_t k = 0;
  friend bool operator==(const window_ref&, const window_ref&) = default;
};

/// The window starts of an episode of `frames` rows: k = 0, stride, 2·stride, … ≤ frames − 2.
inline index_t window_count(index_t frames, index_t stride = 1);

/// Every window of `episodes` (or of the listed subset, in that order), episode by episode.
inline std::vector<window_ref> enumerate_windows(std::span<const episode> episodes, index_t stride = 1,
                                                 std::span<const std::size_t> subset = {});

/// How many actions of the window at k are real rows: min(32, N − 1 − k).
inline index_t valid_steps(index_t frames, index_t k);

/// Writes the window at k of `e` (raw, unnormalized): action and mask [32, 96], proprio and
/// proprio_mask [1, 96] (any Eigen matrices of those sizes, e.g. middleRows of a batch). Returns
/// valid_steps. Allocation-free. Errors: k outside [0, N − 2], wrong output sizes.
template <class A, class M, class P, class PM>
index_t assemble_window(const episode& e, index_t k, Eigen::MatrixBase<A>& action, Eigen::MatrixBase<M>& mask,
                        Eigen::MatrixBase<P>& proprio, Eigen::MatrixBase<PM>& proprio_mask);

/// The same window in action representation `rep` (data/action_representation.hpp): the raw window,
/// then encode_actions with its proprio (the relative dims minus the chunk-start state row k, masked
/// where that state is invalid). `absolute_actions` gives exactly the window above.
template <ActionRepresentation R, class A, class M, class P, class PM>
index_t assemble_window(const episode& e, index_t k, const R& rep, Eigen::MatrixBase<A>& action,
                        Eigen::MatrixBase<M>& mask, Eigen::MatrixBase<P>& proprio, Eigen::MatrixBase<PM>& proprio_mask);

/// The 9 video frame indices of the window at k over a video of `frames` frames, and their padding.
struct window_video {
  std::array<index_t, window_video_frames> index{};
  std::array<bool, window_video_frames> pad{};
};
inline window_video window_video_indices(index_t k, index_t frames);

/// A batch of B windows, row-major: sample b is rows [32 b, 32 b + 32) of action / mask and row b of
/// proprio / proprio_mask (contiguous, so `action.middleRows(32 * b, 32)` binds to an
/// Eigen::Ref<const row-major matrix> without a copy).
template <class Scalar>
struct window_batch {
  using table = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  table action, mask, proprio, proprio_mask;
  std::vector<index_t> valid_steps;
  std::vector<window_ref> refs;
  std::vector<std::uint8_t> has_video;  ///< the episode carries video frames
  index_t size() const { return static_cast<index_t>(refs.size()); }
  auto sample_action(index_t b) const { return action.middleRows(b * action_horizon, action_horizon); }
  auto sample_mask(index_t b) const { return mask.middleRows(b * action_horizon, action_horizon); }
  auto sample_proprio(index_t b) const { return proprio.row(b); }
};

/// Assembles `refs` into `out` and normalizes: action rows with `action_norm` (step-wise stats
/// [32, D] or per-dim), proprio with `state_norm`, then zeroes every masked entry (the reference's
/// masked_fill after normalization). Null normalizers leave the values raw. After the first call
/// at a batch size, allocation-free.
template <class Scalar>
void assemble_batch(std::span<const episode> episodes, std::span<const window_ref> refs, const normalizer* action_norm,
                    const normalizer* state_norm, window_batch<Scalar>& out);

/// The same with the actions in representation `rep` (encoded raw, before normalization, so
/// `action_norm` must hold stats of that representation: compute_window_stats with `rep`); the
/// proprio stays the raw state. `absolute_actions` gives exactly the batch above.
template <class Scalar, ActionRepresentation R>
void assemble_batch(std::span<const episode> episodes, std::span<const window_ref> refs, const R& rep,
                    const normalizer* action_norm, const normalizer* state_norm, window_batch<Scalar>& out);

}  // namespace wbwam::data

#include "wbwam/data/detail/windows_impl.hpp"
