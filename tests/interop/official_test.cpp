// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>
#include "wbwam/interop/official.hpp"
TEST(Interop, Placeholder) {}
