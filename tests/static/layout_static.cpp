// SPDX-License-Identifier: BSD-3-Clause
// Layout arithmetic and backend concepts, checked at compile time only.
#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/layout/g1_wuji.hpp"
#include "wbwam/layout/joint_order.hpp"

namespace {
using L = wbwam::g1_wuji_layout;

static_assert(L::semantic_dim == 72 && L::dim == 96 && L::padding == 24 && L::block_count == 4);
static_assert(L::offset<"body"> == 0 && L::size<"body"> == 29);
static_assert(L::offset<"root"> == 29 && L::size<"root"> == 3);
static_assert(L::offset<"left_hand"> == 32 && L::size<"left_hand"> == 20);
static_assert(L::offset<"right_hand"> == 52 && L::size<"right_hand"> == 20);
static_assert(L::has<"body"> && !L::has<"torso">);

// Another robot is one alias away: a 7-DoF arm + a 1-D gripper padded to 32.
using arm_layout = wbwam::action_layout<32, wbwam::block<"arm", 7>, wbwam::block<"gripper", 1>>;
static_assert(arm_layout::semantic_dim == 8 && arm_layout::offset<"gripper"> == 7 && arm_layout::padding == 24);

// Fixed-size views: the block size is in the type.
using row_t = Eigen::Matrix<double, 1, 96>;
static_assert(decltype(L::view<"left_hand">(std::declval<row_t&>()))::SizeAtCompileTime == 20);
static_assert(decltype(L::columns<"root">(std::declval<Eigen::Matrix<float, 32, 96>&>()))::ColsAtCompileTime == 3);

// Joint maps are inverse permutations of each other (derived by name at compile time).
constexpr bool maps_are_inverse() {
  for (std::size_t k = 0; k < wbwam::g1::body_dof; ++k)
    if (wbwam::g1::isaaclab_from_sdk[std::size_t(wbwam::g1::sdk_from_isaaclab[k])] != int(k)) return false;
  return true;
}
static_assert(maps_are_inverse());
// Spot values from robot-models.md §3 (IsaacLab idx column): SDK 1 (left_hip_roll) is IsaacLab 3,
// SDK 14 (waist_pitch) is IsaacLab 8, SDK 28 (right_wrist_yaw) is IsaacLab 28.
static_assert(wbwam::g1::sdk_from_isaaclab[1] == 3 && wbwam::g1::sdk_from_isaaclab[14] == 8 &&
              wbwam::g1::sdk_from_isaaclab[28] == 28 && wbwam::g1::isaaclab_from_sdk[2] == 12);

static_assert(wbwam::TensorBackend<wbwam::eigen_backend<double>>);
static_assert(wbwam::TensorBackend<wbwam::plain_backend<float>>);
static_assert(!wbwam::TensorBackend<int>);
static_assert(!wbwam::TensorBackend<Eigen::MatrixXd>);
}  // namespace
