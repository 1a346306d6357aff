// SPDX-License-Identifier: BSD-3-Clause
// The chunk scheduler (flow-matching.md §b.4, deploy.yaml: num_inference_steps 20, seed 42,
// action_publish_rate_hz 20, execute_chunk_steps 20, chunk_schedule sequential, max_chunk_hold_steps 10):
// a chunk source runs on its own inference thread; the 20 Hz control side executes the first 20 of
// each chunk's 32 rows, then switches to the next chunk. If the next chunk is late the current one
// is held — its unexecuted rows 20, 21, … are used — for at most 10 steps; after that the scheduler
// holds the last row and raises a latched fault (hand it to command_writer::raise_fault).
// Request-to-use delay is measured at the tick that consumes a chunk's first row; the first chunk
// (the warm-up call) is excluded from the delay and inference-time statistics.
// The control side (tick) neither allocates nor locks: chunks travel through SPSC rings of buffer
// indices into a pool allocated at construction.
#pragma once

#include <array>
#include <atomic>
#include <concepts>
#include <cstdint>
#include <thread>

#include <Eigen/Core>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/deploy/clock.hpp"
#include "wbwam/deploy/motion_bridge.hpp"
#include "wbwam/deploy/spsc_ring.hpp"
#include "wbwam/deploy/timing_stats.hpp"
#include "wbwam/flow/integrate.hpp"
#include "wbwam/flow/schedule.hpp"
#include "wbwam/flow/solver.hpp"

namespace wbwam::deploy {

/// One [32, 96] chunk, float, row-major (the network's output layout).
using chunk_buffer = Eigen::Matrix<float, chunk_horizon, 96, Eigen::RowMajor>;

/// A chunk source: `src(request_id, out)` fills `out` with the next chunk (it may block for the
/// inference time; it runs on the inference thread and may allocate). Throwing or writing a
/// non-finite value makes the chunk bad (a scheduler fault).
template <class S>
concept ChunkSource = requires(S& s, std::uint64_t id, chunk_buffer& out) { s(id, out); };

/// Any velocity field over eigen_backend<float> as a chunk source: fixed-seed noise (the same on
/// every call, §b.4 "fixed noise on each call"), `steps` Euler steps on the shifted schedule
/// (shift 5, §b.1), then `post(out)` (e.g. un-normalize). The field captures its observation.
template <class Field, class Post = void (*)(chunk_buffer&)>
class flow_chunk_source {
 public:
  using B = eigen_backend<float>;
  explicit flow_chunk_source(Field field, Post post = [](chunk_buffer&) {}, std::size_t steps = 20,
                             double shift = 5.0, std::uint64_t seed = 42)
      : field_(std::move(field)), post_(std::move(post)), schedule_(steps, shift), seed_(seed),
        workspace_(shape3{1, chunk_horizon, 96}) {}
  void operator()(std::uint64_t /*request_id*/, chunk_buffer& out) {
    const auto x = B::map(out.data(), shape3{1, chunk_horizon, 96});
    fill_standard_normal<B>(x, seed_);
    integrate(field_, schedule_, euler{}, workspace_, x);
    post_(out);
  }

 private:
  Field field_;
  Post post_;
  shifted_schedule schedule_;
  std::uint64_t seed_;
  ode_workspace<B> workspace_;
};

struct scheduler_config {
  int execute_rows = executed_rows;  ///< 20 rows per chunk at 20 Hz
  int max_hold_steps = 10;           ///< stale-chunk rows allowed past execute_rows
  int request_at_row = 0;            ///< the active chunk's row at which the next chunk is requested
  double publish_period = 0.05;      ///< 20 Hz (the inference budget is execute_rows · publish_period = 1 s)
  std::size_t stats_capacity = 4096;
};

/// What tick() decided.
struct tick_result {
  enum class kind {
    waiting,  ///< no chunk yet (start-up): keep the initial command
    row,      ///< execute row `row` of the current chunk
    stale,    ///< the next chunk is late: execute unexecuted row `row` of the current one
    hold,     ///< fault: hold the last command
  };
  kind what = kind::waiting;
  const chunk_buffer* chunk = nullptr;
  int row = -1;
  std::uint64_t chunk_id = 0;
  bool new_chunk = false;  ///< this tick switched to a new chunk (re-run the bridge)
};

/// Statistics reported at the end.
struct scheduler_report {
  std::uint64_t chunks_requested = 0, chunks_received = 0, chunks_used = 0, bad_chunks = 0;
  std::uint64_t rows_executed = 0, stale_steps = 0, hold_steps = 0, faults = 0;
  percentiles delay;           ///< request → first row consumed [s], warm-up excluded
  percentiles inference_time;  ///< source call [s], warm-up excluded
  double inference_ratio_p99 = 0;  ///< inference_time.p99 / (execute_rows · publish_period)
};

template <ChunkSource Source, Clock C>
class chunk_scheduler {
 public:
  chunk_scheduler(Source& source, C& clock, const scheduler_config& config = {});
  ~chunk_scheduler();
  chunk_scheduler(const chunk_scheduler&) = delete;
  chunk_scheduler& operator=(const chunk_scheduler&) = delete;

  /// Requests the first chunk; with `threaded`, starts the inference thread (else call serve_one()).
  void start(bool threaded = true);
  void stop();
  /// Inference side: serves one pending request (runs the source); false when none was pending.
  bool serve_one();
  /// Control side, once per publish period.
  tick_result tick() noexcept;
  /// Clears a latched fault; the next chunk (already received or requested now) is used next.
  void rearm() noexcept;
  bool faulted() const noexcept { return faulted_; }
  scheduler_report report() const;

 private:
  struct request {
    std::uint64_t id;
    int buffer;
    double t_request;
  };
  struct delivery {
    std::uint64_t id;
    int buffer;
    double t_request;
    double inference_time;
    bool ok;
  };
  static constexpr int pool = 3;
  void issue_request(double t) noexcept;
  int free_buffer() const noexcept;
  void activate(const delivery& d, double t) noexcept;

  Source& source_;
  C& clock_;
  scheduler_config config_;
  std::array<chunk_buffer, pool> buffers_;
  spsc_ring<request, 4> requests_;
  spsc_ring<delivery, 4> deliveries_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  // control-side state
  int active_ = -1, in_flight_ = -1, pending_buffer_ = -1;
  delivery pending_{};
  bool have_pending_ = false, request_outstanding_ = false, faulted_ = false;
  std::uint64_t active_id_ = 0, next_id_ = 1;
  int row_ = 0, stale_ = 0;
  sample_series delay_, inference_;
  scheduler_report counters_;
  std::atomic<std::uint64_t> served_{0};
};

}  // namespace wbwam::deploy

#include "wbwam/deploy/detail/chunk_scheduler_impl.hpp"
