// SPDX-License-Identifier: BSD-3-Clause
// The episode store: shard and index writing, reading and validation.
#pragma once

#include <algorithm>
#include <bit>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "wbwam/io/crc32.hpp"
#include "wbwam/data/episode_store.hpp"

namespace wbwam::data {

static_assert(std::endian::native == std::endian::little, "the episode store assumes a little-endian host");

namespace detail {

inline constexpr const char* store_format = "wbwam.episode_store";
inline constexpr const char* shard_format = "wbwam.episode_shard";
inline constexpr const char* store_layout = "g1_wuji";
inline constexpr const char* index_file = "index.json";

inline std::string shard_file_name(std::size_t s) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "shard-%05zu.safetensors", s);
  return buf;
}

/// "e<j>": the tensor-name prefix of slot j (built without `"literal" + std::string&&`, which trips
/// g++ 12's -Wrestrict false positive).
inline std::string slot_key(std::size_t j) { return ::wbwam::detail::concat("e", j); }

inline std::string join(const std::string& dir, const std::string& file) {
  return (std::filesystem::path(dir) / file).string();
}

inline std::uint64_t episode_bytes(const episode& e) {
  const auto n = static_cast<std::uint64_t>(e.frames());
  return n * row_dim * 4 + n * row_dim + e.video.bytes() + (e.video.empty() ? 0 : e.video.camera_bytes());
}

/// A file written through `path + ".tmp"` and renamed into place; `body(out, crc)` writes the bytes.
/// On any failure the temporary file is removed and a wbwam::error names `path`.
template <class Body>
void write_atomically(const std::string& path, Body&& body) {
  const std::string tmp = path + ".tmp";
  try {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    WBWAM_CHECK(out.good(), "episode store: cannot open '", tmp, "' for writing");
    body(out);
    out.flush();
    WBWAM_CHECK(out.good(), "episode store: failed to write '", tmp, "' (disk full?)");
    out.close();
    WBWAM_CHECK(!out.fail(), "episode store: failed to close '", tmp, "' (disk full?)");
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    WBWAM_CHECK(!ec, "episode store: cannot rename '", tmp, "' to '", path, "': ", ec.message());
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  }
}

/// Writes n bytes and folds them into the running CRC.
inline void put(std::ofstream& out, std::uint32_t& crc, const void* p, std::size_t n) {
  out.write(static_cast<const char*>(p), static_cast<std::streamsize>(n));
  crc = io::crc32_update(crc, p, n);
}

inline const nlohmann::json& field(const nlohmann::json& obj, const char* key, const std::string& where) {
  const auto it = obj.find(key);
  WBWAM_CHECK(it != obj.end(), where, ": missing field '", key, "'");
  return *it;
}

/// Every key of `obj` must be in `allowed` and every allowed key present.
inline void check_keys(const nlohmann::json& obj, std::initializer_list<const char*> allowed, const std::string& where) {
  WBWAM_CHECK(obj.is_object(), where, ": expected a JSON object, got ", obj.type_name());
  for (const auto& [k, v] : obj.items()) {
    (void)v;
    bool known = false;
    for (const char* a : allowed) known = known || k == a;
    std::string list;
    for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
    WBWAM_CHECK(known, where, ": unknown field '", k, "' (expected ", list, ")");
  }
  for (const char* a : allowed) (void)field(obj, a, where);
}

inline std::uint64_t json_u64(const nlohmann::json& j, const std::string& where) {
  WBWAM_CHECK(j.is_number_unsigned() || (j.is_number_integer() && j.get<std::int64_t>() >= 0), where,
              ": expected a non-negative integer, got ", j.dump());
  return j.get<std::uint64_t>();
}

inline std::string json_string(const nlohmann::json& j, const std::string& where, bool non_empty = true) {
  WBWAM_CHECK(j.is_string(), where, ": expected a string, got ", j.dump());
  auto s = j.get<std::string>();
  WBWAM_CHECK(!non_empty || !s.empty(), where, ": expected a non-empty string");
  return s;
}

