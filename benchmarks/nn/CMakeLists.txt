# SPDX-License-Identifier: BSD-3-Clause
# Built for the host (-march=native: AVX2/FMA, AVX-512 where present), as the kinematics benchmarks:
# the packed inference kernel and Eigen's products use the widest vectors the flags allow, and
# PyTorch, the comparison, picks its kernels at run time. The header-only library itself takes no
# flags; the project's other programs take WBWAM_ARCH_FLAGS (docs/build.md). Override with
# -DWBWAM_NN_BENCH_ARCH="-mavx2;-mfma" (the build of the session-2 figures) or "" (baseline).
set(WBWAM_NN_BENCH_ARCH "-march=native" CACHE STRING "Target flags of the network benchmarks")
# GCC 12 reports Eigen 3.4's AVX-512 transposes (_mm512_undefined_ps in ptranspose) as
# uninitialized; a known false positive in the system headers, not in wbwam code.
set(_wbwam_nn_bench_warn -Wall -Wextra -Wpedantic -Werror)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  list(APPEND _wbwam_nn_bench_warn -Wno-maybe-uninitialized -Wno-uninitialized)
endif()
foreach(bench bench_nn bench_mot)
  add_executable(${bench} ${bench}.cpp)
  target_link_libraries(${bench} PRIVATE wbwam::wbwam benchmark::benchmark benchmark::benchmark_main)
  target_compile_options(${bench} PRIVATE ${_wbwam_nn_bench_warn} ${WBWAM_NN_BENCH_ARCH})
endforeach()
