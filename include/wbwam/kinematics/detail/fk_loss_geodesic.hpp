// SPDX-License-Identifier: BSD-3-Clause
// The squared SO(3) geodesic angle of the FK loss and its derivative (implementation).
#pragma once

#include <cmath>

#include "wbwam/kinematics/spatial.hpp"

namespace wbwam::detail {

/// vee(M − Mᵀ) = (M21 − M12, M02 − M20, M10 − M01) = 2 sin θ · axis for a rotation M.
template <class Scalar>
vector3<Scalar> skew_vee(const matrix3<Scalar>& M) {
  vector3<Scalar> k;
  k(0) = M(2, 1) - M(1, 2);
  k(1) = M(0, 2) - M(2, 0);
  k(2) = M(1, 0) - M(0, 1);
  return k;
}

/// θ and its sine/cosine pair for the relative rotation M (atan2 form, finite at identity).
template <class Scalar>
Scalar geodesic_angle(const matrix3<Scalar>& M, vector3<Scalar>& k, Scalar& k_norm) {
  using std::atan2;
  using std::sqrt;
  k = skew_vee(M);
  k_norm = sqrt(k.squaredNorm());
  const Scalar sine = Scalar(0.5) * k_norm;
  const Scalar cosine = Scalar(0.5) * (M(0, 0) + M(1, 1) + M(2, 2) - Scalar(1));
  return atan2(sine, cosine);
}

/// θ² for M = R̂ᵀR, and ∂θ²/∂δ (R̂ ← exp([δ]×)R̂) = −2·Log(R R̂ᵀ) in one evaluation: since
/// R R̂ᵀ = R̂ M R̂ᵀ, its angle is θ and its axis vector vee(E − Eᵀ) = R̂ · vee(M − Mᵀ).
template <class Scalar>
Scalar geodesic_squared_and_gradient(const matrix3<Scalar>& R_hat, const matrix3<Scalar>& R, vector3<Scalar>& gradient) {
  const matrix3<Scalar> M = R_hat.transpose() * R;
  vector3<Scalar> k;
  Scalar k_norm;
  const Scalar theta = geodesic_angle(M, k, k_norm);
  if (value_of(k_norm) > 0) {
    const Scalar factor = Scalar(-2) * theta / k_norm;
    gradient.noalias() = R_hat * (factor * k);
  } else {
    gradient.setZero();
  }
  return theta * theta;
}

}  // namespace wbwam::detail
