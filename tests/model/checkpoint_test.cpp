// SPDX-License-Identifier: BSD-3-Clause
// MoT checkpoints: the metadata (config, normalizer mode and stats, layout) round-trips with the
// weights, the raw header carries them as documented, and a file for another config, a plain
// safetensors file, or inconsistent normalizer entries are refused before any weight is touched.
#include "wbwam/model/checkpoint.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "../nn/gradcheck.hpp"
#include "error_of.hpp"
#include "tiny_mot.hpp"

using namespace wbwam;
using namespace wbwam::model;

namespace {

mot_config tiny_config() {
  mot_config c = test::tiny_mot_config();
  c.eps = 1e-5;
  c.rope_theta = 5000.0;
  return c;
}

normalization_stats make_stats(pcg32& g) {
  normalization_stats s;
  s.mode = norm_mode::q01_q99;
  s.layout = "";  // the tiny model has 4 action channels, not g1_wuji's 96 (checked on save and load)
  s.dim = 4;
  s.q01.resize(1, 4);
  s.q99.resize(1, 4);
  for (index_t d = 0; d < 4; ++d) {
    s.q01(0, d) = uniform(g, -1.0, -0.1);
    s.q99(0, d) = uniform(g, 0.1, 1.0);
  }
  return s;
}

std::string temp_path(const std::string& name) { return ::testing::TempDir() + "wbwam_checkpoint_" + std::to_string(::getpid()) + "_" + name; }

// The JSON header of a safetensors file, parsed independently of wbwam's reader.
nlohmann::json raw_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[std::size_t(i)]);
  return nlohmann::json::parse(bytes.substr(8, n));
}

}  // namespace

TEST(Checkpoint, RoundTripCarriesConfigNormalizerAndLayout) {
  pcg32 g(7);
  nn::parameter_registry<float> reg;
  const mot<float> net(reg, tiny_config());
  net.init_default(g);
  for (auto& p : reg) p.value += test::random_matrix(g, p.value.rows(), p.value.cols(), 0.3).cast<float>();
  checkpoint_info info{"", make_stats(g)};
  const std::string path = temp_path("roundtrip.safetensors");
  save_checkpoint(path, reg, net, info);

  // The header, read as plain JSON: the documented keys with the config's values.
  const auto h = raw_header(path);
  const auto& md = h.at("__metadata__");
  EXPECT_EQ(md.at("wbwam.format").get<std::string>(), "wbwam-mot-1");
  EXPECT_EQ(md.at("wbwam.layout").get<std::string>(), "");
  EXPECT_EQ(md.at("wbwam.normalizer.mode").get<std::string>(), "q01/q99");
  const auto cfg = nlohmann::json::parse(md.at("wbwam.mot_config").get<std::string>());
  EXPECT_EQ(cfg.at("video_dim").get<long>(), 8);
  EXPECT_EQ(cfg.at("head_dim").get<long>(), 6);
  EXPECT_EQ(cfg.at("eps").get<double>(), 1e-5);
  EXPECT_EQ(cfg.at("rope_theta").get<double>(), 5000.0);

  nn::parameter_registry<float> reg2;
  const mot<float> net2(reg2, tiny_config());
  const auto got = load_checkpoint(path, reg2, net2);
  for (std::size_t i = 0; i < reg.size(); ++i) EXPECT_TRUE(reg2[i].value == reg[i].value) << reg[i].name;
  EXPECT_EQ(got.layout, "");
  ASSERT_TRUE(got.action_stats.has_value());
  EXPECT_EQ(got.action_stats->mode, norm_mode::q01_q99);
  EXPECT_EQ(got.action_stats->dim, 4);
  EXPECT_TRUE(got.action_stats->q01 == info.action_stats->q01);
  EXPECT_TRUE(got.action_stats->q99 == info.action_stats->q99);

  // Without stats: no normalizer keys, none loaded.
  save_checkpoint(path, reg, net, checkpoint_info{"", std::nullopt});
  EXPECT_FALSE(raw_header(path).at("__metadata__").contains("wbwam.normalizer.mode"));
  EXPECT_FALSE(load_checkpoint(path, reg2, net2).action_stats.has_value());
  std::remove(path.c_str());
}

TEST(Checkpoint, ConfigFromJsonRoundTripsAndRejectsMissingFields) {
  const auto c = tiny_config();
  const auto back = mot_config_from_json(mot_config_to_json(c));
  EXPECT_NO_THROW(check_config_matches(c, back));
  EXPECT_EQ(back.eps, c.eps);
  EXPECT_EQ(back.layers, c.layers);
  auto j = nlohmann::json::parse(mot_config_to_json(c));
  j.erase("freq_dim");
  try {
    mot_config_from_json(j.dump());
    FAIL() << "expected an error";
  } catch (const error& e) {
    EXPECT_NE(std::string(e.what()).find("freq_dim"), std::string::npos) << e.what();
  }
  j = nlohmann::json::parse(mot_config_to_json(c));
  j["heads"] = 2.5;
  EXPECT_THROW(mot_config_from_json(j.dump()), error);
  EXPECT_THROW(mot_config_from_json("{not json"), error);
}

