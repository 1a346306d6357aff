// SPDX-License-Identifier: BSD-3-Clause
// Semantic validation of a robot_description read from an untrusted URDF: names, tree shape and
// numbers. Independent of urdfdom (it only sees the plain description), iterative (no recursion
// over the tree, so a 20,000-link chain is fine).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <unordered_map>
#include <vector>

#include "wbwam/config.hpp"
#include "wbwam/kinematics/description.hpp"

namespace wbwam::detail {

inline const char* joint_kind_name(joint_kind k) {
  switch (k) {
    case joint_kind::revolute: return "revolute";
    case joint_kind::continuous: return "continuous";
    case joint_kind::fixed: return "fixed";
  }
  return "?";
}

inline bool all_finite3(const std::array<double, 3>& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

/// Checks the numbers of one joint. The axis is normalized in place (see docs/urdf_loader.md):
/// ‖axis‖ < 1e-9 is an error, any other finite axis is scaled to unit length.
inline void validate_joint_values(joint_description& j) {
  WBWAM_CHECK(all_finite3(j.origin_xyz), "URDF joint '", j.name, "': expected a finite origin xyz, got (",
              j.origin_xyz[0], ", ", j.origin_xyz[1], ", ", j.origin_xyz[2], ")");
  WBWAM_CHECK(all_finite3(j.origin_rpy), "URDF joint '", j.name, "': expected a finite origin rotation, got rpy (",
              j.origin_rpy[0], ", ", j.origin_rpy[1], ", ", j.origin_rpy[2], ")");
  if (j.kind == joint_kind::fixed) return;
  WBWAM_CHECK(all_finite3(j.axis), "URDF joint '", j.name, "': expected a finite axis, got (", j.axis[0], ", ",
              j.axis[1], ", ", j.axis[2], ")");
  // The norm is taken of the axis scaled by its largest component, so that it neither overflows
  // (an axis of 1e200 components is a direction like any other) nor underflows.
  const double m = std::max({std::abs(j.axis[0]), std::abs(j.axis[1]), std::abs(j.axis[2])});
  const double s0 = m > 0 ? j.axis[0] / m : 0, s1 = m > 0 ? j.axis[1] / m : 0, s2 = m > 0 ? j.axis[2] / m : 0;
  const double r = std::sqrt(s0 * s0 + s1 * s1 + s2 * s2);  // in [1, sqrt 3] when m > 0
  const double n = m * r;                                   // may be inf for huge axes; only compared
  WBWAM_CHECK(m > 0 && n >= 1e-9, "URDF joint '", j.name, "': expected a non-zero axis (norm >= 1e-9), got (",
              j.axis[0], ", ", j.axis[1], ", ", j.axis[2], ") with norm ", n);
  j.axis = {s0 / r, s1 / r, s2 / r};
  WBWAM_CHECK(std::isfinite(j.effort) && j.effort >= 0, "URDF joint '", j.name,
              "': expected a finite, non-negative effort limit, got ", j.effort);
  WBWAM_CHECK(std::isfinite(j.velocity) && j.velocity >= 0, "URDF joint '", j.name,
              "': expected a finite, non-negative velocity limit, got ", j.velocity);
  if (j.kind == joint_kind::revolute) {
    WBWAM_CHECK(std::isfinite(j.lower) && std::isfinite(j.upper), "URDF joint '", j.name,
                "': expected finite position limits, got lower ", j.lower, ", upper ", j.upper);
    WBWAM_CHECK(j.lower <= j.upper, "URDF joint '", j.name, "': expected lower <= upper, got lower ", j.lower,
                " > upper ", j.upper);
  }
}

/// Checks names and tree shape: unique link and joint names, every joint between two distinct
/// known links, at most one parent per link, exactly one root, every link reachable from it (so
/// no cycles). Fills `d.root_link`.
inline void validate_tree(robot_description& d) {
  WBWAM_CHECK(!d.links.empty(), "URDF robot '", d.name, "': expected at least one <link>, got none");
  std::unordered_map<std::string, std::size_t> link_index;
  for (std::size_t i = 0; i < d.links.size(); ++i) {
    WBWAM_CHECK(!d.links[i].name.empty(), "URDF: expected every link to have a non-empty name, link #", i,
                " has none");
    WBWAM_CHECK(link_index.emplace(d.links[i].name, i).second, "URDF: expected unique link names, got link '",
                d.links[i].name, "' twice");
  }
  std::unordered_map<std::string, std::size_t> joint_index;
  std::vector<long> parent_joint(d.links.size(), -1);
  std::vector<std::vector<std::size_t>> children(d.links.size());
  for (std::size_t k = 0; k < d.joints.size(); ++k) {
    const joint_description& j = d.joints[k];
    WBWAM_CHECK(!j.name.empty(), "URDF: expected every joint to have a non-empty name, joint #", k, " has none");
    WBWAM_CHECK(joint_index.emplace(j.name, k).second, "URDF: expected unique joint names, got joint '", j.name,
                "' twice");
    const auto p = link_index.find(j.parent_link);
    WBWAM_CHECK(p != link_index.end(), "URDF joint '", j.name, "': expected a parent link that exists, got '",
                j.parent_link, "'");
    const auto c = link_index.find(j.child_link);
    WBWAM_CHECK(c != link_index.end(), "URDF joint '", j.name, "': expected a child link that exists, got '",
                j.child_link, "'");
    WBWAM_CHECK(p->second != c->second, "URDF joint '", j.name, "': expected parent and child to differ, got link '",
                j.parent_link, "' for both");
    WBWAM_CHECK(parent_joint[c->second] < 0, "URDF link '", j.child_link,
                "': expected at most one parent joint, got '", d.joints[std::size_t(parent_joint[c->second])].name,
                "' and '", j.name, "'");
    parent_joint[c->second] = long(k);
    children[p->second].push_back(c->second);
  }
  std::vector<std::size_t> roots;
  for (std::size_t i = 0; i < d.links.size(); ++i)
    if (parent_joint[i] < 0) roots.push_back(i);
  if (roots.empty()) raise("URDF robot '" + d.name + "': expected one root link, got none (the joints form a cycle)");
  if (roots.size() > 1)
    raise(concat("URDF robot '", d.name, "': expected one root link, got ", roots.size(), " ('",
                 d.links[roots[0]].name, "', '", d.links[roots[1]].name, "'", roots.size() > 2 ? ", ..." : "", ")"));
  std::vector<char> reached(d.links.size(), 0);
  std::vector<std::size_t> todo{roots[0]};
  reached[roots[0]] = 1;
  while (!todo.empty()) {
    const std::size_t l = todo.back();
    todo.pop_back();
    for (std::size_t c : children[l])
      if (!reached[c]) {
        reached[c] = 1;
        todo.push_back(c);
      }
  }
  for (std::size_t i = 0; i < d.links.size(); ++i)
    WBWAM_CHECK(reached[i], "URDF link '", d.links[i].name, "': expected it to be reachable from the root '",
                d.links[roots[0]].name, "', got a link on a cycle of joints");
  d.root_link = d.links[roots[0]].name;
}

}  // namespace wbwam::detail
