// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <algorithm>
#include <cmath>
#include <map>

#include "wbwam/core/random.hpp"
#include "wbwam/data/detail/draw.hpp"
#include "wbwam/data/splits.hpp"

namespace wbwam::data {

namespace detail {

/// Fisher–Yates shuffle with unbiased bounded draws.
template <class T>
void shuffle(std::vector<T>& v, pcg32& g) {
  for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[static_cast<std::size_t>(uniform_below(g, i))]);
}

inline std::size_t held_count(std::size_t m, double p) {
  const auto c = static_cast<std::size_t>(static_cast<double>(m) * p + 0.5);
  return std::min(std::max<std::size_t>(c, 1), m - 1);
}

}  // namespace detail

inline episode_split split_episodes(std::span<const std::string> tasks, const split_options& o) {
  WBWAM_CHECK(std::isfinite(o.held_out_fraction) && o.held_out_fraction >= 0 && o.held_out_fraction < 1,
              "split_episodes: held_out_fraction: expected a value in [0, 1), got ", o.held_out_fraction);
  const std::size_t n = tasks.size();
  std::vector<std::uint8_t> held(n, 0);
  const double p = o.held_out_fraction;
  auto sequential = [&] {
    const auto split = std::max<std::size_t>(1, static_cast<std::size_t>(static_cast<double>(n) * (1.0 - p)));
    for (std::size_t i = std::min(split, n - 1); i < n; ++i) held[i] = 1;
  };
  if (p > 1e-6 && n > 1) {
    // Tasks in order of first appearance, each with its episode positions in order.
    std::vector<std::vector<std::size_t>> groups;
    std::map<std::string, std::size_t> slot;
    for (std::size_t i = 0; i < n; ++i) {
      const auto [it, fresh] = slot.emplace(tasks[i], groups.size());
      if (fresh) groups.emplace_back();
      groups[it->second].push_back(i);
    }
    pcg32 g(o.seed, 0x73706c6974ULL);  // stream "split"
    switch (o.mode) {
      case split_mode::sequential:
        sequential();
        break;
      case split_mode::task_stratified:
      case split_mode::by_episode: {
        bool any = false;
        for (auto& pos : groups) {
          if (pos.size() <= 1) continue;
          const std::size_t c = detail::held_count(pos.size(), p);
          if (o.mode == split_mode::by_episode) detail::shuffle(pos, g);
          for (std::size_t j = pos.size() - c; j < pos.size(); ++j) held[pos[j]] = 1;
          any = true;
        }
        if (!any) sequential();
        break;
      }
      case split_mode::by_task: {
        WBWAM_CHECK(groups.size() >= 2, "split_episodes: by_task needs at least 2 distinct tasks, got ", groups.size());
        std::vector<std::size_t> order(groups.size());
        for (std::size_t t = 0; t < order.size(); ++t) order[t] = t;
        detail::shuffle(order, g);
        const std::size_t c = detail::held_count(groups.size(), p);
        for (std::size_t t = 0; t < c; ++t)
          for (std::size_t i : groups[order[t]]) held[i] = 1;
        break;
      }
    }
  }
  episode_split s;
  for (std::size_t i = 0; i < n; ++i) (held[i] ? s.held_out : s.train).push_back(i);
  return s;
}

inline episode_split split_episodes(std::span<const episode> episodes, const split_options& o) {
  std::vector<std::string> tasks;
  tasks.reserve(episodes.size());
  for (const auto& e : episodes) tasks.push_back(e.text);
  return split_episodes(tasks, o);
}

}  // namespace wbwam::data
