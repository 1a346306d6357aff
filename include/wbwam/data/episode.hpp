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

/// Video frames [frames, height, width, 3] of uint8 RGB, row-major (empty: no video). Frame i is
/// the image at row i of the episode when frames == rows (the reference's LeRobot layout).
struct video_frames {
  index_t frames = 0, height = 0, width = 0;
  std::vector<std::uint8_t> pixels;  ///< frames · height · width · 3 bytes
  bool empty() const { return frames == 0; }
  std::size_t bytes() const { return static_cast<std::size_t>(frames * height * width * 3); }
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
/// and 0 on the layout padding; video is empty or has positive sizes and frames·height·width·3 bytes.
inline void validate(const episode& e, std::string_view where);

}  // namespace wbwam::data

#include "wbwam/data/detail/episode_impl.hpp"
