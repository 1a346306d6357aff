// SPDX-License-Identifier: BSD-3-Clause
// Action representations of the WB-WAM reference (flow-matching.md §b.10 "Action representations";
// WB-WaM/WB-WAM-Official bridge/wbwam/actions/representation.py `relative_joint_ranges`,
// trajectory.py `restore_physical_actions`, commit 6a9bf12). The rows of g1_wuji_layout are
// [29 body q deltas | roll, pitch, yaw rate | 20 left hand | 20 right hand | 24 padding]; a
// representation names the semantic dims that are learned RELATIVE to the chunk-start state:
//
//   encode   a_rel[j, d] = a[j, d] − s[d]    for d in a relative range, a[j, d] elsewhere;
//   decode   a[j, d]     = a_rel[j, d] + s[d] for d in a relative range (restore_physical_actions);
//
// with s the raw state row at the chunk start (the window's row k, eval's `demo_window::state`).
//
//   absolute                      no relative dims (the reference default, `output_representation: absolute`)
//   relative                      [0, 72)          (the reference's `relative_hands: true`)
//   relative_with_absolute_vyaw   [0, 31), [32, 72) (everything but the yaw rate)
//   absolute_with_relative_vyaw   [31, 32)          (only the yaw rate)
//
// Masks (wbwam's rule; the reference's archives always carry the state of a relative dim): a
// relative target needs both the action entry and the state entry, so encode also clears the mask
// (and zeroes the value) where the state dim is invalid.
//
// Each representation is a type (the `ActionRepresentation` concept); `action_representation` is
// the run-time choice by name (the stage configuration's `actions.representation`), a model of the
// concept too.
#pragma once

#include <array>
#include <concepts>
#include <span>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "wbwam/backend/concepts.hpp"
#include "wbwam/config.hpp"

namespace wbwam::data {

/// Dims [first, last) of a row.
struct dim_range {
  index_t first = 0, last = 0;
  friend bool operator==(const dim_range&, const dim_range&) = default;
};

/// An action representation: a name and the (sorted, disjoint) dim ranges learned relative to the
/// chunk-start state.
template <class R>
concept ActionRepresentation = requires(const R& r) {
  { r.name() } -> std::convertible_to<std::string_view>;
  { r.relative_ranges() } -> std::convertible_to<std::span<const dim_range>>;
};

/// The reference default: every dim absolute (body deltas from the default pose, as recorded).
struct absolute_actions {
  static constexpr std::string_view name() { return "absolute"; }
  static std::span<const dim_range> relative_ranges() { return {}; }
};

/// Every semantic dim relative (reference `relative`, relative_hands: true).
struct relative_actions {
  static constexpr std::array<dim_range, 1> ranges{{{0, 72}}};
  static constexpr std::string_view name() { return "relative"; }
  static std::span<const dim_range> relative_ranges() { return ranges; }
};

/// Every semantic dim but the yaw rate (dim 31) relative.
struct relative_with_absolute_vyaw {
  static constexpr std::array<dim_range, 2> ranges{{{0, 31}, {32, 72}}};
  static constexpr std::string_view name() { return "relative_with_absolute_vyaw"; }
  static std::span<const dim_range> relative_ranges() { return ranges; }
};

/// Only the yaw rate (dim 31) relative.
struct absolute_with_relative_vyaw {
  static constexpr std::array<dim_range, 1> ranges{{{31, 32}}};
  static constexpr std::string_view name() { return "absolute_with_relative_vyaw"; }
  static std::span<const dim_range> relative_ranges() { return ranges; }
};

static_assert(ActionRepresentation<absolute_actions> && ActionRepresentation<relative_actions> &&
              ActionRepresentation<relative_with_absolute_vyaw> && ActionRepresentation<absolute_with_relative_vyaw>);

/// The names `action_representation::from_name` accepts, the default first.
inline constexpr std::array<std::string_view, 4> action_representation_names{
    absolute_actions::name(), relative_actions::name(), relative_with_absolute_vyaw::name(),
    absolute_with_relative_vyaw::name()};

/// One of the four representations, chosen at run time (default: absolute).
class action_representation {
 public:
  action_representation() = default;
  template <ActionRepresentation R>
  explicit action_representation(const R& r) : name_(r.name()), ranges_(r.relative_ranges()) {}

  /// Throws wbwam::error naming the four known names for any other.
  static action_representation from_name(std::string_view name);

  std::string_view name() const { return name_; }
  std::span<const dim_range> relative_ranges() const { return ranges_; }
  bool is_absolute() const { return ranges_.empty(); }
  /// Dim d is learned relative to the chunk-start state.
  bool is_relative(index_t d) const {
    for (const dim_range& r : ranges_)
      if (d >= r.first && d < r.last) return true;
    return false;
  }
  friend bool operator==(const action_representation& a, const action_representation& b) { return a.name_ == b.name_; }

 private:
  std::string_view name_ = absolute_actions::name();
  std::span<const dim_range> ranges_{};
};
static_assert(ActionRepresentation<action_representation>);

/// Encodes a raw window in place: a[j, d] −= s[d] on the relative dims where mask[j, d] and
/// state_mask[d] are 1; where the state dim is invalid (state_mask[d] = 0) the entry is zeroed and
/// masked. `action`, `mask` [T, W]; `state`, `state_mask` [W] (row or column vectors). Allocation-free.
/// Errors: shapes that differ, a range beyond W.
template <ActionRepresentation R, class A, class M, class S, class SM>
void encode_actions(const R& rep, Eigen::MatrixBase<A>& action, Eigen::MatrixBase<M>& mask,
                    const Eigen::MatrixBase<S>& state, const Eigen::MatrixBase<SM>& state_mask);

/// Decodes a raw (un-normalized) chunk in place: chunk[j, d] += s[d] on the relative dims.
/// `chunk` [T, W], `state` [W]. Allocation-free. Errors: shapes that differ, a range beyond W.
template <ActionRepresentation R, class C, class S>
void decode_actions(const R& rep, Eigen::MatrixBase<C>& chunk, const Eigen::MatrixBase<S>& state);

}  // namespace wbwam::data

#include "wbwam/data/detail/action_representation_impl.hpp"
