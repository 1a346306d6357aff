# SPDX-License-Identifier: BSD-3-Clause
add_executable(bench_masking masking_bench.cpp)
target_link_libraries(bench_masking PRIVATE wbwam::wbwam benchmark::benchmark)
wbwam_target_defaults(bench_masking)
