// SPDX-License-Identifier: BSD-3-Clause
// Implementation of deploy/chunk_scheduler.hpp.
#pragma once

#include <chrono>
#include <exception>

#include "wbwam/config.hpp"

namespace wbwam::deploy {

template <ChunkSource Source, Clock C>
chunk_scheduler<Source, C>::chunk_scheduler(Source& source, C& clock, const scheduler_config& config)
    : source_(source), clock_(clock), config_(config), delay_(config.stats_capacity),
      inference_(config.stats_capacity) {
  WBWAM_CHECK(config.execute_rows >= 1 && config.execute_rows <= chunk_horizon,
              "chunk_scheduler: expected 1 <= execute_rows <= ", chunk_horizon, ", got ", config.execute_rows);
  WBWAM_CHECK(config.max_hold_steps >= 0 && config.execute_rows + config.max_hold_steps <= chunk_horizon,
              "chunk_scheduler: expected execute_rows + max_hold_steps <= ", chunk_horizon, ", got ",
              config.execute_rows, " + ", config.max_hold_steps);
  WBWAM_CHECK(config.request_at_row >= 0 && config.request_at_row < config.execute_rows,
              "chunk_scheduler: expected 0 <= request_at_row < execute_rows, got ", config.request_at_row);
  WBWAM_CHECK(config.publish_period > 0, "chunk_scheduler: expected publish_period > 0");
  for (auto& b : buffers_) b.setZero();
}

template <ChunkSource Source, Clock C>
chunk_scheduler<Source, C>::~chunk_scheduler() {
  stop();
}

template <ChunkSource Source, Clock C>
int chunk_scheduler<Source, C>::free_buffer() const noexcept {
  for (int b = 0; b < pool; ++b)
    if (b != active_ && b != in_flight_ && b != pending_buffer_) return b;
  return -1;
}

template <ChunkSource Source, Clock C>
void chunk_scheduler<Source, C>::issue_request(double t) noexcept {
  if (request_outstanding_) return;
  const int b = free_buffer();
  if (b < 0) return;  // cannot happen with one request in flight (pool = 3)
  if (requests_.push({next_id_, b, t})) {
    in_flight_ = b;
    request_outstanding_ = true;
    ++next_id_;
    ++counters_.chunks_requested;
  }
}

template <ChunkSource Source, Clock C>
void chunk_scheduler<Source, C>::start(bool threaded) {
  issue_request(clock_.now());
  if (threaded) {
    stop_.store(false, std::memory_order_release);
    thread_ = std::thread([this] {
      while (!stop_.load(std::memory_order_acquire))
        if (!serve_one()) std::this_thread::sleep_for(std::chrono::microseconds(200));
    });
  }
}

template <ChunkSource Source, Clock C>
void chunk_scheduler<Source, C>::stop() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

template <ChunkSource Source, Clock C>
bool chunk_scheduler<Source, C>::serve_one() {
  request r{};
  if (!requests_.pop(r)) return false;
  chunk_buffer& out = buffers_[std::size_t(r.buffer)];
  const double t0 = clock_.now();
  bool ok = true;
  try {
    source_(r.id, out);
    ok = out.allFinite();
  } catch (const std::exception&) {
    ok = false;
  }
  const double t1 = clock_.now();
  while (!deliveries_.push({r.id, r.buffer, r.t_request, t1 - t0, ok})) std::this_thread::yield();
  served_.fetch_add(1, std::memory_order_release);
  return true;
}

template <ChunkSource Source, Clock C>
void chunk_scheduler<Source, C>::activate(const delivery& d, double t) noexcept {
  active_ = d.buffer;
  pending_buffer_ = -1;
  have_pending_ = false;
  active_id_ = d.id;
  row_ = 0;
  stale_ = 0;
  ++counters_.chunks_used;
  if (d.id > 1) {  // the first chunk is the warm-up call
    delay_.record(t - d.t_request);
    inference_.record(d.inference_time);
  }
}

template <ChunkSource Source, Clock C>
tick_result chunk_scheduler<Source, C>::tick() noexcept {
  const double t = clock_.now();
  delivery d{};
  while (deliveries_.pop(d)) {
    ++counters_.chunks_received;
    request_outstanding_ = false;
    in_flight_ = -1;
    if (!d.ok) {
      ++counters_.bad_chunks;
      if (!faulted_) ++counters_.faults;
      faulted_ = true;
      continue;
    }
    pending_ = d;
    pending_buffer_ = d.buffer;
    have_pending_ = true;
  }
  tick_result r;
  if (faulted_) {
    ++counters_.hold_steps;
    r.what = tick_result::kind::hold;
    return r;
  }
  if (active_ < 0 || row_ >= config_.execute_rows) {
    if (have_pending_) {
      activate(pending_, t);
      r.new_chunk = true;
    } else if (active_ < 0) {
      r.what = tick_result::kind::waiting;
      return r;
    }
  }
  if (row_ == config_.request_at_row) issue_request(t);  // the next chunk's request goes out at this row
  r.chunk = &buffers_[std::size_t(active_)];
  r.chunk_id = active_id_;
  if (row_ < config_.execute_rows) {
    r.what = tick_result::kind::row;
    r.row = row_++;
    ++counters_.rows_executed;
    return r;
  }
  // The next chunk is late: use the unexecuted rows, at most max_hold_steps of them.
  if (stale_ < config_.max_hold_steps) {
    r.what = tick_result::kind::stale;
    r.row = config_.execute_rows + stale_++;
    ++counters_.stale_steps;
    ++counters_.rows_executed;
    return r;
  }
  faulted_ = true;
  ++counters_.faults;
  ++counters_.hold_steps;
  r.what = tick_result::kind::hold;
  r.row = -1;
  return r;
}

template <ChunkSource Source, Clock C>
void chunk_scheduler<Source, C>::rearm() noexcept {
  if (!faulted_) return;
  faulted_ = false;
  active_ = -1;  // wait for (or use) the next good chunk
  row_ = 0;
  stale_ = 0;
  issue_request(clock_.now());
}

template <ChunkSource Source, Clock C>
scheduler_report chunk_scheduler<Source, C>::report() const {
  scheduler_report r = counters_;
  r.delay = delay_.summary();
  r.inference_time = inference_.summary();
  r.inference_ratio_p99 = r.inference_time.p99 / (config_.execute_rows * config_.publish_period);
  return r;
}

}  // namespace wbwam::deploy
