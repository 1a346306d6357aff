// SPDX-License-Identifier: BSD-3-Clause
// Importers from the shipped data to episodes (data/episode.hpp):
//  - the G1 motion clips of data/g1_motions (io/motion_csv.hpp): each clip resampled to the control
//    rate (20 Hz, as examples/g1_motion_policy), one 96-D row per frame (layout/g1_action.hpp), body
//    and root valid, hands and padding not annotated (a "text + body" source), text = clips.csv label;
//  - the Wuji hand trajectory data/g1_motions/hands/wuji_wave.csv (50 Hz, 20 actuators in the Wuji
//    MJCF order = the layout's hand order), resampled the same way, on one hand block (the upstream
//    demo plays it on the right hand); everything else not annotated.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "wbwam/data/episode.hpp"
#include "wbwam/io/motion_csv.hpp"

namespace wbwam::data {

struct g1_clip_import_options {
  double rate = 20.0;                   ///< rows per second after resampling (reference control rate)
  std::string source = "text_body";     ///< the episodes' source name
  std::string prefix = "g1_motions/";   ///< name = prefix + file name without ".csv"
};

/// The episode of one clip already at its final rate: rows from assemble_action (body deltas from the
/// default pose in IsaacLab order, root roll, pitch, yaw rate; hands 0), mask 1 on body + root.
inline episode g1_clip_episode(const io::motion_clip& clip, std::string name, std::string text, std::string source);

/// Every clip listed in `dir`/clips.csv (validated by io::load_motion_clip), resampled to `rate`.
inline std::vector<episode> import_g1_clips(const std::string& dir, const g1_clip_import_options& options = {});

/// A hand trajectory: [frames, 20] joint targets [rad] at `fps`.
struct hand_trajectory {
  std::string name;
  double fps = 0;
  Eigen::Matrix<double, Eigen::Dynamic, 20, Eigen::RowMajor> joints;
};

/// The header of a hand file: t, finger1_joint1 … finger5_joint4.
inline std::vector<std::string> hand_csv_columns();

/// Parses a hand CSV: exactly the 21 header names, every row 21 finite numbers, t₀ = 0 and a uniform,
/// strictly increasing time step (within `time_tolerance`). Errors name the source, line and column.
inline hand_trajectory parse_hand_csv(std::string_view text, std::string_view name, double time_tolerance = 2e-6);
inline hand_trajectory load_hand_csv(const std::string& path, double time_tolerance = 2e-6);

enum class hand_side { left, right };

struct hand_import_options {
  double rate = 20.0;
  hand_side side = hand_side::right;  ///< the upstream demo drives the right hand
  std::string source = "hand";        ///< no video and no body: a hand-only source
  std::string name = "wuji/wave";
  std::string text = "wave the fingers";
};

/// The episode of a hand trajectory resampled to `rate` (linear interpolation at t_k = k / rate,
/// k = 0 … ⌊duration · rate⌋, as io::resample_linear): the hand block of `side` valid, body (default
/// pose, delta 0), root, the other hand and the padding 0 and not annotated.
inline episode hand_episode(const hand_trajectory& h, const hand_import_options& options = {});

}  // namespace wbwam::data

#include "wbwam/data/detail/importers_impl.hpp"
