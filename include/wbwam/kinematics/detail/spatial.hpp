// SPDX-License-Identifier: BSD-3-Clause
// Implementation of kinematics/spatial.hpp. Loops are written out element-wise so that every
// Scalar (double, float, AD, SIMD packets, strict test scalars) only needs + − × sin cos.
#pragma once

#include <cmath>

#include <Eigen/Core>

namespace wbwam::detail {

/// out = R_a · R_b (3×3), element-wise so no Eigen product traits are needed for exotic Scalars.
template <class Scalar>
[[gnu::always_inline]] inline void mat3_mul(const matrix3<Scalar>& a, const matrix3<Scalar>& b, matrix3<Scalar>& out) {
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) out(r, c) = a(r, 0) * b(0, c) + a(r, 1) * b(1, c) + a(r, 2) * b(2, c);
}

/// out = R · v.
template <class Scalar>
[[gnu::always_inline]] inline void mat3_vec(const matrix3<Scalar>& R, const vector3<Scalar>& v, vector3<Scalar>& out) {
  for (int r = 0; r < 3; ++r) out(r) = R(r, 0) * v(0) + R(r, 1) * v(1) + R(r, 2) * v(2);
}

/// out = X_a · X_b. `out` must not alias either input.
template <class Scalar>
[[gnu::always_inline]] inline void compose_into(const transform<Scalar>& a, const transform<Scalar>& b, transform<Scalar>& out) {
  mat3_mul(a.R, b.R, out.R);
  mat3_vec(a.R, b.p, out.p);
  out.p += a.p;
}

template <class Scalar>
inline transform<Scalar> inverse(const transform<Scalar>& X) {
  transform<Scalar> out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.R(r, c) = X.R(c, r);
  for (int r = 0; r < 3; ++r) out.p(r) = -(out.R(r, 0) * X.p(0) + out.R(r, 1) * X.p(1) + out.R(r, 2) * X.p(2));
  return out;
}

template <class Scalar>
inline vector3<Scalar> act(const transform<Scalar>& X, const vector3<Scalar>& x) {
  vector3<Scalar> out;
  mat3_vec(X.R, x, out);
  out += X.p;
  return out;
}

template <class Scalar>
inline matrix3<Scalar> rpy_to_rotation(const Scalar& roll, const Scalar& pitch, const Scalar& yaw) {
  using std::cos;
  using std::sin;
  const Scalar sr = sin(roll), cr = cos(roll);
  const Scalar sp = sin(pitch), cp = cos(pitch);
  const Scalar sy = sin(yaw), cy = cos(yaw);
  matrix3<Scalar> R;
  R(0, 0) = cy * cp;
  R(0, 1) = cy * sp * sr - sy * cr;
  R(0, 2) = cy * sp * cr + sy * sr;
  R(1, 0) = sy * cp;
  R(1, 1) = sy * sp * sr + cy * cr;
  R(1, 2) = sy * sp * cr - cy * sr;
  R(2, 0) = -sp;
  R(2, 1) = cp * sr;
  R(2, 2) = cp * cr;
  return R;
}

template <class Scalar>
inline matrix3<Scalar> rodrigues_sc(const vector3<Scalar>& a, const Scalar& s, const Scalar& c) {
  const Scalar t = Scalar(1) - c;
  matrix3<Scalar> R;
  R(0, 0) = c + t * a(0) * a(0);
  R(1, 1) = c + t * a(1) * a(1);
  R(2, 2) = c + t * a(2) * a(2);
  R(0, 1) = t * a(0) * a(1) - s * a(2);
  R(1, 0) = t * a(0) * a(1) + s * a(2);
  R(0, 2) = t * a(0) * a(2) + s * a(1);
  R(2, 0) = t * a(0) * a(2) - s * a(1);
  R(1, 2) = t * a(1) * a(2) - s * a(0);
  R(2, 1) = t * a(1) * a(2) + s * a(0);
  return R;
}

