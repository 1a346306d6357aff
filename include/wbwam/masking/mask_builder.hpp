// SPDX-License-Identifier: BSD-3-Clause
// Building [B, T, D] action validity masks from what each sample's source annotates.
#pragma once

#include <array>
#include <cstddef>
#include <limits>
#include <span>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/core/fixed_string.hpp"
#include "wbwam/layout/action_layout.hpp"
#include "wbwam/layout/g1_wuji.hpp"

namespace wbwam {

/// A set of blocks of an action layout, named at compile time: `block_set<L>::of<"body", "root">()`
/// (an unknown block name is a compile error; a type that is not an ActionLayout too).
template <ActionLayout Layout>
struct block_set {
  std::array<bool, Layout::block_count> on{};

  template <fixed_string... Names>
  static constexpr block_set of() {
    static_assert(((detail::layout_block_index<Layout>(Names.view()) < Layout::block_count) && ...),
                  "this action layout has no block with that name");
    block_set s;
    ((s.on[detail::layout_block_index<Layout>(Names.view())] = true), ...);
    return s;
  }
  static constexpr block_set all() {
    block_set s;
    for (bool& b : s.on) b = true;
    return s;
  }
  static constexpr block_set none() { return block_set{}; }
  constexpr bool contains(std::size_t block_index) const { return on[block_index]; }
  friend constexpr bool operator==(const block_set&, const block_set&) = default;
};

/// What one training sample carries: the blocks its source annotates, whether it has video, and how
/// many chunk rows lie before its episode's end (rows t ≥ valid_steps are temporal padding).
template <ActionLayout Layout>
struct sample_annotation {
  block_set<Layout> blocks = block_set<Layout>::all();
  bool has_video = true;
  index_t valid_steps = std::numeric_limits<index_t>::max();
};

/// Writes the validity mask of a batch into `mask` ([B, T, Layout::dim], 1 = valid):
///   M_btd = 1  iff  t < valid_steps_b  and  d lies in a block that sample b annotates.
/// The layout padding (dims semantic_dim .. dim − 1, 72..95 for G1 + Wuji) is always 0. Optionally
/// copies the per-sample has_video flags into `has_video` (empty span: skipped). Cold-path friendly
/// but allocation-free. Errors: mask width ≠ Layout::dim, samples.size() ≠ B, has_video.size() ∉ {0, B},
/// negative valid_steps.
template <ActionLayout Layout, TensorBackend Backend>
void build_action_mask(typename Backend::view mask,
                       std::span<const sample_annotation<Layout>> samples,
                       std::span<bool> has_video = {}) {
  using Scalar = typename Backend::scalar;
  const shape3 s = Backend::shape(typename Backend::const_view(mask));
  WBWAM_CHECK_SIZE(s.dim, static_cast<index_t>(Layout::dim), "action mask width (the layout's padded dim)");
  WBWAM_CHECK_SIZE(static_cast<index_t>(samples.size()), s.batch, "sample annotations per batch entry");
  WBWAM_CHECK(has_video.empty() || static_cast<index_t>(has_video.size()) == s.batch,
              "has_video flags: expected 0 (skip) or ", s.batch, " entries, got ", has_video.size());
  for (index_t b = 0; b < s.batch; ++b) {
    const sample_annotation<Layout>& a = samples[static_cast<std::size_t>(b)];
    WBWAM_CHECK(a.valid_steps >= 0, "sample ", b, " valid_steps: expected >= 0, got ", a.valid_steps);
    if (!has_video.empty()) has_video[static_cast<std::size_t>(b)] = a.has_video;
    for (index_t t = 0; t < s.horizon; ++t) {
      index_t d = 0;
      for (std::size_t k = 0; k < Layout::block_count; ++k) {
        const Scalar value = (t < a.valid_steps && a.blocks.contains(k)) ? Scalar(1) : Scalar(0);
        for (std::size_t j = 0; j < Layout::sizes[k]; ++j, ++d) Backend::at(mask, b, t, d) = value;
      }
      for (; d < s.dim; ++d) Backend::at(mask, b, t, d) = Scalar(0);  // layout padding
    }
  }
}

/// The data sources of WB-WAM and what they annotate (G1 + two Wuji hands).
enum class g1_source {
  video_body_hand,  ///< teleoperation / real robot: video, body, root and both hands
  video_hand,       ///< egocentric hand video: video and hands; body and root unavailable
  text_body,        ///< motion-capture clips with text: body and root; no video, hands unavailable
};

/// The annotation of a sample from `source` whose episode ends `valid_steps` rows into the chunk.
constexpr sample_annotation<g1_wuji_layout> g1_annotation(g1_source source,
                                                          index_t valid_steps = std::numeric_limits<index_t>::max()) {
  using set = block_set<g1_wuji_layout>;
  switch (source) {
    case g1_source::video_body_hand:
      return {set::all(), true, valid_steps};
    case g1_source::video_hand:
      return {set::of<"left_hand", "right_hand">(), true, valid_steps};
    case g1_source::text_body:
      return {set::of<"body", "root">(), false, valid_steps};
  }
  return {set::none(), false, valid_steps};
}

}  // namespace wbwam
