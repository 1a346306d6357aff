// SPDX-License-Identifier: BSD-3-Clause
// wbwam/interop/official.hpp without PyTorch: the Conv3d patch embedding against a direct
// convolution, export → import bit for bit, BF16 checkpoints, and every bad input (missing,
// extra, mis-shaped tensors, truncated files, configs wbwam cannot represent).
#include "wbwam/interop/official.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <string>
#include <vector>

using namespace wbwam;

namespace {

nlohmann::json model_section() {
  return nlohmann::json::parse(R"({
    "proprio_dim": 4, "tokenizer_max_len": 3,
    "video_dit_config": {"patch_size": [1, 2, 2], "in_dim": 3, "hidden_dim": 16, "ffn_dim": 24, "freq_dim": 8,
      "text_dim": 6, "out_dim": 3, "num_heads": 2, "attn_head_dim": 8, "num_layers": 2, "eps": 1e-06,
      "action_conditioned": false},
    "action_dit_config": {"action_dim": 5, "hidden_dim": 12, "ffn_dim": 20, "num_heads": 2, "attn_head_dim": 8,
      "num_layers": 2, "text_dim": 6, "freq_dim": 8, "eps": 1e-06}})");
}

struct model_f {
  interop::official_config cfg = interop::official_config_from_json(model_section());
  nn::parameter_registry<float> reg;
  model::mot<float> net{reg, interop::to_mot_config(cfg)};
  explicit model_f(std::uint64_t seed) {
    pcg32 g(seed);
    for (auto& p : reg)
      for (index_t i = 0; i < p.value.size(); ++i) p.value.data()[i] = static_cast<float>(standard_normal(g));
  }
};

// A safetensors file as editable entries (name, dtype, shape, raw bytes).
struct entry {
  std::string name, dtype;
  std::vector<std::int64_t> shape;
  std::vector<unsigned char> bytes;
};

std::vector<entry> entries(const std::vector<unsigned char>& raw) {
  const auto f = io::safetensors_file::parse(raw);
  std::uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= static_cast<std::uint64_t>(raw[i]) << (8 * i);
  std::vector<entry> out;
  for (const auto& t : f.tensors())
    out.push_back({t.name,
                   io::dtype_name(t.type),
                   t.shape,
                   {raw.begin() + static_cast<std::ptrdiff_t>(8 + n + t.begin),
                    raw.begin() + static_cast<std::ptrdiff_t>(8 + n + t.end)}});
  return out;
}

std::vector<unsigned char> write(const std::vector<entry>& es) {
  nlohmann::ordered_json h = nlohmann::ordered_json::object();
  std::uint64_t off = 0;
  for (const auto& e : es) {
    h[e.name] = {{"dtype", e.dtype}, {"shape", e.shape}, {"data_offsets", {off, off + e.bytes.size()}}};
    off += e.bytes.size();
  }
  const std::string text = h.dump();
  std::vector<unsigned char> out(8 + text.size() + off);
  for (int i = 0; i < 8; ++i) out[i] = static_cast<unsigned char>((text.size() >> (8 * i)) & 0xffu);
  std::memcpy(out.data() + 8, text.data(), text.size());
  std::size_t pos = 8 + text.size();
  for (const auto& e : es) {
    if (!e.bytes.empty()) std::memcpy(out.data() + pos, e.bytes.data(), e.bytes.size());
    pos += e.bytes.size();
  }
  return out;
}

std::string import_error(const std::vector<unsigned char>& raw, const interop::official_config& cfg) {
  nn::parameter_registry<float> reg;
  model::mot<float> net(reg, interop::to_mot_config(cfg));
  try {
    interop::import_official(io::safetensors_file::parse(raw), cfg, reg);
  } catch (const wbwam::error& e) {
    return e.what();
  }
  return "";
}

