// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/mujoco_g1.hpp.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string_view>

#include "wbwam/config.hpp"
#include "wbwam/robots/g1.hpp"

namespace wbwam::deploy {

namespace detail {

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

/// Erases every ` name="…"` attribute (with the white space before it); returns how many. (Hand-written
/// scans, not std::regex: GCC 12 reports false maybe-uninitialized warnings inside <regex> under
/// the sanitizers, and the MJCF edits are four fixed patterns.)
inline int erase_attribute(std::string& text, std::string_view name) {
  std::string key(name);  // appended, not operator+: GCC 12 warns falsely (-Wrestrict) on "…" + string
  key += "=\"";
  int n = 0;
  std::size_t at = 0;
  while ((at = text.find(key, at)) != std::string::npos) {
    std::size_t begin = at;
    while (begin > 0 && is_space(text[begin - 1])) --begin;
    const std::size_t close = text.find('"', at + key.size());
    if (begin == at || close == std::string::npos) {  // not a whole attribute: leave it
      at += key.size();
      continue;
    }
    text.erase(begin, close + 1 - begin);
    at = begin;
    ++n;
  }
  return n;
}

/// Erases every self-closing `<tag …/>` element (and the white space after it) whose attribute text
/// contains `must_contain` (empty: every one); returns how many.
inline int erase_elements(std::string& text, std::string_view tag, std::string_view must_contain = {}) {
  std::string open(1, '<');
  open += tag;
  int n = 0;
  std::size_t at = 0;
  while ((at = text.find(open, at)) != std::string::npos) {
    const std::size_t after = at + open.size();
    const std::size_t end = text.find('>', after);
    if (after >= text.size() || !is_space(text[after]) || end == std::string::npos || text[end - 1] != '/' ||
        (!must_contain.empty() && text.substr(after, end - after).find(must_contain) == std::string::npos)) {
      at = after;
      continue;
    }
    std::size_t stop = end + 1;
    while (stop < text.size() && is_space(text[stop])) ++stop;
    text.erase(at, stop - at);
    ++n;
  }
  return n;
}

}  // namespace detail

inline std::string adapt_g1_mjcf(const std::string& mjcf, mjcf_adaptation* report, double armature) {
  WBWAM_CHECK(std::isfinite(armature) && armature >= 0, "adapt_g1_mjcf: expected armature >= 0, got ", armature);
  mjcf_adaptation r;
  std::string s = mjcf;
  r.removed_attributes =
      detail::erase_attribute(s, "actuatorfrcrange") + detail::erase_attribute(s, "actuatorfrclimited");
  r.removed_mesh_assets = detail::erase_elements(s, "mesh");
  r.removed_mesh_geoms = detail::erase_elements(s, "geom", "type=\"mesh\"");
  r.removed_meshdir = detail::erase_attribute(s, "meshdir") == 1;
  // 2.2.2 requires limited="true" next to range unless autolimits is on (its default from 2.3.0).
  const std::size_t compiler = s.find("<compiler");
  WBWAM_CHECK(compiler != std::string::npos && s.find("autolimits") == std::string::npos,
              "adapt_g1_mjcf: expected a <compiler> element without autolimits");
  s.insert(compiler + std::strlen("<compiler"), " autolimits=\"true\"");
  r.added_autolimits = true;
  // Motor armature (reflected rotor inertia), absent from the MJCF: without it the explicit 500 Hz PD
  // is unstable on the light wrist and ankle links (kd·dt/I > 2 for kd = 1, I ~ 1e-4 kg·m²).
  WBWAM_CHECK(s.find("<default") == std::string::npos && s.find("armature") == std::string::npos,
              "adapt_g1_mjcf: expected no <default> section and no armature in the upstream MJCF");
  const std::size_t compiler_end = s.find("/>", compiler);
  s.insert(compiler_end + 2, "\n  <default>\n    <joint armature=\"" + std::to_string(armature) + "\"/>\n  </default>");
  r.armature = armature;
  WBWAM_CHECK(r.removed_attributes >= 29, "adapt_g1_mjcf: expected the 29 joints' actuatorfrcrange, found ",
              r.removed_attributes, " attributes to remove");
  WBWAM_CHECK(r.removed_mesh_assets > 0 && r.removed_mesh_geoms > 0,
              "adapt_g1_mjcf: expected mesh assets and mesh geoms, found ", r.removed_mesh_assets, " and ",
              r.removed_mesh_geoms);
  WBWAM_CHECK(s.find("type=\"mesh\"") == std::string::npos && s.find("mesh=\"") == std::string::npos,
              "adapt_g1_mjcf: a mesh reference survived the adaptation");
  const std::size_t end = s.rfind("</mujoco>");
  WBWAM_CHECK(end != std::string::npos && s.find("<body name=\"pelvis\"") != std::string::npos,
              "adapt_g1_mjcf: expected a <mujoco> document with a body 'pelvis'");
  s.insert(end, "  <equality>\n    <weld name=\"gantry\" body1=\"pelvis\"/>\n  </equality>\n");
  r.added_pelvis_weld = true;
  if (report) *report = r;
  return s;
}

inline mujoco_g1::mujoco_g1(const std::string& path, double armature) {
  std::ifstream f(path);
  WBWAM_CHECK(f.good(), "mujoco_g1: cannot open the MJCF '", path, "'");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string xml = adapt_g1_mjcf(ss.str(), &adaptation_, armature);
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "g1_adapted.xml";
  WBWAM_CHECK(mj_makeEmptyFileVFS(vfs.get(), name, int(xml.size())) == 0, "mujoco_g1: cannot create the VFS file");
  const int idx = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[idx], xml.data(), xml.size());
  char error[1024] = {0};
  m_ = mj_loadXML(name, vfs.get(), error, int(sizeof(error)));
  mj_deleteVFS(vfs.get());
  WBWAM_CHECK(m_ != nullptr, "mujoco_g1: MuJoCo ", mj_versionString(), " rejected the adapted MJCF: ", error);
  d_ = mj_makeData(m_);
  const auto& joints = robots::g1_spec::joints;
  for (std::size_t k = 0; k < g1::body_dof; ++k) {
    const std::string jn(g1::sdk_joint_names[k]);
    const int j = mj_name2id(m_, mjOBJ_JOINT, jn.c_str());
    const int a = mj_name2id(m_, mjOBJ_ACTUATOR, jn.c_str());
    WBWAM_CHECK(j >= 0 && a >= 0, "mujoco_g1: joint or motor '", jn, "' missing from the MJCF");
    qadr_[k] = m_->jnt_qposadr[j];
    vadr_[k] = m_->jnt_dofadr[j];
    act_[k] = a;
    effort_[k] = joints[k].effort;
  }
  pelvis_ = mj_name2id(m_, mjOBJ_BODY, "pelvis");
  const int gyro = mj_name2id(m_, mjOBJ_SENSOR, "imu-pelvis-angular-velocity");
  WBWAM_CHECK(pelvis_ >= 0 && gyro >= 0, "mujoco_g1: expected the body 'pelvis' and its gyro sensor");
  gyro_adr_ = m_->sensor_adr[gyro];
  mj_forward(m_, d_);
}

