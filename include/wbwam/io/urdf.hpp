// SPDX-License-Identifier: BSD-3-Clause
// A validating URDF loader (target wbwam::urdf). This is the only wbwam header that includes
// urdfdom. URDF files are treated as untrusted input: see docs/urdf_loader.md for every check.
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include "wbwam/config.hpp"
#include "wbwam/io/file.hpp"
#include "wbwam/io/detail/urdf_scan.hpp"
#include "wbwam/io/detail/urdf_validate.hpp"
#include "wbwam/kinematics/description.hpp"

namespace wbwam {

/// Parses URDF text into a validated robot_description.
///
/// - `joints` and `links` come in URDF DOCUMENT order (recovered by a pre-scan; urdfdom's own
///   maps are alphabetical). `root_link` is the unique link that is no joint's child.
/// - Before urdfdom runs, the text is bounded by `limits` (size, XML nesting depth) and checked
///   for well-formedness by a strict scanner.
/// - Afterwards every value is validated: finite origins, axes of norm >= 1e-9 (normalized to
///   unit length), lower <= upper, finite non-negative effort/velocity, finite non-negative mass,
///   finite positive-semidefinite inertia, a single tree (one root, no cycles, no duplicate names).
/// - Only revolute, continuous and fixed joints are supported; prismatic, planar and floating
///   joints, and <mimic>, are errors.
///
/// Throws wbwam::error naming the offending link or joint. urdfdom's own log output is captured
/// during the call (process-wide, serialized by a mutex) and quoted in the error if it fails.
robot_description parse_urdf(std::string_view xml, const urdf_limits& limits = {});

/// Reads a file (at most `limits.max_bytes`) and parses it with parse_urdf. The error names the path.
robot_description load_urdf_file(const std::string& path, const urdf_limits& limits = {});

/* --- Details ----------------------------------------------------------------------------- */

namespace detail {

/// Collects console_bridge (urdfdom) messages of level WARN and above during one parse.
class urdfdom_log_capture final : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN && messages.size() < 2000) {
      if (!messages.empty()) messages += "; ";
      messages += text;
    }
  }
  std::string messages;
};

inline void check_unique_names(std::vector<std::string> names, const char* what) {
  std::sort(names.begin(), names.end());
  const auto dup = std::adjacent_find(names.begin(), names.end());
  WBWAM_CHECK(dup == names.end(), "URDF: expected unique ", what, " names, got ", what, " '",
              dup == names.end() ? std::string() : *dup, "' twice");
}

inline std::mutex& urdfdom_mutex() {
  static std::mutex m;
  return m;
}

/// Fixed-axis roll/pitch/yaw of a unit quaternion, R = Rz(y) Ry(p) Rx(r). Well conditioned
/// everywhere (atan2 for all three angles, including pitch).
inline std::array<double, 3> rpy_from_quaternion(double x, double y, double z, double w) {
  const double r00 = 1 - 2 * (y * y + z * z), r10 = 2 * (x * y + z * w);
  const double r20 = 2 * (x * z - y * w), r21 = 2 * (y * z + x * w), r22 = 1 - 2 * (x * x + y * y);
  return {std::atan2(r21, r22), std::atan2(-r20, std::sqrt(r21 * r21 + r22 * r22)), std::atan2(r10, r00)};
}

inline std::array<double, 3> to_array(const urdf::Vector3& v) { return {v.x, v.y, v.z}; }

inline joint_description convert_joint(const urdf::Joint& uj) {
  joint_description j;
  j.name = uj.name;
  switch (uj.type) {
    case urdf::Joint::REVOLUTE: j.kind = joint_kind::revolute; break;
    case urdf::Joint::CONTINUOUS: j.kind = joint_kind::continuous; break;
    case urdf::Joint::FIXED: j.kind = joint_kind::fixed; break;
    case urdf::Joint::PRISMATIC: raise("URDF joint '" + uj.name + "': type prismatic is not supported (expected revolute, continuous or fixed)");
    case urdf::Joint::PLANAR: raise("URDF joint '" + uj.name + "': type planar is not supported (expected revolute, continuous or fixed)");
    case urdf::Joint::FLOATING: raise("URDF joint '" + uj.name + "': type floating is not supported (expected revolute, continuous or fixed; the floating base is implicit)");
    default: raise("URDF joint '" + uj.name + "': unknown joint type (expected revolute, continuous or fixed)");
  }
  WBWAM_CHECK(!uj.mimic, "URDF joint '", uj.name, "': <mimic> is not supported (expected independent joints)");
  j.parent_link = uj.parent_link_name;
  j.child_link = uj.child_link_name;
  const urdf::Pose& X = uj.parent_to_joint_origin_transform;
  j.origin_xyz = to_array(X.position);
  const urdf::Rotation& r = X.rotation;
  const double qn = std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z + r.w * r.w);
  WBWAM_CHECK(std::isfinite(qn) && std::abs(qn - 1) < 1e-9, "URDF joint '", uj.name,
              "': expected a finite origin rotation, got quaternion (", r.w, ", ", r.x, ", ", r.y, ", ", r.z, ")");
  j.origin_rpy = rpy_from_quaternion(r.x / qn, r.y / qn, r.z / qn, r.w / qn);
  if (j.kind != joint_kind::fixed) j.axis = to_array(uj.axis);
  if (uj.limits) {
    j.effort = uj.limits->effort;
    j.velocity = uj.limits->velocity;
    if (j.kind == joint_kind::revolute) {
      j.lower = uj.limits->lower;
      j.upper = uj.limits->upper;
    }
  } else {
    WBWAM_CHECK(j.kind != joint_kind::revolute, "URDF joint '", uj.name, "': expected <limit> on a revolute joint");
  }
  validate_joint_values(j);
  return j;
}

