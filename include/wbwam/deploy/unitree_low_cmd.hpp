// SPDX-License-Identifier: BSD-3-Clause
// The Unitree G1 (unitree_hg) LowCmd_ payload and the SDK's CRC-32, so a user can hand a frame to
// their DDS transport. Layout of the IDL structs (unitree_sdk2 `unitree_hg::msg::dds_::LowCmd_` /
// `MotorCmd_`; the same fields in unitree_sdk2_python `idl/unitree_hg/msg/dds_`):
//   MotorCmd_ { uint8 mode; float32 q, dq, tau, kp, kd; uint32 reserve; }            28 bytes
//   LowCmd_   { uint8 mode_pr, mode_machine; MotorCmd_ motor_cmd[35]; uint32 reserve[4]; uint32 crc; }
//             1004 bytes with natural (4-byte) alignment: 2 padding bytes after mode_machine and 3
//             after each motor mode.
// The SDK examples fill the crc with Crc32Core((uint32_t*)&cmd, (sizeof(cmd) >> 2) − 1): the first
// 250 little-endian 32-bit words (everything but the crc), polynomial 0x04C11DB7, initial value
// 0xFFFFFFFF, each word fed MSB first, no reflection and no final XOR (see crc32_unitree).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace wbwam::deploy::unitree {

inline constexpr std::size_t motor_slots = 35;     ///< LowCmd_.motor_cmd size (29 used on a G1 29-DoF)
inline constexpr std::size_t low_cmd_bytes = 1004;  ///< the packed struct
inline constexpr std::size_t low_cmd_crc_words = low_cmd_bytes / 4 - 1;  ///< 250

struct motor_cmd {
  std::uint8_t mode = 0;  ///< 1 enable, 0 disable
  float q = 0, dq = 0, tau = 0, kp = 0, kd = 0;
  std::uint32_t reserve = 0;
};

struct low_cmd {
  std::uint8_t mode_pr = 0;       ///< 0 = PR (pitch/roll ankle and waist control), 1 = AB
  std::uint8_t mode_machine = 0;  ///< echoed from LowState_.mode_machine
  std::array<motor_cmd, motor_slots> motor{};
  std::array<std::uint32_t, 4> reserve{};
  std::uint32_t crc = 0;
};

/// Writes the 1004-byte little-endian image of `cmd` (padding bytes zero) field by field: the bytes
/// the SDK's struct holds on a little-endian machine when it is value-initialised. No allocation.
void pack(const low_cmd& cmd, std::array<std::uint8_t, low_cmd_bytes>& bytes) noexcept;

/// The SDK's CRC over `n` 32-bit words.
std::uint32_t crc32_unitree(const std::uint32_t* words, std::size_t n) noexcept;

/// CRC of the packed frame's first 250 words (the value the `crc` field must hold).
std::uint32_t compute_crc(const low_cmd& cmd) noexcept;

/// Sets cmd.crc = compute_crc(cmd).
inline void seal(low_cmd& cmd) noexcept { cmd.crc = compute_crc(cmd); }

}  // namespace wbwam::deploy::unitree

#include "wbwam/deploy/detail/unitree_low_cmd_impl.hpp"
