// SPDX-License-Identifier: BSD-3-Clause
// Implementation of train/checkpoint.hpp.
#pragma once

#include <cerrno>
#include <cstdlib>
#include <map>
#include <string_view>
#include <vector>

#include "wbwam/io/file.hpp"
#include "wbwam/io/stats_json.hpp"
#include "wbwam/model/checkpoint.hpp"

namespace wbwam::train {

namespace detail {

template <class T>
T parse_checkpoint_integer(const std::map<std::string, std::string>& md, const char* key) {
  const auto it = md.find(key);
  WBWAM_CHECK(it != md.end(), "training checkpoint: the metadata has no '", key, "'");
  const std::string& s = it->second;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
  WBWAM_CHECK(!s.empty() && s[0] != '-' && *end == '\0' && errno == 0, "training checkpoint: metadata '", key,
              "': expected a non-negative integer, got '", s, "'");
  WBWAM_CHECK(v <= static_cast<unsigned long long>(std::numeric_limits<T>::max()), "training checkpoint: metadata '",
              key, "': ", s, " is out of range");
  return static_cast<T>(v);
}

inline const std::string& checkpoint_entry(const std::map<std::string, std::string>& md, const char* key) {
  const auto it = md.find(key);
  WBWAM_CHECK(it != md.end(), "training checkpoint: the metadata has no '", key, "'");
  return it->second;
}

// The tensors of a checkpoint as one registry: weights, text, then adamw.m.* and adamw.v.*.
template <class Scalar>
void add_bundle_shapes(nn::parameter_registry<Scalar>& bundle, const nn::parameter_registry<Scalar>& weights,
                       const nn::parameter_registry<Scalar>& text) {
  for (const auto& p : weights) bundle.add(p.name, p.shape);
  for (const auto& p : text) bundle.add(p.name, p.shape);
  for (const auto& p : weights) bundle.add("adamw.m." + p.name, p.shape);
  for (const auto& p : weights) bundle.add("adamw.v." + p.name, p.shape);
}

}  // namespace detail

template <class Scalar>
void save_training_checkpoint(const std::string& path, const training_checkpoint_info& info,
                              const nn::parameter_registry<Scalar>& weights, const nn::parameter_registry<Scalar>& text,
                              const nn::adamw<Scalar>& opt) {
  namespace k = training_checkpoint_keys;
  nn::parameter_registry<Scalar> bundle;
  detail::add_bundle_shapes(bundle, weights, text);
  const std::size_t n = weights.size();
  for (std::size_t i = 0; i < n; ++i) {
    bundle[i].value = weights[i].value;
    bundle[n + text.size() + i].value = opt.first_moment(i);
    bundle[2 * n + text.size() + i].value = opt.second_moment(i);
  }
  for (std::size_t i = 0; i < text.size(); ++i) bundle[n + i].value = text[i].value;
  const std::map<std::string, std::string> md{
      {k::format, training_checkpoint_format},
      {k::layout, info.layout},
      {k::model, model::mot_config_to_json(info.model)},
      {k::config, to_yaml(info.config)},
      {k::step, std::to_string(info.step)},
      {k::adamw_steps, std::to_string(opt.steps())},
      {k::seed, std::to_string(info.seed)},
      {k::sampler, data::to_json(info.sampler)},
      {k::action_stats, stats_to_json(info.action_stats, -1)},
      {k::state_stats, stats_to_json(info.state_stats, -1)},
      {k::text_vocab, std::to_string(info.tokenizer.vocab)},
      {k::text_tokens, std::to_string(info.tokenizer.max_tokens)},
  };
  // Float weights are stored as F32 (exact); a double trainer stores F64 (exact too).
  const io::dtype type = sizeof(Scalar) == 4 ? io::dtype::f32 : io::dtype::f64;
  const std::vector<unsigned char> bytes = io::serialize_safetensors(bundle, md, type);
  io::write_file_atomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

inline training_checkpoint_info read_training_checkpoint_info(const io::safetensors_file& file,
                                                              std::string_view expected_layout) {
  namespace k = training_checkpoint_keys;
  const auto& md = file.metadata();
  const auto fmt = md.find(k::format);
  WBWAM_CHECK(fmt != md.end(), "training checkpoint: expected metadata '", k::format, "' = '",
              training_checkpoint_format, "', the file has none (not a wbwam training checkpoint?)");
  WBWAM_CHECK(fmt->second == training_checkpoint_format, "training checkpoint: expected format '",
              training_checkpoint_format, "', got '", fmt->second, "'");
  training_checkpoint_info info;
  info.layout = detail::checkpoint_entry(md, k::layout);
  WBWAM_CHECK(info.layout == expected_layout, "training checkpoint: the trainer uses action layout '", expected_layout,
              "', the file was made for layout '", info.layout, "'");
  info.model = model::mot_config_from_json(detail::checkpoint_entry(md, k::model));
  info.config = parse_stage_config(detail::checkpoint_entry(md, k::config), "<training checkpoint>");
  info.step = detail::parse_checkpoint_integer<long>(md, k::step);
  info.adamw_steps = detail::parse_checkpoint_integer<long>(md, k::adamw_steps);
  info.seed = detail::parse_checkpoint_integer<std::uint64_t>(md, k::seed);
  info.sampler = data::sampler_state_from_json(detail::checkpoint_entry(md, k::sampler));
  WBWAM_CHECK(info.sampler.step == static_cast<std::uint64_t>(info.step), "training checkpoint: the sampler is at step ",
              info.sampler.step, ", the checkpoint at step ", info.step);
  stats_expectation expect;
  expect.mode = parse_norm_mode(info.config.stats.mode);
  info.action_stats = stats_from_json(detail::checkpoint_entry(md, k::action_stats), expect);
  info.state_stats = stats_from_json(detail::checkpoint_entry(md, k::state_stats), expect);
  WBWAM_CHECK(info.action_stats.layout.empty() || info.action_stats.layout == expected_layout,
              "training checkpoint: the trainer uses action layout '", expected_layout,
              "', the file's action stats are for layout '", info.action_stats.layout, "'");
  info.tokenizer.vocab = detail::parse_checkpoint_integer<index_t>(md, k::text_vocab);
  info.tokenizer.max_tokens = detail::parse_checkpoint_integer<index_t>(md, k::text_tokens);
  return info;
}

template <class Scalar>
void load_training_tensors(const io::safetensors_file& file, const training_checkpoint_info& info,
                           nn::parameter_registry<Scalar>& weights, nn::parameter_registry<Scalar>& text,
                           nn::adamw<Scalar>& opt) {
  nn::parameter_registry<Scalar> bundle;
  detail::add_bundle_shapes(bundle, weights, text);
  io::load_safetensors(file, bundle);  // strict: every tensor present, of its shape, finite; no stranger
  const std::size_t n = weights.size(), nt = text.size();
  std::vector<nn::matrix<Scalar>> m, v;
  for (std::size_t i = 0; i < n; ++i) {
    m.push_back(std::move(bundle[n + nt + i].value));
    v.push_back(std::move(bundle[2 * n + nt + i].value));
  }
  opt.restore(std::move(m), std::move(v), info.adamw_steps);  // checks first; may throw before any change
  for (std::size_t i = 0; i < n; ++i) weights[i].value = std::move(bundle[i].value);
  for (std::size_t i = 0; i < nt; ++i) text[i].value = std::move(bundle[n + i].value);
}

template <class Scalar>
void load_training_weights(const io::safetensors_file& file, nn::parameter_registry<Scalar>& weights,
                           nn::parameter_registry<Scalar>& text) {
  nn::parameter_registry<Scalar> bundle;
  detail::add_bundle_shapes(bundle, weights, text);
  io::load_safetensors(file, bundle);  // strict: every tensor present, of its shape, finite; no stranger
  const std::size_t n = weights.size(), nt = text.size();
  for (std::size_t i = 0; i < n; ++i) weights[i].value = std::move(bundle[i].value);
  for (std::size_t i = 0; i < nt; ++i) text[i].value = std::move(bundle[n + i].value);
}

}  // namespace wbwam::train
