// SPDX-License-Identifier: BSD-3-Clause
// MaskStrategy: the shipped strategies model it on both backends; near-misses do not.
#include <span>
#include <string_view>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/masking.hpp"

namespace wbwam::static_tests {

using EB = eigen_backend<double>;
using EF = eigen_backend<float>;
using PB = plain_backend<double>;

static_assert(MaskStrategy<reference_masking, EB>);
static_assert(MaskStrategy<reference_masking, EF>);
static_assert(MaskStrategy<reference_masking, PB>);
static_assert(MaskStrategy<masked_mean_masking, EB>);
static_assert(MaskStrategy<masked_mean_masking, PB>);
static_assert(MaskStrategy<no_masking, EB>);
static_assert(MaskStrategy<no_masking, PB>);

// Negative: no loss.
struct prepare_only {
  static constexpr std::string_view name = "prepare_only";
  template <TensorBackend B>
  void prepare(typename B::view, typename B::view, typename B::view, typename B::const_view) const {}
};
static_assert(!MaskStrategy<prepare_only, EB>);

// Negative: no name.
struct nameless {
  template <TensorBackend B>
  void prepare(typename B::view, typename B::view, typename B::view, typename B::const_view) const {}
  template <TensorBackend B>
  typename B::scalar loss(typename B::const_view,
                          typename B::const_view,
                          typename B::const_view,
                          std::span<const typename B::scalar>,
                          typename B::view) const {
    return {};
  }
};
static_assert(!MaskStrategy<nameless, EB>);

// Negative: a loss without the gradient output.
struct no_gradient {
  static constexpr std::string_view name = "no_gradient";
  template <TensorBackend B>
  void prepare(typename B::view, typename B::view, typename B::view, typename B::const_view) const {}
  template <TensorBackend B>
  typename B::scalar loss(typename B::const_view,
                          typename B::const_view,
                          typename B::const_view,
                          std::span<const typename B::scalar>) const {
    return {};
  }
};
static_assert(!MaskStrategy<no_gradient, EB>);

// Negative: not a backend.
static_assert(!MaskStrategy<reference_masking, int>);

// The mask builder takes ActionLayouts only: an unnamed layout or a non-layout type is rejected by
// the constraint (no instantiation error inside the builder).
template <class L>
concept builds_masks = requires(typename EB::view mask, std::span<const sample_annotation<L>> samples) {
  build_action_mask<L, EB>(mask, samples);
};
static_assert(builds_masks<g1_wuji_layout>);
static_assert(!builds_masks<int>);
static_assert(!builds_masks<action_layout<8, block<"arm", 7>>>);
static_assert(!builds_masks<Eigen::Matrix<double, 96, 1>>);

// A layout that is not derived from action_layout works with block_set (it is data only).
struct hand_written_layout {
  static constexpr std::string_view name = "hand_written";
  static constexpr std::size_t dim = 8, semantic_dim = 4, block_count = 2;
  static constexpr std::array<std::string_view, 2> names{"a", "b"};
  static constexpr std::array<std::size_t, 2> sizes{3, 1};
};
static_assert(builds_masks<hand_written_layout>);
static_assert(block_set<hand_written_layout>::of<"b">().contains(1) && !block_set<hand_written_layout>::of<"b">().contains(0));

// The G1 source annotations are compile-time data.
constexpr auto hand_only = g1_annotation(g1_source::video_hand);
static_assert(hand_only.has_video);
static_assert(!hand_only.blocks.contains(g1_wuji_layout::index<"body">));
static_assert(hand_only.blocks.contains(g1_wuji_layout::index<"right_hand">));
static_assert(!g1_annotation(g1_source::text_body).has_video);
static_assert(g1_annotation(g1_source::text_body).blocks == block_set<g1_wuji_layout>::of<"body", "root">());
static_assert(g1_annotation(g1_source::video_body_hand).blocks == block_set<g1_wuji_layout>::all());

}  // namespace wbwam::static_tests
