// SPDX-License-Identifier: BSD-3-Clause
// Assembling one 96-D WB-WAM action (or proprio state) row of g1_wuji_layout from robot quantities,
// and reading the absolute body joints back (flow-matching.md §b.3: "Body joints are IsaacLab order,
// stored as delta from the default standing pose"; the bridge's isaaclab_delta_to_qpos).
#pragma once

#include <Eigen/Core>

#include "wbwam/config.hpp"
#include "wbwam/layout/g1_wuji.hpp"
#include "wbwam/layout/joint_order.hpp"

namespace wbwam::g1 {

/// row = [Δq_body (IsaacLab) | root (roll, pitch, yaw rate) | left hand | right hand | 0 padding]
/// with Δq_body = q_sdk reordered to IsaacLab − the default pose. `q_sdk`: 29 absolute joint angles
/// in SDK order [rad]; `root`: 3; `left_hand`, `right_hand`: 20 each (URDF/SDK order) [rad]. `row`
/// is any Eigen vector of length 96 (a row of a [T, 96] chunk works). Allocation-free.
template <class Q, class Root, class Left, class Right, class Row>
void assemble_action(const Eigen::MatrixBase<Q>& q_sdk,
                     const Eigen::MatrixBase<Root>& root,
                     const Eigen::MatrixBase<Left>& left_hand,
                     const Eigen::MatrixBase<Right>& right_hand,
                     Eigen::MatrixBase<Row>&& row) {
  using L = g1_wuji_layout;
  using Scalar = typename Row::Scalar;
  WBWAM_CHECK_SIZE(q_sdk.size(), Eigen::Index(body_dof), "assemble_action body joints (SDK order)");
  WBWAM_CHECK_SIZE(root.size(), Eigen::Index(L::size<"root">), "assemble_action root (roll, pitch, yaw rate)");
  WBWAM_CHECK_SIZE(left_hand.size(), Eigen::Index(L::size<"left_hand">), "assemble_action left hand");
  WBWAM_CHECK_SIZE(right_hand.size(), Eigen::Index(L::size<"right_hand">), "assemble_action right hand");
  WBWAM_CHECK_SIZE(row.size(), Eigen::Index(L::dim), "assemble_action row width");
  auto& r = row.derived();
  for (std::size_t i = 0; i < body_dof; ++i)
    r(Eigen::Index(L::offset<"body"> + i)) =
        Scalar(q_sdk.derived()(isaaclab_from_sdk[i]) - default_pose_sdk[std::size_t(isaaclab_from_sdk[i])]);
  for (std::size_t k = 0; k < L::size<"root">; ++k)
    r(Eigen::Index(L::offset<"root"> + k)) = Scalar(root.derived()(Eigen::Index(k)));
  for (std::size_t k = 0; k < L::size<"left_hand">; ++k)
    r(Eigen::Index(L::offset<"left_hand"> + k)) = Scalar(left_hand.derived()(Eigen::Index(k)));
  for (std::size_t k = 0; k < L::size<"right_hand">; ++k)
    r(Eigen::Index(L::offset<"right_hand"> + k)) = Scalar(right_hand.derived()(Eigen::Index(k)));
  for (std::size_t d = L::semantic_dim; d < L::dim; ++d) r(Eigen::Index(d)) = Scalar(0);
}

/// The same without hands (a body-only source such as motion capture): the hand dims are written 0;
/// mark them invalid in the action mask (masking/mask_builder.hpp, g1_source::text_body).
template <class Q, class Root, class Row>
void assemble_action(const Eigen::MatrixBase<Q>& q_sdk,
                     const Eigen::MatrixBase<Root>& root,
                     Eigen::MatrixBase<Row>&& row) {
  using Hand = Eigen::Matrix<typename Row::Scalar, 20, 1>;
  assemble_action(q_sdk, root, Hand::Zero(), Hand::Zero(), std::move(row));
}

/// Lvalue overloads (a named vector rather than `chunk.row(t)`).
template <class Q, class Root, class Left, class Right, class Row>
void assemble_action(const Eigen::MatrixBase<Q>& q_sdk,
                     const Eigen::MatrixBase<Root>& root,
                     const Eigen::MatrixBase<Left>& left_hand,
                     const Eigen::MatrixBase<Right>& right_hand,
                     Eigen::MatrixBase<Row>& row) {
  assemble_action(q_sdk, root, left_hand, right_hand, std::move(row));
}
template <class Q, class Root, class Row>
void assemble_action(const Eigen::MatrixBase<Q>& q_sdk,
                     const Eigen::MatrixBase<Root>& root,
                     Eigen::MatrixBase<Row>& row) {
  assemble_action(q_sdk, root, std::move(row));
}

/// The absolute body joints in SDK order from a 96-D row's body block (un-normalized deltas,
/// IsaacLab order): q_sdk[k] = Δq[sdk_from_isaaclab[k]] + default_pose_sdk[k]. Allocation-free.
template <class Row, class Q>
void body_sdk_from_action(const Eigen::MatrixBase<Row>& row, Eigen::MatrixBase<Q>& q_sdk) {
  using L = g1_wuji_layout;
  using Scalar = typename Q::Scalar;
  WBWAM_CHECK(row.size() >= Eigen::Index(L::offset<"body"> + body_dof),
              "body_sdk_from_action: expected a row of >= ", L::offset<"body"> + body_dof, " dims, got ", row.size());
  WBWAM_CHECK_SIZE(q_sdk.size(), Eigen::Index(body_dof), "body_sdk_from_action output (SDK order)");
  for (std::size_t k = 0; k < body_dof; ++k)
    q_sdk.derived()(Eigen::Index(k)) =
        Scalar(row.derived()(Eigen::Index(L::offset<"body"> + std::size_t(sdk_from_isaaclab[k])))) +
        Scalar(default_pose_sdk[k]);
}
template <class Row, class Q>
void body_sdk_from_action(const Eigen::MatrixBase<Row>& row, Eigen::MatrixBase<Q>&& q_sdk) {
  body_sdk_from_action(row, q_sdk);
}

}  // namespace wbwam::g1
