// SPDX-License-Identifier: BSD-3-Clause
// A q01/q99 normalizer with random, well-separated quantiles: q01 in [-0.6, -0.2], q99 in [0.2, 0.7]
// per (row, dim), drawn row-major from g. horizon 0 = per-dim stats, T > 0 = step-wise [T, dim].
#pragma once

#include "wbwam/core/random.hpp"
#include "wbwam/normalize/normalizer.hpp"

namespace wbwam::test {

inline normalizer random_q01_q99_normalizer(pcg32& g, index_t dim, index_t horizon = 0) {
  normalization_stats s;
  s.mode = norm_mode::q01_q99;
  s.horizon = horizon;
  s.dim = dim;
  s.q01.resize(s.rows(), dim);
  s.q99.resize(s.rows(), dim);
  for (index_t r = 0; r < s.rows(); ++r)
    for (index_t d = 0; d < dim; ++d) {
      s.q01(r, d) = uniform(g, -0.6, -0.2);
      s.q99(r, d) = uniform(g, 0.2, 0.7);
    }
  return normalizer(s);
}

}  // namespace wbwam::test