inline mujoco_g1::~mujoco_g1() {
  if (d_) mj_deleteData(d_);
  if (m_) mj_deleteModel(m_);
}

inline void mujoco_g1::reset(const body_vector<double>& q_sdk) {
  WBWAM_CHECK(q_sdk.allFinite(), "mujoco_g1::reset: expected finite joint positions");
  mj_resetData(m_, d_);
  for (std::size_t k = 0; k < g1::body_dof; ++k) d_->qpos[qadr_[k]] = q_sdk(Eigen::Index(k));
  mj_forward(m_, d_);
}

inline int mujoco_g1::apply(const unitree::low_cmd& cmd) noexcept {
  int clamped = 0;
  for (std::size_t k = 0; k < g1::body_dof; ++k) {
    const unitree::motor_cmd& c = cmd.motor[k];
    double tau = 0;
    if (c.mode == 1) {
      tau = double(c.kp) * (double(c.q) - d_->qpos[qadr_[k]]) + double(c.kd) * (double(c.dq) - d_->qvel[vadr_[k]]) +
            double(c.tau);
      if (tau > effort_[k] || tau < -effort_[k]) {
        ++clamped;
        tau = std::clamp(tau, -effort_[k], effort_[k]);
      }
    }
    d_->ctrl[act_[k]] = tau;  // a NaN here would only raise mjWARN_BADCTRL: the writer never emits one
  }
  return clamped;
}

inline void mujoco_g1::step() noexcept { mj_step(m_, d_); }

inline robot_state<double> mujoco_g1::state() const noexcept {
  robot_state<double> s;
  for (std::size_t k = 0; k < g1::body_dof; ++k) {
    s.q(Eigen::Index(k)) = d_->qpos[qadr_[k]];
    s.dq(Eigen::Index(k)) = d_->qvel[vadr_[k]];
  }
  // Gravity in the pelvis frame: Rᵀ·(0, 0, −1) = −(third row of R), xmat row-major.
  const mjtNum* R = d_->xmat + 9 * pelvis_;
  s.gravity = Eigen::Vector3d(-R[6], -R[7], -R[8]);
  s.gyro = Eigen::Vector3d(d_->sensordata[gyro_adr_], d_->sensordata[gyro_adr_ + 1], d_->sensordata[gyro_adr_ + 2]);
  s.mode_machine = 5;
  return s;
}

inline double mujoco_g1::time() const noexcept { return d_->time; }

inline std::array<int, mjNWARNING> mujoco_g1::warnings() const noexcept {
  std::array<int, mjNWARNING> w{};
  for (int i = 0; i < mjNWARNING; ++i) w[std::size_t(i)] = d_->warning[i].number;
  return w;
}

inline int mujoco_g1::warning_count() const noexcept {
  int n = 0;
  for (int i = 0; i < mjNWARNING; ++i) n += d_->warning[i].number;
  return n;
}

}  // namespace wbwam::deploy
