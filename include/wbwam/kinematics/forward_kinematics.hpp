// SPDX-License-Identifier: BSD-3-Clause
// Forward kinematics (free functions over Model + Data, Pinocchio style): the pose of every body and
// frame in the root frame, or only of a selected set of frames (compile-time or run-time list),
// evaluating only the joints those frames depend on. No heap allocation in any of these calls.
#pragma once

#include <array>
#include <cmath>
#include <type_traits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "wbwam/config.hpp"
#include "wbwam/core/fixed_string.hpp"
#include "wbwam/core/scalar.hpp"
#include "wbwam/kinematics/detail/simd.hpp"
#include "wbwam/kinematics/model.hpp"

namespace wbwam {

/// sin and cos of one joint angle. Generic Scalars call unqualified sin/cos (AD types are found by
/// ADL); SIMD packets overload it (kinematics/simd.hpp). For double, the branch-free polynomial of
/// detail/simd.hpp (a few ulp for |x| ≤ 1e5, no libm call) is used, as on the SIMD lanes.
template <class Scalar>
[[gnu::always_inline]] inline void sin_cos(const Scalar& x, Scalar& s, Scalar& c) {
  if constexpr (std::is_same_v<Scalar, double>) {
    if (std::abs(x) <= 1e5) [[likely]] {
      detail::sin_cos1(x, s, c);
      return;
    }
  }
  using std::cos;
  using std::sin;
  s = sin(x);
  c = cos(x);
}

/// A compile-time list of frames (link names) of a generated model, checked at compile time:
/// `frame_set<robots::g1_29dof_rev_1_0_spec, "torso_link", "left_knee_link">`.
/// `ids[k]` is the frame index of the k-th name; `bodies[j]` is true when a selected frame
/// depends on body j (the union of the frames' root-to-body chains).
template <ModelSpec Spec, fixed_string... Names>
struct frame_set {
  using spec = Spec;
  static constexpr std::size_t size = sizeof...(Names);
  static constexpr std::array<int, size> ids{detail::spec_frame_index<Spec>(Names.view())...};
  static_assert(((detail::spec_frame_index<Spec>(Names.view()) >= 0) && ...),
                "frame_set: every name must be a frame (link name) of the model");
  static constexpr std::array<bool, Spec::joints.size()> bodies = detail::needed_bodies<Spec>(ids);
};

/// A run-time list of frames of any model, resolved up front (throws wbwam::error for an unknown
/// name); then reusable in allocation-free forward_kinematics calls.
class frame_selection {
 public:
  template <KinematicModel Model>
  frame_selection(const Model& model, std::span<const std::string_view> names);
  template <KinematicModel Model>
  frame_selection(const Model& model, std::span<const std::string> names);
  template <KinematicModel Model>
  frame_selection(const Model& model, std::span<const int> frame_ids);
  std::span<const int> ids() const { return ids_; }
  /// bodies()[j] != 0 when a selected frame depends on body j.
  std::span<const char> bodies() const { return bodies_; }

 private:
  std::vector<int> ids_;
  std::vector<char> bodies_;
};

}  // namespace wbwam

#include "wbwam/kinematics/detail/forward_kinematics.hpp"

namespace wbwam {

/// Forward kinematics of every body and frame:
///   X_root_body[j] = X_root_body[parent(j)] · X_parent_joint(j) · Rot(a_j, q_j),
///   X_root_frame[f] = X_root_body[body(f)] · X_body_frame(f).
/// @param q  nq joint angles in the model's joint order (URDF document order = SDK order for the G1),
///           Scalar = the model's scalar. Throws wbwam::error for a wrong size or a non-finite entry.
template <KinematicModel Model, class ConfigVector>
void forward_kinematics(const Model& model, typename Model::data_type& data, const Eigen::MatrixBase<ConfigVector>& q) {
  detail::check_configuration(model, q);
  detail::forward_kinematics_all(model, data, q.derived());
}

/// Forward kinematics of a compile-time frame list only: bodies outside the frames' chains are not
/// evaluated (their data is left as it was); data.X_root_frame[f] is valid for f in Frames::ids.
template <CompileTimeKinematicModel Model, class ConfigVector, ModelSpec Spec, fixed_string... Names>
void forward_kinematics(const Model& model, typename Model::data_type& data, const Eigen::MatrixBase<ConfigVector>& q,
                        frame_set<Spec, Names...> frames) {
  static_assert(std::is_same_v<Spec, typename Model::spec>, "forward_kinematics: the frame_set belongs to another model");
  detail::check_configuration(model, q);
  detail::forward_kinematics_frames(model, data, q.derived(), frames);
}

/// Forward kinematics of a run-time frame selection only (same contract as the compile-time list).
template <KinematicModel Model, class ConfigVector>
void forward_kinematics(const Model& model, typename Model::data_type& data, const Eigen::MatrixBase<ConfigVector>& q,
                        const frame_selection& frames) {
  detail::check_configuration(model, q);
  WBWAM_CHECK_SIZE(Eigen::Index(frames.bodies().size()), Eigen::Index(model.nq()), "frame_selection body count");
  detail::forward_kinematics_selected(model, data, q.derived(), frames);
}

/// The pose X_root_frame of one frame after forward_kinematics.
template <KinematicModel Model>
const transform<typename Model::scalar_type>& frame_pose(const Model& model, const typename Model::data_type& data, int frame) {
  WBWAM_CHECK(frame >= 0 && frame < model.n_frames(), "frame id: expected 0 <= id < ", model.n_frames(), ", got ", frame);
  return data.X_root_frame[std::size_t(frame)];
}

}  // namespace wbwam
