// SPDX-License-Identifier: BSD-3-Clause
// The hot calls allocate nothing after warm-up: loss assembly (path + masking + loss + gradient) for a
// [16, 32, 96] batch, the video loss, and the normalizer on chunks and tensors. Two independent
// detectors: a counting global operator new in this TU, and Eigen's EIGEN_RUNTIME_NO_MALLOC (any
// Eigen heap allocation asserts while disallowed).
#define EIGEN_RUNTIME_NO_MALLOC
#undef NDEBUG  // keep Eigen's malloc assertion live in Release builds
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <cstdlib>
#include <new>
#include <span>
#include <vector>

#include "../normalize/test_support.hpp"
#include "alloc_counter.hpp"
#include "masking_support.hpp"
#include "wbwam/backend/eigen.hpp"
#include "wbwam/backend/plain.hpp"
#include "wbwam/masking.hpp"
#include "wbwam/normalize/normalizer.hpp"


namespace {
using namespace wbwam;

/// Runs `body` once to warm up, then `reps` times with both detectors armed; returns the count.
template <class F>
long allocations_in(F&& body, int reps = 3) {
  body();
  Eigen::internal::set_is_malloc_allowed(false);
  const long n = wbwam::test::allocations_during([&] {
    for (int i = 0; i < reps; ++i) body();
  });
  Eigen::internal::set_is_malloc_allowed(true);
  return n;
}

TEST(NoAlloc, DetectorWorks) {
  // Direct calls of the replaceable operator (a new-expression may legally be elided).
  const long n = allocations_in([] {
    void* p = ::operator new(24);
    ::operator delete(p);
  });
  EXPECT_EQ(n, 3);  // one per repetition
}

TEST(NoAllocDeathTest, EigenDetectorIsArmed) {
  EXPECT_DEATH(
      {
        Eigen::internal::set_is_malloc_allowed(false);
        Eigen::VectorXd v(1000);
        v.setZero();
      },
      "");
}

template <TensorBackend Backend>
void loss_assembly_allocates_nothing() {
  using scalar = typename Backend::scalar;
  pcg32 g(1);
  const shape3 s{16, 32, 96};
  test::flow_batch<Backend> f(s, g, 0.0);
  // Reference masks: video+body+hand, video+hand and text+body samples, some with an episode end.
  std::vector<sample_annotation<g1_wuji_layout>> ann;
  for (index_t b = 0; b < 16; ++b) ann.push_back(g1_annotation(static_cast<g1_source>(b % 3), b % 4 == 0 ? 20 : 32));
  std::array<bool, 16> has_video{};
  typename Backend::tensor vid_v = Backend::make({16, 5, 64}), vid_u = Backend::make({16, 5, 64}),
                           vid_g = Backend::make({16, 5, 64});
  const reference_masking ref;
  masked_mean_masking per_sample;
  per_sample.reduction = masked_mean_reduction::per_sample;
  scalar sink(0);

  const long n = allocations_in([&] {
    build_action_mask<g1_wuji_layout, Backend>(f.m(f.mask), ann, has_video);
    f.make_path();
    ref.template prepare<Backend>(f.m(f.y0), f.m(f.y_sigma), f.m(f.u), f.c(f.mask));
    sink += ref.template loss<Backend>(f.c(f.v_hat), f.c(f.u), f.c(f.mask), std::span<const scalar>(f.w), f.m(f.grad));
    sink += per_sample.template loss<Backend>(f.c(f.v_hat), f.c(f.u), f.c(f.mask), std::span<const scalar>(f.w),
                                              f.m(f.grad));
    sink += no_masking{}.template loss<Backend>(f.c(f.v_hat), f.c(f.u), f.c(f.mask), std::span<const scalar>(f.w),
                                                f.m(f.grad));
    sink += video_loss<Backend>(Backend::view_of(std::as_const(vid_v)), Backend::view_of(std::as_const(vid_u)),
                                has_video, std::span<const scalar>(f.w), Backend::view_of(vid_g));
  });
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(is_finite(sink));
}

TEST(NoAlloc, LossAssemblyEigenBackend) { loss_assembly_allocates_nothing<eigen_backend<double>>(); }
TEST(NoAlloc, LossAssemblyEigenBackendFloat) { loss_assembly_allocates_nothing<eigen_backend<float>>(); }
TEST(NoAlloc, LossAssemblyPlainBackend) { loss_assembly_allocates_nothing<plain_backend<double>>(); }

TEST(NoAlloc, NormalizerCalls) {
  pcg32 g(2);
  const normalizer q(test::random_stats(norm_mode::q01_q99, 32, 72, g));
  const normalizer tail(test::random_stats(norm_mode::z_score_tail, 0, 72, g));
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> chunk(32, 96);
  for (index_t i = 0; i < chunk.size(); ++i) chunk.data()[i] = uniform(g, -2, 2);
  using EB = eigen_backend<double>;
  EB::tensor t = EB::make({16, 32, 96});
  t.data.setConstant(0.3);
  Eigen::Matrix<double, 29, 1> body = Eigen::Matrix<double, 29, 1>::Constant(0.1);
  const long n = allocations_in([&] {
    q.normalize(chunk);
    q.unnormalize(chunk);
    tail.normalize(chunk);
    tail.unnormalize(chunk);
    q.unnormalize_dims(chunk, 0, 29);
    q.unnormalize_row(chunk.row(5), 5, 29, 32);
    q.unnormalize_segment(body, 7, 0);
    q.normalize_tensor<EB>(EB::view_of(t));
    q.unnormalize_tensor<EB>(EB::view_of(t));
  });
  EXPECT_EQ(n, 0);
}

}  // namespace
