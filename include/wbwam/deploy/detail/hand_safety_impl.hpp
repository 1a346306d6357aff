// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/hand_safety.hpp.
#pragma once

#include <algorithm>
#include <cmath>

#include "wbwam/config.hpp"

namespace wbwam::deploy {

template <class Ref, class Last, class Out>
hand_limit_report limit_hand_qpos(const hand_limits& limits,
                                  const Eigen::MatrixBase<Ref>& ref,
                                  const Eigen::MatrixBase<Last>& last_published,
                                  Eigen::MatrixBase<Out>& out,
                                  double max_delta) {
  using Scalar = typename Out::Scalar;
  WBWAM_CHECK_SIZE(ref.size(), Eigen::Index(hand_dof), "limit_hand_qpos reference");
  WBWAM_CHECK_SIZE(last_published.size(), Eigen::Index(hand_dof), "limit_hand_qpos last published command");
  WBWAM_CHECK_SIZE(out.size(), Eigen::Index(hand_dof), "limit_hand_qpos output");
  WBWAM_CHECK(std::isfinite(max_delta) && max_delta >= 0, "limit_hand_qpos: expected max_delta >= 0, got ", max_delta);
  hand_limit_report report;
  for (Eigen::Index j = 0; j < Eigen::Index(hand_dof); ++j)
    if (!std::isfinite(double(ref(j))) || !std::isfinite(double(last_published(j)))) report.finite = false;
  if (!report.finite) {
    for (Eigen::Index j = 0; j < Eigen::Index(hand_dof); ++j) out.derived()(j) = Scalar(last_published(j));
    return report;
  }
  for (Eigen::Index j = 0; j < Eigen::Index(hand_dof); ++j) {
    const double lo = limits.lower[std::size_t(j)], hi = limits.upper[std::size_t(j)];
    const double r = double(ref(j));
    const double target = std::clamp(r, lo, hi);
    if (target != r) ++report.position_clamped;
    const double last = double(last_published(j));
    const double step = target - last;
    const double step_cut = std::clamp(step, -max_delta, max_delta);
    if (step_cut != step) ++report.rate_limited;
    // The last command may itself lie outside the limits (a measured first frame): clamp again.
    out.derived()(j) = Scalar(std::clamp(last + step_cut, lo, hi));
  }
  return report;
}

template <class Scalar>
hand_command_filter<Scalar>::hand_command_filter(const vector& measured, double max_delta)
    : last_(measured), max_delta_(max_delta) {
  WBWAM_CHECK(last_.allFinite(), "hand_command_filter: expected a finite measured hand state");
  WBWAM_CHECK(std::isfinite(max_delta) && max_delta >= 0, "hand_command_filter: expected max_delta >= 0, got ",
              max_delta);
}

template <class Scalar>
hand_limit_report hand_command_filter<Scalar>::publish(const vector& reference) {
  constexpr int n = int(hand_dof);
  Eigen::Matrix<Scalar, n, 1> left, right;
  const hand_limit_report a =
      limit_hand_qpos(wuji_left_limits, reference.template head<n>(), last_.template head<n>(), left, max_delta_);
  const hand_limit_report b =
      limit_hand_qpos(wuji_right_limits, reference.template tail<n>(), last_.template tail<n>(), right, max_delta_);
  last_.template head<n>() = left;
  last_.template tail<n>() = right;
  return {a.finite && b.finite, a.position_clamped + b.position_clamped, a.rate_limited + b.rate_limited};
}

}  // namespace wbwam::deploy
