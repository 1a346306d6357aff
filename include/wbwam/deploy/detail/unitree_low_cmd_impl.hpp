// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/unitree_low_cmd.hpp.
#pragma once

#include <bit>
#include <cstring>
#include <limits>

namespace wbwam::deploy::unitree {

namespace detail {
inline void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  p[0] = std::uint8_t(v);
  p[1] = std::uint8_t(v >> 8);
  p[2] = std::uint8_t(v >> 16);
  p[3] = std::uint8_t(v >> 24);
}
inline void put_f32(std::uint8_t* p, float v) noexcept { put_u32(p, std::bit_cast<std::uint32_t>(v)); }
inline std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  return std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8) | (std::uint32_t(p[2]) << 16) | (std::uint32_t(p[3]) << 24);
}
static_assert(sizeof(float) == 4 && std::numeric_limits<float>::is_iec559, "IEEE-754 binary32 float required");
}  // namespace detail

inline void pack(const low_cmd& cmd, std::array<std::uint8_t, low_cmd_bytes>& bytes) noexcept {
  bytes.fill(0);
  std::uint8_t* p = bytes.data();
  p[0] = cmd.mode_pr;
  p[1] = cmd.mode_machine;
  std::size_t off = 4;  // 2 padding bytes
  for (const motor_cmd& m : cmd.motor) {
    p[off] = m.mode;    // 3 padding bytes follow
    detail::put_f32(p + off + 4, m.q);
    detail::put_f32(p + off + 8, m.dq);
    detail::put_f32(p + off + 12, m.tau);
    detail::put_f32(p + off + 16, m.kp);
    detail::put_f32(p + off + 20, m.kd);
    detail::put_u32(p + off + 24, m.reserve);
    off += 28;
  }
  for (std::uint32_t r : cmd.reserve) {
    detail::put_u32(p + off, r);
    off += 4;
  }
  detail::put_u32(p + off, cmd.crc);
}

inline std::uint32_t crc32_unitree(const std::uint32_t* words, std::size_t n) noexcept {
  constexpr std::uint32_t polynomial = 0x04C11DB7u;
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t data = words[i];
    for (int bit = 31; bit >= 0; --bit) {
      const bool top = (crc & 0x80000000u) != 0;
      crc <<= 1;
      if (top) crc ^= polynomial;
      if ((data >> bit) & 1u) crc ^= polynomial;
    }
  }
  return crc;
}

inline std::uint32_t compute_crc(const low_cmd& cmd) noexcept {
  std::array<std::uint8_t, low_cmd_bytes> bytes;
  pack(cmd, bytes);
  std::array<std::uint32_t, low_cmd_crc_words> words;
  for (std::size_t i = 0; i < low_cmd_crc_words; ++i) words[i] = detail::get_u32(bytes.data() + 4 * i);
  return crc32_unitree(words.data(), words.size());
}

}  // namespace wbwam::deploy::unitree
