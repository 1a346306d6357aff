// SPDX-License-Identifier: BSD-3-Clause
// The tiny MoT the model tests share: every width small enough for central differences over every
// parameter, the head dim 6 so that the 3-D RoPE splits it 2 / 2 / 2.
#pragma once

#include "wbwam/model/mot.hpp"

namespace wbwam::test {

inline model::mot_config tiny_mot_config(index_t action_channels = 4) {
  model::mot_config c;
  c.video_dim = 8;
  c.video_ffn = 10;
  c.action_dim = 6;
  c.action_ffn = 7;
  c.heads = 2;
  c.head_dim = 6;
  c.layers = 2;
  c.latent_channels = 3;
  c.action_channels = action_channels;
  c.proprio_dim = 5;
  c.text_dim = 7;
  c.freq_dim = 8;
  return c;
}

}  // namespace wbwam::test
