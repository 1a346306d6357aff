// SPDX-License-Identifier: BSD-3-Clause
// Masks from source annotations: G1 sources, temporal padding, layout padding, a generic layout.
#include "wbwam/masking/mask_builder.hpp"

#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"

namespace {
using namespace wbwam;
using EB = eigen_backend<double>;
using L = g1_wuji_layout;

TEST(MaskBuilder, G1SourcesMarkTheirBlocksAndTheLayoutPaddingIsAlwaysZero) {
  const std::array<sample_annotation<L>, 4> samples{
      g1_annotation(g1_source::video_body_hand), g1_annotation(g1_source::video_hand),
      g1_annotation(g1_source::text_body), g1_annotation(g1_source::video_body_hand, 10)};
  EB::tensor mask = EB::make({4, 32, 96});
  mask.data.setConstant(0.25);  // every entry must be overwritten
  std::array<bool, 4> has_video{};
  build_action_mask<L, EB>(EB::view_of(mask), samples, has_video);
  EXPECT_EQ(has_video, (std::array<bool, 4>{true, true, false, true}));
  for (index_t t = 0; t < 32; ++t)
    for (index_t d = 0; d < 96; ++d) {
      // body 0..28, root 29..31, left hand 32..51, right hand 52..71, padding 72..95 (by hand)
      const bool body_root = d < 32, hands = d >= 32 && d < 72;
      auto m = [&](index_t b) { return EB::at(EB::view_of(std::as_const(mask)), b, t, d); };
      EXPECT_EQ(m(0), (body_root || hands) ? 1.0 : 0.0) << t << "," << d;
      EXPECT_EQ(m(1), hands ? 1.0 : 0.0) << t << "," << d;
      EXPECT_EQ(m(2), body_root ? 1.0 : 0.0) << t << "," << d;
      EXPECT_EQ(m(3), (t < 10 && (body_root || hands)) ? 1.0 : 0.0) << "temporal padding " << t << "," << d;
    }
}

TEST(MaskBuilder, IsGenericOverAnyLayoutAndBackend) {
  using small = named_action_layout<"small", 8, block<"arm", 2>, block<"gripper", 1>, block<"base", 3>>;
  const std::vector<sample_annotation<small>> samples{
      {block_set<small>::of<"gripper", "base">(), false, 2},
      {block_set<small>::all(), true, 0},
  };
  using PB = plain_backend<float>;
  PB::tensor mask = PB::make({2, 3, 8});
  build_action_mask<small, PB>(PB::view_of(mask), samples);
  const float expect0[8] = {0, 0, 1, 1, 1, 1, 0, 0};
  for (index_t t = 0; t < 3; ++t)
    for (index_t d = 0; d < 8; ++d) {
      EXPECT_EQ(PB::at(PB::view_of(std::as_const(mask)), 0, t, d), t < 2 ? expect0[d] : 0.0f);
      EXPECT_EQ(PB::at(PB::view_of(std::as_const(mask)), 1, t, d), 0.0f) << "valid_steps 0: all temporal padding";
    }
}

TEST(MaskBuilder, BadInputIsAnError) {
  const std::array<sample_annotation<L>, 2> two{g1_annotation(g1_source::video_hand),
                                                g1_annotation(g1_source::text_body)};
  EB::tensor narrow = EB::make({2, 4, 72});
  EXPECT_THROW((build_action_mask<L, EB>(EB::view_of(narrow), two)), wbwam::error);
  EB::tensor three = EB::make({3, 4, 96});
  EXPECT_THROW((build_action_mask<L, EB>(EB::view_of(three), two)), wbwam::error);
  EB::tensor ok = EB::make({2, 4, 96});
  std::array<bool, 1> flags{};
  EXPECT_THROW((build_action_mask<L, EB>(EB::view_of(ok), two, flags)), wbwam::error);
  std::array<sample_annotation<L>, 2> neg = two;
  neg[1].valid_steps = -3;
  EXPECT_THROW((build_action_mask<L, EB>(EB::view_of(ok), neg)), wbwam::error);
}

}  // namespace
