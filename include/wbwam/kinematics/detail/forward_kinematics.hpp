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
  if constexpr (std::is_floating_point_v<Scalar>) {
    bool all_small = true;  // |q| <= 1e5 is false for NaN and ±inf: one branch-free pass in the common case
    for (Eigen::Index j = 0; j < q.size(); ++j) all_small &= std::abs(q.derived().coeff(j)) <= Scalar(1e5);
    if (all_small) [[likely]] return;
  }
  for (Eigen::Index j = 0; j < q.size(); ++j)
    WBWAM_CHECK(is_finite(q.derived().coeff(j)), "joint configuration q: expected finite values, got ",
                value_of(q.derived().coeff(j)), " for joint '", model.joint_name(int(j)), "'");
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

/// sin and cos of all joint angles of a generated model up front: for double, two joints per SSE2
/// polynomial evaluation, independent of the kinematic chain (so they overlap with it).
template <class Model, class ConfigVector, class Scalar = typename Model::scalar_type>
[[gnu::always_inline]] inline void joint_sin_cos(const ConfigVector& q, std::array<Scalar, std::size_t(Model::compile_time_nq)>& s,
                                                 std::array<Scalar, std::size_t(Model::compile_time_nq)>& c) {
  constexpr std::size_t n = std::size_t(Model::compile_time_nq);
  if constexpr (std::is_same_v<Scalar, double>) {
    bool in_range = true;
    for (std::size_t j = 0; j < n; ++j) in_range &= std::abs(q.coeff(Eigen::Index(j))) <= 1e5;
    if (in_range) [[likely]] {
      for (std::size_t j = 0; j + 1 < n; j += 2) {
        f64x2 sv, cv;
        sin_cos2(f64x2{q.coeff(Eigen::Index(j)), q.coeff(Eigen::Index(j + 1))}, sv, cv);
        s[j] = sv[0];
        s[j + 1] = sv[1];
        c[j] = cv[0];
        c[j + 1] = cv[1];
      }
      if constexpr (n % 2 == 1) sin_cos1(q.coeff(Eigen::Index(n - 1)), s[n - 1], c[n - 1]);
      return;
    }
  }
  for (std::size_t j = 0; j < n; ++j) sin_cos(q.coeff(Eigen::Index(j)), s[j], c[j]);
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

// --- Generated models: the placements are constexpr, so products skip exact zeros and ±1 -------

/// Compile-time weights of a generated placement: p, or column C of R (row-major in the spec).
template <class Spec, int J, bool Frame>
struct placement_p {
  static constexpr std::array<double, 3> value = Frame ? Spec::frames[std::size_t(J)].p : Spec::joints[std::size_t(J)].p;
};
template <class Spec, int J, bool Frame, int C>
struct placement_R_column {
  static constexpr std::array<double, 9> R = Frame ? Spec::frames[std::size_t(J)].R : Spec::joints[std::size_t(J)].R;
  static constexpr std::array<double, 3> value{R[std::size_t(C)], R[std::size_t(3 + C)], R[std::size_t(6 + C)]};
};

template <class W, int K, class Scalar>
[[gnu::always_inline]] inline Scalar weighted(const Scalar& a) {
  constexpr double w = W::value[std::size_t(K)];
  if constexpr (w == 1) return a;
  else if constexpr (w == -1) return Scalar(-a);
  else return Scalar(a * Scalar(w));
}

/// a0 w0 + a1 w1 + a2 w2 for constexpr weights; zero weights cost nothing.
template <class W, class Scalar>
[[gnu::always_inline]] inline Scalar const_dot(const Scalar& a0, const Scalar& a1, const Scalar& a2) {
  constexpr std::array<double, 3> w = W::value;
  if constexpr (w[0] != 0) {
    Scalar acc = weighted<W, 0>(a0);
    if constexpr (w[1] != 0) acc += weighted<W, 1>(a1);
    if constexpr (w[2] != 0) acc += weighted<W, 2>(a2);
    return acc;
  } else if constexpr (w[1] != 0) {
    Scalar acc = weighted<W, 1>(a1);
    if constexpr (w[2] != 0) acc += weighted<W, 2>(a2);
    return acc;
  } else if constexpr (w[2] != 0) {
    return weighted<W, 2>(a2);
  } else {
    return Scalar(0);
  }
}

/// out = X_root_parent · X_const for a constexpr placement (joint J or frame J of Spec).
template <class Spec, int J, bool Frame, bool RIdentity, class Scalar>
[[gnu::always_inline]] inline void compose_const(const transform<Scalar>& X, transform<Scalar>& out) {
  using P = placement_p<Spec, J, Frame>;
  for (int r = 0; r < 3; ++r) out.p(r) = X.p(r) + const_dot<P>(X.R(r, 0), X.R(r, 1), X.R(r, 2));
  if constexpr (RIdentity) {
    out.R = X.R;
  } else {
    for (int r = 0; r < 3; ++r) {
      out.R(r, 0) = const_dot<placement_R_column<Spec, J, Frame, 0>>(X.R(r, 0), X.R(r, 1), X.R(r, 2));
      out.R(r, 1) = const_dot<placement_R_column<Spec, J, Frame, 1>>(X.R(r, 0), X.R(r, 1), X.R(r, 2));
      out.R(r, 2) = const_dot<placement_R_column<Spec, J, Frame, 2>>(X.R(r, 0), X.R(r, 1), X.R(r, 2));
    }
  }
}

/// The body step of joint J of a generated model: everything but q is a compile-time fact.
template <int J, class Model, class Data, class SinCos>
[[gnu::always_inline]] inline void body_step_static(const Model& model, Data& data, const SinCos& s, const SinCos& c) {
  using Spec = typename Model::spec;
  constexpr joint_spec js = Spec::joints[std::size_t(J)];
  transform<typename Model::scalar_type>& X = data.X_root_body[std::size_t(J)];
  if constexpr (js.parent < 0) X = model.joint_placement(J);
  else compose_const<Spec, J, false, js.R_identity>(data.X_root_body[std::size_t(js.parent)], X);
  apply_joint_rotation_sc<js.axis>(X.R, model.joint_axis(J), s[std::size_t(J)], c[std::size_t(J)]);
}

template <class Model, class Data>
inline void frame_step_runtime(const Model& model, Data& data, int f) {
  const int b = model.frame_body(f);
  transform<typename Model::scalar_type>& X = data.X_root_frame[std::size_t(f)];
  if (b < 0) X = model.frame_placement(f);
  else compose_into(data.X_root_body[std::size_t(b)], model.frame_placement(f), X);
}

template <int F, class Model, class Data>
[[gnu::always_inline]] inline void frame_step_static(const Model& model, Data& data) {
  constexpr frame_spec fs = Model::spec::frames[std::size_t(F)];
  transform<typename Model::scalar_type>& X = data.X_root_frame[std::size_t(F)];
  if constexpr (fs.body < 0) X = model.frame_placement(F);
  else if constexpr (fs.identity) X = data.X_root_body[std::size_t(fs.body)];
  else compose_const<typename Model::spec, F, true, is_identity_rotation(fs.R)>(data.X_root_body[std::size_t(fs.body)], X);
}

template <class Model, class Data, class ConfigVector>
inline void forward_kinematics_all(const Model& model, Data& data, const ConfigVector& q) {
  if constexpr (CompileTimeKinematicModel<Model>) {
    std::array<typename Model::scalar_type, std::size_t(Model::compile_time_nq)> s, c;
    joint_sin_cos<Model>(q, s, c);
    [&]<std::size_t... I>(std::index_sequence<I...>) {
      (body_step_static<Model::compile_time_eval_order[I]>(model, data, s, c), ...);
    }(std::make_index_sequence<std::size_t(Model::compile_time_nq)>{});
    [&]<std::size_t... F>(std::index_sequence<F...>) {
      (frame_step_static<int(F)>(model, data), ...);
    }(std::make_index_sequence<std::size_t(Model::compile_time_n_frames)>{});
  } else {
    for (int j : model.eval_order()) body_step_runtime(model, data, j, q.coeff(j));
    for (int f = 0; f < model.n_frames(); ++f) frame_step_runtime(model, data, f);
  }
}

template <int J, bool Needed, class Model, class Data, class SinCos>
[[gnu::always_inline]] inline void body_step_static_if(const Model& model, Data& data, const SinCos& s, const SinCos& c) {
  if constexpr (Needed) body_step_static<J>(model, data, s, c);
}

template <class Model, class Data, class ConfigVector, class FrameSet>
inline void forward_kinematics_frames(const Model& model, Data& data, const ConfigVector& q, FrameSet) {
  std::array<typename Model::scalar_type, std::size_t(Model::compile_time_nq)> s, c;
  joint_sin_cos<Model>(q, s, c);
  [&]<std::size_t... I>(std::index_sequence<I...>) {
    (body_step_static_if<Model::compile_time_eval_order[I],
                         FrameSet::bodies[std::size_t(Model::compile_time_eval_order[I])]>(model, data, s, c),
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
    std::array<typename Model::scalar_type, std::size_t(Model::compile_time_nq)> s, c;
    joint_sin_cos<Model>(q, s, c);
    [&]<std::size_t... I>(std::index_sequence<I...>) {
      ((needed[std::size_t(Model::compile_time_eval_order[I])] ? body_step_static<Model::compile_time_eval_order[I]>(model, data, s, c)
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

template <KinematicModel Model>
frame_selection::frame_selection(const Model& model, std::span<const std::string> names) : bodies_(std::size_t(model.nq()), 0) {
  for (const std::string& n : names) ids_.push_back(model.frame_id(n));
  for (int f : ids_)
    for (int b = model.frame_body(f); b >= 0; b = model.parent(b)) bodies_[std::size_t(b)] = 1;
}

}  // namespace wbwam
