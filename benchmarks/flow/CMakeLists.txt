# SPDX-License-Identifier: BSD-3-Clause
add_executable(bench_flow flow_bench.cpp)
target_link_libraries(bench_flow PRIVATE wbwam::wbwam benchmark::benchmark)
wbwam_target_defaults(bench_flow)
