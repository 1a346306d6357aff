// SPDX-License-Identifier: BSD-3-Clause
// The constexpr description of a kinematic tree that tools/urdf2hpp writes into include/wbwam/robots/.
// Moving joints are the bodies (body j ↔ q[j], URDF document order); fixed joints become frames on
// their parent body, as in Pinocchio. Every link is a frame.
#pragma once

#include <array>
#include <string_view>

#include "wbwam/kinematics/description.hpp"
#include "wbwam/kinematics/spatial.hpp"

namespace wbwam {

/// One moving (revolute/continuous) joint of a compile-time model.
struct joint_spec {
  std::string_view name;        ///< URDF joint name
  std::string_view child_link;  ///< the link it moves (also a frame)
  joint_kind kind;              ///< revolute or continuous
  int parent;                   ///< parent body = index of the parent moving joint, −1 for the root link
  axis_kind axis;               ///< compile-time axis class (±x, ±y, ±z or general)
  std::array<double, 3> axis_xyz;    ///< unit axis in the joint frame
  std::array<double, 3> origin_xyz;  ///< the URDF <origin xyz> of this joint (parent link → joint)
  std::array<double, 3> origin_rpy;  ///< the URDF <origin rpy>
  /// X_parentbody_joint: the origin composed with the fixed joints between the parent body and
  /// this joint (equal to the URDF origin when the parent link is a body). R is row-major.
  std::array<double, 9> R;
  std::array<double, 3> p;
  bool R_identity;  ///< R is exactly I (the rotation product is skipped)
  double lower, upper;      ///< position limits [rad] (±inf for continuous)
  double effort, velocity;  ///< [N·m], [rad/s]
};

/// One frame (= one link) of a compile-time model, placed rigidly on a body.
struct frame_spec {
  std::string_view name;   ///< link name
  std::string_view joint;  ///< the URDF joint whose child it is ("" for the root link)
  int body;                ///< the moving joint it rides on, −1 for the root link
  std::array<double, 9> R;  ///< X_body_frame rotation (row-major)
  std::array<double, 3> p;  ///< X_body_frame translation
  bool identity;            ///< X_body_frame is exactly the identity (frame = body frame)
};

}  // namespace wbwam