inline void json_range(const nlohmann::json& j, const std::string& where, std::uint64_t& b, std::uint64_t& e) {
  WBWAM_CHECK(j.is_array() && j.size() == 2, where, ": expected [begin, end], got ", j.dump());
  b = json_u64(j[0], where + "[0]");
  e = json_u64(j[1], where + "[1]");
  WBWAM_CHECK(b <= e, where, ": expected begin <= end, got ", j.dump());
}

inline nlohmann::json parse_json(const std::string& text, const std::string& file) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& ex) {
    ::wbwam::detail::raise(::wbwam::detail::concat("episode store: '", file, "': malformed JSON: ", ex.what()));
  }
}

inline std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  WBWAM_CHECK(in.good(), "episode store: cannot open '", path, "' for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  WBWAM_CHECK(!in.bad(), "episode store: failed to read '", path, "'");
  return ss.str();
}

inline void read_exact(std::ifstream& in, std::uint64_t offset, void* dst, std::uint64_t n, const std::string& file,
                       const std::string& what) {
  in.clear();
  in.seekg(static_cast<std::streamoff>(offset));
  in.read(static_cast<char*>(dst), static_cast<std::streamsize>(n));
  WBWAM_CHECK(in.good() || (n == 0 && !in.bad()), "episode store: '", file, "': truncated: cannot read ", n,
              " bytes of ", what, " at offset ", offset);
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------------
// Writer
// ---------------------------------------------------------------------------------------------------

inline episode_store_writer::episode_store_writer(std::string dir, store_writer_options options)
    : dir_(std::move(dir)), options_(options) {
  WBWAM_CHECK(options_.shard_bytes > 0, "episode store writer: shard_bytes: expected > 0, got 0");
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  WBWAM_CHECK(!ec, "episode store writer: cannot create the folder '", dir_, "': ", ec.message());
  const auto idx = detail::join(dir_, detail::index_file);
  WBWAM_CHECK(!std::filesystem::exists(idx), "episode store writer: '", idx,
              "' already exists; refusing to overwrite a store (write into a new folder)");
}

inline episode_store_writer::~episode_store_writer() = default;

inline void episode_store_writer::add(const episode& e) {
  WBWAM_CHECK(!finished_, "episode store writer '", dir_, "': add after finish");
  validate(e, "episode store writer '" + dir_ + "'");
  const auto it = std::lower_bound(names_.begin(), names_.end(), e.name);
  WBWAM_CHECK(it == names_.end() || *it != e.name, "episode store writer '", dir_, "': episode name '", e.name,
              "' is already in the store (names must be unique)");
  names_.insert(it, e.name);
  const std::uint64_t b = detail::episode_bytes(e);
  if (!pending_.empty() && pending_bytes_ + b > options_.shard_bytes) flush_shard();
  pending_.push_back(e);
  pending_bytes_ += b;
  if (pending_bytes_ >= options_.shard_bytes) flush_shard();
}

inline void episode_store_writer::flush_shard() {
  if (pending_.empty()) return;
  const std::size_t s = shards_.size();
  const std::string file = detail::shard_file_name(s);
  const std::string path = detail::join(dir_, file);
  // Header: slot tensors in data order.
  nlohmann::ordered_json names = nlohmann::ordered_json::array();
  for (const auto& e : pending_) names.push_back(e.name);
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  header["__metadata__"] = {{"format", detail::shard_format}, {"version", "1"}, {"episodes", names.dump()}};
  std::vector<stored_episode> entries;
  std::uint64_t off = 0;
  for (std::size_t j = 0; j < pending_.size(); ++j) {
    const auto& e = pending_[j];
    const auto n = static_cast<std::uint64_t>(e.frames());
    const std::string key = detail::slot_key(j);
    stored_episode se;
    se.name = e.name;
    se.source = e.source;
    se.text = e.text;
    se.fps = e.fps;
    se.frames = e.frames();
    se.shard = s;
    se.slot = j;
    header[key + ".rows"] = {{"dtype", "F32"}, {"shape", {n, row_dim}}, {"data_offsets", {off, off + n * row_dim * 4}}};
    se.rows_begin = off;
    off += n * row_dim * 4;
    se.rows_end = off;
    header[key + ".mask"] = {{"dtype", "U8"}, {"shape", {n, row_dim}}, {"data_offsets", {off, off + n * row_dim}}};
    se.mask_begin = off;
    off += n * row_dim;
    se.mask_end = off;
    if (!e.video.empty()) {
      const auto& v = e.video;
      header[key + ".video"] = {{"dtype", "U8"},
                                {"shape", {v.frames, v.height, v.width, 3}},
                                {"data_offsets", {off, off + v.bytes()}}};
      se.video_frames = v.frames;
      se.video_height = v.height;
      se.video_width = v.width;
      se.video_begin = off;
      off += v.bytes();
      se.video_end = off;
      se.video_row_stride = v.row_stride;
      header[key + ".camera"] = {{"dtype", "F32"},
                                 {"shape", {v.frames, camera_pose_dim}},
                                 {"data_offsets", {off, off + v.camera_bytes()}}};
      se.camera_begin = off;
      off += v.camera_bytes();
      se.camera_end = off;
    }
    entries.push_back(std::move(se));
  }
  std::string text = header.dump();
  text.append((8 - (text.size() % 8)) % 8, ' ');
  const std::uint64_t data_begin = 8 + text.size();
  for (auto& se : entries) {
    se.rows_begin += data_begin;
    se.rows_end += data_begin;
    se.mask_begin += data_begin;
    se.mask_end += data_begin;
    if (se.has_video()) {
      se.video_begin += data_begin;
      se.video_end += data_begin;
      se.camera_begin += data_begin;
      se.camera_end += data_begin;
    }
  }
  std::uint32_t crc = 0;
  detail::write_atomically(path, [&](std::ofstream& out) {
    unsigned char len[8];
    for (int i = 0; i < 8; ++i) len[i] = static_cast<unsigned char>((std::uint64_t(text.size()) >> (8 * i)) & 0xffu);
    detail::put(out, crc, len, 8);
    detail::put(out, crc, text.data(), text.size());
    for (const auto& e : pending_) {
      detail::put(out, crc, e.rows.data(), static_cast<std::size_t>(e.rows.size()) * 4);
      detail::put(out, crc, e.mask.data(), static_cast<std::size_t>(e.mask.size()));
      if (!e.video.empty()) {
        detail::put(out, crc, e.video.pixels.data(), e.video.pixels.size());
        detail::put(out, crc, e.video.camera.data(), e.video.camera_bytes());
      }
    }
  });
  shards_.push_back({file, data_begin + off, crc, pending_.size()});
  for (auto& se : entries) index_.push_back(std::move(se));
  pending_.clear();
  pending_bytes_ = 0;
}

inline void episode_store_writer::finish() {
  WBWAM_CHECK(!finished_, "episode store writer '", dir_, "': finish called twice");
  flush_shard();
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  j["format"] = detail::store_format;
  j["version"] = 1;
  j["layout"] = detail::store_layout;
  j["row_dim"] = row_dim;
  j["shards"] = nlohmann::ordered_json::array();
  for (const auto& s : shards_)
    j["shards"].push_back({{"file", s.file}, {"bytes", s.bytes}, {"crc32", s.crc32}, {"episodes", s.episodes}});
  j["episodes"] = nlohmann::ordered_json::array();
  for (const auto& e : index_) {
    nlohmann::ordered_json v = nullptr;
    if (e.has_video())
      v = {{"shape", {e.video_frames, e.video_height, e.video_width}},
           {"bytes", {e.video_begin, e.video_end}},
           {"row_stride", e.video_row_stride},
           {"camera", {e.camera_begin, e.camera_end}}};
    j["episodes"].push_back({{"name", e.name},
                             {"source", e.source},
                             {"text", e.text},
                             {"fps", e.fps},
                             {"frames", e.frames},
                             {"shard", e.shard},
                             {"slot", e.slot},
                             {"rows", {e.rows_begin, e.rows_end}},
                             {"mask", {e.mask_begin, e.mask_end}},
                             {"video", v}});
  }
  const std::string text = j.dump(1);
  std::uint32_t crc = 0;
  detail::write_atomically(detail::join(dir_, detail::index_file),
                           [&](std::ofstream& out) { detail::put(out, crc, text.data(), text.size()); });
  finished_ = true;
}

// ---------------------------------------------------------------------------------------------------
// Reader
// ---------------------------------------------------------------------------------------------------

inline episode_store_reader::episode_store_reader(std::string dir) : dir_(std::move(dir)) {
  using detail::field;
  const std::string path = detail::join(dir_, detail::index_file);
  WBWAM_CHECK(std::filesystem::exists(path), "episode store: no index '", path,
              "' (not a store, or its writer did not finish)");
  const auto j = detail::parse_json(detail::read_text_file(path), path);
  const std::string w = "episode store index '" + path + "'";
  detail::check_keys(j, {"format", "version", "layout", "row_dim", "shards", "episodes"}, w);
  WBWAM_CHECK(j["format"] == detail::store_format, w, ": field 'format': expected \"", detail::store_format, "\", got ",
              j["format"].dump());
  WBWAM_CHECK(j["version"] == 1, w, ": field 'version': expected 1, got ", j["version"].dump());
  WBWAM_CHECK(j["layout"] == detail::store_layout, w, ": field 'layout': expected \"", detail::store_layout,
              "\", got ", j["layout"].dump());
  WBWAM_CHECK(j["row_dim"] == row_dim, w, ": field 'row_dim': expected ", row_dim, ", got ", j["row_dim"].dump());
  const auto& js = j["shards"];
  WBWAM_CHECK(js.is_array(), w, ": field 'shards': expected an array, got ", js.type_name());
  for (std::size_t s = 0; s < js.size(); ++s) {
    const std::string ws = ::wbwam::detail::concat(w, " shards[", s, "]");
    detail::check_keys(js[s], {"file", "bytes", "crc32", "episodes"}, ws);
    stored_shard sh;
    sh.file = detail::json_string(js[s]["file"], ws + " field 'file'");
    WBWAM_CHECK(sh.file.find('/') == std::string::npos && sh.file.find('\\') == std::string::npos && sh.file != ".." &&
                    sh.file != ".",
                ws, " field 'file': expected a file name inside the store folder, got '", sh.file, "'");
    sh.bytes = detail::json_u64(js[s]["bytes"], ws + " field 'bytes'");
    const std::uint64_t crc = detail::json_u64(js[s]["crc32"], ws + " field 'crc32'");
    WBWAM_CHECK(crc <= 0xffffffffu, ws, " field 'crc32': expected a 32-bit value, got ", crc);
    sh.crc32 = static_cast<std::uint32_t>(crc);
    sh.episodes = static_cast<std::size_t>(detail::json_u64(js[s]["episodes"], ws + " field 'episodes'"));
    WBWAM_CHECK(sh.episodes > 0, ws, " field 'episodes': expected >= 1, got 0");
    shards_.push_back(std::move(sh));
  }
  const auto& je = j["episodes"];
  WBWAM_CHECK(je.is_array(), w, ": field 'episodes': expected an array, got ", je.type_name());
  std::set<std::string> names;
  std::size_t shard = 0, slot = 0;
  first_.assign(shards_.size(), 0);
  for (std::size_t i = 0; i < je.size(); ++i) {
    const std::string we = ::wbwam::detail::concat(w, " episodes[", i, "]");
    const auto& x = je[i];
    detail::check_keys(x, {"name", "source", "text", "fps", "frames", "shard", "slot", "rows", "mask", "video"}, we);
    stored_episode e;
    e.name = detail::json_string(x["name"], we + " field 'name'");
    e.source = detail::json_string(x["source"], we + " field 'source'");
    e.text = detail::json_string(x["text"], we + " field 'text'");
    WBWAM_CHECK(x["fps"].is_number(), we, " field 'fps': expected a number, got ", x["fps"].dump());
    e.fps = x["fps"].get<double>();
    WBWAM_CHECK(std::isfinite(e.fps) && e.fps > 0, we, " field 'fps': expected a finite rate > 0, got ", e.fps);
    const std::uint64_t frames = detail::json_u64(x["frames"], we + " field 'frames'");
    WBWAM_CHECK(frames >= 2 && frames < (1ull << 40), we, " field 'frames': expected 2 <= frames < 2^40, got ", frames);
    e.frames = static_cast<index_t>(frames);
    e.shard = static_cast<std::size_t>(detail::json_u64(x["shard"], we + " field 'shard'"));
    e.slot = static_cast<std::size_t>(detail::json_u64(x["slot"], we + " field 'slot'"));
    WBWAM_CHECK(names.insert(e.name).second, we, " field 'name': '", e.name, "' appears twice in the index");
    // Store order: shard by shard, slots 0, 1, ... within each.
    if (i > 0 && e.shard != shard) {
      WBWAM_CHECK(e.shard == shard + 1 && slot == shards_[shard].episodes, we, " field 'shard': expected ",
                  slot == shards_[shard].episodes ? shard + 1 : shard, " (store order), got ", e.shard);
      shard = e.shard;
      slot = 0;
    }
    WBWAM_CHECK(e.shard < shards_.size(), we, " field 'shard': ", e.shard, " is not a shard of the index (",
                shards_.size(), " shards)");
    if (i == 0) WBWAM_CHECK(e.shard == 0, we, " field 'shard': expected 0 (store order), got ", e.shard);
    WBWAM_CHECK(e.slot == slot, we, " field 'slot': expected ", slot, " (store order), got ", e.slot);
    WBWAM_CHECK(slot < shards_[shard].episodes, we, " field 'slot': shard ", shard, " holds only ",
                shards_[shard].episodes, " episodes");
    if (slot == 0) first_[shard] = i;
    ++slot;
    const auto n = static_cast<std::uint64_t>(e.frames);
    detail::json_range(x["rows"], we + " field 'rows'", e.rows_begin, e.rows_end);
    WBWAM_CHECK(e.rows_end - e.rows_begin == n * row_dim * 4, we, " field 'rows': expected ", n * row_dim * 4,
                " bytes (F32 [", n, ", ", row_dim, "]), got ", e.rows_end - e.rows_begin);
    detail::json_range(x["mask"], we + " field 'mask'", e.mask_begin, e.mask_end);
    WBWAM_CHECK(e.mask_end - e.mask_begin == n * row_dim, we, " field 'mask': expected ", n * row_dim, " bytes (U8 [",
                n, ", ", row_dim, "]), got ", e.mask_end - e.mask_begin);
    const auto& v = x["video"];
    if (!v.is_null()) {
      // "row_stride" and "camera" were added after version 1's first stores: an index without
      // "row_stride" means one frame per row; one without "camera" is refused (frames need poses).
      for (const auto& [k, val] : v.items()) {
        (void)val;
        WBWAM_CHECK(k == "shape" || k == "bytes" || k == "row_stride" || k == "camera", we, " ('", e.name,
                    "') field 'video': unknown field '", k, "' (expected shape, bytes, row_stride, camera)");
      }
      (void)detail::field(v, "shape", we + " field 'video'");
      (void)detail::field(v, "bytes", we + " field 'video'");
      WBWAM_CHECK(v.contains("camera"), we, " ('", e.name,
                  "') field 'video.camera': an episode with video frames needs a camera pose per frame; the index "
                  "has none");
      const auto& sh = v["shape"];
      WBWAM_CHECK(sh.is_array() && sh.size() == 3, we, " field 'video.shape': expected [frames, height, width], got ",
                  sh.dump());
      e.video_frames = static_cast<index_t>(detail::json_u64(sh[0], we + " field 'video.shape[0]'"));
      e.video_height = static_cast<index_t>(detail::json_u64(sh[1], we + " field 'video.shape[1]'"));
      e.video_width = static_cast<index_t>(detail::json_u64(sh[2], we + " field 'video.shape[2]'"));
      WBWAM_CHECK(e.video_frames > 0 && e.video_height > 0 && e.video_width > 0 && e.video_height < (1 << 16) &&
                      e.video_width < (1 << 16) && e.video_frames < (1 << 24),
                  we, " field 'video.shape': expected positive sizes (height, width < 65536), got ", sh.dump());
      detail::json_range(v["bytes"], we + " field 'video.bytes'", e.video_begin, e.video_end);
      const auto vb = static_cast<std::uint64_t>(e.video_frames * e.video_height * e.video_width * 3);
      WBWAM_CHECK(e.video_end - e.video_begin == vb, we, " field 'video.bytes': expected ", vb, " bytes, got ",
                  e.video_end - e.video_begin);
      if (v.contains("row_stride")) {
        const std::uint64_t rs = detail::json_u64(v["row_stride"], we + " field 'video.row_stride'");
        WBWAM_CHECK(rs == 1 || rs == 2 || rs == 4, we, " ('", e.name,
                    "') field 'video.row_stride': expected 1, 2 or 4, got ", rs);
        e.video_row_stride = static_cast<index_t>(rs);
      }
      detail::json_range(v["camera"], we + " field 'video.camera'", e.camera_begin, e.camera_end);
      const auto cb = static_cast<std::uint64_t>(e.video_frames * camera_pose_dim) * 4;
      WBWAM_CHECK(e.camera_end - e.camera_begin == cb, we, " ('", e.name, "') field 'video.camera': expected ", cb,
                  " bytes (F32 [", e.video_frames, ", ", camera_pose_dim, "]), got ", e.camera_end - e.camera_begin);
    }
    const std::uint64_t file_bytes = shards_[e.shard].bytes;
    WBWAM_CHECK(e.rows_end <= file_bytes && e.mask_end <= file_bytes && e.video_end <= file_bytes &&
                    e.camera_end <= file_bytes,
                we,
                ": byte ranges end past the shard's ", file_bytes, " bytes");
    episodes_.push_back(std::move(e));
  }
  WBWAM_CHECK(!episodes_.empty() || shards_.empty(), w, ": ", shards_.size(), " shards but no episodes");
  if (!episodes_.empty())
    WBWAM_CHECK(shard + 1 == shards_.size() && slot == shards_[shard].episodes, w, ": the episodes list ends in shard ",
                shard, " slot ", slot, " but the index has ", shards_.size(), " shards, the last with ",
                shards_.back().episodes, " episodes");
  verified_.assign(shards_.size(), 0);
}

inline void episode_store_reader::open_shard(std::size_t s) {
  if (open_ == s) return;
  const stored_shard& sh = shards_[s];
  const std::string path = detail::join(dir_, sh.file);
  in_.close();
  in_.clear();
  open_ = static_cast<std::size_t>(-1);
  in_.open(path, std::ios::binary);
  WBWAM_CHECK(in_.good(), "episode store: cannot open shard '", path, "' (listed in the index)");
  if (!verified_[s]) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    WBWAM_CHECK(!ec, "episode store: cannot stat shard '", path, "': ", ec.message());
    WBWAM_CHECK(size == sh.bytes, "episode store: shard '", path, "' has ", size, " bytes, the index says ", sh.bytes);
    WBWAM_CHECK(size >= 8, "episode store: shard '", path, "': truncated: ", size, " bytes (expected at least 8)");
    // Checksum, streamed.
    std::vector<char> block(64 << 10);
    std::uint32_t crc = 0;
    std::uint64_t left = size;
    in_.seekg(0);
    while (left > 0) {
      const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(left, block.size()));
      in_.read(block.data(), static_cast<std::streamsize>(n));
      WBWAM_CHECK(in_.good(), "episode store: failed to read shard '", path, "'");
      crc = io::crc32_update(crc, block.data(), n);
      left -= n;
    }
    char want[16], got[16];
    std::snprintf(want, sizeof want, "%08" PRIx32, sh.crc32);
    std::snprintf(got, sizeof got, "%08" PRIx32, crc);
    WBWAM_CHECK(crc == sh.crc32, "episode store: shard '", path, "': CRC-32 ", got, " does not match the index's ", want,
                " (corrupted or replaced file)");
    // Header: exactly the slots the index lists.
    unsigned char len[8];
    detail::read_exact(in_, 0, len, 8, path, "the header length");
    std::uint64_t n = 0;
    for (int i = 7; i >= 0; --i) n = (n << 8) | len[i];
    WBWAM_CHECK(n <= size - 8 && n <= (100ull << 20), "episode store: shard '", path, "': header length ", n,
                " exceeds the file (", size, " bytes) or the 100 MB limit");
    std::string text(static_cast<std::size_t>(n), '\0');
    detail::read_exact(in_, 8, text.data(), n, path, "the header");
    const auto h = detail::parse_json(text, path);
    const std::string w = "episode store: shard '" + path + "'";
    WBWAM_CHECK(h.is_object(), w, ": expected the header to be a JSON object");
    const std::uint64_t data_begin = 8 + n;
    const std::size_t first = first_[s];
    std::size_t tensors = 0;
    std::uint64_t covered = 0;
    auto expect = [&](const std::string& key, const char* dtype, std::vector<std::uint64_t> shape, std::uint64_t b,
                      std::uint64_t e) {
      const auto it = h.find(key);
      WBWAM_CHECK(it != h.end(), w, ": tensor '", key, "' listed in the index is missing");
      detail::check_keys(*it, {"dtype", "shape", "data_offsets"}, w + " tensor '" + key + "'");
      WBWAM_CHECK((*it)["dtype"] == dtype, w, " tensor '", key, "' field 'dtype': expected ", dtype, ", got ",
                  (*it)["dtype"].dump());
      WBWAM_CHECK((*it)["shape"] == nlohmann::json(shape), w, " tensor '", key, "' field 'shape': expected ",
                  nlohmann::json(shape).dump(), " (the index), got ", (*it)["shape"].dump());
      std::uint64_t ob = 0, oe = 0;
      detail::json_range((*it)["data_offsets"], w + " tensor '" + key + "' field 'data_offsets'", ob, oe);
      WBWAM_CHECK(data_begin + ob == b && data_begin + oe == e, w, " tensor '", key, "' field 'data_offsets': [", ob,
                  ", ", oe, "] + header ", data_begin, " disagrees with the index's byte range [", b, ", ", e, ")");
      ++tensors;
      covered += e - b;
    };
    nlohmann::json names = nlohmann::json::array();
    for (std::size_t j = 0; j < sh.episodes; ++j) {
      const auto& e = episodes_[first + j];
      const std::string key = detail::slot_key(j);
      const auto f = static_cast<std::uint64_t>(e.frames);
      expect(key + ".rows", "F32", {f, std::uint64_t(row_dim)}, e.rows_begin, e.rows_end);
      expect(key + ".mask", "U8", {f, std::uint64_t(row_dim)}, e.mask_begin, e.mask_end);
      if (e.has_video()) {
        expect(key + ".video", "U8",
               {std::uint64_t(e.video_frames), std::uint64_t(e.video_height), std::uint64_t(e.video_width), 3},
               e.video_begin, e.video_end);
        expect(key + ".camera", "F32", {std::uint64_t(e.video_frames), std::uint64_t(camera_pose_dim)},
               e.camera_begin, e.camera_end);
      }
      names.push_back(e.name);
    }
    for (const auto& [k, v] : h.items()) {
      (void)v;
      if (k == "__metadata__") continue;
      WBWAM_CHECK(k.size() > 1 && k[0] == 'e', w, ": unknown tensor '", k, "' (not listed in the index)");
    }
    WBWAM_CHECK(h.size() == tensors + 1, w, ": the header holds ", h.size() - (h.contains("__metadata__") ? 1 : 0),
                " tensors, the index lists ", tensors, " (unknown tensors in the shard)");
    WBWAM_CHECK(covered == size - data_begin, w, ": the tensors cover ", covered, " of the ", size - data_begin,
                " data bytes (holes or trailing bytes)");
    const auto& m = detail::field(h, "__metadata__", w);
    detail::check_keys(m, {"format", "version", "episodes"}, w + " __metadata__");
    WBWAM_CHECK(m["format"] == detail::shard_format && m["version"] == "1", w, " __metadata__: expected format \"",
                detail::shard_format, "\" version \"1\", got ", m["format"].dump(), " ", m["version"].dump());
    WBWAM_CHECK(m["episodes"].is_string(), w, " __metadata__ field 'episodes': expected a string, got ",
                m["episodes"].dump());
    const auto listed = detail::parse_json(m["episodes"].get<std::string>(), path + " __metadata__.episodes");
    WBWAM_CHECK(listed == names, w, " __metadata__ field 'episodes': ", listed.dump(),
                " disagrees with the index's episodes ", names.dump());
    verified_[s] = 1;
  }
  open_ = s;
}

