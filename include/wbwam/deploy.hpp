// SPDX-License-Identifier: BSD-3-Clause
// Umbrella header of the deployment loop (docs/deploy.md): motion bridge, hand safety, tracking
// controller, 500 Hz command writer with the Unitree LowCmd_ payload, SPSC ring, clocks, timing
// statistics, periodic loop, chunk scheduler, inpainting and ΠGDM guidance, the predictor source and the
// real-time helpers. Needs only Eigen (and std::thread; realtime.hpp uses POSIX on Linux). The MoT field
// (deploy/mot_action_field.hpp), the simulator (deploy/mujoco_g1.hpp) and the whole loop
// (deploy/closed_loop.hpp, which compiles the G1's FK) are included on their own.
#pragma once

#include "wbwam/deploy/chunk_guidance.hpp"
#include "wbwam/deploy/chunk_inpainting.hpp"
#include "wbwam/deploy/chunk_scheduler.hpp"
#include "wbwam/deploy/clock.hpp"
#include "wbwam/deploy/command_writer.hpp"
#include "wbwam/deploy/hand_safety.hpp"
#include "wbwam/deploy/motion_bridge.hpp"
#include "wbwam/deploy/periodic_loop.hpp"
#include "wbwam/deploy/predictor_chunk_source.hpp"
#include "wbwam/deploy/realtime.hpp"
#include "wbwam/deploy/spsc_ring.hpp"
#include "wbwam/deploy/timing_stats.hpp"
#include "wbwam/deploy/tracking_controller.hpp"
#include "wbwam/deploy/unitree_low_cmd.hpp"
