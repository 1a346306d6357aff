// SPDX-License-Identifier: BSD-3-Clause
// The WB-WAM action layout for a Unitree G1 (29 body joints) with two Wuji hands (20 joints each).
#pragma once

#include "wbwam/layout/action_layout.hpp"

namespace wbwam {

/// [body 29 | root 3 (roll, pitch, yaw rate) | left hand 20 | right hand 20] = 72, padded to 96
/// (reference `training/configs/data/wb.yaml`, `action_target_dim: 96`).
///  - body: the 29 G1 joints in IsaacLab order, as deltas from the default standing pose
///    (see joint_order.hpp).
///  - root: pelvis roll and pitch [rad] and heading rate [rad/s].
///  - left_hand / right_hand: Wuji joints in URDF document order = SDK (finger, joint) order.
/// Its name, "g1_wuji", is what checkpoints and statistics store (model/checkpoint.hpp).
using g1_wuji_layout = named_action_layout<"g1_wuji",
                                           96,
                                           block<"body", 29>,
                                           block<"root", 3>,
                                           block<"left_hand", 20>,
                                           block<"right_hand", 20>>;

static_assert(ActionLayout<g1_wuji_layout>);
static_assert(g1_wuji_layout::name == "g1_wuji");
static_assert(g1_wuji_layout::semantic_dim == 72);
static_assert(g1_wuji_layout::dim == 96);

}  // namespace wbwam
