// SPDX-License-Identifier: BSD-3-Clause
// Encoder policies for the MoT's inputs. The real model feeds UMT5 text embeddings and Wan2.2 VAE
// latents; both are out of reach here, so the MoT only asks for two concepts:
//  - TextEncoder:   a string → [L, text_dim] embeddings;
//  - LatentEncoder: pixel frames ↔ [tokens, latent_channels] latents (encode and decode).
// The miniature implementations below are a hashing tokenizer with learned embeddings and a frozen,
// seeded linear patch encoder whose decoder is its pseudo-inverse. Real embeddings or latents can be
// fed to the MoT directly instead; anything modelling the concepts plugs into the inference modes.
#pragma once

#include <concepts>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Dense>

#include "wbwam/core/random.hpp"
#include "wbwam/model/masks.hpp"
#include "wbwam/nn/parameters.hpp"
#include "wbwam/nn/tensor.hpp"

namespace wbwam::model {

using nn::cref;
using nn::matrix;
using nn::mref;

/// A text encoder: `text_dim()` and `encode(text, out)` writing [max_tokens(), text_dim()] rows.
template <class E>
concept TextEncoder = requires(const E& e, std::string_view s, matrix<typename E::scalar_type>& out) {
  typename E::scalar_type;
  { e.text_dim() } -> std::convertible_to<index_t>;
  { e.max_tokens() } -> std::convertible_to<index_t>;
  e.encode(s, out);
};

/// A video latent encoder: frames of `frame_height() × frame_width()` pixels with `pixel_channels()`
/// interleaved channels (a frame is a [H, W·C] matrix), to `grid_height() × grid_width()` tokens of
/// `latent_channels()` per frame, and back.
template <class E>
concept LatentEncoder = requires(const E& e, cref<typename E::scalar_type> x, mref<typename E::scalar_type> y) {
  typename E::scalar_type;
  { e.latent_channels() } -> std::convertible_to<index_t>;
  { e.grid_height() } -> std::convertible_to<index_t>;
  { e.grid_width() } -> std::convertible_to<index_t>;
  e.encode_frame(x, y);
  e.decode_frame(x, y);
};

// --- the hashing tokenizer ------------------------------------------------------------------

/// Deterministic word tokenizer: ASCII letters are lower-cased, words are maximal runs of
/// alphanumerics (every other non-space byte is a word of its own), each word maps to
/// 1 + FNV-1a-64(word) mod (vocab − 1). Id 0 is padding. Output has exactly `max_tokens` ids
/// (longer texts are truncated, shorter ones padded with 0).
struct hashing_tokenizer {
  index_t vocab = 4096;
  index_t max_tokens = 16;

  static std::uint64_t fnv1a(std::string_view w) {
    std::uint64_t h = 0xcbf29ce484222325ULL;
    for (unsigned char c : w) {
      h ^= c;
      h *= 0x100000001b3ULL;
    }
    return h;
  }

  /// The ids of `text` into `ids` (resized to max_tokens; allocation only on the first call).
  void tokenize(std::string_view text, std::vector<std::int32_t>& ids) const {
    WBWAM_CHECK(vocab >= 2, "hashing_tokenizer: expected vocab >= 2, got ", vocab);
    WBWAM_CHECK(max_tokens >= 1, "hashing_tokenizer: expected max_tokens >= 1, got ", max_tokens);
    ids.assign(static_cast<std::size_t>(max_tokens), 0);
    std::string word;
    std::size_t n = 0;
    const auto emit = [&] {
      if (!word.empty() && n < ids.size())
        ids[n++] = static_cast<std::int32_t>(1 + fnv1a(word) % static_cast<std::uint64_t>(vocab - 1));
      word.clear();
    };
    for (char ch : text) {
      const auto c = static_cast<unsigned char>(ch);
      const bool alnum = (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
      const bool space = c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
      if (alnum) {
        word.push_back(static_cast<char>((c >= 'A' && c <= 'Z') ? c - 'A' + 'a' : c));
      } else {
        emit();
        if (!space) {
          word.push_back(static_cast<char>(c));
          emit();
        }
      }
    }
    emit();
  }
};

/// Learned token embeddings over a hashing_tokenizer: parameter "<prefix>embedding" of shape
/// [vocab, text_dim] in the caller's registry. encode() looks the rows up; backward() scatters the
/// gradient of the output back into the table's gradient (so it trains with the MoT).
template <class Scalar>
class embedding_text_encoder {
 public:
  using scalar_type = Scalar;

  embedding_text_encoder(nn::parameter_registry<Scalar>& reg, hashing_tokenizer tok, index_t text_dim,
                         const std::string& prefix = "text_encoder.")
      : tok_(tok), dim_(text_dim), table_(&reg.add(prefix + "embedding", {tok.vocab, text_dim})) {
    WBWAM_CHECK(text_dim >= 1, "embedding_text_encoder: expected text_dim >= 1, got ", text_dim);
  }

