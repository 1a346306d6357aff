// SPDX-License-Identifier: BSD-3-Clause
// Compile-time topology of a generated spec: parents-first evaluation order, root-to-body chains,
// and the body set a list of frames depends on.
#pragma once

#include <array>
#include <cstddef>
#include <string_view>

namespace wbwam::detail {

/// Parents before children, otherwise in document order (stable); a cycle is not a constant expression.
template <class Spec>
consteval std::array<int, Spec::joints.size()> topological_order() {
  constexpr std::size_t n = Spec::joints.size();
  std::array<int, n> order{};
  std::array<bool, n> placed{};
  std::size_t count = 0;
  while (count < n) {
    const std::size_t before = count;
    for (std::size_t j = 0; j < n; ++j) {
      const int p = Spec::joints[j].parent;
      if (!placed[j] && (p < 0 || placed[std::size_t(p)])) {
        placed[j] = true;
        order[count++] = int(j);
      }
    }
    if (count == before) throw "spec: the parent indices contain a cycle";
  }
  return order;
}

template <std::size_t N>
struct chain_table {
  std::array<std::array<int, N>, N> ids{};  ///< ids[j][0..length[j]) = root-most body ... j
  std::array<int, N> length{};
};

template <class Spec>
consteval chain_table<Spec::joints.size()> chains() {
  constexpr std::size_t n = Spec::joints.size();
  chain_table<n> t{};
  for (std::size_t j = 0; j < n; ++j) {
    std::array<int, n> rev{};
    int len = 0;
    for (int b = int(j); b >= 0; b = Spec::joints[std::size_t(b)].parent) {
      if (len == int(n)) throw "spec: the parent indices contain a cycle";
      rev[std::size_t(len++)] = b;
    }
    for (int k = 0; k < len; ++k) t.ids[j][std::size_t(k)] = rev[std::size_t(len - 1 - k)];
    t.length[j] = len;
  }
  return t;
}

/// Index of the frame called `name` in a spec, or −1.
template <class Spec>
constexpr int spec_frame_index(std::string_view name) {
  for (std::size_t f = 0; f < Spec::frames.size(); ++f)
    if (Spec::frames[f].name == name) return int(f);
  return -1;
}

/// bodies[j] = some frame in `ids` rides on body j or on a descendant of it.
template <class Spec, std::size_t N>
constexpr std::array<bool, Spec::joints.size()> needed_bodies(const std::array<int, N>& ids) {
  std::array<bool, Spec::joints.size()> bodies{};
  for (int f : ids) {
    if (f < 0) continue;
    for (int b = Spec::frames[std::size_t(f)].body; b >= 0; b = Spec::joints[std::size_t(b)].parent) bodies[std::size_t(b)] = true;
  }
  return bodies;
}

}  // namespace wbwam::detail
