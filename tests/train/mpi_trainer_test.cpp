// SPDX-License-Identifier: BSD-3-Clause
// Data-parallel training under mpirun (train/data_parallel.hpp, train/mpi_communicator.hpp): run by
// ctest as `mpirun -np 2 train_mpi_trainer_test <mode> <folder>` (tests/train/CMakeLists.txt).
//   equivalence  2 ranks × 2 samples for 4 steps give the weights of 1 process × 4 samples (to the
//                tolerance below), only rank 0 writes files, and a 2-rank checkpoint resumes on 1
//                rank and a 1-rank checkpoint on 2 ranks (saying so), both ending at the same weights;
//   mismatch     a rank with another configuration, other data, or diverged weights stops every rank
//                with an error naming it; a failure inside a collective of one rank stops every rank
//                naming it; rank 0's failed checkpoint write stops every rank and leaves no file.
// Every rank checks what it sees and the program fails (exit 1) if any check fails on any rank.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "tiny_episodes.hpp"
#include "tiny_mot.hpp"
#include "wbwam/train/mpi_communicator.hpp"
#include "wbwam/train/trainer.hpp"

namespace {

using namespace wbwam;
namespace fs = std::filesystem;

int failures = 0;
int my_rank = 0;

void check(bool ok, const std::string& what) {
  std::printf("rank %d: %s: %s\n", my_rank, ok ? "ok" : "FAILED", what.c_str());
  std::fflush(stdout);
  if (!ok) ++failures;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// tests/train/tiny_episodes.hpp
std::vector<data::episode> episodes() { return test::tiny_episodes(); }

model::mot_config tiny_model() {
  model::mot_config c = test::tiny_mot_config(96);
  c.proprio_dim = 96;
  return c;
}

// Stage III with the FK term (so the FK targets are sharded too), global batch 4.
train::stage_config config(long steps) {
  train::stage_config c = train::reference_stage_config(train::stage_kind::posttrain);
  c.steps = steps;
  c.batch_size = 4;
  c.checkpoint_interval = 2;
  c.log_interval = 1000;
  c.optimizer.lr = 3e-3;
  c.fk_loss.enabled = true;
  c.sources = {{"robot", 1.0}};
  return c;
}

train::trainer_options options(train::communicator_ref comm, std::FILE* progress = nullptr) {
  train::trainer_options o;
  o.progress = progress;
  o.data_parallel = comm;
  return o;
}

// max |a − b| over every weight, and max |a|.
std::pair<double, double> weight_difference(const train::trainer<float>& a, const train::trainer<float>& b) {
  double worst = 0, scale = 0;
  for (std::size_t i = 0; i < a.parameters().size(); ++i) {
    const auto& x = a.parameters()[i].value;
    const auto& y = b.parameters()[i].value;
    worst = std::max(worst, static_cast<double>((x - y).cwiseAbs().maxCoeff()));
    scale = std::max(scale, static_cast<double>(x.cwiseAbs().maxCoeff()));
  }
  return {worst, scale};
}

// The documented tolerance (docs/trainer.md): after 4 AdamW steps at lr 3e-3 the 2-rank weights are
// within 1e-6 of the 1-process weights (|θ| ≤ 1.6; measured 8.9e-8: the float rounding of the
// differently ordered gradient sums, which AdamW's m̂/√v̂ can amplify where a gradient element is ~eps).
constexpr double weight_tolerance = 1e-6;

std::size_t file_count(const fs::path& dir) {
  std::size_t n = 0;
  if (fs::exists(dir))
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

void equivalence(train::mpi_communicator& comm, const fs::path& root) {
  train::single_process_communicator alone;
  const fs::path dp = root / "dp", ref = root / "ref", idle = root / "rank1";
  // Each rank gets its own output folder: rank 1's must stay empty (rank 0 alone writes).
  const fs::path mine = comm.rank() == 0 ? dp : idle;
  std::FILE* log = std::tmpfile();
  train::trainer<float> t(config(4), tiny_model(), episodes(), mine.string(), options(comm, log));
  t.run(4);
  std::rewind(log);
  std::string note;
  for (int ch; (ch = std::fgetc(log)) != EOF;) note += static_cast<char>(ch);
  std::fclose(log);
  if (comm.rank() == 0) {
    check(contains(note, "data-parallel: 2 ranks, global batch 4 = 2 x 2 per rank"), "rank 0 says how it splits: " + note);
    check(fs::exists(dp / "checkpoint_00000002.safetensors") && fs::exists(dp / "checkpoint_00000004.safetensors") &&
              fs::exists(dp / "train.csv") && fs::exists(dp / "loss.svg"),
          "rank 0 wrote the checkpoints, the CSV log and the curves");
  } else {
    check(note.empty(), "rank 1 printed nothing");
    check(fs::is_directory(idle) && file_count(idle) == 0, "rank 1 wrote no file");
  }
  comm.barrier();
  // The 1-process run with the same global batch, on rank 0 (rank 1 compares its own weights too).
  train::trainer<float> one(config(4), tiny_model(), episodes(), (ref / ("r" + std::to_string(comm.rank()))).string(),
                            options(alone));
  one.run(4);
  const auto [worst, scale] = weight_difference(t, one);
  std::printf("rank %d: 2 ranks vs 1 process after 4 steps: max |dtheta| = %.3g (max |theta| %.3g)\n", comm.rank(),
              worst, scale);
  check(worst <= weight_tolerance, "the 2-rank weights are the 1-process weights within the tolerance");
  // The logged loss of every step matches (the mean over the global batch either way).
  if (comm.rank() == 0) {
    const auto a = train::read_csv_log((dp / "train.csv").string()), b = train::read_csv_log((ref / "r0" / "train.csv").string());
    bool same = a.rows.size() == 4 && b.rows.size() == 4;
    for (std::size_t i = 0; same && i < 4; ++i)
      same = std::abs(a.rows[i][1] - b.rows[i][1]) <= 1e-5 * std::abs(b.rows[i][1]);  // column 1: loss
    check(same, "the CSV's loss of every step is the 1-process loss (rel. 1e-5)");
  }
  // Every rank reads rank 0's 1-process checkpoint next: wait until rank 0 has written it (without
  // this barrier rank 1 could get there first; seen under AddressSanitizer, where the ranks' speeds
  // differ more).
  comm.barrier();
  // Resume with another number of ranks: the 1-process checkpoint of step 2 on 2 ranks ...
  {
    std::FILE* log2 = std::tmpfile();
    train::trainer<float> r(train::trainer<float>::resume_from{(ref / "r0" / "checkpoint_00000002.safetensors").string()},
                            episodes(), (root / ("resume2_" + std::to_string(comm.rank()))).string(), options(comm, log2));
    r.run(r.total_steps());
    std::rewind(log2);
    std::string n2;
    for (int ch; (ch = std::fgetc(log2)) != EOF;) n2 += static_cast<char>(ch);
    std::fclose(log2);
    if (comm.rank() == 0)
      check(contains(n2, "data-parallel: resumed at step 2 from a checkpoint of 1 rank on 2 ranks: the global batch "
                         "stays 4 (2 per rank, was 4)"),
            "resuming a 1-rank checkpoint on 2 ranks says so: " + n2);
    const auto [w2, s2] = weight_difference(r, one);
    std::printf("rank %d: 1-rank checkpoint resumed on 2 ranks vs 1 process: max |dtheta| = %.3g\n", comm.rank(), w2);
    check(w2 <= weight_tolerance, "a 1-rank checkpoint resumed on 2 ranks ends at the 1-process weights");
    (void)s2;
  }
  // ... and the 2-rank checkpoint of step 2 on 1 rank (each rank resumes it alone, into its own folder).
  {
    std::FILE* log1 = std::tmpfile();
    train::trainer<float> r(train::trainer<float>::resume_from{(dp / "checkpoint_00000002.safetensors").string()},
                            episodes(), (root / ("resume1_" + std::to_string(comm.rank()))).string(), options(alone, log1));
    r.run(r.total_steps());
    std::rewind(log1);
    std::string n1;
    for (int ch; (ch = std::fgetc(log1)) != EOF;) n1 += static_cast<char>(ch);
    std::fclose(log1);
    check(contains(n1, "data-parallel: resumed at step 2 from a checkpoint of 2 ranks on 1 rank: the global batch "
                       "stays 4 (4 per rank, was 2)"),
          "resuming a 2-rank checkpoint on 1 rank says so: " + n1);
    const auto [w1, s1] = weight_difference(r, one);
    std::printf("rank %d: 2-rank checkpoint resumed on 1 rank vs 1 process: max |dtheta| = %.3g\n", comm.rank(), w1);
    check(w1 <= weight_tolerance, "a 2-rank checkpoint resumed on 1 rank ends at the 1-process weights");
    (void)s1;
  }
}

// Runs `fn` (which must throw a data_parallel_error on every rank) and checks the rank and message.
template <class F>
void expect_agreed_error(const std::string& what, int rank, const std::string& part, F&& fn) {
  try {
    fn();
    check(false, what + ": no error");
  } catch (const train::data_parallel_error& e) {
    check(e.rank() == rank && contains(e.what(), part), what + ": " + e.what());
  } catch (const std::exception& e) {
    check(false, what + ": not a data_parallel_error: " + e.what());
  }
}

void mismatch(train::mpi_communicator& comm, const fs::path& root) {
  const int rank = comm.rank();
  const std::string dir = (root / ("m" + std::to_string(rank))).string();
  // Another learning rate on rank 1.
  expect_agreed_error("another configuration", 1, "trainer: data-parallel start: rank 1 of 2 disagrees with rank 0 "
                                                  "on the stage configuration", [&] {
    train::stage_config c = config(4);
    if (rank == 1) c.optimizer.lr = 1e-3;
    train::trainer<float> t(c, tiny_model(), episodes(), dir, options(comm));
    t.run(1);
  });
  // Other data on rank 1 (one value of one episode).
  expect_agreed_error("other data", 1, "rank 1 of 2 disagrees with rank 0 on the episodes", [&] {
    auto eps = episodes();
    if (rank == 1) eps[2].rows(3, 5) += 0.01f;
    train::trainer<float> t(config(4), tiny_model(), std::move(eps), dir, options(comm));
    t.run(1);
  });
  // A batch that does not divide into the ranks: the same verdict on every rank.
  {
    train::stage_config c = config(4);
    c.batch_size = 3;
    try {
      train::trainer<float> t(c, tiny_model(), episodes(), dir, options(comm));
      t.run(1);
      check(false, "batch 3 on 2 ranks: no error");
    } catch (const wbwam::error& e) {
      check(contains(e.what(), "the global batch (batch_size 3) does not divide into 2 ranks"),
            std::string("batch 3 on 2 ranks: ") + e.what());
    }
  }
  // A failure of one rank inside an agreed section reaches every rank, with its message.
  expect_agreed_error("a failing rank", 1, "checkpoint 'x': rank 1 of 2 failed: disk on fire", [&] {
    train::agree(comm, "checkpoint 'x'", [&] { WBWAM_CHECK(rank != 1, "disk on fire"); });
  });
  // Diverged weights (rank 1 changes one after a step): refused at the checkpoint, none written.
  {
    const fs::path d = root / ("div" + std::to_string(rank));
    train::trainer<float> t(config(4), tiny_model(), episodes(), d.string(), options(comm));
    expect_agreed_error("diverged weights", 1, "rank 1 of 2's weights differ from rank 0's after step 2", [&] {
      t.run(1);
      if (rank == 1) t.parameters()[0].value(0, 0) += 1e-3f;
      t.run(1);  // step 2: a checkpoint
    });
    check(!fs::exists(d / "checkpoint_00000002.safetensors"), "no checkpoint after diverged weights");
  }
  // A NaN action weight on rank 1 after a step: rank 1's step throws (the FK loss refuses its NaN
  // prediction); its failure slot in the fused buffer stops rank 0 too, with rank 1's message.
  {
    const fs::path d = root / ("nan" + std::to_string(rank));
    train::trainer<float> t(config(4), tiny_model(), episodes(), d.string(), options(comm));
    t.run(1);
    if (rank == 1) t.net().action_parameters()[0]->value(0, 0) = std::numeric_limits<float>::quiet_NaN();
    expect_agreed_error("a failing step on rank 1", 1, "trainer: step 2: rank 1 of 2 failed: fk_loss", [&] { t.run(1); });
    check(!fs::exists(d / "checkpoint_00000002.safetensors"), "no checkpoint after a failed step");
  }
  // Rank 0 cannot write the checkpoint (its folder is gone): every rank stops naming rank 0; no file.
  {
    const fs::path d = root / ("gone" + std::to_string(rank));
    train::trainer<float> t(config(4), tiny_model(), episodes(), d.string(), options(comm));
    t.run(1);
    if (rank == 0) fs::remove_all(d);
    expect_agreed_error("rank 0's checkpoint write fails", 0, "trainer: checkpoint '" + (d / "checkpoint_00000002.safetensors").string() + "': rank 0 of 2 failed", [&] {
      t.run(1);
    });
    check(!fs::exists(d / "checkpoint_00000002.safetensors"), "no partial checkpoint");
    if (rank == 0 && fs::exists(d)) {
      bool tmp = false;
      for (const auto& e : fs::directory_iterator(d)) tmp = tmp || contains(e.path().string(), ".tmp");
      check(!tmp, "no temporary file left");
    }
  }
}

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// A Communicator that times its all-reduces, wall and CPU (the scaling report).
struct timed_communicator {
  train::mpi_communicator& inner;
  double reduce_seconds = 0, reduce_cpu = 0;
  long reduces = 0;
  int rank() const { return inner.rank(); }
  int size() const { return inner.size(); }
  template <class T>
  void all_reduce_sum(std::span<T> x) {
    const double t0 = train::monotonic_seconds(), c0 = thread_cpu_seconds();
    inner.all_reduce_sum(x);
    reduce_seconds += train::monotonic_seconds() - t0;
    reduce_cpu += thread_cpu_seconds() - c0;
    ++reduces;
  }
  void broadcast(std::span<char> b, int root) { inner.broadcast(b, root); }
  void barrier() { inner.barrier(); }
  [[noreturn]] void abort(const std::string& m) { inner.abort(m); }
};

// Not a ctest: steps/s of the wbwam_train model (action width 64, 2 layers, 2 x 16 heads) at global
// batch 16 on `comm.size()` ranks, and the share of the step spent in the all-reduce (docs/trainer.md).
void scaling(train::mpi_communicator& mpi, const fs::path& root, long steps) {
  const model::mot_config m = model::miniature_action_config<g1_wuji_layout>();
  train::stage_config c = config(steps + 2);
  c.batch_size = 16;
  c.checkpoint_interval = 0;
  c.fk_loss.enabled = false;
  timed_communicator comm{mpi};
  train::trainer<float> t(c, m, episodes(), (root / ("s" + std::to_string(mpi.rank()))).string(), options(comm));
  t.run(2);  // warm-up (buffers, the start-up check)
  mpi.barrier();
  comm.reduce_seconds = comm.reduce_cpu = 0;
  const double t0 = train::monotonic_seconds(), c0 = thread_cpu_seconds();
  for (long i = 0; i < steps; ++i) (void)t.step();
  const double wall = train::monotonic_seconds() - t0, cpu = thread_cpu_seconds() - c0;
  // The CPU time of the step outside the all-reduce: what the rank computes (its shard, the clip and
  // AdamW), independent of how long the loaded machine keeps it waiting for a core.
  std::printf("rank %d of %d: CPU time per step outside the all-reduce %.2f ms (wall %.2f ms per step)\n", mpi.rank(),
              mpi.size(), 1e3 * (cpu - comm.reduce_cpu) / steps, 1e3 * wall / steps);
  std::printf("rank %d of %d: %ld parameters, %ld steps of global batch 16 in %.3f s: %.2f steps/s; all-reduce "
              "%.4f s (%.1f%% of the step, %.3f ms per step)\n",
              mpi.rank(), mpi.size(), static_cast<long>(t.parameters().numel()), steps, wall, steps / wall,
              comm.reduce_seconds, 100 * comm.reduce_seconds / wall, 1e3 * comm.reduce_seconds / steps);
  if (mpi.size() == 1) return;
  // The all-reduce alone: the fused buffer's size, every rank entering together (after a barrier), so
  // that the time is the transfer and the sum, not the wait for the slower rank. Median of 50.
  std::vector<float> fused(static_cast<std::size_t>(t.parameters().numel()) + 5 + static_cast<std::size_t>(mpi.size()));
  std::vector<double> times;
  for (int i = 0; i < 50; ++i) {
    mpi.barrier();
    const double a = train::monotonic_seconds();
    mpi.all_reduce_sum(std::span<float>(fused));
    times.push_back(train::monotonic_seconds() - a);
  }
  std::sort(times.begin(), times.end());
  std::printf("rank %d of %d: the all-reduce of %zu floats alone (after a barrier): median %.3f ms, min %.3f ms\n",
              mpi.rank(), mpi.size(), fused.size(), 1e3 * times[25], 1e3 * times[0]);
}

}  // namespace

int main(int argc, char** argv) {
  train::mpi_communicator comm(&argc, &argv);
  my_rank = comm.rank();
  if (argc == 4 && std::string(argv[1]) == "scaling") {  // any number of ranks
    scaling(comm, fs::path(argv[2]), std::atol(argv[3]));
    return 0;
  }
  if (argc != 3 || comm.size() != 2) {
    std::fprintf(stderr, "usage: mpirun -np 2 %s equivalence|mismatch FOLDER (got %d ranks)\n", argv[0], comm.size());
    return 2;
  }
  const std::string mode = argv[1];
  const fs::path root = fs::path(argv[2]) / mode;
  if (comm.rank() == 0) {
    fs::remove_all(root);
    fs::create_directories(root);
  }
  comm.barrier();
  try {
    if (mode == "equivalence")
      equivalence(comm, root);
    else if (mode == "mismatch")
      mismatch(comm, root);
    else
      check(false, "unknown mode " + mode);
  } catch (const std::exception& e) {
    comm.abort(std::string("rank ") + std::to_string(comm.rank()) + ": unexpected error: " + e.what());
  }
  // Every rank's verdict: the job fails if any check failed anywhere.
  std::vector<double> bad{static_cast<double>(failures)};
  comm.all_reduce_sum(std::span<double>(bad));
  if (comm.rank() == 0) std::printf("%s: %g failed checks over 2 ranks\n", mode.c_str(), bad[0]);
  return bad[0] == 0 ? 0 : 1;
}
