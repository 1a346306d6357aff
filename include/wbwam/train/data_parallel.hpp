// SPDX-License-Identifier: BSD-3-Clause
// Data-parallel training (docs/trainer.md "Data-parallel training"): the communicator the trainer
// talks to, its single-process implementation, and the pieces of the data-parallel step.
//
// W ranks run the same trainer on the same data. Step s's global batch of B draws is split into W
// shards of B/W consecutive positions (data/mixture_sampler.hpp: rank r takes positions
// [r·B/W, (r+1)·B/W)); rank r runs the training step on its shard with the flow generator of step s
// advanced past the draws of positions [0, r·B/W) (skip_training_draws), so every sample gets the
// σ's, choices and noise it gets in one process. The gradients (mean over the shard), the loss terms
// and a status word are packed into ONE buffer, summed over the ranks by one all-reduce, divided by
// W; every rank then clips and takes the same AdamW step. The result is the one-process step up to
// the order of the float additions.
//
// The communicator is an extension point (concept Communicator): rank, size, all-reduce-sum of a
// float or double buffer, broadcast of bytes, barrier, abort. train/mpi_communicator.hpp implements
// it over MPI (target wbwam::mpi, built when CMake finds MPI); single_process_communicator is the
// world of one. communicator_ref is the non-owning, type-erased handle trainer_options carries.
#pragma once

#include <concepts>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "wbwam/config.hpp"
#include "wbwam/model/training_step.hpp"

namespace wbwam::train {

/// What the trainer needs of a communicator. Every call but rank/size/abort is collective: each rank
/// makes it, in the same order, with buffers of the same size. all_reduce_sum leaves the element-wise
/// sum over the ranks in every rank's buffer (the same values on every rank); broadcast copies the
/// root's bytes to every rank; abort stops every rank of the job (it does not return).
template <class C>
concept Communicator = requires(C& c, const C& cc, std::span<float> f, std::span<double> d, std::span<char> bytes,
                                int root, const std::string& message) {
  { cc.rank() } -> std::convertible_to<int>;
  { cc.size() } -> std::convertible_to<int>;
  c.all_reduce_sum(f);
  c.all_reduce_sum(d);
  c.broadcast(bytes, root);
  c.barrier();
  c.abort(message);
};

/// The world of one process: rank 0 of 1, every collective a no-op, abort prints and exits.
class single_process_communicator {
 public:
  int rank() const { return 0; }
  int size() const { return 1; }
  void all_reduce_sum(std::span<float>) {}
  void all_reduce_sum(std::span<double>) {}
  void broadcast(std::span<char>, int root) { WBWAM_CHECK(root == 0, "broadcast: root ", root, " of 1 rank"); }
  void barrier() {}
  [[noreturn]] void abort(const std::string& message) {
    std::fprintf(stderr, "%s\n", message.c_str());
    std::exit(1);
  }
};

/// A non-owning handle to any Communicator (the communicator must outlive it). Empty by default:
/// the trainer then runs alone and refuses to start inside a multi-process launch (launcher_world).
class communicator_ref {
 public:
  communicator_ref() = default;
  template <Communicator C>
    requires(!std::same_as<std::remove_cvref_t<C>, communicator_ref>)
  communicator_ref(C& c)  // NOLINT(google-explicit-constructor): a handle, like std::function_ref
      : self_(&c), vt_(&vtable_for<C>) {}

  explicit operator bool() const { return self_ != nullptr; }
  int rank() const { return self_ ? vt_->rank(self_) : 0; }
  int size() const { return self_ ? vt_->size(self_) : 1; }
  void all_reduce_sum(std::span<float> x) const {
    if (self_) vt_->sum_f(self_, x);
  }
  void all_reduce_sum(std::span<double> x) const {
    if (self_) vt_->sum_d(self_, x);
  }
  void broadcast(std::span<char> bytes, int root) const {
    if (self_) vt_->bcast(self_, bytes, root);
  }
  void barrier() const {
    if (self_) vt_->barrier(self_);
  }
  [[noreturn]] void abort(const std::string& message) const {
    if (self_) vt_->abort(self_, message);
    single_process_communicator{}.abort(message);
  }

