// SPDX-License-Identifier: BSD-3-Clause
// Implementation of wbwam/interop/official.hpp (included at its end; not a public header).
#pragma once

#include <cstring>
#include <set>
#include <string_view>

namespace wbwam::interop {

namespace detail {

inline constexpr const char* video_prefix = "mot.mixtures.video.";    // MoT(mixtures={"video": ...}), mot.py
inline constexpr const char* action_prefix = "mot.mixtures.action.";  // MoT(mixtures={"action": ...}), mot.py
inline constexpr const char* proprio_prefix = "proprio_encoder.";     // WBWAM.proprio_encoder, wbwam.py

inline bool starts_with(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }

/// The official name of a wbwam MoT parameter (model/mot.hpp names; docs/interop.md has the table).
inline std::string official_name(const std::string& w) {
  if (starts_with(w, "proprio_embedding."))
    return proprio_prefix + w.substr(std::string_view("proprio_embedding.").size());
  if (starts_with(w, "action.action_embedding."))
    return std::string(action_prefix) + "action_encoder." +
           w.substr(std::string_view("action.action_embedding.").size());
  if (starts_with(w, "video.")) return video_prefix + w.substr(6);
  if (starts_with(w, "action.")) return action_prefix + w.substr(7);
  ::wbwam::detail::raise(::wbwam::detail::concat("interop: parameter '", w,
                                                 "' is not a wbwam MoT parameter (expected video.*, action.* or "
                                                 "proprio_embedding.*)"));
}

inline const nlohmann::json& member(const nlohmann::json& j, const std::string& where, const char* key) {
  WBWAM_CHECK(j.is_object() && j.contains(key), "official config: expected key '", where, key, "'");
  return j.at(key);
}

inline index_t positive_int(const nlohmann::json& j, const std::string& where, const char* key) {
  const auto& v = member(j, where, key);
  WBWAM_CHECK(v.is_number_integer() && v.get<std::int64_t>() > 0, "official config: expected '", where, key,
              "' to be a positive integer, got ", v.dump());
  return static_cast<index_t>(v.get<std::int64_t>());
}

inline double positive_double(const nlohmann::json& j, const std::string& where, const char* key) {
  const auto& v = member(j, where, key);
  WBWAM_CHECK(v.is_number() && v.get<double>() > 0, "official config: expected '", where, key,
              "' to be a positive number, got ", v.dump());
  return v.get<double>();
}

// A switch that changes the official module tree (extra tensors wbwam has no parameter for).
inline void require_flag(const nlohmann::json& j, const std::string& where, const char* key, bool expected) {
  if (!j.contains(key) || j.at(key).is_null()) return;
  const auto& v = j.at(key);
  WBWAM_CHECK(v.is_boolean(), "official config: expected '", where, key, "' to be a boolean, got ", v.dump());
  WBWAM_CHECK(v.get<bool>() == expected, "official config: '", where, key, "' = ", v.dump(),
              " is not supported (wbwam's MoT ", "has the tensors of ", key, " = ", expected ? "true" : "false", ")");
}

inline std::vector<index_t> file_shape(const io::safetensors_tensor& t) { return {t.shape.begin(), t.shape.end()}; }

inline std::vector<index_t> shape_of(const io::safetensors_file& f,
                                     const std::string& name,
                                     std::size_t ndim,
                                     const char* why) {
  WBWAM_CHECK(f.contains(name), "infer_official_config: tensor '", name, "' is missing (needed for ", why, ")");
  auto s = file_shape(f.tensor(name));
  WBWAM_CHECK(s.size() == ndim, "infer_official_config: tensor '", name, "' has shape ", nn::shape_string(s),
              ", expected ", ndim, " dimensions");
  return s;
}

inline index_t count_blocks(const io::safetensors_file& f, const std::string& prefix) {
  index_t l = 0;
  while (f.contains(prefix + "blocks." + std::to_string(l) + ".modulation")) ++l;
  return l;
}

template <class Scalar>
void check_registry_fits(const nn::parameter_registry<Scalar>& reg, const official_config& c) {
  const auto mc = to_mot_config(c);
  const auto expect = [&](const std::string& name, std::vector<index_t> shape) {
    WBWAM_CHECK(reg.contains(name), "interop: the registry has no parameter '", name,
                "' (expected the registry of a model::mot built with to_mot_config of the official config)");
    WBWAM_CHECK(reg.get(name).shape == shape, "interop: registry parameter '", name, "' has shape ",
                nn::shape_string(reg.get(name).shape), ", the official config gives ", nn::shape_string(shape),
                " (build the model::mot with to_mot_config of the same config)");
  };
  const index_t inner = mc.heads * mc.head_dim, last = mc.layers - 1;
  expect("video.patch_embedding.weight", {mc.video_dim, mc.latent_channels});
  expect("video.blocks.0.self_attn.q.weight", {inner, mc.video_dim});
  expect("video.blocks." + std::to_string(last) + ".ffn.0.weight", {mc.video_ffn, mc.video_dim});
  expect("video.text_embedding.0.weight", {mc.video_dim, mc.text_dim});
  expect("video.time_embedding.0.weight", {mc.video_dim, mc.freq_dim});
  expect("action.action_embedding.weight", {mc.action_dim, mc.action_channels});
  expect("action.blocks.0.self_attn.q.weight", {inner, mc.action_dim});
  expect("action.blocks." + std::to_string(last) + ".ffn.0.weight", {mc.action_ffn, mc.action_dim});
  expect("proprio_embedding.weight", {mc.text_dim, mc.proprio_dim});
  WBWAM_CHECK(!reg.contains("video.blocks." + std::to_string(mc.layers) + ".modulation"),
              "interop: the registry has more than the config's ", mc.layers, " layers");
}

}  // namespace detail

// --- configuration ---------------------------------------------------------------------------

inline official_config official_config_from_json(const nlohmann::json& root) {
  WBWAM_CHECK(root.is_object(), "official config: expected a JSON object, got ", root.type_name());
  const bool whole = root.contains("model");
  const nlohmann::json& m = whole ? root.at("model") : root;
  const std::string mw = whole ? "model." : "";
  WBWAM_CHECK(m.is_object(), "official config: expected 'model' to be an object, got ", m.type_name());
  const auto& vj = detail::member(m, mw, "video_dit_config");
  const auto& aj = detail::member(m, mw, "action_dit_config");
  const std::string vw = mw + "video_dit_config.", aw = mw + "action_dit_config.";
  official_config c;
  auto& v = c.video;
  v.hidden_dim = detail::positive_int(vj, vw, "hidden_dim");
  v.in_dim = detail::positive_int(vj, vw, "in_dim");
  v.out_dim = detail::positive_int(vj, vw, "out_dim");
  v.ffn_dim = detail::positive_int(vj, vw, "ffn_dim");
  v.freq_dim = detail::positive_int(vj, vw, "freq_dim");
  v.text_dim = detail::positive_int(vj, vw, "text_dim");
  v.num_heads = detail::positive_int(vj, vw, "num_heads");
  v.attn_head_dim = detail::positive_int(vj, vw, "attn_head_dim");
  v.num_layers = detail::positive_int(vj, vw, "num_layers");
  v.eps = detail::positive_double(vj, vw, "eps");
  const auto& ps = detail::member(vj, vw, "patch_size");
  WBWAM_CHECK(ps.is_array() && ps.size() == 3, "official config: expected '", vw,
              "patch_size' to be [kt, kh, kw], got ", ps.dump());
  for (std::size_t i = 0; i < 3; ++i) {
    WBWAM_CHECK(ps[i].is_number_integer() && ps[i].get<std::int64_t>() > 0, "official config: expected '", vw,
                "patch_size' to hold positive integers, got ", ps.dump());
    v.patch_size[i] = static_cast<index_t>(ps[i].get<std::int64_t>());
  }
  detail::require_flag(vj, vw, "has_image_input", false);
  detail::require_flag(vj, vw, "action_conditioned", false);
  detail::require_flag(vj, vw, "add_control_adapter", false);
  detail::require_flag(vj, vw, "has_ref_conv", false);
  detail::require_flag(vj, vw, "seperated_timestep", true);
  detail::require_flag(vj, vw, "fuse_vae_embedding_in_latents", true);
  auto& a = c.action;
  a.hidden_dim = detail::positive_int(aj, aw, "hidden_dim");
  a.action_dim = detail::positive_int(aj, aw, "action_dim");
  a.ffn_dim = detail::positive_int(aj, aw, "ffn_dim");
  a.freq_dim = detail::positive_int(aj, aw, "freq_dim");
  a.text_dim = detail::positive_int(aj, aw, "text_dim");
  a.num_heads = detail::positive_int(aj, aw, "num_heads");
  a.attn_head_dim = detail::positive_int(aj, aw, "attn_head_dim");
  a.num_layers = detail::positive_int(aj, aw, "num_layers");
  a.eps = detail::positive_double(aj, aw, "eps");
  c.proprio_dim = detail::positive_int(m, mw, "proprio_dim");
  if (m.contains("tokenizer_max_len") && !m.at("tokenizer_max_len").is_null())
    c.text_len = detail::positive_int(m, mw, "tokenizer_max_len");
  return c;
}

inline nlohmann::json official_config_to_json(const official_config& c) {
  const auto& v = c.video;
  const auto& a = c.action;
  nlohmann::json j;
  j["video_dit_config"] = {{"hidden_dim", v.hidden_dim},
                           {"in_dim", v.in_dim},
                           {"out_dim", v.out_dim},
                           {"ffn_dim", v.ffn_dim},
                           {"freq_dim", v.freq_dim},
                           {"text_dim", v.text_dim},
                           {"num_heads", v.num_heads},
                           {"attn_head_dim", v.attn_head_dim},
                           {"num_layers", v.num_layers},
                           {"eps", v.eps},
                           {"patch_size", {v.patch_size[0], v.patch_size[1], v.patch_size[2]}}};
  j["action_dit_config"] = {
      {"hidden_dim", a.hidden_dim},       {"action_dim", a.action_dim}, {"ffn_dim", a.ffn_dim},
      {"freq_dim", a.freq_dim},           {"text_dim", a.text_dim},     {"num_heads", a.num_heads},
      {"attn_head_dim", a.attn_head_dim}, {"num_layers", a.num_layers}, {"eps", a.eps}};
  j["proprio_dim"] = c.proprio_dim;
  if (c.text_len > 0) j["tokenizer_max_len"] = c.text_len;
  return j;
}

inline official_config infer_official_config(const io::safetensors_file& f, index_t num_heads, double eps) {
  WBWAM_CHECK(num_heads > 0, "infer_official_config: expected a positive head count, got ", num_heads);
  WBWAM_CHECK(eps > 0, "infer_official_config: expected a positive eps, got ", eps);
  const std::string V = detail::video_prefix, A = detail::action_prefix;
  official_config c;
  auto& v = c.video;
  const auto pe = detail::shape_of(f, V + "patch_embedding.weight", 5, "the video width, channels and patch size");
  v.hidden_dim = pe[0];
  v.in_dim = pe[1];
  v.patch_size = {pe[2], pe[3], pe[4]};
  const index_t patch = pe[2] * pe[3] * pe[4];
  const auto hw = detail::shape_of(f, V + "head.head.weight", 2, "the video output channels");
  WBWAM_CHECK(patch > 0 && hw[0] % patch == 0, "infer_official_config: tensor '", V, "head.head.weight' has ", hw[0],
              " outputs, not a multiple of the patch's ", patch, " positions");
  v.out_dim = hw[0] / patch;
  v.ffn_dim = detail::shape_of(f, V + "blocks.0.ffn.0.weight", 2, "the video FFN width")[0];
  v.text_dim = detail::shape_of(f, V + "text_embedding.0.weight", 2, "the text width")[1];
  v.freq_dim = detail::shape_of(f, V + "time_embedding.0.weight", 2, "the sinusoid width")[1];
  const index_t vinner = detail::shape_of(f, V + "blocks.0.self_attn.q.weight", 2, "the attention width")[0];
  WBWAM_CHECK(vinner % num_heads == 0, "infer_official_config: the video attention width ", vinner,
              " is not a multiple of num_heads = ", num_heads);
  v.num_heads = num_heads;
  v.attn_head_dim = vinner / num_heads;
  v.num_layers = detail::count_blocks(f, V);
  v.eps = eps;
  auto& a = c.action;
  const auto ae = detail::shape_of(f, A + "action_encoder.weight", 2, "the action width and channels");
  a.hidden_dim = ae[0];
  a.action_dim = ae[1];
  a.ffn_dim = detail::shape_of(f, A + "blocks.0.ffn.0.weight", 2, "the action FFN width")[0];
  a.text_dim = detail::shape_of(f, A + "text_embedding.0.weight", 2, "the text width")[1];
  a.freq_dim = detail::shape_of(f, A + "time_embedding.0.weight", 2, "the sinusoid width")[1];
  const index_t ainner = detail::shape_of(f, A + "blocks.0.self_attn.q.weight", 2, "the attention width")[0];
  WBWAM_CHECK(ainner % num_heads == 0, "infer_official_config: the action attention width ", ainner,
              " is not a multiple of num_heads = ", num_heads);
  a.num_heads = num_heads;
  a.attn_head_dim = ainner / num_heads;
  a.num_layers = detail::count_blocks(f, A);
  a.eps = eps;
  c.proprio_dim = detail::shape_of(f, std::string(detail::proprio_prefix) + "weight", 2, "the proprio width")[1];
  return c;
}

inline official_config official_config_of(const io::safetensors_file& f, std::optional<index_t> num_heads) {
  const auto& md = f.metadata();
  const auto it = md.find(metadata_config_key);
  if (it != md.end()) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(it->second);
    } catch (const nlohmann::json::exception& e) {
      ::wbwam::detail::raise(::wbwam::detail::concat("official checkpoint: metadata '", metadata_config_key,
                                                     "' is not valid JSON: ", e.what()));
    }
    return official_config_from_json(j);
  }
  WBWAM_CHECK(num_heads.has_value(), "official checkpoint: no '", metadata_config_key,
              "' metadata and no head count given: pass the model config's num_heads to infer the sizes from the "
              "tensor shapes (or convert with tools/pt_to_safetensors.py --config config.yaml)");
  return infer_official_config(f, *num_heads);
}

