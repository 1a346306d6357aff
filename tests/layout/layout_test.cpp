// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include "wbwam/layout/g1_wuji.hpp"

namespace {
using L = wbwam::g1_wuji_layout;

TEST(ActionLayout, BlockViewsAliasTheRightSlots) {
  Eigen::Matrix<double, 96, 1> a = Eigen::Matrix<double, 96, 1>::Zero();
  L::view<"body">(a).setConstant(1.0);
  L::view<"root">(a).setConstant(2.0);
  L::view<"left_hand">(a).setConstant(3.0);
  L::view<"right_hand">(a).setConstant(4.0);
  for (int i = 0; i < 96; ++i) {
    const double expected = i < 29 ? 1.0 : i < 32 ? 2.0 : i < 52 ? 3.0 : i < 72 ? 4.0 : 0.0;
    EXPECT_EQ(a(i), expected) << "dim " << i;
  }
}

TEST(ActionLayout, ColumnsOfAChunkAndRowViews) {
  Eigen::Matrix<float, 32, 96, Eigen::RowMajor> chunk;
  for (int t = 0; t < 32; ++t)
    for (int d = 0; d < 96; ++d) chunk(t, d) = float(100 * t + d);
  const auto root = L::columns<"root">(chunk);
  EXPECT_EQ(root.rows(), 32);
  EXPECT_EQ(root(5, 2), 100.0f * 5 + 31);
  const auto lh = L::view<"left_hand">(chunk.row(7));
  EXPECT_EQ(lh(0), 100.0f * 7 + 32);
  EXPECT_EQ(lh(19), 100.0f * 7 + 51);
  // Writing through a view of a row changes the chunk.
  L::view<"right_hand">(chunk.row(3)).setZero();
  EXPECT_EQ(chunk(3, 52), 0.0f);
  EXPECT_EQ(chunk(3, 71), 0.0f);
  EXPECT_EQ(chunk(3, 72), 100.0f * 3 + 72);
}

TEST(ActionLayout, NamesInDeclarationOrder) {
  ASSERT_EQ(L::names.size(), 4u);
  EXPECT_EQ(L::names[0], "body");
  EXPECT_EQ(L::names[1], "root");
  EXPECT_EQ(L::names[2], "left_hand");
  EXPECT_EQ(L::names[3], "right_hand");
}

}  // namespace
