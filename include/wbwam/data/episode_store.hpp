// SPDX-License-Identifier: BSD-3-Clause
// The episode store: a folder of safetensors shards (several episodes per shard) plus a JSON index.
// The on-disk format is documented in docs/data.md ("The episode store"); in short:
//   index.json              {"format": "wbwam.episode_store", "version": 1, "layout": "g1_wuji",
//                            "row_dim": 96, "shards": [...], "episodes": [...]}
//   shard-00000.safetensors tensors e<j>.rows F32 [N, 96], e<j>.mask U8 [N, 96], e<j>.video U8
//                           [F, H, W, 3] and e<j>.camera F32 [F, 7] (only when the episode has
//                           video), j = slot in the shard;
//                           __metadata__ {"format": "wbwam.episode_shard", "version": "1",
//                           "episodes": JSON array of the slot names}.
// The writer writes every shard and the index to `<file>.tmp` and renames it, so a reader never sees
// a half-written file; the index (written last) is the commit point. The reader holds the index and
// one episode at a time (memory independent of the store's size), checks each shard's byte count and
// CRC-32 against the index the first time it touches it (streamed in 64 KiB blocks), checks that the
// shard header agrees with the index (names, dtypes, shapes, byte ranges, nothing else in the file),
// and validates every episode it returns (data/episode.hpp `validate`). Errors name the file and the
// field. Needs target wbwam::json (nlohmann-json).
#pragma once

#include <cstdint>
#include <fstream>
#include <span>
#include <string>
#include <vector>

#include "wbwam/io/crc32.hpp"
#include "wbwam/data/episode.hpp"

namespace wbwam::data {

/// CRC-32 (IEEE 802.3 = zlib.crc32) of n bytes, continuing from `crc` (0 to start): the shard checksum.
inline std::uint32_t crc32(std::uint32_t crc, const void* data, std::size_t n) {
  return io::crc32_update(crc, data, n);
}

struct store_writer_options {
  /// A shard is closed once its tensors reach this many bytes (one episode larger than this is a
  /// shard of its own). The writer buffers at most one shard's episodes.
  std::uint64_t shard_bytes = 64ull << 20;
};

/// What the index says about one episode. Byte ranges are absolute offsets in the shard file.
struct stored_episode {
  std::string name, source, text;
  double fps = 0;
  index_t frames = 0;
  std::size_t shard = 0, slot = 0;
  index_t video_frames = 0, video_height = 0, video_width = 0;  ///< all 0 without video
  index_t video_row_stride = 1;                                 ///< episode rows per frame
  std::uint64_t rows_begin = 0, rows_end = 0, mask_begin = 0, mask_end = 0, video_begin = 0, video_end = 0;
  std::uint64_t camera_begin = 0, camera_end = 0;  ///< the `e<j>.camera` F32 [F, 7] tensor (with video)
  bool has_video() const { return video_frames > 0; }
};

struct stored_shard {
  std::string file;  ///< relative to the store folder
  std::uint64_t bytes = 0;
  std::uint32_t crc32 = 0;  ///< CRC-32 (IEEE 802.3, zlib's crc32) of the whole file
  std::size_t episodes = 0;
};

/// Writes a new store into `dir` (created if missing). A folder that already holds an index.json is
/// refused (nothing already written is overwritten). Destroying a writer before `finish` leaves no
/// index, so the partial store cannot be opened.
class episode_store_writer {
 public:
  explicit episode_store_writer(std::string dir, store_writer_options options = {});
  ~episode_store_writer();
  episode_store_writer(const episode_store_writer&) = delete;
  episode_store_writer& operator=(const episode_store_writer&) = delete;

  /// Validates `e` (names must be unique in the store) and queues it; writes a shard when full.
  void add(const episode& e);
  /// Writes the last shard and the index. Afterwards `add` and `finish` throw.
  void finish();
  std::size_t size() const { return index_.size() + pending_.size(); }

 private:
  void flush_shard();
  std::string dir_;
  store_writer_options options_;
  std::vector<episode> pending_;
  std::uint64_t pending_bytes_ = 0;
  std::vector<stored_shard> shards_;
  std::vector<stored_episode> index_;
  std::vector<std::string> names_;  // sorted, for the uniqueness check
  bool finished_ = false;
};

/// Reads a store written by episode_store_writer.
class episode_store_reader {
 public:
  /// Reads and validates index.json (unknown keys, types, ranges, consistency of shards and slots).
  explicit episode_store_reader(std::string dir);

  const std::string& dir() const { return dir_; }
  std::size_t size() const { return episodes_.size(); }
  const std::vector<stored_episode>& episodes() const { return episodes_; }
  const std::vector<stored_shard>& shards() const { return shards_; }

  /// Episode i (validated). The overload reuses `out`'s buffers.
  episode read(std::size_t i);
  void read(std::size_t i, episode& out);
  /// f(const episode&) for every episode in store order, one episode in memory at a time.
  template <class F>
  void for_each(F&& f) {
    episode e;
    for (std::size_t i = 0; i < episodes_.size(); ++i) {
      read(i, e);
      f(static_cast<const episode&>(e));
    }
  }
  /// Checks the byte count, CRC-32 and header of every shard now.
  void verify_all();

 private:
  void open_shard(std::size_t s);
  std::string dir_;
  std::vector<stored_shard> shards_;
  std::vector<stored_episode> episodes_;
  std::vector<std::size_t> first_;      // first episode of each shard
  std::vector<std::uint8_t> verified_;  // per shard: checksum and header checked
  std::size_t open_ = static_cast<std::size_t>(-1);
  std::ifstream in_;
};

/// Convenience: write `episodes` as a new store.
inline void write_episode_store(const std::string& dir, std::span<const episode> episodes,
                                store_writer_options options = {});
/// Convenience: every episode of a store, in store order.
inline std::vector<episode> read_episode_store(const std::string& dir);

}  // namespace wbwam::data

#include "wbwam/data/detail/episode_store_impl.hpp"
