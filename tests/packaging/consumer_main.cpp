// SPDX-License-Identifier: BSD-3-Clause
// A user's program: include the umbrella header, use a few pieces, check the answers.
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
  std::cout << "consumer OK: wbwam " << WBWAM_VERSION_MAJOR << "." << WBWAM_VERSION_MINOR << "\n";
  return 0;
}
