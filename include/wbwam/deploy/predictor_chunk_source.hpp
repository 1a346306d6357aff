// SPDX-License-Identifier: BSD-3-Clause
// A trained policy as the scheduler's chunk source: any StateChunkPredictor — a predictor of the
// [32, 96] un-normalized layout chunk from the chunk-start state row, an instruction and a noise seed
// (the trainer's policy, train::policy<Scalar>::predict, loaded from a trainer checkpoint) — fed with
// the live robot state and the active task's instruction, with the reference's fixed seed 42
// (flow-matching.md §b.4). The state row is the layout's pose row (docs/data.md: the rows of an
// episode; layout/g1_action.hpp assemble_action): body joints minus the default pose in IsaacLab
// order, root roll and pitch from the gravity direction (roll_pitch_from_gravity), the pelvis yaw
// rate (gyro z), hands 0 (the simulated G1 has none; the body-only sources mark them invalid),
// padding 0. The control side publishes states and selects the task without allocating or locking
// (an SPSC ring and atomics); the predictor runs on the inference thread and may allocate.
#pragma once

#include <atomic>
#include <concepts>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "wbwam/deploy/chunk_scheduler.hpp"
#include "wbwam/deploy/spsc_ring.hpp"
#include "wbwam/deploy/tracking_controller.hpp"

namespace wbwam::deploy {

/// `p.predict(state [1, 96], text, seed, chunk)` fills `chunk` with the [32, 96] un-normalized chunk.
template <class P>
concept StateChunkPredictor = requires(P& p, const Eigen::RowVectorXd& state, std::string_view text,
                                       std::uint64_t seed, Eigen::MatrixXd& chunk) {
  p.predict(state, text, seed, chunk);
};

using state_row = Eigen::Matrix<double, 1, 96>;

/// The layout's pose row of a robot state (see the file comment). Allocation-free; a non-finite
/// state or an invalid gravity direction throws (roll_pitch_from_gravity).
state_row state_row_of(const robot_state<double>& s);

template <StateChunkPredictor P>
class predictor_chunk_source {
 public:
  /// `tasks`: the instructions (at least one; an empty string is an instruction too); task 0 is
  /// active first. `max_chunks`: how many chunk ids task_of() remembers.
  predictor_chunk_source(P& predictor, std::vector<std::string> tasks, const robot_state<double>& initial,
                         std::uint64_t seed = 42, std::size_t max_chunks = 1 << 14);

  /// Control side: the latest robot state (lock-free; dropped when the ring is full, the newest
  /// of the ring is read anyway).
  void publish_state(const robot_state<double>& s) noexcept { states_.push(s); }
  /// Control side: the task whose instruction the next requests get.
  void set_task(int index) noexcept { task_.store(index, std::memory_order_release); }
  int task() const noexcept { return task_.load(std::memory_order_acquire); }
  const std::vector<std::string>& tasks() const { return tasks_; }
  /// The task of chunk `id` (−1 if unknown); valid once the chunk was delivered.
  int task_of(std::uint64_t id) const noexcept {
    return id < task_of_.size() ? task_of_[std::size_t(id)].load(std::memory_order_acquire) : -1;
  }

  /// Inference side (the ChunkSource call).
  void operator()(std::uint64_t id, chunk_buffer& out);

 private:
  P& predictor_;
  std::vector<std::string> tasks_;
  std::uint64_t seed_;
  spsc_ring<robot_state<double>, 8> states_;
  robot_state<double> state_;
  std::atomic<int> task_{0};
  std::vector<std::atomic<int>> task_of_;
  state_row row_;
  Eigen::MatrixXd chunk_;
};

}  // namespace wbwam::deploy

#include "wbwam/deploy/detail/predictor_chunk_source_impl.hpp"
