// SPDX-License-Identifier: BSD-3-Clause
// A random FK-loss batch (fk_loss_batch views over owned buffers) shared by the FK-loss tests:
// v̂ and y_σ ~ N(0, 0.5²), targets ~ U(−0.3, 0.3) over J joints per step, σ ~ U(0.2, 0.9),
// w(τ) ~ U(0.5, 1.5), nothing padded.
#pragma once

#include <cstdint>
#include <vector>

#include "wbwam/core/random.hpp"
#include "wbwam/kinematics/fk_loss.hpp"

namespace fk_test {

constexpr int action_dim = 96;

struct batch_storage {
  int B, T, J;
  std::vector<double> v_hat, y_sigma, sigma, target, w_tau;
  std::vector<std::uint8_t> dim_pad, step_pad;
  wbwam::fk_loss_batch<double> view() const {
    wbwam::fk_loss_batch<double> b;
    b.batch = B;
    b.horizon = T;
    b.dim = action_dim;
    b.v_hat = v_hat.data();
    b.y_sigma = y_sigma.data();
    b.sigma = sigma.data();
    b.target = target.data();
    b.action_dim_is_pad = dim_pad.data();
    b.action_is_pad = step_pad.data();
    b.timestep_weight = w_tau.data();
    return b;
  }
};

inline batch_storage random_batch(wbwam::pcg32& g, int B, int T, int J = 29) {
  batch_storage s{B, T, J, {}, {}, {}, {}, {}, {}, {}};
  s.v_hat.resize(std::size_t(B * T * action_dim));
  s.y_sigma.resize(s.v_hat.size());
  for (auto& x : s.v_hat) x = wbwam::normal(g, 0.0, 0.5);
  for (auto& x : s.y_sigma) x = wbwam::normal(g, 0.0, 0.5);
  s.target.resize(std::size_t(B * T * J));
  for (auto& x : s.target) x = wbwam::uniform(g, -0.3, 0.3);
  for (int b = 0; b < B; ++b) {
    s.sigma.push_back(wbwam::uniform(g, 0.2, 0.9));
    s.w_tau.push_back(wbwam::uniform(g, 0.5, 1.5));
  }
  s.dim_pad.assign(std::size_t(B * T * action_dim), 0);
  s.step_pad.assign(std::size_t(B * T), 0);
  return s;
}

}  // namespace fk_test
