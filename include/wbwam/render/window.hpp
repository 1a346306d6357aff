// SPDX-License-Identifier: BSD-3-Clause
// The head-camera frames of one training window (docs/render.md §4): a window of 33 action rows of
// the g1_wuji layout ([33, 96], un-normalized) gives 9 frames, one at each row k·4 (camera.hpp's
// frame arithmetic), written into a [9, H, W, 3] RGB8 buffer.
//   body joints   q_k   = body_sdk_from_action(row k)              (layout/g1_action.hpp)
//   roll, pitch         = row k's root dims 0, 1                   [rad]
//   yaw           ψ_k   = ψ_0 + dt · Σ_{i<k} ψ̇_i  (forward Euler over every row, ψ̇ = root dim 2)
//   x, y                = held at the start position (the layout carries no base velocity)
//   z                   = the pelvis height that puts the lower sole on the floor (z = 0)
#pragma once

#include <cstdint>
#include <span>

#include <Eigen/Core>

#include "wbwam/render/camera.hpp"
#include "wbwam/render/rasterizer.hpp"

namespace wbwam::render {

/// Where the window starts and how its rows are spaced in time.
struct window_motion {
  double x0 = 0, y0 = 0;   ///< world position of the pelvis (held) [m]
  double yaw0 = 0;         ///< heading at row 0 [rad]
  double dt = 1.0 / 20.0;  ///< row spacing [s]: the reference publishes actions at 20 Hz (flow-matching.md §b.4)
  int ratio = 4;           ///< action rows per video frame (reference `action_video_freq_ratio: 4`)
  /// Sole below the ankle-roll frame: the centre of the foot block's bottom face (scene.hpp's
  /// g1_link_blocks: offset (0.035, 0, −0.02), half height 0.015) [m, ankle frame].
  Eigen::Vector3d sole_in_ankle{0.035, 0.0, -0.035};
};

/// The root pose of every row of `rows` ([T, ≥ 72] un-normalized g1_wuji rows) as described above;
/// `pose_of(k)` needs forward kinematics of row k for the height, so this fills `renderer`'s FK data.
/// Throws wbwam::error naming the row and column of a non-finite entry, or for a wrong width.
template <KinematicModel Model, class Rows>
root_pose window_root_pose(head_camera_renderer<Model>& renderer, const Eigen::MatrixBase<Rows>& rows, int k,
                           const window_motion& motion = {});

/// Renders the video_frame_count(T, ratio) frames of a window into `frames` ([n, H, W, 3], n · H ·
/// W · 3 bytes). Throws wbwam::error for a row count that is not 1 + k · ratio, a width < 72, a
/// non-finite entry (naming row and column) or a wrong buffer size.
template <KinematicModel Model, class Rows>
void render_window(head_camera_renderer<Model>& renderer, const Eigen::MatrixBase<Rows>& rows, const scene& s,
                   std::span<std::uint8_t> frames, const window_motion& motion = {});

}  // namespace wbwam::render

#include "wbwam/render/detail/window.hpp"