  index_t text_dim() const { return dim_; }
  index_t max_tokens() const { return tok_.max_tokens; }
  const hashing_tokenizer& tokenizer() const { return tok_; }

  /// N(0, std²) embeddings (std = 1 like torch.nn.Embedding unless told).
  template <std::uniform_random_bit_generator G>
  void init_default(G& g, double std = 1.0) const {
    nn::init_normal(*table_, g, std);
  }

  /// [max_tokens, text_dim] embeddings of `text`; the ids are kept for backward().
  void encode(std::string_view text, matrix<Scalar>& out) const {
    tok_.tokenize(text, ids_);
    out.resize(max_tokens(), dim_);
    for (index_t i = 0; i < max_tokens(); ++i) out.row(i) = table_->value.row(ids_[static_cast<std::size_t>(i)]);
  }

  /// Accumulate d_out [max_tokens, text_dim] (gradient of the last encode()'s output) into the table.
  void backward(cref<Scalar> d_out) const {
    WBWAM_CHECK(d_out.rows() == max_tokens() && d_out.cols() == dim_,
                "embedding_text_encoder::backward: expected d_out [", max_tokens(), ", ", dim_, "], got [",
                d_out.rows(), ", ", d_out.cols(), "]");
    WBWAM_CHECK(static_cast<index_t>(ids_.size()) == max_tokens(),
                "embedding_text_encoder::backward: expected a preceding encode()");
    for (index_t i = 0; i < max_tokens(); ++i) table_->grad.row(ids_[static_cast<std::size_t>(i)]) += d_out.row(i);
  }

  /// The ids of the last encode().
  const std::vector<std::int32_t>& last_ids() const { return ids_; }

 private:
  hashing_tokenizer tok_;
  index_t dim_;
  nn::parameter<Scalar>* table_;
  mutable std::vector<std::int32_t> ids_;
};

// --- the frozen patch encoder ---------------------------------------------------------------

/// Sizes of the patch encoder: frames of height × width pixels with `channels` interleaved channels
/// cut into patch × patch tiles; each tile (patch²·channels values, row-major within the tile,
/// channels innermost) maps to one token of `latent_channels`.
struct patch_encoder_config {
  index_t height = 28, width = 28, channels = 3;
  index_t patch = 4;
  index_t latent_channels = 48;
  std::uint64_t seed = 0x5eedf00dULL;  ///< the fixed map is drawn from pcg32(seed)
};

/// A frozen linear patch encoder: latent = E · tile with E [latent_channels, P] (P = patch²·channels)
/// drawn once from N(0, 1/P) with pcg32(seed), and the decoder tile = D · latent, D = pinv(E)
/// [P, latent_channels]. So decode(encode(x)) is the orthogonal projection of each tile onto the row
/// space of E (the identity when P == latent_channels and E is invertible, as for 4×4 RGB tiles).
template <class Scalar>
class patch_latent_encoder {
 public:
  using scalar_type = Scalar;

  explicit patch_latent_encoder(const patch_encoder_config& cfg) : cfg_(cfg) {
    WBWAM_CHECK(cfg.patch >= 1 && cfg.channels >= 1 && cfg.latent_channels >= 1,
                "patch_latent_encoder: expected positive patch, channels, latent_channels, got ", cfg.patch, ", ",
                cfg.channels, ", ", cfg.latent_channels);
    WBWAM_CHECK(cfg.height > 0 && cfg.width > 0 && cfg.height % cfg.patch == 0 && cfg.width % cfg.patch == 0,
                "patch_latent_encoder: expected a positive frame size divisible by patch ", cfg.patch, ", got ",
                cfg.height, "x", cfg.width);
    const index_t p = tile_size();
    pcg32 g(cfg.seed);
    Eigen::MatrixXd e(cfg.latent_channels, p);
    const double s = 1.0 / std::sqrt(static_cast<double>(p));
    for (index_t i = 0; i < e.rows(); ++i)
      for (index_t j = 0; j < e.cols(); ++j) e(i, j) = s * standard_normal(g);
    const Eigen::MatrixXd d = e.completeOrthogonalDecomposition().pseudoInverse();
    enc_ = e.cast<Scalar>();
    dec_ = d.cast<Scalar>();
  }

