# SPDX-License-Identifier: BSD-3-Clause
# wbwam: header-only C++20 library for the training and deployment math of WB-WAM.
cmake_minimum_required(VERSION 3.21)
project(wbwam VERSION 0.1.0 LANGUAGES CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(WBWAM_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(WBWAM_BUILD_EXAMPLES "Build the examples and the wbwam tool" ${PROJECT_IS_TOP_LEVEL})
option(WBWAM_BUILD_BENCHMARKS "Build the Google Benchmark binaries (opt-in)" OFF)
# The sanitizer stage of scripts/test.sh builds only the examples that a ctest runs: building the
# others (video_rollout, train_representations, vision_reach) under AddressSanitizer checks nothing
# the Release stages do not.
option(WBWAM_EXAMPLES_UNDER_TEST_ONLY "Build only the examples whose runs are ctests" OFF)
option(WBWAM_BUILD_FUZZERS "Build the libFuzzer targets (clang only)" OFF)
option(WBWAM_WITH_URDF "Provide wbwam::urdf (needs urdfdom)" ON)
# wbwam::instances: the MoT, its inference engine and the nn modules for float and double compiled
# once (src/instances); its users see WBWAM_EXTERN_TEMPLATES and skip those instantiations. The
# tests, examples and tools link it; downstream projects may (opt-in: -DWBWAM_BUILD_INSTANCES=ON,
# build, install), or stay header-only.
# On by default when this build compiles programs of its own (tests or examples); a header-only
# configure-and-install leaves it off.
if(WBWAM_BUILD_TESTS OR WBWAM_BUILD_EXAMPLES)
  set(_wbwam_instances_default ON)
else()
  set(_wbwam_instances_default OFF)
endif()
option(WBWAM_BUILD_INSTANCES "Build wbwam::instances, the big templates compiled once" ${_wbwam_instances_default})
# The sanitizer stage of scripts/test.sh compiles the kinematics and FK-loss tests (and the CLI's
# fk commands, and G1's FK-loss instantiation in wbwam::instances) at -O0: at -O1 under
# AddressSanitizer the fully unrolled FK kernels cost minutes per translation unit, at -O0 about
# half, and those tests run in well under a second either way.
option(WBWAM_KINEMATICS_TESTS_O0 "Build the kinematics/FK-loss tests, the CLI's fk commands and G1's FK-loss instantiation at -O0" OFF)

# Target flags of everything this build compiles itself: the instantiation libraries, the tests,
# the examples, the tools (docs/build.md "Vector extensions"). The default builds for this machine
# (AVX2/FMA, AVX-512 where present): Eigen's products and the packed kernels use the widest vectors
# the flags allow, which makes the training step and the denoise several times faster than the
# compiler's baseline (SSE2). -ffp-contract=off: no a*b+c fused by the compiler, so that two code
# paths that compute the same sums in the same order agree bit for bit (the tests assert several
# such equalities; the GEMM kernels use FMA explicitly either way). "" builds portable binaries.
# The header-only target takes no flags; the instantiation libraries pass theirs on to whoever
# links them, since Eigen's alignment (and so its allocator and the layout of fixed-size members)
# depends on them and must agree across a program.
set(WBWAM_ARCH_FLAGS "-march=native;-ffp-contract=off" CACHE STRING "Target flags of the project's own programs and instantiation libraries (\"\": the compiler's baseline)")
if(PROJECT_IS_TOP_LEVEL)
  add_compile_options(${WBWAM_ARCH_FLAGS})
endif()
# GCC 12 reports its own AVX-512 intrinsics (the self-initialised _mm512_undefined_ps that Eigen's
# transposes use) as (maybe-)uninitialized after inlining, in the system header itself: GCC bug
# 105593, fixed in GCC 13. With target flags those two warnings are off for GCC < 13 (clang++, in the
# sanitizer stage of scripts/test.sh, still checks uninitialised uses with -Werror).
set(WBWAM_ARCH_WARNINGS "")
if(WBWAM_ARCH_FLAGS AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  set(WBWAM_ARCH_WARNINGS -Wno-maybe-uninitialized -Wno-uninitialized)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# --- wbwam::wbwam: the core, Eigen only -------------------------------------------------
add_library(wbwam INTERFACE)
add_library(wbwam::wbwam ALIAS wbwam)
target_compile_features(wbwam INTERFACE cxx_std_20)
target_include_directories(wbwam INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(wbwam INTERFACE Eigen3::Eigen)
set_target_properties(wbwam PROPERTIES EXPORT_NAME wbwam)

# --- wbwam::json: stats files (nlohmann-json, header-only) -------------------------------
find_package(nlohmann_json 3.10 QUIET)
if(nlohmann_json_FOUND)
  add_library(wbwam_json INTERFACE)
  add_library(wbwam::json ALIAS wbwam_json)
  target_link_libraries(wbwam_json INTERFACE wbwam nlohmann_json::nlohmann_json)
  target_compile_definitions(wbwam_json INTERFACE WBWAM_HAS_JSON=1)
  set_target_properties(wbwam_json PROPERTIES EXPORT_NAME json)
  list(APPEND WBWAM_EXPORTED wbwam_json)
endif()

# --- wbwam::yaml: trainer stage configurations (yaml-cpp, train/config.hpp) -----------------
find_package(yaml-cpp QUIET)
if(yaml-cpp_FOUND)
  add_library(wbwam_yaml INTERFACE)
  add_library(wbwam::yaml ALIAS wbwam_yaml)
  if(TARGET yaml-cpp::yaml-cpp)
    target_link_libraries(wbwam_yaml INTERFACE wbwam yaml-cpp::yaml-cpp)
  else()
    target_link_libraries(wbwam_yaml INTERFACE wbwam yaml-cpp)
  endif()
  target_compile_definitions(wbwam_yaml INTERFACE WBWAM_HAS_YAML=1)
  set_target_properties(wbwam_yaml PROPERTIES EXPORT_NAME yaml)
  list(APPEND WBWAM_EXPORTED wbwam_yaml)
else()
  message(STATUS "wbwam: yaml-cpp not found, wbwam::yaml is not provided")
endif()

# --- wbwam::urdf: the only target that sees urdfdom --------------------------------------
if(WBWAM_WITH_URDF)
  find_package(urdfdom QUIET)
  if(urdfdom_FOUND)
    add_library(wbwam_urdf INTERFACE)
    add_library(wbwam::urdf ALIAS wbwam_urdf)
    target_link_libraries(wbwam_urdf INTERFACE wbwam urdfdom::urdfdom_model)
    target_compile_definitions(wbwam_urdf INTERFACE WBWAM_HAS_URDF=1)
    set_target_properties(wbwam_urdf PROPERTIES EXPORT_NAME urdf)
    list(APPEND WBWAM_EXPORTED wbwam_urdf)
  else()
    message(STATUS "wbwam: urdfdom not found, wbwam::urdf is not provided")
  endif()
endif()

# --- wbwam::mpi: data-parallel training over MPI (train/mpi_communicator.hpp; Debian libopenmpi-dev) --
option(WBWAM_WITH_MPI "Provide wbwam::mpi (data-parallel training; needs MPI)" ON)
set(WBWAM_NEEDS_MPI OFF)
if(WBWAM_WITH_MPI)
  find_package(MPI COMPONENTS CXX QUIET)
  if(MPI_CXX_FOUND)
    add_library(wbwam_mpi INTERFACE)
    add_library(wbwam::mpi ALIAS wbwam_mpi)
    target_link_libraries(wbwam_mpi INTERFACE wbwam MPI::MPI_CXX)
    target_compile_definitions(wbwam_mpi INTERFACE WBWAM_HAS_MPI=1)
    set_target_properties(wbwam_mpi PROPERTIES EXPORT_NAME mpi)
    list(APPEND WBWAM_EXPORTED wbwam_mpi)
    set(WBWAM_NEEDS_MPI ON)
  else()
    message(STATUS "wbwam: MPI not found, wbwam::mpi is not provided (data-parallel training is off)")
  endif()
endif()

# --- wbwam::instances, wbwam::train_instances: explicit instantiations (opt-in, docs/build.md) --
# wbwam_add_instances(<name> DEFINE <macro> LIBS <libs...> SOURCES <files...>): a static library of
# explicit-instantiation definitions that defines <macro> for its users (the extern declarations).
function(wbwam_add_instances name)
  cmake_parse_arguments(ARG "" "DEFINE" "LIBS;SOURCES" ${ARGN})
  add_library(wbwam_${name} STATIC ${ARG_SOURCES})
  add_library(wbwam::${name} ALIAS wbwam_${name})
  target_link_libraries(wbwam_${name} PUBLIC ${ARG_LIBS})
  target_compile_definitions(wbwam_${name} PUBLIC ${ARG_DEFINE}=1)
  target_compile_options(wbwam_${name} PUBLIC ${WBWAM_ARCH_FLAGS})  # see WBWAM_ARCH_FLAGS
  set_target_properties(wbwam_${name} PROPERTIES EXPORT_NAME ${name} POSITION_INDEPENDENT_CODE ON)
  if(PROJECT_IS_TOP_LEVEL)
    target_compile_options(wbwam_${name} PRIVATE -Wall -Wextra -Wpedantic -Werror ${WBWAM_ARCH_WARNINGS})
  endif()
  set(WBWAM_EXPORTED ${WBWAM_EXPORTED} wbwam_${name} PARENT_SCOPE)
endfunction()
if(WBWAM_BUILD_INSTANCES)
  # The MoT, its inference engine and the nn modules for float and double; G1's FK loss.
  wbwam_add_instances(instances DEFINE WBWAM_EXTERN_TEMPLATES LIBS wbwam
                      SOURCES src/instances/nn.cpp src/instances/mot_float.cpp src/instances/mot_double.cpp
                              src/instances/fk_loss_g1.cpp)
  if(WBWAM_KINEMATICS_TESTS_O0)  # the sanitizer build: see the option above
    set_source_files_properties(src/instances/fk_loss_g1.cpp PROPERTIES COMPILE_OPTIONS -O0)
  endif()
  # The trainer and the trained policy at float, for the programs that link wbwam::yaml and
  # wbwam::json (the trainer's configuration and logs).
  if(TARGET wbwam_yaml AND TARGET wbwam_json)
    wbwam_add_instances(train_instances DEFINE WBWAM_EXTERN_TRAIN_TEMPLATES LIBS wbwam_instances wbwam_yaml wbwam_json
                        SOURCES src/instances/train_float.cpp)
  endif()
endif()

# --- install + export ---------------------------------------------------------------------
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS wbwam ${WBWAM_EXPORTED} EXPORT wbwamTargets)
install(EXPORT wbwamTargets NAMESPACE wbwam:: DESTINATION ${CMAKE_INSTALL_DATADIR}/wbwam/cmake)
configure_package_config_file(cmake/wbwamConfig.cmake.in
  ${PROJECT_BINARY_DIR}/wbwamConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/wbwam/cmake)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/wbwamConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${PROJECT_BINARY_DIR}/wbwamConfig.cmake ${PROJECT_BINARY_DIR}/wbwamConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_DATADIR}/wbwam/cmake)
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/wbwam/data OPTIONAL)
install(DIRECTORY configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/wbwam/configs OPTIONAL)

# --- project-internal builds --------------------------------------------------------------
if(PROJECT_IS_TOP_LEVEL)
  include(cmake/wbwam_warnings.cmake)
endif()
if(WBWAM_BUILD_EXAMPLES)
  add_subdirectory(examples)
  add_subdirectory(tools)
endif()
if(WBWAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(WBWAM_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(WBWAM_BUILD_FUZZERS)
  enable_testing()
  add_subdirectory(fuzz)
endif()
