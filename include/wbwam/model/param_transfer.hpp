// SPDX-License-Identifier: BSD-3-Clause
// Structural parameter transfer (WB-WAM `training/scripts/preprocess_action_dit_backbone.py`, `main`):
// the action expert's backbone is initialised from the video expert by per-dimension linear
// interpolation with aligned corners; a tensor with two or more dimensions whose last dimension was
// resized (n → m) is then multiplied by α = sqrt(n / m) (= sqrt(D_v / D_a) for a [·, D] weight).
// 1-D tensors (biases, norm weights/biases, the time projection's bias) are interpolated, never
// scaled. Needs wbwam::json.
#pragma once

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "wbwam/io/safetensors.hpp"
#include "wbwam/model/mot.hpp"

namespace wbwam::model {

/// Resize a row-major tensor of `shape` to `new_shape` (same rank, positive extents) by separable
/// linear interpolation with aligned corners: along a dimension of n → m entries, output i samples
/// the input at x = i·(n − 1)/(m − 1) (x = 0 when m = 1), mixing entries ⌊x⌋ and ⌊x⌋ + 1. So the
/// first and last entries are kept and a tensor linear in its indices stays exactly linear.
inline std::vector<double> interpolate_aligned_corners(const std::vector<double>& values,
                                                       const std::vector<index_t>& shape,
                                                       const std::vector<index_t>& new_shape) {
  WBWAM_CHECK(shape.size() == new_shape.size(), "interpolate_aligned_corners: expected the same rank, got ",
              nn::shape_string(shape), " -> ", nn::shape_string(new_shape));
  index_t n = 1;
  for (std::size_t d = 0; d < shape.size(); ++d) {
    WBWAM_CHECK(shape[d] > 0 && new_shape[d] > 0, "interpolate_aligned_corners: expected positive extents, got ",
                nn::shape_string(shape), " -> ", nn::shape_string(new_shape));
    n *= shape[d];
  }
  WBWAM_CHECK_SIZE(static_cast<index_t>(values.size()), n, "interpolate_aligned_corners: number of values");
  std::vector<double> cur = values;
  std::vector<index_t> cur_shape = shape;
  for (std::size_t d = 0; d < shape.size(); ++d) {
    const index_t from = cur_shape[d], to = new_shape[d];
    if (from == to) continue;
    index_t outer = 1, inner = 1;
    for (std::size_t e = 0; e < d; ++e) outer *= cur_shape[e];
    for (std::size_t e = d + 1; e < cur_shape.size(); ++e) inner *= cur_shape[e];
    std::vector<double> next(static_cast<std::size_t>(outer * to * inner));
    for (index_t i = 0; i < to; ++i) {
      const double x =
          to == 1 ? 0.0 : static_cast<double>(i) * static_cast<double>(from - 1) / static_cast<double>(to - 1);
      const auto lo = std::min(static_cast<index_t>(std::floor(x)), from - 1);
      const index_t hi = std::min(lo + 1, from - 1);
      const double w = x - static_cast<double>(lo);
      for (index_t o = 0; o < outer; ++o)
        for (index_t k = 0; k < inner; ++k)
          next[static_cast<std::size_t>((o * to + i) * inner + k)] =
              (1 - w) * cur[static_cast<std::size_t>((o * from + lo) * inner + k)] +
              w * cur[static_cast<std::size_t>((o * from + hi) * inner + k)];
    }
    cur = std::move(next);
    cur_shape[d] = to;
  }
  return cur;
}

struct transfer_options {
  /// Name prefix of the video expert in the source file: "video." for a wbwam MoT checkpoint,
  /// "" for a bare Wan DiT whose tensors are named "blocks.0…".
  std::string source_prefix = "video.";
  /// The action-expert name stems that form the backbone (everything else — the action input and
  /// output projections, the proprio encoder — keeps its initialisation).
  std::vector<std::string> backbone = {"blocks.", "time_embedding.", "time_projection.", "text_embedding."};
  /// Multiply resized >= 2-D tensors by α (the reference's `--apply-alpha-scaling`, default true).
  bool alpha_scaling = true;
};

/// The reference's scale factor of one resized tensor `from` → `to` (same rank):
/// α = sqrt(from.back() / to.back()) when the tensor has two or more dimensions and its last
/// dimension changed, else 1 (1-D tensors and tensors resized only along leading dimensions).
inline double transfer_alpha(const std::vector<index_t>& from, const std::vector<index_t>& to) {
  if (from.size() < 2 || to.size() != from.size() || from.back() == to.back()) return 1.0;
  return std::sqrt(static_cast<double>(from.back()) / static_cast<double>(to.back()));
}

/// Initialise a MoT registry from a video-expert checkpoint:
///  - "video.<x>" ← source "<prefix><x>" when the file has it (shapes must agree);
///  - every backbone "action.<x>" ← interpolate_aligned_corners(source "<prefix><x>"), times
///    transfer_alpha(source shape, target shape) when `opt.alpha_scaling` and the shapes differ;
///    a missing source is an error.
/// Returns the names written. Nothing is written if any check fails.
template <class Scalar>
std::vector<std::string> transfer_video_to_action(const io::safetensors_file& src,
                                                  nn::parameter_registry<Scalar>& reg,
                                                  const transfer_options& opt = {}) {
  std::vector<std::pair<nn::parameter<Scalar>*, nn::matrix<Scalar>>> staged;
  for (auto& p : reg) {
    const bool is_video = p.name.rfind("video.", 0) == 0, is_action = p.name.rfind("action.", 0) == 0;
    if (!is_video && !is_action) continue;
    const std::string stem = p.name.substr(is_video ? 6 : 7);
    bool backbone = false;
    for (const auto& b : opt.backbone) backbone = backbone || stem.rfind(b, 0) == 0;
    const std::string source = opt.source_prefix + stem;
    if (is_video && !src.contains(source)) continue;
    if (is_action && !backbone) continue;
    WBWAM_CHECK(src.contains(source), "transfer_video_to_action: '", p.name, "' needs source tensor '", source,
                "', which the checkpoint does not have");
    const auto& t = src.tensor(source);
    std::vector<index_t> from(t.shape.begin(), t.shape.end());
    WBWAM_CHECK(from.size() == p.shape.size() && (is_action || from == p.shape), "transfer_video_to_action: '", p.name,
                "' has shape ", nn::shape_string(p.shape), ", source '", source, "' has ", nn::shape_string(from));
    std::vector<double> values(static_cast<std::size_t>(t.numel()));
    src.copy_values(t, values.data());
    double scale = 1.0;
    if (is_action && from != p.shape) {
      values = interpolate_aligned_corners(values, from, p.shape);
      if (opt.alpha_scaling) scale = transfer_alpha(from, p.shape);
    }
    nn::matrix<Scalar> m(p.value.rows(), p.value.cols());
    for (index_t i = 0; i < m.size(); ++i)
      m.data()[i] = static_cast<Scalar>(scale * values[static_cast<std::size_t>(i)]);
    staged.emplace_back(&p, std::move(m));
  }
  std::vector<std::string> names;
  for (auto& [p, m] : staged) {
    p->value = std::move(m);
    names.push_back(p->name);
  }
  return names;
}

/// safetensors in, safetensors out: build the MoT of `cfg`, initialise it with `g`
/// (mot::init_default), transfer from the video-expert checkpoint at `in_path`, and write all
/// parameters (F32) to `out_path` with the input's metadata plus "wbwam.init" =
/// "structural transfer, alpha=sqrt(n_src/n_dst) on resized last dims of >= 2-D tensors" (or
/// "..., no alpha scaling").
template <std::uniform_random_bit_generator G>
void transfer_checkpoint(const std::string& in_path,
                         const std::string& out_path,
                         const mot_config& cfg,
                         G& g,
                         const transfer_options& opt = {}) {
  const auto src = io::safetensors_file::read(in_path);
  nn::parameter_registry<float> reg;
  const mot<float> net(reg, cfg);
  net.init_default(g);
  (void)transfer_video_to_action(src, reg, opt);
  auto meta = src.metadata();
  meta["wbwam.init"] = opt.alpha_scaling
                           ? "structural transfer, alpha=sqrt(n_src/n_dst) on resized last dims of >= 2-D tensors"
                           : "structural transfer, no alpha scaling";
  io::save_safetensors(out_path, reg, meta);
}

}  // namespace wbwam::model