  const patch_encoder_config& config() const { return cfg_; }
  index_t latent_channels() const { return cfg_.latent_channels; }
  index_t grid_height() const { return cfg_.height / cfg_.patch; }
  index_t grid_width() const { return cfg_.width / cfg_.patch; }
  index_t tokens_per_frame() const { return grid_height() * grid_width(); }
  index_t tile_size() const { return cfg_.patch * cfg_.patch * cfg_.channels; }
  /// The video grid of `frames` encoded frames.
  video_grid grid(index_t frames) const { return {frames, grid_height(), grid_width()}; }
  /// The fixed maps: encoder [latent_channels, P] and decoder (pseudo-inverse) [P, latent_channels].
  const matrix<Scalar>& encoder_matrix() const { return enc_; }
  const matrix<Scalar>& decoder_matrix() const { return dec_; }

  /// One frame [height, width·channels] → tokens [grid_height·grid_width, latent_channels]
  /// (tokens row-major over the grid).
  void encode_frame(cref<Scalar> frame, mref<Scalar> latents) const {
    check_frame(frame, "encode_frame: frame");
    check_latents(latents, "encode_frame: latents");
    const index_t p = cfg_.patch, rowlen = p * cfg_.channels;
    for (index_t gy = 0; gy < grid_height(); ++gy)
      for (index_t gx = 0; gx < grid_width(); ++gx) {
        auto out = latents.row(gy * grid_width() + gx);
        out.setZero();
        for (index_t y = 0; y < p; ++y)
          out.noalias() += (enc_.middleCols(y * rowlen, rowlen) *
                            frame.row(gy * p + y).segment(gx * rowlen, rowlen).transpose())
                               .transpose();
      }
  }

  /// Tokens [grid_height·grid_width, latent_channels] → one frame [height, width·channels].
  void decode_frame(cref<Scalar> latents, mref<Scalar> frame) const {
    check_latents(latents, "decode_frame: latents");
    check_frame(frame, "decode_frame: frame");
    const index_t p = cfg_.patch, rowlen = p * cfg_.channels;
    for (index_t gy = 0; gy < grid_height(); ++gy)
      for (index_t gx = 0; gx < grid_width(); ++gx) {
        const auto in = latents.row(gy * grid_width() + gx);
        for (index_t y = 0; y < p; ++y)
          frame.row(gy * p + y).segment(gx * rowlen, rowlen).noalias() =
              (dec_.middleRows(y * rowlen, rowlen) * in.transpose()).transpose();
      }
  }

  /// Frames stacked vertically [F·height, width·channels] → latents [F·tokens_per_frame, latent_channels]
  /// in the MoT's frame-major token order.
  void encode_video(cref<Scalar> frames, mref<Scalar> latents) const {
    WBWAM_CHECK(frames.rows() % cfg_.height == 0 && frames.rows() > 0,
                "encode_video: expected a positive multiple of ", cfg_.height, " rows, got ", frames.rows());
    const index_t f = frames.rows() / cfg_.height;
    WBWAM_CHECK_SIZE(latents.rows(), f * tokens_per_frame(), "encode_video: latent rows");
    for (index_t i = 0; i < f; ++i)
      encode_frame(frames.middleRows(i * cfg_.height, cfg_.height),
                   latents.middleRows(i * tokens_per_frame(), tokens_per_frame()));
  }

  /// Latents [F·tokens_per_frame, latent_channels] → frames [F·height, width·channels].
  void decode_video(cref<Scalar> latents, mref<Scalar> frames) const {
    WBWAM_CHECK(latents.rows() % tokens_per_frame() == 0 && latents.rows() > 0,
                "decode_video: expected a positive multiple of ", tokens_per_frame(), " latent rows, got ",
                latents.rows());
    const index_t f = latents.rows() / tokens_per_frame();
    WBWAM_CHECK_SIZE(frames.rows(), f * cfg_.height, "decode_video: frame rows");
    for (index_t i = 0; i < f; ++i)
      decode_frame(latents.middleRows(i * tokens_per_frame(), tokens_per_frame()),
                   frames.middleRows(i * cfg_.height, cfg_.height));
  }

 private:
  template <class M>
  void check_frame(const M& f, const char* what) const {
    WBWAM_CHECK(f.rows() == cfg_.height && f.cols() == cfg_.width * cfg_.channels, what, ": expected [",
                cfg_.height, ", ", cfg_.width * cfg_.channels, "], got [", f.rows(), ", ", f.cols(), "]");
  }
  template <class M>
  void check_latents(const M& l, const char* what) const {
    WBWAM_CHECK(l.rows() == tokens_per_frame() && l.cols() == cfg_.latent_channels, what, ": expected [",
                tokens_per_frame(), ", ", cfg_.latent_channels, "], got [", l.rows(), ", ", l.cols(), "]");
  }

  patch_encoder_config cfg_;
  matrix<Scalar> enc_, dec_;
};

static_assert(TextEncoder<embedding_text_encoder<float>>);
static_assert(LatentEncoder<patch_latent_encoder<float>>);

}  // namespace wbwam::model
