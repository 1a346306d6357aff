// SPDX-License-Identifier: BSD-3-Clause
// Must NOT compile: an FK-loss link set naming a link the compile-time model does not have (a G1
// link on the Wuji hand): the lane path's compile-time frame list rejects it.
#include <array>
#include <string_view>

#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/robots/wuji_hand_left.hpp"

struct hand_with_a_g1_link {
  static constexpr std::string_view root_link = "left_palm_link";
  static constexpr std::size_t action_offset = 32;
  static constexpr std::array<std::string_view, 20> joints = [] {
    std::array<std::string_view, 20> a{};
    for (std::size_t i = 0; i < 20; ++i) a[i] = wbwam::robots::wuji_hand_left_spec::joints[i].name;
    return a;
  }();
  static constexpr std::array<std::string_view, 2> links{"left_finger1_tip_link", "torso_link"};
  static constexpr std::array<std::size_t, 2> link_groups{0, 0};
  static constexpr std::array<std::string_view, 1> group_names{"tips"};
  static constexpr std::array<double, 20> default_joint_zero{};
};

using Model = wbwam::robots::wuji_hand_left<double>;

double run(const wbwam::fk_loss_model<Model, hand_with_a_g1_link>& loss, wbwam::fk_loss_data<Model, hand_with_a_g1_link>& data,
           const wbwam::fk_loss_batch<double>& batch) {
  return wbwam::fk_loss_value_and_gradient(loss, data, batch, nullptr).loss;
}

int main() { return 0; }