inline model::mot_config to_mot_config(const official_config& c) {
  const auto& v = c.video;
  const auto& a = c.action;
  const auto same = [](index_t x, index_t y, const char* what) {
    WBWAM_CHECK(x == y, "official config: wbwam's MoT needs the same ", what, " in both experts, got video ", x,
                " and action ", y);
  };
  for (index_t s :
       {v.hidden_dim,    v.in_dim,        v.out_dim,    v.ffn_dim,       v.freq_dim,      v.text_dim,     v.num_heads,
        v.attn_head_dim, v.num_layers,    a.hidden_dim, a.action_dim,    a.ffn_dim,       a.freq_dim,     a.text_dim,
        a.num_heads,     a.attn_head_dim, a.num_layers, v.patch_size[0], v.patch_size[1], v.patch_size[2]})
    WBWAM_CHECK(s > 0, "official config: expected positive sizes, got ", official_config_to_json(c).dump());
  same(v.num_heads, a.num_heads, "num_heads");
  same(v.attn_head_dim, a.attn_head_dim, "attn_head_dim");
  same(v.num_layers, a.num_layers, "num_layers");
  same(v.text_dim, a.text_dim, "text_dim");
  same(v.freq_dim, a.freq_dim, "freq_dim");
  WBWAM_CHECK(v.eps == a.eps, "official config: wbwam's MoT needs the same eps in both experts, got video ", v.eps,
              " and action ", a.eps);
  WBWAM_CHECK(v.in_dim == v.out_dim,
              "official config: wbwam's video tokens are the same patches in and out, got in_dim ", v.in_dim,
              " and out_dim ", v.out_dim);
  WBWAM_CHECK(c.proprio_dim > 0, "official config: wbwam's MoT needs the proprio encoder (proprio_dim > 0), got ",
              c.proprio_dim);
  WBWAM_CHECK(v.freq_dim % 2 == 0 && v.attn_head_dim % 2 == 0,
              "official config: expected even freq_dim and attn_head_dim, got ", v.freq_dim, " and ", v.attn_head_dim);
  model::mot_config m;
  m.video_dim = v.hidden_dim;
  m.video_ffn = v.ffn_dim;
  m.action_dim = a.hidden_dim;
  m.action_ffn = a.ffn_dim;
  m.heads = v.num_heads;
  m.head_dim = v.attn_head_dim;
  m.layers = v.num_layers;
  m.latent_channels = c.patch_features();
  m.action_channels = a.action_dim;
  m.proprio_dim = c.proprio_dim;
  m.text_dim = v.text_dim;
  m.freq_dim = v.freq_dim;
  m.eps = v.eps;
  m.rope_theta = 10000.0;  // precompute_freqs_cis(..., theta=10000.0), wan_video_dit.py
  return m;
}

