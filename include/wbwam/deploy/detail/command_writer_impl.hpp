// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/command_writer.hpp.
#pragma once

#include <algorithm>
#include <cmath>

#include "wbwam/config.hpp"
#include "wbwam/robots/g1.hpp"

namespace wbwam::deploy {

inline writer_config writer_config::g1_defaults() {
  writer_config c;
  const auto& joints = robots::g1_spec::joints;
  for (std::size_t k = 0; k < g1::body_dof; ++k) {
    c.lower[k] = joints[k].lower;
    c.upper[k] = joints[k].upper;
    c.max_step[k] = joints[k].velocity * c.period;
  }
  return c;
}

namespace detail {
template <class Scalar>
bool targets_valid(const joint_targets<Scalar>& t) noexcept {
  return t.q.allFinite() && t.dq.allFinite() && t.kp.allFinite() && t.kd.allFinite() && t.tau.allFinite() &&
         (t.kp.array() >= Scalar(0)).all() && (t.kd.array() >= Scalar(0)).all();
}
template <class Scalar>
bool state_valid(const robot_state<Scalar>& s) noexcept {
  return s.q.allFinite() && s.dq.allFinite() && s.gravity.allFinite() && s.gyro.allFinite();
}
}  // namespace detail

template <class Scalar>
command_writer<Scalar>::command_writer(const writer_config& config, const joint_targets<Scalar>& initial,
                                       const robot_state<Scalar>& state0, double t0)
    : config_(config), target_(initial), t_target_(t0), t_state_(t0), mode_machine_(state0.mode_machine) {
  WBWAM_CHECK(config.period > 0 && config.target_period > 0, "command_writer: expected positive periods");
  WBWAM_CHECK(config.command_timeout > 0 && config.state_late > 0 && config.state_absent >= config.state_late,
              "command_writer: expected 0 < state_late <= state_absent and command_timeout > 0");
  for (std::size_t k = 0; k < g1::body_dof; ++k) {
    WBWAM_CHECK(config.lower[k] < config.upper[k], "command_writer: joint ", k, " limits: expected lower < upper, got ",
                config.lower[k], ", ", config.upper[k]);
    WBWAM_CHECK(config.max_step[k] > 0, "command_writer: joint ", k, " max_step: expected > 0, got ",
                config.max_step[k]);
  }
  WBWAM_CHECK(detail::targets_valid(initial), "command_writer: the initial command must be finite with gains >= 0");
  WBWAM_CHECK(detail::state_valid(state0), "command_writer: the initial robot state must be finite");
  // The first output starts from the clamped initial position.
  for (int k = 0; k < int(g1::body_dof); ++k)
    q_out_(k) = std::clamp(initial.q(k), Scalar(config.lower[std::size_t(k)]), Scalar(config.upper[std::size_t(k)]));
  q_from_ = q_out_;
}

template <class Scalar>
void command_writer<Scalar>::latch(std::uint32_t bits, double t) noexcept {
  if (faults_ == fault_none) {
    ++events_.latches;
    t_latch_ = t;
    kp_safe_ = target_.kp * Scalar(config_.safe_kp_scale);  // frozen for the whole safe stop
    kd_safe_ = target_.kd * Scalar(config_.safe_kd_scale);
  }
  faults_ |= bits;
}

template <class Scalar>
void command_writer<Scalar>::raise_fault(std::uint32_t bits, double t) noexcept {
  latch(bits, t);
}

template <class Scalar>
void command_writer<Scalar>::set_target(const joint_targets<Scalar>& target, double t) noexcept {
  if (!detail::targets_valid(target) || !std::isfinite(t)) {
    ++events_.non_finite_targets;
    latch(fault_non_finite_target, t);
    return;
  }
  target_ = target;
  q_from_ = q_out_;  // interpolate from where the command is now: no jump at the target's arrival
  t_target_ = t;
}

template <class Scalar>
void command_writer<Scalar>::set_state(const robot_state<Scalar>& state, double t) noexcept {
  if (!detail::state_valid(state) || !std::isfinite(t)) {
    ++events_.non_finite_states;
    latch(fault_non_finite_state, t);
    return;
  }
  t_state_ = t;
  mode_machine_ = state.mode_machine;
}

template <class Scalar>
bool command_writer<Scalar>::rearm(double t) noexcept {
  if (!latched()) return true;
  const bool state_fresh = t - t_state_ < config_.state_late;
  const bool target_fresh = t_target_ > t_latch_ && t - t_target_ < config_.command_timeout;
  if (!state_fresh || !target_fresh) {
    ++events_.rejected_rearms;
    return false;
  }
  faults_ = fault_none;
  ++events_.rearms;
  q_from_ = q_out_;
  t_target_ = t;  // the interpolation to the latest target restarts now
  return true;
}

template <class Scalar>
void command_writer<Scalar>::write_frame(const body_vector<Scalar>& q, const body_vector<Scalar>& dq,
                                         const body_vector<Scalar>& kp, const body_vector<Scalar>& kd,
                                         const body_vector<Scalar>& tau) noexcept {
  frame_.mode_pr = config_.mode_pr;
  frame_.mode_machine = mode_machine_;
  for (std::size_t k = 0; k < unitree::motor_slots; ++k) {
    unitree::motor_cmd& m = frame_.motor[k];
    if (k < g1::body_dof) {
      const Eigen::Index j = Eigen::Index(k);
      m = {1, float(q(j)), float(dq(j)), float(tau(j)), float(kp(j)), float(kd(j)), 0};
    } else {
      m = {};
    }
  }
  frame_.reserve = {};
  unitree::seal(frame_);
}

template <class Scalar>
const unitree::low_cmd& command_writer<Scalar>::step(double t) noexcept {
  ++events_.steps;
  if (!latched()) {
    if (t - t_state_ > config_.state_absent) {
      ++events_.state_absent;
      latch(fault_state_absent, t);
    } else if (t - t_target_ > config_.command_timeout) {
      ++events_.command_timeouts;
      latch(fault_command_timeout, t);
    }
  }
  if (latched()) {
    ++events_.safe_stop_steps;
    const body_vector<Scalar> zero = body_vector<Scalar>::Zero();
    write_frame(q_out_, zero, kp_safe_, kd_safe_, zero);
    return frame_;
  }
  if (t - t_state_ > config_.state_late) {
    // Late state: hold the last output (no new motion on stale feedback), keep the gains.
    ++events_.state_late_steps;
    const body_vector<Scalar> zero = body_vector<Scalar>::Zero();
    write_frame(q_out_, zero, target_.kp, target_.kd, zero);
    return frame_;
  }
  const double alpha = std::clamp((t - t_target_) / config_.target_period, 0.0, 1.0);
  for (int k = 0; k < int(g1::body_dof); ++k) {
    const std::size_t s = std::size_t(k);
    Scalar q = q_from_(k) + Scalar(alpha) * (target_.q(k) - q_from_(k));
    const Scalar lo = Scalar(config_.lower[s]), hi = Scalar(config_.upper[s]);
    if (q < lo || q > hi) {
      ++events_.position_clamps;
      q = std::clamp(q, lo, hi);
    }
    const Scalar dmax = Scalar(config_.max_step[s]);
    const Scalar step_q = q - q_out_(k);
    if (step_q > dmax || step_q < -dmax) {
      ++events_.step_limits;
      q = q_out_(k) + std::clamp(step_q, -dmax, dmax);
    }
    q_out_(k) = q;
  }
  write_frame(q_out_, target_.dq, target_.kp, target_.kd, target_.tau);
  return frame_;
}

}  // namespace wbwam::deploy
