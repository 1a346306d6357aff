// SPDX-License-Identifier: BSD-3-Clause
// Normalization modes and the statistics a normalizer is built from (stored in double).
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/config.hpp"

namespace wbwam {

/// How raw values x are mapped to the model's normalized space y. Names follow the WB-WAM reference
/// (`training/src/wbwam/datasets/normalization.py`); `to_string` / `parse_norm_mode` use them.
///
///  mode            string           y = f(x)                                         clamp
///  raw             "raw"            x                                                 none
///  dummy           "dummy"          x                                                 ±5 (every column)
///  min_max         "min/max"        2(x − min)/(max − min) − 1                        ±5
///  q01_q99         "q01/q99"        2(x − q01)/(q99 − q01) − 1     (reference default) ±5
///  q01_q99_tail    "q01/q99-tail"   q01/q99 affine of tail(x)                         ±5
///  z_score         "z-score"        (x − mean)/(std + 1e-8)                           ±5
///  z_score_tail    "z-score-tail"   z-score of tail(x)                                ±5
///  tanh            "tanh"           tanh(q01/q99 affine of x)                         none
///  q99_clamped     "q99-clamped"    q01/q99 affine (GR00T `q99`)                      ±1
///
/// Degenerate dims: an affine mode whose range (hi − lo) < 1e-4, or z-score with std < 1e-4, uses
/// scale 1 and the "identity offset" y = x − lo (z-score: x − mean), exactly as the reference: data at
/// the constant value maps to 0 and the map stays invertible.
/// tail(x) = x on [q01, q99]; q99 + c₊·log1p((x − q99)/c₊) above; q01 − c₋·log1p((q01 − x)/c₋) below,
/// with c₊ = 0.075·(q99 − mean), c₋ = 0.075·(mean − q01) (c± = 1 when q99 ≤ q01 or mean ∉ (q01, q99)).
enum class norm_mode { raw, dummy, min_max, q01_q99, q01_q99_tail, z_score, z_score_tail, tanh, q99_clamped };

inline constexpr std::string_view to_string(norm_mode m) {
  switch (m) {
    case norm_mode::raw:
      return "raw";
    case norm_mode::dummy:
      return "dummy";
    case norm_mode::min_max:
      return "min/max";
    case norm_mode::q01_q99:
      return "q01/q99";
    case norm_mode::q01_q99_tail:
      return "q01/q99-tail";
    case norm_mode::z_score:
      return "z-score";
    case norm_mode::z_score_tail:
      return "z-score-tail";
    case norm_mode::tanh:
      return "tanh";
    case norm_mode::q99_clamped:
      return "q99-clamped";
  }
  return "?";
}

/// Inverse of `to_string`; an unknown name is a wbwam::error listing the known ones.
inline norm_mode parse_norm_mode(std::string_view s) {
  constexpr norm_mode all[] = {norm_mode::raw,          norm_mode::dummy,        norm_mode::min_max,
                               norm_mode::q01_q99,      norm_mode::q01_q99_tail, norm_mode::z_score,
                               norm_mode::z_score_tail, norm_mode::tanh,         norm_mode::q99_clamped};
  for (norm_mode m : all)
    if (to_string(m) == s) return m;
  detail::raise(
      detail::concat("normalization mode: expected one of raw, dummy, min/max, q01/q99, q01/q99-tail, "
                     "z-score, z-score-tail, tanh, q99-clamped; got \"",
                     s, "\""));
}

/// The statistics of one [T, D] action (or state) field, with the mode they are meant for.
///
/// `horizon == 0`: per-dim stats, every table is [1, D] and applies at every chunk index.
/// `horizon == T > 0`: step-wise stats (reference `use_stepwise_action_norm`), every table is [T, D],
/// row t for chunk index t. Tables a mode does not need may be empty (0 × 0); tables that are present
/// must have the full shape. `layout` names the action layout the columns belong to (e.g. "g1_wuji").
struct normalization_stats {
  using table = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  norm_mode mode = norm_mode::q01_q99;
  std::string layout;
  index_t horizon = 0;
  index_t dim = 0;
  table min, max, mean, std, q01, q99;

  bool step_wise() const { return horizon > 0; }
  /// Rows of every table: 1 for per-dim stats, T for step-wise ones.
  index_t rows() const { return horizon > 0 ? horizon : 1; }
};

/// Which tables `mode` reads.
struct required_tables {
  bool min_max = false, mean = false, std = false, quantiles = false;
};
inline constexpr required_tables tables_for(norm_mode m) {
  switch (m) {
    case norm_mode::raw:
    case norm_mode::dummy:
      return {};
    case norm_mode::min_max:
      return {true, false, false, false};
    case norm_mode::q01_q99:
    case norm_mode::tanh:
    case norm_mode::q99_clamped:
      return {false, false, false, true};
    case norm_mode::q01_q99_tail:
      return {false, true, false, true};
    case norm_mode::z_score:
      return {false, true, true, false};
    case norm_mode::z_score_tail:
      return {false, true, true, true};
  }
  return {};
}

/// Throws wbwam::error unless `s` is usable: non-negative horizon, dim > 0 (except raw / dummy),
/// every table the mode needs present, every present table [rows(), dim], all values finite,
/// min ≤ max, q01 ≤ q99, std ≥ 0 (checked element-wise, the message names the row and dim).
inline void validate(const normalization_stats& s);

}  // namespace wbwam

#include "wbwam/normalize/detail/stats_impl.hpp"
