// SPDX-License-Identifier: BSD-3-Clause
// Umbrella: the data pipeline — episodes, the episode store, importers of the shipped data, the
// reference's 33-row windows, held-out splits and the mixture sampler (docs/data.md). Needs target
// wbwam::json (the store's index and the sampler state are JSON); windows.hpp, window_stats.hpp and
// splits.hpp alone need only Eigen.
#pragma once

#include "wbwam/data/action_representation.hpp"
#include "wbwam/data/episode.hpp"
#include "wbwam/data/episode_store.hpp"
#include "wbwam/data/importers.hpp"
#include "wbwam/data/mixture_sampler.hpp"
#include "wbwam/data/splits.hpp"
#include "wbwam/data/task_suite.hpp"
#include "wbwam/data/window_stats.hpp"
#include "wbwam/data/windows.hpp"