// --- mapping -----------------------------------------------------------------------------------

template <class Scalar>
std::vector<tensor_mapping> official_mapping(const nn::parameter_registry<Scalar>& reg, const official_config& c) {
  detail::check_registry_fits(reg, c);
  std::vector<tensor_mapping> out;
  out.reserve(reg.size());
  for (const auto& p : reg) {
    tensor_mapping m;
    m.wbwam_name = p.name;
    m.official_name = detail::official_name(p.name);
    m.wbwam_shape = p.shape;
    m.official_shape = p.shape;
    if (p.name == "video.patch_embedding.weight") {
      m.conv3d = true;
      m.official_shape = {c.video.hidden_dim, c.video.in_dim, c.video.patch_size[0], c.video.patch_size[1],
                          c.video.patch_size[2]};
    }
    out.push_back(std::move(m));
  }
  return out;
}

namespace detail {

// Conv3d weight w[d, c, it, ih, iw] (row-major) ↔ wbwam W[d, ((it·kh + ih)·kw + iw)·C + c].
template <class Scalar, bool ToWbwam>
void permute_patch(const official_config& cfg, const Scalar* src, Scalar* dst) {
  const index_t D = cfg.video.hidden_dim, C = cfg.video.in_dim, kt = cfg.video.patch_size[0],
                kh = cfg.video.patch_size[1], kw = cfg.video.patch_size[2], P = kt * kh * kw;
  for (index_t d = 0; d < D; ++d)
    for (index_t ch = 0; ch < C; ++ch)
      for (index_t it = 0; it < kt; ++it)
        for (index_t ih = 0; ih < kh; ++ih)
          for (index_t iw = 0; iw < kw; ++iw) {
            const index_t o = (((d * C + ch) * kt + it) * kh + ih) * kw + iw;
            const index_t w = d * P * C + ((it * kh + ih) * kw + iw) * C + ch;
            if constexpr (ToWbwam)
              dst[w] = src[o];
            else
              dst[o] = src[w];
          }
}

}  // namespace detail

