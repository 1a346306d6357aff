// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/tracking_controller.hpp.
#pragma once

#include "wbwam/config.hpp"

namespace wbwam::deploy {

template <class Scalar>
joint_pd_tracker<Scalar>::joint_pd_tracker() {
  for (int k = 0; k < int(g1::body_dof); ++k) {
    kp_(k) = Scalar(unitree_g1_example_kp[std::size_t(k)]);
    kd_(k) = Scalar(unitree_g1_example_kd[std::size_t(k)]);
  }
}

template <class Scalar>
joint_pd_tracker<Scalar>::joint_pd_tracker(const body_vector<Scalar>& kp, const body_vector<Scalar>& kd)
    : kp_(kp), kd_(kd) {
  WBWAM_CHECK(kp.allFinite() && (kp.array() >= 0).all(), "joint_pd_tracker: expected finite kp >= 0");
  WBWAM_CHECK(kd.allFinite() && (kd.array() >= 0).all(), "joint_pd_tracker: expected finite kd >= 0");
}

template <class Scalar>
void joint_pd_tracker<Scalar>::update(const motion_window<Scalar>& window,
                                      const robot_state<Scalar>& /*state*/,
                                      joint_targets<Scalar>& out) {
  for (int k = 0; k < int(g1::body_dof); ++k) {
    const int i = g1::sdk_from_isaaclab[std::size_t(k)];
    out.q(k) = window.q(0, i);
    out.dq(k) = window.dq(0, i);
  }
  out.kp = kp_;
  out.kd = kd_;
  out.tau.setZero();
}

static_assert(TrackingController<joint_pd_tracker<double>, double>);
static_assert(TrackingController<joint_pd_tracker<float>, float>);

}  // namespace wbwam::deploy
