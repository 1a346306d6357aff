// SPDX-License-Identifier: BSD-3-Clause
// A compile-time action layout: named blocks laid end to end, right-padded to a model width.
#pragma once

#include <array>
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

}  // namespace wbwam