// --- import ------------------------------------------------------------------------------------

template <class Scalar>
void import_official(const io::safetensors_file& file, const official_config& c, nn::parameter_registry<Scalar>& reg) {
  const auto maps = official_mapping(reg, c);
  std::set<std::string> used;
  std::vector<nn::matrix<Scalar>> staged;
  staged.reserve(maps.size());
  std::vector<Scalar> buf;
  for (std::size_t i = 0; i < maps.size(); ++i) {
    const auto& m = maps[i];
    WBWAM_CHECK(file.contains(m.official_name), "import_official: tensor '", m.official_name, "' (wbwam '",
                m.wbwam_name, "') is missing from the checkpoint");
    const auto& t = file.tensor(m.official_name);
    const auto fs = detail::file_shape(t);
    WBWAM_CHECK(fs == m.official_shape, "import_official: tensor '", m.official_name, "' has shape ",
                nn::shape_string(fs), " in the checkpoint, the official config expects ",
                nn::shape_string(m.official_shape), " (wbwam '", m.wbwam_name, "')");
    used.insert(m.official_name);
    const auto& p = reg[i];
    staged.emplace_back(p.value.rows(), p.value.cols());
    if (m.conv3d) {
      buf.resize(static_cast<std::size_t>(t.numel()));
      file.copy_values(t, buf.data());
      detail::permute_patch<Scalar, true>(c, buf.data(), staged.back().data());
    } else {
      file.copy_values(t, staged.back().data());
    }
  }
  for (const auto& t : file.tensors())
    WBWAM_CHECK(
        used.count(t.name) != 0, "import_official: tensor '", t.name, "' ", nn::shape_string(detail::file_shape(t)),
        " in the checkpoint has no wbwam parameter (a module wbwam's MoT does not have, or a config that does not "
        "match the checkpoint)");
  for (std::size_t i = 0; i < reg.size(); ++i) reg[i].value = std::move(staged[i]);
}

