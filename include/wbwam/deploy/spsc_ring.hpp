// SPDX-License-Identifier: BSD-3-Clause
// A bounded single-producer single-consumer lock-free ring: the hand-off between the inference,
// 50 Hz control and 500 Hz writer threads (ecosystem-reliability.md B1: no locks in the real-time
// paths). One thread calls push, one other thread calls pop; neither blocks nor allocates.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <type_traits>

namespace wbwam::deploy {

/// Capacity must be a power of two; the ring holds up to Capacity − 1 … Capacity items
/// (here exactly Capacity: head and tail are free-running counters).
template <class T, std::size_t Capacity>
class spsc_ring {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0, "spsc_ring: Capacity must be a power of two");
  static_assert(std::is_copy_assignable_v<T> && std::is_default_constructible_v<T>,
                "spsc_ring: T must be default-constructible and copy-assignable (fixed-size, no allocation)");

 public:
  static constexpr std::size_t capacity = Capacity;

  /// Producer: copies `value` in; false (nothing written) when the ring is full.
  bool push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ == Capacity) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ == Capacity) return false;
    }
    slots_[head & (Capacity - 1)] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Consumer: copies the oldest item out; false when the ring is empty.
  bool pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    out = slots_[tail & (Capacity - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Consumer: drains the ring, keeping only the newest item; false when it was empty.
  bool pop_latest(T& out) noexcept {
    bool any = false;
    while (pop(out)) any = true;
    return any;
  }

  /// Approximate (exact when called from one side while the other is idle).
  std::size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }

 private:
  alignas(64) std::atomic<std::size_t> head_{0};  // written by the producer
  alignas(64) std::size_t tail_cache_ = 0;        // producer's copy of tail
  alignas(64) std::atomic<std::size_t> tail_{0};  // written by the consumer
  alignas(64) std::size_t head_cache_ = 0;        // consumer's copy of head
  alignas(64) std::array<T, Capacity> slots_{};
};

}  // namespace wbwam::deploy
