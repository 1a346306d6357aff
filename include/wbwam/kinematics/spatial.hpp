// SPDX-License-Identifier: BSD-3-Clause
// Spatial types generic over Scalar: rigid transforms X_A_B = (R_A_B, p_A_B), roll-pitch-yaw,
// revolute-joint rotations with the axis known at compile time, Rodrigues for general axes.
#pragma once

#include <cstdint>

#include <Eigen/Core>

namespace wbwam {

template <class Scalar>
using vector3 = Eigen::Matrix<Scalar, 3, 1>;
template <class Scalar>
using matrix3 = Eigen::Matrix<Scalar, 3, 3>;

/// A rigid transform X_A_B: the pose of frame B in frame A. A point with coordinates x_B in B
/// has coordinates x_A = R x_B + p in A (Murray–Li–Sastry, eq. 2.19).
template <class Scalar>
struct transform {
  matrix3<Scalar> R;  ///< R_A_B, columns are B's axes in A
  vector3<Scalar> p;  ///< p_A_B, B's origin in A

  static transform identity() {
    transform X;
    X.R.setConstant(Scalar(0));
    X.R(0, 0) = Scalar(1);
    X.R(1, 1) = Scalar(1);
    X.R(2, 2) = Scalar(1);
    X.p.setConstant(Scalar(0));
    return X;
  }
};

/// The rotation axis of a revolute joint, as far as it is known at compile time. URDF axes along
/// ±x, ±y, ±z use a cheap specialized rotation; anything else is `general` (Rodrigues).
enum class axis_kind : std::uint8_t { x, y, z, neg_x, neg_y, neg_z, general };

/// ±x/±y/±z when (x, y, z) is exactly a signed unit basis vector, else `general`.
constexpr axis_kind classify_axis(double x, double y, double z) {
  if (y == 0 && z == 0 && (x == 1 || x == -1)) return x > 0 ? axis_kind::x : axis_kind::neg_x;
  if (x == 0 && z == 0 && (y == 1 || y == -1)) return y > 0 ? axis_kind::y : axis_kind::neg_y;
  if (x == 0 && y == 0 && (z == 1 || z == -1)) return z > 0 ? axis_kind::z : axis_kind::neg_z;
  return axis_kind::general;
}

}  // namespace wbwam

#include "wbwam/kinematics/detail/spatial.hpp"

namespace wbwam {

/// X_A_C = X_A_B · X_B_C:  R = R_AB R_BC,  p = R_AB p_BC + p_AB.
template <class Scalar>
transform<Scalar> compose(const transform<Scalar>& X_A_B, const transform<Scalar>& X_B_C) {
  transform<Scalar> X_A_C;
  detail::compose_into(X_A_B, X_B_C, X_A_C);
  return X_A_C;
}

/// X_B_A = X_A_B⁻¹:  R = R_ABᵀ,  p = −R_ABᵀ p_AB.
template <class Scalar>
transform<Scalar> inverse(const transform<Scalar>& X_A_B) {
  return detail::inverse(X_A_B);
}

/// x_A = X_A_B · x_B for a point.
template <class Scalar>
vector3<Scalar> act(const transform<Scalar>& X_A_B, const vector3<Scalar>& x_B) {
  return detail::act(X_A_B, x_B);
}

/// URDF roll-pitch-yaw (fixed axes x, y, z): R = Rz(yaw) · Ry(pitch) · Rx(roll).
template <class Scalar>
matrix3<Scalar> rpy_to_rotation(const Scalar& roll, const Scalar& pitch, const Scalar& yaw) {
  return detail::rpy_to_rotation(roll, pitch, yaw);
}

/// R(a, θ) = I + sin θ [a]× + (1 − cos θ) [a]×²  (Rodrigues) for a unit axis a.
template <class Scalar>
matrix3<Scalar> axis_angle_rotation(const vector3<Scalar>& axis, const Scalar& angle) {
  return detail::rodrigues(axis, angle);
}

/// R · Rot(K, θ) for an axis kind known at compile time (K ≠ general): 12 multiplies instead of 27.
template <axis_kind K, class Scalar>
matrix3<Scalar> rotate_about(const matrix3<Scalar>& R, const Scalar& angle) {
  static_assert(K != axis_kind::general, "rotate_about<general> needs the axis: use axis_angle_rotation");
  using std::cos;
  using std::sin;
  matrix3<Scalar> out = R;
  const Scalar s = sin(angle);
  const Scalar c = cos(angle);
  detail::right_multiply_axis_rotation<K>(out, s, c);
  return out;
}

/// Unit quaternion (w, x, y, z) of a rotation matrix with w ≥ 0 (Shepperd's method). Double-valued:
/// for printing and tests, never inside differentiated code.
inline Eigen::Vector4d rotation_to_quaternion_wxyz(const Eigen::Matrix3d& R) { return detail::quaternion_wxyz(R); }

}  // namespace wbwam