inline void episode_store_reader::verify_all() {
  for (std::size_t s = 0; s < shards_.size(); ++s) open_shard(s);
}

inline void episode_store_reader::read(std::size_t i, episode& out) {
  WBWAM_CHECK(i < episodes_.size(), "episode store '", dir_, "': episode ", i, " out of range (", episodes_.size(),
              " episodes)");
  const stored_episode& e = episodes_[i];
  open_shard(e.shard);
  const std::string path = detail::join(dir_, shards_[e.shard].file);
  out.name = e.name;
  out.source = e.source;
  out.text = e.text;
  out.fps = e.fps;
  out.rows.resize(e.frames, row_dim);
  out.mask.resize(e.frames, row_dim);
  detail::read_exact(in_, e.rows_begin, out.rows.data(), e.rows_end - e.rows_begin, path, "'" + e.name + "' rows");
  detail::read_exact(in_, e.mask_begin, out.mask.data(), e.mask_end - e.mask_begin, path, "'" + e.name + "' mask");
  out.video.frames = e.video_frames;
  out.video.height = e.video_height;
  out.video.width = e.video_width;
  out.video.row_stride = e.video_row_stride;
  out.video.pixels.resize(static_cast<std::size_t>(e.video_end - e.video_begin));
  out.video.camera.resize(static_cast<std::size_t>((e.camera_end - e.camera_begin) / 4));
  if (e.has_video()) {
    detail::read_exact(in_, e.video_begin, out.video.pixels.data(), e.video_end - e.video_begin, path,
                       "'" + e.name + "' video");
    detail::read_exact(in_, e.camera_begin, out.video.camera.data(), e.camera_end - e.camera_begin, path,
                       "'" + e.name + "' video.camera");
  }
  validate(out, "episode store: shard '" + path + "'");
}

inline episode episode_store_reader::read(std::size_t i) {
  episode e;
  read(i, e);
  return e;
}

inline void write_episode_store(const std::string& dir, std::span<const episode> episodes,
                                store_writer_options options) {
  episode_store_writer w(dir, options);
  for (const auto& e : episodes) w.add(e);
  w.finish();
}

inline std::vector<episode> read_episode_store(const std::string& dir) {
  episode_store_reader r(dir);
  std::vector<episode> out(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) r.read(i, out[i]);
  return out;
}

}  // namespace wbwam::data
