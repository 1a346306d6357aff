// SPDX-License-Identifier: BSD-3-Clause
// MoT checkpoints: the safetensors weights (io/safetensors.hpp) plus, in "__metadata__", the model
// config, the action normalizer (mode and stats) and the action layout name, so that a checkpoint
// is self-describing and loading refuses a file made for another architecture.
//
// Integrity (docs/model.md "Checkpoints"): "wbwam.tensor_crc32" holds, for every tensor, the CRC-32
// (zlib.crc32) of its raw bytes in the file as 8 lowercase hex digits, in a JSON object
// {"name": "1a2b3c4d", ...}. Loading recomputes every CRC before a weight is touched: a missing or
// extra entry, or a mismatch (a flipped bit), is an error naming the tensor.
#pragma once

#include <cstdio>

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>

#include "wbwam/io/crc32.hpp"
#include "wbwam/io/json.hpp"
#include "wbwam/io/safetensors.hpp"
#include "wbwam/io/stats_json.hpp"
#include "wbwam/layout/action_layout.hpp"
#include "wbwam/layout/g1_wuji.hpp"
#include "wbwam/model/layout_config.hpp"
#include "wbwam/model/mot.hpp"

namespace wbwam::model {

/// The metadata keys of a MoT checkpoint (all values are strings, as safetensors requires).
namespace checkpoint_keys {
inline constexpr const char* format = "wbwam.format";                ///< checkpoint_format
inline constexpr const char* config = "wbwam.mot_config";            ///< JSON object of mot_config
inline constexpr const char* layout = "wbwam.layout";                ///< ActionLayout::name, e.g. "g1_wuji"
inline constexpr const char* norm_mode = "wbwam.normalizer.mode";    ///< to_string(norm_mode), if stats are stored
inline constexpr const char* norm_stats = "wbwam.normalizer.stats";  ///< stats_to_json, if stats are stored
inline constexpr const char* tensor_crc32 = "wbwam.tensor_crc32";    ///< {"tensor": "crc32 hex"}, every tensor
}  // namespace checkpoint_keys

inline constexpr const char* checkpoint_format = "wbwam-mot-1";

/// What a checkpoint carries besides the weights and the config.
struct checkpoint_info {
  std::string layout;                               ///< the action layout the model was trained on (its name)
  std::optional<normalization_stats> action_stats;  ///< the action normalizer's mode and stats
};

/// The info of a checkpoint of a model trained on `Layout`: the layout name comes from the type
/// (`Layout::name`), never typed by hand.
template <ActionLayout Layout>
checkpoint_info checkpoint_info_for(std::optional<normalization_stats> action_stats = std::nullopt) {
  return checkpoint_info{std::string(Layout::name), std::move(action_stats)};
}

/// Throws wbwam::error naming both layouts unless the file's layout name is `Layout::name`; stats
/// that name a layout must name the same one ("" = unnamed stats, accepted).
template <ActionLayout Layout>
void check_layout_matches(const checkpoint_info& file) {
  WBWAM_CHECK(file.layout == Layout::name, "checkpoint: the model uses action layout '", Layout::name,
              "', the file was made for layout '", file.layout, "'");
  if (file.action_stats && !file.action_stats->layout.empty())
    WBWAM_CHECK(file.action_stats->layout == Layout::name, "checkpoint: the model uses action layout '", Layout::name,
                "', the file's action stats are for layout '", file.action_stats->layout, "'");
}

namespace detail {

template <class F>
void for_each_config_field(F&& f, const mot_config& c) {
  f("video_dim", c.video_dim);
  f("video_ffn", c.video_ffn);
  f("action_dim", c.action_dim);
  f("action_ffn", c.action_ffn);
  f("heads", c.heads);
  f("head_dim", c.head_dim);
  f("layers", c.layers);
  f("latent_channels", c.latent_channels);
  f("action_channels", c.action_channels);
  f("proprio_dim", c.proprio_dim);
  f("text_dim", c.text_dim);
  f("freq_dim", c.freq_dim);
  f("eps", c.eps);
  f("rope_theta", c.rope_theta);
}

}  // namespace detail

/// The config as a JSON object (one member per field; doubles round-trip exactly).
inline std::string mot_config_to_json(const mot_config& c) {
  nlohmann::json j = nlohmann::json::object();
  detail::for_each_config_field([&](const char* name, const auto& v) { j[name] = v; }, c);
  if (c.proprio_to_actions) j["proprio_to_actions"] = true;  // written only when on: default files unchanged
  return j.dump();
}

/// Parse mot_config_to_json's output; every field must be present with the right type.
inline mot_config mot_config_from_json(std::string_view text) {
  const nlohmann::json j = io::parse_json_strict(text, "checkpoint: the model config");
  WBWAM_CHECK(j.is_object(), "checkpoint: expected the model config to be a JSON object, got ", io::json_shown(j));
  io::check_keys(j,
                 {"video_dim", "video_ffn", "action_dim", "action_ffn", "heads", "head_dim", "layers",
                  "latent_channels", "action_channels", "proprio_dim", "text_dim", "freq_dim", "eps", "rope_theta",
                  "proprio_to_actions"},
                 "checkpoint: the model config");
  mot_config c;
  auto read = [&](const char* name, auto& field) {
    using T = std::remove_reference_t<decltype(field)>;
    WBWAM_CHECK(j.contains(name), "checkpoint: the model config has no field '", name, "'");
    const auto& v = j[name];
    if constexpr (std::is_integral_v<T>)
      WBWAM_CHECK(v.is_number_integer(), "checkpoint: model config field '", name, "': expected an integer, got ",
                  io::json_shown(v));
    else
      WBWAM_CHECK(v.is_number(), "checkpoint: model config field '", name, "': expected a number, got ", io::json_shown(v));
    field = v.get<T>();
  };
  read("video_dim", c.video_dim);
  read("video_ffn", c.video_ffn);
  read("action_dim", c.action_dim);
  read("action_ffn", c.action_ffn);
  read("heads", c.heads);
  read("head_dim", c.head_dim);
  read("layers", c.layers);
  read("latent_channels", c.latent_channels);
  read("action_channels", c.action_channels);
  read("proprio_dim", c.proprio_dim);
  read("text_dim", c.text_dim);
  read("freq_dim", c.freq_dim);
  read("eps", c.eps);
  read("rope_theta", c.rope_theta);
  if (j.contains("proprio_to_actions")) {  // optional (absent: off, the reference model)
    WBWAM_CHECK(j["proprio_to_actions"].is_boolean(), "checkpoint: model config field 'proprio_to_actions': expected "
                "true or false, got ", io::json_shown(j["proprio_to_actions"]));
    c.proprio_to_actions = j["proprio_to_actions"].get<bool>();
  }
  return c;
}

/// Throws wbwam::error naming the first field where the file's config differs from the model's.
inline void check_config_matches(const mot_config& model, const mot_config& file) {
  std::map<std::string, std::string> theirs;
  detail::for_each_config_field(
      [&](const char* name, const auto& v) {
        std::ostringstream os;
        os.precision(17);
        os << v;
        theirs[name] = os.str();
      },
      file);
  detail::for_each_config_field(
      [&](const char* name, const auto& v) {
        std::ostringstream os;
        os.precision(17);
        os << v;
        WBWAM_CHECK(os.str() == theirs[name], "checkpoint: model config mismatch in '", name, "': the model expects ",
                    os.str(), ", the file has ", theirs[name]);
      },
      model);
  WBWAM_CHECK(model.proprio_to_actions == file.proprio_to_actions, "checkpoint: model config mismatch in "
              "'proprio_to_actions': the model expects ", model.proprio_to_actions ? "true" : "false", ", the file has ",
              file.proprio_to_actions ? "true" : "false");
}

/// Everything of a checkpoint but the weights, validated without a model: the format, every
/// tensor's CRC-32, the config's JSON, the layout name, the normalizer mode against its stats.
/// `layout_dim`: the padded width of the expected layout type (else the name must be known).
inline checkpoint_info read_checkpoint_info(const io::safetensors_file& file,
                                            std::optional<index_t> layout_dim = std::nullopt);

/// The "__metadata__" of a checkpoint of a model with config `c`.
inline std::map<std::string, std::string> checkpoint_metadata(const mot_config& c, const checkpoint_info& info) {
  std::map<std::string, std::string> m{{checkpoint_keys::format, checkpoint_format},
                                       {checkpoint_keys::config, mot_config_to_json(c)},
                                       {checkpoint_keys::layout, info.layout}};
  if (info.action_stats) {
    m[checkpoint_keys::norm_mode] = std::string(to_string(info.action_stats->mode));
    m[checkpoint_keys::norm_stats] = stats_to_json(*info.action_stats, -1);
  }
  return m;
}

/// The action layouts a checkpoint may name, with their padded width (the model's action_channels).
/// "" means "no named layout" (nothing is checked against it).
inline std::optional<index_t> known_layout_dim(std::string_view name) {
  if (name == "g1_wuji") return index_t(g1_wuji_layout::dim);
  return std::nullopt;
}

/// Throws unless `layout` is "" or a layout of `layout_dim` padded dims equal to the model's
/// action_channels, and the action stats (if any) are unnamed ("") or carry the same layout, and
/// are at most that wide.
/// `layout_dim` comes from the layout type on the typed path (save/load_checkpoint_for); without it
/// the name must be a known one (`known_layout_dim`), so an unknown or misspelt name is refused.
inline void check_layout(std::string_view layout,
                         const mot_config& c,
                         const std::optional<normalization_stats>& stats,
                         std::optional<index_t> layout_dim = std::nullopt) {
  if (!layout.empty()) {
    const std::optional<index_t> dim = layout_dim ? layout_dim : known_layout_dim(layout);
    WBWAM_CHECK(dim.has_value(), "checkpoint: unknown action layout '", layout.substr(0, 60),
                "' (expected \"g1_wuji\" or \"\"; a model of another layout is saved and loaded with "
                "save_checkpoint_for / load_checkpoint_for<Layout>)");
    WBWAM_CHECK(*dim == c.action_channels, "checkpoint: layout '", layout, "' has ", *dim,
                " action dims, the model config has action_channels ", c.action_channels);
  }
  if (stats) {
    WBWAM_CHECK(stats->layout.empty() || stats->layout == layout, "checkpoint: the action stats are for layout '",
                stats->layout.substr(0, 60), "', the checkpoint's layout is '", layout, "'");
    WBWAM_CHECK(stats->dim <= c.action_channels, "checkpoint: the action stats are ", stats->dim,
                " dims wide, the model has only ", c.action_channels, " action channels");
  }
}

namespace detail {

inline std::string crc_hex(std::uint32_t crc) {
  char buf[9];
  std::snprintf(buf, sizeof buf, "%08x", static_cast<unsigned>(crc));
  return buf;
}

/// CRC-32 of the bytes serialize_safetensors writes for `value` in dtype `type`.
template <class Scalar>
std::uint32_t serialized_crc32(const nn::matrix<Scalar>& value, io::dtype type) {
  std::uint32_t crc = 0;
  for (index_t i = 0; i < value.size(); ++i) {
    unsigned char b[8];
    if (type == io::dtype::f32) {
      const auto f = static_cast<float>(value.data()[i]);
      std::memcpy(b, &f, 4);
      crc = io::crc32_update(crc, b, 4);
    } else {
      const auto d = static_cast<double>(value.data()[i]);
      std::memcpy(b, &d, 8);
      crc = io::crc32_update(crc, b, 8);
    }
  }
  return crc;
}

}  // namespace detail

/// The value of "wbwam.tensor_crc32" for the registry written in dtype `type`.
template <class Scalar>
std::string tensor_checksums(const nn::parameter_registry<Scalar>& reg, io::dtype type) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& p : reg) j[p.name] = detail::crc_hex(detail::serialized_crc32(p.value, type));
  return j.dump();
}

