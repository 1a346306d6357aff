// SPDX-License-Identifier: BSD-3-Clause
// integrate() allocates nothing once the workspace exists: Eigen's runtime malloc guard and a
// counting global operator new both watch a 20-step Euler run (and RK4, masked, lock-step, plain).
#include <atomic>

// Eigen allocates with std::malloc (not operator new), so its own guard is the one that sees it:
// EIGEN_RUNTIME_NO_MALLOC makes every Eigen heap allocation check set_is_malloc_allowed through
// eigen_assert, which is redefined here to count failures instead of compiling out under NDEBUG.
namespace {
std::atomic<long> eigen_assert_failures{0};
}  // namespace
// clang-format off
#define EIGEN_RUNTIME_NO_MALLOC
#define eigen_assert(x) ((x) ? (void)0 : (void)eigen_assert_failures.fetch_add(1))
#include <Eigen/Core>  // first, so the two macros above apply to every Eigen header
// clang-format on

#include <gtest/gtest.h>

#include <cstdlib>
#include <new>

#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "alloc_counter.hpp"
#include "wbwam/flow/integrate.hpp"


namespace {

using E = wbwam::eigen_backend<double>;
using P = wbwam::plain_backend<double>;

/// v = -x (the trivial field of the benchmark).
struct decay_field {
  void operator()(E::const_view x, double, E::view v) const { v.as_matrix().noalias() = -x.as_matrix(); }
  void operator()(P::const_view x, double, P::view v) const {
    for (wbwam::index_t i = 0; i < x.shape.size(); ++i) v.data[i] = -x.data[i];
  }
};

/// Runs `fn` once to warm up, then again with Eigen's malloc guard on; returns the operator-new count of the second
/// run.
template <class Fn>
long allocations_after_warm_up(Fn&& fn) {
  fn();
  Eigen::internal::set_is_malloc_allowed(false);
  const long before = wbwam::test::allocation_count() + eigen_assert_failures.load();
  fn();
  const long after = wbwam::test::allocation_count() + eigen_assert_failures.load();
  Eigen::internal::set_is_malloc_allowed(true);
  return after - before;
}

TEST(no_alloc, both_counters_are_live) {
  // Both counters work in this binary, so a zero below means something.
  // (A direct operator-new call: unlike a new-expression or std::allocator, it may not be elided.)
  const long before = wbwam::test::allocation_count();
  void* p = ::operator new(80);
  static_cast<volatile char*>(p)[0] = 1;
  ::operator delete(p);
  EXPECT_EQ(wbwam::test::allocation_count() - before, 1);
  EXPECT_EQ(allocations_after_warm_up([] {
              Eigen::VectorXd v(100);
              v.setZero();
            }),
            1);
}

TEST(no_alloc, euler_20_steps_eigen) {
  const wbwam::shape3 s{16, 32, 96};
  auto x = E::make(s);
  wbwam::ode_workspace<E> ws(s);
  const wbwam::shifted_schedule schedule(20);
  EXPECT_EQ(allocations_after_warm_up([&] {
              wbwam::fill_standard_normal<E>(E::view_of(x), 1);
              wbwam::integrate(decay_field{}, schedule, wbwam::euler{}, ws, E::view_of(x));
            }),
            0);
  // The result is the Euler product prod_k (1 + (sigma_{k+1} - sigma_k) * -1) applied to the noise.
  double factor = 1.0;
  for (std::size_t k = 0; k < 20; ++k) factor *= 1.0 - (schedule.sigma(k + 1) - schedule.sigma(k));
  auto noise = E::make(s);
  wbwam::fill_standard_normal<E>(E::view_of(noise), 1);
  EXPECT_LT((x.data - factor * noise.data).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(no_alloc, rk4_masked_and_lockstep_eigen) {
  const wbwam::shape3 s{1, 32, 96};
  auto x = E::make(s), xa = E::make(s), mask = E::make(s);
  E::fill(E::view_of(mask), 1.0);
  mask.data.rightCols(24).setZero();
  wbwam::ode_workspace<E> ws(s), wa(s);
  const wbwam::shifted_schedule schedule(20);
  const E::const_view m = E::view_of(std::as_const(mask));
  EXPECT_EQ(allocations_after_warm_up([&] {
              wbwam::integrate(decay_field{}, schedule, wbwam::rk4{}, ws, E::view_of(x), m);
              wbwam::integrate_lockstep(
                  [](E::const_view a, double, E::const_view b, double, E::view va, E::view vb) {
                    va.as_matrix().noalias() = -a.as_matrix();
                    vb.as_matrix().noalias() = -b.as_matrix();
                  },
                  schedule, schedule, wbwam::heun{}, ws, wa, E::view_of(x), E::view_of(xa), m);
            }),
            0);
}

TEST(no_alloc, euler_20_steps_plain) {
  const wbwam::shape3 s{1, 32, 96};
  auto x = P::make(s);
  wbwam::ode_workspace<P> ws(s);
  const wbwam::shifted_schedule schedule(20);
  EXPECT_EQ(
      allocations_after_warm_up([&] { wbwam::integrate(decay_field{}, schedule, wbwam::euler{}, ws, P::view_of(x)); }),
      0);
}

}  // namespace
