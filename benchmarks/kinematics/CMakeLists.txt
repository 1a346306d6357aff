# SPDX-License-Identifier: BSD-3-Clause
# One Google Benchmark binary: wbwam kinematics side by side with KDL on the G1 rev_1_0.
# Built for the host (-march=native: AVX2/FMA, AVX-512 where present) so that simd<W> and the scalar
# path's column packets use the host's vector width; KDL is the same prebuilt library either way.
# The library itself is flag-agnostic (tests use the default flags). Override with
# -DWBWAM_KINEMATICS_BENCH_ARCH="" (baseline x86-64) or e.g. "-mavx2;-mfma".
set(WBWAM_KINEMATICS_BENCH_ARCH "-march=native" CACHE STRING "Target flags of the kinematics and FK-loss benchmarks")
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
  target_compile_options(bench_kinematics PRIVATE ${WBWAM_KINEMATICS_BENCH_ARCH})
else()
  message(STATUS "wbwam: KDL / kdl_parser not found; bench_kinematics is not built")
endif()
