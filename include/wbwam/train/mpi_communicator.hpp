// SPDX-License-Identifier: BSD-3-Clause
// The MPI implementation of the trainer's Communicator (train/data_parallel.hpp, docs/trainer.md
// "Data-parallel training"): MPI_COMM_WORLD, MPI_Allreduce(MPI_SUM) in place, MPI_Bcast of bytes,
// MPI_Barrier, MPI_Abort. Link wbwam::mpi (built when CMake finds MPI, option WBWAM_WITH_MPI; on
// Debian `libopenmpi-dev`). Launch with mpirun (docs/trainer.md gives the options and a hostfile).
#pragma once

#if !defined(WBWAM_HAS_MPI)
#error "train/mpi_communicator.hpp needs MPI: link the wbwam::mpi target (CMake found no MPI, or WBWAM_WITH_MPI=OFF)"
#endif

// The C API only: the deprecated C++ bindings of Open MPI / MPICH are not used (and not warning-clean).
#ifndef OMPI_SKIP_MPICXX
#define OMPI_SKIP_MPICXX 1
#endif
#ifndef MPICH_SKIP_MPICXX
#define MPICH_SKIP_MPICXX 1
#endif
#include <mpi.h>

#include <algorithm>
#include <climits>
#include <cstdlib>
#include <cstdio>
#include <span>
#include <string>

#include "wbwam/train/data_parallel.hpp"

namespace wbwam::train {

/// MPI_COMM_WORLD as a Communicator. The first one constructed initialises MPI (MPI_Init_thread,
/// MPI_THREAD_FUNNELED: only the thread that made it calls MPI) unless the program did, and finalises
/// it on destruction if it initialised it. Errors of MPI calls abort the job (MPI's default handler).
/// Not copyable; one per program is the intended use.
class mpi_communicator {
 public:
  mpi_communicator() : mpi_communicator(nullptr, nullptr) {}
  mpi_communicator(int* argc, char*** argv) {
    int initialised = 0;
    MPI_Initialized(&initialised);
    if (!initialised) {
      int provided = 0;
      MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
      owns_ = true;
    }
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  ~mpi_communicator() {
    int finalised = 0;
    MPI_Finalized(&finalised);
    if (owns_ && !finalised) MPI_Finalize();
  }
  mpi_communicator(const mpi_communicator&) = delete;
  mpi_communicator& operator=(const mpi_communicator&) = delete;

  /// Whether this process was started by an MPI launcher (launcher_world().size > 1): a program can
  /// then construct the communicator, and otherwise run single-process without initialising MPI.
  static bool launched() { return launcher_world().size > 1; }

  int rank() const { return rank_; }
  int size() const { return size_; }
  void all_reduce_sum(std::span<float> x) { reduce(x.data(), x.size(), MPI_FLOAT); }
  void all_reduce_sum(std::span<double> x) { reduce(x.data(), x.size(), MPI_DOUBLE); }
  void broadcast(std::span<char> bytes, int root) {
    WBWAM_CHECK(root >= 0 && root < size_, "mpi_communicator::broadcast: root ", root, " of ", size_, " ranks");
    for (std::size_t done = 0; done < bytes.size();) {
      const int n = static_cast<int>(std::min<std::size_t>(bytes.size() - done, INT_MAX));
      MPI_Bcast(bytes.data() + done, n, MPI_CHAR, root, MPI_COMM_WORLD);
      done += static_cast<std::size_t>(n);
    }
  }
  void barrier() { MPI_Barrier(MPI_COMM_WORLD); }
  [[noreturn]] void abort(const std::string& message) {
    std::fprintf(stderr, "%s\n", message.c_str());
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, 1);
    std::_Exit(1);  // MPI_Abort does not return; this is for the compiler
  }

 private:
  void reduce(void* data, std::size_t n, MPI_Datatype type) {
    const std::size_t elem = type == MPI_FLOAT ? sizeof(float) : sizeof(double);
    for (std::size_t done = 0; done < n;) {
      const int k = static_cast<int>(std::min<std::size_t>(n - done, INT_MAX));
      MPI_Allreduce(MPI_IN_PLACE, static_cast<char*>(data) + done * elem, k, type, MPI_SUM, MPI_COMM_WORLD);
      done += static_cast<std::size_t>(k);
    }
  }
  int rank_ = 0, size_ = 1;
  bool owns_ = false;
};

static_assert(Communicator<mpi_communicator>);

}  // namespace wbwam::train
