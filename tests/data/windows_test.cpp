// SPDX-License-Identifier: BSD-3-Clause
// Windows (data/windows.hpp) against the reference's two-stream procedure and closed forms, and
// held-out splits (data/splits.hpp) against hand-computed cases.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "alloc_counter.hpp"
#include "test_dir.hpp"
#include "wbwam/data/splits.hpp"
#include "wbwam/data/window_stats.hpp"
#include "wbwam/data/windows.hpp"

namespace {

using namespace wbwam;
using namespace wbwam::data;
using wbwam_test::tiny_episode;
using mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

template <class F>
void expect_error(F&& f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "expected a wbwam::error containing '" << part << "'";
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(Windows, Counts) {
  EXPECT_EQ(window_count(5), 4);  // k = 0..3
  EXPECT_EQ(window_count(5, 2), 2);  // k = 0, 2
  EXPECT_EQ(window_count(2), 1);
  EXPECT_EQ(window_count(1), 0);
  const std::vector<episode> eps{tiny_episode("a", 4), tiny_episode("b", 2), tiny_episode("c", 6)};
  const auto all = enumerate_windows(eps);
  ASSERT_EQ(all.size(), 3u + 1u + 5u);
  EXPECT_EQ(all[3], (window_ref{1, 0}));
  EXPECT_EQ(all.back(), (window_ref{2, 4}));
  const std::vector<std::size_t> sub{2, 0};
  const auto some = enumerate_windows(eps, 3, sub);
  ASSERT_EQ(some.size(), 2u + 1u);  // c: k = 0, 3; a: k = 0
  EXPECT_EQ(some[2], (window_ref{0, 0}));
}

TEST(Windows, InteriorWindowIsStateAndNext32Rows) {
  const auto e = tiny_episode("a", 40);
  mat a(32, 96), m(32, 96), p(1, 96), pm(1, 96);
  EXPECT_EQ(assemble_window(e, 3, a, m, p, pm), 32);
  for (index_t j = 0; j < 32; ++j)
    for (index_t d = 0; d < 96; ++d) {
      const index_t r = 4 + j;
      const bool valid = d < 32 || (d < 72 && r % 2 == 0);
      EXPECT_EQ(m(j, d), valid ? 1.0 : 0.0);
      EXPECT_EQ(a(j, d), valid ? double(r) + d / 128.0 : 0.0);  // tiny_episode: rows(i, d) = i + d/128
    }
  for (index_t d = 0; d < 96; ++d) {  // row 3 is odd: hands not annotated
    EXPECT_EQ(pm(0, d), d < 32 ? 1.0 : 0.0);
    EXPECT_EQ(p(0, d), d < 32 ? 3.0 + d / 128.0 : 0.0);
  }
}

// The reference's procedure on its two-stream archive (wb_dataset.py _build_numeric_window):
// states[i] = rows[i], actions[i] = rows[i + 1], length L = N − 1; indices clip(i + arange(32), 0,
// L − 1), temporal pad where i + j ≥ L, folded into the dim mask, masked actions zeroed.
TEST(Windows, TailMatchesTheReferenceProcedure) {
  for (index_t n : {2, 3, 10, 33, 34, 50}) {
    const auto e = tiny_episode("a", n, 7.0f);
    const index_t L = n - 1;
    for (index_t k = 0; k <= n - 2; ++k) {
      mat a(32, 96), m(32, 96), p(1, 96), pm(1, 96);
      const index_t v = assemble_window(e, k, a, m, p, pm);
      EXPECT_EQ(v, std::min<index_t>(32, n - 1 - k));
      for (index_t j = 0; j < 32; ++j) {
        const index_t unclamped = k + j;
        const bool temporal_pad = unclamped >= L;
        const index_t idx = std::clamp<index_t>(unclamped, 0, L - 1);
        for (index_t d = 0; d < 96; ++d) {
          const bool dim_is_pad = e.mask(idx + 1, d) == 0 || temporal_pad;  // action mask of actions[idx]
          const double ref = dim_is_pad ? 0.0 : double(e.rows(idx + 1, d));
          ASSERT_EQ(a(j, d), ref) << "n " << n << " k " << k << " j " << j << " d " << d;
          ASSERT_EQ(m(j, d), dim_is_pad ? 0.0 : 1.0);
        }
      }
      for (index_t d = 0; d < 96; ++d) EXPECT_EQ(p(0, d), e.mask(k, d) ? double(e.rows(k, d)) : 0.0);
    }
  }
  // A window at N − 2 has one real action; hand-checked values for N = 10, k = 5.
  const auto e = tiny_episode("a", 10);
  mat a(32, 96), m(32, 96), p(1, 96), pm(1, 96);
  EXPECT_EQ(assemble_window(e, 5, a, m, p, pm), 4);
  EXPECT_EQ(a(3, 0), 9.0);  // row 9, the last
  EXPECT_EQ(m.bottomRows(28).maxCoeff(), 0.0);
  EXPECT_EQ(a.bottomRows(28).cwiseAbs().maxCoeff(), 0.0);
}

TEST(Windows, Errors) {
  const auto e = tiny_episode("a", 10);
  mat a(32, 96), m(32, 96), p(1, 96), pm(1, 96), small(31, 96);
  expect_error([&] { assemble_window(e, 9, a, m, p, pm); }, "outside [0, 8]");
  expect_error([&] { assemble_window(e, -1, a, m, p, pm); }, "outside [0, 8]");
  expect_error([&] { assemble_window(e, 0, small, m, p, pm); }, "action: expected [32, 96]");
}

TEST(Windows, VideoIndices) {
  const auto v = window_video_indices(3, 20);
  const std::array<index_t, 9> idx{3, 7, 11, 15, 19, 19, 19, 19, 19};
  const std::array<bool, 9> pad{false, false, false, false, false, true, true, true, true};
  EXPECT_EQ(v.index, idx);
  EXPECT_EQ(v.pad, pad);
  const auto full = window_video_indices(0, 33);
  EXPECT_EQ(full.index[8], 32);
  EXPECT_FALSE(full.pad[8]);
}

TEST(Windows, EpisodeVideoAtOneFramePerFourRows) {
  auto e = tiny_episode("v", 41);  // rows 0 … 40; frames at rows 0, 4, …, 40 (11 frames)
  e.video.frames = 11;
  e.video.height = e.video.width = 1;
  e.video.row_stride = 4;
  e.video.pixels.assign(11 * 3, 0);
  const auto v = episode_window_video(e, 8);  // rows 8, 12, …, 40 → frames 2 … 10, no padding
  const std::array<index_t, 9> idx{2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_EQ(v.index, idx);
  for (bool p : v.pad) EXPECT_FALSE(p);
  const auto tail = episode_window_video(e, 24);  // rows 24 … 56 → frames 6 … 14, clamped to 10 from 11 on
  const std::array<index_t, 9> idx2{6, 7, 8, 9, 10, 10, 10, 10, 10};
  const std::array<bool, 9> pad2{false, false, false, false, false, true, true, true, true};
  EXPECT_EQ(tail.index, idx2);
  EXPECT_EQ(tail.pad, pad2);
  // Stride 1 is window_video_indices.
  e.video.row_stride = 1;
  EXPECT_EQ(episode_window_video(e, 3).index, window_video_indices(3, 11).index);
  EXPECT_EQ(episode_window_video(e, 3).pad, window_video_indices(3, 11).pad);
  // Missing frames name the episode and the field.
  e.video.row_stride = 4;
  expect_error([&] { episode_window_video(e, 6); }, "episode 'v' field 'video': the window at row 6 has no frame");
  e.video.frames = 2;
  expect_error([&] { episode_window_video(e, 8); }, "needs frame 2, the episode has 2 frames (missing)");
  const auto none = tiny_episode("n", 41);
  expect_error([&] { episode_window_video(none, 0); }, "episode 'n' field 'video': the window at row 0 needs video");
}

TEST(Windows, BatchNormalizesThenZeroesMaskedEntries) {
  // q01 = 0, q99 = 2 on every dim: y = 2 (x − 0) / 2 − 1 = x − 1 (within the ±5 clamp for x ≤ 6).
  normalization_stats s;
  s.mode = norm_mode::q01_q99;
  s.dim = 96;
  s.q01 = normalization_stats::table::Zero(1, 96);
  s.q99 = normalization_stats::table::Constant(1, 96, 2.0);
  const normalizer norm(s);
  const std::vector<episode> eps{tiny_episode("a", 4), tiny_episode("b", 6)};
  const std::vector<window_ref> refs{{1, 2}, {0, 0}, {1, 4}};
  window_batch<float> b;
  assemble_batch<float>(eps, refs, &norm, &norm, b);
  ASSERT_EQ(b.size(), 3);
  ASSERT_EQ(b.action.rows(), 96);
  EXPECT_EQ(b.valid_steps, (std::vector<index_t>{3, 3, 1}));
  for (std::size_t i = 0; i < refs.size(); ++i) {
    const auto& e = eps[refs[i].episode];
    const index_t k = refs[i].k;
    for (index_t j = 0; j < 32; ++j)
      for (index_t d = 0; d < 96; ++d) {
        const index_t r = k + 1 + j;
        const bool valid = r <= e.frames() - 1 && e.mask(r, d) != 0;
        const float want = valid ? float(r) + float(d) / 128.0f - 1.0f : 0.0f;
        ASSERT_FLOAT_EQ(b.sample_action(index_t(i))(j, d), want) << i << " " << j << " " << d;
        ASSERT_EQ(b.sample_mask(index_t(i))(j, d), valid ? 1.0f : 0.0f);
      }
    for (index_t d = 0; d < 96; ++d)
      ASSERT_FLOAT_EQ(b.sample_proprio(index_t(i))(d), e.mask(k, d) ? float(k) + float(d) / 128.0f - 1.0f : 0.0f);
  }
  // A sample binds to the training step's Eigen::Ref<const row-major matrix> without a copy.
  const Eigen::Ref<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> ref = b.sample_action(1);
  EXPECT_EQ(ref.data(), b.action.data() + 32 * 96);
  const Eigen::Ref<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> pref = b.sample_proprio(2);
  EXPECT_EQ(pref.data(), b.proprio.data() + 2 * 96);
  EXPECT_EQ(pref.rows(), 1);
  // Masked entries are exactly +0 (not −0 from a multiplication).
  EXPECT_FALSE(std::signbit(b.sample_action(2)(5, 0)));
  // The second call at the same batch size allocates nothing.
  const long n = wbwam::test::allocations_during([&] { assemble_batch<float>(eps, refs, &norm, &norm, b); });
  EXPECT_EQ(n, 0);
  // Raw (no normalizer).
  assemble_batch<float>(eps, refs, nullptr, nullptr, b);
  EXPECT_EQ(b.sample_action(0)(0, 1), 3.0f + 1.0f / 128.0f);
}

// ---------------------------------------------------------------------------------------------------

TEST(WindowStats, PoolsLikeTheReference) {
  // a: 4 rows (archive length 3), b: 3 rows (archive length 2); the third episode is not listed.
  std::vector<episode> eps{tiny_episode("a", 4, 0), tiny_episode("b", 3, 100), tiny_episode("unused", 5, 1000)};
  for (auto* e : {&eps[0], &eps[1]}) e->mask.col(50).setZero();  // a column without any valid value
  const std::vector<std::size_t> list{0, 1};
  const auto st = compute_window_stats(eps, list);
  ASSERT_EQ(st.action.horizon, 32);
  ASSERT_EQ(st.action.dim, 72);
  ASSERT_EQ(st.state.horizon, 0);
  // State, dim 0: archive states a0, a1, a2, b0, b1 = {0, 1, 2, 100, 101}.
  EXPECT_EQ(st.state.min(0, 0), 0.0);
  EXPECT_EQ(st.state.max(0, 0), 101.0);
  EXPECT_DOUBLE_EQ(st.state.mean(0, 0), 204.0 / 5);
  EXPECT_DOUBLE_EQ(st.state.std(0, 0), std::sqrt((40.8 * 40.8 + 39.8 * 39.8 + 38.8 * 38.8 + 59.2 * 59.2 + 60.2 * 60.2) / 5));
  EXPECT_EQ(st.state.q01(0, 0), 0.0);    // v[⌊0.04⌋]
  EXPECT_EQ(st.state.q99(0, 0), 100.0);  // v[⌊3.96⌋] = v[3]: the order statistic, not 100.96 (linear)
  // Hand dim 40 is valid on even rows only: a0, a2, b0.
  EXPECT_EQ(st.state.min(0, 40), 40.0 / 128);
  EXPECT_EQ(st.state.max(0, 40), 100.0 + 40.0 / 128);
  // Actions: s = 0 pools a1..a3, b1, b2; s = 1: a2, a3, b2; s = 2: a3; s = 3: nothing (zero stats).
  EXPECT_EQ(st.action.min(0, 0), 1.0);
  EXPECT_EQ(st.action.max(0, 0), 102.0);
  EXPECT_EQ(st.action.q99(0, 0), 101.0);
  EXPECT_EQ(st.action.min(1, 0), 2.0);
  EXPECT_DOUBLE_EQ(st.action.mean(1, 0), (2.0 + 3.0 + 102.0) / 3);
  EXPECT_EQ(st.action.min(2, 0), 3.0);
  EXPECT_EQ(st.action.max(2, 0), 3.0);
  EXPECT_EQ(st.action.std(2, 0), 0.0);
  EXPECT_EQ(st.action.max.row(3).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(st.state.q99(0, 50), 0.0);
  EXPECT_EQ(st.action.max.col(50).cwiseAbs().maxCoeff(), 0.0);
  // Downsample 2: bases at global archive rows 0, 2, 4 = a0, a2, b1.
  window_stats_options o;
  o.downsample = 2;
  const auto ds = compute_window_stats(eps, list, o);
  EXPECT_DOUBLE_EQ(ds.state.mean(0, 0), (0.0 + 2.0 + 101.0) / 3);
  EXPECT_EQ(ds.action.max(0, 0), 102.0);  // b1 + 1 = b2
  EXPECT_EQ(ds.action.min(1, 0), 2.0);    // a0 + 2; a2 + 2 is past a's end, b1 + 2 past b's
  EXPECT_EQ(ds.action.max(1, 0), 2.0);
  // All episodes when no list is given; the stats drive a normalizer.
  const auto all = compute_window_stats(eps);
  EXPECT_EQ(all.state.max(0, 0), 1003.0);
  const normalizer n(st.action);
  Eigen::Matrix<double, 32, 96, Eigen::RowMajor> chunk = Eigen::Matrix<double, 32, 96, Eigen::RowMajor>::Zero();
  chunk(0, 0) = 101.0;
  n.normalize(chunk);
  EXPECT_DOUBLE_EQ(chunk(0, 0), 1.0);  // at q99 of step 0
}

std::set<std::size_t> as_set(const std::vector<std::size_t>& v) { return {v.begin(), v.end()}; }

void expect_partition(const episode_split& s, std::size_t n) {
  EXPECT_TRUE(std::is_sorted(s.train.begin(), s.train.end()));
  EXPECT_TRUE(std::is_sorted(s.held_out.begin(), s.held_out.end()));
  std::vector<std::size_t> all = s.train;
  all.insert(all.end(), s.held_out.begin(), s.held_out.end());
  std::sort(all.begin(), all.end());
  ASSERT_EQ(all.size(), n);
  for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(all[i], i);
}

TEST(Splits, SequentialAsTheReference) {
  const std::vector<std::string> t(10, "x");
  const auto s = split_episodes(t, {split_mode::sequential, 0.2, 0});
  EXPECT_EQ(s.held_out, (std::vector<std::size_t>{8, 9}));  // ⌊10 · 0.8⌋ = 8
  expect_partition(s, 10);
  const auto one = split_episodes(std::vector<std::string>(3, "x"), {split_mode::sequential, 0.01, 0});
  EXPECT_EQ(one.held_out, (std::vector<std::size_t>{2}));  // ⌊2.97⌋ = 2
  EXPECT_TRUE(split_episodes(t, {split_mode::sequential, 0.0, 0}).held_out.empty());
}

TEST(Splits, TaskStratifiedAsTheReference) {
  const std::vector<std::string> t{"A", "A", "A", "B", "B", "C", "A", "B"};
  // A: {0,1,2,6}, ⌊4·0.34 + 0.5⌋ = 1 -> {6}; B: {3,4,7}, ⌊1.52⌋ = 1 -> {7}; C alone: none.
  const auto s = split_episodes(t, {split_mode::task_stratified, 0.34, 0});
  EXPECT_EQ(s.held_out, (std::vector<std::size_t>{6, 7}));
  expect_partition(s, t.size());
  // A with 0.6: ⌊2.9⌋ = 2 -> {2, 6}; B: ⌊2.3⌋ = 2 -> {4, 7}.
  EXPECT_EQ(split_episodes(t, {split_mode::task_stratified, 0.6, 0}).held_out,
            (std::vector<std::size_t>{2, 4, 6, 7}));
  // Every task once: nothing to stratify, the sequential split (⌊4 · 0.95⌋ = 3).
  const std::vector<std::string> u{"A", "B", "C", "D"};
  EXPECT_EQ(split_episodes(u, {split_mode::task_stratified, 0.05, 0}).held_out, (std::vector<std::size_t>{3}));
}

TEST(Splits, ByEpisodeIsSeededAndStratified) {
  std::vector<std::string> t;
  for (int i = 0; i < 60; ++i) t.push_back("task" + std::to_string(i % 6));  // 6 tasks x 10 episodes
  const split_options o{split_mode::by_episode, 0.2, 11};
  const auto s = split_episodes(t, o);
  expect_partition(s, t.size());
  EXPECT_EQ(s.held_out.size(), 12u);  // 2 per task
  std::map<std::string, int> per_task;
  for (auto i : s.held_out) ++per_task[t[i]];
  for (const auto& [task, c] : per_task) EXPECT_EQ(c, 2) << task;
  EXPECT_EQ(per_task.size(), 6u);
  EXPECT_EQ(split_episodes(t, o).held_out, s.held_out);  // deterministic
  bool differs = false;
  for (std::uint64_t seed = 12; seed < 16; ++seed)
    differs = differs || split_episodes(t, {split_mode::by_episode, 0.2, seed}).held_out != s.held_out;
  EXPECT_TRUE(differs);
  // Not simply the last ones (the reference's choice).
  EXPECT_NE(s.held_out, split_episodes(t, {split_mode::task_stratified, 0.2, 0}).held_out);
}

TEST(Splits, ByTaskHoldsOutWholeTasks) {
  std::vector<std::string> t;
  for (int i = 0; i < 40; ++i) t.push_back("task" + std::to_string((i * 7) % 8));  // 8 tasks x 5
  const split_options o{split_mode::by_task, 0.25, 3};
  const auto s = split_episodes(t, o);
  expect_partition(s, t.size());
  std::set<std::string> train_tasks, held_tasks;
  for (auto i : s.train) train_tasks.insert(t[i]);
  for (auto i : s.held_out) held_tasks.insert(t[i]);
  EXPECT_EQ(held_tasks.size(), 2u);  // ⌊8 · 0.25 + 0.5⌋ = 2
  EXPECT_EQ(train_tasks.size(), 6u);
  for (const auto& h : held_tasks) EXPECT_EQ(train_tasks.count(h), 0u) << h;
  EXPECT_EQ(s.held_out.size(), 10u);
  EXPECT_EQ(split_episodes(t, o).held_out, s.held_out);
  // From episodes: the task is the text.
  std::vector<episode> eps{tiny_episode("a", 3, 0, "s", "up"), tiny_episode("b", 3, 0, "s", "down"),
                           tiny_episode("c", 3, 0, "s", "up")};
  const auto se = split_episodes(eps, {split_mode::by_task, 0.5, 1});
  expect_partition(se, 3);
  EXPECT_TRUE(as_set(se.held_out) == (std::set<std::size_t>{0, 2}) || as_set(se.held_out) == (std::set<std::size_t>{1}));
}

TEST(Splits, Errors) {
  const std::vector<std::string> t{"A", "A"};
  expect_error([&] { split_episodes(t, {split_mode::by_task, 0.5, 0}); }, "at least 2 distinct tasks");
  expect_error([&] { split_episodes(t, {split_mode::sequential, 1.0, 0}); }, "held_out_fraction");
  expect_error([&] { split_episodes(t, {split_mode::sequential, -0.1, 0}); }, "held_out_fraction");
}

}  // namespace
