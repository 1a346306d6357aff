// SPDX-License-Identifier: BSD-3-Clause
// CRC-32 (ISO-HDLC, the zlib / PNG / gzip CRC: reflected polynomial 0xEDB88320, initial and final
// XOR 0xFFFFFFFF), so a checksum wbwam writes can be checked with Python's zlib.crc32. It detects
// every single-bit error and every burst of up to 32 bits. The one implementation: checkpoints'
// per-tensor checksums, the episode store's shard checksums and PNG chunks all use it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace wbwam::io {

namespace detail {

inline constexpr std::array<std::uint32_t, 256> crc32_table = [] {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}();

}  // namespace detail

/// Continues a CRC-32 over the n bytes at `data`; start with crc = 0.
inline std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) crc = detail::crc32_table[(crc ^ p[i]) & 0xffu] ^ (crc >> 8);
  return ~crc;
}

}  // namespace wbwam::io
