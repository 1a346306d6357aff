// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include "wbwam/data/action_representation.hpp"

namespace wbwam::data {

inline action_representation action_representation::from_name(std::string_view name) {
  if (name == absolute_actions::name()) return action_representation(absolute_actions{});
  if (name == relative_actions::name()) return action_representation(relative_actions{});
  if (name == relative_with_absolute_vyaw::name()) return action_representation(relative_with_absolute_vyaw{});
  if (name == absolute_with_relative_vyaw::name()) return action_representation(absolute_with_relative_vyaw{});
  std::string known;
  for (std::string_view n : action_representation_names) known += (known.empty() ? "" : ", ") + std::string(n);
  ::wbwam::detail::raise(::wbwam::detail::concat("action representation: expected one of ", known, ", got '", name, "'"));
}

namespace detail {
template <ActionRepresentation R>
void check_ranges(const R& rep, index_t width, const char* what) {
  for (const dim_range& r : rep.relative_ranges())
    WBWAM_CHECK(r.first >= 0 && r.first < r.last && r.last <= width, what, ": representation '", rep.name(),
                "': relative dims [", r.first, ", ", r.last, ") outside a row of ", width, " dims");
}
}  // namespace detail

template <ActionRepresentation R, class A, class M, class S, class SM>
void encode_actions(const R& rep, Eigen::MatrixBase<A>& action, Eigen::MatrixBase<M>& mask,
                    const Eigen::MatrixBase<S>& state, const Eigen::MatrixBase<SM>& state_mask) {
  using T = typename A::Scalar;
  using TM = typename M::Scalar;
  const index_t w = action.cols();
  WBWAM_CHECK(mask.rows() == action.rows() && mask.cols() == w && state.size() == w && state_mask.size() == w,
              "encode_actions: expected action and mask [T, W] and state, state_mask [W], got [", action.rows(), ", ",
              w, "], [", mask.rows(), ", ", mask.cols(), "], ", state.size(), ", ", state_mask.size());
  detail::check_ranges(rep, w, "encode_actions");
  auto& a = action.derived();
  auto& m = mask.derived();
  for (const dim_range& r : rep.relative_ranges())
    for (index_t d = r.first; d < r.last; ++d) {
      const bool state_valid = state_mask(d) != 0;
      const T s = static_cast<T>(state(d));
      for (index_t j = 0; j < a.rows(); ++j) {
        if (!state_valid) {
          a(j, d) = T(0);
          m(j, d) = TM(0);
        } else if (m(j, d) != TM(0)) {
          a(j, d) -= s;
        }
      }
    }
}

template <ActionRepresentation R, class C, class S>
void decode_actions(const R& rep, Eigen::MatrixBase<C>& chunk, const Eigen::MatrixBase<S>& state) {
  using T = typename C::Scalar;
  WBWAM_CHECK(state.size() == chunk.cols(), "decode_actions: expected a state of ", chunk.cols(), " dims, got ",
              state.size());
  detail::check_ranges(rep, chunk.cols(), "decode_actions");
  auto& c = chunk.derived();
  for (const dim_range& r : rep.relative_ranges())
    for (index_t d = r.first; d < r.last; ++d) {
      const T s = static_cast<T>(state(d));
      for (index_t j = 0; j < c.rows(); ++j) c(j, d) += s;
    }
}

}  // namespace wbwam::data