template <class Scalar>
official_config import_official(const std::string& path,
                                nn::parameter_registry<Scalar>& reg,
                                std::optional<index_t> num_heads) {
  const auto file = io::safetensors_file::read(path);
  const auto c = official_config_of(file, num_heads);
  import_official(file, c, reg);
  return c;
}

// --- export ------------------------------------------------------------------------------------

template <class Scalar>
std::vector<unsigned char> serialize_official(const nn::parameter_registry<Scalar>& reg, const official_config& c) {
  const auto maps = official_mapping(reg, c);
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  header["__metadata__"] = {{metadata_config_key, official_config_to_json(c).dump()}, {"format", "pt"}};
  std::uint64_t offset = 0;
  for (std::size_t i = 0; i < maps.size(); ++i) {
    const auto& p = reg[i];
    WBWAM_CHECK(p.value.allFinite(), "export_official: parameter '", p.name,
                "' holds NaN or inf; refusing to write it");
    const std::uint64_t nbytes = static_cast<std::uint64_t>(p.numel()) * 4;
    header[maps[i].official_name] = {
        {"dtype", "F32"}, {"shape", maps[i].official_shape}, {"data_offsets", {offset, offset + nbytes}}};
    offset += nbytes;
  }
  std::string text = header.dump();
  text.append((8 - (text.size() % 8)) % 8, ' ');
  std::vector<unsigned char> out(8 + text.size() + offset);
  const std::uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<unsigned char>((n >> (8 * i)) & 0xffu);
  std::memcpy(out.data() + 8, text.data(), text.size());
  unsigned char* data = out.data() + 8 + text.size();
  std::vector<Scalar> buf;
  for (std::size_t i = 0; i < maps.size(); ++i) {
    const auto& p = reg[i];
    const Scalar* src = p.value.data();
    if (maps[i].conv3d) {
      buf.resize(static_cast<std::size_t>(p.numel()));
      detail::permute_patch<Scalar, false>(c, p.value.data(), buf.data());
      src = buf.data();
    }
    for (index_t k = 0; k < p.numel(); ++k) {
      const auto f = static_cast<float>(src[k]);
      std::memcpy(data, &f, 4);
      data += 4;
    }
  }
  return out;
}

