// SPDX-License-Identifier: BSD-3-Clause
// Wuji hand references bypass the body tracker: each published 20 Hz hand command is clamped to the
// Wuji URDF joint limits and to ±0.06 rad per frame relative to the last published command
// (flow-matching.md §b.4 / §b.10, reference `_limit_hand_qpos_delta`, deploy.yaml
// `hand_qpos_max_delta_per_frame: 0.06`). Allocation-free.
#pragma once

#include <array>
#include <cstddef>

#include <Eigen/Core>

#include "wbwam/robots/wuji_hand_left.hpp"
#include "wbwam/robots/wuji_hand_right.hpp"

namespace wbwam::deploy {

inline constexpr std::size_t hand_dof = 20;
inline constexpr double hand_qpos_max_delta_per_frame = 0.06;  ///< [rad per 20 Hz frame]

/// Per-joint position limits of one hand [rad], URDF document order (= the action's hand order).
struct hand_limits {
  std::array<double, hand_dof> lower{}, upper{};
};

/// The limits of a generated hand model (robots/wuji_hand_left.hpp, robots/wuji_hand_right.hpp).
template <class Spec>
constexpr hand_limits hand_limits_of() {
  static_assert(Spec::joints.size() == hand_dof, "a Wuji hand has 20 joints");
  hand_limits l;
  for (std::size_t j = 0; j < hand_dof; ++j) {
    l.lower[j] = Spec::joints[j].lower;
    l.upper[j] = Spec::joints[j].upper;
  }
  return l;
}
inline constexpr hand_limits wuji_left_limits = hand_limits_of<robots::wuji_hand_left_spec>();
inline constexpr hand_limits wuji_right_limits = hand_limits_of<robots::wuji_hand_right_spec>();

/// What one call did.
struct hand_limit_report {
  bool finite = true;          ///< false: the reference had a non-finite value; the last command is held
  int position_clamped = 0;    ///< joints moved onto a URDF limit
  int rate_limited = 0;        ///< joints whose step was cut to ±max_delta
};

/// out = clamp(last + clamp(clamp(ref, lower, upper) − last, ±max_delta), lower, upper), per joint.
/// `ref`, `last_published`, `out`: 20-vectors (out may alias last_published). A non-finite entry in
/// `ref` or `last_published` makes the whole hand hold `last_published` (report.finite = false).
/// The first frame's `last_published` is the measured hand state.
template <class Ref, class Last, class Out>
hand_limit_report limit_hand_qpos(const hand_limits& limits,
                                  const Eigen::MatrixBase<Ref>& ref,
                                  const Eigen::MatrixBase<Last>& last_published,
                                  Eigen::MatrixBase<Out>& out,
                                  double max_delta = hand_qpos_max_delta_per_frame);

/// The two hands with their last published command as state: `publish` takes the 40 hand dims of a
/// layout row ([left 20 | right 20]) and writes the command to publish. Allocation-free.
template <class Scalar>
class hand_command_filter {
 public:
  using vector = Eigen::Matrix<Scalar, 2 * int(hand_dof), 1>;
  /// `measured`: the live hand joints [left | right], the reference for the first frame.
  explicit hand_command_filter(const vector& measured, double max_delta = hand_qpos_max_delta_per_frame);
  /// Filters one 20 Hz reference; returns the combined report (finite = both hands finite).
  hand_limit_report publish(const vector& reference);
  const vector& last_published() const { return last_; }

 private:
  vector last_;
  double max_delta_;
};

}  // namespace wbwam::deploy

#include "wbwam/deploy/detail/hand_safety_impl.hpp"
