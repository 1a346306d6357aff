// SPDX-License-Identifier: BSD-3-Clause
// One recorded (or imported) episode of the WB-WAM data pipeline: N rows of the 96-D g1_wuji_layout
// (action = proprio state row, flow-matching.md §b.3), a per-frame per-dim validity mask, where it
// came from, its instruction text, its rate, and optional video frames.
//
// The reference keeps the state and the "next" action as two archive streams (wb_dataset.py,
// `_build_numeric_window`: action row i is the qpos after state row i). wbwam keeps one stream of
// poses: row k is the state at frame k and row k + 1 the action that follows it (data/windows.hpp).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/config.hpp"
#include "wbwam/layout/g1_wuji.hpp"

namespace wbwam::data {

/// The width of every episode row (g1_wuji_layout::dim = 96).
inline constexpr index_t row_dim = static_cast<index_t>(g1_wuji_layout::dim);

/// Floats per frame of `video_frames::camera`: position (x, y, z) [m] and unit quaternion (w, x, y, z).
inline constexpr index_t camera_pose_dim = 7;

/// Video frames [frames, height, width, 3] of uint8 RGB, row-major (empty: no video). Frame f is
/// the image at row f · row_stride of the episode: row_stride 1 is the reference's LeRobot layout
/// (one frame per row), 4 is one frame per 4 action rows (`action_video_freq_ratio: 4`, what the
/// renderer produces: docs/render.md §1). Every episode with frames carries the pose of the camera
/// that took each frame (`camera`, [frames, 7]: X_world_camera-link as position and unit quaternion
/// w, x, y, z; for the rendered head camera the `d435_link` pose of render::head_camera_pose).
struct video_frames {
  index_t frames = 0, height = 0, width = 0;
  index_t row_stride = 1;            ///< episode rows per frame: 1, 2 or 4 (a divisor of the window ratio 4)
  std::vector<std::uint8_t> pixels;  ///< frames · height · width · 3 bytes
  std::vector<float> camera;         ///< frames · 7 floats, row-major [frames, 7]
  bool empty() const { return frames == 0; }
  std::size_t bytes() const { return static_cast<std::size_t>(frames * height * width * 3); }
  std::size_t camera_bytes() const { return static_cast<std::size_t>(frames * camera_pose_dim) * sizeof(float); }
};

struct episode {
  using table = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using mask_table = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  std::string name;    ///< unique within a store (e.g. "g1_motions/asap_kick_level1")
  std::string source;  ///< the data source it belongs to (a mixture component, e.g. "text_body")
  std::string text;    ///< the instruction / task text (splits by task group on it)
  double fps = 0;      ///< rows per second (> 0)
  table rows;          ///< [N, 96] g1_wuji_layout rows (body deltas, root, hands, zero padding)
  mask_table mask;     ///< [N, 96] 1 = valid, 0 = not annotated; padding dims 72..95 are 0
  video_frames video;  ///< optional (filled by the video pipeline)

  index_t frames() const { return rows.rows(); }
};

/// Throws a wbwam::error naming `where` and the field unless: name, source and text are non-empty;
/// fps is finite and > 0; rows is [N, 96] with N ≥ 2 and finite; mask is [N, 96] with entries 0 or 1
/// and 0 on the layout padding; video is empty or has positive sizes and frames·height·width·3 bytes,
/// a row_stride of 1, 2 or 4 with no frame past the last row ((frames − 1)·row_stride ≤ N − 1) and a
/// camera pose per frame (frames · 7 finite floats, quaternion norm within 1e-3 of 1).
inline void validate(const episode& e, std::string_view where);

}  // namespace wbwam::data

#include "wbwam/data/detail/episode_impl.hpp"
