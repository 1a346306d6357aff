// SPDX-License-Identifier: BSD-3-Clause
// Implementation of linear_path (flow/path.hpp).
#pragma once

#include "wbwam/config.hpp"
#include "wbwam/flow/path.hpp"

namespace wbwam {
namespace detail {

template <TensorBackend Backend>
void check_path_inputs(const char* what,
                       typename Backend::const_view a,
                       const char* a_name,
                       typename Backend::const_view b,
                       const char* b_name,
                       std::size_t sigmas,
                       typename Backend::const_view out) {
  const shape3 s = Backend::shape(a);
  WBWAM_CHECK(Backend::shape(b) == s, what, ": ", b_name, ": expected the shape of ", a_name, " ", s, ", got ",
              Backend::shape(b));
  WBWAM_CHECK(Backend::shape(out) == s, what, ": output: expected shape ", s, ", got ", Backend::shape(out));
  WBWAM_CHECK(sigmas == static_cast<std::size_t>(s.batch), what, ": expected one sigma per sample (", s.batch,
              "), got ", sigmas);
  WBWAM_CHECK(Backend::all_finite(a), what, ": expected a finite ", a_name, ", got NaN or inf");
  WBWAM_CHECK(Backend::all_finite(b), what, ": expected a finite ", b_name, ", got NaN or inf");
}

}  // namespace detail

template <TensorBackend Backend>
void linear_path<Backend>::interpolate(const_view y0,
                                       const_view eps,
                                       std::span<const sigma_time> sigma,
                                       view y_out) const {
  detail::check_path_inputs<Backend>("linear_path::interpolate", y0, "y0", eps, "eps", sigma.size(), y_out);
  for (index_t b = 0; b < Backend::shape(y0).batch; ++b) {
    const double s = sigma[static_cast<std::size_t>(b)].value();
    Backend::axpby(Backend::sample(y_out, b), scalar(1.0 - s), Backend::sample(y0, b), scalar(s),
                   Backend::sample(eps, b));
  }
}

template <TensorBackend Backend>
void linear_path<Backend>::target(const_view y0, const_view eps, std::span<const sigma_time> sigma, view u_out) const {
  detail::check_path_inputs<Backend>("linear_path::target", y0, "y0", eps, "eps", sigma.size(), u_out);
  Backend::axpby(u_out, scalar(1), eps, scalar(-1), y0);
}

template <TensorBackend Backend>
void linear_path<Backend>::recover_data(const_view y_sigma,
                                        const_view v_hat,
                                        std::span<const sigma_time> sigma,
                                        view x0_hat) const {
  detail::check_path_inputs<Backend>("linear_path::recover_data", y_sigma, "y_sigma", v_hat, "v_hat", sigma.size(),
                                     x0_hat);
  for (index_t b = 0; b < Backend::shape(y_sigma).batch; ++b) {
    const double s = sigma[static_cast<std::size_t>(b)].value();
    Backend::axpby(Backend::sample(x0_hat, b), scalar(1), Backend::sample(y_sigma, b), scalar(-s),
                   Backend::sample(v_hat, b));
  }
}

}  // namespace wbwam
