// SPDX-License-Identifier: BSD-3-Clause
// MoT checkpoints: the safetensors weights (io/safetensors.hpp) plus, in "__metadata__", the model
// config, the action normalizer (mode and stats) and the action layout name, so that a checkpoint
// is self-describing and loading refuses a file made for another architecture.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>

#include "wbwam/io/safetensors.hpp"
#include "wbwam/io/stats_json.hpp"
#include "wbwam/layout/action_layout.hpp"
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
  return j.dump();
}

/// Parse mot_config_to_json's output; every field must be present with the right type.
inline mot_config mot_config_from_json(std::string_view text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::exception& e) {
    throw error(std::string("checkpoint: the model config is not valid JSON: ") + e.what());
  }
  WBWAM_CHECK(j.is_object(), "checkpoint: expected the model config to be a JSON object, got ", j.type_name());
  mot_config c;
  auto read = [&](const char* name, auto& field) {
    using T = std::remove_reference_t<decltype(field)>;
    WBWAM_CHECK(j.contains(name), "checkpoint: the model config has no field '", name, "'");
    const auto& v = j[name];
    if constexpr (std::is_integral_v<T>)
      WBWAM_CHECK(v.is_number_integer(), "checkpoint: model config field '", name, "': expected an integer, got ",
                  v.dump());
    else
      WBWAM_CHECK(v.is_number(), "checkpoint: model config field '", name, "': expected a number, got ", v.dump());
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
}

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

/// Save the weights of `net` (all of `reg`) with the checkpoint metadata.
template <class Scalar>
void save_checkpoint(const std::string& path,
                     const nn::parameter_registry<Scalar>& reg,
                     const mot<Scalar>& net,
                     const checkpoint_info& info,
                     io::dtype type = io::dtype::f32) {
  io::save_safetensors(path, reg, checkpoint_metadata(net.config(), info), type);
}

/// Check a parsed checkpoint against `net` (format, config field by field, normalizer mode vs its
/// stats), then load its weights into `reg`. Nothing is overwritten when a check fails. Returns the
/// layout and normalizer stats the file carries.
template <class Scalar>
checkpoint_info load_checkpoint(const io::safetensors_file& file,
                                nn::parameter_registry<Scalar>& reg,
                                const mot<Scalar>& net,
                                io::load_options opt = {}) {
  const auto& md = file.metadata();
  const auto fmt = md.find(checkpoint_keys::format);
  WBWAM_CHECK(fmt != md.end(), "checkpoint: expected metadata '", checkpoint_keys::format, "' = '", checkpoint_format,
              "', the file has none (a plain safetensors file, not a wbwam MoT checkpoint?)");
  WBWAM_CHECK(fmt->second == checkpoint_format, "checkpoint: expected format '", checkpoint_format, "', got '",
              fmt->second, "'");
  check_config_matches(net.config(), mot_config_from_json(file.metadata(checkpoint_keys::config)));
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
  io::load_safetensors(file, reg, opt);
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
  save_checkpoint(path, reg, net, info, type);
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
  return load_checkpoint(file, reg, net, opt);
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
