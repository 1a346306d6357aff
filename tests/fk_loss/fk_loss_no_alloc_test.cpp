// SPDX-License-Identifier: BSD-3-Clause
// fk_loss_value_and_gradient allocates nothing once the model and the workspace exist: the global
// operator new is counted (tests/support/alloc_counter), for the compile-time G1 (lane path) and the
// runtime model (scalar path).
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <string_view>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <vector>

#include "alloc_counter.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/io/urdf.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"
#include "wbwam/robots/wuji_hand_left.hpp"

namespace {

template <class Model, class Links = wbwam::g1_fk_loss_links>
void expect_no_allocation(const Model& model) {
  constexpr int J = int(Links::joints.size());
  constexpr int B = 2, T = 6, D = 96;
  wbwam::pcg32 g(5u, 6u);
  wbwam::normalization_stats s;
  s.mode = wbwam::norm_mode::q01_q99;
  s.dim = 72;
  s.q01 = wbwam::normalization_stats::table::Constant(1, 72, -0.4);
  s.q99 = wbwam::normalization_stats::table::Constant(1, 72, 0.5);
  const wbwam::fk_loss_model<Model, Links> loss(model, wbwam::normalizer(s));
  wbwam::fk_loss_data<Model, Links> data(loss, B, T);
  std::vector<double> v(B * T * D), y(B * T * D), target(B * T * J), grad(B * T * D), sigma{0.3, 0.6}, w{1.0, 0.5};
  for (auto& x : v) x = wbwam::normal(g, 0, 0.3);
  for (auto& x : y) x = wbwam::normal(g, 0, 0.3);
  for (auto& x : target) x = wbwam::uniform(g, -0.2, 0.2);
  std::vector<std::uint8_t> dim_pad(B * T * D, 0), step_pad(B * T, 0);
  dim_pad[7] = 1;
  step_pad[3] = 1;
  wbwam::fk_loss_batch<double> batch{B, T, D, v.data(), y.data(), sigma.data(), target.data(), dim_pad.data(),
                                     step_pad.data(), w.data(), nullptr};
  const long before = wbwam::test::allocation_count();
  const auto r = wbwam::fk_loss_value_and_gradient(loss, data, batch, grad.data());
  const auto r2 = wbwam::fk_loss_value_and_gradient(loss, data, batch, nullptr);
  const long after = wbwam::test::allocation_count();
  EXPECT_EQ(after - before, 0);
  EXPECT_GT(r.loss, 0.0);
  EXPECT_EQ(r.loss, r2.loss);
}

TEST(FkLossNoAlloc, CompiledG1) { expect_no_allocation(wbwam::robots::g1_29dof_rev_1_0<double>()); }

/// Another link set (the Wuji left hand's fingertips, dims 32..51): the same allocation-free calls.
struct wuji_left_tips {
  static constexpr std::string_view root_link = "left_palm_link";
  static constexpr std::size_t action_offset = 32;
  static constexpr std::array<std::string_view, 20> joints = [] {
    std::array<std::string_view, 20> a{};
    for (std::size_t i = 0; i < 20; ++i) a[i] = wbwam::robots::wuji_hand_left_spec::joints[i].name;
    return a;
  }();
  static constexpr std::array<std::string_view, 2> links{"left_finger1_tip_link", "left_finger3_tip_link"};
  static constexpr std::array<std::size_t, 2> link_groups{0, 0};
  static constexpr std::array<std::string_view, 1> group_names{"tips"};
  static constexpr std::array<double, 20> default_joint_zero{};
};

TEST(FkLossNoAlloc, CompiledHandWithAnotherLinkSet) {
  expect_no_allocation<wbwam::robots::wuji_hand_left<double>, wuji_left_tips>(wbwam::robots::wuji_hand_left<double>());
}

TEST(FkLossNoAlloc, RuntimeModel) {
  expect_no_allocation(wbwam::build_model<double>(
      wbwam::load_urdf_file(std::string(WBWAM_DATA_DIR) + "/robots/g1/g1_29dof_rev_1_0.urdf")));
}

TEST(FkLossNoAlloc, TheCounterWorks) {
  // A direct operator-new call: unlike a new-expression or std::allocator, it may not be elided.
  const long before = wbwam::test::allocation_count();
  void* p = ::operator new(40);
  static_cast<volatile char*>(p)[0] = 1;
  ::operator delete(p);
  EXPECT_EQ(wbwam::test::allocation_count() - before, 1);
}

}  // namespace
