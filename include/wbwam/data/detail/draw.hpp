// SPDX-License-Identifier: BSD-3-Clause
// Integer draws for the data pipeline: an unbiased bounded integer and the SplitMix64 mixer.
#pragma once

#include <cstdint>

#include "wbwam/config.hpp"
#include "wbwam/core/random.hpp"

namespace wbwam::data::detail {

__extension__ typedef unsigned __int128 u128;  // g++ and clang++; __extension__ keeps -Wpedantic quiet

/// Uniform integer in [0, n), exactly unbiased: Lemire (2019), "Fast random integer generation in an
/// interval", on 64-bit words (next_u64) with the rejection step.
template <class G>
std::uint64_t uniform_below(G& g, std::uint64_t n) {
  WBWAM_ASSERT(n > 0);
  std::uint64_t x = next_u64(g);
  u128 m = static_cast<u128>(x) * n;
  auto low = static_cast<std::uint64_t>(m);
  if (low < n) {
    const std::uint64_t t = (0 - n) % n;
    while (low < t) {
      x = next_u64(g);
      m = static_cast<u128>(x) * n;
      low = static_cast<std::uint64_t>(m);
    }
  }
  return static_cast<std::uint64_t>(m >> 64);
}

/// SplitMix64 finaliser (Steele, Lea, Flood 2014, "Fast splittable pseudorandom number generators"):
/// a bijective 64-bit mix, used to derive one independent seed per draw position.
constexpr std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

}  // namespace wbwam::data::detail
