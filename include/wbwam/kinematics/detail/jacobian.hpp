// SPDX-License-Identifier: BSD-3-Clause
// Implementation of kinematics/jacobian.hpp.
#pragma once

#include <utility>

#include "wbwam/kinematics/detail/spatial.hpp"

namespace wbwam::detail {

template <class Model, class Derived>
inline void check_jacobian_shape(const Model& model, const Eigen::MatrixBase<Derived>& J) {
  static_assert(std::is_same_v<typename Derived::Scalar, typename Model::scalar_type>,
                "frame_jacobian: J must have the model's Scalar");
  WBWAM_CHECK(J.rows() == 6 && J.cols() == model.nq(), "frame_jacobian: expected J of 6 x ", model.nq(), ", got ",
              J.rows(), " x ", J.cols());
}

/// One column: ω = R_root_j a_j, v = ω × (p_f − p_j).
template <axis_kind K, class Model, class Data, class Derived>
inline void jacobian_column(const Model& model, const Data& data, int j, const vector3<typename Model::scalar_type>& p_f,
                            Derived& J) {
  using Scalar = typename Model::scalar_type;
  const transform<Scalar>& X = data.X_root_body[std::size_t(j)];
  vector3<Scalar> w;
  axis_in_parent<K>(X.R, model.joint_axis(j), w);
  const Scalar dx = p_f(0) - X.p(0), dy = p_f(1) - X.p(1), dz = p_f(2) - X.p(2);
  J(0, j) = w(1) * dz - w(2) * dy;
  J(1, j) = w(2) * dx - w(0) * dz;
  J(2, j) = w(0) * dy - w(1) * dx;
  J(3, j) = w(0);
  J(4, j) = w(1);
  J(5, j) = w(2);
}

template <class Model, class Data, class Derived>
inline void frame_jacobian_runtime(const Model& model, const Data& data, int frame, Derived& J) {
  using Scalar = typename Model::scalar_type;
  J.setConstant(Scalar(0));
  const int b = model.frame_body(frame);
  if (b < 0) return;
  const vector3<Scalar>& p_f = data.X_root_frame[std::size_t(frame)].p;
  for (int j : model.chain(b)) {
    switch (model.joint_axis_kind(j)) {
      case axis_kind::x: jacobian_column<axis_kind::x>(model, data, j, p_f, J); break;
      case axis_kind::y: jacobian_column<axis_kind::y>(model, data, j, p_f, J); break;
      case axis_kind::z: jacobian_column<axis_kind::z>(model, data, j, p_f, J); break;
      case axis_kind::neg_x: jacobian_column<axis_kind::neg_x>(model, data, j, p_f, J); break;
      case axis_kind::neg_y: jacobian_column<axis_kind::neg_y>(model, data, j, p_f, J); break;
      case axis_kind::neg_z: jacobian_column<axis_kind::neg_z>(model, data, j, p_f, J); break;
      case axis_kind::general: jacobian_column<axis_kind::general>(model, data, j, p_f, J); break;
    }
  }
}

template <int F, class Model, class Data, class Derived>
inline void frame_jacobian_static(const Model& model, const Data& data, Derived& J) {
  using Scalar = typename Model::scalar_type;
  using Spec = typename Model::spec;
  J.setConstant(Scalar(0));
  constexpr int b = Spec::frames[std::size_t(F)].body;
  if constexpr (b >= 0) {
    const vector3<Scalar>& p_f = data.X_root_frame[std::size_t(F)].p;
    constexpr int length = Model::compile_time_chains.length[std::size_t(b)];
    [&]<std::size_t... K>(std::index_sequence<K...>) {
      (jacobian_column<Spec::joints[std::size_t(Model::compile_time_chains.ids[std::size_t(b)][K])].axis>(
           model, data, Model::compile_time_chains.ids[std::size_t(b)][K], p_f, J),
       ...);
    }(std::make_index_sequence<std::size_t(length)>{});
  }
}

}  // namespace wbwam::detail
