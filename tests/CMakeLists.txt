# SPDX-License-Identifier: BSD-3-Clause
find_package(GTest REQUIRED)
include(GoogleTest)

# The tests check values, not speed: in an optimised build (Release, RelWithDebInfo) they compile
# at WBWAM_TESTS_OPTIMIZATION, -O1 by default, and link the library's instantiations, which keep the
# build's own level (-O3 in Release), as do the examples, the tools and the benchmarks. The fully
# unrolled FK kernels take 2.5-4.5x longer to compile at -O3 than at -O1 (docs/build.md "CI time").
set(WBWAM_TESTS_OPTIMIZATION "-O1" CACHE STRING "Optimisation flag of the tests in Release and RelWithDebInfo builds (empty: the build's own)")
function(wbwam_test_optimization target)
  if(WBWAM_TESTS_OPTIMIZATION AND NOT WBWAM_KINEMATICS_TESTS_O0)
    target_compile_options(${target} PRIVATE $<$<CONFIG:Release,RelWithDebInfo>:${WBWAM_TESTS_OPTIMIZATION}>)
  endif()
endfunction()

# wbwam_add_test(<name> SOURCES a.cpp b.cpp [LIBS x y])
# One focused executable per module keeps template-heavy translation units small.
function(wbwam_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE wbwam::wbwam GTest::gtest GTest::gtest_main ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  wbwam_target_defaults(${name})
  wbwam_test_optimization(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

# wbwam_add_static_test(<name> <source>): a translation unit of static_asserts; building it is the test.
function(wbwam_add_static_test name src)
  add_library(${name} OBJECT ${src})
  target_link_libraries(${name} PRIVATE wbwam::wbwam)
  wbwam_target_defaults(${name})
  wbwam_test_optimization(${name})
endfunction()

# wbwam_add_compile_fail_test(<name> <source> <regex>): must NOT compile, with a message matching regex.
function(wbwam_add_compile_fail_test name src regex)
  add_library(${name} OBJECT EXCLUDE_FROM_ALL ${src})
  target_link_libraries(${name} PRIVATE wbwam::wbwam)
  add_test(NAME ${name}
           COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target ${name})
  set_tests_properties(${name} PROPERTIES WILL_FAIL FALSE PASS_REGULAR_EXPRESSION "${regex}" LABELS compile_fail)
endfunction()

# Every folder below tests/ with a CMakeLists.txt is a module's tests.
file(GLOB _wbwam_test_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _wbwam_test_dirs)
foreach(dir IN LISTS _wbwam_test_dirs)
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
