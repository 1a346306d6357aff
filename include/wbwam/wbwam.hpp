// SPDX-License-Identifier: BSD-3-Clause
// Umbrella header: everything in wbwam that needs only Eigen (not io/, which needs nlohmann-json or
// urdfdom, and not the network: include wbwam/nn.hpp and wbwam/model/*.hpp for it).
#pragma once

#include "wbwam/config.hpp"
#include "wbwam/core/fixed_string.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/core/scalar.hpp"
#include "wbwam/backend/concepts.hpp"
#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/layout/action_layout.hpp"
#include "wbwam/layout/g1_wuji.hpp"
#include "wbwam/layout/g1_action.hpp"
#include "wbwam/layout/joint_order.hpp"
#include "wbwam/normalize.hpp"
#include "wbwam/flow.hpp"
#include "wbwam/masking.hpp"
#include "wbwam/kinematics.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/robots/wuji_hand_left.hpp"
#include "wbwam/robots/wuji_hand_right.hpp"