TEST(Checkpoint, MismatchedConfigIsRefusedNamingTheField) {
  pcg32 g(8);
  nn::parameter_registry<float> reg;
  const mot<float> net(reg, tiny_config());
  net.init_default(g);
  const std::string path = temp_path("mismatch.safetensors");
  save_checkpoint(path, reg, net, checkpoint_info{"", make_stats(g)});

  // Same parameter shapes (so plain load_safetensors would accept it), different RoPE base.
  mot_config other = tiny_config();
  other.rope_theta = 10000.0;
  nn::parameter_registry<float> reg2;
  const mot<float> net2(reg2, other);
  for (auto& p : reg2) p.value.setConstant(3.0f);
  try {
    load_checkpoint(path, reg2, net2);
    FAIL() << "expected a config mismatch";
  } catch (const error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("rope_theta"), std::string::npos) << m;
    EXPECT_NE(m.find("10000"), std::string::npos) << m;
    EXPECT_NE(m.find("5000"), std::string::npos) << m;
  }
  for (auto& p : reg2) EXPECT_TRUE((p.value.array() == 3.0f).all()) << p.name << " was overwritten";

  mot_config wider = tiny_config();
  wider.action_dim = 12;
  nn::parameter_registry<float> reg3;
  const mot<float> net3(reg3, wider);
  try {
    load_checkpoint(path, reg3, net3);
    FAIL() << "expected a config mismatch";
  } catch (const error& e) {
    EXPECT_NE(std::string(e.what()).find("action_dim"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}

TEST(Checkpoint, PlainFilesAndInconsistentNormalizerEntriesAreRefused) {
  pcg32 g(9);
  nn::parameter_registry<float> reg;
  const mot<float> net(reg, tiny_config());
  net.init_default(g);
  const std::string path = temp_path("plain.safetensors");
  io::save_safetensors(path, reg);  // no metadata
  try {
    load_checkpoint(path, reg, net);
    FAIL() << "expected an error";
  } catch (const error& e) {
    EXPECT_NE(std::string(e.what()).find("wbwam.format"), std::string::npos) << e.what();
  }
  auto md = checkpoint_metadata(net.config(), checkpoint_info{"", make_stats(g)});
  auto with = [&](const std::map<std::string, std::string>& m) {
    io::save_safetensors(path, reg, m);
    return io::safetensors_file::read(path);
  };
  auto bad = md;
  bad["wbwam.normalizer.mode"] = "z-score";  // the stats say q01/q99
  EXPECT_THROW(load_checkpoint(with(bad), reg, net), error);
  bad = md;
  bad.erase("wbwam.normalizer.stats");
  EXPECT_THROW(load_checkpoint(with(bad), reg, net), error);
  bad = md;
  bad["wbwam.format"] = "wbwam-mot-0";
  EXPECT_THROW(load_checkpoint(with(bad), reg, net), error);
  bad = md;
  bad.erase("wbwam.mot_config");
  EXPECT_THROW(load_checkpoint(with(bad), reg, net), error);
  // checkpoint_metadata has no checksums (they depend on the weights): refused until they are added.
  EXPECT_NE(test::error_of([&] { load_checkpoint(with(md), reg, net); }).find("wbwam.tensor_crc32"), std::string::npos);
  md["wbwam.tensor_crc32"] = tensor_checksums(reg, io::dtype::f32);
  EXPECT_NO_THROW(load_checkpoint(with(md), reg, net));
  std::remove(path.c_str());
}

// --- Integrity and layout (issue 17) -----------------------------------------------------------

namespace {

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void write_bytes(const std::string& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }
std::uint64_t header_length(const std::string& bytes) {
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[std::size_t(i)]);
  return n;
}

}  // namespace

TEST(CheckpointIntegrity, EveryTensorCarriesTheZlibCrc32OfItsBytes) {
  pcg32 g(21);
  nn::parameter_registry<float> reg;
  const mot<float> net(reg, tiny_config());
  net.init_default(g);
  const std::string path = temp_path("crc.safetensors");
  save_checkpoint(path, reg, net, checkpoint_info{"", std::nullopt});
  // Independent check: CRC-32 of the check string "123456789" is 0xCBF43926 (the zlib CRC's
  // catalogue value), and the stored CRC of a tensor is that CRC of its raw bytes in the file.
  const unsigned char check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(io::crc32_update(0, check, 9), 0xCBF43926u);
  const auto crcs = nlohmann::json::parse(raw_header(path).at("__metadata__").at("wbwam.tensor_crc32").get<std::string>());
  const auto file = io::safetensors_file::read(path);
  ASSERT_EQ(crcs.size(), file.tensors().size());
  for (const auto& t : file.tensors()) {
    char hex[9];
    std::snprintf(hex, sizeof hex, "%08x", io::crc32_update(0, file.data(t), t.end - t.begin));
    EXPECT_EQ(crcs.at(t.name).get<std::string>(), hex) << t.name;
  }
  EXPECT_EQ(verify_tensor_checksums(file), file.tensors().size());
  std::remove(path.c_str());
}

TEST(CheckpointIntegrity, AFlippedBitIsRefusedNamingTheTensorAndNothingIsOverwritten) {
  pcg32 g(22);
  nn::parameter_registry<float> reg;
  const mot<float> net(reg, tiny_config());
  net.init_default(g);
  const std::string path = temp_path("flip.safetensors");
  save_checkpoint(path, reg, net, checkpoint_info{"", std::nullopt});
  const std::string good = read_bytes(path);
  const std::uint64_t data_begin = 8 + header_length(good);
  const auto file = io::safetensors_file::read(path);
  const auto& victim = file.tensors()[file.tensors().size() / 2];
  std::string bad = good;
  bad[std::size_t(data_begin + victim.begin + 1)] ^= 0x10;  // one mantissa bit: still a finite float
  write_bytes(path, bad);
  nn::parameter_registry<float> reg2;
  const mot<float> net2(reg2, tiny_config());
  for (auto& p : reg2) p.value.setConstant(5.0f);
  const std::string e = test::error_of([&] { load_checkpoint(path, reg2, net2); });
  EXPECT_NE(e.find("tensor '" + victim.name + "': CRC-32 mismatch"), std::string::npos) << e;
  EXPECT_NE(e.find("corrupted"), std::string::npos) << e;
  for (auto& p : reg2) EXPECT_TRUE((p.value.array() == 5.0f).all()) << p.name << " was overwritten";
  std::remove(path.c_str());
}

TEST(CheckpointLayout, UnknownLayoutsAndMismatchesAreRefused) {
  pcg32 g(23);
  nn::parameter_registry<float> reg;
  const mot<float> net(reg, tiny_config());
  net.init_default(g);
  const std::string path = temp_path("layout.safetensors");
  // On save: an unknown name, and a known layout whose width is not the model's action_channels.
  std::string e = test::error_of([&] { save_checkpoint(path, reg, net, checkpoint_info{"g1_wuij", std::nullopt}); });
  EXPECT_NE(e.find("unknown action layout 'g1_wuij'"), std::string::npos) << e;
  e = test::error_of([&] { save_checkpoint(path, reg, net, checkpoint_info{"g1_wuji", std::nullopt}); });
  EXPECT_NE(e.find("layout 'g1_wuji' has 96 action dims, the model config has action_channels 4"), std::string::npos)
      << e;

  // A real g1_wuji-sized action head: saves and loads; stats of another layout are refused.
  nn::parameter_registry<float> wide_reg;
  const mot<float> wide(wide_reg, test::tiny_mot_config(96));
  wide.init_default(g);
  normalization_stats s = make_stats(g);
  s.layout = "g1_wuji";
  save_checkpoint(path, wide_reg, wide, checkpoint_info{"g1_wuji", s});
  nn::parameter_registry<float> wide_reg2;
  const mot<float> wide2(wide_reg2, test::tiny_mot_config(96));
  EXPECT_EQ(load_checkpoint(path, wide_reg2, wide2).layout, "g1_wuji");
  s.layout = "g1_wujx";
  e = test::error_of([&] { save_checkpoint(path, wide_reg, wide, checkpoint_info{"g1_wuji", s}); });
  EXPECT_NE(e.find("the action stats are for layout 'g1_wujx', the checkpoint's layout is 'g1_wuji'"), std::string::npos)
      << e;
  s.layout = "";  // unnamed stats (compute_stats' default) are accepted under any layout
  EXPECT_NO_THROW(save_checkpoint(path, wide_reg, wide, checkpoint_info{"g1_wuji", s}));

  // On load, the metadata is checked the same way (a file written by hand or by another tool).
  auto md = checkpoint_metadata(wide.config(), checkpoint_info{"g1_wuji", std::nullopt});
  md["wbwam.tensor_crc32"] = tensor_checksums(wide_reg, io::dtype::f32);
  md["wbwam.layout"] = "h1";
  io::save_safetensors(path, wide_reg, md);
  e = test::error_of([&] { load_checkpoint(path, wide_reg2, wide2); });
  EXPECT_NE(e.find("unknown action layout 'h1'"), std::string::npos) << e;
  std::remove(path.c_str());
}
