// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/predictor_chunk_source.hpp.
#pragma once

#include "wbwam/config.hpp"
#include "wbwam/layout/g1_action.hpp"

namespace wbwam::deploy {

inline state_row state_row_of(const robot_state<double>& s) {
  WBWAM_CHECK(s.q.allFinite() && s.gyro.allFinite(), "state_row_of: expected a finite robot state");
  double roll = 0, pitch = 0;
  roll_pitch_from_gravity(s.gravity, roll, pitch);
  const Eigen::Vector3d root(roll, pitch, s.gyro.z());
  state_row row;
  g1::assemble_action(s.q, root, row);
  return row;
}

template <StateChunkPredictor P>
predictor_chunk_source<P>::predictor_chunk_source(P& predictor, std::vector<std::string> tasks,
                                                  const robot_state<double>& initial, std::uint64_t seed,
                                                  std::size_t max_chunks)
    : predictor_(predictor), tasks_(std::move(tasks)), seed_(seed), state_(initial), task_of_(max_chunks + 1) {
  WBWAM_CHECK(!tasks_.empty(), "predictor_chunk_source: expected at least one task instruction");
  for (auto& t : task_of_) t.store(-1, std::memory_order_relaxed);
  row_ = state_row_of(initial);
}

template <StateChunkPredictor P>
void predictor_chunk_source<P>::operator()(std::uint64_t id, chunk_buffer& out) {
  states_.pop_latest(state_);
  row_ = state_row_of(state_);
  int task = task_.load(std::memory_order_acquire);
  if (task < 0 || std::size_t(task) >= tasks_.size()) task = 0;
  const Eigen::RowVectorXd state = row_;
  predictor_.predict(state, tasks_[std::size_t(task)], seed_, chunk_);
  WBWAM_CHECK(chunk_.rows() == chunk_horizon && chunk_.cols() == 96,
              "predictor_chunk_source: expected a [32, 96] chunk from the predictor, got [", chunk_.rows(), ", ",
              chunk_.cols(), "]");
  out = chunk_.cast<float>();
  if (id < task_of_.size()) task_of_[std::size_t(id)].store(task, std::memory_order_release);
}

}  // namespace wbwam::deploy
