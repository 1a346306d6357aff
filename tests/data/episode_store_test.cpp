// SPDX-License-Identifier: BSD-3-Clause
// The episode store (data/episode_store.hpp) and the importers (data/importers.hpp), on hand-made
// tiny episodes and the shipped clips.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <csignal>

#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_dir.hpp"
#include "wbwam/data/episode_store.hpp"
#include "wbwam/data/importers.hpp"
#include "wbwam/layout/g1_action.hpp"

namespace {

using namespace wbwam;
using namespace wbwam::data;
using wbwam_test::scratch_dir;
using wbwam_test::tiny_episode;

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void dump(const std::string& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << s;
}

template <class F>
void expect_error(F&& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "expected a wbwam::error containing '" << parts.front() << "'";
  } catch (const wbwam::error& e) {
    const std::string m = e.what();
    for (const auto& p : parts) EXPECT_NE(m.find(p), std::string::npos) << "message: " << m << "\nmissing: " << p;
  }
}

void expect_same(const episode& a, const episode& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.text, b.text);
  EXPECT_EQ(a.fps, b.fps);
  ASSERT_EQ(a.rows.rows(), b.rows.rows());
  EXPECT_TRUE((a.rows.array() == b.rows.array()).all());
  EXPECT_TRUE((a.mask.array() == b.mask.array()).all());
  EXPECT_EQ(a.video.frames, b.video.frames);
  EXPECT_EQ(a.video.height, b.video.height);
  EXPECT_EQ(a.video.width, b.video.width);
  EXPECT_EQ(a.video.pixels, b.video.pixels);
  EXPECT_EQ(a.video.row_stride, b.video.row_stride);
  EXPECT_EQ(a.video.camera, b.video.camera);
}

/// A camera pose per frame: positions f·(0.5, −0.25, 0.125) + (0, 0, 1.25), a yaw of f/4 rad
/// (w = cos(f/8), z = sin(f/8)).
void set_camera(video_frames& v) {
  v.camera.clear();
  for (index_t f = 0; f < v.frames; ++f) {
    const float h = static_cast<float>(f) / 8.0f;
    for (float c : {0.5f * float(f), -0.25f * float(f), 1.25f + 0.125f * float(f), std::cos(h), 0.0f, 0.0f, std::sin(h)})
      v.camera.push_back(c);
  }
}

std::vector<episode> four_episodes() {
  std::vector<episode> eps{tiny_episode("a", 3, 0), tiny_episode("b", 5, 100, "video_hand", "pick"),
                           tiny_episode("c", 2, 200), tiny_episode("d", 7, 300, "text_body", "wave")};
  auto& v = eps[1].video;  // [2, 3, 4, 3] uint8 frames with a known pattern
  v.frames = 2;
  v.height = 3;
  v.width = 4;
  for (std::size_t i = 0; i < 2 * 3 * 4 * 3; ++i) v.pixels.push_back(static_cast<std::uint8_t>((7 * i) % 256));
  set_camera(v);
  return eps;
}

TEST(Crc32, StandardCheckValue) {
  // The CRC-32 check value of "123456789" (IEEE 802.3 / zlib) is 0xCBF43926; blockwise = whole.
  const std::string s = "123456789";
  EXPECT_EQ(data::crc32(0, s.data(), s.size()), 0xCBF43926u);
  EXPECT_EQ(data::crc32(data::crc32(0, s.data(), 4), s.data() + 4, 5), 0xCBF43926u);
  EXPECT_EQ(data::crc32(0, nullptr, 0), 0u);
}

