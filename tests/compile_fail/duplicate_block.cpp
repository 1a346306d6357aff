// SPDX-License-Identifier: BSD-3-Clause
// Must NOT compile: an action layout with two blocks called "arm".
#include "wbwam/layout/action_layout.hpp"

using bad = wbwam::named_action_layout<"two_arms", 16, wbwam::block<"arm", 7>, wbwam::block<"arm", 7>>;

int main() { return static_cast<int>(bad::dim); }
