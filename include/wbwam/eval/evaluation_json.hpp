// SPDX-License-Identifier: BSD-3-Clause
// `evaluation.json` (docs/eval.md "evaluation.json"): the evaluation table as JSON, written
// atomically (temporary file + rename, io/file.hpp) and read back with every field checked.
// Needs target wbwam::json (nlohmann-json).
#pragma once

#include <string>
#include <string_view>

#include "wbwam/eval/metrics.hpp"

namespace wbwam::eval {

/// The table as JSON text (format "wbwam.evaluation", version 1). Throws wbwam::error for a
/// non-finite metric (JSON has no NaN).
inline std::string evaluation_to_json(const evaluation_table& table, int indent = 2);
/// Parses and validates: exact keys (unknown or missing keys are errors), types, ranges
/// (0 ≤ success_rate ≤ 1, successes ≤ windows, metrics ≥ 0).
inline evaluation_table evaluation_from_json(std::string_view text);

/// Writes `path` atomically; the previous file, if any, stays intact on failure.
inline void write_evaluation_json(const std::string& path, const evaluation_table& table);
/// Reads and validates `path`; errors name the file.
inline evaluation_table read_evaluation_json(const std::string& path);

}  // namespace wbwam::eval

#include "wbwam/eval/detail/evaluation_json_impl.hpp"
