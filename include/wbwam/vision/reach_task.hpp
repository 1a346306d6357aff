// SPDX-License-Identifier: BSD-3-Clause
// Vision tasks: "touch the red ball with the left / right hand", where the ball's position varies
// per demonstration and only the rendered head-camera frames show it (docs/vision.md). The
// demonstrations are generated with the library's own kinematics: the hand frame follows a
// minimum-jerk task-space path from its rest position to the ball, tracked row by row by damped
// least-squares whole-body IK (waist + the chosen arm) on the frame Jacobians, within joint limits
// (kinematics/inverse_kinematics.hpp); the frames are rendered at one per 4 rows by the head camera
// (render/), with the camera pose of each frame, into a data::episode.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "wbwam/data/episode.hpp"
#include "wbwam/kinematics/inverse_kinematics.hpp"
#include "wbwam/render/scene.hpp"

namespace wbwam::vision {

enum class reach_hand : std::uint8_t { left, right };

/// The instruction of a reach task: "touch the red ball with the left hand" (or right).
inline std::string reach_instruction(reach_hand h);
/// The G1 frame that touches: `left_rubber_hand` / `right_rubber_hand`.
inline std::string_view reach_frame(reach_hand h);

/// Where the ball may be, in the pelvis (root) frame [m], for the left hand; the right hand's box is
/// its mirror (y → −y). Uniform in the box.
struct ball_region {
  Eigen::Vector3d lower{0.28, 0.06, 0.02};
  Eigen::Vector3d upper{0.40, 0.26, 0.22};
};

struct reach_task_options {
  int image_size = 32;            ///< square frames (render::d435_colour_camera(size, size))
  index_t rows = 49;              ///< episode rows at 20 Hz (≥ 34: a whole window); frames = (rows − 1)/4 + 1
  index_t reach_rows = 28;        ///< the hand reaches the ball at row reach_rows (≤ 32: within the first chunk), then holds
  double ball_radius = 0.05;      ///< [m]
  double fps = 20.0;              ///< the reference's action rate (flow-matching.md §b.4)
  double finger_close = 0.3;      ///< [rad] the Wuji finger joints close by this much along the same profile
  ball_region region;
  dls_ik_options ik{0.05, 60, 1e-4, 0.1};
};

/// One generated demonstration and what evaluation needs of it.
struct reach_demo {
  data::episode episode;         ///< rows, mask, frames (row_stride 4), camera poses
  reach_hand hand = reach_hand::left;
  Eigen::Vector3d ball_root;     ///< ball centre in the pelvis frame [m]
  Eigen::Vector3d ball_world;    ///< in the world (floor z = 0) [m]
  double final_distance = 0;     ///< |hand frame − ball centre| at the last row [m]
  double max_ik_error = 0;       ///< worst row's |p*(t) − p(q_t)| along the path [m]
  bool ball_in_first_frame = false;  ///< the ball centre projects inside frame 0
};

/// One demonstration (the pelvis at the origin, heading 0, soles on the floor: render::window_root_pose): `hand` touches a ball at `ball_root`. `source` is the episode's mixture source
/// (`video_body_hand`: body, root and hands annotated; `video_hand`: body and root masked, the hands
/// annotated). Throws wbwam::error for options out of range or a ball outside the frame.
inline reach_demo generate_reach_demo(reach_hand hand, const Eigen::Vector3d& ball_root, const std::string& name,
                                      const std::string& source = "video_body_hand",
                                      const reach_task_options& options = {});

/// The score of the vision reach evaluation (docs/vision.md "Evaluation"): the distance [m] from
/// the touching hand's frame (reach_frame) to the ball centre when the body is at `row` (an
/// un-normalized g1_wuji row, e.g. a chunk's last row; body joints through
/// g1::body_sdk_from_action, forward kinematics in the pelvis frame). Throws wbwam::error for a row
/// of fewer than 29 body dims or a non-finite body joint.
inline double reach_distance(const reach_demo& demo, const Eigen::Ref<const Eigen::RowVectorXd>& row);

/// Whether the centre of a ball at `ball_root` (pelvis frame) projects inside frame 0 of a reach
/// demonstration (the default standing pose, the head camera of `options.image_size`), as the
/// generator's check.
inline bool reach_ball_in_first_frame(const Eigen::Vector3d& ball_root, const reach_task_options& options = {});

/// n demonstrations with ball positions drawn uniformly in the region (pcg32(seed)), redrawn while
/// the ball's centre would fall outside frame 0 (reach_ball_in_first_frame; a corner of the region
/// is outside the camera's field), the hand alternating left, right, … (demonstration i uses hand
/// i mod 2), named `<prefix><i>`. A batch that needed no redraw is the batch of plain uniform draws.
inline std::vector<reach_demo> generate_reach_demos(std::size_t n, std::uint64_t seed, const std::string& prefix,
                                                    const std::string& source = "video_body_hand",
                                                    const reach_task_options& options = {});

/// Uniform draw of a ball position for `hand` from `region` (mirrored for the right hand).
template <class G>
Eigen::Vector3d draw_ball(G& g, reach_hand hand, const ball_region& region = {});

}  // namespace wbwam::vision

#include "wbwam/vision/detail/reach_task.hpp"
