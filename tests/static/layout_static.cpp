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

// ActionLayout: the named layouts model it; an unnamed one and non-layouts do not.
static_assert(wbwam::ActionLayout<L> && L::name == "g1_wuji");
using named_arm = wbwam::named_action_layout<"arm7", 32, wbwam::block<"arm", 7>, wbwam::block<"gripper", 1>>;
static_assert(wbwam::ActionLayout<named_arm> && named_arm::name == "arm7" && named_arm::dim == 32);
static_assert(named_arm::offset<"gripper"> == 7 && wbwam::layout_block_offset<named_arm>(1) == 7);
static_assert(wbwam::layout_block_offset<L>(3) == L::offset<"right_hand">);
static_assert(!wbwam::ActionLayout<arm_layout>, "no name: not an ActionLayout");
static_assert(!wbwam::ActionLayout<int>);
static_assert(!wbwam::ActionLayout<Eigen::Matrix<double, 96, 1>>);
static_assert(!wbwam::ActionLayout<wbwam::block<"body", 29>>);
// Hand-written layouts are checked for consistency: sizes must sum to semantic_dim <= dim.
struct inconsistent_layout {
  static constexpr std::string_view name = "bad";
  static constexpr std::size_t dim = 8, semantic_dim = 5, block_count = 2;
  static constexpr std::array<std::string_view, 2> names{"a", "b"};
  static constexpr std::array<std::size_t, 2> sizes{2, 2};  // sums to 4, not 5
};
static_assert(!wbwam::ActionLayout<inconsistent_layout>);
struct duplicate_names_layout {
  static constexpr std::string_view name = "dup";
  static constexpr std::size_t dim = 8, semantic_dim = 4, block_count = 2;
  static constexpr std::array<std::string_view, 2> names{"a", "a"};
  static constexpr std::array<std::size_t, 2> sizes{2, 2};
};
static_assert(!wbwam::ActionLayout<duplicate_names_layout>);
struct hand_written_layout {  // not derived from action_layout: still a layout
  static constexpr std::string_view name = "hand_written";
  static constexpr std::size_t dim = 8, semantic_dim = 4, block_count = 2;
  static constexpr std::array<std::string_view, 2> names{"a", "b"};
  static constexpr std::array<std::size_t, 2> sizes{3, 1};
};
static_assert(wbwam::ActionLayout<hand_written_layout> && wbwam::layout_block_offset<hand_written_layout>(1) == 3);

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
