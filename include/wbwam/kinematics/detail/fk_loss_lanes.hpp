// SPDX-License-Identifier: BSD-3-Clause
// The FK loss over simd<W> lanes (W = fk_loss_lane_width) for generated (compile-time) double
// models: W consecutive chunk steps of one sample share one FK evaluation (kinematics/simd.hpp),
// one error pass and one reverse pass, all on packets (sqrt and atan2 included). Same math as the
// scalar path in fk_loss_impl.hpp.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <type_traits>

#include "wbwam/kinematics/model.hpp"
#include "wbwam/kinematics/simd.hpp"

namespace wbwam::detail {

/// Lanes per FK evaluation: one AVX-512 vector, else four steps (one AVX2 vector, two SSE2 ones).
inline constexpr std::size_t fk_loss_lane_width = native_lanes >= 8 ? 8 : 4;

template <class Model>
inline constexpr bool fk_loss_use_lanes = [] {
  if constexpr (CompileTimeKinematicModel<Model>) return std::is_same_v<typename Model::scalar_type, double>;
  else return false;
}();

/// Workspace of the lane path (empty unless Model is a generated double model).
template <class Model, bool = fk_loss_use_lanes<Model>>
struct fk_loss_lanes {
  explicit fk_loss_lanes(const Model&) {}
};

template <class Model>
struct fk_loss_lanes<Model, true> {
  using lane = simd<fk_loss_lane_width>;
  using lane_model = static_model<typename Model::spec, lane>;
  static constexpr std::size_t nq = std::size_t(Model::compile_time_nq);

  explicit fk_loss_lanes(const Model&) : predicted(model), target(model) {}

  lane_model model;
  typename lane_model::data_type predicted, target;
  Eigen::Matrix<lane, Model::compile_time_nq, 1> q_hat, q;
  std::array<vector3<lane>, nq> force, moment;
  std::array<lane, nq> dq;
};

/// 3-vector and 3×3 helpers on lanes (explicit loops: no Eigen product machinery on packets).
template <class S>
inline vector3<S> lane_cross(const vector3<S>& a, const vector3<S>& b) {
  vector3<S> c;
  c(0) = a(1) * b(2) - a(2) * b(1);
  c(1) = a(2) * b(0) - a(0) * b(2);
  c(2) = a(0) * b(1) - a(1) * b(0);
  return c;
}
template <class S>
inline S lane_dot(const vector3<S>& a, const vector3<S>& b) {
  return a(0) * b(0) + a(1) * b(1) + a(2) * b(2);
}
template <class S>
inline vector3<S> lane_mat_vec(const matrix3<S>& R, const vector3<S>& v) {
  vector3<S> out;
  for (int r = 0; r < 3; ++r) out(r) = R(r, 0) * v(0) + R(r, 1) * v(1) + R(r, 2) * v(2);
  return out;
}
/// (R̂ᵀ R)(r, c) = Σ_k R̂(k, r) R(k, c).
template <class S>
inline matrix3<S> lane_transpose_mul(const matrix3<S>& A, const matrix3<S>& B) {
  matrix3<S> out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(r, c) = A(0, r) * B(0, c) + A(1, r) * B(1, c) + A(2, r) * B(2, c);
  return out;
}

/// atan2(y, x) for y >= 0 on one double: the lane kernel of detail/simd.hpp (atan2_nonnegative_v).
inline double atan2_nonnegative(double y, double x) {
  return atan2_nonnegative_v<2>(f64x2{y, y}, f64x2{x, x})[0];
}

}  // namespace wbwam::detail
