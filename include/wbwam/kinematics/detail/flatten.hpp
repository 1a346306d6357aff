// SPDX-License-Identifier: BSD-3-Clause
// robot_description (URDF document order) -> a flat tree of bodies and frames in double precision:
// moving joints become bodies, fixed joints are folded into frame placements (Pinocchio's rule).
// Shared by the runtime model builder and the urdf2hpp generator, so both see the same numbers.
#pragma once

#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "wbwam/config.hpp"
#include "wbwam/kinematics/description.hpp"
#include "wbwam/kinematics/spatial.hpp"

namespace wbwam::detail {

struct flat_joint {
  std::string name, child_link;
  joint_kind kind = joint_kind::revolute;
  int parent = -1;
  axis_kind axis = axis_kind::general;
  std::array<double, 3> axis_xyz{}, origin_xyz{}, origin_rpy{};
  std::array<double, 9> R{};  // row-major X_parentbody_joint
  std::array<double, 3> p{};
  bool R_identity = false;
  double lower = 0, upper = 0, effort = 0, velocity = 0;
};

struct flat_frame {
  std::string name, joint;
  int body = -1;
  std::array<double, 9> R{};
  std::array<double, 3> p{};
  bool identity = false;
};

struct flat_tree {
  std::string name, root_link;
  std::vector<flat_joint> joints;  // moving joints, URDF document order
  std::vector<flat_frame> frames;  // the root link, then every joint's child link in document order
};

inline std::array<double, 9> row_major(const Eigen::Matrix3d& R) {
  return {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)};
}

inline bool is_exact_identity(const Eigen::Matrix3d& R) { return R == Eigen::Matrix3d::Identity(); }

inline flat_tree flatten(const robot_description& d) {
  WBWAM_CHECK(!d.root_link.empty(), "robot '", d.name, "': expected a root link, got none");
  struct placed {
    int body;
    transform<double> X_body_link;
  };
  std::map<std::string, placed> link_pose;
  link_pose.emplace(d.root_link, placed{-1, transform<double>::identity()});

  // Moving-joint (body) index of each joint, in document order.
  std::vector<int> body_of(d.joints.size(), -1);
  int n_moving = 0;
  std::map<std::string, std::vector<std::size_t>> children;  // parent link -> joints, document order
  for (std::size_t i = 0; i < d.joints.size(); ++i) {
    const joint_description& j = d.joints[i];
    for (double v : j.origin_xyz) WBWAM_CHECK(std::isfinite(v), "joint '", j.name, "': expected a finite origin xyz, got ", v);
    for (double v : j.origin_rpy) WBWAM_CHECK(std::isfinite(v), "joint '", j.name, "': expected a finite origin rpy, got ", v);
    if (j.kind != joint_kind::fixed) body_of[i] = n_moving++;
    children[j.parent_link].push_back(i);
  }

  flat_tree t;
  t.name = d.name;
  t.root_link = d.root_link;
  t.joints.resize(std::size_t(n_moving));
  std::vector<flat_frame> child_frames(d.joints.size());
  std::vector<bool> done(d.joints.size(), false);

  // Breadth-first from the root: every parent link is placed before its child joints are processed.
  std::vector<std::string> queue{d.root_link};
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const std::string link = queue[head];
    auto it = children.find(link);
    if (it == children.end()) continue;
    for (std::size_t i : it->second) {
      const joint_description& j = d.joints[i];
      WBWAM_CHECK(link_pose.count(j.child_link) == 0, "joint '", j.name, "': child link '", j.child_link,
                  "' already has a parent (expected a tree)");
      const placed& parent = link_pose.at(link);
      transform<double> X_link_joint;
      X_link_joint.R = rpy_to_rotation(j.origin_rpy[0], j.origin_rpy[1], j.origin_rpy[2]);
      X_link_joint.p = Eigen::Vector3d(j.origin_xyz[0], j.origin_xyz[1], j.origin_xyz[2]);
      const transform<double> X_body_joint = compose(parent.X_body_link, X_link_joint);
      flat_frame& f = child_frames[i];
      f.name = j.child_link;
      f.joint = j.name;
      if (j.kind == joint_kind::fixed) {
        f.body = parent.body;
        f.R = row_major(X_body_joint.R);
        f.p = {X_body_joint.p(0), X_body_joint.p(1), X_body_joint.p(2)};
        f.identity = is_exact_identity(X_body_joint.R) && X_body_joint.p.isZero(0);
        link_pose.emplace(j.child_link, placed{parent.body, X_body_joint});
      } else {
        const double n = std::sqrt(j.axis[0] * j.axis[0] + j.axis[1] * j.axis[1] + j.axis[2] * j.axis[2]);
        WBWAM_CHECK(std::isfinite(n) && std::abs(n - 1) < 1e-9, "joint '", j.name,
                    "': expected a unit axis, got (", j.axis[0], " ", j.axis[1], " ", j.axis[2], ")");
        flat_joint& b = t.joints[std::size_t(body_of[i])];
        b.name = j.name;
        b.child_link = j.child_link;
        b.kind = j.kind;
        b.parent = parent.body;
        b.axis = classify_axis(j.axis[0], j.axis[1], j.axis[2]);
        b.axis_xyz = {j.axis[0] / n, j.axis[1] / n, j.axis[2] / n};
        b.origin_xyz = j.origin_xyz;
        b.origin_rpy = j.origin_rpy;
        b.R = row_major(X_body_joint.R);
        b.p = {X_body_joint.p(0), X_body_joint.p(1), X_body_joint.p(2)};
        b.R_identity = is_exact_identity(X_body_joint.R);
        if (j.kind == joint_kind::continuous) {
          b.lower = -std::numeric_limits<double>::infinity();
          b.upper = std::numeric_limits<double>::infinity();
        } else {
          WBWAM_CHECK(j.lower <= j.upper, "joint '", j.name, "': expected lower <= upper, got ", j.lower, " > ", j.upper);
          b.lower = j.lower;
          b.upper = j.upper;
        }
        b.effort = j.effort;
        b.velocity = j.velocity;
        f.body = body_of[i];
        f.R = row_major(Eigen::Matrix3d::Identity());
        f.p = {0, 0, 0};
        f.identity = true;
        link_pose.emplace(j.child_link, placed{body_of[i], transform<double>::identity()});
      }
      done[i] = true;
      queue.push_back(j.child_link);
    }
  }
  for (std::size_t i = 0; i < d.joints.size(); ++i)
    WBWAM_CHECK(done[i], "joint '", d.joints[i].name, "': its parent link '", d.joints[i].parent_link,
                "' is not connected to the root link '", d.root_link, "' (expected one tree)");

  flat_frame root;
  root.name = d.root_link;
  root.body = -1;
  root.R = row_major(Eigen::Matrix3d::Identity());
  root.identity = true;
  t.frames.push_back(root);
  for (auto& f : child_frames) t.frames.push_back(std::move(f));
  return t;
}

}  // namespace wbwam::detail
