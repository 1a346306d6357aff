// SPDX-License-Identifier: BSD-3-Clause
// (h) After warm-up, the teacher-forced training step makes no heap allocation, whatever the
// per-sample choices (clean / noised conditioning branch, all / frame 0, samples without video). Two
// independent detectors, as in tests/masking: a counting global operator new (tests/support) and
// Eigen's EIGEN_RUNTIME_NO_MALLOC (any Eigen heap allocation asserts while disallowed).
#define EIGEN_RUNTIME_NO_MALLOC
#undef NDEBUG  // keep Eigen's malloc assertion live in Release builds
#include <gtest/gtest.h>

#include <Eigen/Core>

#include "alloc_counter.hpp"
#include "support.hpp"

using namespace wbwam;
using namespace wbwam::model;
using namespace wbwam::test::tf;

namespace {

/// Runs `body` with both detectors armed; returns the operator-new count.
template <class F>
long allocations_in(F&& body) {
  Eigen::internal::set_is_malloc_allowed(false);
  const long n = wbwam::test::allocations_during(body);
  Eigen::internal::set_is_malloc_allowed(true);
  return n;
}

mot_config small() {
  mot_config c = tiny_config();
  c.video_dim = 16;
  c.video_ffn = 24;
  c.action_dim = 12;
  c.action_ffn = 16;
  return c;
}

}  // namespace

TEST(TeacherForcingNoAlloc, DetectorWorks) {
  // A direct call of the replaceable operator (a new-expression may legally be elided).
  const long n = allocations_in([] {
    void* p = ::operator new(24);
    ::operator delete(p);
  });
  EXPECT_EQ(n, 1);
}

TEST(TeacherForcingNoAllocDeathTest, EigenDetectorIsArmed) {
  EXPECT_DEATH(
      {
        Eigen::internal::set_is_malloc_allowed(false);
        Eigen::VectorXf v(1000);
        v.setZero();
      },
      "");
}

TEST(TeacherForcingNoAlloc, TrainingStepAfterWarmup) {
  setup<float> s({true, true, false, true}, 100, video_grid{2, 2, 3}, 5, small());
  const auto tc = tf_on();
  pcg32 g(101);
  auto step = [&] {
    s.reg.zero_grad();
    return s.step(g, tc);
  };
  (void)step();  // warm-up
  // Count the kinds of samples the armed steps see: [all?][noised?] and no-video.
  int seen[2][2] = {{0, 0}, {0, 0}}, no_video = 0;
  double total = 0;
  const long n = allocations_in([&] {
    for (int k = 0; k < 8; ++k) {
      const auto r = step();
      total += r.total;
      for (const auto& d : r.draws) {
        if (!d.teacher_forced) {
          ++no_video;
          continue;
        }
        ++seen[d.access == action_video_access::all][d.cond_noised];
      }
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(std::isfinite(total));
  EXPECT_EQ(no_video, 8);
  for (auto& row : seen)
    for (int c : row) EXPECT_GT(c, 0) << "every kind of sample ran while armed";
}
