// SPDX-License-Identifier: BSD-3-Clause
// What the head camera sees (docs/render.md §2): a textured floor (z = 0), the robot's own links as
// boxes between joint frames (the sizes of g1_link_segments / g1_link_blocks), and task objects
// (coloured spheres and boxes), all as world-space triangles with a flat normal and an albedo.
#pragma once

#include <array>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "wbwam/kinematics/model.hpp"
#include "wbwam/kinematics/spatial.hpp"

namespace wbwam::render {

/// A linear RGB albedo or colour, each channel in [0, 1].
struct colour {
  double r = 0, g = 0, b = 0;
};

/// The floor z = 0: a checkerboard of `tile`-metre squares in the world frame, tile (i, j) =
/// (⌊x/tile⌋, ⌊y/tile⌋) is `light` when i + j is even, `dark` otherwise; every `marker_every`-th
/// row of tiles along x (i ≡ 0 mod marker_every) uses `marker` instead of `light`, so that a turn or a
/// step of the robot moves an unambiguous pattern (docs/render.md §2).
struct floor_texture {
  bool enabled = true;
  double tile = 0.5;  ///< [m]; at 32 × 32 a tile 1.6 m ahead spans about 7 px
  int marker_every = 4;
  double max_distance = 100.0;  ///< [m] from the camera; farther floor is drawn as sky (no horizon aliasing)
  colour light{0.80, 0.77, 0.70};
  colour dark{0.28, 0.32, 0.40};
  colour marker{0.35, 0.62, 0.38};
};

/// A task object: a sphere (tessellated, see append_sphere).
struct sphere {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< world [m]
  double radius = 0.05;                               ///< [m]
  colour albedo{0.90, 0.10, 0.10};
};

/// A task object: an oriented box.
struct box {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();              ///< world [m]
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();                ///< world from box axes
  Eigen::Vector3d half_extents = Eigen::Vector3d::Constant(0.05);  ///< [m]
  colour albedo{0.10, 0.30, 0.90};
};

/// Everything but the robot: floor, background ("sky", where no ray meets anything), objects, and
/// whether the robot's own links are drawn.
struct scene {
  floor_texture floor;
  colour sky{0.62, 0.74, 0.86};
  bool draw_robot = true;
  std::vector<sphere> spheres;
  std::vector<box> boxes;
};

/// A world-space triangle with its outward unit normal (flat shading) and albedo.
struct triangle {
  Eigen::Vector3d a, b, c, normal;
  colour albedo;
};
using triangle_mesh = std::vector<triangle>;

/// A link drawn as a box from frame `from`'s origin to frame `to`'s origin, of square cross-section
/// 2·half_width (its cross axes follow `to`'s frame), extended by half_width/2 at both ends.
struct link_segment {
  std::string_view from, to;
  double half_width;
  colour albedo;
};
/// A link drawn as a box fixed in a frame: centre `offset` and `half_extents` in that frame.
struct link_block {
  std::string_view frame;
  std::array<double, 3> offset, half_extents;
  colour albedo;
};

inline constexpr colour g1_limb_colour{0.62, 0.64, 0.68};
inline constexpr colour g1_trunk_colour{0.22, 0.24, 0.28};
inline constexpr colour g1_hand_colour{0.95, 0.66, 0.32};

/// The G1's limbs (docs/render.md, link table): sizes are rounded from the rev_1_0 URDF's link
/// geometry (thigh ≈ 9 cm, shin ≈ 7 cm, upper arm ≈ 7 cm, forearm ≈ 6 cm across).
inline constexpr std::array<link_segment, 10> g1_link_segments{{
    {"left_hip_pitch_link", "left_knee_link", 0.045, g1_limb_colour},
    {"left_knee_link", "left_ankle_roll_link", 0.035, g1_limb_colour},
    {"right_hip_pitch_link", "right_knee_link", 0.045, g1_limb_colour},
    {"right_knee_link", "right_ankle_roll_link", 0.035, g1_limb_colour},
    {"left_shoulder_roll_link", "left_elbow_link", 0.035, g1_limb_colour},
    {"left_elbow_link", "left_wrist_roll_link", 0.030, g1_limb_colour},
    {"left_wrist_roll_link", "left_rubber_hand", 0.028, g1_limb_colour},
    {"right_shoulder_roll_link", "right_elbow_link", 0.035, g1_limb_colour},
    {"right_elbow_link", "right_wrist_roll_link", 0.030, g1_limb_colour},
    {"right_wrist_roll_link", "right_rubber_hand", 0.028, g1_limb_colour},
}};
/// The G1's trunk, feet and (Wuji) hands as boxes in one frame each.
inline constexpr std::array<link_block, 6> g1_link_blocks{{
    {"pelvis", {0.0, 0.0, -0.03}, {0.06, 0.10, 0.06}, g1_trunk_colour},
    {"torso_link", {0.0, 0.0, 0.17}, {0.07, 0.11, 0.13}, g1_trunk_colour},
    {"left_ankle_roll_link", {0.035, 0.0, -0.02}, {0.10, 0.04, 0.015}, g1_trunk_colour},
    {"right_ankle_roll_link", {0.035, 0.0, -0.02}, {0.10, 0.04, 0.015}, g1_trunk_colour},
    {"left_rubber_hand", {0.05, 0.0, 0.0}, {0.06, 0.02, 0.045}, g1_hand_colour},
    {"right_rubber_hand", {0.05, 0.0, 0.0}, {0.06, 0.02, 0.045}, g1_hand_colour},
}};

/// Appends the 12 triangles of a box. Throws wbwam::error for non-finite or non-positive sizes.
inline void append_box(triangle_mesh& mesh, const box& b);
/// Appends a UV sphere of `n_lat` rings × `n_lon` sectors (2·n_lon·(n_lat − 1) triangles). Throws
/// wbwam::error for a non-finite centre, a non-positive radius, n_lat < 2 or n_lon < 3.
inline void append_sphere(triangle_mesh& mesh, const sphere& s, int n_lat = 8, int n_lon = 16);
/// Appends the robot's link boxes (g1_link_segments, g1_link_blocks) from frame poses `data` (after
/// forward_kinematics, in the pelvis frame) placed in the world by X_world_root. Throws wbwam::error
/// when the model lacks one of the tables' frames.
template <KinematicModel Model>
void append_robot(triangle_mesh& mesh, const Model& model, const typename Model::data_type& data,
                  const transform<double>& X_world_root);

}  // namespace wbwam::render

#include "wbwam/render/detail/mesh.hpp"
