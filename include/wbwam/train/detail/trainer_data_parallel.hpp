// SPDX-License-Identifier: BSD-3-Clause
// The trainer's data-parallel part (train/data_parallel.hpp, docs/trainer.md "Data-parallel
// training"). With one rank every function here is the single-process path, unchanged.
#pragma once

#include <algorithm>
#include <cinttypes>
#include <exception>

#include "wbwam/io/stats_json.hpp"
#include "wbwam/model/checkpoint.hpp"

namespace wbwam::train {

namespace detail {

inline std::uint64_t hash_string(const std::string& s, std::uint64_t h = 0xcbf29ce484222325ULL) {
  const std::uint64_t n = s.size();
  return fnv1a64(s.data(), s.size(), fnv1a64(&n, sizeof n, h));
}

template <class Scalar>
std::uint64_t hash_values(const nn::parameter_registry<Scalar>& reg, std::uint64_t h) {
  for (const auto& p : reg) h = fnv1a64(p.value.data(), static_cast<std::size_t>(p.numel()) * sizeof(Scalar), h);
  return h;
}

inline std::string hex64(std::uint64_t x) {
  char b[24];
  std::snprintf(b, sizeof b, "%016" PRIx64, x);
  return b;
}

}  // namespace detail

template <class Scalar>
std::span<const model::training_sample<Scalar>> trainer<Scalar>::data_parallel_shard(pcg32& g) {
  const std::span<const model::training_sample<Scalar>> all(samples_);
  const communicator_ref& comm = options_.data_parallel;
  if (comm.size() == 1) return all;
  // Rank r's positions [r·B/W, (r+1)·B/W) of the global batch; the generator skips the draws the
  // earlier positions make, so each sample gets the draws it gets in the whole batch.
  const batch_shard s = shard_of(all.size(), comm.rank(), comm.size());
  skip_training_draws<Scalar>(all.first(s.begin), time_sampler_, time_sampler_, g, step_config_);
  return all.subspan(s.begin, s.size);
}

template <class Scalar>
model::training_loss trainer<Scalar>::reduced_forward_backward(long at) {
  const communicator_ref& comm = options_.data_parallel;
  if (comm.size() == 1) return forward_backward(at, true);
  const auto world = static_cast<std::size_t>(comm.size());
  const auto numel = static_cast<std::size_t>(reg_.numel());
  model::training_result r;
  std::string failure;
  try {
    r = forward_backward(at, true);
  } catch (const std::exception& e) {
    failure = e.what();
    if (failure.empty()) failure = "an exception without a message";
  }
  // ONE buffer, ONE all-reduce: the shard's mean gradients, its loss terms and whether it reached the
  // video expert, then one failure slot per rank. (assign keeps the capacity: no allocation after the
  // first step.)
  fused_.assign(numel + 5 + world, Scalar(0));
  if (failure.empty()) {
    Scalar* o = fused_.data();
    for (const auto& p : reg_) o = std::copy_n(p.grad.data(), p.numel(), o);
    o[0] = static_cast<Scalar>(r.total);
    o[1] = static_cast<Scalar>(r.video);
    o[2] = static_cast<Scalar>(r.action);
    o[3] = static_cast<Scalar>(r.fk);
    o[4] = r.video_expert_reached ? Scalar(1) : Scalar(0);
  }
  fused_[numel + 5 + static_cast<std::size_t>(comm.rank())] = failure.empty() ? Scalar(0) : Scalar(1);
  comm.all_reduce_sum(std::span<Scalar>(fused_));
  int flags_buf[64];
  std::vector<int> flags_heap;
  int* flags = flags_buf;
  if (world > 64) {
    flags_heap.resize(world);
    flags = flags_heap.data();
  }
  bool any_failed = false;
  for (std::size_t k = 0; k < world; ++k) {
    flags[k] = fused_[numel + 5 + k] != Scalar(0) ? 1 : 0;
    any_failed = any_failed || flags[k] != 0;
  }
  if (any_failed)
    raise_agreed_failure(comm, ::wbwam::detail::concat("trainer: step ", at + 1),
                         std::span<const int>(flags, world), failure);
  // The mean over the ranks of the shard means = the mean over the global batch.
  const Scalar inv_w = Scalar(1) / static_cast<Scalar>(world);
  const Scalar* in = fused_.data();
  for (auto& p : reg_) {
    Eigen::Map<const nn::matrix<Scalar>> sum(in, p.grad.rows(), p.grad.cols());
    p.grad = sum * inv_w;
    in += p.numel();
  }
  model::training_loss out;
  out.total = static_cast<double>(in[0] * inv_w);
  out.video = static_cast<double>(in[1] * inv_w);
  out.action = static_cast<double>(in[2] * inv_w);
  out.fk = static_cast<double>(in[3] * inv_w);
  // The video expert is idle only if no rank reached it (the step's rule, over the global batch).
  const bool any_video = in[4] != Scalar(0);
  for (auto* p : net_.video_parameters()) p->idle = !any_video && (p->grad.array() == Scalar(0)).all();
  return out;
}

template <class Scalar>
void trainer<Scalar>::data_parallel_start() {
  if (dp_started_) return;
  const communicator_ref& comm = options_.data_parallel;
  const int world = comm.size(), rank = comm.rank();
  if (world > 1) {
    // Every rank must run the same stage: a checksum per part, gathered and compared with rank 0's.
    std::uint64_t options_h = detail::hash_string(std::to_string(options_.tokenizer.vocab) + " " +
                                                  std::to_string(options_.tokenizer.max_tokens) + " " +
                                                  std::to_string(options_.text_std) + " " +
                                                  std::to_string(options_.window_stride) + " " +
                                                  std::to_string(sizeof(Scalar)));
    std::uint64_t data_h = 0xcbf29ce484222325ULL;
    for (const auto& e : episodes_) {
      data_h = detail::hash_string(e.name + '\n' + e.source + '\n' + e.text + '\n' + std::to_string(e.fps), data_h);
      data_h = fnv1a64(e.rows.data(), static_cast<std::size_t>(e.rows.size()) * sizeof(float), data_h);
      data_h = fnv1a64(e.mask.data(), static_cast<std::size_t>(e.mask.size()), data_h);
      data_h = fnv1a64(e.video.pixels.data(), e.video.pixels.size(), data_h);
    }
    std::uint64_t state_h = detail::hash_string(std::to_string(step_) + " " + std::to_string(opt_.steps()) + " " +
                                                stats_to_json(stats_.action, -1) + stats_to_json(stats_.state, -1));
    state_h = detail::hash_values(text_reg_, detail::hash_values(reg_, state_h));
    for (std::size_t i = 0; i < reg_.size(); ++i) {
      state_h = fnv1a64(opt_.first_moment(i).data(), static_cast<std::size_t>(opt_.first_moment(i).size()) *
                                                          sizeof(Scalar), state_h);
      state_h = fnv1a64(opt_.second_moment(i).data(), static_cast<std::size_t>(opt_.second_moment(i).size()) *
                                                           sizeof(Scalar), state_h);
    }
    const std::pair<const char*, std::uint64_t> parts[] = {
        {"the stage configuration", detail::hash_string(to_yaml(config_))},
        {"the model configuration", detail::hash_string(model::mot_config_to_json(net_.config()))},
        {"the trainer options (tokenizer, text_std, window_stride) or the scalar type", options_h},
        {"the episodes (names, sources, texts, rows, masks, video)", data_h},
        {"the training state (step, weights, AdamW moments, stats: the checkpoint resumed from)", state_h},
    };
    for (const auto& [what, h] : parts) {
      const std::vector<std::uint64_t> all = all_gather(comm, h);
      std::string others;
      int first = -1;
      for (int k = 1; k < world; ++k)
        if (all[static_cast<std::size_t>(k)] != all[0]) {
          if (first < 0)
            first = k;
          else
            others += (others.empty() ? "" : ", ") + std::to_string(k);
        }
      if (first >= 0)
        throw data_parallel_error(
            first, ::wbwam::detail::concat("trainer: data-parallel start: rank ", first, " of ", world,
                                           " disagrees with rank 0 on ", what, " (checksum ",
                                           detail::hex64(all[static_cast<std::size_t>(first)]), ", rank 0's ",
                                           detail::hex64(all[0]), ")",
                                           others.empty() ? "" : " and so do ranks " + others,
                                           "; every rank must run the same configuration, model, options, data "
                                           "and checkpoint"));
    }
    (void)shard_of(static_cast<std::size_t>(config_.batch_size), rank, world);  // the same verdict on every rank
  }
  if (rank == 0 && options_.progress != nullptr) {
    const long b = config_.batch_size;
    if (world > 1)
      std::fprintf(options_.progress, "data-parallel: %d ranks, global batch %ld = %d x %ld per rank\n", world, b,
                   world, b / world);
    if (checkpoint_world_size_ > 0 && checkpoint_world_size_ != world)
      std::fprintf(options_.progress,
                   "data-parallel: resumed at step %ld from a checkpoint of %d rank%s on %d rank%s: the global batch "
                   "stays %ld (%ld per rank, was %ld); every step draws the same samples and noise\n",
                   step_, checkpoint_world_size_, checkpoint_world_size_ == 1 ? "" : "s", world, world == 1 ? "" : "s",
                   b, b / world, b / checkpoint_world_size_);
    std::fflush(options_.progress);
  }
  dp_started_ = true;
}

template <class Scalar>
void trainer<Scalar>::open_csv_log(const std::string& csv_path) {
  // A collective at every run() on every rank (only rank 0 holds the log open).
  agree(options_.data_parallel, "trainer: the CSV log", [&] {
    if (!writes_files() || csv_) return;  // rank 0 alone writes the log
    if (step_ > 0 && std::filesystem::exists(csv_path))
      csv_.emplace(csv_logger::resume(csv_path, trainer_csv_columns(), step_ + 1));
    else
      csv_.emplace(csv_path, trainer_csv_columns());
  });
}

template <class Scalar>
void trainer<Scalar>::save_checkpoint_agreed(long step) {
  const communicator_ref& comm = options_.data_parallel;
  const std::string path = checkpoint_path(step);
  if (comm.size() > 1) {
    // Every rank took the same steps from the same sums: their weights must be identical.
    const std::vector<std::uint64_t> all = all_gather(comm, detail::hash_values(reg_, 0xcbf29ce484222325ULL));
    for (std::size_t k = 1; k < all.size(); ++k)
      if (all[k] != all[0])
        throw data_parallel_error(static_cast<int>(k),
                                  ::wbwam::detail::concat("trainer: checkpoint '", path, "': rank ", k, " of ",
                                                          all.size(), "'s weights differ from rank 0's after step ",
                                                          step, " (checksum ", detail::hex64(all[k]), " vs ",
                                                          detail::hex64(all[0]), "); no checkpoint written"));
  }
  // Rank 0 writes (atomically: a temporary file renamed); every rank learns whether it succeeded.
  agree(comm, "trainer: checkpoint '" + path + "'", [&] {
    if (writes_files()) save_checkpoint(path);
  });
}

template <class Scalar>
void trainer<Scalar>::finish_stage_agreed() {
  agree(options_.data_parallel, "trainer: the loss curves", [&] {
    if (writes_files()) finish_stage();
  });
}

}  // namespace wbwam::train