/// Recomputes the CRC-32 of every tensor of `file` and compares it with "wbwam.tensor_crc32".
/// Throws naming the first tensor without an entry, an entry without a tensor, or a mismatch.
/// Returns the number of tensors verified.
inline std::size_t verify_tensor_checksums(const io::safetensors_file& file) {
  const auto& md = file.metadata();
  const auto it = md.find(checkpoint_keys::tensor_crc32);
  WBWAM_CHECK(it != md.end(), "checkpoint: expected metadata '", checkpoint_keys::tensor_crc32,
              "' (a CRC-32 per tensor), the file has none (written by an older wbwam or another tool?)");
  const nlohmann::json j = io::parse_json_strict(it->second, "checkpoint: metadata 'wbwam.tensor_crc32'");
  WBWAM_CHECK(j.is_object(), "checkpoint: metadata '", checkpoint_keys::tensor_crc32,
              "': expected a JSON object {tensor: crc32}, got ", io::json_shown(j));
  for (const auto& t : file.tensors()) {
    const auto e = j.find(t.name);
    WBWAM_CHECK(e != j.end(), "checkpoint: tensor '", t.name, "' has no CRC-32 in '", checkpoint_keys::tensor_crc32,
                "'");
    WBWAM_CHECK(e->is_string(), "checkpoint: '", checkpoint_keys::tensor_crc32, "' of tensor '", t.name,
                "': expected 8 hex digits, got ", io::json_shown(*e));
    const std::string want = e->get<std::string>();
    const std::string got = detail::crc_hex(io::crc32_update(0, file.data(t), t.end - t.begin));
    WBWAM_CHECK(want == got, "checkpoint: tensor '", t.name, "': CRC-32 mismatch: the metadata says ",
                want.substr(0, 16), ", the data has ", got, " (the file is corrupted)");
  }
  for (auto e = j.begin(); e != j.end(); ++e)
    WBWAM_CHECK(file.contains(e.key()), "checkpoint: '", checkpoint_keys::tensor_crc32, "' names tensor '",
                e.key().substr(0, 60), "', which the file does not have");
  return file.tensors().size();
}

