// SPDX-License-Identifier: BSD-3-Clause
// A simulated G1 in MuJoCo 2.2.2 (Debian's libmujoco-dev) for closing the deployment loop. Needs
// <mujoco/mujoco.h> and -lmujoco; not part of the wbwam/deploy.hpp umbrella.
//
// The published G1 MJCF (data/robots/g1/g1_29dof_rev_1_0.xml) is rejected by 2.2.2, so it is
// adapted in memory at load (adapt_g1_mjcf), each change counted and checked:
//   1. the joint attributes `actuatorfrcrange` and `actuatorfrclimited` (MuJoCo ≥ 2.3) are removed;
//      the effort limits are enforced instead by clamping the motor torque (URDF effort, the same
//      numbers) in apply();
//   2. every `<mesh>` asset and the compiler's `meshdir` are removed (no meshes are shipped);
//   3. every `type="mesh"` geom is removed; the explicit `<inertial>` elements stay, so masses and
//      inertias are the MJCF's (the robot then has no collision geometry: only the floor remains);
//   4. the compiler gets autolimits="true" (2.2.2 rejects a joint `range` without `limited`; the
//      attribute's default from MuJoCo 2.3.0 on), so the ranges are the joint limits as upstream meant;
//   5. every joint gets an armature (default 0.01 kg·m², a `<default>` joint attribute): the motors'
//      reflected rotor inertia, which the MJCF omits; without it the explicit 500 Hz PD law with the
//      example gains is unstable on the light wrist and ankle links;
//   6. a weld equality `<weld body1="pelvis"/>` holds the pelvis to the world at its initial pose
//      (a gantry: without a learned balance controller the robot cannot stand; the free joint stays,
//      so the pelvis orientation and the IMU gravity are still simulated).
// The timestep is the MJCF's default 2 ms, one mj_step per 500 Hz writer step.
#pragma once

#include <array>
#include <string>

#include <mujoco/mujoco.h>

#include "wbwam/deploy/tracking_controller.hpp"
#include "wbwam/deploy/unitree_low_cmd.hpp"

namespace wbwam::deploy {

/// What adapt_g1_mjcf changed.
struct mjcf_adaptation {
  int removed_attributes = 0;  ///< actuatorfrcrange / actuatorfrclimited
  int removed_mesh_assets = 0;
  int removed_mesh_geoms = 0;
  bool removed_meshdir = false;
  bool added_autolimits = false;
  double armature = 0;  ///< [kg·m²] added to every joint
  bool added_pelvis_weld = false;
};

/// The adapted MJCF text (see the file comment). Throws wbwam::error if an expected element is
/// missing (a changed upstream file), so a silent partial adaptation cannot happen.
std::string adapt_g1_mjcf(const std::string& mjcf, mjcf_adaptation* report = nullptr, double armature = 0.01);

/// The G1 in MuJoCo with torque motors driven by the Unitree motor law.
class mujoco_g1 {
 public:
  /// Loads and adapts the MJCF at `path` (throws wbwam::error with MuJoCo's message on failure).
  explicit mujoco_g1(const std::string& path, double armature = 0.01);
  ~mujoco_g1();
  mujoco_g1(const mujoco_g1&) = delete;
  mujoco_g1& operator=(const mujoco_g1&) = delete;

  /// Joint positions (SDK order), zero velocities, mj_forward.
  void reset(const body_vector<double>& q_sdk);
  /// The motors' law per enabled slot k < 29: τ = kp(q* − q) + kd(dq* − dq) + τ_ff, clamped to the
  /// URDF effort limit, written to ctrl (a disabled slot gets 0). Returns how many torques were
  /// clamped. Allocation-free.
  int apply(const unitree::low_cmd& cmd) noexcept;
  /// One 2 ms mj_step.
  void step() noexcept;
  /// Measured state: joints (SDK order), the pelvis gravity direction, the pelvis gyro.
  robot_state<double> state() const noexcept;
  double time() const noexcept;
  /// Sum of every MuJoCo warning counter (mjData::warning[i].number); a NaN control is only a warning.
  int warning_count() const noexcept;
  std::array<int, mjNWARNING> warnings() const noexcept;
  const mjcf_adaptation& adaptation() const noexcept { return adaptation_; }
  const mjModel* model() const noexcept { return m_; }
  const mjData* data() const noexcept { return d_; }

 private:
  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
  mjcf_adaptation adaptation_;
  std::array<int, 29> qadr_{}, vadr_{}, act_{};
  std::array<double, 29> effort_{};
  int pelvis_ = -1, gyro_adr_ = -1;
};

}  // namespace wbwam::deploy

#include "wbwam/deploy/detail/mujoco_g1_impl.hpp"
