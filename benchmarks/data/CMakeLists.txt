# SPDX-License-Identifier: BSD-3-Clause
if(TARGET wbwam::json)
  wbwam_sources_use_data(data_bench.cpp)
  add_executable(bench_data data_bench.cpp)
  target_link_libraries(bench_data PRIVATE wbwam::json benchmark::benchmark)
  wbwam_target_defaults(bench_data)
endif()
