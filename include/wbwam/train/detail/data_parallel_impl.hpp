// SPDX-License-Identifier: BSD-3-Clause
// Implementation of train/data_parallel.hpp.
#pragma once

#include <algorithm>
#include <cstring>
#include <exception>

namespace wbwam::train {

inline launch_info launcher_world() {
  launch_info w;
  for (const auto& [size_var, rank_var] : {std::pair{"OMPI_COMM_WORLD_SIZE", "OMPI_COMM_WORLD_RANK"},
                                           std::pair{"PMI_SIZE", "PMI_RANK"}}) {
    const char* s = std::getenv(size_var);
    if (s == nullptr) continue;
    const int size = std::atoi(s);
    const char* r = std::getenv(rank_var);
    if (size > w.size) {
      w.size = size;
      w.rank = r != nullptr ? std::atoi(r) : 0;
      w.variable = std::string(size_var) + "=" + s;
    }
  }
  return w;
}

inline void check_single_process_launch(std::string_view who) {
  const launch_info w = launcher_world();
#if defined(WBWAM_HAS_MPI)
  const char* fix =
      "; give it a communicator (trainer_options::data_parallel = a wbwam::train::mpi_communicator, "
      "train/mpi_communicator.hpp)";
#else
  const char* fix =
      ": this program was built without MPI, so data-parallel training is off (install libopenmpi-dev, "
      "configure with -DWBWAM_WITH_MPI=ON and link wbwam::mpi), or run one process";
#endif
  WBWAM_CHECK(w.size <= 1, who, ": this process is rank ", w.rank, " of ", w.size, " of a multi-process launch (",
              w.variable, "), but runs single-process: each rank would train alone and write the same files", fix);
}

inline std::vector<std::uint64_t> all_gather(communicator_ref comm, std::uint64_t value) {
  const int n = comm.size(), r = comm.rank();
  // Each rank fills its two slots with the 32-bit halves (exact in a double); the sum is the gather.
  std::vector<double> buf(2 * static_cast<std::size_t>(n), 0.0);
  buf[2 * static_cast<std::size_t>(r)] = static_cast<double>(value >> 32);
  buf[2 * static_cast<std::size_t>(r) + 1] = static_cast<double>(value & 0xffffffffULL);
  comm.all_reduce_sum(buf);
  std::vector<std::uint64_t> out(static_cast<std::size_t>(n));
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = (static_cast<std::uint64_t>(buf[2 * i]) << 32) | static_cast<std::uint64_t>(buf[2 * i + 1]);
  return out;
}

inline void raise_agreed_failure(communicator_ref comm, std::string_view what, std::span<const int> failed,
                                 const std::string& message) {
  int first = -1;
  std::string others;
  for (std::size_t r = 0; r < failed.size(); ++r) {
    if (failed[r] == 0) continue;
    if (first < 0)
      first = static_cast<int>(r);
    else
      others += (others.empty() ? "" : ", ") + std::to_string(r);
  }
  if (first < 0) return;
  // The first failing rank's message, to every rank: its length, then its bytes.
  std::uint64_t length = comm.rank() == first ? message.size() : 0;
  comm.broadcast(std::span<char>(reinterpret_cast<char*>(&length), sizeof length), first);
  std::string text(static_cast<std::size_t>(length), '\0');
  if (comm.rank() == first) text = message;
  comm.broadcast(std::span<char>(text.data(), text.size()), first);
  if (text.rfind("wbwam: ", 0) == 0) text.erase(0, 7);  // the prefix once, in front of the whole message
  throw data_parallel_error(first, ::wbwam::detail::concat(what, ": rank ", first, " of ", comm.size(), " failed: ",
                                                           text, others.empty() ? "" : " (ranks " + others +
                                                                                           " failed too)"));
}

template <class F>
void agree(communicator_ref comm, std::string_view what, F&& fn) {
  if (comm.size() == 1) {  // alone: the error as it is
    fn();
    return;
  }
  std::string message;
  bool failed = false;
  try {
    fn();
  } catch (const std::exception& e) {
    failed = true;
    message = e.what();
  }
  std::vector<double> status(static_cast<std::size_t>(comm.size()), 0.0);
  status[static_cast<std::size_t>(comm.rank())] = failed ? 1.0 : 0.0;
  comm.all_reduce_sum(status);
  std::vector<int> flags(status.size());
  for (std::size_t r = 0; r < status.size(); ++r) flags[r] = status[r] != 0 ? 1 : 0;
  raise_agreed_failure(comm, what, flags, message);
}

inline std::uint64_t fnv1a64(const void* data, std::size_t bytes, std::uint64_t h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < bytes; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}

template <class Scalar, TimeSampler SV, TimeSampler SA, std::uniform_random_bit_generator G>
void skip_training_draws(std::span<const model::training_sample<Scalar>> samples, const SV& video_sampler,
                         const SA& action_sampler, G& g, const model::training_config& cfg) {
  const auto& tfc = cfg.teacher_forcing;
  WBWAM_CHECK(tfc.p_noise_cond >= 0 && tfc.p_noise_cond <= 1,
              "skip_training_draws: expected teacher_forcing.p_noise_cond in [0, 1], got ", tfc.p_noise_cond);
  WBWAM_CHECK(cfg.p_all_video >= 0 && cfg.p_all_video <= 1, "skip_training_draws: expected p_all_video in [0, 1], got ",
              cfg.p_all_video);
  // The order of mot_training_step's step 1 (model/training_step.hpp), sample by sample.
  for (const auto& s : samples) {
    (void)sample_video_action(video_sampler, action_sampler, g);
    const bool tf = tfc.enabled && s.has_video;
    bool cond_noised = false;
    if (tf)
      cond_noised = model::sample_teacher_forcing_choice(g, true, cfg.p_all_video, tfc.p_noise_cond, video_sampler).noised;
    else if (s.has_video)
      (void)model::sample_action_video_access(g, true, cfg.p_all_video);
    const index_t sv = s.has_video ? s.grid.tokens() : 0;
    const index_t n_video = sv * s.video.cols();
    for (index_t i = 0; i < n_video; ++i) (void)standard_normal(g);  // ε_v
    for (index_t i = 0; i < s.action.size(); ++i) (void)standard_normal(g);  // ε_a
    if (tf && cond_noised)
      for (index_t i = 0; i < n_video; ++i) (void)standard_normal(g);  // ε_c
  }
}

inline batch_shard shard_of(std::size_t global_batch, int rank, int world) {
  WBWAM_CHECK(world >= 1 && rank >= 0 && rank < world, "data-parallel shard: expected 0 <= rank < world, got rank ",
              rank, " of ", world);
  WBWAM_CHECK(global_batch % static_cast<std::size_t>(world) == 0, "data-parallel training: the global batch (",
              "batch_size ", global_batch, ") does not divide into ", world,
              " ranks; choose a batch_size that is a multiple of the number of ranks");
  const std::size_t local = global_batch / static_cast<std::size_t>(world);
  return {static_cast<std::size_t>(rank) * local, local};
}

}  // namespace wbwam::train
