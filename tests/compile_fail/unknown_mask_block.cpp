// SPDX-License-Identifier: BSD-3-Clause
// Must NOT compile: a mask annotation naming a block the G1 + Wuji layout does not have ("torso").
#include "wbwam/masking/mask_builder.hpp"

int main() {
  constexpr auto blocks = wbwam::block_set<wbwam::g1_wuji_layout>::of<"body", "torso">();
  return blocks.contains(0) ? 0 : 1;
}
