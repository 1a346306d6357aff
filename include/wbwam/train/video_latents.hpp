// SPDX-License-Identifier: BSD-3-Clause
// The video latents of one training window (docs/trainer.md "Video latents"): the 9 frames of the
// window at state row k (rows k, k + 4, …, k + 32; data/windows.hpp episode_window_video) through
// the frozen latent encoder (model/encoders.hpp patch_latent_encoder) into the latent grid of the
// reference's shape arithmetic (flow-matching.md §b.2 "Shapes"): the Wan2.2 VAE compresses time by 4
// with a causal first frame, so 9 frames → (9 − 1)/4 + 1 = 3 latent frames, and space by one token
// per patch (a 32 × 32 frame with 4 × 4 patches → an 8 × 8 grid). The miniature encoder is linear
// and per frame, so the temporal compression is the causal grouping of the VAE applied to pixels:
//
//   x_f        = byte / 127.5 − 1                        (pixels to [−1, 1], the VAE's input range)
//   latent 0   = E(x_0)                                  (the conditioning frame alone)
//   latent t   = E(¼ Σ_{f = 4t − 3}^{4t} x_f),  t = 1, 2   (= the mean of the four frames' latents)
//
// Padding frames past the episode's end (image_is_pad) are the last frame repeated (the indices are
// clamped, as the reference's). Errors name the episode and the field: no frames, a window start
// without a frame, frames of another size than the encoder's, a latent buffer that does not match
// the encoder's grid, an encoder whose latent width is not the model's.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <string_view>
#include <type_traits>

#include "wbwam/data/episode.hpp"
#include "wbwam/data/windows.hpp"
#include "wbwam/model/encoders.hpp"
#include "wbwam/model/masks.hpp"
#include "wbwam/model/mot.hpp"

namespace wbwam::train {

/// Latent frames of a 9-frame window at the VAE's temporal compression 4: 3.
inline constexpr index_t window_latent_frames = (data::window_video_frames - 1) / data::video_frame_ratio + 1;
static_assert(window_latent_frames == 3);

/// The latent grid of a window for `enc`: {3, grid_height, grid_width}.
template <class Scalar>
model::video_grid window_latent_grid(const model::patch_latent_encoder<Scalar>& enc) {
  return enc.grid(window_latent_frames);
}

/// Throws unless `enc`'s latent width equals the model's `latent_channels` (naming both).
template <class Scalar>
void check_video_encoder(const model::patch_latent_encoder<Scalar>& enc, const model::mot_config& model,
                         std::string_view where) {
  WBWAM_CHECK(enc.latent_channels() == model.latent_channels && enc.config().channels == 3, where,
              ": the latent encoder gives ", enc.latent_channels(), " channels per token from ", enc.config().channels,
              "-channel frames; the model's latent_channels is ", model.latent_channels, " (RGB frames expected)");
}

/// Writes the [3 · grid_h · grid_w, latent_channels] latents of the window at k of `e` (frame-major,
/// the MoT's order) into `latents`, using `pixels` ([height, width · 3]) as scratch; allocation-free
/// once `pixels` has its size. Throws as described above.
template <class Scalar>
void encode_window_video(const model::patch_latent_encoder<Scalar>& enc, const data::episode& e, index_t k,
                         nn::matrix<Scalar>& pixels, std::type_identity_t<nn::mref<Scalar>> latents) {
  const data::window_video w = data::episode_window_video(e, k);  // no frames / no frame at k / missing
  const auto& v = e.video;
  const auto& c = enc.config();
  WBWAM_CHECK(v.height == c.height && v.width == c.width, "episode '", e.name, "' field 'video': frames of ",
              v.height, " x ", v.width, ", the latent encoder expects ", c.height, " x ", c.width);
  const index_t tpf = enc.tokens_per_frame();
  WBWAM_CHECK(latents.rows() == window_latent_frames * tpf && latents.cols() == enc.latent_channels(), "episode '",
              e.name, "' window at row ", k, ": the latent buffer is [", latents.rows(), ", ", latents.cols(),
              "], the encoder's grid needs [", window_latent_frames * tpf, ", ", enc.latent_channels(), "] (",
              window_latent_frames, " frames of ", enc.grid_height(), " x ", enc.grid_width(), " tokens)");
  const index_t rowlen = c.width * 3;
  if (pixels.rows() != c.height || pixels.cols() != rowlen) pixels.resize(c.height, rowlen);
  const std::size_t frame_bytes = static_cast<std::size_t>(c.height * rowlen);
  for (index_t t = 0; t < window_latent_frames; ++t) {
    const index_t first = t == 0 ? 0 : data::video_frame_ratio * t - (data::video_frame_ratio - 1);
    const index_t last = t == 0 ? 0 : data::video_frame_ratio * t;
    const double scale = 1.0 / (127.5 * static_cast<double>(last - first + 1));
    pixels.setZero();
    for (index_t f = first; f <= last; ++f) {
      const std::uint8_t* src = v.pixels.data() + static_cast<std::size_t>(w.index[static_cast<std::size_t>(f)]) * frame_bytes;
      for (index_t i = 0; i < c.height; ++i)
        for (index_t j = 0; j < rowlen; ++j)
          pixels(i, j) += static_cast<Scalar>(static_cast<double>(src[i * rowlen + j]) * scale);
    }
    pixels.array() -= Scalar(1);
    enc.encode_frame(pixels, latents.middleRows(t * tpf, tpf));
  }
}

/// Decoded latent frame → RGB8 bytes ([height, width, 3]): byte = round(127.5 · (x + 1)) clamped to
/// [0, 255] (the inverse of the pixel map above; for looking at predictions).
template <class Scalar>
void decode_latent_frame(const model::patch_latent_encoder<Scalar>& enc, std::type_identity_t<nn::cref<Scalar>> latents,
                         nn::matrix<Scalar>& pixels, std::span<std::uint8_t> rgb) {
  const auto& c = enc.config();
  WBWAM_CHECK(rgb.size() == static_cast<std::size_t>(c.height * c.width * 3), "decode_latent_frame: expected ",
              c.height * c.width * 3, " bytes, got ", rgb.size());
  pixels.resize(c.height, c.width * 3);
  enc.decode_frame(latents, pixels);
  for (index_t i = 0; i < c.height; ++i)
    for (index_t j = 0; j < c.width * 3; ++j) {
      const double b = std::round(127.5 * (static_cast<double>(pixels(i, j)) + 1.0));
      rgb[static_cast<std::size_t>(i * c.width * 3 + j)] = static_cast<std::uint8_t>(b < 0 ? 0 : (b > 255 ? 255 : b));
    }
}

}  // namespace wbwam::train
