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
///  q001_q999       "q001/q999"      2(x − q001)/(q999 − q001) − 1                     ±5
///  q0001_q9999     "q0001/q9999"    the same with the 0.01 % / 99.99 % quantiles       ±5
///  q00001_q99999   "q00001/q99999"  the same with the 0.001 % / 99.999 % quantiles     ±5
///
/// Degenerate dims: an affine mode whose range (hi − lo) < 1e-4, or z-score with std < 1e-4, uses
/// scale 1 and the "identity offset" y = x − lo (z-score: x − mean), exactly as the reference: data at
/// the constant value maps to 0 and the map stays invertible.
/// tail(x) = x on [q01, q99]; q99 + c₊·log1p((x − q99)/c₊) above; q01 − c₋·log1p((q01 − x)/c₋) below,
/// with c₊ = 0.075·(q99 − mean), c₋ = 0.075·(mean − q01) (c± = 1 when q99 ≤ q01 or mean ∉ (q01, q99)).
enum class norm_mode {
  raw,
  dummy,
  min_max,
  q01_q99,
  q01_q99_tail,
  z_score,
  z_score_tail,
  tanh,
  q99_clamped,
  q001_q999,
  q0001_q9999,
  q00001_q99999
};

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
    case norm_mode::q001_q999:
      return "q001/q999";
    case norm_mode::q0001_q9999:
      return "q0001/q9999";
    case norm_mode::q00001_q99999:
      return "q00001/q99999";
  }
  return "?";
}

/// Inverse of `to_string`; an unknown name is a wbwam::error listing the known ones.
inline norm_mode parse_norm_mode(std::string_view s) {
  constexpr norm_mode all[] = {norm_mode::raw,          norm_mode::dummy,        norm_mode::min_max,
                               norm_mode::q01_q99,      norm_mode::q01_q99_tail, norm_mode::z_score,
                               norm_mode::z_score_tail, norm_mode::tanh,         norm_mode::q99_clamped,
                               norm_mode::q001_q999,    norm_mode::q0001_q9999,  norm_mode::q00001_q99999};
  for (norm_mode m : all)
    if (to_string(m) == s) return m;
  detail::raise(
      detail::concat("normalization mode: expected one of raw, dummy, min/max, q01/q99, q01/q99-tail, "
                     "z-score, z-score-tail, tanh, q99-clamped, q001/q999, q0001/q9999, q00001/q99999; got \"",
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
  table q001, q999, q0001, q9999, q00001, q99999;  ///< the wider quantile pairs (reference extra modes)

  bool step_wise() const { return horizon > 0; }
  /// Rows of every table: 1 for per-dim stats, T for step-wise ones.
  index_t rows() const { return horizon > 0 ? horizon : 1; }
};

/// Which tables `mode` reads.
struct required_tables {
  bool min_max = false, mean = false, std = false, q01_q99 = false;
  bool q001_q999 = false, q0001_q9999 = false, q00001_q99999 = false;
};
inline constexpr required_tables tables_for(norm_mode m) {
  required_tables r;
  switch (m) {
    case norm_mode::raw:
    case norm_mode::dummy:
      break;
    case norm_mode::min_max:
      r.min_max = true;
      break;
    case norm_mode::q01_q99:
    case norm_mode::tanh:
    case norm_mode::q99_clamped:
      r.q01_q99 = true;
      break;
    case norm_mode::q01_q99_tail:
      r.mean = r.q01_q99 = true;
      break;
    case norm_mode::z_score:
      r.mean = r.std = true;
      break;
    case norm_mode::z_score_tail:
      r.mean = r.std = r.q01_q99 = true;
      break;
    case norm_mode::q001_q999:
      r.q001_q999 = true;
      break;
    case norm_mode::q0001_q9999:
      r.q0001_q9999 = true;
      break;
    case norm_mode::q00001_q99999:
      r.q00001_q99999 = true;
      break;
  }
  return r;
}

/// Calls `f(name, table, required)` for every table of `s`, in file order (min, max, mean, std, q01,
/// q99, q001, q999, q0001, q9999, q00001, q99999). `S` is normalization_stats, const or not.
template <class S, class F>
void for_each_table(S& s, F&& f) {
  const required_tables r = tables_for(s.mode);
  f("min", s.min, r.min_max);
  f("max", s.max, r.min_max);
  f("mean", s.mean, r.mean);
  f("std", s.std, r.std);
  f("q01", s.q01, r.q01_q99);
  f("q99", s.q99, r.q01_q99);
  f("q001", s.q001, r.q001_q999);
  f("q999", s.q999, r.q001_q999);
  f("q0001", s.q0001, r.q0001_q9999);
  f("q9999", s.q9999, r.q0001_q9999);
  f("q00001", s.q00001, r.q00001_q99999);
  f("q99999", s.q99999, r.q00001_q99999);
}

/// Throws wbwam::error unless `s` is usable: non-negative horizon, dim > 0 (except raw / dummy),
/// every table the mode needs present, every present table [rows(), dim], all values finite,
/// min ≤ max, q01 ≤ q99 (and the wider pairs), every hi − lo finite, std ≥ 0 (checked element-wise,
/// the message names the row and dim).
inline void validate(const normalization_stats& s);

}  // namespace wbwam

#include "wbwam/normalize/detail/stats_impl.hpp"
