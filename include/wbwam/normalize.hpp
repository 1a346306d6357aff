// SPDX-License-Identifier: BSD-3-Clause
// Umbrella: normalization modes, stats, the normalizer and stats computed from data (Eigen only).
// Stats files (JSON) are in wbwam/io/stats_json.hpp (target wbwam::json).
#pragma once

#include "wbwam/normalize/compute_stats.hpp"
#include "wbwam/normalize/normalizer.hpp"
#include "wbwam/normalize/stats.hpp"
