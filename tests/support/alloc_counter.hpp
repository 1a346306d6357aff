// SPDX-License-Identifier: BSD-3-Clause
// Counting global operator new for the no-allocation tests (link wbwam_test_alloc_counter).
#pragma once

#include <utility>

namespace wbwam::test {

/// Calls of any form of the global operator new (plain, array, aligned, nothrow) so far.
long allocation_count();
/// The same, made by the calling thread only (for the real-time threads of a multi-threaded loop).
long thread_allocation_count();

/// How many operator-new calls `f()` made.
template <class F>
long allocations_during(F&& f) {
  const long before = allocation_count();
  std::forward<F>(f)();
  return allocation_count() - before;
}

}  // namespace wbwam::test
