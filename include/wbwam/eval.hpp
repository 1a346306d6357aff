// SPDX-License-Identifier: BSD-3-Clause
// Umbrella header of the evaluation (docs/eval.md). `evaluation.json` I/O is separate
// (wbwam/eval/evaluation_json.hpp, target wbwam::json).
#pragma once

#include "wbwam/eval/baselines.hpp"
#include "wbwam/eval/episode_windows.hpp"
#include "wbwam/eval/evaluate.hpp"
#include "wbwam/eval/metrics.hpp"
#include "wbwam/eval/observation.hpp"
