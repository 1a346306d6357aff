// SPDX-License-Identifier: BSD-3-Clause
// Implementation of gaussian_bump_weight (flow/loss_weight.hpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "wbwam/config.hpp"
#include "wbwam/flow/loss_weight.hpp"

namespace wbwam {

inline gaussian_bump_weight::gaussian_bump_weight(double shift, int grid_size) : shift_(shift) {
  WBWAM_CHECK(std::isfinite(shift) && shift > 0.0, "gaussian_bump_weight: expected a finite shift > 0, got ", shift);
  WBWAM_CHECK(grid_size > 0, "gaussian_bump_weight: expected a grid size > 0, got ", grid_size);
  const double n = grid_size;
  double lowest = std::numeric_limits<double>::infinity();
  for (int k = 0; k < grid_size; ++k) lowest = std::min(lowest, g(num_train_timesteps * shift_map(1.0 - k / n, shift)));
  double total = 0.0;
  for (int k = 0; k < grid_size; ++k) total += g(num_train_timesteps * shift_map(1.0 - k / n, shift)) - lowest;
  y_min_ = lowest;
  z_ = total / n;
}

inline double gaussian_bump_weight::g(double timestep) const {
  const double x = (timestep - 500.0) / 1000.0;
  return std::exp(-2.0 * x * x);
}

inline double gaussian_bump_weight::operator()(sigma_time sigma) const {
  return (g(model_timestep(sigma)) - y_min_) / (z_ + 1e-10);
}

}  // namespace wbwam
