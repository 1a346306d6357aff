// SPDX-License-Identifier: BSD-3-Clause
// Implementation of eval/episode_windows.hpp.
#pragma once

#include <algorithm>

#include "wbwam/eval/episode_windows.hpp"

namespace wbwam::eval {

inline std::vector<data::window_ref> window_starts(std::span<const data::episode> episodes, index_t future,
                                                   index_t stride) {
  WBWAM_CHECK(future >= 1 && stride >= 1, "window_starts: expected future >= 1 and stride >= 1, got ", future, ", ",
              stride);
  std::vector<data::window_ref> out;
  for (std::size_t e = 0; e < episodes.size(); ++e)
    for (index_t k = 0; k + future <= episodes[e].frames() - 1; k += stride) out.push_back({std::uint32_t(e), k});
  return out;
}

inline std::vector<demo_window> demo_windows(std::span<const data::episode> episodes,
                                             std::span<const data::window_ref> refs, index_t future) {
  WBWAM_CHECK(future >= 1, "demo_windows: expected future >= 1, got ", future);
  std::vector<demo_window> out;
  out.reserve(refs.size());
  for (std::size_t i = 0; i < refs.size(); ++i) {
    const auto& r = refs[i];
    WBWAM_CHECK(r.episode < episodes.size(), "demo_windows: window ", i, ": episode ", r.episode, " of ",
                episodes.size());
    const data::episode& e = episodes[r.episode];
    WBWAM_CHECK(e.rows.cols() == row_dim, "demo_windows: window ", i, " ('", e.name, "'): expected rows of ", row_dim,
                " dims, got ", e.rows.cols());
    WBWAM_CHECK(r.k >= 0 && r.k + future <= e.frames() - 1, "demo_windows: window ", i, " ('", e.name, "' at row ",
                r.k, "): expected ", future, " recorded rows after it, the episode has ", e.frames(), " rows");
    demo_window w;
    w.previous = e.rows.row(std::max<index_t>(r.k - 1, 0)).cast<double>();
    w.state = e.rows.row(r.k).cast<double>();
    w.future = e.rows.middleRows(r.k + 1, future).cast<double>();
    w.text = e.text;
    out.push_back(std::move(w));
  }
  return out;
}

}  // namespace wbwam::eval
