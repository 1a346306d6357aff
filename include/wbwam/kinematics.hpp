// SPDX-License-Identifier: BSD-3-Clause
// Umbrella header of wbwam's kinematics (Eigen only): spatial types, models, forward kinematics,
// Jacobians, the SIMD batch path and the generated robot models. The urdfdom loader is separate
// (wbwam/io/urdf.hpp, target wbwam::urdf).
#pragma once

#include "wbwam/kinematics/spatial.hpp"
#include "wbwam/kinematics/model.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/kinematics/jacobian.hpp"
#include "wbwam/kinematics/simd.hpp"
#include "wbwam/kinematics/batch.hpp"
#include "wbwam/kinematics/wrist_mount.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
