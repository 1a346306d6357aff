// SPDX-License-Identifier: BSD-3-Clause
// Demonstration windows from episodes (eval/episode_windows.hpp) against hand-computed starts and rows.
#include <gtest/gtest.h>

#include "wbwam/eval/episode_windows.hpp"

namespace {

using namespace wbwam;

data::episode numbered(const std::string& name, index_t n) {
  data::episode e;
  e.name = name;
  e.source = "robot";
  e.text = "task " + name;
  e.fps = 20;
  e.rows.setZero(n, data::row_dim);
  e.mask.setZero(n, data::row_dim);
  for (index_t r = 0; r < n; ++r)
    for (index_t d = 0; d < 72; ++d) e.rows(r, d) = float(r * 100 + d);
  return e;
}

TEST(EpisodeWindows, StartsAndRows) {
  const std::vector<data::episode> eps{numbered("a", 25), numbered("b", 21), numbered("c", 5)};
  // a: k + 20 <= 24 -> k = 0..4; b: k + 20 <= 20 -> k = 0; c: none.
  const auto all = eval::window_starts(eps, 20);
  ASSERT_EQ(all.size(), 6u);
  EXPECT_EQ(all[4], (data::window_ref{0, 4}));
  EXPECT_EQ(all[5], (data::window_ref{1, 0}));
  const auto strided = eval::window_starts(eps, 20, 3);  // a: 0, 3; b: 0
  ASSERT_EQ(strided.size(), 3u);
  EXPECT_EQ(strided[1], (data::window_ref{0, 3}));
  const auto w = eval::demo_windows(eps, strided, 20);
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[1].state(5), 305.0);
  EXPECT_EQ(w[1].previous(5), 205.0);
  EXPECT_EQ(w[0].previous(7), 7.0);  // the first row: previous = state
  ASSERT_EQ(w[1].future.rows(), 20);
  EXPECT_EQ(w[1].future(0, 1), 401.0);
  EXPECT_EQ(w[1].future(19, 1), 2301.0);
  EXPECT_EQ(w[2].text, "task b");
  EXPECT_EQ(eval::demo_windows(eps, 20).size(), 6u);
}

TEST(EpisodeWindows, Errors) {
  const std::vector<data::episode> eps{numbered("a", 25)};
  const std::vector<data::window_ref> late{{0, 5}}, missing{{1, 0}};
  try {
    eval::demo_windows(eps, late, 20);
    ADD_FAILURE();
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("window 0 ('a' at row 5): expected 20 recorded rows"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(eval::demo_windows(eps, missing, 20), wbwam::error);
  EXPECT_THROW(eval::window_starts(eps, 0), wbwam::error);
}

}  // namespace
