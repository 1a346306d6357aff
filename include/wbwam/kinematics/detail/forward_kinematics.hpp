// SPDX-License-Identifier: BSD-3-Clause
// Implementation of kinematics/forward_kinematics.hpp: one body step per joint, unrolled at compile
// time for generated models (axis, identity placement and parent are template facts there) and
// dispatched on the axis kind at run time otherwise.
#pragma once

#include <type_traits>
#include <utility>

#include "wbwam/kinematics/detail/spatial.hpp"

namespace wbwam::detail {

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
  for (Eigen::Index j = 0; j < q.size(); ++j)
    WBWAM_CHECK(is_finite(q.derived().coeff(j)), "joint configuration q: expected finite values, got ",
                value_of(q.derived().coeff(j)), " for joint '", model.joint_name(int(j)), "'");
}

/// R ← R · Rot(K, q); general axes use Rodrigues.
template <axis_kind K, class Scalar>
inline void apply_joint_rotation(matrix3<Scalar>& R, const vector3<Scalar>& axis, const Scalar& q) {
  if constexpr (K == axis_kind::general) {
    const matrix3<Scalar> R_joint = rodrigues(axis, q);
    const matrix3<Scalar> R_in = R;
    mat3_mul(R_in, R_joint, R);
  } else {
    Scalar s, c;
    sin_cos(q, s, c);
    right_multiply_axis_rotation<K>(R, s, c);
  }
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

/// The body step of joint J of a generated model: everything but q is a compile-time fact.
template <int J, class Model, class Data, class ConfigVector>
inline void body_step_static(const Model& model, Data& data, const ConfigVector& q) {
  constexpr joint_spec js = Model::spec::joints[std::size_t(J)];
  body_step<js.axis, (js.parent < 0), js.R_identity>(model, data, J, js.parent, q.coeff(J));
}

template <class Model, class Data>
inline void frame_step_runtime(const Model& model, Data& data, int f) {
  const int b = model.frame_body(f);
  transform<typename Model::scalar_type>& X = data.X_root_frame[std::size_t(f)];
  if (b < 0) X = model.frame_placement(f);
  else compose_into(data.X_root_body[std::size_t(b)], model.frame_placement(f), X);
}

template <int F, class Model, class Data>
inline void frame_step_static(const Model& model, Data& data) {
  constexpr frame_spec fs = Model::spec::frames[std::size_t(F)];
  transform<typename Model::scalar_type>& X = data.X_root_frame[std::size_t(F)];
  if constexpr (fs.body < 0) X = model.frame_placement(F);
  else if constexpr (fs.identity) X = data.X_root_body[std::size_t(fs.body)];
  else compose_into(data.X_root_body[std::size_t(fs.body)], model.frame_placement(F), X);
}

template <class Model, class Data, class ConfigVector>
inline void forward_kinematics_all(const Model& model, Data& data, const ConfigVector& q) {
  if constexpr (CompileTimeKinematicModel<Model>) {
    [&]<std::size_t... I>(std::index_sequence<I...>) {
      (body_step_static<Model::compile_time_eval_order[I]>(model, data, q), ...);
    }(std::make_index_sequence<std::size_t(Model::compile_time_nq)>{});
    [&]<std::size_t... F>(std::index_sequence<F...>) {
      (frame_step_static<int(F)>(model, data), ...);
    }(std::make_index_sequence<std::size_t(Model::compile_time_n_frames)>{});
  } else {
    for (int j : model.eval_order()) body_step_runtime(model, data, j, q.coeff(j));
    for (int f = 0; f < model.n_frames(); ++f) frame_step_runtime(model, data, f);
  }
}

template <int J, bool Needed, class Model, class Data, class ConfigVector>
inline void body_step_static_if(const Model& model, Data& data, const ConfigVector& q) {
  if constexpr (Needed) body_step_static<J>(model, data, q);
}

template <class Model, class Data, class ConfigVector, class FrameSet>
inline void forward_kinematics_frames(const Model& model, Data& data, const ConfigVector& q, FrameSet) {
  [&]<std::size_t... I>(std::index_sequence<I...>) {
    (body_step_static_if<Model::compile_time_eval_order[I],
                         FrameSet::bodies[std::size_t(Model::compile_time_eval_order[I])]>(model, data, q),
     ...);
  }(std::make_index_sequence<std::size_t(Model::compile_time_nq)>{});
  [&]<std::size_t... K>(std::index_sequence<K...>) {
    (frame_step_static<FrameSet::ids[K]>(model, data), ...);
  }(std::make_index_sequence<FrameSet::size>{});
}

template <class Model, class Data, class ConfigVector>
inline void forward_kinematics_selected(const Model& model, Data& data, const ConfigVector& q, const frame_selection& sel) {
  const std::span<const char> needed = sel.bodies();
  if constexpr (CompileTimeKinematicModel<Model>) {
    [&]<std::size_t... I>(std::index_sequence<I...>) {
      ((needed[std::size_t(Model::compile_time_eval_order[I])] ? body_step_static<Model::compile_time_eval_order[I]>(model, data, q)
                                                                : void()),
       ...);
    }(std::make_index_sequence<std::size_t(Model::compile_time_nq)>{});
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

}  // namespace wbwam
