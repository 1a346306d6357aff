# SPDX-License-Identifier: BSD-3-Clause
# One Google Benchmark binary: wbwam kinematics side by side with KDL on the G1 rev_1_0.
find_package(orocos_kdl QUIET)
find_library(WBWAM_BENCH_KDL_PARSER_LIBRARY kdl_parser)
find_path(WBWAM_BENCH_KDL_PARSER_INCLUDE kdl_parser/kdl_parser.hpp)
if(orocos_kdl_FOUND AND WBWAM_BENCH_KDL_PARSER_LIBRARY AND WBWAM_BENCH_KDL_PARSER_INCLUDE)
  wbwam_sources_use_data(kinematics_bench.cpp)
  add_executable(bench_kinematics kinematics_bench.cpp)
  target_link_libraries(bench_kinematics PRIVATE wbwam::wbwam benchmark::benchmark ${orocos_kdl_LIBRARIES}
                        ${WBWAM_BENCH_KDL_PARSER_LIBRARY})
  target_include_directories(bench_kinematics SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS} ${WBWAM_BENCH_KDL_PARSER_INCLUDE})
  wbwam_target_defaults(bench_kinematics)
else()
  message(STATUS "wbwam: KDL / kdl_parser not found; bench_kinematics is not built")
endif()
