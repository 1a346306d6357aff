// SPDX-License-Identifier: BSD-3-Clause
// The 500 Hz command writer: 50 Hz joint targets in, one sanitized Unitree LowCmd_ frame out per
// 2 ms step (ecosystem-reliability.md Part B, B2 "Command safety before publishing motor commands").
// Per step, in this order:
//   1. a latched fault -> the safe-stop frame (below);
//   2. freshness: robot state older than 500 ms (absent) or a target older than 200 ms (command
//      timeout) latches a fault; state older than 50 ms (late) holds the last output this step;
//   3. linear interpolation from the output at the target's arrival to the target over 20 ms;
//   4. clamp to the G1 URDF joint limits;
//   5. limit the per-step change |q_k − q_{k−1}| ≤ max_step;
//   6. fill the 35 motor slots (29 enabled), mode_pr/mode_machine, and the SDK's CRC-32.
// A non-finite or negative-gain target (or a non-finite state) latches a fault when it arrives.
// Safe stop (latched, SONIC `safe_stop.hpp`): hold the last output position with zero velocity and
// torque, stiffness ×0.5 and damping ×√0.5 (damping ratio kept); only rearm() releases it.
// No heap allocation and no locks in set_target/set_state/step.
#pragma once

#include <array>
#include <cstdint>

#include "wbwam/deploy/tracking_controller.hpp"
#include "wbwam/deploy/unitree_low_cmd.hpp"

namespace wbwam::deploy {

/// Fault bits (latched until rearm()).
enum fault_bits : std::uint32_t {
  fault_none = 0,
  fault_non_finite_target = 1u << 0,  ///< a target had NaN/inf (or a negative gain)
  fault_non_finite_state = 1u << 1,   ///< a robot state had NaN/inf
  fault_command_timeout = 1u << 2,    ///< no target for command_timeout
  fault_state_absent = 1u << 3,       ///< no robot state for state_absent
  fault_external = 1u << 4,           ///< raised by the caller (e.g. the chunk scheduler's stale-chunk fault)
};

/// Event counters (every safety action the writer took).
struct writer_events {
  std::uint64_t steps = 0;
  std::uint64_t latches = 0;            ///< transitions into safe stop
  std::uint64_t non_finite_targets = 0;
  std::uint64_t non_finite_states = 0;
  std::uint64_t command_timeouts = 0;
  std::uint64_t state_absent = 0;
  std::uint64_t state_late_steps = 0;   ///< steps held because the state was late
  std::uint64_t position_clamps = 0;    ///< joint-steps clamped to a URDF limit
  std::uint64_t step_limits = 0;        ///< joint-steps cut to max_step
  std::uint64_t safe_stop_steps = 0;
  std::uint64_t rearms = 0;
  std::uint64_t rejected_rearms = 0;
};

struct writer_config {
  double period = 0.002;             ///< 500 Hz (SONIC publish_dt_, unitree_sdk2 examples)
  double target_period = 0.02;       ///< 50 Hz: the interpolation span
  double command_timeout = 0.200;    ///< SONIC safety_guard: command timeout 200 ms
  double state_late = 0.050;         ///< g1_deploy_onnx_ref: LowState late 50 ms
  double state_absent = 0.500;       ///< LowState absent 500 ms
  double safe_kp_scale = 0.5;        ///< safe stop: Kp × 0.5
  double safe_kd_scale = 0.70710678118654752;  ///< Kd × √0.5
  std::array<double, 29> lower{}, upper{};     ///< joint limits [rad], SDK order
  std::array<double, 29> max_step{};           ///< per-step change limit [rad per period]
  std::uint8_t mode_pr = 0;          ///< PR
  /// The G1 29-DoF defaults: URDF limits of robots/g1_29dof_rev_1_0.hpp and max_step = URDF
  /// velocity limit × period.
  static writer_config g1_defaults();
};

template <class Scalar = double>
class command_writer {
 public:
  /// `initial`: the command held until the first target (typically the measured pose with gains);
  /// `t0`: its time (the command timeout counts from it); `state0`: the robot state at t0.
  command_writer(const writer_config& config, const joint_targets<Scalar>& initial, const robot_state<Scalar>& state0,
                 double t0);

  /// A new 50 Hz target received at time t. A non-finite value or negative gain latches
  /// fault_non_finite_target and the target is dropped.
  void set_target(const joint_targets<Scalar>& target, double t) noexcept;
  /// A robot state received at time t (freshness, mode_machine). A non-finite state latches.
  void set_state(const robot_state<Scalar>& state, double t) noexcept;
  /// Raises a latched fault from outside at time t (fault_external by default).
  void raise_fault(std::uint32_t bits, double t) noexcept;
  /// One 500 Hz step at time t: the sealed frame to publish.
  const unitree::low_cmd& step(double t) noexcept;
  /// Releases a latched safe stop: succeeds only when the state is fresh (< state_late) and a
  /// target newer than the latch has arrived within command_timeout; interpolation restarts from
  /// the held position. Returns whether the writer is armed afterwards.
  bool rearm(double t) noexcept;

  bool latched() const noexcept { return faults_ != fault_none; }
  std::uint32_t faults() const noexcept { return faults_; }
  const writer_events& events() const noexcept { return events_; }
  const body_vector<Scalar>& last_output() const noexcept { return q_out_; }
  /// The gains the safe stop publishes (×0.5 and ×√0.5 of the gains at the latch).
  const body_vector<Scalar>& safe_kp() const noexcept { return kp_safe_; }
  const body_vector<Scalar>& safe_kd() const noexcept { return kd_safe_; }
  const unitree::low_cmd& frame() const noexcept { return frame_; }
  const writer_config& config() const noexcept { return config_; }

 private:
  void latch(std::uint32_t bits, double t) noexcept;
  void write_frame(const body_vector<Scalar>& q, const body_vector<Scalar>& dq, const body_vector<Scalar>& kp,
                   const body_vector<Scalar>& kd, const body_vector<Scalar>& tau) noexcept;

  writer_config config_;
  joint_targets<Scalar> target_;
  body_vector<Scalar> q_from_, q_out_, kp_safe_, kd_safe_;
  double t_target_ = 0, t_state_ = 0, t_latch_ = 0;
  std::uint8_t mode_machine_ = 0;
  std::uint32_t faults_ = fault_none;
  writer_events events_;
  unitree::low_cmd frame_;
};

}  // namespace wbwam::deploy

#include "wbwam/deploy/detail/command_writer_impl.hpp"
