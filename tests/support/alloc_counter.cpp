// SPDX-License-Identifier: BSD-3-Clause
// Replacement global operator new/delete backed by malloc/free, counting every allocation. In its own
// translation unit so no call site sees the replacement and the matching delete together.
#include "alloc_counter.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> g_calls{0};
thread_local long t_calls = 0;  // constant-initialised: touching it allocates nothing

void* counted(std::size_t n) {
  g_calls.fetch_add(1, std::memory_order_relaxed);
  ++t_calls;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* counted_aligned(std::size_t n, std::align_val_t a) {
  g_calls.fetch_add(1, std::memory_order_relaxed);
  ++t_calls;
  const auto al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void* counted_nothrow(std::size_t n) noexcept {
  g_calls.fetch_add(1, std::memory_order_relaxed);
  ++t_calls;
  return std::malloc(n == 0 ? 1 : n);
}
}  // namespace

long wbwam::test::allocation_count() { return g_calls.load(std::memory_order_relaxed); }
long wbwam::test::thread_allocation_count() { return t_calls; }

void* operator new(std::size_t n) { return counted(n); }
void* operator new[](std::size_t n) { return counted(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return counted_nothrow(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return counted_nothrow(n); }
void* operator new(std::size_t n, std::align_val_t a) { return counted_aligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return counted_aligned(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
