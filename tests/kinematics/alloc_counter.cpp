// SPDX-License-Identifier: BSD-3-Clause
// A counting replacement of the global operator new for no_malloc_test.cpp (own translation unit,
// so the compiler never sees the replacement and a matching call site together).
#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> calls{0};
}

long operator_new_calls() { return calls.load(std::memory_order_relaxed); }

void* operator new(std::size_t n) {
  calls.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
