// SPDX-License-Identifier: BSD-3-Clause
// The MoT's action and proprio widths derived from an ActionLayout (layout/action_layout.hpp): the
// action chunk rows and the proprio state are the layout's padded width (96 for g1_wuji_layout;
// reference `training/configs/data/wb.yaml`, `action_target_dim: 96`, the state padded likewise).
#pragma once

#include <string_view>

#include "wbwam/config.hpp"
#include "wbwam/layout/action_layout.hpp"
#include "wbwam/model/mot.hpp"

namespace wbwam::model {

/// `base` with action_channels = proprio_dim = Layout::dim; every other field is kept.
///   const mot_config c = mot_config_for<g1_wuji_layout>();   // 96 / 96, the other defaults
template <ActionLayout Layout>
constexpr mot_config mot_config_for(mot_config base = {}) {
  base.action_channels = static_cast<index_t>(Layout::dim);
  base.proprio_dim = static_cast<index_t>(Layout::dim);
  return base;
}

/// The miniature action-only MoT of the examples and trainer tests (docs/trainer.md): the layout's
/// widths, the video expert idle (16 wide, FFN 32, 4 latent channels: no sample carries video), the
/// action expert 64 wide (FFN 256), 2 layers, 2 heads × 16, text and frequency embeddings 64 wide.
template <ActionLayout Layout>
constexpr mot_config miniature_action_config() {
  mot_config m = mot_config_for<Layout>();
  m.video_dim = 16, m.video_ffn = 32, m.latent_channels = 4;
  m.action_dim = 64, m.action_ffn = 256, m.layers = 2;
  m.heads = 2, m.head_dim = 16, m.text_dim = 64, m.freq_dim = 64;
  return m;
}

/// Throws wbwam::error unless `c` has the widths mot_config_for<Layout> gives (naming the layout,
/// the field, the expected and the actual width). `what` prefixes the message.
template <ActionLayout Layout>
void check_config_for_layout(const mot_config& c, std::string_view what = "mot_config") {
  WBWAM_CHECK(c.action_channels == static_cast<index_t>(Layout::dim), what, ": action layout '", Layout::name,
              "' expects action_channels = ", Layout::dim, ", got ", c.action_channels);
  WBWAM_CHECK(c.proprio_dim == static_cast<index_t>(Layout::dim), what, ": action layout '", Layout::name,
              "' expects proprio_dim = ", Layout::dim, ", got ", c.proprio_dim);
}

}  // namespace wbwam::model