/// Save the weights of `net` (all of `reg`) with the checkpoint metadata and the per-tensor CRC-32.
/// Written through a temporary file and a rename (io/file.hpp).
template <class Scalar>
void save_checkpoint(const std::string& path,
                     const nn::parameter_registry<Scalar>& reg,
                     const mot<Scalar>& net,
                     const checkpoint_info& info,
                     io::dtype type = io::dtype::f32,
                     std::optional<index_t> layout_dim = std::nullopt) {
  check_layout(info.layout, net.config(), info.action_stats, layout_dim);
  auto md = checkpoint_metadata(net.config(), info);
  md[checkpoint_keys::tensor_crc32] = tensor_checksums(reg, type);
  io::save_safetensors(path, reg, md, type);
}

/// Check a parsed checkpoint (format, every tensor's CRC-32, the layout name, config field by
/// field against `net`, normalizer mode vs its stats, the stats' layout and width), then load its
/// weights into `reg`. Nothing is overwritten when a check fails. Returns the layout and
/// normalizer stats the file carries.
template <class Scalar>
checkpoint_info load_checkpoint(const io::safetensors_file& file,
                                nn::parameter_registry<Scalar>& reg,
                                const mot<Scalar>& net,
                                io::load_options opt = {},
                                std::optional<index_t> layout_dim = std::nullopt) {
  const checkpoint_info info = read_checkpoint_info(file, layout_dim);
  check_config_matches(net.config(), mot_config_from_json(file.metadata(checkpoint_keys::config)));
  check_layout(info.layout, net.config(), info.action_stats, layout_dim);
  io::load_safetensors(file, reg, opt);
  return info;
}

