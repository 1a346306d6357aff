// SPDX-License-Identifier: BSD-3-Clause
// A compile-time action layout: named blocks laid end to end, right-padded to a model width.
#pragma once

#include <array>
#include <concepts>
#include <cstddef>
#include <string_view>
#include <type_traits>

#include <Eigen/Core>

#include "wbwam/core/fixed_string.hpp"

namespace wbwam {

/// One named block of an action vector: `block<"body", 29>`.
template <fixed_string Name, std::size_t Size>
struct block {
  static constexpr fixed_string name = Name;
  static constexpr std::size_t size = Size;
  static_assert(Size > 0, "a layout block must have at least one dimension");
};

namespace detail {
template <class T>
struct is_block : std::false_type {};
template <fixed_string N, std::size_t S>
struct is_block<block<N, S>> : std::true_type {};
}  // namespace detail

template <class T>
concept Block = detail::is_block<T>::value;

/// Blocks laid end to end in declaration order, then zero padding up to `Padded` dims.
/// Offsets and sizes are compile-time constants; views are fixed-size Eigen segments.
/// Naming a block that the layout does not have is a compile error.
///
/// @tparam Padded  the model width (96 for WB-WAM); must be >= the sum of the block sizes.
template <std::size_t Padded, Block... Blocks>
struct action_layout {
  static_assert(sizeof...(Blocks) > 0, "an action layout needs at least one block");

  /// Semantic width: the sum of the block sizes (72 for G1 + two Wuji hands).
  static constexpr std::size_t semantic_dim = (Blocks::size + ...);
  /// Model width including the zero padding (96).
  static constexpr std::size_t dim = Padded;
  static constexpr std::size_t padding = Padded - semantic_dim;
  static constexpr std::size_t block_count = sizeof...(Blocks);
  static_assert(Padded >= semantic_dim, "the padded width must hold every block");

  static constexpr std::array<std::string_view, block_count> names{Blocks::name.view()...};
  static constexpr std::array<std::size_t, block_count> sizes{Blocks::size...};
  static_assert(
      [] {
        for (std::size_t i = 0; i < block_count; ++i)
          for (std::size_t j = i + 1; j < block_count; ++j)
            if (names[i] == names[j]) return false;
        return true;
      }(),
      "the blocks of an action layout must have distinct names");

 private:
  template <fixed_string Name>
  static consteval std::size_t index_of() {
    std::size_t i = 0;
    for (std::string_view n : names) {
      if (n == Name.view()) return i;
      ++i;
    }
    return block_count;
  }

 public:
  /// True when the layout has a block called `Name`.
  template <fixed_string Name>
  static constexpr bool has = index_of<Name>() < block_count;

  /// Position of block `Name` in the block list.
  template <fixed_string Name>
  static constexpr std::size_t index = [] {
    static_assert(index_of<Name>() < block_count, "this action layout has no block with that name");
    return index_of<Name>();
  }();

  /// First dimension of block `Name`.
  template <fixed_string Name>
  static constexpr std::size_t offset = [] {
    constexpr std::size_t i = index<Name>;
    std::size_t o = 0;
    for (std::size_t k = 0; k < i; ++k) o += sizes[k];
    return o;
  }();

  /// Number of dimensions of block `Name`.
  template <fixed_string Name>
  static constexpr std::size_t size = sizes[index<Name>];

  /// Fixed-size view of block `Name` in any Eigen vector expression of length `dim` or
  /// `semantic_dim` (a row of a [T, 96] chunk works too: pass `chunk.row(t)`).
  template <fixed_string Name, class Derived>
  static auto view(Eigen::DenseBase<Derived>& v) {
    return v.derived().template segment<static_cast<Eigen::Index>(size<Name>)>(
        static_cast<Eigen::Index>(offset<Name>));
  }
  template <fixed_string Name, class Derived>
  static auto view(const Eigen::DenseBase<Derived>& v) {
    return v.derived().template segment<static_cast<Eigen::Index>(size<Name>)>(
        static_cast<Eigen::Index>(offset<Name>));
  }
  /// Rvalue views (e.g. `view<"body">(chunk.row(t))`).
  template <fixed_string Name, class Derived>
  static auto view(Eigen::DenseBase<Derived>&& v) {
    return v.derived().template segment<static_cast<Eigen::Index>(size<Name>)>(
        static_cast<Eigen::Index>(offset<Name>));
  }

