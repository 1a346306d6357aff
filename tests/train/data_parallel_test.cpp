// SPDX-License-Identifier: BSD-3-Clause
// The single-process parts of data-parallel training (train/data_parallel.hpp): the draw skip that
// lets a rank's shard get the draws it gets in the whole batch, the shard arithmetic, the error
// agreement with one rank, and the refusal to run single-process inside a multi-process launch. The
// multi-rank behaviour is tested under mpirun (mpi_trainer_test.cpp).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "../model_teacher_forcing/support.hpp"
#include "error_of.hpp"
#include "wbwam/train/data_parallel.hpp"
#include "wbwam/train/trainer.hpp"

namespace {

using namespace wbwam;
using wbwam::test::error_of;

// A batch of 5 samples with and without video; for every split point k, the step on samples [k, 5)
// with the generator advanced by skip_training_draws(samples [0, k)) draws exactly what the whole
// batch's step draws for them, and the whole batch's gradient is the size-weighted mean of the two
// parts' (the step's loss is a mean over the batch): B·∇L = k·∇L[0,k) + (B−k)·∇L[k,B).
void check_split(const model::training_config& tc) {
  test::tf::setup<double> s({true, false, true, true, false});
  const std::size_t n = s.samples.size();
  const std::span<const model::training_sample<double>> all(s.samples);
  const std::uint64_t seed = 17;
  for (std::uint64_t attempt = 0; attempt < 3; ++attempt) {
    s.reg.zero_grad();
    pcg32 g_full(seed + attempt);
    const auto full = model::mot_training_step(s.net, s.ws, all, s.sampler, s.sampler, s.weight, g_full, tc);
    const std::vector<model::sample_draws> full_draws(full.draws.begin(), full.draws.end());
    const auto full_grads = s.grads();
    for (std::size_t k = 1; k < n; ++k) {
      SCOPED_TRACE("split at " + std::to_string(k) + ", seed " + std::to_string(seed + attempt));
      s.reg.zero_grad();
      pcg32 g_head(seed + attempt);
      const auto head = model::mot_training_step(s.net, s.ws, all.first(k), s.sampler, s.sampler, s.weight, g_head, tc);
      const double head_total = head.total;
      const auto head_grads = s.grads();
      pcg32 g_tail(seed + attempt);
      train::skip_training_draws<double>(all.first(k), s.sampler, s.sampler, g_tail, tc);
      EXPECT_TRUE(g_tail == g_head) << "the skip leaves the generator where the head's step leaves it";
      s.reg.zero_grad();
      const auto tail = model::mot_training_step(s.net, s.ws, all.subspan(k), s.sampler, s.sampler, s.weight, g_tail, tc);
      for (std::size_t b = k; b < n; ++b) {
        const auto &x = tail.draws[b - k], &y = full_draws[b];
        EXPECT_EQ(x.sigma_video, y.sigma_video) << "sample " << b;
        EXPECT_EQ(x.sigma_action, y.sigma_action) << "sample " << b;
        EXPECT_EQ(x.access, y.access) << "sample " << b;
        EXPECT_EQ(x.cond_noised, y.cond_noised) << "sample " << b;
        EXPECT_EQ(x.sigma_cond, y.sigma_cond) << "sample " << b;
      }
      const auto tail_grads = s.grads();
      const double kb = static_cast<double>(k), rb = static_cast<double>(n - k), nb = static_cast<double>(n);
      EXPECT_NEAR(full.total, (kb * head_total + rb * tail.total) / nb, 1e-12 * std::abs(full.total));
      double worst = 0, scale = 0;
      for (std::size_t i = 0; i < full_grads.size(); ++i) {
        worst = std::max(worst, (full_grads[i] - (kb * head_grads[i] + rb * tail_grads[i]) / nb).cwiseAbs().maxCoeff());
        scale = std::max(scale, full_grads[i].cwiseAbs().maxCoeff());
      }
      EXPECT_LE(worst, 1e-12 * scale) << "gradients: max |difference| " << worst << " of max |g| " << scale;
    }
  }
}

TEST(TrainDataParallel, SkipDrawsSplitsTheBatchTeacherForced) {
  check_split(test::tf::tf_on(0.5, 0.5));  // the released configuration: noised / clean branches, all / frame 0
}

TEST(TrainDataParallel, SkipDrawsSplitsTheBatchJointStep) {
  check_split(model::training_config::legacy_joint());  // the access choice without a conditioning branch
}

TEST(TrainDataParallel, SkipDrawsRefusesBadProbabilities) {
  test::tf::setup<double> s({true});
  model::training_config tc = test::tf::tf_on();
  tc.p_all_video = 1.5;
  pcg32 g(1);
  EXPECT_EQ(error_of([&] {
              train::skip_training_draws<double>(std::span<const model::training_sample<double>>(s.samples),
                                                 s.sampler, s.sampler, g, tc);
            }),
            "wbwam: skip_training_draws: expected p_all_video in [0, 1], got 1.5");
}

TEST(TrainDataParallel, Shards) {
  const auto a = train::shard_of(16, 0, 2), b = train::shard_of(16, 1, 2), c = train::shard_of(12, 2, 3);
  EXPECT_EQ(a.begin, 0u);
  EXPECT_EQ(a.size, 8u);
  EXPECT_EQ(b.begin, 8u);
  EXPECT_EQ(b.size, 8u);
  EXPECT_EQ(c.begin, 8u);
  EXPECT_EQ(c.size, 4u);
  EXPECT_EQ(error_of([] { (void)train::shard_of(10, 0, 4); }),
            "wbwam: data-parallel training: the global batch (batch_size 10) does not divide into 4 ranks; choose a "
            "batch_size that is a multiple of the number of ranks");
  EXPECT_EQ(error_of([] { (void)train::shard_of(8, 2, 2); }),
            "wbwam: data-parallel shard: expected 0 <= rank < world, got rank 2 of 2");
}

TEST(TrainDataParallel, SingleProcessCommunicator) {
  static_assert(train::Communicator<train::single_process_communicator>);
  train::single_process_communicator one;
  const train::communicator_ref ref(one), none;
  EXPECT_TRUE(static_cast<bool>(ref));
  EXPECT_FALSE(static_cast<bool>(none));
  EXPECT_EQ(ref.rank(), 0);
  EXPECT_EQ(ref.size(), 1);
  EXPECT_EQ(none.size(), 1);
  std::vector<double> x{1.5, -2};
  ref.all_reduce_sum(std::span<double>(x));  // the sum over one rank
  EXPECT_EQ(x, (std::vector<double>{1.5, -2}));
  const std::uint64_t big = 0xfedcba9876543210ULL;
  EXPECT_EQ(train::all_gather(ref, big), std::vector<std::uint64_t>{big});  // exact through the doubles
  // With one rank, agree is the call itself: its error unchanged.
  EXPECT_EQ(error_of([&] { train::agree(ref, "what", [] { WBWAM_CHECK(false, "the original"); }); }), "wbwam: the original");
  int calls = 0;
  train::agree(ref, "what", [&] { ++calls; });
  EXPECT_EQ(calls, 1);
  // FNV-1a 64 of "a" (the published test vector).
  EXPECT_EQ(train::fnv1a64("a", 1), 0xaf63dc4c8601ec8cULL);
}

// A test episode set for a trainer: 2 episodes of 40 rows.
std::vector<data::episode> two_episodes() {
  std::vector<data::episode> out;
  for (int e = 0; e < 2; ++e) {
    data::episode ep;
    ep.name = "dp/" + std::to_string(e);
    ep.source = "robot";
    ep.text = e ? "wave" : "squat";
    ep.fps = 20;
    ep.rows = data::episode::table::Zero(40, data::row_dim);
    ep.mask = data::episode::mask_table::Zero(40, data::row_dim);
    for (index_t t = 0; t < 40; ++t)
      for (index_t d = 0; d < 72; ++d) {
        ep.rows(t, d) = static_cast<float>(0.2 * std::sin(0.1 * double(t) + 0.3 * double(d) + e));
        ep.mask(t, d) = 1;
      }
    out.push_back(std::move(ep));
  }
  return out;
}

TEST(TrainDataParallel, RefusesToRunAloneInsideAMultiProcessLaunch) {
  ::setenv("OMPI_COMM_WORLD_SIZE", "2", 1);
  ::setenv("OMPI_COMM_WORLD_RANK", "1", 1);
  const train::launch_info w = train::launcher_world();
  EXPECT_EQ(w.size, 2);
  EXPECT_EQ(w.rank, 1);
  const std::string e = error_of([] { train::check_single_process_launch("trainer"); });
  EXPECT_NE(e.find("trainer: this process is rank 1 of 2 of a multi-process launch (OMPI_COMM_WORLD_SIZE=2), but "
                   "runs single-process"),
            std::string::npos)
      << e;
#if !defined(WBWAM_HAS_MPI)
  EXPECT_NE(e.find("this program was built without MPI, so data-parallel training is off"), std::string::npos) << e;
#endif
  train::stage_config c = train::reference_stage_config(train::stage_kind::midtrain);
  c.steps = 2;
  c.batch_size = 2;
  c.sources = {{"robot", 1.0}};
  model::mot_config m = test::tiny_mot_config(96);
  m.proprio_dim = 96;
  const std::string dir = (std::filesystem::temp_directory_path() / "wbwam_dp_test_alone").string();
  train::trainer_options o;
  o.progress = nullptr;
  const std::string t = error_of([&] { train::trainer<float> tr(c, m, two_episodes(), dir, o); });
  EXPECT_NE(t.find("trainer: this process is rank 1 of 2"), std::string::npos) << t;
  // An explicit single-process communicator is a deliberate choice: accepted.
  train::single_process_communicator one;
  o.data_parallel = one;
  train::trainer<float> tr(c, m, two_episodes(), dir, o);
  EXPECT_EQ(tr.run(1), 1);
  ::unsetenv("OMPI_COMM_WORLD_SIZE");
  ::unsetenv("OMPI_COMM_WORLD_RANK");
  EXPECT_EQ(train::launcher_world().size, 1);
  EXPECT_NO_THROW(train::check_single_process_launch("trainer"));
  // The checkpoint names the number of ranks that wrote it.
  tr.save_checkpoint(dir + "/one.safetensors");
  const auto info = train::read_training_checkpoint_info(io::safetensors_file::read(dir + "/one.safetensors"),
                                                         g1_wuji_layout::name);
  EXPECT_EQ(info.world_size, 1);
  std::filesystem::remove_all(dir);
}

}  // namespace
