// SPDX-License-Identifier: BSD-3-Clause
// wbwam flow matching: time conventions, the linear probability path, training-time samplers,
// loss weights, inference schedules, ODE solvers and integrate. See docs/flow.md.
#pragma once

#include "wbwam/flow/analytic_fields.hpp"
#include "wbwam/flow/integrate.hpp"
#include "wbwam/flow/loss_weight.hpp"
#include "wbwam/flow/path.hpp"
#include "wbwam/flow/schedule.hpp"
#include "wbwam/flow/solver.hpp"
#include "wbwam/flow/time.hpp"
#include "wbwam/flow/time_sampler.hpp"
