// SPDX-License-Identifier: BSD-3-Clause
// A plain, validated description of a kinematic tree as read from a URDF: the hand-off between
// the urdfdom loader (io/urdf.hpp, the only urdfdom user) and everything that builds models
// from it (the runtime model, the urdf2hpp generator). Double precision, no Eigen types.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace wbwam {

enum class joint_kind { revolute, continuous, fixed };

/// One joint of the tree, in URDF document order.
struct joint_description {
  std::string name;
  joint_kind kind = joint_kind::fixed;
  std::string parent_link;
  std::string child_link;
  std::array<double, 3> origin_xyz{};  ///< parent -> joint frame translation [m]
  std::array<double, 3> origin_rpy{};  ///< fixed-axis roll, pitch, yaw [rad]: R = Rz(y) Ry(p) Rx(r)
  std::array<double, 3> axis{1, 0, 0}; ///< unit axis in the joint frame (revolute/continuous)
  double lower = 0, upper = 0;         ///< position limits [rad] (revolute)
  double effort = 0, velocity = 0;     ///< limits [N·m], [rad/s]
};

/// One link: its name and (optional) inertial mass, kept for validation.
struct link_description {
  std::string name;
  double mass = 0;
  bool has_inertial = false;
};

/// A whole tree. `joints` are in URDF document order (urdfdom's own maps are alphabetical).
struct robot_description {
  std::string name;
  std::string root_link;
  std::vector<link_description> links;
  std::vector<joint_description> joints;
};

}  // namespace wbwam
