// SPDX-License-Identifier: BSD-3-Clause
// Must NOT compile: the G1 + Wuji layout has no block called "torso".
#include "wbwam/layout/g1_wuji.hpp"

int main() {
  Eigen::Matrix<double, 96, 1> a = Eigen::Matrix<double, 96, 1>::Zero();
  auto torso = wbwam::g1_wuji_layout::view<"torso">(a);
  return static_cast<int>(torso.size());
}
