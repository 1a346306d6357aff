// SPDX-License-Identifier: BSD-3-Clause
// Implementation of kinematics/forward_kinematics.hpp: one body step per joint, unrolled at compile
// time for generated models (axis, identity placement and parent are template facts there) and
// dispatched on the axis kind at run time otherwise.
#pragma once

#include <array>
#include <type_traits>
#include <utility>

#include "wbwam/kinematics/detail/spatial.hpp"

namespace wbwam::detail {

constexpr bool is_identity_rotation(const std::array<double, 9>& R) {
  return R[0] == 1 && R[1] == 0 && R[2] == 0 && R[3] == 0 && R[4] == 1 && R[5] == 0 && R[6] == 0 && R[7] == 0 && R[8] == 1;
}

/// The finiteness check of q: names the first non-finite joint.
template <class Model, class ConfigVector>
[[gnu::cold, gnu::noinline]] void check_configuration_values(const Model& model, const Eigen::MatrixBase<ConfigVector>& q) {
  for (Eigen::Index j = 0; j < q.size(); ++j)
    WBWAM_CHECK(is_finite(q.derived().coeff(j)), "joint configuration q: expected finite values, got ",
                value_of(q.derived().coeff(j)), " for joint '", model.joint_name(int(j)), "'");
}

/// Compile-time double models check |q| <= 1e5 inside their vectorized sin/cos pass (the
/// non-finite case falls back to check_configuration_values there), so the scan here is skipped.
template <class Model>
inline constexpr bool checks_values_in_kernel = [] {
  if constexpr (CompileTimeKinematicModel<Model>) return std::is_same_v<typename Model::scalar_type, double>;
  else return false;
}();

template <class Model, class ConfigVector>
inline void check_configuration(const Model& model, const Eigen::MatrixBase<ConfigVector>& q) {
  using Scalar = typename Model::scalar_type;
  static_assert(std::is_same_v<typename ConfigVector::Scalar, Scalar>,
                "forward_kinematics: q must have the model's Scalar (cast the model with another Scalar)");
  static_assert(ConfigVector::ColsAtCompileTime == 1 || ConfigVector::RowsAtCompileTime == 1,
                "forward_kinematics: q must be a vector");
  if constexpr (CompileTimeKinematicModel<Model> && ConfigVector::SizeAtCompileTime != Eigen::Dynamic)
    static_assert(ConfigVector::SizeAtCompileTime == Model::compile_time_nq, "forward_kinematics: q has the wrong fixed size");
  WBWAM_CHECK_SIZE(q.size(), Eigen::Index(model.nq()), "joint configuration q size");
  if constexpr (checks_values_in_kernel<Model>) {
    return;
  } else {
    if constexpr (std::is_floating_point_v<Scalar>) {
      bool all_small = true;  // |q| <= 1e5 is false for NaN and ±inf: one branch-free pass in the common case
      for (Eigen::Index j = 0; j < q.size(); ++j) all_small &= std::abs(q.derived().coeff(j)) <= Scalar(1e5);
      if (all_small) [[likely]] return;
    }
    check_configuration_values(model, q);
  }
}

/// R ← R · Rot(K, q) given s = sin q, c = cos q; general axes use Rodrigues.
template <axis_kind K, class Scalar>
[[gnu::always_inline]] inline void apply_joint_rotation_sc(matrix3<Scalar>& R, const vector3<Scalar>& axis, const Scalar& s,
                                                           const Scalar& c) {
  if constexpr (K == axis_kind::general) {
    const matrix3<Scalar> R_joint = rodrigues_sc(axis, s, c);
    const matrix3<Scalar> R_in = R;
    mat3_mul(R_in, R_joint, R);
  } else {
    right_multiply_axis_rotation<K>(R, s, c);
  }
}

template <axis_kind K, class Scalar>
[[gnu::always_inline]] inline void apply_joint_rotation(matrix3<Scalar>& R, const vector3<Scalar>& axis, const Scalar& q) {
  Scalar s, c;
  sin_cos(q, s, c);
  apply_joint_rotation_sc<K>(R, axis, s, c);
}

/// X_root_body[j] = X_root_body[parent] · X_parent_joint · Rot(a_j, q_j).
template <axis_kind K, bool RootParent, bool RIdentity, class Model, class Data, class Scalar>
inline void body_step(const Model& model, Data& data, int j, int parent, const Scalar& qj) {
  const transform<Scalar>& X_pj = model.joint_placement(j);
  transform<Scalar>& X = data.X_root_body[std::size_t(j)];
  if constexpr (RootParent) {
    X = X_pj;
  } else {
    const transform<Scalar>& X_rp = data.X_root_body[std::size_t(parent)];
    mat3_vec(X_rp.R, X_pj.p, X.p);
    X.p += X_rp.p;
    if constexpr (RIdentity) X.R = X_rp.R;
    else mat3_mul(X_rp.R, X_pj.R, X.R);
  }
  apply_joint_rotation<K>(X.R, model.joint_axis(j), qj);
}

template <bool RootParent, class Model, class Data, class Scalar>
inline void body_step_runtime_axis(const Model& model, Data& data, int j, int parent, const Scalar& qj) {
  switch (model.joint_axis_kind(j)) {
    case axis_kind::x: body_step<axis_kind::x, RootParent, false>(model, data, j, parent, qj); break;
    case axis_kind::y: body_step<axis_kind::y, RootParent, false>(model, data, j, parent, qj); break;
    case axis_kind::z: body_step<axis_kind::z, RootParent, false>(model, data, j, parent, qj); break;
    case axis_kind::neg_x: body_step<axis_kind::neg_x, RootParent, false>(model, data, j, parent, qj); break;
    case axis_kind::neg_y: body_step<axis_kind::neg_y, RootParent, false>(model, data, j, parent, qj); break;
    case axis_kind::neg_z: body_step<axis_kind::neg_z, RootParent, false>(model, data, j, parent, qj); break;
    case axis_kind::general: body_step<axis_kind::general, RootParent, false>(model, data, j, parent, qj); break;
  }
}

template <class Model, class Data, class Scalar>
inline void body_step_runtime(const Model& model, Data& data, int j, const Scalar& qj) {
  const int parent = model.parent(j);
  if (parent < 0) body_step_runtime_axis<true>(model, data, j, parent, qj);
  else body_step_runtime_axis<false>(model, data, j, parent, qj);
}

}  // namespace wbwam::detail