TEST(EpisodeStore, RoundTripAcrossShards) {
  scratch_dir dir;
  const auto eps = four_episodes();
  // a: 3·96·5 = 1440 bytes, b: 2400 + 72 video + 56 camera, c: 960, d: 3360. Shards close at >= 2000 bytes or
  // before an episode that would cross it: [a], [b], [c], [d].
  store_writer_options opt;
  opt.shard_bytes = 2000;
  write_episode_store(dir / "s", eps, opt);
  episode_store_reader r(dir / "s");
  ASSERT_EQ(r.size(), 4u);
  ASSERT_EQ(r.shards().size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) expect_same(r.read(i), eps[i]);
  // Bigger shards: a + b (3968 bytes; + c would cross 4400), then c + d (4320).
  opt.shard_bytes = 4400;
  write_episode_store(dir / "t", eps, opt);
  episode_store_reader r2(dir / "t");
  ASSERT_EQ(r2.shards().size(), 2u);
  EXPECT_EQ(r2.shards()[0].episodes, 2u);
  EXPECT_EQ(r2.episodes()[3].shard, 1u);
  EXPECT_EQ(r2.episodes()[3].slot, 1u);
  std::size_t k = 0;
  r2.for_each([&](const episode& e) { expect_same(e, eps[k++]); });
  EXPECT_EQ(k, 4u);
  const auto all = read_episode_store(dir / "t");
  ASSERT_EQ(all.size(), 4u);
  expect_same(all[1], eps[1]);
  // Random access in any order, crossing shards.
  expect_same(r2.read(3), eps[3]);
  expect_same(r2.read(0), eps[0]);
  EXPECT_NO_THROW(r2.verify_all());
  // No temporary file is left behind.
  for (const auto& f : std::filesystem::directory_iterator(dir.path / "t"))
    EXPECT_NE(f.path().extension(), ".tmp") << f.path();
}

TEST(EpisodeStore, ShardIsSafetensorsWithTheDocumentedHeader) {
  scratch_dir dir;
  const auto eps = four_episodes();
  write_episode_store(dir / "s", std::span<const episode>(eps.data(), 2));
  const std::string bytes = slurp(dir / "s/shard-00000.safetensors");
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[std::size_t(i)]);
  EXPECT_EQ((8 + n) % 8, 0u);
  const auto h = nlohmann::json::parse(bytes.substr(8, n));
  EXPECT_EQ(h["__metadata__"]["format"], "wbwam.episode_shard");
  EXPECT_EQ(nlohmann::json::parse(h["__metadata__"]["episodes"].get<std::string>()), nlohmann::json({"a", "b"}));
  EXPECT_EQ(h["e0.rows"]["dtype"], "F32");
  EXPECT_EQ(h["e0.rows"]["shape"], nlohmann::json({3, 96}));
  EXPECT_EQ(h["e1.mask"]["dtype"], "U8");
  EXPECT_EQ(h["e1.video"]["shape"], nlohmann::json({2, 3, 4, 3}));
  EXPECT_FALSE(h.contains("e0.video"));
  EXPECT_EQ(h["e1.camera"]["dtype"], "F32");
  EXPECT_EQ(h["e1.camera"]["shape"], nlohmann::json({2, 7}));
  EXPECT_EQ(h["e1.camera"]["data_offsets"][0], h["e1.video"]["data_offsets"][1]);  // right after the frames
  // e0.rows element [1, 2] = 1 + 2/128, read straight from the bytes.
  const std::uint64_t b = 8 + n + h["e0.rows"]["data_offsets"][0].get<std::uint64_t>();
  float v = 0;
  std::memcpy(&v, bytes.data() + b + 4 * (96 + 2), 4);
  EXPECT_EQ(v, 1.0f + 2.0f / 128.0f);
  // The index's checksum is the CRC-32 of the file.
  const auto idx = nlohmann::json::parse(slurp(dir / "s/index.json"));
  EXPECT_EQ(idx["shards"][0]["crc32"].get<std::uint32_t>(), data::crc32(0, bytes.data(), bytes.size()));
  EXPECT_EQ(idx["shards"][0]["bytes"].get<std::size_t>(), bytes.size());
}

TEST(EpisodeStore, WriterRejectsBadEpisodesAndExistingStores) {
  scratch_dir dir;
  {
    episode_store_writer w(dir / "s");
    auto e = tiny_episode("x", 4);
    e.rows(2, 5) = std::numeric_limits<float>::quiet_NaN();
    expect_error([&] { w.add(e); }, {"'x'", "field 'rows'", "[2, 5]"});
    e = tiny_episode("x", 4);
    e.mask(1, 3) = 2;
    expect_error([&] { w.add(e); }, {"field 'mask'", "[1, 3]", "0 or 1"});
    e = tiny_episode("x", 4);
    e.mask(0, 80) = 1;
    expect_error([&] { w.add(e); }, {"field 'mask'", "padding"});
    e = tiny_episode("x", 4);
    e.mask.resize(3, 96);
    expect_error([&] { w.add(e); }, {"field 'mask'", "expected shape [4, 96]"});
    e = tiny_episode("x", 4);
    e.fps = 0;
    expect_error([&] { w.add(e); }, {"field 'fps'"});
    e = tiny_episode("x", 4);
    e.video.frames = 1;
    e.video.height = 2;
    e.video.width = 2;
    e.video.pixels.resize(11);
    expect_error([&] { w.add(e); }, {"field 'video'", "expected 12 bytes"});
    w.add(tiny_episode("x", 4));
    expect_error([&] { w.add(tiny_episode("x", 3)); }, {"'x'", "already in the store"});
    w.finish();
    expect_error([&] { w.add(tiny_episode("y", 3)); }, {"after finish"});
  }
  expect_error([&] { episode_store_writer w2(dir / "s"); }, {"index.json", "already exists"});
  // The refused writer left the existing store intact.
  EXPECT_EQ(episode_store_reader(dir / "s").size(), 1u);
}