inline link_description convert_link(const urdf::Link& ul) {
  link_description l;
  l.name = ul.name;
  if (!ul.inertial) return l;
  const urdf::Inertial& I = *ul.inertial;
  l.has_inertial = true;
  l.mass = I.mass;
  WBWAM_CHECK(std::isfinite(I.mass) && I.mass >= 0, "URDF link '", ul.name,
              "': expected a finite, non-negative mass, got ", I.mass);
  WBWAM_CHECK(all_finite3(to_array(I.origin.position)), "URDF link '", ul.name,
              "': expected a finite inertial origin");
  const double m[6] = {I.ixx, I.iyy, I.izz, I.ixy, I.ixz, I.iyz};
  for (double v : m)
    WBWAM_CHECK(std::isfinite(v), "URDF link '", ul.name, "': expected finite inertia entries, got ", v);
  // Positive semidefinite (Sylvester on the principal minors, with a relative tolerance).
  const double scale = std::abs(I.ixx) + std::abs(I.iyy) + std::abs(I.izz) + 1e-300;
  const double tol = 1e-9 * scale;
  const double m2a = I.ixx * I.iyy - I.ixy * I.ixy, m2b = I.ixx * I.izz - I.ixz * I.ixz,
               m2c = I.iyy * I.izz - I.iyz * I.iyz;
  const double det = I.ixx * (I.iyy * I.izz - I.iyz * I.iyz) - I.ixy * (I.ixy * I.izz - I.iyz * I.ixz) +
                     I.ixz * (I.ixy * I.iyz - I.iyy * I.ixz);
  const bool psd = I.ixx >= -tol && I.iyy >= -tol && I.izz >= -tol && m2a >= -tol * scale &&
                   m2b >= -tol * scale && m2c >= -tol * scale && det >= -tol * scale * scale;
  WBWAM_CHECK(psd, "URDF link '", ul.name, "': expected a positive-semidefinite inertia, got ixx ", I.ixx,
              ", iyy ", I.iyy, ", izz ", I.izz, ", ixy ", I.ixy, ", ixz ", I.ixz, ", iyz ", I.iyz);
  return l;
}

}  // namespace detail

inline robot_description parse_urdf(std::string_view xml, const urdf_limits& limits) {
  const detail::urdf_scan_result scan = detail::scan_urdf_xml(xml, limits);
  detail::check_unique_names(scan.link_names, "link");
  detail::check_unique_names(scan.joint_names, "joint");

  urdf::ModelInterfaceSharedPtr model;
  std::string log;
  {
    std::lock_guard<std::mutex> lock(detail::urdfdom_mutex());
    detail::urdfdom_log_capture capture;
    console_bridge::useOutputHandler(&capture);
    try {
      model = urdf::parseURDF(std::string(xml));
    } catch (const std::exception& e) {
      capture.messages += std::string(capture.messages.empty() ? "" : "; ") + e.what();
    } catch (...) {
      capture.messages += "(unknown exception from urdfdom)";
    }
    console_bridge::restorePreviousOutputHandler();
    log = std::move(capture.messages);
  }
  WBWAM_CHECK(model != nullptr, "URDF: urdfdom rejected the document: ", log.empty() ? "(no message)" : log);

  robot_description d;
  d.name = model->getName();
  // The pre-scan and urdfdom must agree on exactly which links and joints exist.
  WBWAM_CHECK_SIZE(model->links_.size(), scan.link_names.size(), "URDF: number of <link> elements (urdfdom vs scan)");
  WBWAM_CHECK_SIZE(model->joints_.size(), scan.joint_names.size(), "URDF: number of <joint> elements (urdfdom vs scan)");
  d.links.reserve(scan.link_names.size());
  for (const std::string& name : scan.link_names) {
    const auto it = model->links_.find(name);
    WBWAM_CHECK(it != model->links_.end() && it->second, "URDF link '", name,
                "': expected urdfdom to know it, got nothing (duplicate or unparsed link)");
    d.links.push_back(detail::convert_link(*it->second));
  }
  d.joints.reserve(scan.joint_names.size());
  for (const std::string& name : scan.joint_names) {
    const auto it = model->joints_.find(name);
    WBWAM_CHECK(it != model->joints_.end() && it->second, "URDF joint '", name,
                "': expected urdfdom to know it, got nothing (duplicate or unparsed joint)");
    d.joints.push_back(detail::convert_joint(*it->second));
  }
  detail::validate_tree(d);
  WBWAM_CHECK(!model->getRoot() || model->getRoot()->name == d.root_link, "URDF: root link disagreement: urdfdom says '",
              model->getRoot()->name, "', the tree says '", d.root_link, "'");
  return d;
}

inline robot_description load_urdf_file(const std::string& path, const urdf_limits& limits) {
  const std::string text = io::read_input_file(path, "URDF file", io::file_limits{limits.max_bytes});
  try {
    return parse_urdf(text, limits);
  } catch (const error& e) {
    detail::raise("URDF file '" + path + "': " + std::string(e.what()).substr(7));  // drop the "wbwam: " prefix
  }
}

}  // namespace wbwam
