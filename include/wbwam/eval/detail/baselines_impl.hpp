// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <limits>

#include "wbwam/config.hpp"

namespace wbwam::eval {

namespace detail {
inline void check_observation(const observation& o, index_t horizon, std::string_view who) {
  WBWAM_CHECK(horizon >= 1, who, ": expected a horizon >= 1, got ", horizon);
  WBWAM_CHECK(o.state.size() == row_dim && o.previous.size() == row_dim, who, ": expected state and previous rows of ",
              row_dim, " dims, got ", o.state.size(), " and ", o.previous.size());
}
}  // namespace detail

inline Eigen::MatrixXd hold_pose::operator()(const observation& o) const {
  detail::check_observation(o, horizon, "hold_pose");
  return o.state.replicate(horizon, 1);
}

inline Eigen::MatrixXd constant_velocity::operator()(const observation& o) const {
  detail::check_observation(o, horizon, "constant_velocity");
  Eigen::MatrixXd chunk(horizon, row_dim);
  const Eigen::RowVectorXd velocity = o.state - o.previous;
  for (index_t j = 0; j < horizon; ++j) chunk.row(j) = o.state + double(j + 1) * velocity;
  return chunk;
}

inline nearest_neighbour::nearest_neighbour(std::span<const demo_window> training, options opt)
    : training_(training), opt_(opt) {
  WBWAM_CHECK(!training.empty(), "nearest_neighbour: expected at least one training window, got none");
  WBWAM_CHECK(opt.horizon >= 1, "nearest_neighbour: expected a horizon >= 1, got ", opt.horizon);
  states_.resize(index_t(training.size()), row_dim);
  for (std::size_t i = 0; i < training.size(); ++i) {
    check_window(training[i], opt.horizon, ::wbwam::detail::concat("nearest_neighbour: training window ", i));
    states_.row(index_t(i)) = training[i].state;
  }
}

inline std::size_t nearest_neighbour::nearest(const observation& o) const {
  detail::check_observation(o, opt_.horizon, "nearest_neighbour");
  double best = std::numeric_limits<double>::infinity();
  std::size_t best_i = training_.size();
  for (std::size_t i = 0; i < training_.size(); ++i) {
    if (opt_.match_text && training_[i].text != o.text) continue;
    const double d = (states_.row(index_t(i)) - o.state).squaredNorm();
    if (d < best) {
      best = d;
      best_i = i;
    }
  }
  WBWAM_CHECK(best_i < training_.size(), "nearest_neighbour: no training window has the instruction '", o.text,
              "' (match_text is on)");
  return best_i;
}

inline Eigen::MatrixXd nearest_neighbour::operator()(const observation& o) const {
  const demo_window& n = training_[nearest(o)];
  Eigen::MatrixXd chunk = n.future.topRows(opt_.horizon);
  if (opt_.mode == anchor::relative) chunk.rowwise() += o.state - n.state;
  return chunk;
}

inline instruction_mean::instruction_mean(std::span<const demo_window> training, index_t horizon)
    : horizon_(horizon) {
  WBWAM_CHECK(!training.empty(), "instruction_mean: expected at least one training window, got none");
  WBWAM_CHECK(horizon >= 1, "instruction_mean: expected a horizon >= 1, got ", horizon);
  for (std::size_t i = 0; i < training.size(); ++i) {
    const demo_window& w = training[i];
    check_window(w, horizon, ::wbwam::detail::concat("instruction_mean: training window ", i));
    std::size_t k = 0;
    while (k < texts_.size() && texts_[k] != w.text) ++k;
    if (k == texts_.size()) {
      texts_.push_back(w.text);
      counts_.push_back(0);
      mean_offsets_.push_back(Eigen::MatrixXd::Zero(horizon, row_dim));
    }
    ++counts_[k];
    mean_offsets_[k] += w.future.topRows(horizon).rowwise() - w.state;
  }
  for (std::size_t k = 0; k < texts_.size(); ++k) mean_offsets_[k] /= double(counts_[k]);
}

inline Eigen::MatrixXd instruction_mean::operator()(const observation& o) const {
  detail::check_observation(o, horizon_, "instruction_mean");
  for (std::size_t k = 0; k < texts_.size(); ++k)
    if (texts_[k] == o.text) return mean_offsets_[k].rowwise() + o.state;
  ::wbwam::detail::raise(::wbwam::detail::concat("instruction_mean: no training window has the instruction '", o.text,
                                                 "' (", texts_.size(), " instructions seen in training)"));
}

}  // namespace wbwam::eval
