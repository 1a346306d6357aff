// SPDX-License-Identifier: BSD-3-Clause
// The inference engine owns its workspaces: after the first call of every mode at a shape, a call of
// any mode, in any order, makes no operator-new call and no Eigen heap allocation (the ODE registers,
// the schedules, the network workspaces, the action caches and their packed K/V are all reused).
#include "eigen_no_malloc.hpp"  // first: it defines eigen_assert for every Eigen header
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "tiny_mot.hpp"
#include "wbwam/model/inference.hpp"

using namespace wbwam;
using namespace wbwam::model;
using test::allocations_during;
using test::without_malloc;

namespace {
matrix<float> rnd(pcg32& g, index_t r, index_t c) {
  matrix<float> m(r, c);
  for (index_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(standard_normal(g));
  return m;
}
constexpr inference_mode modes[] = {inference_mode::first_frame, inference_mode::no_video, inference_mode::idm,
                                    inference_mode::video_rollout};

struct fixture {
  nn::parameter_registry<float> reg;
  mot<float> net;
  video_grid grid{3, 2, 3};
  matrix<float> frame0, text, proprio, mask;
  fixture() : net(reg, test::tiny_mot_config(5)) {
    pcg32 g(31);
    for (auto& p : reg) nn::init_normal(p, g, 0.3);
    frame0 = rnd(g, 6, 3);
    text = rnd(g, 4, 7);
    proprio = rnd(g, 1, 5);
    mask = matrix<float>::Ones(6, 5);
    mask.col(4).setZero();
  }
  inference_inputs<float> inputs(bool masked) const {
    return {frame0, grid, text, proprio, 6, masked ? &mask : nullptr};
  }
};

// Warm every mode up once, then every mode again (twice, in two orders): no allocation at all. One
// result object per mode (first_frame and no_video return an empty result.video, so a result shared
// with idm would have its video reallocated; that buffer is the caller's, the engine's are reused).
template <class Engine, class Run>
void expect_no_allocation_after_warm_up(Engine& eng, Run&& run) {
  inference_result<float> r[4];
  for (const bool masked : {false, true})
    for (int i = 0; i < 4; ++i) run(eng, modes[i], masked, r[i]);
  for (int round = 0; round < 2; ++round)
    for (int j = 0; j < 4; ++j) {
      const int i = round == 0 ? j : 3 - j;
      const auto mode = modes[i];
      for (const bool masked : {false, true}) {
        long n = -1;
        EXPECT_NO_THROW(without_malloc([&] { n = allocations_during([&] { run(eng, mode, masked, r[i]); }); }))
            << "mode " << int(mode);
        EXPECT_EQ(n, 0) << "mode " << int(mode) << (masked ? " masked" : "");
      }
    }
}
}  // namespace

TEST(InferenceNoAlloc, CounterSeesAllocations) {
  std::vector<int> kept;  // outlives the lambda, so the compiler may not elide its allocation
  EXPECT_GT(allocations_during([&] { kept.resize(10); }), 0);
  fixture f;
  inference_engine<float> eng(f.net);
  inference_result<float> r;
  // The first call at a shape does allocate (so the zero counts below are not vacuous).
  EXPECT_GT(allocations_during([&] { eng.run(inference_mode::idm, f.inputs(false), inference_options{}, r); }), 0);
}

TEST(InferenceNoAlloc, DefaultEngineEveryModeSecondCall) {
  fixture f;
  inference_engine<float> eng(f.net);
  inference_options o;
  o.action_steps = 5;
  o.video_steps = 4;
  expect_no_allocation_after_warm_up(eng, [&](auto& e, inference_mode mode, bool masked, inference_result<float>& r) {
    e.run(mode, f.inputs(masked), o, r);
  });
}

TEST(InferenceNoAlloc, Rk4OnLinearSchedulesEveryModeSecondCall) {
  fixture f;
  inference_engine<float, rk4> eng(f.net);
  const linear_schedule sa(3), sv(3);
  expect_no_allocation_after_warm_up(eng, [&](auto& e, inference_mode mode, bool masked, inference_result<float>& r) {
    e.run(mode, f.inputs(masked), sa, sv, 9, r);
  });
}