inline checkpoint_info read_checkpoint_info(const io::safetensors_file& file, std::optional<index_t> layout_dim) {
  const auto& md = file.metadata();
  const auto fmt = md.find(checkpoint_keys::format);
  WBWAM_CHECK(fmt != md.end(), "checkpoint: expected metadata '", checkpoint_keys::format, "' = '", checkpoint_format,
              "', the file has none (a plain safetensors file, not a wbwam MoT checkpoint?)");
  WBWAM_CHECK(fmt->second == checkpoint_format, "checkpoint: expected format '", checkpoint_format, "', got '",
              fmt->second.substr(0, 60), "'");
  verify_tensor_checksums(file);
  const mot_config c = mot_config_from_json(file.metadata(checkpoint_keys::config));
  checkpoint_info info;
  info.layout = file.metadata(checkpoint_keys::layout);
  const bool has_mode = md.count(checkpoint_keys::norm_mode) != 0,
             has_stats = md.count(checkpoint_keys::norm_stats) != 0;
  WBWAM_CHECK(has_mode == has_stats, "checkpoint: expected both '", checkpoint_keys::norm_mode, "' and '",
              checkpoint_keys::norm_stats, "' or neither, got only '",
              has_mode ? checkpoint_keys::norm_mode : checkpoint_keys::norm_stats, "'");
  if (has_stats) {
    stats_expectation expect;
    expect.mode = parse_norm_mode(file.metadata(checkpoint_keys::norm_mode));
    info.action_stats = stats_from_json(file.metadata(checkpoint_keys::norm_stats), expect);
  }
  check_layout(info.layout, c, info.action_stats, layout_dim);
  return info;
}

