# SPDX-License-Identifier: BSD-3-Clause
# The 500 Hz writer's timing under load (docs/deploy.md "Timing of the 500 Hz writer"): a plain
# program, not a Google Benchmark (it measures period jitter, not throughput).
find_package(Threads REQUIRED)
add_executable(bench_deploy_writer_timing writer_timing_bench.cpp)
target_link_libraries(bench_deploy_writer_timing PRIVATE wbwam::wbwam Threads::Threads)
wbwam_target_defaults(bench_deploy_writer_timing)