template <class Scalar>
void export_official(const std::string& path, const nn::parameter_registry<Scalar>& reg, const official_config& c) {
  const auto bytes = serialize_official(reg, c);
  io::write_file_atomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

// --- token layout --------------------------------------------------------------------------------

namespace detail {
template <class Scalar, bool ToTokens>
void patch_copy(const official_config& c, Scalar* lat, Scalar* tok, index_t frames, index_t height, index_t width) {
  const index_t C = c.video.in_dim, kt = c.video.patch_size[0], kh = c.video.patch_size[1], kw = c.video.patch_size[2];
  const index_t F = frames / kt, H = height / kh, W = width / kw, P = kt * kh * kw * C, THW = frames * height * width;
  for (index_t f = 0; f < F; ++f)
    for (index_t y = 0; y < H; ++y)
      for (index_t x = 0; x < W; ++x)
        for (index_t it = 0; it < kt; ++it)
          for (index_t ih = 0; ih < kh; ++ih)
            for (index_t iw = 0; iw < kw; ++iw)
              for (index_t ch = 0; ch < C; ++ch) {
                const index_t s = (f * H + y) * W + x;
                const index_t j = ((it * kh + ih) * kw + iw) * C + ch;
                const index_t l = ch * THW + ((f * kt + it) * height + (y * kh + ih)) * width + (x * kw + iw);
                if constexpr (ToTokens)
                  tok[s * P + j] = lat[l];
                else
                  lat[l] = tok[s * P + j];
              }
}
inline void check_grid(const official_config& c, index_t frames, index_t height, index_t width, const char* who) {
  const auto& p = c.video.patch_size;
  WBWAM_CHECK(frames > 0 && height > 0 && width > 0 && frames % p[0] == 0 && height % p[1] == 0 && width % p[2] == 0,
              who, ": expected a latent grid divisible by the patch (", p[0], ", ", p[1], ", ", p[2], "), got ", frames,
              "x", height, "x", width);
}
}  // namespace detail

template <class Scalar>
nn::matrix<Scalar> patchify(
    const official_config& c, nn::cref<Scalar> latents, index_t frames, index_t height, index_t width) {
  detail::check_grid(c, frames, height, width, "interop::patchify");
  nn::check_shape(latents, c.video.in_dim, frames * height * width, "interop::patchify latents [C, T*H*W]");
  const auto& p = c.video.patch_size;
  nn::matrix<Scalar> lat = latents;  // contiguous row-major
  nn::matrix<Scalar> tok((frames / p[0]) * (height / p[1]) * (width / p[2]), c.patch_features());
  detail::patch_copy<Scalar, true>(c, lat.data(), tok.data(), frames, height, width);
  return tok;
}

template <class Scalar>
nn::matrix<Scalar> unpatchify(
    const official_config& c, nn::cref<Scalar> tokens, index_t frames, index_t height, index_t width) {
  detail::check_grid(c, frames, height, width, "interop::unpatchify");
  const auto& p = c.video.patch_size;
  nn::check_shape(tokens, (frames / p[0]) * (height / p[1]) * (width / p[2]), c.patch_features(),
                  "interop::unpatchify tokens");
  nn::matrix<Scalar> tok = tokens;
  nn::matrix<Scalar> lat(c.video.in_dim, frames * height * width);
  detail::patch_copy<Scalar, false>(c, lat.data(), tok.data(), frames, height, width);
  return lat;
}

}  // namespace wbwam::interop