TEST(EpisodeStore, UnfinishedWriterLeavesNoIndex) {
  scratch_dir dir;
  {
    store_writer_options opt;
    opt.shard_bytes = 1000;
    episode_store_writer w(dir / "s", opt);
    w.add(tiny_episode("a", 3));  // 1440 bytes: its shard is written at once
    w.add(tiny_episode("b", 3));
    EXPECT_TRUE(std::filesystem::exists(dir / "s/shard-00000.safetensors"));
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "s/index.json"));
  expect_error([&] { episode_store_reader r(dir / "s"); }, {"no index", "did not finish"});
}

// A full disk, simulated with RLIMIT_FSIZE (writes past the limit fail with EFBIG; SIGXFSZ ignored):
// the error names the file, no temporary file is left, and a store written before is untouched.
TEST(EpisodeStore, FullDiskIsAnErrorAndLosesNothing) {
  scratch_dir dir;
  const auto eps = four_episodes();
  write_episode_store(dir / "old", eps);
  const std::string before = slurp(dir / "old/shard-00000.safetensors");
  rlimit saved{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = saved;
  small.rlim_cur = 2000;  // bytes: the first shard (>= 4 KiB here) cannot be written
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string message;
  try {
    write_episode_store(dir / "new", eps);
  } catch (const wbwam::error& e) {
    message = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_NE(message.find("shard-00000.safetensors.tmp"), std::string::npos) << message;
  EXPECT_NE(message.find("disk full"), std::string::npos) << message;
  for (const auto& f : std::filesystem::directory_iterator(dir.path / "new")) ADD_FAILURE() << "left " << f.path();
  EXPECT_EQ(slurp(dir / "old/shard-00000.safetensors"), before);
  EXPECT_EQ(read_episode_store(dir / "old").size(), 4u);
}

class CorruptStore : public ::testing::Test {
 protected:
  scratch_dir dir;
  std::string store, index, shard0, shard1;
  nlohmann::json orig;  // the index as written
  void SetUp() override {
    store = dir / "s";
    store_writer_options opt;
    opt.shard_bytes = 4000;
    write_episode_store(store, four_episodes(), opt);
    index = store + "/index.json";
    shard0 = store + "/shard-00000.safetensors";
    shard1 = store + "/shard-00001.safetensors";
    orig = idx();
  }
  nlohmann::json idx() const { return nlohmann::json::parse(slurp(index)); }
  void put_index(const nlohmann::json& j) const { dump(index, j.dump()); }
  /// Rewrites shard 0 and updates its size and checksum in the index (so only the content is wrong).
  void put_shard0(const std::string& bytes) const {
    dump(shard0, bytes);
    auto j = idx();
    j["shards"][0]["bytes"] = bytes.size();
    j["shards"][0]["crc32"] = data::crc32(0, bytes.data(), bytes.size());
    put_index(j);
  }
};

TEST_F(CorruptStore, IndexFieldsAreChecked) {
  auto j = orig;
  j["extra"] = 1;
  put_index(j);
  expect_error([&] { episode_store_reader r(store); }, {"index.json", "unknown field 'extra'"});
  j = orig;
  j["episodes"][2]["colour"] = "red";
  put_index(j);
  expect_error([&] { episode_store_reader r(store); }, {"episodes[2]", "unknown field 'colour'"});
  j["episodes"][2].erase("colour");
  j["episodes"][2].erase("fps");
  put_index(j);
  expect_error([&] { episode_store_reader r(store); }, {"episodes[2]", "missing field 'fps'"});
  j = orig;
  j["episodes"][2]["fps"] = -20;
  j["episodes"][2]["name"] = j["episodes"][2]["name"];
  put_index(j);
  expect_error([&] { episode_store_reader r(store); }, {"episodes[2]", "field 'fps'"});
  j["episodes"][2]["fps"] = 20;
  j["episodes"][2]["rows"][1] = j["episodes"][2]["rows"][1].get<std::uint64_t>() + 4;
  put_index(j);
  expect_error([&] { episode_store_reader r(store); }, {"episodes[2]", "field 'rows'", "bytes"});
  j = orig;
  j["episodes"][3]["name"] = "a";
  put_index(j);
  expect_error([&] { episode_store_reader r(store); }, {"'a' appears twice"});
  j = orig;
  j["episodes"][1]["slot"] = 0;
  put_index(j);
  expect_error([&] { episode_store_reader r(store); }, {"episodes[1]", "field 'slot'"});
  j = orig;
  j["shards"][0]["episodes"] = 3;
  put_index(j);
  expect_error([&] { episode_store_reader r(store); }, {"field 'shard'"});
  j = orig;
  j["version"] = 2;
  put_index(j);
  expect_error([&] { episode_store_reader r(store); }, {"field 'version'"});
  dump(index, "{\"format\": ");
  expect_error([&] { episode_store_reader r(store); }, {"index.json", "malformed JSON"});
}

TEST_F(CorruptStore, ShardSizeAndChecksumAreChecked) {
  {
    episode_store_reader r(store);
    std::string b = slurp(shard1);
    b[b.size() - 3] ^= 0x10;  // one flipped bit in episode c's mask bytes (shard 1 = [c])
    dump(shard1, b);
    EXPECT_NO_THROW(r.read(0));  // shard 0 is fine
    expect_error([&] { r.read(2); }, {"shard-00001.safetensors", "CRC-32"});
  }
  std::string b = slurp(shard0);
  dump(shard0, b.substr(0, b.size() - 1));
  episode_store_reader r(store);
  expect_error([&] { r.read(1); }, {"shard-00000.safetensors", "bytes, the index says"});
  std::filesystem::remove(shard0);
  expect_error([&] { r.read(0); }, {"cannot open shard", "shard-00000.safetensors"});
}

TEST_F(CorruptStore, ShardContentIsValidated) {
  const std::string bytes0 = slurp(shard0);
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes0[std::size_t(i)]);
  const auto h = nlohmann::json::parse(bytes0.substr(8, n));
  const std::uint64_t rows0 = 8 + n + h["e0.rows"]["data_offsets"][0].get<std::uint64_t>();
  const std::uint64_t mask1 = 8 + n + h["e1.mask"]["data_offsets"][0].get<std::uint64_t>();
  {  // a NaN in a's rows
    std::string b = bytes0;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(b.data() + rows0 + 4 * 7, &nan, 4);
    put_shard0(b);
    episode_store_reader r(store);
    expect_error([&] { r.read(0); }, {"shard-00000.safetensors", "'a' field 'rows'", "[0, 7]"});
  }
  {  // a mask entry of 3 in b
    std::string b = bytes0;
    b[mask1 + 96 + 1] = 3;
    put_shard0(b);
    episode_store_reader r(store);
    expect_error([&] { r.read(1); }, {"'b' field 'mask'", "[1, 1]", "0 or 1"});
  }
  {  // a header whose shape disagrees with the index
    auto h2 = h;
    h2["e0.rows"]["shape"] = {4, 72};
    std::string t = h2.dump();
    t.append(n > t.size() ? n - t.size() : 0, ' ');
    ASSERT_EQ(t.size(), n);
    put_shard0(bytes0.substr(0, 8) + t + bytes0.substr(8 + n));
    episode_store_reader r(store);
    expect_error([&] { r.read(0); }, {"tensor 'e0.rows' field 'shape'", "(the index)"});
  }
  {  // the slot names in the metadata disagree with the index
    auto h2 = h;
    h2["__metadata__"]["episodes"] = "[\"a\",\"z\"]";
    std::string t = h2.dump();
    t.append(n > t.size() ? n - t.size() : 0, ' ');
    ASSERT_EQ(t.size(), n);
    put_shard0(bytes0.substr(0, 8) + t + bytes0.substr(8 + n));
    episode_store_reader r(store);
    expect_error([&] { r.verify_all(); }, {"__metadata__ field 'episodes'", "disagrees"});
  }
  {  // an extra tensor no index entry lists (trailing bytes)
    auto h2 = h;
    const auto end = bytes0.size() - 8 - n;
    h2["e9.rows"] = {{"dtype", "U8"}, {"shape", {4}}, {"data_offsets", {end, end + 4}}};
    std::string t = h2.dump();
    t.append((8 - t.size() % 8) % 8, ' ');
    std::string b = std::string(8, '\0') + t + bytes0.substr(8 + n) + "abcd";
    for (int i = 0; i < 8; ++i) b[std::size_t(i)] = static_cast<char>((t.size() >> (8 * i)) & 0xff);
    put_shard0(b);
    auto j = idx();  // keep the index's byte ranges consistent with the longer header
    const auto shift = static_cast<std::int64_t>(t.size()) - static_cast<std::int64_t>(n);
    for (int e = 0; e < 2; ++e)
      for (const char* k : {"rows", "mask"})
        for (int q = 0; q < 2; ++q)
          j["episodes"][e][k][q] = j["episodes"][e][k][q].get<std::int64_t>() + shift;
    for (int q = 0; q < 2; ++q)
      for (const char* k : {"bytes", "camera"})
        j["episodes"][1]["video"][k][q] = j["episodes"][1]["video"][k][q].get<std::int64_t>() + shift;
    put_index(j);
    episode_store_reader r(store);
    expect_error([&] { r.read(0); }, {"shard-00000.safetensors", "unknown tensors"});
  }
}

TEST(Importers, ShippedG1Clips) {
  const std::string dir = std::string(WBWAM_DATA_DIR) + "/g1_motions";
  const auto eps = import_g1_clips(dir);
  const auto index = io::load_motion_index(dir + "/clips.csv");
  ASSERT_EQ(eps.size(), index.size());
  ASSERT_EQ(eps.size(), 27u);
  for (std::size_t c = 0; c < eps.size(); ++c) {
    const auto& e = eps[c];
    const auto& entry = index[c];
    EXPECT_EQ(e.text, entry.label);
    EXPECT_EQ(e.source, "text_body");
    EXPECT_EQ(e.fps, 20.0);
    const double duration = static_cast<double>(entry.frames - 1) / entry.fps;
    EXPECT_EQ(e.frames(), static_cast<index_t>(std::floor(duration * 20.0 + 1e-9)) + 1) << entry.file;
    // Mask: body + root (dims 0..31) valid everywhere, nothing else.
    EXPECT_EQ(int(e.mask.leftCols(32).minCoeff()), 1);
    EXPECT_EQ(int(e.mask.rightCols(64).maxCoeff()), 0);
  }
  // Row 0 is frame 0 of the clip: its body block maps back to the CSV's SDK joint angles, and the
  // root columns are the CSV's root columns (6-decimal files, float rows: 1e-6 tolerance).
  const auto clip = io::load_motion_clip(dir, index[0]);
  Eigen::Matrix<double, 29, 1> q;
  g1::body_sdk_from_action(eps[0].rows.row(0).cast<double>().transpose(), q);
  for (int k = 0; k < 29; ++k) EXPECT_NEAR(q(k), clip.joints(0, k), 2e-6);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(eps[0].rows(0, 29 + k), clip.root(0, k), 1e-6);
  // Row 1 is t = 0.05 s: halfway between native frames 1 and 2 at 30 Hz (u = 1.5).
  Eigen::Matrix<double, 29, 1> q1;
  g1::body_sdk_from_action(eps[0].rows.row(1).cast<double>().transpose(), q1);
  ASSERT_EQ(index[0].fps, 30.0);
  for (int k = 0; k < 29; ++k) EXPECT_NEAR(q1(k), 0.5 * (clip.joints(1, k) + clip.joints(2, k)), 2e-6);
  // The imported clips survive the store unchanged.
  scratch_dir tmp;
  write_episode_store(tmp / "g1", eps);
  const auto back = read_episode_store(tmp / "g1");
  ASSERT_EQ(back.size(), eps.size());
  for (std::size_t c = 0; c < eps.size(); ++c) expect_same(back[c], eps[c]);
}

TEST(Importers, ShippedWujiHand) {
  const auto h = load_hand_csv(std::string(WBWAM_DATA_DIR) + "/g1_motions/hands/wuji_wave.csv");
  ASSERT_EQ(h.joints.rows(), 150);
  EXPECT_NEAR(h.fps, 50.0, 1e-6);
  EXPECT_EQ(h.joints(0, 2), 0.4);    // finger1_joint3 at t = 0 (first data line of the file)
  EXPECT_EQ(h.joints(1, 2), 0.41675);
  const auto e = hand_episode(h);
  // 149 steps of 0.02 s = 2.98 s -> rows at 0, 0.05, ..., 2.95 s.
  ASSERT_EQ(e.frames(), 60);
  const index_t r = 72 - 20;  // right hand block
  for (index_t j = 0; j < 20; ++j) {
    EXPECT_FLOAT_EQ(e.rows(0, r + j), float(h.joints(0, j)));
    EXPECT_FLOAT_EQ(e.rows(1, r + j), float(0.5 * (h.joints(2, j) + h.joints(3, j))));  // t = 0.05: frame 2.5
    EXPECT_FLOAT_EQ(e.rows(59, r + j), float(0.5 * (h.joints(147, j) + h.joints(148, j))));
  }
  EXPECT_EQ(int(e.mask.block(0, r, 60, 20).minCoeff()), 1);
  EXPECT_EQ(int(e.mask.leftCols(r).maxCoeff()), 0);
  EXPECT_EQ(int(e.mask.rightCols(24).maxCoeff()), 0);
  EXPECT_EQ(e.rows.leftCols(r).cwiseAbs().maxCoeff(), 0.0f);
  hand_import_options left;
  left.side = hand_side::left;
  const auto el = hand_episode(h, left);
  EXPECT_EQ(el.rows(5, 32 + 3), e.rows(5, r + 3));
  EXPECT_EQ(int(el.mask(5, r + 3)), 0);
}

TEST(Importers, HandCsvErrors) {
  std::string header = "t";
  const auto cols = hand_csv_columns();
  for (std::size_t k = 1; k < cols.size(); ++k) header += "," + cols[k];
  auto row = [](double t, const std::string& x = "0.1") {
    std::string s = std::to_string(t);
    for (int k = 0; k < 20; ++k) s += "," + x;
    return s;
  };
  const std::string good = header + "\n" + row(0) + "\n" + row(0.02) + "\n" + row(0.04) + "\n";
  EXPECT_EQ(parse_hand_csv(good, "h").joints.rows(), 3);
  expect_error([&] { parse_hand_csv("t,finger1_joint2" + good.substr(good.find('\n')), "h"); }, {"'h'", "line 1"});
  expect_error([&] { parse_hand_csv(header + "\n" + row(0) + "\n" + row(0.02, "x") + "\n", "h"); },
               {"line 3 column 2", "finger1_joint1", "'x'"});
  expect_error([&] { parse_hand_csv(header + "\n" + row(0) + "\n" + row(0.02) + "\n" + row(0.05) + "\n", "h"); },
               {"column 1 (t)", "step"});
  expect_error([&] { parse_hand_csv(header + "\n" + row(0) + "\n" + row(0.02) + ",1\n", "h"); },
               {"line 3", "expected 21 columns, got 22"});
  expect_error([&] { parse_hand_csv(header + "\n" + row(0) + "\n", "h"); }, {"at least 2 frames"});
}

}  // namespace

