// SPDX-License-Identifier: BSD-3-Clause
// fk_loss_value_and_gradient allocates nothing once the model and the workspace exist: the global
// operator new is counted in this test binary, for the compile-time G1 (lane path) and the
// runtime model (scalar path).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <vector>

#include "wbwam/core/random.hpp"
#include "wbwam/io/urdf.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"

// The replacement operator new/delete below pair malloc with free; GCC cannot see that they are
// the replacements and warns about a mismatch at every inlined new/delete.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace {
std::atomic<long> allocations{0};
}

void* operator new(std::size_t n) {
  ++allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

template <class Model>
void expect_no_allocation(const Model& model) {
  constexpr int B = 2, T = 6, D = 96;
  wbwam::pcg32 g(5u, 6u);
  wbwam::normalization_stats s;
  s.mode = wbwam::norm_mode::q01_q99;
  s.dim = 72;
  s.q01 = wbwam::normalization_stats::table::Constant(1, 72, -0.4);
  s.q99 = wbwam::normalization_stats::table::Constant(1, 72, 0.5);
  const wbwam::fk_loss_model<Model> loss(model, wbwam::normalizer(s));
  wbwam::fk_loss_data<Model> data(loss, B, T);
  std::vector<double> v(B * T * D), y(B * T * D), target(B * T * 29), grad(B * T * D), sigma{0.3, 0.6}, w{1.0, 0.5};
  for (auto& x : v) x = wbwam::normal(g, 0, 0.3);
  for (auto& x : y) x = wbwam::normal(g, 0, 0.3);
  for (auto& x : target) x = wbwam::uniform(g, -0.2, 0.2);
  std::vector<std::uint8_t> dim_pad(B * T * D, 0), step_pad(B * T, 0);
  dim_pad[7] = 1;
  step_pad[3] = 1;
  wbwam::fk_loss_batch<double> batch{B, T, D, v.data(), y.data(), sigma.data(), target.data(), dim_pad.data(),
                                     step_pad.data(), w.data(), nullptr};
  const long before = allocations.load();
  const auto r = wbwam::fk_loss_value_and_gradient(loss, data, batch, grad.data());
  const auto r2 = wbwam::fk_loss_value_and_gradient(loss, data, batch, nullptr);
  const long after = allocations.load();
  EXPECT_EQ(after - before, 0);
  EXPECT_GT(r.loss, 0.0);
  EXPECT_EQ(r.loss, r2.loss);
}

TEST(FkLossNoAlloc, CompiledG1) { expect_no_allocation(wbwam::robots::g1_29dof_rev_1_0<double>()); }

TEST(FkLossNoAlloc, RuntimeModel) {
  expect_no_allocation(wbwam::build_model<double>(
      wbwam::load_urdf_file(std::string(WBWAM_DATA_DIR) + "/robots/g1/g1_29dof_rev_1_0.urdf")));
}

TEST(FkLossNoAlloc, TheCounterWorks) {
  const long before = allocations.load();
  std::vector<int> v(10);
  v[3] = 1;
  EXPECT_EQ(v[3], 1);
  EXPECT_GE(allocations.load() - before, 1);
}

}  // namespace
