// SPDX-License-Identifier: BSD-3-Clause
// `wbwam inspect PATH` on a checkpoint written by the library: the summary lists every tensor with
// its dtype and shape, the layout, the config and the verified checksums; a flipped bit, a truncated
// file, an unknown layout and a plain safetensors file are reported as such (exit 1, one line).
#include <gtest/gtest.h>
#include <unistd.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "../data/test_dir.hpp"
#include "tiny_mot.hpp"
#include "wbwam/data/episode_store.hpp"
#include "wbwam/model/checkpoint.hpp"

namespace {

using namespace wbwam;

struct run_result {
  int rc = -1;
  std::string out;
};

run_result run_cli(const std::string& args) {
  run_result r;
  const std::string cmd = std::string(WBWAM_CLI) + " " + args + " 2>&1";
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = ::pclose(p);
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string temp_path(const std::string& name) { return ::testing::TempDir() + "wbwam_cli_inspect_" + std::to_string(::getpid()) + "_" + name; }

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

bool contains(const std::string& s, const std::string& needle) { return s.find(needle) != std::string::npos; }

struct fixture {
  nn::parameter_registry<float> reg;
  model::mot<float> net{reg, test::tiny_mot_config(96)};
  std::string path = temp_path("ok.safetensors");
  fixture() {
    pcg32 g(5);
    net.init_default(g);
    normalization_stats s;
    s.mode = norm_mode::q01_q99;
    s.layout = "g1_wuji";
    s.dim = 3;
    s.q01 = normalization_stats::table::Constant(1, 3, -1.0);
    s.q99 = normalization_stats::table::Constant(1, 3, 1.0);
    model::save_checkpoint(path, reg, net, model::checkpoint_info{"g1_wuji", s});
  }
  ~fixture() { std::remove(path.c_str()); }
};

}  // namespace

TEST(CliInspect, SummarisesAValidCheckpoint) {
  const fixture f;
  const run_result r = run_cli("inspect " + f.path);
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "wbwam MoT checkpoint (wbwam-mot-1), valid")) << r.out;
  EXPECT_TRUE(contains(r.out, "tensors: " + std::to_string(f.reg.size()) + " (")) << r.out;
  for (const auto& p : f.reg) {
    std::string shape = "[";
    for (std::size_t i = 0; i < p.shape.size(); ++i) shape += (i ? ", " : "") + std::to_string(p.shape[i]);
    EXPECT_TRUE(contains(r.out, "    " + p.name + "  F32 " + shape + "]\n")) << p.name << "\n" << r.out;
  }
  EXPECT_TRUE(contains(r.out, "checksum: CRC-32 of all " + std::to_string(f.reg.size()) + " tensors verified")) << r.out;
  EXPECT_TRUE(contains(r.out, "layout: 'g1_wuji'")) << r.out;
  EXPECT_TRUE(contains(r.out, "\"action_channels\":96")) << r.out;
  EXPECT_TRUE(contains(r.out, "mode: q01/q99")) << r.out;
}

TEST(CliInspect, NamesTheFirstProblem) {
  const fixture f;
  const std::string good = read_bytes(f.path);
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(good[std::size_t(i)]);
  const auto file = io::safetensors_file::read(f.path);
  const auto& victim = file.tensors().back();
  const std::string bad_path = temp_path("bad.safetensors");

  std::string bad = good;
  bad[std::size_t(8 + n + victim.begin)] ^= 0x01;  // lowest mantissa bit
  std::ofstream(bad_path, std::ios::binary) << bad;
  run_result r = run_cli("inspect " + bad_path);
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_TRUE(contains(r.out, "inspect '" + bad_path + "': checkpoint: tensor '" + victim.name + "': CRC-32 mismatch"))
      << r.out;

  std::ofstream(bad_path, std::ios::binary | std::ios::trunc) << good.substr(0, good.size() - 3);
  r = run_cli("inspect " + bad_path);
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_TRUE(contains(r.out, "inspect '" + bad_path + "': safetensors:")) << r.out;

  // A plain safetensors file is valid but has no checksum.
  io::save_safetensors(bad_path, f.reg);
  r = run_cli("inspect " + bad_path);
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "safetensors file (not a wbwam checkpoint), valid")) << r.out;
  EXPECT_TRUE(contains(r.out, "checksum: none")) << r.out;

  // An unknown layout name.
  auto md = model::checkpoint_metadata(f.net.config(), model::checkpoint_info{"g1_wuji", std::nullopt});
  md["wbwam.tensor_crc32"] = model::tensor_checksums(f.reg, io::dtype::f32);
  md["wbwam.layout"] = "g1_wuji_v2";
  io::save_safetensors(bad_path, f.reg, md);
  r = run_cli("inspect " + bad_path);
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_TRUE(contains(r.out, "unknown action layout 'g1_wuji_v2'")) << r.out;
  std::remove(bad_path.c_str());
}

// An episode store folder: the summary counts episodes, rows and sources after every shard's CRC-32
// and every episode were checked; one flipped byte in a shard is reported naming the shard.
TEST(CliInspect, ValidatesAnEpisodeStore) {
  const std::string dir = temp_path("store");
  std::filesystem::remove_all(dir);
  std::vector<data::episode> eps{wbwam_test::tiny_episode("a", 3, 0), wbwam_test::tiny_episode("b", 5, 100, "hand", "wave")};
  data::write_episode_store(dir, eps);
  run_result r = run_cli("inspect " + dir);
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "episode store, valid")) << r.out;
  EXPECT_TRUE(contains(r.out, "episodes: 2 (8 rows, 0 with video)")) << r.out;
  EXPECT_TRUE(contains(r.out, "sources: hand (1) text_body (1)")) << r.out;
  const data::episode_store_reader reader(dir);
  const std::string shard = dir + "/" + reader.shards().at(0).file;
  std::string bytes = read_bytes(shard);
  bytes[bytes.size() - 1] = static_cast<char>(bytes[bytes.size() - 1] ^ 0x10);
  std::ofstream(shard, std::ios::binary | std::ios::trunc) << bytes;
  r = run_cli("inspect " + dir);
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_TRUE(contains(r.out, "CRC-32")) << r.out;
  EXPECT_TRUE(contains(r.out, reader.shards().at(0).file)) << r.out;
  std::filesystem::remove_all(dir);
}

#ifdef WBWAM_HAS_YAML
// A stage configuration: valid → the effective configuration (every key); an unknown key → named.
TEST(CliInspect, ValidatesAStageConfiguration) {
  const std::string good = temp_path("stage.yaml"), bad = temp_path("bad.yaml");
  std::ofstream(good) << "stage: posttrain\nsteps: 10\n";
  std::ofstream(bad) << "stage: posttrain\nsteps: 10\nlearning_rat: 1.0\n";
  run_result r = run_cli("inspect " + good);
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "stage configuration, valid")) << r.out;
  EXPECT_TRUE(contains(r.out, "steps: 10")) << r.out;
  r = run_cli("inspect " + bad);
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_TRUE(contains(r.out, "learning_rat")) << r.out;
  std::remove(good.c_str());
  std::remove(bad.c_str());
}
#endif