 private:
  struct vtable {
    int (*rank)(void*);
    int (*size)(void*);
    void (*sum_f)(void*, std::span<float>);
    void (*sum_d)(void*, std::span<double>);
    void (*bcast)(void*, std::span<char>, int);
    void (*barrier)(void*);
    void (*abort)(void*, const std::string&);
  };
  template <class C>
  static constexpr vtable vtable_for{
      [](void* s) { return static_cast<int>(static_cast<const C*>(s)->rank()); },
      [](void* s) { return static_cast<int>(static_cast<const C*>(s)->size()); },
      [](void* s, std::span<float> x) { static_cast<C*>(s)->all_reduce_sum(x); },
      [](void* s, std::span<double> x) { static_cast<C*>(s)->all_reduce_sum(x); },
      [](void* s, std::span<char> b, int root) { static_cast<C*>(s)->broadcast(b, root); },
      [](void* s) { static_cast<C*>(s)->barrier(); },
      [](void* s, const std::string& m) { static_cast<C*>(s)->abort(m); },
  };
  void* self_ = nullptr;
  const vtable* vt_ = nullptr;
};

/// An error every rank raised together (the ranks agreed on it): `rank` is the first rank that failed
/// or disagreed. A program that catches it on every rank may simply exit; any other error of one rank
/// leaves the others waiting in a collective, so the program should then call communicator.abort.
class data_parallel_error : public error {
 public:
  data_parallel_error(int rank, const std::string& what) : error("wbwam: " + what), rank_(rank) {}
  int rank() const { return rank_; }

 private:
  int rank_;
};

/// The multi-process launch this process belongs to, read from the launchers' environment
/// (OMPI_COMM_WORLD_SIZE/RANK of Open MPI's mpirun, PMI_SIZE/PMI_RANK of MPICH's Hydra); size 1 and
/// an empty `variable` outside one.
struct launch_info {
  int rank = 0, size = 1;
  std::string variable;  ///< e.g. "OMPI_COMM_WORLD_SIZE=2"
};
inline launch_info launcher_world();

/// Throws wbwam::error if this process is one of several of a launch (launcher_world().size > 1):
/// `who` runs single-process, so the ranks would each train alone and write the same files. The
/// message says whether this program was built with MPI (WBWAM_HAS_MPI, target wbwam::mpi).
inline void check_single_process_launch(std::string_view who);

/// Every rank's `value`, by rank (a collective: one all-reduce of 2·size doubles, exact).
inline std::vector<std::uint64_t> all_gather(communicator_ref comm, std::uint64_t value);

/// Runs `fn` on every rank (a collective), then agrees on the outcome: if it threw on any rank, every
/// rank throws data_parallel_error "<what>: rank R failed: <R's message>" (R the first rank that
/// failed; the others are listed). One collective when all succeed (a status all-reduce), three
/// when one fails (its message is broadcast). With one rank it is just fn() (its error unchanged).
template <class F>
void agree(communicator_ref comm, std::string_view what, F&& fn);

/// The failure half of agree for a status already gathered (failed[r] != 0: rank r failed, with
/// `message` on that rank): throws data_parallel_error on every rank if any failed, else returns.
inline void raise_agreed_failure(communicator_ref comm, std::string_view what, std::span<const int> failed,
                                 const std::string& message);

/// 64-bit FNV-1a of bytes, continuing from `h` (the start-up checksums).
inline std::uint64_t fnv1a64(const void* data, std::size_t bytes, std::uint64_t h = 0xcbf29ce484222325ULL);

/// Advances `g` past exactly the draws mot_training_step makes for `samples` (in the order its
/// header documents: σ_v, σ_a; with video the access choice, with teacher forcing the noise flag and
/// σ_c; ε_v with video, ε_a, ε_c when noised), without running the network: a step on the samples
/// after these, with the advanced generator, draws what they get as part of the whole batch.
/// Validates what the step would (the probabilities; the sample shapes are the step's to check).
template <class Scalar, TimeSampler SV, TimeSampler SA, std::uniform_random_bit_generator G>
void skip_training_draws(std::span<const model::training_sample<Scalar>> samples, const SV& video_sampler,
                         const SA& action_sampler, G& g, const model::training_config& cfg);

/// Rank `rank`'s shard [begin, begin + size) of a global batch of `global_batch` over `world` ranks;
/// throws wbwam::error unless `world` divides `global_batch`.
struct batch_shard {
  std::size_t begin = 0, size = 0;
};
inline batch_shard shard_of(std::size_t global_batch, int rank, int world);

}  // namespace wbwam::train

#include "wbwam/train/detail/data_parallel_impl.hpp"
