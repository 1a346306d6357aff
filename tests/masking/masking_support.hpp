// SPDX-License-Identifier: BSD-3-Clause
// Shared fixtures of the masking tests: a flow-matching batch on any backend.
#pragma once

#include <vector>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/core/random.hpp"

namespace wbwam::test {

/// y0, eps, y_sigma, u, v_hat, mask ([B, T, D]) and per-sample sigma, w. The path is the WB-WAM one,
/// written here independently of flow/: y_sigma = (1 − sigma)·y0 + sigma·eps, u = eps − y0.
template <TensorBackend Backend>
struct flow_batch {
  using scalar = typename Backend::scalar;
  typename Backend::tensor y0, eps, y_sigma, u, v_hat, mask, grad;
  std::vector<scalar> sigma, w;

  flow_batch(shape3 s, pcg32& g, double mask_zero_fraction)
      : y0(Backend::make(s)),
        eps(Backend::make(s)),
        y_sigma(Backend::make(s)),
        u(Backend::make(s)),
        v_hat(Backend::make(s)),
        mask(Backend::make(s)),
        grad(Backend::make(s)) {
    for (index_t b = 0; b < s.batch; ++b) {
      sigma.push_back(scalar(uniform(g, 0.05, 0.95)));
      w.push_back(scalar(uniform(g, 0.2, 1.8)));
      for (index_t t = 0; t < s.horizon; ++t)
        for (index_t d = 0; d < s.dim; ++d) {
          Backend::at(Backend::view_of(y0), b, t, d) = scalar(normal(g, 0.0, 0.6));
          Backend::at(Backend::view_of(eps), b, t, d) = scalar(standard_normal(g));
          Backend::at(Backend::view_of(v_hat), b, t, d) = scalar(normal(g, 0.0, 1.2));
          Backend::at(Backend::view_of(mask), b, t, d) = scalar(uniform01(g) < mask_zero_fraction ? 0.0 : 1.0);
        }
    }
    make_path();
  }

  void make_path() {
    const shape3 s = Backend::shape(Backend::view_of(std::as_const(y0)));
    for (index_t b = 0; b < s.batch; ++b) {
      const scalar sg = sigma[static_cast<std::size_t>(b)];
      Backend::axpby(Backend::sample(Backend::view_of(y_sigma), b), scalar(1) - sg,
                     Backend::sample(Backend::view_of(std::as_const(y0)), b), sg,
                     Backend::sample(Backend::view_of(std::as_const(eps)), b));
      Backend::axpby(Backend::sample(Backend::view_of(u), b), scalar(1),
                     Backend::sample(Backend::view_of(std::as_const(eps)), b), scalar(-1),
                     Backend::sample(Backend::view_of(std::as_const(y0)), b));
    }
  }
  typename Backend::const_view c(const typename Backend::tensor& t) const { return Backend::view_of(t); }
  typename Backend::view m(typename Backend::tensor& t) { return Backend::view_of(t); }
};

}  // namespace wbwam::test