namespace {

/// An episode of 9 rows with 3 frames at one per 4 rows (rows 0, 4, 8), 2 × 2 pixels, a camera pose each.
episode strided_video_episode(const std::string& name) {
  auto e = tiny_episode(name, 9, 0, "video_body_hand", "touch the red ball with the left hand");
  e.video.frames = 3;
  e.video.height = 2;
  e.video.width = 2;
  e.video.row_stride = 4;
  for (std::size_t i = 0; i < 3 * 2 * 2 * 3; ++i) e.video.pixels.push_back(static_cast<std::uint8_t>(11 * i + 5));
  set_camera(e.video);
  return e;
}

}  // namespace

TEST(EpisodeStoreVideo, StridedFramesAndCameraPosesRoundTrip) {
  scratch_dir dir;
  const std::vector<episode> eps{strided_video_episode("v"), tiny_episode("n", 4)};
  write_episode_store(dir / "s", eps);
  const auto idx = nlohmann::json::parse(slurp(dir / "s/index.json"));
  EXPECT_EQ(idx["episodes"][0]["video"]["row_stride"], 4);
  const auto cam = idx["episodes"][0]["video"]["camera"];
  EXPECT_EQ(cam[1].get<std::uint64_t>() - cam[0].get<std::uint64_t>(), 3u * 7u * 4u);
  EXPECT_TRUE(idx["episodes"][1]["video"].is_null());
  // The camera floats straight from the shard bytes: frame 2's z = 1.25 + 0.25 = 1.5.
  const std::string bytes = slurp(dir / "s/shard-00000.safetensors");
  float z = 0;
  std::memcpy(&z, bytes.data() + cam[0].get<std::uint64_t>() + 4 * (2 * 7 + 2), 4);
  EXPECT_EQ(z, 1.5f);
  const auto back = read_episode_store(dir / "s");
  ASSERT_EQ(back.size(), 2u);
  expect_same(back[0], eps[0]);
  expect_same(back[1], eps[1]);
}

