// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target: arbitrary bytes through the episode store reader (data/episode_store.hpp).
// Input: a 4-byte little-endian length L, then L bytes of index.json, then the bytes of
// shard-00000.safetensors. Every input must either read (every episode then validated) or be
// rejected with wbwam::error; crashes, sanitizer reports, other exceptions (std::bad_alloc from a
// size taken on trust) are bugs.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "wbwam/data/episode_store.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 4) return 0;
  const std::size_t n = std::size_t(data[0]) | std::size_t(data[1]) << 8 | std::size_t(data[2]) << 16 |
                        std::size_t(data[3]) << 24;
  if (n > size - 4) return 0;
  static const std::string dir =
      (std::filesystem::temp_directory_path() / ("wbwam_fuzz_store_" + std::to_string(::getpid()))).string();
  std::filesystem::create_directories(dir);
  {
    std::ofstream(dir + "/index.json", std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(data + 4), static_cast<std::streamsize>(n));
    std::ofstream(dir + "/shard-00000.safetensors", std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(data + 4 + n), static_cast<std::streamsize>(size - 4 - n));
  }
  try {
    wbwam::data::episode_store_reader r(dir);
    r.for_each([](const wbwam::data::episode& e) { (void)e.frames(); });
  } catch (const wbwam::error&) {
  }
  return 0;
}