#include "wbwam/kinematics/detail/fk_kernel.hpp"

namespace wbwam::detail {

template <class Model, class Data>
inline void frame_step_runtime(const Model& model, Data& data, int f) {
  const int b = model.frame_body(f);
  transform<typename Model::scalar_type>& X = data.X_root_frame[std::size_t(f)];
  if (b < 0) X = model.frame_placement(f);
  else compose_into(data.X_root_body[std::size_t(b)], model.frame_placement(f), X);
}

template <class Model, class Data, class ConfigVector>
inline void forward_kinematics_all(const Model& model, Data& data, const ConfigVector& q) {
  if constexpr (CompileTimeKinematicModel<Model>) {
    static_fk<every_frame<typename Model::spec>>(model, data, q);
  } else {
    for (int j : model.eval_order()) body_step_runtime(model, data, j, q.coeff(j));
    for (int f = 0; f < model.n_frames(); ++f) frame_step_runtime(model, data, f);
  }
}

template <class Model, class Data, class ConfigVector, class FrameSet>
inline void forward_kinematics_frames(const Model& model, Data& data, const ConfigVector& q, FrameSet) {
  static_fk<FrameSet>(model, data, q);
}

template <class Model, class Data, class ConfigVector>
inline void forward_kinematics_selected(const Model& model, Data& data, const ConfigVector& q, const frame_selection& sel) {
  const std::span<const char> needed = sel.bodies();
  if constexpr (CompileTimeKinematicModel<Model>) {
    static_fk_bodies(model, data, q, needed);
  } else {
    for (int j : model.eval_order())
      if (needed[std::size_t(j)]) body_step_runtime(model, data, j, q.coeff(j));
  }
  for (int f : sel.ids()) frame_step_runtime(model, data, f);
}

}  // namespace wbwam::detail

namespace wbwam {

template <KinematicModel Model>
frame_selection::frame_selection(const Model& model, std::span<const int> frame_ids)
    : ids_(frame_ids.begin(), frame_ids.end()), bodies_(std::size_t(model.nq()), 0) {
  for (int f : ids_) {
    WBWAM_CHECK(f >= 0 && f < model.n_frames(), "frame_selection: expected frame ids in [0, ", model.n_frames(), "), got ", f);
    for (int b = model.frame_body(f); b >= 0; b = model.parent(b)) bodies_[std::size_t(b)] = 1;
  }
}

template <KinematicModel Model>
frame_selection::frame_selection(const Model& model, std::span<const std::string_view> names)
    : bodies_(std::size_t(model.nq()), 0) {
  for (std::string_view n : names) ids_.push_back(model.frame_id(n));
  for (int f : ids_)
    for (int b = model.frame_body(f); b >= 0; b = model.parent(b)) bodies_[std::size_t(b)] = 1;
}

template <KinematicModel Model>
frame_selection::frame_selection(const Model& model, std::span<const std::string> names) : bodies_(std::size_t(model.nq()), 0) {
  for (const std::string& n : names) ids_.push_back(model.frame_id(n));
  for (int f : ids_)
    for (int b = model.frame_body(f); b >= 0; b = model.parent(b)) bodies_[std::size_t(b)] = 1;
}

}  // namespace wbwam