TEST(EpisodeStoreVideo, FramesWithoutCameraPoseOrPastTheRowsAreRefused) {
  scratch_dir dir;
  episode_store_writer w(dir / "s");
  auto e = strided_video_episode("v");
  e.video.camera.clear();
  expect_error([&] { w.add(e); }, {"'v'", "field 'video.camera'", "needs the camera pose"});
  e = strided_video_episode("v");
  e.video.camera.pop_back();
  expect_error([&] { w.add(e); }, {"'v'", "field 'video.camera'", "expected 21 floats"});
  e = strided_video_episode("v");
  e.video.camera[3] = 2.0f;  // frame 0's quaternion (2, 0, 0, 0)
  expect_error([&] { w.add(e); }, {"'v'", "field 'video.camera'", "frame 0", "unit quaternion"});
  e = strided_video_episode("v");
  e.video.camera[8] = std::numeric_limits<float>::infinity();
  expect_error([&] { w.add(e); }, {"'v'", "field 'video.camera'", "[1, 1]"});
  e = strided_video_episode("v");
  e.video.row_stride = 3;
  expect_error([&] { w.add(e); }, {"'v'", "field 'video.row_stride'", "got 3"});
  e = strided_video_episode("v");
  e.rows.conservativeResize(8, row_dim);  // frame 2 at row 8 is past the last row 7
  e.mask.conservativeResize(8, row_dim);
  expect_error([&] { w.add(e); }, {"'v'", "field 'video'", "reach row 8", "8 rows"});
}

