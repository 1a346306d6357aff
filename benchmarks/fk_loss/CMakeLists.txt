# SPDX-License-Identifier: BSD-3-Clause
# The benchmark binary is built for the machine it runs on (-march=native: AVX2/FMA, AVX-512 where
# present), so simd<W> and the FK-loss lanes use the host's vector width. The library stays
# flag-agnostic: tests build with the default flags (SSE2 on x86-64). Override with
# -DWBWAM_KINEMATICS_BENCH_ARCH="" (baseline) or e.g. "-mavx2;-mfma".
set(WBWAM_KINEMATICS_BENCH_ARCH "-march=native" CACHE STRING "Target flags of the kinematics and FK-loss benchmarks")
add_executable(fk_loss_benchmark fk_loss_benchmark.cpp)
target_link_libraries(fk_loss_benchmark PRIVATE wbwam::wbwam benchmark::benchmark)
wbwam_target_defaults(fk_loss_benchmark)
target_compile_options(fk_loss_benchmark PRIVATE ${WBWAM_KINEMATICS_BENCH_ARCH})
