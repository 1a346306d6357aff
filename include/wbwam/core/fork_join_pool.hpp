// SPDX-License-Identifier: BSD-3-Clause
// A small persistent fork-join pool: `run(n, f)` calls f(0) … f(n − 1) at once, f(0) on the calling
// thread and f(k) on worker k, and returns when every call has. Used by the multi-core training step
// (model/training_step.hpp).
//
// Why std::thread and not OpenMP: wbwam is header-only, and OpenMP would make every user add
// -fopenmp (and link a runtime) to include the training step; a build without it would silently run
// single-threaded. Why a persistent pool: creating a std::thread allocates, so a step that started its
// threads every call would not be allocation-free; the pool's workers are made once (warm-up) and
// `run` only locks a mutex and signals condition variables: no allocation. The work split is the
// caller's (f(k) gets its own fixed share), so results never depend on scheduling.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "wbwam/config.hpp"

namespace wbwam {

class fork_join_pool {
 public:
  /// A pool of `participants` (≥ 1): the caller and participants − 1 worker threads.
  explicit fork_join_pool(unsigned participants) {
    WBWAM_CHECK(participants >= 1, "fork_join_pool: expected at least 1 participant, got ", participants);
    errors_.resize(participants);
    workers_.reserve(participants - 1);
    for (unsigned k = 1; k < participants; ++k) workers_.emplace_back([this, k] { work(k); });
  }
  fork_join_pool(const fork_join_pool&) = delete;
  fork_join_pool& operator=(const fork_join_pool&) = delete;
  ~fork_join_pool() {
    {
      std::lock_guard<std::mutex> lock(m_);
      stop_ = true;
    }
    start_.notify_all();
    for (auto& t : workers_) t.join();
  }

  /// The caller plus the workers.
  unsigned participants() const { return static_cast<unsigned>(workers_.size() + 1); }

  /// Calls f(k) for k in [0, n) concurrently (n ≤ participants()), f(0) on this thread; returns when
  /// all have returned. An exception of any call is rethrown here (the lowest k's) after all finished.
  template <class F>
  void run(unsigned n, F& f) {
    WBWAM_CHECK(n >= 1 && n <= participants(), "fork_join_pool::run: expected 1..", participants(),
                " calls, got ", n);
    if (n == 1) {
      f(0u);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(m_);
      fn_ = [](void* ctx, unsigned k) { (*static_cast<F*>(ctx))(k); };
      ctx_ = &f;
      active_ = n;
      pending_ = n - 1;
      ++generation_;
    }
    start_.notify_all();
    call(0);
    {
      std::unique_lock<std::mutex> lock(m_);
      done_.wait(lock, [this] { return pending_ == 0; });
    }
    for (unsigned k = 0; k < n; ++k)
      if (errors_[k]) {
        std::exception_ptr e = errors_[k];
        for (unsigned j = 0; j < n; ++j) errors_[j] = nullptr;
        std::rethrow_exception(e);
      }
  }

 private:
  void call(unsigned k) {
    try {
      fn_(ctx_, k);
    } catch (...) {
      errors_[k] = std::current_exception();
    }
  }

  void work(unsigned k) {
    unsigned long seen = 0;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(m_);
        start_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        if (k >= active_) continue;  // not needed in this run
      }
      call(k);
      bool last = false;
      {
        std::lock_guard<std::mutex> lock(m_);
        last = --pending_ == 0;
      }
      if (last) done_.notify_one();
    }
  }

  std::mutex m_;
  std::condition_variable start_, done_;
  void (*fn_)(void*, unsigned) = nullptr;
  void* ctx_ = nullptr;
  unsigned active_ = 0, pending_ = 0;
  unsigned long generation_ = 0;
  bool stop_ = false;
  std::vector<std::exception_ptr> errors_;
  std::vector<std::thread> workers_;
};

}  // namespace wbwam