  /// Columns [offset, offset + size) of a [T, dim] matrix: block `Name` at every chunk index.
  template <fixed_string Name, class Derived>
  static auto columns(Eigen::DenseBase<Derived>& m) {
    return m.derived().template middleCols<static_cast<Eigen::Index>(size<Name>)>(
        static_cast<Eigen::Index>(offset<Name>));
  }
  template <fixed_string Name, class Derived>
  static auto columns(const Eigen::DenseBase<Derived>& m) {
    return m.derived().template middleCols<static_cast<Eigen::Index>(size<Name>)>(
        static_cast<Eigen::Index>(offset<Name>));
  }
};

/// An action layout with a name (the name stored with checkpoints and statistics, e.g. "g1_wuji"):
/// `named_action_layout<"arm7", 32, block<"arm", 7>, block<"gripper", 1>>`. It models ActionLayout.
template <fixed_string Name, std::size_t Padded, Block... Blocks>
struct named_action_layout : action_layout<Padded, Blocks...> {
  static_assert(Name.size() > 0, "an action layout name must not be empty");
  static constexpr std::string_view name = Name.view();
};

namespace detail {
/// Index of the block called `name` in layout L, or L::block_count.
template <class L>
constexpr std::size_t layout_block_index(std::string_view name) {
  for (std::size_t i = 0; i < L::block_count; ++i)
    if (L::names[i] == name) return i;
  return L::block_count;
}
/// The structural facts every ActionLayout must satisfy (checked in the concept).
template <class L>
constexpr bool layout_is_consistent() {
  if (L::name.empty() || L::block_count == 0 || L::names.size() != L::block_count || L::sizes.size() != L::block_count)
    return false;
  std::size_t sum = 0;
  for (std::size_t i = 0; i < L::block_count; ++i) {
    if (L::sizes[i] == 0 || L::names[i].empty()) return false;
    for (std::size_t j = i + 1; j < L::block_count; ++j)
      if (L::names[i] == L::names[j]) return false;
    sum += L::sizes[i];
  }
  return sum == L::semantic_dim && L::semantic_dim <= L::dim;
}
}  // namespace detail

/// What the mask builders, the model configuration (model/layout_config.hpp) and checkpoints take
/// as the action layout: a name, the padded model width `dim`, the semantic width, and the block
/// names and sizes in order (blocks are laid end to end from dim 0, then zero padding up to `dim`).
/// Required, as constant expressions: `L::name` (non-empty std::string_view), `L::dim`,
/// `L::semantic_dim` (= Σ sizes ≤ dim), `L::block_count`, `L::names` (std::array<std::string_view,
/// block_count>, distinct, non-empty) and `L::sizes` (std::array<std::size_t, block_count>, > 0).
/// `named_action_layout` (and so `g1_wuji_layout`) models it; an unnamed `action_layout` does not.
template <class L>
concept ActionLayout = requires {
  { L::name } -> std::convertible_to<std::string_view>;
  { L::dim } -> std::convertible_to<std::size_t>;
  { L::semantic_dim } -> std::convertible_to<std::size_t>;
  { L::block_count } -> std::convertible_to<std::size_t>;
  requires std::same_as<std::remove_cv_t<decltype(L::names)>, std::array<std::string_view, L::block_count>>;
  requires std::same_as<std::remove_cv_t<decltype(L::sizes)>, std::array<std::size_t, L::block_count>>;
  requires detail::layout_is_consistent<L>();
};

/// First dimension of block `k` of an ActionLayout.
template <ActionLayout L>
constexpr std::size_t layout_block_offset(std::size_t k) {
  std::size_t o = 0;
  for (std::size_t i = 0; i < k; ++i) o += L::sizes[i];
  return o;
}

}  // namespace wbwam
