// SPDX-License-Identifier: BSD-3-Clause
// The head camera of the G1: a pinhole camera at `d435_link` with the field of view of the Intel
// RealSense D435 colour sensor, at a small square resolution (docs/render.md §1), its pose by forward
// kinematics from the 29 body joints and the root pose, the closed-form projection of a world point,
// and the reference's frame-index arithmetic (one video frame per 4 action rows: 9 frames per 33-row
// window, flow-matching.md §b.2 "Shapes", §b.3 "Data").
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "wbwam/config.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/kinematics/spatial.hpp"

namespace wbwam::render {

/// D435 colour (RGB) sensor field of view, H × V [deg] (Intel RealSense D400 Series datasheet,
/// document 337029, "RGB sensor FOV (H × V): 69° × 42°", 16:9 frame).
inline constexpr double d435_colour_hfov_deg = 69.0;
inline constexpr double d435_colour_vfov_deg = 42.0;
/// The link whose frame carries the camera (URDF `d435_joint`, on torso_link; robot-models.md).
inline constexpr std::string_view head_camera_link = "d435_link";

/// How the 16:9 D435 field is mapped to a square image (docs/render.md §1).
enum class d435_square : std::uint8_t {
  full_field,   ///< the whole 69° × 42° field resampled to W × H (non-square pixels, fx != fy), as a
                ///< keep-aspect-off resize of the full colour frame to 224 × 224 would do. Default.
  centre_crop,  ///< the centre square of the frame: 42° × 42° (square pixels, fx == fy).
};

/// A pinhole camera in its optical frame (x right, y down, z forward): pixel (row i, column j) has
/// its centre at (u, v) = (j + ½, i + ½); a point (x, y, z), z > 0, is seen at
///   u = cx + fx · x / z,  v = cy + fy · y / z.
/// Points with z < near_plane are not drawn.
struct pinhole_camera {
  int width = 32;
  int height = 32;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double near_plane = 0.02;  ///< [m]
};

/// The D435 colour camera at W × H pixels: fx = (W/2) / tan(hfov/2), fy = (H/2) / tan(vfov/2),
/// (cx, cy) = (W/2, H/2). Default 32 × 32 (the miniature); 64 × 64 is the other documented size, any
/// positive size is accepted. Throws wbwam::error for a non-positive size.
inline pinhole_camera d435_colour_camera(int width = 32, int height = 32, d435_square mapping = d435_square::full_field);

/// R_link_optical: the optical frame's axes (columns) in the URDF/ROS link frame (x forward, y left,
/// z up): x_opt = −y_link, y_opt = −z_link, z_opt = x_link (REP 103 `_optical_frame` convention).
inline matrix3<double> link_from_optical();

/// The root (pelvis) pose in the world: floor is z = 0, z up. R = Rz(yaw) · Ry(pitch) · Rx(roll)
/// (URDF rpy convention), p = position.
struct root_pose {
  Eigen::Vector3d position{0.0, 0.0, 0.75};
  double roll = 0, pitch = 0, yaw = 0;
};

/// X_world_pelvis of a root pose. Throws wbwam::error for a non-finite entry.
inline transform<double> world_from_root(const root_pose& root);

/// The pinhole projection of a world point seen by the camera whose link pose is X_world_link.
struct projection {
  double u = 0, v = 0;   ///< pixel coordinates (meaningful when depth > 0)
  double depth = 0;      ///< z in the optical frame [m]
  bool in_front = false; ///< depth >= the camera's near plane
  bool in_image = false; ///< in_front and 0 <= u < width and 0 <= v < height
};
inline projection project(const pinhole_camera& camera, const transform<double>& X_world_link, const Eigen::Vector3d& p_world);

/// The camera link's world pose X_world_d435 = X_world_pelvis · X_pelvis_d435(q) by forward
/// kinematics of `q` (29 body joints, SDK order = the model's joint order) on `model` (the
/// compile-time G1 or a runtime model from the URDF); fills `data` with every frame's pose in the
/// pelvis frame. Throws wbwam::error for a wrong size or a non-finite joint, or a model without
/// d435_link.
template <KinematicModel Model, class Q>
transform<double> head_camera_pose(const Model& model, typename Model::data_type& data, const Eigen::MatrixBase<Q>& q,
                                   const root_pose& root);

/// Frame-index arithmetic of the reference (flow-matching.md §b.2, §b.3): a window of `window_rows`
/// action rows carries one frame every `ratio` rows, at rows 0, ratio, 2·ratio, …, window_rows − 1;
/// so (window_rows − 1) must be a multiple of ratio. 33 rows at ratio 4 → 9 frames, rows 0, 4, …, 32.
inline int video_frame_count(int window_rows = 33, int ratio = 4);
/// The window row of video frame k (0 <= k < video_frame_count): k · ratio.
inline int video_frame_row(int k, int window_rows = 33, int ratio = 4);
/// Every frame's row, in order.
inline std::vector<int> video_frame_rows(int window_rows = 33, int ratio = 4);
/// Latent frames of the video encoder for n frames at temporal compression `temporal` (Wan2.2 VAE:
/// 4; frames must satisfy n ≡ 1 (mod temporal)): (n − 1)/temporal + 1; 9 frames → 3.
inline int latent_frame_count(int n_frames = 9, int temporal = 4);

}  // namespace wbwam::render

#include "wbwam/render/detail/camera.hpp"
