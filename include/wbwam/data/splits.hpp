// SPDX-License-Identifier: BSD-3-Clause
// Held-out splits of a list of episodes, deterministic and disjoint (train ∪ held_out = all, each
// index once, both in ascending order).
//
//  - sequential      (reference `val_split_mode: sequential`, wb_dataset.py `_load_selected_episodes`):
//                    the last n − max(1, ⌊n (1 − p)⌋) episodes (at least one stays in training).
//  - task_stratified (reference `val_split_mode: task_stratified`, `_task_stratified_episode_split`;
//                    flow-matching.md §b.10 "a task-stratified 5 % validation split"): for every task
//                    (= episode text) with ≥ 2 episodes, its last clamp(⌊m p + 0.5⌋, 1, m − 1)
//                    episodes; if that holds out nothing, the sequential split. The seed is unused,
//                    as in the reference.
//  - by_episode      seeded: the same per-task counts as task_stratified, but which episodes of each
//                    task are held out is drawn at random (every task with ≥ 2 episodes is in both).
//  - by_task         seeded: clamp(⌊T p + 0.5⌋, 1, T − 1) of the T tasks drawn at random and all their
//                    episodes held out (held-out tasks are never seen in training); needs T ≥ 2.
// p = 0 (or a single episode) holds out nothing, as the reference (val_set_proportion ≤ 1e-6).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "wbwam/data/episode.hpp"

namespace wbwam::data {

enum class split_mode { sequential, task_stratified, by_episode, by_task };

struct split_options {
  split_mode mode = split_mode::task_stratified;
  double held_out_fraction = 0.05;  ///< reference val_set_proportion
  std::uint64_t seed = 0;           ///< by_episode and by_task only
};

struct episode_split {
  std::vector<std::size_t> train, held_out;
};

/// The split of episodes whose tasks are `tasks[i]`.
inline episode_split split_episodes(std::span<const std::string> tasks, const split_options& options = {});
/// The same with tasks = each episode's text.
inline episode_split split_episodes(std::span<const episode> episodes, const split_options& options = {});

}  // namespace wbwam::data

#include "wbwam/data/detail/splits_impl.hpp"
