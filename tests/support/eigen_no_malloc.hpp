// SPDX-License-Identifier: BSD-3-Clause
// Eigen's runtime heap guard, active in every build type. Include this FIRST in a test TU, before any
// Eigen or wbwam header: Eigen checks EIGEN_RUNTIME_NO_MALLOC with eigen_assert, which NDEBUG
// (Release) compiles out, so eigen_assert is routed to an exception here.
#pragma once

#include <stdexcept>

namespace wbwam::test {
struct eigen_assert_failure : std::logic_error {
  using std::logic_error::logic_error;
};
}  // namespace wbwam::test

#ifdef EIGEN_CORE_MODULE_H
#error "eigen_no_malloc.hpp must be included before any Eigen header"
#endif
#define EIGEN_RUNTIME_NO_MALLOC
#define eigen_assert(x) \
  if (!(x)) throw ::wbwam::test::eigen_assert_failure("eigen_assert failed: " #x)
#include <Eigen/Core>

namespace wbwam::test {
/// Runs f with Eigen heap allocation disallowed (an allocation throws eigen_assert_failure); the
/// guard is restored on every exit path.
template <class F>
void without_malloc(F&& f) {
  Eigen::internal::set_is_malloc_allowed(false);
  try {
    f();
  } catch (...) {
    Eigen::internal::set_is_malloc_allowed(true);
    throw;
  }
  Eigen::internal::set_is_malloc_allowed(true);
}
}  // namespace wbwam::test
