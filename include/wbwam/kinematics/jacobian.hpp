// SPDX-License-Identifier: BSD-3-Clause
// Geometric frame Jacobians in the root frame (free functions over Model + Data, no allocation).
#pragma once

#include "wbwam/config.hpp"
#include "wbwam/core/fixed_string.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/kinematics/detail/jacobian.hpp"

namespace wbwam {

/// Geometric Jacobian J_f = [J_v; J_ω] (6 × nq) of frame f, in the root frame: with q̇ the joint
/// velocities, v = J_v q̇ is the velocity of the frame origin and ω = J_ω q̇ its angular velocity,
/// both in root coordinates (Siciliano et al., Robotics, eq. 3.30). For body j on the frame's chain
///   J_ω[:, j] = R_root_j a_j,   J_v[:, j] = J_ω[:, j] × (p_root_f − p_root_j),
/// and every other column is 0. Requires forward_kinematics (all frames, or a selection containing
/// f) at the same q first. `J` must be 6 × nq; it is overwritten.
template <KinematicModel Model, class Derived>
void frame_jacobian(const Model& model, const typename Model::data_type& data, int frame,
                    const Eigen::MatrixBase<Derived>& J) {
  WBWAM_CHECK(frame >= 0 && frame < model.n_frames(), "frame_jacobian: expected a frame id in [0, ", model.n_frames(),
              "), got ", frame);
  detail::check_jacobian_shape(model, J);
  detail::frame_jacobian_runtime(model, data, frame, J.const_cast_derived());
}

/// The same for a frame named at compile time (generated models): the chain and the axes are
/// unrolled. `frame_jacobian<"left_knee_link">(model, data, J)`.
template <fixed_string Name, CompileTimeKinematicModel Model, class Derived>
void frame_jacobian(const Model& model, const typename Model::data_type& data, const Eigen::MatrixBase<Derived>& J) {
  constexpr int frame = detail::spec_frame_index<typename Model::spec>(Name.view());
  static_assert(frame >= 0, "frame_jacobian: the name is not a frame (link name) of the model");
  detail::check_jacobian_shape(model, J);
  detail::frame_jacobian_static<frame>(model, data, J.const_cast_derived());
}

}  // namespace wbwam
