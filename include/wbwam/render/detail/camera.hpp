// SPDX-License-Identifier: BSD-3-Clause
// Implementation of render/camera.hpp.
#pragma once

#include <cmath>
#include <numbers>

#include "wbwam/config.hpp"

namespace wbwam::render {

inline pinhole_camera d435_colour_camera(int width, int height, d435_square mapping) {
  WBWAM_CHECK(width > 0 && height > 0, "d435_colour_camera: expected a positive resolution, got ", width, "x", height);
  const double deg = std::numbers::pi / 180.0;
  const double hfov = (mapping == d435_square::full_field ? d435_colour_hfov_deg : d435_colour_vfov_deg) * deg;
  const double vfov = d435_colour_vfov_deg * deg;
  pinhole_camera c;
  c.width = width;
  c.height = height;
  c.fx = 0.5 * width / std::tan(0.5 * hfov);
  c.fy = 0.5 * height / std::tan(0.5 * vfov);
  c.cx = 0.5 * width;
  c.cy = 0.5 * height;
  return c;
}

inline matrix3<double> link_from_optical() {
  matrix3<double> R;
  // columns: x_opt, y_opt, z_opt expressed in the link frame
  R << 0.0, 0.0, 1.0,   //
      -1.0, 0.0, 0.0,   //
      0.0, -1.0, 0.0;
  return R;
}

inline transform<double> world_from_root(const root_pose& root) {
  WBWAM_CHECK(root.position.allFinite() && std::isfinite(root.roll) && std::isfinite(root.pitch) &&
                  std::isfinite(root.yaw),
              "root_pose: expected finite position, roll, pitch, yaw, got position (", root.position.transpose(),
              "), roll ", root.roll, ", pitch ", root.pitch, ", yaw ", root.yaw);
  const double cr = std::cos(root.roll), sr = std::sin(root.roll);
  const double cp = std::cos(root.pitch), sp = std::sin(root.pitch);
  const double cy = std::cos(root.yaw), sy = std::sin(root.yaw);
  transform<double> X;
  // Rz(yaw) · Ry(pitch) · Rx(roll)
  X.R << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,  //
      sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,     //
      -sp, cp * sr, cp * cr;
  X.p = root.position;
  return X;
}

inline projection project(const pinhole_camera& camera, const transform<double>& X_world_link,
                          const Eigen::Vector3d& p_world) {
  WBWAM_CHECK(p_world.allFinite(), "render::project: expected a finite point, got (", p_world.transpose(), ")");
  const Eigen::Vector3d p_link = X_world_link.R.transpose() * (p_world - X_world_link.p);
  const Eigen::Vector3d p = link_from_optical().transpose() * p_link;
  projection out;
  out.depth = p.z();
  out.in_front = p.z() >= camera.near_plane;
  if (p.z() > 0) {
    out.u = camera.cx + camera.fx * p.x() / p.z();
    out.v = camera.cy + camera.fy * p.y() / p.z();
  }
  out.in_image = out.in_front && out.u >= 0 && out.u < camera.width && out.v >= 0 && out.v < camera.height;
  return out;
}

template <KinematicModel Model, class Q>
transform<double> head_camera_pose(const Model& model, typename Model::data_type& data, const Eigen::MatrixBase<Q>& q,
                                   const root_pose& root) {
  const transform<double> X_world_root = world_from_root(root);
  const int f = model.frame_id(head_camera_link);
  forward_kinematics(model, data, q);
  const auto& X = frame_pose(model, data, f);
  transform<double> out;
  out.R = X_world_root.R * X.R.template cast<double>();
  out.p = X_world_root.R * X.p.template cast<double>() + X_world_root.p;
  return out;
}

inline int video_frame_count(int window_rows, int ratio) {
  WBWAM_CHECK(ratio > 0, "video_frame_count: expected a positive action/video ratio, got ", ratio);
  WBWAM_CHECK(window_rows >= 1 && (window_rows - 1) % ratio == 0, "video_frame_count: expected window_rows = 1 + k * ",
              ratio, " (33 at ratio 4), got ", window_rows);
  return (window_rows - 1) / ratio + 1;
}

inline int video_frame_row(int k, int window_rows, int ratio) {
  const int n = video_frame_count(window_rows, ratio);
  WBWAM_CHECK(k >= 0 && k < n, "video_frame_row: expected 0 <= k < ", n, ", got ", k);
  return k * ratio;
}

inline std::vector<int> video_frame_rows(int window_rows, int ratio) {
  const int n = video_frame_count(window_rows, ratio);
  std::vector<int> rows(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) rows[std::size_t(k)] = k * ratio;
  return rows;
}

inline int latent_frame_count(int n_frames, int temporal) {
  WBWAM_CHECK(temporal > 0, "latent_frame_count: expected a positive temporal compression, got ", temporal);
  WBWAM_CHECK(n_frames >= 1 && (n_frames - 1) % temporal == 0, "latent_frame_count: expected n_frames = 1 + k * ",
              temporal, " (9 at 4), got ", n_frames);
  return (n_frames - 1) / temporal + 1;
}

}  // namespace wbwam::render
