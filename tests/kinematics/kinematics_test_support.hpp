// SPDX-License-Identifier: BSD-3-Clause
// Shared helpers of the kinematics tests: a strict scalar (no implicit conversion to double, NaN when
// default-constructed) and random configurations within limits from a seeded wbwam::pcg32.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <limits>
#include <ostream>

#include <Eigen/Core>

#include "wbwam/core/random.hpp"
#include "wbwam/kinematics.hpp"

namespace kin_test {

/// A scalar that only offers what generic code may use: explicit construction from double, + − × /,
/// sin/cos/sqrt through ADL and `.value()`. No conversion to double, no comparison operators.
class strict {
 public:
  strict() = default;
  explicit strict(double v) : v_(v) {}
  double value() const { return v_; }
  friend strict operator+(strict a, strict b) { return strict(a.v_ + b.v_); }
  friend strict operator-(strict a, strict b) { return strict(a.v_ - b.v_); }
  friend strict operator*(strict a, strict b) { return strict(a.v_ * b.v_); }
  friend strict operator/(strict a, strict b) { return strict(a.v_ / b.v_); }
  friend strict operator-(strict a) { return strict(-a.v_); }
  strict& operator+=(strict b) { v_ += b.v_; return *this; }
  strict& operator-=(strict b) { v_ -= b.v_; return *this; }
  strict& operator*=(strict b) { v_ *= b.v_; return *this; }
  friend strict sin(strict a) { return strict(std::sin(a.v_)); }
  friend strict cos(strict a) { return strict(std::cos(a.v_)); }
  friend strict sqrt(strict a) { return strict(std::sqrt(a.v_)); }

 private:
  double v_ = std::numeric_limits<double>::quiet_NaN();  // uninitialized use shows up as NaN
};

template <std::uniform_random_bit_generator G, wbwam::KinematicModel M>
Eigen::VectorXd random_configuration(const M& model, G& g) {
  Eigen::VectorXd q(model.nq());
  for (int j = 0; j < model.nq(); ++j) {
    const double lo = std::isfinite(model.lower(j)) ? model.lower(j) : -3.14159;
    const double hi = std::isfinite(model.upper(j)) ? model.upper(j) : 3.14159;
    q(j) = wbwam::uniform(g, lo, hi);
  }
  return q;
}

/// ‖R − R_ref‖_max and ‖p − p_ref‖_max.
inline double max_abs_diff(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) { return (a - b).cwiseAbs().maxCoeff(); }
inline double max_abs_diff(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return (a - b).cwiseAbs().maxCoeff(); }


/// One row of a robot-models.md §9 table: a frame's position and quaternion (w, x, y, z) in the root frame.
struct ref_pose {
  const char* frame;
  double x, y, z, qw, qx, qy, qz;
};

/// The tables print 6 decimals: half a unit of the last digit of rounding, plus 1e-6.
inline constexpr double ref_pose_tolerance = 1e-6 + 0.5e-6;

/// FK of `model` with every joint at `q_all` reproduces each row of `table`.
template <class Model, std::size_t N>
void expect_poses(const Model& model, double q_all, const ref_pose (&table)[N], const std::string& what) {
  typename Model::data_type data(model);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(model.nq(), q_all);
  wbwam::forward_kinematics(model, data, q);
  for (const ref_pose& r : table) {
    SCOPED_TRACE(what + " frame " + r.frame);
    const wbwam::transform<double>& X = wbwam::frame_pose(model, data, model.frame_id(r.frame));
    const Eigen::Vector4d quat = wbwam::rotation_to_quaternion_wxyz(X.R);
    constexpr double tol = ref_pose_tolerance;
    EXPECT_NEAR(X.p(0), r.x, tol);
    EXPECT_NEAR(X.p(1), r.y, tol);
    EXPECT_NEAR(X.p(2), r.z, tol);
    EXPECT_NEAR(quat(0), r.qw, tol);
    EXPECT_NEAR(quat(1), r.qx, tol);
    EXPECT_NEAR(quat(2), r.qy, tol);
    EXPECT_NEAR(quat(3), r.qz, tol);
  }
}

}  // namespace kin_test

namespace Eigen {
template <>
struct NumTraits<kin_test::strict> : GenericNumTraits<double> {
  using Real = kin_test::strict;
  using NonInteger = kin_test::strict;
  using Nested = kin_test::strict;
  using Literal = kin_test::strict;
  static constexpr int IsComplex = 0;
  static constexpr int IsInteger = 0;
  static constexpr int IsSigned = 1;
  static constexpr int RequireInitialization = 1;
  static constexpr int ReadCost = 1;
  static constexpr int AddCost = 1;
  static constexpr int MulCost = 1;
};
}  // namespace Eigen