std::string config_error(const nlohmann::json& j) {
  try {
    (void)interop::to_mot_config(interop::official_config_from_json(j));
  } catch (const wbwam::error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Interop, ConfigMapsToTheMot) {
  const auto cfg = interop::official_config_from_json(nlohmann::json{{"model", model_section()}});
  const auto m = interop::to_mot_config(cfg);
  EXPECT_EQ(m.video_dim, 16);
  EXPECT_EQ(m.video_ffn, 24);
  EXPECT_EQ(m.action_dim, 12);
  EXPECT_EQ(m.action_ffn, 20);
  EXPECT_EQ(m.heads, 2);
  EXPECT_EQ(m.head_dim, 8);
  EXPECT_EQ(m.layers, 2);
  EXPECT_EQ(m.latent_channels, 3 * 1 * 2 * 2);  // one 1×2×2 patch of 3 channels per token
  EXPECT_EQ(m.action_channels, 5);
  EXPECT_EQ(m.proprio_dim, 4);
  EXPECT_EQ(m.text_dim, 6);
  EXPECT_EQ(m.freq_dim, 8);
  EXPECT_EQ(cfg.text_len, 3);
  EXPECT_EQ(interop::official_config_from_json(interop::official_config_to_json(cfg)).video.patch_size,
            cfg.video.patch_size);
}

TEST(Interop, ConfigsWbwamCannotRepresentAreRefused) {
  auto j = model_section();
  j["action_dit_config"]["num_heads"] = 4;
  EXPECT_NE(config_error(j).find("num_heads"), std::string::npos) << config_error(j);
  j = model_section();
  j["video_dit_config"]["out_dim"] = 4;
  EXPECT_NE(config_error(j).find("out_dim"), std::string::npos) << config_error(j);
  j = model_section();
  j["video_dit_config"]["action_conditioned"] = true;
  EXPECT_NE(config_error(j).find("action_conditioned"), std::string::npos) << config_error(j);
  j = model_section();
  j["action_dit_config"].erase("ffn_dim");
  EXPECT_NE(config_error(j).find("action_dit_config.ffn_dim"), std::string::npos) << config_error(j);
  j = model_section();
  j["video_dit_config"]["hidden_dim"] = "3072";
  EXPECT_NE(config_error(j).find("video_dit_config.hidden_dim"), std::string::npos) << config_error(j);
  j = model_section();
  j["action_dit_config"]["num_layers"] = 3;
  EXPECT_NE(config_error(j).find("num_layers"), std::string::npos) << config_error(j);
}

TEST(Interop, PatchEmbeddingIsTheConv3dOfTheExportedWeight) {
  model_f m(3);
  const auto raw = interop::serialize_official(m.reg, m.cfg);
  const auto file = io::safetensors_file::parse(raw);
  const auto& wt = file.tensor("mot.mixtures.video.patch_embedding.weight");
  ASSERT_EQ(wt.shape, (std::vector<std::int64_t>{16, 3, 1, 2, 2}));
  std::vector<double> w(wt.numel()), b(16);
  file.copy_values(wt, w.data());
  file.copy_values(file.tensor("mot.mixtures.video.patch_embedding.bias"), b.data());
  // Latents [C=3, T=2, H=4, W=6]; Conv3d with kernel = stride = (1, 2, 2), computed directly.
  const index_t C = 3, T = 2, H = 4, W = 6;
  pcg32 g(5);
  nn::matrix<float> lat(C, T * H * W);
  for (index_t i = 0; i < lat.size(); ++i) lat.data()[i] = static_cast<float>(standard_normal(g));
  const auto x = [&](index_t c, index_t t, index_t y, index_t z) { return double(lat(c, (t * H + y) * W + z)); };
  const auto tokens = interop::patchify<float>(m.cfg, lat, T, H, W);
  ASSERT_EQ(tokens.rows(), T * (H / 2) * (W / 2));
  const auto& pw = m.reg.get("video.patch_embedding.weight").value;
  const auto& pb = m.reg.get("video.patch_embedding.bias").value;
  double worst = 0;
  for (index_t f = 0; f < T; ++f)
    for (index_t i = 0; i < H / 2; ++i)
      for (index_t j = 0; j < W / 2; ++j)
        for (index_t d = 0; d < 16; ++d) {
          double conv = b[d];
          for (index_t c = 0; c < C; ++c)
            for (index_t kh = 0; kh < 2; ++kh)
              for (index_t kw = 0; kw < 2; ++kw)
                conv += w[((d * C + c) * 2 + kh) * 2 + kw] * x(c, f, 2 * i + kh, 2 * j + kw);
          const index_t s = (f * (H / 2) + i) * (W / 2) + j;
          const double lin = (tokens.row(s).cast<double>() * pw.row(d).transpose().cast<double>())(0, 0) + pb(0, d);
          worst = std::max(worst, std::abs(conv - lin));
        }
  EXPECT_LT(worst, 1e-5);
  // unpatchify inverts patchify exactly.
  EXPECT_EQ(interop::unpatchify<float>(m.cfg, tokens, T, H, W), lat);
}

TEST(Interop, ExportThenImportIsBitExactAndNamesAreOfficial) {
  model_f a(1), b(2);
  const auto raw = interop::serialize_official(a.reg, a.cfg);
  const auto file = io::safetensors_file::parse(raw);
  EXPECT_EQ(file.tensors().size(), a.reg.size());
  for (const char* name : {"mot.mixtures.video.head.head.weight", "mot.mixtures.video.blocks.1.modulation",
                           "mot.mixtures.action.action_encoder.bias", "mot.mixtures.action.head.weight",
                           "mot.mixtures.action.time_projection.1.weight", "proprio_encoder.weight"})
    EXPECT_TRUE(file.contains(name)) << name;
  EXPECT_EQ(file.tensor("mot.mixtures.video.head.head.weight").shape, (std::vector<std::int64_t>{12, 16}));
  EXPECT_EQ(file.tensor("proprio_encoder.weight").shape, (std::vector<std::int64_t>{6, 4}));
  interop::import_official(file, interop::official_config_of(file), b.reg);
  for (std::size_t i = 0; i < a.reg.size(); ++i) EXPECT_EQ(a.reg[i].value, b.reg[i].value) << a.reg[i].name;
  // Without the metadata, the shapes and the head count give the same config.
  auto es = entries(raw);
  const auto bare = io::safetensors_file::parse(write(es));
  EXPECT_THROW((void)interop::official_config_of(bare), wbwam::error);
  EXPECT_EQ(interop::official_config_to_json(interop::official_config_of(bare, 2)).dump(), [&] {
    auto c = a.cfg;
    c.text_len = 0;
    return interop::official_config_to_json(c).dump();
  }());
}

TEST(Interop, Bf16CheckpointsAreConverted) {
  model_f a(4), b(5);
  auto es = entries(interop::serialize_official(a.reg, a.cfg));
  std::vector<float> expected;
  for (auto& e : es) {
    std::vector<unsigned char> half(e.bytes.size() / 2);
    for (std::size_t k = 0; k < half.size() / 2; ++k) {
      std::uint32_t bits;
      std::memcpy(&bits, e.bytes.data() + 4 * k, 4);
      const std::uint16_t top = static_cast<std::uint16_t>(bits >> 16);  // truncation: an exact bf16 value
      std::memcpy(half.data() + 2 * k, &top, 2);
      const std::uint32_t back = static_cast<std::uint32_t>(top) << 16;
      float f;
      std::memcpy(&f, &back, 4);
      if (e.name == "mot.mixtures.video.blocks.0.self_attn.q.weight") expected.push_back(f);
    }
    e.dtype = "BF16";
    e.bytes = half;
  }
  const auto file = io::safetensors_file::parse(write(es));
  interop::import_official(file, a.cfg, b.reg);
  const auto& q = b.reg.get("video.blocks.0.self_attn.q.weight").value;
  ASSERT_EQ(static_cast<std::size_t>(q.size()), expected.size());
  for (index_t i = 0; i < q.size(); ++i) EXPECT_EQ(q.data()[i], expected[static_cast<std::size_t>(i)]);
  EXPECT_NE(q, a.reg.get("video.blocks.0.self_attn.q.weight").value);  // bf16 did round
}

TEST(Interop, BadCheckpointsAreRefusedNamingTheTensor) {
  model_f a(6);
  const auto raw = interop::serialize_official(a.reg, a.cfg);
  const auto es = entries(raw);

  auto missing = es;
  std::erase_if(missing,
                [](const entry& e) { return e.name == "mot.mixtures.action.blocks.1.cross_attn.norm_k.weight"; });
  auto msg = import_error(write(missing), a.cfg);
  EXPECT_NE(msg.find("'mot.mixtures.action.blocks.1.cross_attn.norm_k.weight'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing"), std::string::npos) << msg;

  auto extra = es;
  extra.push_back(
      {"mot.mixtures.video.action_embedding.weight", "F32", {16, 5}, std::vector<unsigned char>(16 * 5 * 4)});
  msg = import_error(write(extra), a.cfg);
  EXPECT_NE(msg.find("'mot.mixtures.video.action_embedding.weight'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("no wbwam parameter"), std::string::npos) << msg;

  auto shaped = es;
  for (auto& e : shaped)
    if (e.name == "mot.mixtures.video.blocks.0.ffn.0.weight") e.shape = {16, 24};  // transposed, same bytes
  msg = import_error(write(shaped), a.cfg);
  EXPECT_NE(msg.find("'mot.mixtures.video.blocks.0.ffn.0.weight' has shape [16, 24]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expects [24, 16]"), std::string::npos) << msg;

  // A config of other sizes than the checkpoint: the first tensor that does not fit is named.
  auto other = a.cfg;
  other.video.ffn_dim = 32;
  msg = import_error(raw, other);
  EXPECT_NE(msg.find("'mot.mixtures.video.blocks.0.ffn.0.weight' has shape [24, 16]"), std::string::npos) << msg;

  auto nan = es;
  for (auto& e : nan)
    if (e.name == "proprio_encoder.bias") {
      const float v = std::numeric_limits<float>::quiet_NaN();
      std::memcpy(e.bytes.data() + 4, &v, 4);
    }
  msg = import_error(write(nan), a.cfg);
  EXPECT_NE(msg.find("'proprio_encoder.bias'"), std::string::npos) << msg;

  auto bytes = raw;
  bytes.resize(bytes.size() - 6);  // truncated inside the last tensor
  const std::string last = io::safetensors_file::parse(raw).tensors().back().name;
  try {
    (void)io::safetensors_file::parse(bytes);
    ADD_FAILURE() << "a truncated file was accepted";
  } catch (const wbwam::error& e) {
    msg = e.what();
    EXPECT_NE(msg.find(last), std::string::npos) << msg;
    EXPECT_NE(msg.find("data_offsets"), std::string::npos) << msg;
  }
}

TEST(Interop, FailedImportLeavesTheRegistryUnchanged) {
  model_f a(7), b(8);
  auto es = entries(interop::serialize_official(a.reg, a.cfg));
  es.pop_back();  // the last tensor missing: every earlier one was read and staged
  std::vector<nn::matrix<float>> before;
  for (const auto& p : b.reg) before.push_back(p.value);
  EXPECT_THROW(interop::import_official(io::safetensors_file::parse(write(es)), a.cfg, b.reg), wbwam::error);
  for (std::size_t i = 0; i < b.reg.size(); ++i) EXPECT_EQ(b.reg[i].value, before[i]) << b.reg[i].name;
  // A registry of another configuration is refused before anything is read.
  auto other = a.cfg;
  other.video.num_layers = other.action.num_layers = 3;
  EXPECT_THROW(
      interop::import_official(io::safetensors_file::parse(interop::serialize_official(a.reg, a.cfg)), other, b.reg),
      wbwam::error);
}
