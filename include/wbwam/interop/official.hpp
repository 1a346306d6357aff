// SPDX-License-Identifier: BSD-3-Clause
// Interoperation with the official WB-WAM PyTorch code (WB-WaM/WB-WAM-Official, training/src/wbwam/):
// its checkpoints are imported into wbwam's MoT and wbwam models exported under its names and
// layouts. The official checkpoint (`WBWAM.save_checkpoint`, `wbwam.py`) is a torch payload
// {"mot": MoT.state_dict(), "proprio_encoder": Linear.state_dict(), "step", "torch_dtype"};
// tools/pt_to_safetensors.py flattens it to one safetensors file with the names
// "mot.mixtures.video.*", "mot.mixtures.action.*" and "proprio_encoder.*" that wbwam reads here.
// The name-by-name mapping, with the official file and class of every tensor, is in docs/interop.md.
// Needs target wbwam::json.
#pragma once

#include <array>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "wbwam/io/file.hpp"
#include "wbwam/io/safetensors.hpp"
#include "wbwam/model/mot.hpp"

namespace wbwam::interop {

/// The sizes of the official model, as in the `model` section of its resolved training config
/// (`training/configs/model/wbwam_optional_idm.yaml`: `video_dit_config`, `action_dit_config`,
/// `proprio_dim`, `tokenizer_max_len`).
struct official_config {
  struct video_dit {  ///< `WanVideoDiT` (wan_video_dit.py)
    index_t hidden_dim = 0, in_dim = 0, out_dim = 0, ffn_dim = 0, freq_dim = 0, text_dim = 0;
    index_t num_heads = 0, attn_head_dim = 0, num_layers = 0;
    std::array<index_t, 3> patch_size{1, 2, 2};  ///< (kt, kh, kw) of the Conv3d patch embedding
    double eps = 1e-6;
  } video;
  struct action_dit {  ///< `ActionDiT` (action_dit.py)
    index_t hidden_dim = 0, action_dim = 0, ffn_dim = 0, freq_dim = 0, text_dim = 0;
    index_t num_heads = 0, attn_head_dim = 0, num_layers = 0;
    double eps = 1e-6;
  } action;
  index_t proprio_dim = 0;  ///< `WBWAM.proprio_encoder` = Linear(proprio_dim, text_dim)
  index_t text_len = 0;     ///< `tokenizer_max_len` (text tokens per prompt; in no tensor shape, 0 = unknown)

  /// Tokens' feature width in wbwam: in_dim · kt · kh · kw (one patch per token).
  index_t patch_features() const {
    return video.in_dim * video.patch_size[0] * video.patch_size[1] * video.patch_size[2];
  }
};

/// The config from the official resolved config (the whole config with a "model" object, or the
/// model section itself). Checks the switches that change the tensor set: `has_image_input`,
/// `action_conditioned`, `add_control_adapter`, `has_ref_conv` must be false (or absent),
/// `seperated_timestep` and `fuse_vae_embedding_in_latents` true (or absent). Other keys of the
/// official config (schedulers, loss, paths) do not concern the weights and are ignored.
inline official_config official_config_from_json(const nlohmann::json& j);
/// The config as the official `model` section (the keys above), e.g. for the exported metadata.
inline nlohmann::json official_config_to_json(const official_config& c);

/// The config inferred from a flattened official checkpoint's tensor shapes. The head count is in
/// no tensor shape (the attention width is heads · head_dim), so it must be given; eps and the text
/// length are not in the weights either (eps = `eps`, text_len = 0).
inline official_config infer_official_config(const io::safetensors_file& file, index_t num_heads, double eps = 1e-6);

/// The config of a flattened official checkpoint: the JSON in its metadata key
/// `metadata_config_key` (written by tools/pt_to_safetensors.py --config and by export_official)
/// when present, else inferred from the shapes with `num_heads` (an error if not given).
inline constexpr const char* metadata_config_key = "wbwam.official.model_config";
inline official_config official_config_of(const io::safetensors_file& file,
                                          std::optional<index_t> num_heads = std::nullopt);

/// wbwam's MoT sizes of an official config. Throws wbwam::error naming the first size that wbwam's
/// MoT cannot represent (experts with different heads, head_dim, layers, text_dim or freq_dim,
/// in_dim ≠ out_dim, no proprio encoder, non-positive sizes).
inline model::mot_config to_mot_config(const official_config& c);

/// One tensor of the mapping: wbwam name and shape, official name and shape.
struct tensor_mapping {
  std::string wbwam_name, official_name;
  std::vector<index_t> wbwam_shape, official_shape;
  bool conv3d = false;  ///< the patch embedding: official [D, C, kt, kh, kw] ↔ wbwam [D, kt·kh·kw·C]
};
/// The mapping of every parameter of `reg` (a registry filled by model::mot with to_mot_config(c)).
template <class Scalar>
std::vector<tensor_mapping> official_mapping(const nn::parameter_registry<Scalar>& reg, const official_config& c);

/// Copy a flattened official checkpoint into `reg` (the registry of a model::mot built with
/// to_mot_config(c)), converting F32 / F16 / BF16 / F64 to Scalar and the Conv3d patch embedding to
/// wbwam's token order. Rejects, naming the tensor (and its wbwam counterpart): a missing tensor, a
/// shape that does not fit `c`, an extra tensor that wbwam has no parameter for (the first one in
/// file order), NaN/inf; the file itself is validated by io::safetensors_file (truncation and bad
/// offsets are reported with the tensor and byte offsets). A failed import changes nothing.
template <class Scalar>
void import_official(const io::safetensors_file& file, const official_config& c, nn::parameter_registry<Scalar>& reg);
/// Read `path`, then import_official with official_config_of(file, num_heads); returns the config used.
template <class Scalar>
official_config import_official(const std::string& path,
                                nn::parameter_registry<Scalar>& reg,
                                std::optional<index_t> num_heads = std::nullopt);

/// The registry under the official names and layouts as safetensors bytes: F32 tensors in wbwam's
/// registration order (the patch embedding permuted back to the Conv3d layout), `c` as JSON in
/// metadata_config_key. tools/pt_to_safetensors.py --reverse turns the file into the payload
/// `WBWAM.load_checkpoint` reads.
template <class Scalar>
std::vector<unsigned char> serialize_official(const nn::parameter_registry<Scalar>& reg, const official_config& c);
/// serialize_official written to `path` atomically (a temporary file, then a rename).
template <class Scalar>
void export_official(const std::string& path, const nn::parameter_registry<Scalar>& reg, const official_config& c);

/// Official latents [C, T·H·W] (the [C, T, H, W] tensor of one sample, row-major per channel) →
/// wbwam tokens [(T/kt)·(H/kh)·(W/kw), kt·kh·kw·C], tokens in (frame, row, column) order, features
/// in (kt, kh, kw, c) order — the order of the official head's output (`WanVideoDiT.unpatchify`).
template <class Scalar>
nn::matrix<Scalar> patchify(
    const official_config& c, nn::cref<Scalar> latents, index_t frames, index_t height, index_t width);
/// The inverse of patchify: wbwam tokens (e.g. v̂_video) → official [C, T·H·W] latents.
template <class Scalar>
nn::matrix<Scalar> unpatchify(
    const official_config& c, nn::cref<Scalar> tokens, index_t frames, index_t height, index_t width);

}  // namespace wbwam::interop

#include "wbwam/interop/detail/official_impl.hpp"
