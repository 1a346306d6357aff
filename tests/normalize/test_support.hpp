// SPDX-License-Identifier: BSD-3-Clause
// Shared helpers of the normalize tests: random stats with degenerate dims.
#pragma once

#include <algorithm>

#include "wbwam/core/random.hpp"
#include "wbwam/normalize/stats.hpp"

namespace wbwam::test {

using table = normalization_stats::table;

/// Random, valid stats for every table: min < q00001 < q0001 < q001 < q01 < mean < q99 < q999 < q9999
/// < q99999 < max, std > 0, with dims 2 and 5 degenerate (every location table equal, std = 0) when
/// dim > 5.
inline normalization_stats random_stats(norm_mode mode, index_t horizon, index_t dim, pcg32& g) {
  normalization_stats s;
  s.mode = mode;
  s.layout = "test";
  s.horizon = horizon;
  s.dim = dim;
  const index_t rows = s.rows();
  for_each_table(s, [&](const char*, table& t, bool) { t.resize(rows, dim); });
  for (index_t r = 0; r < rows; ++r) {
    for (index_t d = 0; d < dim; ++d) {
      const double lo = uniform(g, -2.0, 0.5);
      const double hi = lo + uniform(g, 0.2, 3.0);
      s.q01(r, d) = lo;
      s.q99(r, d) = hi;
      s.mean(r, d) = lo + uniform(g, 0.2, 0.8) * (hi - lo);
      s.std(r, d) = uniform(g, 0.05, 1.5);
      s.q001(r, d) = lo - uniform(g, 0.0, 0.3);
      s.q0001(r, d) = s.q001(r, d) - uniform(g, 0.0, 0.3);
      s.q00001(r, d) = s.q0001(r, d) - uniform(g, 0.0, 0.3);
      s.min(r, d) = s.q00001(r, d) - uniform(g, 0.0, 0.3);
      s.q999(r, d) = hi + uniform(g, 0.0, 0.3);
      s.q9999(r, d) = s.q999(r, d) + uniform(g, 0.0, 0.3);
      s.q99999(r, d) = s.q9999(r, d) + uniform(g, 0.0, 0.3);
      s.max(r, d) = s.q99999(r, d) + uniform(g, 0.0, 0.3);
      if (dim > 5 && (d == 2 || d == 5)) {
        const double c = uniform(g, -1.0, 1.0);
        for_each_table(s, [&](const char*, table& t, bool) { t(r, d) = c; });
        s.std(r, d) = 0.0;
      }
    }
  }
  return s;
}

}  // namespace wbwam::test
