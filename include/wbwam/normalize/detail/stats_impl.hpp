// SPDX-License-Identifier: BSD-3-Clause
// Implementation of validate(normalization_stats).
#pragma once

#include <cmath>

namespace wbwam {
namespace detail {

inline void check_table(
    const normalization_stats::table& t, const char* name, bool required, index_t rows, index_t dim) {
  if (t.size() == 0 && !required) return;
  WBWAM_CHECK(t.rows() == rows && t.cols() == dim, "normalization stats '", name, "': expected shape [", rows, ", ",
              dim, "], got [", t.rows(), ", ", t.cols(), "]");
  for (index_t r = 0; r < t.rows(); ++r)
    for (index_t d = 0; d < t.cols(); ++d)
      WBWAM_CHECK(std::isfinite(t(r, d)), "normalization stats '", name, "' at row ", r, ", dim ", d,
                  ": expected a finite value, got ", t(r, d));
}

inline void check_ordered(const normalization_stats::table& lo,
                          const normalization_stats::table& hi,
                          const char* lo_name,
                          const char* hi_name) {
  if (lo.size() == 0 || hi.size() == 0) return;
  for (index_t r = 0; r < lo.rows(); ++r)
    for (index_t d = 0; d < lo.cols(); ++d) {
      WBWAM_CHECK(lo(r, d) <= hi(r, d), "normalization stats at row ", r, ", dim ", d, ": expected ", lo_name,
                  " <= ", hi_name, ", got ", lo_name, " = ", lo(r, d), " > ", hi_name, " = ", hi(r, d));
      WBWAM_CHECK(std::isfinite(hi(r, d) - lo(r, d)), "normalization stats at row ", r, ", dim ", d, ": expected a ",
                  "finite range ", hi_name, " - ", lo_name, ", got ", hi_name, " = ", hi(r, d), ", ", lo_name, " = ",
                  lo(r, d));
    }
}

}  // namespace detail

inline void validate(const normalization_stats& s) {
  WBWAM_CHECK(s.horizon >= 0, "normalization stats horizon: expected >= 0 (0 = per-dim stats), got ", s.horizon);
  const required_tables need = tables_for(s.mode);
  const bool needs_any =
      need.min_max || need.mean || need.std || need.q01_q99 || need.q001_q999 || need.q0001_q9999 || need.q00001_q99999;
  WBWAM_CHECK(s.dim > 0 || !needs_any, "normalization stats dim: expected > 0 for mode '", to_string(s.mode), "', got ",
              s.dim);
  WBWAM_CHECK(s.dim >= 0, "normalization stats dim: expected >= 0, got ", s.dim);
  const index_t rows = s.rows();
  for_each_table(s, [&](const char* name, const normalization_stats::table& t, bool required) {
    detail::check_table(t, name, required, rows, s.dim);
  });
  detail::check_ordered(s.min, s.max, "min", "max");
  detail::check_ordered(s.q01, s.q99, "q01", "q99");
  detail::check_ordered(s.q001, s.q999, "q001", "q999");
  detail::check_ordered(s.q0001, s.q9999, "q0001", "q9999");
  detail::check_ordered(s.q00001, s.q99999, "q00001", "q99999");
  if (s.std.size() != 0)
    for (index_t r = 0; r < s.std.rows(); ++r)
      for (index_t d = 0; d < s.std.cols(); ++d)
        WBWAM_CHECK(s.std(r, d) >= 0.0, "normalization stats 'std' at row ", r, ", dim ", d, ": expected >= 0, got ",
                    s.std(r, d));
}

}  // namespace wbwam
