// SPDX-License-Identifier: BSD-3-Clause
// Implementation of kinematics/inverse_kinematics.hpp.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace wbwam {

inline minimum_jerk_sample minimum_jerk(double tau) {
  WBWAM_CHECK(std::isfinite(tau), "minimum_jerk: expected a finite tau, got ", tau);
  if (tau <= 0) return {0, 0, 0};
  if (tau >= 1) return {1, 0, 0};
  const double t2 = tau * tau, t3 = t2 * tau;
  return {t3 * (10 - 15 * tau + 6 * t2), 30 * t2 * (1 - 2 * tau + t2), 60 * tau - 180 * t2 + 120 * t3};
}

inline Eigen::Vector3d minimum_jerk_point(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double tau) {
  return p0 + (p1 - p0) * minimum_jerk(tau).s;
}

template <KinematicModel Model, class Q>
dls_ik_result dls_position_ik(const Model& model, typename Model::data_type& data, int frame,
                              const Eigen::Vector3d& target, Eigen::MatrixBase<Q>& q, const dls_ik_options& o,
                              std::span<const std::uint8_t> active) {
  const int nq = model.nq();
  WBWAM_CHECK(frame >= 0 && frame < model.n_frames(), "dls_position_ik: expected a frame id in [0, ", model.n_frames(),
              "), got ", frame);
  WBWAM_CHECK_SIZE(q.size(), Eigen::Index(nq), "dls_position_ik: q");
  WBWAM_CHECK(active.empty() || active.size() == static_cast<std::size_t>(nq), "dls_position_ik: expected ", nq,
              " entries of 'active' (or none), got ", active.size());
  WBWAM_CHECK(std::isfinite(o.damping) && o.damping >= 0 && o.max_iterations >= 1 && std::isfinite(o.tolerance) &&
                  o.tolerance > 0 && std::isfinite(o.max_step) && o.max_step > 0,
              "dls_position_ik: expected damping >= 0, max_iterations >= 1, tolerance > 0, max_step > 0, got ",
              o.damping, ", ", o.max_iterations, ", ", o.tolerance, ", ", o.max_step);
  WBWAM_CHECK(target.allFinite(), "dls_position_ik: expected a finite target, got (", target.x(), ", ", target.y(),
              ", ", target.z(), ")");
  for (int j = 0; j < nq; ++j) {
    const double v = static_cast<double>(q(j));
    WBWAM_CHECK(std::isfinite(v) && v >= model.lower(j) && v <= model.upper(j), "dls_position_ik: joint ", j, " ('",
                model.joint_name(j), "') = ", v, " is outside its limits [", model.lower(j), ", ", model.upper(j),
                "] or not finite");
  }
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, nq);
  Eigen::Matrix<double, 3, Eigen::Dynamic> Jv(3, nq);
  Eigen::VectorXd dq(nq);
  std::vector<std::uint8_t> free(static_cast<std::size_t>(nq));
  const double l2 = o.damping * o.damping;
  dls_ik_result r;
  for (;;) {
    forward_kinematics(model, data, q);
    const auto& X = frame_pose(model, data, frame);
    const Eigen::Vector3d e = target - X.p.template cast<double>();
    r.error = e.norm();
    if (r.error <= o.tolerance) {
      r.converged = true;
      return r;
    }
    if (r.iterations == o.max_iterations) return r;
    frame_jacobian(model, data, frame, J);
    for (int j = 0; j < nq; ++j) free[std::size_t(j)] = active.empty() ? 1 : active[std::size_t(j)];
    for (int pass = 0; pass < 2; ++pass) {
      for (int j = 0; j < nq; ++j) {
        if (free[std::size_t(j)])
          Jv.col(j) = J.col(j).template head<3>();
        else
          Jv.col(j).setZero();
      }
      const Eigen::Matrix3d A = Jv * Jv.transpose() + l2 * Eigen::Matrix3d::Identity();
      dq = Jv.transpose() * A.ldlt().solve(e);
      bool blocked = false;  // a joint at a limit that the step pushes further out
      for (int j = 0; j < nq; ++j) {
        const double v = static_cast<double>(q(j));
        if (free[std::size_t(j)] && ((v <= model.lower(j) && dq(j) < 0) || (v >= model.upper(j) && dq(j) > 0))) {
          free[std::size_t(j)] = 0;
          blocked = true;
        }
      }
      if (!blocked) break;
    }
    const double m = dq.cwiseAbs().maxCoeff();
    if (m > o.max_step) dq *= o.max_step / m;
    for (int j = 0; j < nq; ++j)
      q(j) = static_cast<typename Q::Scalar>(std::clamp(static_cast<double>(q(j)) + dq(j), model.lower(j), model.upper(j)));
    ++r.iterations;
  }
}

}  // namespace wbwam
