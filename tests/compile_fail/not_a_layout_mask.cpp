// SPDX-License-Identifier: BSD-3-Clause
// Must NOT compile: build_action_mask with a type that is not an ActionLayout (an unnamed
// action_layout: the name stored in checkpoints is missing).
#include <array>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/masking/mask_builder.hpp"

using unnamed = wbwam::action_layout<8, wbwam::block<"arm", 7>, wbwam::block<"gripper", 1>>;

int main() {
  using EB = wbwam::eigen_backend<double>;
  EB::tensor mask = EB::make({1, 2, 8});
  const std::array<wbwam::sample_annotation<unnamed>, 1> samples{};
  wbwam::build_action_mask<unnamed, EB>(EB::view_of(mask), samples);
  return 0;
}
