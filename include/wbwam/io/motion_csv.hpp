// SPDX-License-Identifier: BSD-3-Clause
// The G1 motion-clip CSV format of data/g1_motions/ (see its README.md) and its clip index
// clips.csv: strict readers, and linear resampling to a control rate.
//
// A clip file is one header row with exactly the 36 names of `motion_csv_columns`, then one row per
// frame: t [s] (= frame / fps, uniform step, t₀ = 0), the 29 body joints [rad] in Unitree SDK order,
// root_roll, root_pitch [rad], root_yaw_rate [rad/s], root_x, root_y, root_z [m].
// A UTF-8 byte-order mark at the start is skipped (spreadsheet programs write one); nothing else is
// dropped or repaired: a wrong header, a row with another column count, a field that is
// not one finite number, a blank line between rows, or a time column that is not uniform and strictly
// increasing, a value outside the bounds of motion_csv_options, is a wbwam::error naming the file, the line (1-based, the header is line 1), the column,
// what was expected and what came.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/config.hpp"
#include "wbwam/layout/joint_order.hpp"

namespace wbwam::io {

/// The 36 header names of a clip file, in file order (joint names without the `_joint` suffix).
// clang-format off
inline constexpr std::array<std::string_view, 36> motion_csv_columns{
    "t",
    "left_hip_pitch", "left_hip_roll", "left_hip_yaw", "left_knee", "left_ankle_pitch", "left_ankle_roll",
    "right_hip_pitch", "right_hip_roll", "right_hip_yaw", "right_knee", "right_ankle_pitch", "right_ankle_roll",
    "waist_yaw", "waist_roll", "waist_pitch",
    "left_shoulder_pitch", "left_shoulder_roll", "left_shoulder_yaw", "left_elbow", "left_wrist_roll", "left_wrist_pitch", "left_wrist_yaw",
    "right_shoulder_pitch", "right_shoulder_roll", "right_shoulder_yaw", "right_elbow", "right_wrist_roll", "right_wrist_pitch", "right_wrist_yaw",
    "root_roll", "root_pitch", "root_yaw_rate",
    "root_x", "root_y", "root_z"};
// clang-format on

/// One clip. Row f of every table is frame f (time f / fps).
struct motion_clip {
  using table = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  std::string name;  ///< where it came from (the path, or the name given to the parser)
  double fps = 0;    ///< frames per second: (frames − 1) / t_last, or the expected fps when one was given
  table joints;      ///< [frames, 29] body joints [rad], Unitree SDK order (g1::sdk_joint_names)
  table root;        ///< [frames, 3] root_roll, root_pitch [rad], root_yaw_rate [rad/s]
  table position;    ///< [frames, 3] root_x, root_y, root_z [m], world frame, z up
  index_t frames() const { return joints.rows(); }
  double duration() const { return frames() > 1 ? static_cast<double>(frames() - 1) / fps : 0.0; }
};

struct motion_csv_options {
  /// The largest allowed |Δt_f − Δt| between any frame step and the mean step, and |t₀| [s]. The
  /// files store t with 6 decimals, so each step is exact to 1e-6; the default leaves a margin.
  double time_tolerance = 2e-6;
  /// If set, the mean step must be 1 / expected_fps (within time_tolerance), e.g. clips.csv's fps.
  std::optional<double> expected_fps;
  /// If set, the clip must have exactly this many frames (clips.csv's `frames`).
  std::optional<index_t> expected_frames;
  /// Largest accepted |value| of the 29 joint angles and root_roll, root_pitch [rad]: one turn. A
  /// larger value is a unit error (degrees) or garbage, reported with its file, line and column
  /// rather than later as an overflow in the stats.
  double max_abs_angle = 6.283185307179586;
  /// Largest accepted |root_yaw_rate| [rad/s] (the shipped clips reach 9.6).
  double max_abs_yaw_rate = 100.0;
  /// Largest accepted |root_x|, |root_y|, |root_z| [m].
  double max_abs_position = 1e4;
};

/// Parse a clip from text; `name` is used in every error message and stored in the clip.
inline motion_clip parse_motion_csv(std::string_view text, std::string_view name, const motion_csv_options& opt = {});
/// Read and parse a file (I/O failures are wbwam::error naming the path).
inline motion_clip load_motion_csv(const std::string& path, const motion_csv_options& opt = {});

/// One row of clips.csv (the columns a trainer needs; the others are provenance).
struct motion_clip_entry {
  std::string file;         ///< file name inside the data folder, e.g. "asap_walk_level1.csv"
  double fps = 0;           ///< the clip's native rate
  index_t frames = 0;       ///< its frame count
  std::string motion_type;  ///< e.g. "locomotion"
  std::string label;        ///< the short English text label (text conditioning)
};

/// Parse clips.csv: an RFC 4180 CSV (quoted fields may hold commas, doubled quotes and line breaks;
/// a quote inside an unquoted field is literal, as Python's csv module reads it)
/// whose header has at least the columns file, fps, frames, motion_type and label (by name, any
/// order, each once); every row must have the header's column count, fps > 0, frames an integer ≥ 2,
/// file and label non-empty, file names unique, every file a relative path inside the folder (no
/// leading '/', no '..' component, no '\\'). Errors name the source, line and column.
inline std::vector<motion_clip_entry> parse_motion_index(std::string_view text, std::string_view name);
inline std::vector<motion_clip_entry> load_motion_index(const std::string& path);

/// `dir + "/" + entry.file`, checked against the entry's fps and frame count; the path must stay
/// inside `dir`, also after resolving symlinks.
inline motion_clip load_motion_clip(const std::string& dir,
                                    const motion_clip_entry& entry,
                                    double time_tolerance = motion_csv_options{}.time_tolerance);

/// The clip at `rate` Hz by linear interpolation of every column between the two neighbouring
/// frames (no filtering): frames at t_k = k / rate for k = 0 .. ⌊duration·rate⌋ (+1e-9 slack), so
/// the last output frame is at or before the clip's end. Joint angles are interpolated as numbers,
/// without unwrapping (no shipped clip jumps by ~2π between frames: the largest step is 1.35 rad);
/// root_yaw_rate is interpolated like any other column.
inline motion_clip resample_linear(const motion_clip& clip, double rate);

}  // namespace wbwam::io

#include "wbwam/io/detail/motion_csv_impl.hpp"