template <class Scalar>
inline matrix3<Scalar> rodrigues(const vector3<Scalar>& a, const Scalar& angle) {
  using std::cos;
  using std::sin;
  return rodrigues_sc(a, Scalar(sin(angle)), Scalar(cos(angle)));
}

/// R ← R · Rot(K, θ) given s = sin θ, c = cos θ. Rotating about −a by θ is rotating about a by −θ.
template <axis_kind K, class Scalar>
[[gnu::always_inline]] inline void right_multiply_axis_rotation(matrix3<Scalar>& R, const Scalar& s_in, const Scalar& c) {
  constexpr bool negative = K == axis_kind::neg_x || K == axis_kind::neg_y || K == axis_kind::neg_z;
  const Scalar s = negative ? Scalar(-s_in) : s_in;
  // Rot_x: col1' = c col1 + s col2, col2' = c col2 − s col1 (and cyclically for y, z).
  constexpr int i = (K == axis_kind::x || K == axis_kind::neg_x) ? 1 : (K == axis_kind::y || K == axis_kind::neg_y) ? 2 : 0;
  constexpr int k = (K == axis_kind::x || K == axis_kind::neg_x) ? 2 : (K == axis_kind::y || K == axis_kind::neg_y) ? 0 : 1;
  for (int r = 0; r < 3; ++r) {
    const Scalar a = R(r, i);
    const Scalar b = R(r, k);
    R(r, i) = c * a + s * b;
    R(r, k) = c * b - s * a;
  }
}

/// The joint axis expressed in the world: ω = R · a, for a compile-time axis kind.
template <axis_kind K, class Scalar>
[[gnu::always_inline]] inline void axis_in_parent(const matrix3<Scalar>& R, const vector3<Scalar>& general_axis, vector3<Scalar>& out) {
  if constexpr (K == axis_kind::x) out = R.col(0);
  else if constexpr (K == axis_kind::y) out = R.col(1);
  else if constexpr (K == axis_kind::z) out = R.col(2);
  else if constexpr (K == axis_kind::neg_x) out = -R.col(0);
  else if constexpr (K == axis_kind::neg_y) out = -R.col(1);
  else if constexpr (K == axis_kind::neg_z) out = -R.col(2);
  else mat3_vec(R, general_axis, out);
}

inline Eigen::Vector4d quaternion_wxyz(const Eigen::Matrix3d& R) {
  Eigen::Vector4d q;
  const double tr = R(0, 0) + R(1, 1) + R(2, 2);
  if (tr > 0) {
    const double s = std::sqrt(tr + 1.0) * 2;
    q << 0.25 * s, (R(2, 1) - R(1, 2)) / s, (R(0, 2) - R(2, 0)) / s, (R(1, 0) - R(0, 1)) / s;
  } else if (R(0, 0) > R(1, 1) && R(0, 0) > R(2, 2)) {
    const double s = std::sqrt(1.0 + R(0, 0) - R(1, 1) - R(2, 2)) * 2;
    q << (R(2, 1) - R(1, 2)) / s, 0.25 * s, (R(0, 1) + R(1, 0)) / s, (R(0, 2) + R(2, 0)) / s;
  } else if (R(1, 1) > R(2, 2)) {
    const double s = std::sqrt(1.0 + R(1, 1) - R(0, 0) - R(2, 2)) * 2;
    q << (R(0, 2) - R(2, 0)) / s, (R(0, 1) + R(1, 0)) / s, 0.25 * s, (R(1, 2) + R(2, 1)) / s;
  } else {
    const double s = std::sqrt(1.0 + R(2, 2) - R(0, 0) - R(1, 1)) * 2;
    q << (R(1, 0) - R(0, 1)) / s, (R(0, 2) + R(2, 0)) / s, (R(1, 2) + R(2, 1)) / s, 0.25 * s;
  }
  if (q(0) < 0) q = -q;
  return q / q.norm();
}

}  // namespace wbwam::detail