/// File version of the above.
template <class Scalar>
checkpoint_info load_checkpoint(const std::string& path,
                                nn::parameter_registry<Scalar>& reg,
                                const mot<Scalar>& net,
                                io::load_options opt = {}) {
  return load_checkpoint(io::safetensors_file::read(path), reg, net, opt);
}

/// save_checkpoint for a model of `Layout`: the stored layout name is `Layout::name`. Throws
/// wbwam::error (nothing written) unless net's action and proprio widths are the layout's
/// (mot_config_for<Layout>) and `action_stats`, if it names a layout, names this one.
template <ActionLayout Layout, class Scalar>
void save_checkpoint_for(const std::string& path,
                         const nn::parameter_registry<Scalar>& reg,
                         const mot<Scalar>& net,
                         std::optional<normalization_stats> action_stats = std::nullopt,
                         io::dtype type = io::dtype::f32) {
  check_config_for_layout<Layout>(net.config(), "save_checkpoint");
  const checkpoint_info info = checkpoint_info_for<Layout>(std::move(action_stats));
  check_layout_matches<Layout>(info);
  save_checkpoint(path, reg, net, info, type, index_t(Layout::dim));
}

/// load_checkpoint for a model of `Layout`: also refuses (before any weight is touched) a file
/// made for another layout, naming both, and a net whose widths are not the layout's.
template <ActionLayout Layout, class Scalar>
checkpoint_info load_checkpoint_for(const io::safetensors_file& file,
                                    nn::parameter_registry<Scalar>& reg,
                                    const mot<Scalar>& net,
                                    io::load_options opt = {}) {
  check_config_for_layout<Layout>(net.config(), "load_checkpoint");
  const auto& md = file.metadata();
  const auto layout = md.find(checkpoint_keys::layout);
  WBWAM_CHECK(layout != md.end(), "checkpoint: the model uses action layout '", Layout::name, "', the file has no '",
              checkpoint_keys::layout, "' entry");
  checkpoint_info named;
  named.layout = layout->second;
  check_layout_matches<Layout>(named);
  // The stats' own layout name is checked before the weights are loaded too.
  if (md.count(checkpoint_keys::norm_stats) != 0 && md.count(checkpoint_keys::norm_mode) != 0) {
    stats_expectation expect;
    expect.mode = parse_norm_mode(md.at(checkpoint_keys::norm_mode));
    named.action_stats = stats_from_json(md.at(checkpoint_keys::norm_stats), expect);
    check_layout_matches<Layout>(named);
  }
  return load_checkpoint(file, reg, net, opt, index_t(Layout::dim));
}

/// File version of the above.
template <ActionLayout Layout, class Scalar>
checkpoint_info load_checkpoint_for(const std::string& path,
                                    nn::parameter_registry<Scalar>& reg,
                                    const mot<Scalar>& net,
                                    io::load_options opt = {}) {
  return load_checkpoint_for<Layout>(io::safetensors_file::read(path), reg, net, opt);
}

}  // namespace wbwam::model
