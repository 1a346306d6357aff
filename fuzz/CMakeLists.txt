# SPDX-License-Identifier: BSD-3-Clause
# libFuzzer targets (clang only): configure with -DCMAKE_CXX_COMPILER=clang++ -DWBWAM_BUILD_FUZZERS=ON.
# wbwam_add_fuzzer(<name> SOURCES f.cpp [LIBS ...] [CORPUS dir]) also registers a ctest that runs the
# fuzzer for WBWAM_FUZZ_SECONDS over its seed corpus (label: fuzz).
set(WBWAM_FUZZ_SECONDS 20 CACHE STRING "Seconds each fuzzer runs in the test suite")
function(wbwam_add_fuzzer name)
  cmake_parse_arguments(ARG "" "CORPUS" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE wbwam::wbwam ${ARG_LIBS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  wbwam_target_defaults(${name})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/${name}_corpus)
  file(MAKE_DIRECTORY ${work})
  add_test(NAME ${name}
           COMMAND ${name} -max_total_time=${WBWAM_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
                   ${work} ${ARG_CORPUS})
  set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 600)
endfunction()

file(GLOB _dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _dirs)
foreach(dir IN LISTS _dirs)
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
