// SPDX-License-Identifier: BSD-3-Clause
// Normalization stats files (JSON, nlohmann-json; link wbwam::json). The mode is stored with the stats so
// a checkpoint can never be served with a silently different normalization (openpi PR #971).
//
// File format (version 1):
//   {
//     "format": "wbwam.normalization_stats", "version": 1,
//     "mode": "q01/q99",            // a norm_mode name (see normalize/stats.hpp)
//     "layout": "g1_wuji",          // layout name, may be ""
//     "shape": [32, 72],            // [T, D] step-wise, or [D] per-dim
//     "stats": { "q01": [[...] x T], "q99": ..., "min", "max", "mean", "std",     // [T][D] or [D]
//                "q001", "q999", "q0001", "q9999", "q00001", "q99999" }
//   }
// Only the tables present are written; the ones the mode needs must be there. Unknown keys, missing keys,
// wrong types, wrong array lengths, non-finite numbers, q01 > q99, min > max, std < 0 and malformed JSON
// are all wbwam::error.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "wbwam/normalize/stats.hpp"

namespace wbwam {

/// What the caller will use the stats for; every field that is set must match or loading fails.
struct stats_expectation {
  std::optional<norm_mode> mode;      ///< exactly this mode
  std::optional<index_t> dim;         ///< exactly this stats width D
  std::optional<index_t> horizon;     ///< the chunk horizon to normalize: step-wise stats need T_s ≥ it
  std::optional<bool> step_wise;      ///< require step-wise (true) or per-dim (false) stats
  std::optional<std::string> layout;  ///< exactly this layout name
};

/// Throws wbwam::error naming the first field of `expect` that `s` does not satisfy.
inline void check_expectation(const normalization_stats& s, const stats_expectation& expect);

/// Serialize (after `validate`). Doubles are written so that they read back bit-exactly.
inline std::string stats_to_json(const normalization_stats& s, int indent = 2);
/// Parse, validate and check against `expect`.
inline normalization_stats stats_from_json(std::string_view text, const stats_expectation& expect = {});

/// File versions of the two above; I/O failures are wbwam::error naming the path.
inline void save_stats_json(const std::string& path, const normalization_stats& s);
inline normalization_stats load_stats_json(const std::string& path, const stats_expectation& expect = {});

}  // namespace wbwam

#include "wbwam/io/detail/stats_json_impl.hpp"
