// SPDX-License-Identifier: BSD-3-Clause
// Implementation of render/window.hpp.
#pragma once

#include <algorithm>
#include <cmath>

#include "wbwam/config.hpp"
#include "wbwam/layout/g1_action.hpp"
#include "wbwam/layout/g1_wuji.hpp"

namespace wbwam::render {

namespace detail {
template <class Rows>
void check_window_rows(const Eigen::MatrixBase<Rows>& rows, const char* who) {
  using L = g1_wuji_layout;
  WBWAM_CHECK(rows.cols() >= Eigen::Index(L::semantic_dim), who, ": expected rows of >= ", L::semantic_dim,
              " g1_wuji dims, got ", rows.cols());
  for (Eigen::Index r = 0; r < rows.rows(); ++r)
    for (Eigen::Index c = 0; c < Eigen::Index(L::semantic_dim); ++c)
      WBWAM_CHECK(std::isfinite(double(rows(r, c))), who, ": expected finite rows, got ", double(rows(r, c)),
                  " at row ", r, ", column ", c);
}
}  // namespace detail

template <KinematicModel Model, class Rows>
root_pose window_root_pose(head_camera_renderer<Model>& renderer, const Eigen::MatrixBase<Rows>& rows, int k,
                           const window_motion& motion) {
  using L = g1_wuji_layout;
  WBWAM_CHECK(k >= 0 && k < rows.rows(), "window_root_pose: expected 0 <= row < ", rows.rows(), ", got ", k);
  WBWAM_CHECK(std::isfinite(motion.dt) && motion.dt > 0 && std::isfinite(motion.x0) && std::isfinite(motion.y0) &&
                  std::isfinite(motion.yaw0) && motion.sole_in_ankle.allFinite(),
              "window_motion: expected finite values and dt > 0, got dt ", motion.dt);
  detail::check_window_rows(rows, "window_root_pose");
  const auto root = Eigen::Index(L::offset<"root">);
  root_pose pose;
  pose.roll = double(rows(k, root));
  pose.pitch = double(rows(k, root + 1));
  pose.yaw = motion.yaw0;
  for (Eigen::Index i = 0; i < k; ++i) pose.yaw += motion.dt * double(rows(i, root + 2));
  // height: FK of row k, the lower of the two soles rotated by roll and pitch (yaw does not change z)
  const Model& model = renderer.model();
  WBWAM_CHECK_SIZE(model.nq(), int(g1::body_dof), "window_root_pose: model joint count (the G1's body joints)");
  typename Model::configuration_type q = Model::configuration_type::Zero(Eigen::Index(g1::body_dof));
  g1::body_sdk_from_action(rows.row(k).transpose(), q);
  typename Model::data_type data(model);
  forward_kinematics(model, data, q);
  root_pose level = pose;
  level.position.setZero();
  const transform<double> X = world_from_root(level);
  double lowest = 0;
  bool first = true;
  for (const char* foot : {"left_ankle_roll_link", "right_ankle_roll_link"}) {
    const auto& F = data.X_root_frame[std::size_t(model.frame_id(foot))];
    const double z = (X.R * (F.p.template cast<double>() + F.R.template cast<double>() * motion.sole_in_ankle)).z();
    lowest = first ? z : std::min(lowest, z);
    first = false;
  }
  pose.position = Eigen::Vector3d(motion.x0, motion.y0, -lowest);
  return pose;
}

template <KinematicModel Model, class Rows>
void render_window(head_camera_renderer<Model>& renderer, const Eigen::MatrixBase<Rows>& rows, const scene& s,
                   std::span<std::uint8_t> frames, const window_motion& motion) {
  const int n = video_frame_count(int(rows.rows()), motion.ratio);
  const std::size_t bytes = renderer.raster().frame_bytes();
  WBWAM_CHECK(frames.size() == std::size_t(n) * bytes, "render_window: expected a [", n, ", ",
              renderer.camera().height, ", ", renderer.camera().width, ", 3] buffer of ", std::size_t(n) * bytes,
              " bytes, got ", frames.size());
  detail::check_window_rows(rows, "render_window");
  typename Model::configuration_type q = Model::configuration_type::Zero(Eigen::Index(g1::body_dof));
  for (int f = 0; f < n; ++f) {
    const int k = video_frame_row(f, int(rows.rows()), motion.ratio);
    const root_pose pose = window_root_pose(renderer, rows, k, motion);
    g1::body_sdk_from_action(rows.row(k).transpose(), q);
    renderer.render(q, pose, s, frames.subspan(std::size_t(f) * bytes, bytes));
  }
}

}  // namespace wbwam::render
