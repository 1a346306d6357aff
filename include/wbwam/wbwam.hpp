// SPDX-License-Identifier: BSD-3-Clause
// Umbrella header: everything in wbwam that needs only Eigen.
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
#include "wbwam/layout/joint_order.hpp"
