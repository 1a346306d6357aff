// SPDX-License-Identifier: BSD-3-Clause
// A user's program: include the umbrella header, use a few pieces, check the answers.
#include <cmath>
#include <iostream>

#include "wbwam/wbwam.hpp"

int main() {
  using L = wbwam::g1_wuji_layout;
  static_assert(L::offset<"right_hand"> == 52);
  wbwam::pcg32 g(42u, 54u);
  if (g() != 0xa15c02b7u) return 1;  // PCG32 reference output
  Eigen::Matrix<double, 96, 1> a = Eigen::Matrix<double, 96, 1>::Zero();
  L::view<"root">(a).setOnes();
  if (a.sum() != 3.0) return 2;

  // The README's sampling snippet: 20 Euler steps on the shifted grid from fixed-seed noise, here with
  // the field v = x - mu of data concentrated at mu (its exact flow ends at mu for every start).
  using B = wbwam::eigen_backend<float>;
  auto x = B::make({1, 32, 96});
  wbwam::fill_standard_normal<B>(B::view_of(x), 42);
  wbwam::ode_workspace<B> ws({1, 32, 96});
  const float mu = 0.25f;
  auto field = [mu](B::const_view y, double sigma, B::view v) {
    // y_sigma = (1 - sigma) mu + sigma eps  =>  u = eps - mu = (y - mu) / sigma.
    v.as_matrix() = (y.as_matrix().array() - mu) / float(sigma);
  };
  wbwam::integrate(field, wbwam::shifted_schedule(20, 5.0), wbwam::euler{}, ws, B::view_of(x));
  if (std::abs(B::at(B::view_of(std::as_const(x)), 0, 3, 5) - mu) > 1e-5f) return 3;

  const wbwam::robots::g1_29dof_rev_1_0<double> g1;
  wbwam::robots::g1_29dof_rev_1_0<double>::data_type data(g1);
  wbwam::forward_kinematics(g1, data, Eigen::VectorXd::Zero(29));
  const double torso_z = wbwam::frame_pose(g1, data, g1.frame_id("torso_link")).p(2);
  if (std::abs(torso_z - 0.044) > 1e-12) return 4;  // robot-models.md §9, rev_1_0 at q = 0

  std::cout << "consumer OK: wbwam " << WBWAM_VERSION_MAJOR << "." << WBWAM_VERSION_MINOR << "\n";
  return 0;
}
