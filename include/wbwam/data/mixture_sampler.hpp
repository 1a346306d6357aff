// SPDX-License-Identifier: BSD-3-Clause
// A seeded, resumable, data-parallel-shardable mixture sampler over data sources.
//
// Sources carry raw weights w_i ≥ 0 normalised to probabilities (reference WBMixtureDataset,
// `use_weight_normalization: true`; flow-matching.md §b.3 "Source mixing"):
//   per_source (default):  P(i) = w_i / Σ_j w_j                  — the paper's mixture ratio, e.g.
//                          Stage I 3 : 1 : 1 = 0.6 / 0.2 / 0.2 of the draws;
//   per_window:            P(i) = n_i w_i / Σ_j n_j w_j           — the reference's weighted lengths
//                          (`_normalized_weights`: a weight scales each window's share).
// A draw is a source, then a window uniformly among the source's n_i windows (with replacement).
//
// Draw p (0 ≤ p < B) of global step s is a pure function of (seed, s·B + p): a pcg32 seeded with
// SplitMix64(seed ⊕ SplitMix64(s·B + p)). So the state is just (seed, step); restoring it continues
// the exact sequence, and rank r of W data-parallel workers takes positions [r·B/W, (r+1)·B/W) of
// every global step — the union of the ranks' draws is the single-process draw.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "wbwam/data/windows.hpp"

namespace wbwam::data {

struct mixture_source {
  std::string name;
  double weight = 1;          ///< raw weight ≥ 0
  std::uint64_t windows = 0;  ///< the source's window count; 0 is an error naming the source
  friend bool operator==(const mixture_source&, const mixture_source&) = default;
};

enum class mixture_weighting { per_source, per_window };

/// The Stage I default mixture (paper; not in the released configs, §b.3): video + body + hand 3 :
/// video + hand 1 : text + body 1, under the source names of masking/mask_builder.hpp's g1_source.
inline std::vector<std::pair<std::string, double>> stage1_mixture_weights() {
  return {{"video_body_hand", 3.0}, {"video_hand", 1.0}, {"text_body", 1.0}};
}

struct mixture_draw {
  std::uint32_t source = 0;
  std::uint64_t window = 0;
  friend bool operator==(const mixture_draw&, const mixture_draw&) = default;
};

/// Everything that determines the sampler's future draws (a small struct; JSON via to_json /
/// sampler_state_from_json). restore() refuses a state of other sources, weights or batch size.
struct sampler_state {
  std::uint64_t seed = 0;
  std::uint64_t step = 0;  ///< the next global step
  std::uint64_t global_batch = 0;
  mixture_weighting weighting = mixture_weighting::per_source;
  std::vector<mixture_source> sources;
  friend bool operator==(const sampler_state&, const sampler_state&) = default;
};

inline std::string to_json(const sampler_state& s);
/// Parses the JSON of to_json; unknown or missing keys and wrong types are errors naming the key.
inline sampler_state sampler_state_from_json(std::string_view text);

class mixture_sampler {
 public:
  /// Errors: no source, a duplicate name, a source with no windows, a negative or non-finite weight,
  /// all weights 0, global_batch = 0 (each names the source or the value).
  mixture_sampler(std::vector<mixture_source> sources, std::uint64_t global_batch, std::uint64_t seed,
                  mixture_weighting weighting = mixture_weighting::per_source);

  const std::vector<mixture_source>& sources() const { return state_.sources; }
  /// The normalised probability of each source.
  const std::vector<double>& probabilities() const { return p_; }
  std::uint64_t step() const { return state_.step; }
  std::uint64_t global_batch() const { return state_.global_batch; }

  /// Draw `position` of global step `step` (does not change the state).
  mixture_draw draw(std::uint64_t step, std::uint64_t position) const;

  /// The next global step's draws of `rank` of `world` workers (out.size() = global_batch / world;
  /// global_batch must divide by world), then advances the step. Allocation-free.
  void next(std::span<mixture_draw> out, std::uint32_t rank = 0, std::uint32_t world = 1);

  sampler_state state() const { return state_; }
  void restore(const sampler_state& s);

 private:
  sampler_state state_;
  std::vector<double> p_, cum_;
};

/// Windows grouped by their episode's source, in first-appearance order.
struct source_windows {
  std::string name;
  std::vector<window_ref> windows;
};
inline std::vector<source_windows> group_by_source(std::span<const episode> episodes,
                                                   std::span<const window_ref> windows);

/// The groups in the order of `weights` with their mixture_source entries. Errors: a weighted source
/// without windows ("empty source 'video_hand'"), a source of the data without a weight (nothing is
/// dropped silently), duplicate names.
struct weighted_sources {
  std::vector<source_windows> groups;
  std::vector<mixture_source> sources;
  const window_ref& operator[](const mixture_draw& d) const { return groups[d.source].windows[d.window]; }
};
inline weighted_sources weigh_sources(std::span<const source_windows> groups,
                                      std::span<const std::pair<std::string, double>> weights);

}  // namespace wbwam::data

#include "wbwam/data/detail/mixture_sampler_impl.hpp"