TEST(EpisodeStoreVideo, IndexWithoutCameraOrWithBadStrideIsRefused) {
  scratch_dir dir;
  write_episode_store(dir / "s", std::vector<episode>{strided_video_episode("v")});
  const auto orig = nlohmann::json::parse(slurp(dir / "s/index.json"));
  auto j = orig;
  j["episodes"][0]["video"].erase("camera");
  dump(dir / "s/index.json", j.dump());
  expect_error([&] { episode_store_reader r(dir / "s"); }, {"episodes[0] ('v')", "field 'video.camera'"});
  j = orig;
  j["episodes"][0]["video"]["row_stride"] = 5;
  dump(dir / "s/index.json", j.dump());
  expect_error([&] { episode_store_reader r(dir / "s"); }, {"('v')", "field 'video.row_stride'", "got 5"});
  j = orig;
  j["episodes"][0]["video"]["camera"][1] = j["episodes"][0]["video"]["camera"][1].get<std::uint64_t>() - 4;
  dump(dir / "s/index.json", j.dump());
  expect_error([&] { episode_store_reader r(dir / "s"); }, {"('v')", "field 'video.camera'", "expected 84 bytes"});
  j = orig;
  j["episodes"][0]["video"]["colour"] = 1;
  dump(dir / "s/index.json", j.dump());
  expect_error([&] { episode_store_reader r(dir / "s"); }, {"('v')", "unknown field 'colour'"});
  // An index of the first version-1 stores (no row_stride) still means one frame per row.
  j = orig;
  j["episodes"][0]["video"].erase("row_stride");
  dump(dir / "s/index.json", j.dump());
  episode_store_reader r(dir / "s");
  EXPECT_EQ(r.episodes()[0].video_row_stride, 1);
}
