// SPDX-License-Identifier: BSD-3-Clause
// Shared helpers of the normalize tests: random stats with degenerate dims.
#pragma once

#include <algorithm>

#include "wbwam/core/random.hpp"
#include "wbwam/normalize/stats.hpp"

namespace wbwam::test {

using table = normalization_stats::table;

/// Random, valid stats for every table: min < q01 < mean < q99 < max, std > 0, with dims 2 and 5
/// degenerate (q01 = q99 = min = max = mean, std = 0) when dim > 5.
inline normalization_stats random_stats(norm_mode mode, index_t horizon, index_t dim, pcg32& g) {
  normalization_stats s;
  s.mode = mode;
  s.layout = "test";
  s.horizon = horizon;
  s.dim = dim;
  const index_t rows = s.rows();
  for (table* t : {&s.min, &s.max, &s.mean, &s.std, &s.q01, &s.q99}) t->resize(rows, dim);
  for (index_t r = 0; r < rows; ++r) {
    for (index_t d = 0; d < dim; ++d) {
      const double lo = uniform(g, -2.0, 0.5);
      const double hi = lo + uniform(g, 0.2, 3.0);
      s.q01(r, d) = lo;
      s.q99(r, d) = hi;
      s.mean(r, d) = lo + uniform(g, 0.2, 0.8) * (hi - lo);
      s.std(r, d) = uniform(g, 0.05, 1.5);
      s.min(r, d) = lo - uniform(g, 0.0, 1.0);
      s.max(r, d) = hi + uniform(g, 0.0, 1.0);
      if (dim > 5 && (d == 2 || d == 5)) {
        const double c = uniform(g, -1.0, 1.0);
        s.q01(r, d) = s.q99(r, d) = s.min(r, d) = s.max(r, d) = s.mean(r, d) = c;
        s.std(r, d) = 0.0;
      }
    }
  }
  return s;
}

}  // namespace wbwam::test
