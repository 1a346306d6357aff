// SPDX-License-Identifier: BSD-3-Clause
// The trainer tests' data: three short motions of 45 rows at 20 Hz, source "robot", instructions
// "raise both hands", "wave", "squat" — smooth sinusoids on the 72 semantic dims,
//   row(t, d) = amplitude · sin(ω_e · t + 0.37 · d + 2e + phase),  ω_e = 0.1 (e + 1)  (0 when `still`),
// padding masked, deterministic. `still`: each episode holds one pose (a different one per
// instruction), so the chunk is a function of the instruction alone.
#pragma once

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "wbwam/data/episode.hpp"

namespace wbwam::test {

struct tiny_episode_options {
  double phase = 0.0;
  double amplitude = 0.3;
  bool still = false;
  std::string prefix = "tiny/";  ///< episode names: prefix + index
};

inline std::vector<data::episode> tiny_episodes(const tiny_episode_options& o = {}) {
  const char* texts[] = {"raise both hands", "wave", "squat"};
  std::vector<data::episode> out;
  for (int e = 0; e < 3; ++e) {
    data::episode ep;
    ep.name = o.prefix + std::to_string(e);
    ep.source = "robot";
    ep.text = texts[e];
    ep.fps = 20;
    ep.rows = data::episode::table::Zero(45, data::row_dim);
    ep.mask = data::episode::mask_table::Zero(45, data::row_dim);
    const double omega = o.still ? 0.0 : 0.1 * (e + 1);
    for (index_t t = 0; t < 45; ++t)
      for (index_t d = 0; d < 72; ++d) {
        ep.rows(t, d) = static_cast<float>(o.amplitude * std::sin(omega * double(t) + 0.37 * double(d) + 2 * e + o.phase));
        ep.mask(t, d) = 1;
      }
    out.push_back(std::move(ep));
  }
  return out;
}

}  // namespace wbwam::test
