// SPDX-License-Identifier: BSD-3-Clause
// Umbrella header of the deployment loop (docs/deploy.md): motion bridge, hand safety, tracking
// controller, 500 Hz command writer with the Unitree LowCmd_ payload, SPSC ring, clocks, timing
// statistics, periodic loop and chunk scheduler. Needs only Eigen (and std::thread).
#pragma once

#include "wbwam/deploy/chunk_inpainting.hpp"
#include "wbwam/deploy/chunk_scheduler.hpp"
#include "wbwam/deploy/clock.hpp"
#include "wbwam/deploy/command_writer.hpp"
#include "wbwam/deploy/hand_safety.hpp"
#include "wbwam/deploy/motion_bridge.hpp"
#include "wbwam/deploy/periodic_loop.hpp"
#include "wbwam/deploy/spsc_ring.hpp"
#include "wbwam/deploy/timing_stats.hpp"
#include "wbwam/deploy/tracking_controller.hpp"
#include "wbwam/deploy/unitree_low_cmd.hpp"
