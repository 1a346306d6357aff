// SPDX-License-Identifier: BSD-3-Clause
// Damped least-squares inverse kinematics on the frame Jacobians (kinematics/jacobian.hpp) and the
// minimum-jerk task-space profile, for generating smooth demonstrations within joint limits
// (docs/kinematics.md "Inverse kinematics").
//
//   Damped least squares (Wampler 1986; Nakamura & Hanafusa 1986; Buss 2004, eq. 10):
//     e  = p* − p(q)                                   position error of the frame, root coordinates
//     Δq = J_vᵀ (J_v J_vᵀ + λ² I₃)⁻¹ e                  J_v: the 3 × nq position rows of J_f
//   columns of inactive joints, and of joints at a limit whose step would push further out, are
//   zeroed (clamping; the step is recomputed once without them); the step is scaled so that
//   max |Δq_j| ≤ max_step; q ← clamp(q + Δq, lower, upper).
//
//   Minimum jerk (Flash & Hogan 1985, J. Neurosci. 5(7), eq. 2): the path from p₀ to p₁ in time T
//   that minimises ∫ |d³p/dt³|² with zero velocity and acceleration at both ends:
//     p(t) = p₀ + (p₁ − p₀) s(τ),   s(τ) = 10τ³ − 15τ⁴ + 6τ⁵,   τ = t / T ∈ [0, 1]
//     s'(τ) = 30τ² − 60τ³ + 30τ⁴,   s''(τ) = 60τ − 180τ² + 120τ³.
#pragma once

#include <Eigen/Core>
#include <span>

#include "wbwam/config.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/kinematics/jacobian.hpp"

namespace wbwam {

/// s(τ), s'(τ), s''(τ) of the minimum-jerk profile; τ outside [0, 1] is clamped (s = 0 or 1, s' = s'' = 0
/// there). Throws wbwam::error for a non-finite τ.
struct minimum_jerk_sample {
  double s = 0, ds = 0, dds = 0;
};
inline minimum_jerk_sample minimum_jerk(double tau);

/// p₀ + (p₁ − p₀) s(τ).
inline Eigen::Vector3d minimum_jerk_point(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double tau);

struct dls_ik_options {
  double damping = 0.05;      ///< λ [m]: larger is steadier near singularities, slower to converge
  int max_iterations = 100;   ///< per call
  double tolerance = 1e-4;    ///< stop when |e| ≤ tolerance [m]
  double max_step = 0.1;      ///< largest joint change per iteration [rad]
};

struct dls_ik_result {
  double error = 0;      ///< |p* − p(q)| at the returned q [m]
  int iterations = 0;    ///< steps taken
  bool converged = false;
};

/// Moves `q` (nq, in/out) so that frame `frame`'s origin reaches `target` (root coordinates) by
/// damped least squares, never leaving [lower(j), upper(j)]. `active` (empty = all joints, else nq
/// entries of 0/1) selects the joints that may move. Forward kinematics of `data` is left at the
/// returned q. Throws wbwam::error for a bad frame id, a q of the wrong size or outside the limits,
/// non-finite input, a wrong `active` size, or options out of range (damping ≥ 0, iterations ≥ 1,
/// tolerance > 0, max_step > 0).
template <KinematicModel Model, class Q>
dls_ik_result dls_position_ik(const Model& model, typename Model::data_type& data, int frame,
                              const Eigen::Vector3d& target, Eigen::MatrixBase<Q>& q, const dls_ik_options& options = {},
                              std::span<const std::uint8_t> active = {});

}  // namespace wbwam

#include "wbwam/kinematics/detail/inverse_kinematics.hpp"
